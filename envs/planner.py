"""Exact planner: the fewest-block assembly sequence that satisfies an environment's rules.

Iterative deepening on the number of blocks, depth-first inside each bound, over the same
:class:`~sb3_span.envs.task.SpanTask` the environments use (alternating arms, the release check at every
step, the support rule), with

* an admissible bound: a block can shrink the free distance between the two sides by at most its diameter,
  so at least ``ceil(distance / diameter)`` more blocks are needed;
* duplicate-state detection through a canonical key (blocks, holds, whose turn, and the support of the
  next placement), remembering the largest remaining budget each state was explored with;
* children ordered by the distance they leave (closest first), so the first solution comes early.

Among minimum-block designs the secondary objective is the largest stability margin of the final
structure (up to ``max_solutions`` designs are compared).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sb3_span.envs import lattice as lt
from sb3_span.envs.constants import SUCCESS
from sb3_span.envs.task import SpanTask


@dataclass
class PlanResult:
    """Outcome of :func:`plan`."""

    gap: int
    found: bool
    proven: bool  # True: no design with fewer blocks exists (and, if not found, none within max_blocks)
    n_blocks: int | None
    actions: list[int] = field(default_factory=list)  # centralised action numbers, replayable in the env
    margin: float | None = None
    nodes: int = 0
    lp_calls: int = 0
    wall_s: float = 0.0
    stop_reason: str = "done"  # "done", "time_limit", "node_limit"
    structure: dict[str, Any] | None = None

    def summary(self) -> dict[str, Any]:
        d = {k: getattr(self, k) for k in ("gap", "found", "proven", "n_blocks", "margin", "nodes", "lp_calls", "stop_reason")}
        d["wall_s"] = round(self.wall_s, 3)
        return d


class _Stop(Exception):
    pass


class Planner:
    """Complete search over a :class:`~sb3_span.envs.task.SpanTask` (see the module docstring)."""

    def __init__(self, task: SpanTask, time_limit: float = 60.0, node_limit: int = 2_000_000, max_solutions: int = 20):
        for name, v in (("time_limit", time_limit), ("node_limit", node_limit), ("max_solutions", max_solutions)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
                raise ValueError(f"{name}={v!r} must be a positive number")
        self.task = task
        self.time_limit, self.node_limit, self.max_solutions = float(time_limit), int(node_limit), int(max_solutions)
        self.diameter = max(_diameter(s) for s in task.shapes)
        self._vertices = [lt.to_real(s.vertex_array.astype(float)) for s in task.shapes]

    def plan(self, gap: int, max_blocks: int | None = None) -> PlanResult:
        task = self.task
        limit = task.max_steps if max_blocks is None else max_blocks
        if isinstance(limit, bool) or not isinstance(limit, (int, np.integer)) or limit < 1:
            raise ValueError(f"max_blocks={max_blocks!r} must be an integer >= 1")
        limit = min(int(limit), task.max_steps)
        task.reset(gap)
        self._t0, self.nodes, self._lp0 = time.perf_counter(), 0, _solves(task)
        result = PlanResult(gap=gap, found=False, proven=False, n_blocks=None)
        try:
            for bound in range(max(1, self._lower_bound()), limit + 1):
                self._seen: dict[tuple, int] = {}
                self._solutions: list[list[int]] = []
                self._search(bound, [])
                if self._solutions:
                    self._finish(result, bound, proven=True)
                    break
            else:
                result.proven = True  # exhausted every bound up to the limit
        except _Stop as stop:
            result.stop_reason = str(stop)
            if self._solutions:
                self._finish(result, len(self._solutions[0]), proven=True)  # optimal depth, fewer compared
        result.nodes, result.lp_calls = self.nodes, _solves(task) - self._lp0
        result.wall_s = time.perf_counter() - self._t0
        task.reset(gap)
        return result

    # ------------------------------------------------------------------ search
    def _search(self, budget: int, path: list[int]) -> None:
        self.nodes += 1
        if self.nodes > self.node_limit:
            raise _Stop("node_limit")
        if time.perf_counter() - self._t0 > self.time_limit:
            raise _Stop("time_limit")
        if self._lower_bound() > budget:
            return
        key = self._key()
        if self._seen.get(key, -1) >= budget:
            return
        self._seen[key] = budget
        task = self.task
        arm = task.acting_arm
        children = []
        comp = task.asm.structure.components()
        for sub in np.flatnonzero(task.placement_mask()):
            children.append((self._distance_after(int(sub), comp), int(sub)))
        for _, sub in sorted(children):
            out = task.apply({arm: sub})
            action = arm * task.n_sub + sub
            if out.termination == SUCCESS:
                self._solutions.append(path + [action])
                stop = len(self._solutions) >= self.max_solutions
            elif not out.terminated and budget > 1:
                self._search(budget - 1, path + [action])
                stop = len(self._solutions) >= self.max_solutions
            else:
                stop = False
            task.undo(out)
            if stop:
                return

    def _lower_bound(self) -> int:
        asm = self.task.asm
        if asm.linked():
            return 0
        return max(1, math.ceil(asm.free_distance() / self.diameter - 1e-9))

    def _distance_after(self, sub: int, comp: np.ndarray) -> float:
        """Free distance after a placement, from geometry alone (ordering heuristic: no LP work)."""
        task = self.task
        s = task.asm.structure
        t, off = task.placement(sub)
        root = comp[task.slot_piece(task.decode_sub(sub)[0])]
        if comp[0] == comp[1] or root not in (comp[0], comp[1]):
            return task.asm.free_distance()
        other = comp[1] if root == comp[0] else comp[0]
        pts = self._vertices[t] + lt.to_real(np.array(off, dtype=float))
        far = np.concatenate([p.vertices_real for i, p in enumerate(s.pieces) if comp[i] == other])
        return min(task.asm.free_distance(), float(np.sqrt(((pts[:, None] - far[None]) ** 2).sum(-1)).min()))

    def _key(self) -> tuple:
        task = self.task
        s = task.asm.structure
        held = {piece: arm for arm, piece in task.asm.held.items()}
        blocks = frozenset((p.shape.name, p.offset, held.get(i, -1)) for i, p in enumerate(s.pieces) if not p.is_ground)
        last = s.pieces[task.last_piece]
        return blocks, task.acting_arm, (last.shape.name, last.offset) if task.support == "last" else None

    def _finish(self, result: PlanResult, n_blocks: int, proven: bool) -> None:
        best, best_margin = None, -math.inf
        for actions in self._solutions:
            margin = self._replay_margin(actions)
            if margin > best_margin:
                best, best_margin = actions, margin
        result.found, result.proven, result.n_blocks = True, proven and result.stop_reason == "done", n_blocks
        result.actions, result.margin = best, (None if best_margin == -math.inf else best_margin)
        self._replay(best)
        result.structure = self.task.asm.export()

    def _replay(self, actions: list[int]) -> None:
        task = self.task
        task.reset(task.gap)
        for a in actions:
            arm, sub = divmod(a, task.n_sub)
            task.apply({arm: sub})

    def _replay_margin(self, actions: list[int]) -> float:
        self._replay(actions)
        m = self.task.margin()
        return -math.inf if m is None else m


def _solves(task: SpanTask) -> int:
    return sum(a.model.n_solves for a, *_ in task._assemblies.values())


def _diameter(shape) -> float:
    v = lt.to_real(np.array(shape.boundary(), dtype=float))
    return float(np.sqrt(((v[:, None] - v[None]) ** 2).sum(-1)).max())


def plan(env_id: str, gap: int, max_blocks: int | None = None, time_limit: float = 60.0, node_limit: int = 2_000_000,
         max_solutions: int = 20, **env_kwargs: Any) -> PlanResult:
    """Fewest-block design for ``gap`` under the rules of a registered env id (kwargs override its defaults)."""
    from sb3_span.envs.registration import ENV_IDS

    if env_id not in ENV_IDS:
        raise ValueError(f"unknown env id {env_id!r}; allowed: {', '.join(ENV_IDS)}")
    kwargs = {**ENV_IDS[env_id], **env_kwargs}
    task = SpanTask(**kwargs)
    from sb3_span.envs.assembly import max_gap

    if isinstance(gap, bool) or not isinstance(gap, (int, np.integer)) or not 1 <= gap <= max_gap(task.n_cols):
        raise ValueError(f"gap={gap!r} does not fit {env_id}'s grid; allowed: integers 1..{max_gap(task.n_cols)}")
    return Planner(task, time_limit, node_limit, max_solutions).plan(int(gap), max_blocks)
