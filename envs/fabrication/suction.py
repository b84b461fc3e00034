"""Suction gripper: a force-limited fixed constraint between the TCP and a block.

Grasping freezes the current TCP-to-block pose in a ``JOINT_FIXED`` constraint
whose ``maxForce`` is the payload weight (5 kg × g): Bullet clamps the
constraint force per row, so a block pulled harder than that slides away
instead of the constraint breaking. The reaction read back with
``getConstraintState`` is the holding wrench that the LP's robot forces
correspond to.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sb3_span.envs.fabrication.ik import tcp_pose
from sb3_span.envs.fabrication.robot import PAYLOAD_KG, SUCTION_LINK, TCP_LINK

GRAVITY = 9.81
#: links that touch the held block: their contacts would fight the constraint
_CONTACT_LINKS = (5, SUCTION_LINK)


@dataclass(frozen=True)
class Wrench:
    """Constraint reaction on the block: force (N) and torque (N·m) in the world frame."""

    force: tuple[float, float, float]
    torque: tuple[float, float, float]

    @property
    def force_norm(self) -> float:
        """|F| in newtons."""
        return float(np.linalg.norm(self.force))

    @property
    def torque_norm(self) -> float:
        """|M| in newton metres."""
        return float(np.linalg.norm(self.torque))


def relative_pose(client: object, pose_a: tuple, pose_b: tuple) -> tuple:
    """Pose of b expressed in frame a: inv(T_a) · T_b."""
    inv_pos, inv_orn = client.invertTransform(pose_a[0], pose_a[1])
    return client.multiplyTransforms(inv_pos, inv_orn, pose_b[0], pose_b[1])


class Suction:
    """The suction cup of one arm in the dynamic client.

    :param client: the stepped (dynamic) pybullet client
    :param robot: the arm's body id
    :param max_force: constraint force limit in N (default: payload 5 kg × 9.81)
    """

    def __init__(self, client: object, robot: int, max_force: float = PAYLOAD_KG * GRAVITY) -> None:
        self.client, self.robot, self.max_force = client, robot, max_force
        self.block: int | None = None
        self.constraint: int | None = None
        self.tcp_to_block: tuple | None = None
        self._filtered: list[int] = []

    @property
    def holding(self) -> bool:
        """True while a block is attached."""
        return self.constraint is not None

    def grasp(self, block: int) -> tuple:
        """Attach ``block`` at its current pose relative to the TCP; returns that relative pose."""
        if self.holding:
            raise RuntimeError(f"arm body {self.robot} already holds block body {self.block}")
        c = self.client
        tcp = tcp_pose(c, self.robot)
        rel = relative_pose(c, tcp, c.getBasePositionAndOrientation(block))
        # frames are relative to the links' inertial frames: the tcp link's sits at its origin
        self.constraint = c.createConstraint(self.robot, TCP_LINK, block, -1, c.JOINT_FIXED, (0, 0, 0),
                                             rel[0], (0, 0, 0), rel[1], (0, 0, 0, 1))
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
        self.constraint = self.block = self.tcp_to_block = None
        return block

    def restore_contacts(self) -> None:
        """Re-enable tool-block contacts once the tool has backed away from released blocks."""
        for block in self._filtered:
            for link in _CONTACT_LINKS:
                self.client.setCollisionFilterPair(self.robot, block, link, -1, 1)
        self._filtered.clear()

    def wrench(self) -> Wrench | None:
        """The constraint reaction of the last step, or None when nothing is held."""
        if self.constraint is None:
            return None
        state = self.client.getConstraintState(self.constraint)
        return Wrench(tuple(state[:3]), tuple(state[3:6]))

    def carry(self) -> None:
        """Put the held block exactly at its attached pose (kinematic attachment during moves)."""
        if self.block is None:
            return
        c = self.client
        pos, orn = tcp_pose(c, self.robot)
        bpos, born = c.multiplyTransforms(pos, orn, self.tcp_to_block[0], self.tcp_to_block[1])
        c.resetBasePositionAndOrientation(self.block, bpos, born)
        c.resetBaseVelocity(self.block, (0, 0, 0), (0, 0, 0))
