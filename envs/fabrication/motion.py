"""Moves of one arm: target poses, straight tool lines, planned transits, execution.

Planning happens in the cell's kinematic client (IK, collision checks, RRT);
execution replays the joint path in the stepped client, resetting the joints
state by state under strong position control and stepping the physics for the
time the move takes at ``joint_speed``, so the rest of the structure keeps
evolving while an arm travels. A carried block is kept exactly on its attached
pose (kinematic attachment) while the suction constraint holds it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from sb3_span.envs.fabrication.cell import HOME_Q, Cell
from sb3_span.envs.fabrication.collision import CollisionChecker, densify, self_collision_pairs
from sb3_span.envs.fabrication.ik import IKSolver, set_joints, tcp_pose
from sb3_span.envs.fabrication.path_planner import PlanningError, plan_path
from sb3_span.envs.fabrication.robot import joint_limits
from sb3_span.envs.fabrication.suction import Suction

Pose = tuple[tuple[float, ...], tuple[float, ...]]  # position (x, y, z), quaternion (x, y, z, w)


def quat_from_matrix(r: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w) of a rotation matrix (Shepperd's method)."""
    tr = r[0, 0] + r[1, 1] + r[2, 2]
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = ((r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, 0.25 * s)
    else:
        i = int(np.argmax([r[0, 0], r[1, 1], r[2, 2]]))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(1.0 + r[i, i] - r[j, j] - r[k, k])
        v = [0.0, 0.0, 0.0]
        v[i], v[j], v[k] = 0.25 * s, (r[j, i] + r[i, j]) / s, (r[k, i] + r[i, k]) / s
        q = (v[0], v[1], v[2], (r[k, j] - r[j, k]) / s)
    n = math.sqrt(sum(c * c for c in q))
    return tuple(c / n for c in q)  # type: ignore[return-value]


def tool_frame(z_axis: Sequence[float], x_axis: Sequence[float]) -> tuple[float, float, float, float]:
    """Quaternion of a tool frame with the given z (approach) and x axes."""
    z, x = np.asarray(z_axis, float), np.asarray(x_axis, float)
    return quat_from_matrix(np.column_stack([x, np.cross(z, x), z]))


def place_orientations(arm: int) -> list[tuple[float, float, float, float]]:
    """Candidate TCP orientations at the build plane: approach along ±y, four rolls about the tool axis."""
    z = (0.0, 1.0, 0.0) if arm == 0 else (0.0, -1.0, 0.0)
    rolls = ((0, 0, -1), (1, 0, 0), (-1, 0, 0), (0, 0, 1))  # tool x down first: the arm's natural wrist pose
    return [tool_frame(z, x) for x in rolls]


def pick_orientations(n: int = 4) -> list[tuple[float, float, float, float]]:
    """Candidate TCP orientations at a pick station: pointing down, ``n`` yaws (the cup is symmetric)."""
    return [tool_frame((0, 0, -1), (math.cos(a), math.sin(a), 0)) for a in np.arange(n) * 2 * math.pi / n]


@dataclass
class MoveStats:
    """Book-keeping of one arm's moves for the report."""

    planner_s: float = 0.0
    plans: int = 0
    backend: str = ""
    waypoints: int = 0
    sim_s: float = 0.0


class ArmMotion:
    """Plans in ``cell.plan`` and executes in ``cell.sim`` for arm ``arm``.

    :param joint_speed: joint speed used to time executed moves (rad/s, max-norm)
    :param on_state: called after each executed path state (frame capture)
    :param plan_checks: collision checks per planning attempt (see :class:`FabricationSettings`)
    """

    def __init__(
        self,
        cell: Cell,
        arm: int,
        backend: str = "auto",
        plan_time: float = 60.0,
        seed: int = 0,
        joint_speed: float = 1.0,
        on_state: Callable[[], None] | None = None,
        plan_checks: int | None = None,
    ) -> None:
        self.cell, self.arm = cell, arm
        self.plan_checks = plan_checks  # the planners' budget per attempt (None: plan_time alone)
        self.robot, self.plan_robot = cell.robots["sim"][arm], cell.robots["plan"][arm]
        self.ik = IKSolver(cell.plan, self.plan_robot, seed=seed + 17 * arm)
        self.suction = Suction(cell.sim, self.robot)
        cell.before_step.append(self.suction.apply)
        self.backend, self.plan_time, self.seed = backend, plan_time, seed + 101 * arm
        self.joint_speed, self.on_state = joint_speed, on_state
        self.q = np.array(HOME_Q)
        self.lower, self.upper = joint_limits()
        self.pairs = self_collision_pairs(cell.plan, self.plan_robot)
        self.carried: int | None = None  # order of the block carried in the planning client
        self.stats = MoveStats()

    def checker(self, safety: float = 0.005, ignore: Sequence[int] = ()) -> CollisionChecker:
        """A validity checker against everything in the planning world except the ignored orders."""
        c = self.cell
        blocks = c.blocks["plan"]
        obstacles = c.static["plan"] + [c.robots["plan"][1 - self.arm]]
        obstacles += [b for o, b in blocks.items() if o != self.carried and o not in ignore]
        chk = CollisionChecker(c.plan, self.plan_robot, obstacles, safety=safety, self_pairs=self.pairs)
        if self.carried is not None:
            assert self.suction.tcp_to_block is not None  # carried is set after the grasp and cleared at the release
            chk.attach(blocks[self.carried], self.suction.tcp_to_block)
        return chk

    def line(self, start_q: np.ndarray, goal: Pose, chk: CollisionChecker, step: float = 0.01) -> list[np.ndarray]:
        """Joint path moving the TCP on a straight line to ``goal`` (IK seeded point by point)."""
        set_joints(self.cell.plan, self.plan_robot, start_q)
        p0 = np.array(tcp_pose(self.cell.plan, self.plan_robot)[0])
        p1 = np.array(goal[0])
        n = max(1, int(math.ceil(np.linalg.norm(p1 - p0) / step)))  # noqa: RUF046
        path, q = [np.asarray(start_q, float)], np.asarray(start_q, float)
        for k in range(1, n + 1):
            target = tuple(p0 + (p1 - p0) * k / n)
            res = self.ik.solve(target, goal[1], seed_q=q, valid=chk.is_valid, restarts=0)
            if res is None or np.max(np.abs(res.q - q)) > 0.35:
                raise PlanningError(f"arm {self.arm}: straight tool line blocked at {np.round(target, 3).tolist()}")
            q = res.q
            path.append(q)
        return densify(path, 0.01)

    def approach_path(self, goal: Pose, distance: float, chk: CollisionChecker) -> list[np.ndarray]:
        """Straight approach ending at ``goal`` from ``distance`` back along the tool axis.

        Solved backwards from an IK answer at the goal (seeded from the home pose, which keeps
        the elbow-up, unflipped wrist branch), so the approach always ends exactly on the goal.
        """
        res = self.ik.solve(goal[0], goal[1], seed_q=HOME_Q, valid=chk.is_valid)
        if res is None:
            raise PlanningError(f"arm {self.arm}: no collision-free IK at {np.round(goal[0], 3).tolist()}")
        z = np.array(self.cell.plan.getMatrixFromQuaternion(goal[1])).reshape(3, 3)[:, 2]
        back = (tuple(np.asarray(goal[0]) - distance * z), tuple(goal[1]))
        return self.line(res.q, back, chk)[::-1]

    def transit(self, goal_q: np.ndarray, chk: CollisionChecker) -> list[np.ndarray]:
        """Collision-free joint path from the current configuration (RRT-Connect)."""
        res = plan_path(
            self.q,
            goal_q,
            chk.is_valid,
            self.lower,
            self.upper,
            backend=self.backend,
            time_limit=self.plan_time,
            seed=self.seed + self.stats.plans,
            max_checks=self.plan_checks,
        )
        self.stats.plans += 1
        self.stats.planner_s += res.time_s
        self.stats.backend = res.backend
        return res.path

    def execute(self, path: Sequence[np.ndarray]) -> None:
        """Replay ``path`` in the stepped client, timing each state by the joint speed."""
        c = self.cell
        steps_per_rad = 1.0 / (self.joint_speed * c.dt)
        prev = self.q
        for q in path:
            set_joints(c.sim, self.robot, q)
            c.hold_joints(self.robot, q)
            self.suction.carry()
            n = max(1, int(math.ceil(float(np.max(np.abs(q - prev))) * steps_per_rad)))  # noqa: RUF046
            for _ in range(n):
                c.step_once()
            self.stats.sim_s += n * c.dt
            prev = q
            if self.on_state is not None:
                self.on_state()
        self.q = np.asarray(path[-1], float)
        self.stats.waypoints += len(path)
        c.sync_plan()
