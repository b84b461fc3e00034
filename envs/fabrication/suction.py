"""Suction gripper: a force-limited fixed constraint between the TCP and a block, or a pressing hold.

Grasping freezes the current TCP-to-block pose in a ``JOINT_FIXED`` constraint
whose ``maxForce`` is the payload weight (5 kg × g): Bullet clamps the
constraint force per row, so a block pulled harder than that slides away
instead of the constraint breaking. The reaction read back with
``getConstraintState`` is the holding wrench that the LP's robot forces
correspond to.

A rigid constraint holds a *position*, so it pushes on a neighbour only when
that neighbour moves into it. The LP's hold is a *force* it may choose, and a
partial structure can rely on the holding arm pressing its block into the
rest (see :mod:`sb3_span.envs.fabrication.holds`). :meth:`Suction.press`
therefore turns a hold into a force-controlled one: a prescribed wrench (the
LP's hold) plus spring-dampers about the pose the block had when the press
began. In the build plane the springs are soft, like the bellows of a real
suction cup, and only keep the block from drifting. They must stay soft: the
pressed block has to follow its neighbour by fractions of a millimetre and keep
pushing on it, and a stiff spring acts like the rigid constraint and presses
with nothing. Out of the plane they are stiff, as the rigid hold was.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sb3_span.envs.fabrication.ik import tcp_pose
from sb3_span.envs.fabrication.robot import PAYLOAD_KG, SUCTION_LINK, TCP_LINK

GRAVITY = 9.81
#: links that touch the held block: their contacts would fight the constraint
_CONTACT_LINKS = (5, SUCTION_LINK)


@dataclass(frozen=True)
class Wrench:
    """A holding wrench in the world frame: force (N) and torque (N·m); sign as in :meth:`Suction.wrench`."""

    force: tuple[float, ...]  # (F_x, F_y, F_z)
    torque: tuple[float, ...]  # (M_x, M_y, M_z)

    @property
    def force_norm(self) -> float:
        """|F| in newtons."""
        return float(np.linalg.norm(self.force))

    @property
    def torque_norm(self) -> float:
        """|M| in newton metres."""
        return float(np.linalg.norm(self.torque))


def relative_pose(client: Any, pose_a: tuple, pose_b: tuple) -> tuple:
    """Pose of b expressed in frame a: inv(T_a) · T_b."""
    inv_pos, inv_orn = client.invertTransform(pose_a[0], pose_a[1])
    return client.multiplyTransforms(inv_pos, inv_orn, pose_b[0], pose_b[1])


@dataclass
class Press:
    """A force-controlled hold: a wrench on the block plus spring-dampers about an anchor pose (world frame).

    :param force: prescribed force on the block (N), reached after ``ramp`` steps
    :param torque: prescribed torque on the block (N·m), likewise
    :param start: (force, torque) at the start of the ramp
    :param ramp: physics steps over which the wrench goes linearly from ``start`` to the target
    :param anchor: block pose when the press began
    :param stiffness: translational springs along world x, y, z (N/m)
    :param damping: translational dampers (N·s/m)
    :param rot_stiffness: rotational springs about world x, y, z (N·m/rad)
    :param rot_damping: rotational dampers (N·m·s/rad)
    :param applied: the reaction of the last step, in the convention of :meth:`Suction.wrench`
    """

    force: np.ndarray
    torque: np.ndarray
    start: tuple[np.ndarray, np.ndarray]
    ramp: int
    anchor: tuple
    stiffness: np.ndarray
    damping: np.ndarray
    rot_stiffness: np.ndarray
    rot_damping: np.ndarray
    applied: Wrench | None = None
    steps: int = 0

    def feedforward(self) -> tuple[np.ndarray, np.ndarray]:
        """The prescribed wrench of the current step (on the ramp, then the target)."""
        s = 1.0 if self.steps >= self.ramp else self.steps / self.ramp
        return (1 - s) * self.start[0] + s * self.force, (1 - s) * self.start[1] + s * self.torque


def quat_product(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, float, float]:
    """Hamilton product of (x, y, z, w) quaternions, as plain floats (the fabrication loop calls it on every
    block at every physics step, where numpy's per-call cost is most of the time)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def rotation_vector(current: Sequence[float], target: Sequence[float]) -> tuple[float, float, float]:
    """Rotation vector (world frame, rad) that turns ``current`` into ``target``, as plain floats."""
    x, y, z, w = quat_product(
        (float(target[0]), float(target[1]), float(target[2]), float(target[3])),
        (-current[0], -current[1], -current[2], current[3]),
    )
    if w < 0:
        x, y, z, w = -x, -y, -z, -w
    n = math.sqrt(x * x + y * y + z * z)
    scale = 2.0 * math.atan2(n, w) / n if n > 1e-12 else 2.0
    return (x * scale, y * scale, z * scale)


def rotation_error(current: tuple, target: tuple) -> np.ndarray:
    """Rotation vector (world frame, rad) that turns ``current`` into ``target``."""
    return np.array(rotation_vector(current, target))


class Suction:
    """The suction cup of one arm in the dynamic client.

    :param client: the stepped (dynamic) pybullet client
    :param robot: the arm's body id
    :param max_force: constraint force limit in N (default: payload 5 kg × 9.81)
    """

    def __init__(self, client: Any, robot: int, max_force: float = PAYLOAD_KG * GRAVITY) -> None:
        self.client, self.robot, self.max_force = client, robot, max_force
        self.block: int | None = None
        self.constraint: int | None = None
        self.tcp_to_block: tuple | None = None
        self._filtered: list[int] = []
        self.pressing: Press | None = None
        self._sign = 1.0  # getConstraintState reads the reaction on the parent: the arm here

    @classmethod
    def fixed_to_world(cls, client: Any, block: int, max_force: float = PAYLOAD_KG * GRAVITY) -> Suction:
        """A hold without an arm: the block fixed to the world where it is (tests, experiments).

        Behaves like an arm's cup holding ``block``: :meth:`press`, :meth:`wrench` and :meth:`release`
        work the same. Call :meth:`apply` before every physics step while it presses.
        """
        cup = cls(client, -1, max_force)
        pos, orn = client.getBasePositionAndOrientation(block)
        cup.constraint = client.createConstraint(
            block, -1, -1, -1, client.JOINT_FIXED, (0, 0, 0), (0, 0, 0), pos, (0, 0, 0, 1), orn
        )
        client.changeConstraint(cup.constraint, maxForce=max_force)
        cup.block = block
        cup._sign = -1.0  # the block is the parent of this constraint: it reads the hold on the block
        return cup

    @property
    def holding(self) -> bool:
        """True while a block is attached (rigidly or by a press)."""
        return self.constraint is not None or self.pressing is not None

    @property
    def mode(self) -> str | None:
        """``"rigid"``, ``"press"`` or None when nothing is held."""
        return "press" if self.pressing is not None else "rigid" if self.constraint is not None else None

    def press(
        self,
        force,
        torque=(0.0, 0.0, 0.0),
        stiffness: float = 300.0,
        out_of_plane: float = 1e4,
        tilt: float = 5.0,
        damping_ratio: float = 1.0,
        ramp_steps: int = 0,
    ) -> None:
        """Replace the rigid hold by a force-controlled one (see the module docstring), or change its force.

        The springs are soft within the build plane (translation along world x and z, turning about y)
        and stiff out of it (translation along y, tilting about x and z), where the rigid hold acted
        before and the 2-D LP says nothing. The prescribed wrench moves linearly, over ``ramp_steps``
        physics steps, from what the hold applies now (the rigid constraint's last reaction, or the
        press's current wrench) to the new one, so that the structure is not jolted. Changing the force
        of a running press keeps its springs and their anchor.

        :param force: force on the block in the world frame (N), e.g. the LP's hold
        :param torque: torque on the block in the world frame (N·m)
        :param stiffness: in-plane spring about the current pose (N/m); the spring against turning about y
            has the same natural frequency
        :param out_of_plane: spring along y (N/m)
        :param tilt: springs against tilting about x and z (N·m/rad)
        :param damping_ratio: of every spring (with a floor: at least the damping of a 1000 N/m spring)
        :param ramp_steps: physics steps of the linear ramp to the new wrench (0: at once)
        """
        if not self.holding:
            raise RuntimeError(f"arm body {self.robot} holds no block: nothing to press")
        for name, value in (
            ("press stiffness", stiffness),
            ("out-of-plane stiffness", out_of_plane),
            ("tilt stiffness", tilt),
        ):
            if not value >= 0:
                raise ValueError(f"{name} = {value!r} is not allowed: it must be >= 0")
        c, block = self.client, self.block
        info = c.getDynamicsInfo(block, -1)
        mass, inertia = float(info[0]), float(max(info[2]))
        k = np.array([stiffness, out_of_plane, stiffness], float)
        kr = np.array([tilt, stiffness / mass * inertia, tilt], float)
        floor_rate = np.sqrt(1000.0 / mass)
        rate = np.maximum(np.sqrt(k / mass), floor_rate)
        rot_rate = np.maximum(np.sqrt(kr / inertia), floor_rate)
        force, torque = np.asarray(force, float), np.asarray(torque, float)
        if self.pressing is not None:
            start, anchor = self.pressing.feedforward(), self.pressing.anchor
        else:
            state = self._sign * np.asarray(c.getConstraintState(self.constraint), float)  # reaction on the arm
            start = (-state[:3], -state[3:6])
            anchor = c.getBasePositionAndOrientation(block)  # the springs start unstretched
            c.removeConstraint(self.constraint)
            self.constraint = None
        self.pressing = Press(
            force,
            torque,
            start,
            max(0, int(ramp_steps)),
            anchor,
            k,
            2 * damping_ratio * rate * mass,
            kr,
            2 * damping_ratio * rot_rate * inertia,
            applied=Wrench(tuple(-start[0]), tuple(-start[1])),
        )

    def apply(self) -> None:
        """Apply the press wrench for the next physics step (called before every step; no-op otherwise)."""
        pr = self.pressing
        if pr is None:
            return
        c, block = self.client, self.block
        pos, orn = c.getBasePositionAndOrientation(block)
        vel, omega = c.getBaseVelocity(block)
        f_ff, t_ff = pr.feedforward()
        pr.steps += 1
        force = f_ff + pr.stiffness * np.subtract(pr.anchor[0], pos) - pr.damping * np.asarray(vel)
        torque = t_ff + pr.rot_stiffness * rotation_error(orn, pr.anchor[1]) - pr.rot_damping * np.asarray(omega)
        c.applyExternalForce(block, -1, force.tolist(), pos, c.WORLD_FRAME)
        c.applyExternalTorque(block, -1, torque.tolist(), c.WORLD_FRAME)
        # the convention of getConstraintState: the reaction on the arm
        pr.applied = Wrench(tuple(float(v) for v in -force), tuple(float(v) for v in -torque))

    def grasp(self, block: int) -> tuple:
        """Attach ``block`` at its current pose relative to the TCP; returns that relative pose."""
        if self.holding:
            raise RuntimeError(f"arm body {self.robot} already holds block body {self.block}")
        c = self.client
        tcp = tcp_pose(c, self.robot)
        rel = relative_pose(c, tcp, c.getBasePositionAndOrientation(block))
        # frames are relative to the links' inertial frames: the tcp link's sits at its origin
        self.constraint = c.createConstraint(
            self.robot, TCP_LINK, block, -1, c.JOINT_FIXED, (0, 0, 0), rel[0], (0, 0, 0), rel[1], (0, 0, 0, 1)
        )
        c.changeConstraint(self.constraint, maxForce=self.max_force)
        for link in _CONTACT_LINKS:
            c.setCollisionFilterPair(self.robot, block, link, -1, 0)
        self._filtered.append(block)
        self.block, self.tcp_to_block = block, rel
        return rel

    def release(self) -> int | None:
        """Drop the block (its tool contacts stay off until :meth:`restore_contacts`)."""
        block = self.block
        if self.constraint is not None:
            self.client.removeConstraint(self.constraint)
        self.constraint = self.block = self.tcp_to_block = self.pressing = None
        return block

    def restore_contacts(self) -> None:
        """Re-enable tool-block contacts once the tool has backed away from released blocks."""
        for block in self._filtered:
            for link in _CONTACT_LINKS:
                self.client.setCollisionFilterPair(self.robot, block, link, -1, 1)
        self._filtered.clear()

    def wrench(self) -> Wrench | None:
        """The constraint reaction of the last step, or None when nothing is held.

        Sign: the reaction on the arm, as ``getConstraintState`` reports it (a block hanging free reads
        (0, 0, −weight)). For a press it is minus the wrench applied to the block in the last step.
        """
        if self.pressing is not None:
            return self.pressing.applied
        if self.constraint is None:
            return None
        state = [self._sign * v for v in self.client.getConstraintState(self.constraint)]
        return Wrench(tuple(state[:3]), tuple(state[3:6]))

    def carry(self) -> None:
        """Put the held block exactly at its attached pose (kinematic attachment during moves)."""
        if self.block is None or self.pressing is not None or self.robot < 0:
            return
        c = self.client
        pos, orn = tcp_pose(c, self.robot)
        assert self.tcp_to_block is not None  # set and cleared together with self.block
        bpos, born = c.multiplyTransforms(pos, orn, self.tcp_to_block[0], self.tcp_to_block[1])
        c.resetBasePositionAndOrientation(self.block, bpos, born)
        c.resetBaseVelocity(self.block, (0, 0, 0), (0, 0, 0))
