"""Numerical inverse kinematics for the GoFa with restarts and joint-limit checks.

pybullet's ``calculateInverseKinematics`` is one damped-least-squares solve from
the current joint state, so a single call lands centimetres off (measured
median 0.1 m). Iterating it from its own last answer converges to micrometres;
random restarts reach other branches (elbow, wrist flip); null-space limits are
soft, so the limits are checked here after wrapping angles by ±2π. Every answer
is verified by forward kinematics.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sb3_span.envs.fabrication.robot import ARM_JOINTS, TCP_LINK, joint_limits

Pose = tuple[Sequence[float], Sequence[float]]  # position, quaternion (x, y, z, w)


@dataclass(frozen=True)
class IKResult:
    """A verified IK answer: joints (rad), position error (m), orientation error (rad), tries used."""

    q: np.ndarray
    pos_error: float
    orn_error: float
    attempts: int


def set_joints(client: Any, robot: int, q: Sequence[float] | np.ndarray) -> None:
    """Kinematically set the six arm joints (no dynamics)."""
    for j, v in zip(ARM_JOINTS, q, strict=False):
        client.resetJointState(robot, j, float(v), 0.0)


def get_joints(client: Any, robot: int) -> np.ndarray:
    """Current six arm joint angles."""
    return np.array([client.getJointState(robot, j)[0] for j in ARM_JOINTS])


def tcp_pose(client: Any, robot: int) -> Pose:
    """World pose of the TCP (suction cup tip) for the current joint state."""
    state = client.getLinkState(robot, TCP_LINK, computeForwardKinematics=True)
    return state[4], state[5]


def orientation_error(q1: Sequence[float], q2: Sequence[float]) -> float:
    """Angle (rad) of the rotation between two unit quaternions."""
    dot = abs(float(np.dot(np.asarray(q1), np.asarray(q2))))
    return 2.0 * math.acos(min(1.0, dot))


def pose_error(client: Any, robot: int, pos: Sequence[float], orn: Sequence[float]) -> tuple[float, float]:
    """(position error, orientation error) of the current TCP against a target."""
    p, o = tcp_pose(client, robot)
    return float(np.linalg.norm(np.subtract(p, pos))), orientation_error(o, orn)


def wrap_into_limits(q: np.ndarray, lower: np.ndarray, upper: np.ndarray, near: np.ndarray) -> np.ndarray | None:
    """Shift each angle by multiples of 2π into [lower, upper], closest to ``near``; None if impossible."""
    out = np.empty_like(q)
    for i, v in enumerate(q):
        cands = [v + 2 * math.pi * k for k in (-2, -1, 0, 1, 2)]
        cands = [c for c in cands if lower[i] - 1e-9 <= c <= upper[i] + 1e-9]
        if not cands:
            return None
        out[i] = min(cands, key=lambda c: abs(c - near[i]))
    return out


class IKSolver:
    """Iterated pybullet IK with seeded random restarts.

    :param client: a kinematic pybullet client (joint states are overwritten)
    :param robot: body id of a GoFa loaded from :func:`~sb3_span.envs.fabrication.robot.gofa_urdf`
    :param pos_tol: accepted position error in metres (default 0.1 mm)
    :param orn_tol: accepted orientation error in radians
    :param restarts: random restarts after the seeded attempt
    :param seed: seed of the restart sampler (answers are reproducible)
    :param limit_margin: answers closer than this (rad) to a limit are used only if nothing better is found
    """

    def __init__(
        self,
        client: Any,
        robot: int,
        pos_tol: float = 1e-4,
        orn_tol: float = 1e-3,
        restarts: int = 20,
        inner: int = 20,
        seed: int = 0,
        limit_margin: float = 0.15,
    ) -> None:
        self.client, self.robot = client, robot
        self.pos_tol, self.orn_tol = pos_tol, orn_tol
        self.restarts, self.inner, self.limit_margin = restarts, inner, limit_margin
        lo, hi = joint_limits()
        self.lower, self.upper = np.array(lo), np.array(hi)
        self.rng = np.random.default_rng(seed)

    def solve(
        self,
        pos: Sequence[float],
        orn: Sequence[float],
        seed_q: Sequence[float] | np.ndarray | None = None,
        valid: Callable[[np.ndarray], bool] | None = None,
        restarts: int | None = None,
    ) -> IKResult | None:
        """Joints that put the TCP at (pos, orn) within tolerance and limits, or None.

        :param seed_q: first starting point (defaults to the current state); restarts are random
        :param valid: extra acceptance test, e.g. a collision check
        """
        start = get_joints(self.client, self.robot) if seed_q is None else np.asarray(seed_q, float)
        n_restarts = self.restarts if restarts is None else restarts
        fallback: IKResult | None = None
        for attempt in range(n_restarts + 1):
            init = start if attempt == 0 else self.rng.uniform(self.lower, self.upper)
            res = self._attempt(init, start, pos, orn, valid, attempt + 1)
            if res is None:
                continue
            if self._margin(res.q) >= self.limit_margin:
                return res
            # a solution hugging a limit leaves no room for the next straight move: keep looking
            fallback = fallback or res
        return fallback

    def _attempt(
        self,
        init: np.ndarray,
        near: np.ndarray,
        pos: Sequence[float],
        orn: Sequence[float],
        valid: Callable[[np.ndarray], bool] | None,
        attempts: int,
    ) -> IKResult | None:
        q = self._converge(init, pos, orn)
        if q is None:
            return None
        q = wrap_into_limits(q, self.lower, self.upper, near)
        if q is None:
            return None
        set_joints(self.client, self.robot, q)
        perr, oerr = pose_error(self.client, self.robot, pos, orn)
        if perr <= self.pos_tol and oerr <= self.orn_tol and (valid is None or valid(q)):
            return IKResult(q, perr, oerr, attempts)
        return None

    def _margin(self, q: np.ndarray) -> float:
        """Smallest distance (rad) of any joint from its limits."""
        return float(min(np.min(q - self.lower), np.min(self.upper - q)))

    def _converge(self, init: np.ndarray, pos: Sequence[float], orn: Sequence[float]) -> np.ndarray | None:
        set_joints(self.client, self.robot, init)
        q = init
        for _ in range(self.inner):
            sol = self.client.calculateInverseKinematics(
                self.robot, TCP_LINK, list(pos), list(orn), maxNumIterations=200, residualThreshold=1e-7
            )
            q = np.array(sol[:6])
            set_joints(self.client, self.robot, q)
            perr, oerr = pose_error(self.client, self.robot, pos, orn)
            if perr <= self.pos_tol * 0.1 and oerr <= self.orn_tol * 0.1:
                return q
        perr, oerr = pose_error(self.client, self.robot, pos, orn)
        return q if perr <= self.pos_tol and oerr <= self.orn_tol else None
