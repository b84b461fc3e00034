"""Joint-space RRT-Connect: OMPL's when ``ompl`` is installed, else our own.

Both back ends take the same validity callback (a
:class:`~sb3_span.envs.fabrication.collision.CollisionChecker`), return a path
of joint vectors from start to goal, and the result is shortcut, densified and
re-checked state by state before it is handed out, so a returned path is
collision free at ``resolution`` whatever back end produced it.

Their budget is a number of validity checks per attempt (``max_checks``), not seconds: a seeded search then
takes the same samples and returns the same path however loaded the machine is, so a build's seed gives the
same report. The wall-time limit stays as a safety stop only; a search that reaches it first depends on the
machine's speed again.
"""

from __future__ import annotations

import importlib.util
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from sb3_span.envs.fabrication.collision import densify

Valid = Callable[[np.ndarray], bool]
BACKENDS = ("auto", "ompl", "rrt")


class PlanningError(RuntimeError):
    """No collision-free path was found within the budget."""


class _CountedValid:
    """A validity callback that counts its calls, and says when a budget of them is spent."""

    def __init__(self, valid: Valid, budget: int | None) -> None:
        self.valid, self.budget, self.calls = valid, budget, 0

    def __call__(self, q: np.ndarray) -> bool:
        self.calls += 1
        return bool(self.valid(q))

    def spent(self) -> bool:
        return self.budget is not None and self.calls >= self.budget


@dataclass(frozen=True)
class JointPath:
    """A checked path: ``path`` densified to ``resolution``; ``time_s`` wall time of the search."""

    path: list[np.ndarray]
    backend: str
    time_s: float
    n_waypoints: int


def ompl_available() -> bool:
    """True when the optional ``ompl`` package can be imported."""
    return importlib.util.find_spec("ompl") is not None


def resolve_backend(backend: str) -> str:
    """Map ``"auto"`` to ``"ompl"`` or ``"rrt"`` and check the name."""
    if backend not in BACKENDS:
        raise ValueError(f"planner {backend!r} is not allowed; use one of {list(BACKENDS)}")
    if backend == "auto":
        return "ompl" if ompl_available() else "rrt"
    if backend == "ompl" and not ompl_available():
        raise ValueError("planner 'ompl' needs the optional package ompl (pip install ompl); use 'rrt'")
    return backend


def _edge_valid(a: np.ndarray, b: np.ndarray, valid: Valid, step: float) -> bool:
    return all(valid(q) for q in densify([a, b], step)[1:])


class RRTConnect:
    """Bidirectional RRT (Kuffner and LaValle 2000) in joint space.

    :param lower: joint lower limits (rad)
    :param upper: joint upper limits (rad)
    :param step: tree extension length (rad, max-norm)
    :param edge_resolution: collision-check spacing along edges (rad)
    """

    def __init__(
        self,
        lower: Sequence[float] | np.ndarray,
        upper: Sequence[float] | np.ndarray,
        step: float = 0.3,
        edge_resolution: float = 0.02,
        seed: int = 0,
    ) -> None:
        self.lower, self.upper = np.asarray(lower, float), np.asarray(upper, float)
        self.step, self.res = step, edge_resolution
        self.rng = np.random.default_rng(seed)

    def solve(
        self, start: np.ndarray, goal: np.ndarray, valid: Valid, time_limit: float, max_checks: int | None = None
    ) -> list[np.ndarray] | None:
        """A path from start to goal, or None when ``max_checks`` validity checks are spent (no new sample is
        drawn after that) or, first, ``time_limit`` seconds have passed."""
        counted = _CountedValid(valid, max_checks)
        valid = counted
        if _edge_valid(start, goal, valid, self.res):
            return [start, goal]
        trees = ([start], [-1]), ([goal], [-1])
        deadline = time.perf_counter() + time_limit
        swap = False
        while not counted.spent() and time.perf_counter() < deadline:
            a, b = (trees[1], trees[0]) if swap else trees
            sample = self.rng.uniform(self.lower, self.upper)
            new = self._extend(a, sample, valid)
            if new is not None and self._connect(b, a[0][new], valid):
                pa, pb = self._trace(a, new), self._trace(b, len(b[0]) - 1)
                path = pa + pb[::-1]
                return path[::-1] if swap else path
            swap = not swap
        return None

    def _extend(self, tree: tuple[list, list], target: np.ndarray, valid: Valid) -> int | None:
        nodes, parents = tree
        near = int(np.argmin([np.max(np.abs(n - target)) for n in nodes]))
        delta = target - nodes[near]
        dist = np.max(np.abs(delta))
        new = target if dist <= self.step else nodes[near] + delta * (self.step / dist)
        if not _edge_valid(nodes[near], new, valid, self.res):
            return None
        nodes.append(new)
        parents.append(near)
        return len(nodes) - 1

    def _connect(self, tree: tuple[list, list], target: np.ndarray, valid: Valid) -> bool:
        while True:
            before = len(tree[0])
            idx = self._extend(tree, target, valid)
            if idx is None:
                return False
            if np.max(np.abs(tree[0][idx] - target)) < 1e-9:
                return True
            if len(tree[0]) == before:
                return False

    @staticmethod
    def _trace(tree: tuple[list, list], idx: int) -> list[np.ndarray]:
        nodes, parents = tree
        out = []
        while idx != -1:
            out.append(nodes[idx])
            idx = parents[idx]
        return out[::-1]


#: Whether OMPL's process-wide generator was seeded (OMPL seeds once per process, before its first planner).
_OMPL_SEEDED = False


def seed_ompl(seed: int) -> bool:
    """Seed OMPL's process-wide random generator with ``seed``; it can be seeded once per process only.

    :return: True when it was seeded now, so this build's OMPL plans follow ``seed``; False when an earlier build
        of the process seeded it (its plans continue that sequence, whatever ``seed`` is): a build is reproducible
        by its seed only as the first of its process, which is why
        :func:`~sb3_span.envs.fabrication.repeats.repeat_builds` gives each build a process
    """
    global _OMPL_SEEDED
    if _OMPL_SEEDED:
        return False
    from ompl import util as ou

    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    ou.RNG.setSeed(int(seed))
    _OMPL_SEEDED = True
    return True


def _ompl_solve(
    start: np.ndarray,
    goal: np.ndarray,
    valid: Valid,
    lower: np.ndarray,
    upper: np.ndarray,
    time_limit: float,
    resolution: float,
    max_checks: int | None = None,
) -> list[np.ndarray] | None:
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    n = len(start)
    space = ob.RealVectorStateSpace(n)
    bounds = ob.RealVectorBounds(n)
    for i in range(n):
        bounds.setLow(i, float(lower[i]))
        bounds.setHigh(i, float(upper[i]))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    counted = _CountedValid(valid, max_checks)
    ss.setStateValidityChecker(lambda s: counted(np.array([s[i] for i in range(n)])))
    si = ss.getSpaceInformation()
    # OMPL's resolution is a fraction of the space's extent (√Σ range² ≈ 15 rad for the GoFa)
    si.setStateValidityCheckingResolution(resolution / space.getMaximumExtent())
    s0, s1 = space.allocState(), space.allocState()
    for i in range(n):  # element-wise: copyFromReals segfaults in ompl 2.0.1
        s0[i], s1[i] = float(start[i]), float(goal[i])
    ss.setStartAndGoalStates(s0, s1)
    ss.setPlanner(og.RRTConnect(si))
    # OMPL asks the condition between its iterations: the check budget (deterministic, with OMPL seeded) or the
    # wall-time safety stop, whichever comes first
    done = ob.plannerOrTerminationCondition(
        ob.timedPlannerTerminationCondition(time_limit), ob.PlannerTerminationCondition(counted.spent)
    )
    if not ss.solve(done) or not ss.haveExactSolutionPath():
        return None
    # OMPL's simplifySolution spends thousands of checks on smoothing; our shortcut pass is enough
    sol = ss.getSolutionPath()
    return [np.array([sol.getState(k)[i] for i in range(n)]) for k in range(sol.getStateCount())]


def shortcut(
    path: list[np.ndarray], valid: Valid, rng: np.random.Generator, tries: int = 40, step: float = 0.02
) -> list[np.ndarray]:
    """Random shortcutting: replace a sub-path by a straight segment when that segment is valid."""
    path = list(path)
    for _ in range(tries):
        if len(path) < 3:
            break
        i, j = sorted(rng.choice(len(path), 2, replace=False))
        if j - i < 2:
            continue
        if _edge_valid(path[i], path[j], valid, step):
            path = path[: i + 1] + path[j:]
    return path


def plan_path(
    start: Sequence[float] | np.ndarray,
    goal: Sequence[float] | np.ndarray,
    valid: Valid,
    lower: Sequence[float] | np.ndarray,
    upper: Sequence[float] | np.ndarray,
    backend: str = "auto",
    time_limit: float = 5.0,
    resolution: float = 0.01,
    seed: int = 0,
    attempts: int = 3,
    max_checks: int | None = None,
) -> JointPath:
    """Plan a collision-free joint path; the densified result is checked state by state.

    :param backend: ``"ompl"`` (OMPL RRTConnect), ``"rrt"`` (ours) or ``"auto"`` (OMPL when installed)
    :param time_limit: seconds per attempt: the safety stop (see the module's docstring)
    :param resolution: max joint step (rad) of the returned path, every state of which is valid
    :param max_checks: validity checks per attempt, the budget that makes a seeded search reproducible (None:
        the time limit alone, as before)
    :raises PlanningError: when start or goal is invalid or no path is found
    """
    name = resolve_backend(backend)
    q0, q1 = np.asarray(start, float), np.asarray(goal, float)
    lo, hi = np.asarray(lower, float), np.asarray(upper, float)
    for label, q in (("start", q0), ("goal", q1)):
        if not valid(q):
            raise PlanningError(f"{label} configuration {np.round(q, 3).tolist()} is in collision")
    rng = np.random.default_rng(seed)
    t0 = time.perf_counter()
    for attempt in range(attempts):
        if name == "ompl":
            raw = _ompl_solve(q0, q1, valid, lo, hi, time_limit, 2 * resolution, max_checks)
        else:
            raw = RRTConnect(lo, hi, seed=seed + attempt).solve(q0, q1, valid, time_limit, max_checks)
        if raw is None:
            continue
        dense = densify(shortcut(raw, valid, rng, step=resolution), resolution)
        if all(valid(q) for q in dense):
            return JointPath(dense, name, time.perf_counter() - t0, len(dense))
    budget = f"{max_checks} checks or {time_limit:.1f} s" if max_checks is not None else f"{time_limit:.1f} s"
    raise PlanningError(f"{name} found no collision-free path in {attempts} x {budget}")
