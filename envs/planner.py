"""Exact planner: the fewest-block assembly sequence that satisfies an environment's rules.

Iterative deepening on the number of blocks, depth-first inside each bound, over the same
:class:`~sb3_span.envs.task.SpanTask` the environments use (alternating arms, the release check at every
step, the support rule, the success test), with

* an admissible bound from a **lattice relaxation** (:mod:`~sb3_span.envs.lattice_relaxation`): every
  placement that fits the empty grid (grounds only) is a node of a graph, and two placements are joined
  when they share a side without overlapping. Linking the two sides needs at least as many more blocks as
  the shortest path in that graph between the placements that touch one side and those that touch the
  other (a path ignores stability and the blocks already there, so it never overestimates). With
  ``support="last"`` the path must start at the last block; with ``support="any"`` at any piece of either
  side;
* children pruned *before* they are played: a child whose bound exceeds the budget left is never applied,
  so it costs no LP; children that land the same block at the same place (different sides against
  different supports) are played once;
* duplicate-state detection through a canonical key (the free blocks, the block each arm holds), with the
  largest budget each state was explored with; a child already explored with at least its budget is
  skipped before it is played;
* the release check is shared by all children of a state (the acting arm lets go before it places), so a
  state whose release collapses is abandoned after one LP; and a child's own release (the other arm
  letting go while the new block is held) is probed on the LP model alone, before the child is played:
  most children die there, and they cost one LP instead of a full step and its undo;
* stability verdicts are cached by the canonical key of the configuration (blocks, held blocks), so a
  configuration reached again, in a later bound or by another order, costs no LP;
* children ordered by their bound, then lowest first.

Among minimum-block designs (up to ``max_solutions`` of them) the secondary objective is the largest
stability margin :math:`\\lambda^*` of the final structure, then the largest minimum margin over the
construction steps (holds as in the env). Every returned design is replayed on the task without the
verdict cache before it is reported (:mod:`~sb3_span.envs.plan_result`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from sb3_span.envs import lattice as lt
from sb3_span.envs.assembly import Assembly, max_gap
from sb3_span.envs.constants import SUCCESS
from sb3_span.envs.lattice_relaxation import UNREACHABLE, LatticeRelaxation
from sb3_span.envs.plan_result import PlanResult, record_best_design
from sb3_span.envs.registration import ENV_IDS, check_kwarg_names
from sb3_span.envs.stability import Verdict
from sb3_span.envs.task import SpanTask

#: Env keyword arguments that do not change the rules (accepted by :func:`plan` and ignored).
ENV_ONLY_KWARGS = ("render_mode", "invalid_action", "compute_margin")
#: how often (in search nodes) :attr:`Planner.on_nodes` hears of the search (progress bars)
TICK_EVERY = 100


class _Stop(Exception):
    pass


class Planner:
    """Complete search over a :class:`~sb3_span.envs.task.SpanTask` (see the module docstring).

    :param time_limit: seconds per :meth:`plan` call (the search stops and reports ``"time_limit"``)
    :param node_limit: search states per :meth:`plan` call (``"node_limit"``)
    :param max_solutions: minimum-block designs collected for the margin tie-break
    """

    def __init__(self, task: SpanTask, time_limit: float = 60.0, node_limit: int = 2_000_000, max_solutions: int = 20):
        if (
            isinstance(time_limit, bool)
            or not isinstance(time_limit, (int, float, np.number))
            or not time_limit > 0
            or not math.isfinite(time_limit)
        ):  # an infinite limit would never stop a search that finds nothing
            raise ValueError(f"time_limit={time_limit!r} is not allowed; allowed: a finite number of seconds > 0")
        for name, v in (("node_limit", node_limit), ("max_solutions", max_solutions)):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"{name}={v!r} must be an integer >= 1")
        self.task = task
        self.time_limit, self.node_limit, self.max_solutions = float(time_limit), int(node_limit), int(max_solutions)
        self._relax: dict[int, LatticeRelaxation] = {}
        self.on_nodes: Callable[..., None] | None = None  # called with the node count every TICK_EVERY nodes

    # ------------------------------------------------------------------ entry point
    def plan(self, gap: int, max_blocks: int | None = None) -> PlanResult:
        """Fewest-block design for ``gap`` with at most ``max_blocks`` blocks (default: the task's ``max_steps``)."""
        task = self.task
        if isinstance(gap, bool) or not isinstance(gap, (int, np.integer)) or not 1 <= gap <= max_gap(task.n_cols):
            raise ValueError(
                f"gap={gap!r} does not fit a grid of {task.n_cols} columns; allowed: integers 1..{max_gap(task.n_cols)}"
            )
        limit = task.max_steps if max_blocks is None else max_blocks
        if isinstance(limit, bool) or not isinstance(limit, (int, np.integer)) or limit < 1:
            raise ValueError(f"max_blocks={max_blocks!r} must be an integer >= 1")
        gap, limit = int(gap), min(int(limit), task.max_steps)
        task.reset(gap)
        self._t0, self.nodes, self._lp0 = time.perf_counter(), 0, _solves(task)
        cpu0 = time.process_time()
        relax = self._relax.get(gap)
        if relax is None:
            relax = self._relax[gap] = LatticeRelaxation(task)
        self.relax = relax
        self._target = None
        if task.support == "last":  # the chain grows from the start base's block towards the other base
            self._target = relax.bfs(relax.touch_base[0 if task.start == "right" else 1], task.max_steps + 1)
        result = PlanResult(gap=gap, found=False, proven=False, n_blocks=None)
        self._pids: list[int] = []  # placement id of each block, in placement order
        self._verdicts: dict[tuple, Verdict] = {}
        self._geo: dict[int, tuple] = {}
        self._solutions: list[list[int]] = []
        root = self._root_bound(limit)
        start_bound = root if root < UNREACHABLE else limit + 1
        bound = result.lower_bound = start_bound
        self._install_cache()
        try:
            for bound in range(start_bound, limit + 1):
                self._seen: dict[tuple, int] = {}
                self._search(bound, [], None)
                if self._solutions:
                    break
                result.lower_bound = bound + 1  # every design with <= bound blocks refuted
            result.proven = True
        except _Stop as stop:
            result.stop_reason = str(stop)
        finally:
            self._remove_cache()
        if self._solutions:
            record_best_design(result, task, self._solutions, bound)
            result.proven = result.proven and result.found
            result.first_design_s = self._first_s
        result.nodes, result.lp_calls = self.nodes, _solves(task) - self._lp0
        result.wall_s = time.perf_counter() - self._t0
        result.cpu_s = time.process_time() - cpu0
        task.reset(gap)
        return result

    # ------------------------------------------------------------------ bounds
    def _root_bound(self, limit: int) -> int:
        relax, task = self.relax, self.task
        if task.support == "last":
            start = 1 if task.start == "right" else 0
            assert self._target is not None  # set by plan() when support == "last"
            d = self._target[relax.touch_base[start]]
        else:
            d = relax.bfs(relax.touch_base[0], limit + 1)[relax.touch_base[1]]
        return 1 + int(d.min()) if len(d) and d.min() < UNREACHABLE else UNREACHABLE

    def _any_bounds(self, budget: int) -> tuple[int, np.ndarray, np.ndarray] | None:
        """Support "any": (bound of this state, path lengths to the left / right side's touching placements)."""
        task, relax = self.task, self.relax
        comp = task.assembly.structure.components()
        if comp[0] == comp[1]:
            return None
        sides = []
        for root in (comp[0], comp[1]):
            near = relax.touch_base[0].copy() if root == comp[0] else relax.touch_base[1].copy()
            near |= relax.neighbours([self._pids[i - 2] for i in range(2, len(comp)) if comp[i] == root])
            sides.append(near)
        d_left = relax.bfs(sides[0], budget)
        d_right = relax.bfs(sides[1], budget)
        reach = d_left[sides[1]]
        node = 1 + int(reach.min()) if len(reach) and reach.min() < UNREACHABLE else UNREACHABLE
        return node, np.where(sides[0], 0, d_left), np.where(sides[1], 0, d_right)

    # ------------------------------------------------------------------ search
    def _state_key(self) -> tuple:
        held = self.task.assembly.held
        h = tuple(self._pids[held[a] - 2] if a in held else -1 for a in (0, 1))
        return frozenset(self._pids) - set(h), h[0], h[1]

    def _search(self, budget: int, path: list[int], key: tuple | None) -> None:
        self._tick()
        key = self._state_key() if key is None else key
        if self._seen.get(key, -1) >= budget:
            return
        self._seen[key] = budget
        asm = self.task.assembly
        arm = self.task.acting_arm
        prev = asm.held.get(arm)
        if prev is not None and not self._stands(arm):  # every child releases this block first
            self._seen[key] = UNREACHABLE
            return
        children = self._children(budget, key, arm, prev)
        if not children:
            return
        if budget > 1 and (1 - arm) in asm.held:
            children = self._probe_children(arm, children)
        self._expand(budget, path, arm, children)

    def _tick(self) -> None:
        """Count a node; stop the search at its node or time limit."""
        self.nodes += 1
        if self.on_nodes is not None and self.nodes % TICK_EVERY == 0:
            self.on_nodes(self.nodes)
        if self.nodes > self.node_limit:
            raise _Stop("node_limit")
        if time.perf_counter() - self._t0 > self.time_limit:
            raise _Stop("time_limit")

    def _children(self, budget: int, key: tuple, arm: int, prev: int | None) -> list[tuple[int, int, tuple, bool]]:
        """The placements worth trying with ``budget`` blocks left, best bound first: (piece id, sub-action,
        child state key, whether the child still needs more blocks)."""
        subs = np.flatnonzero(self.task.placement_mask())
        if not len(subs):
            return []
        pids = self._child_pids(subs)
        pids, first = np.unique(pids, return_index=True)  # same block at the same place: one child
        subs = subs[first]
        rem = self._remaining(pids, budget)
        if rem is None:
            return []
        keep = np.flatnonzero(rem <= budget - 1)
        if not len(keep):
            return []
        order = keep[np.lexsort((self.relax.height[pids[keep]], rem[keep]))]
        free, h0, h1 = key
        free_after = free | {self._pids[prev - 2]} if prev is not None else free
        children = []
        for j in order:
            pid = int(pids[j])
            child = (free_after, pid, h1) if arm == 0 else (free_after, h0, pid)
            if self._seen.get(child, -1) < budget - 1:
                children.append((pid, int(subs[j]), child, bool(rem[j] > 0)))
        return children

    def _remaining(self, pids: np.ndarray, budget: int) -> np.ndarray | None:
        """Lower bound of the blocks still needed after placing each of ``pids``; None when even the node's
        bound exceeds ``budget``."""
        if self.task.support == "last":
            assert self._target is not None  # set by plan() when support == "last"
            return self._target[pids]
        info = self._any_bounds(budget)
        if info is None:
            return np.zeros(len(pids), dtype=np.int64)
        node, d_left, d_right = info
        if node > budget:
            return None
        # a block joined to the right side still needs a path to the left side, and vice versa; one that
        # touches both links them
        on_right, on_left = d_right[pids] == 0, d_left[pids] == 0
        return np.where(on_right & on_left, 0, np.minimum(node, np.where(on_right, d_left[pids], d_right[pids])))

    def _expand(self, budget: int, path: list[int], arm: int, children: list[tuple[int, int, tuple, bool]]) -> None:
        """Play each child, record a success or search on below it, and take it back."""
        task = self.task
        for pid, sub, child, _ in children:
            self._pids.append(pid)
            out = task.apply({arm: sub})
            path.append(task.encoding.join(arm, sub))
            if out.termination == SUCCESS:
                if not self._solutions:
                    self._first_s = time.perf_counter() - self._t0
                self._solutions.append(list(path))
            elif not out.terminated and budget > 1:
                self._search(budget - 1, path, child)
            path.pop()
            task.undo(out)
            self._pids.pop()
            if len(self._solutions) >= self.max_solutions:
                return

    def _stands(self, arm: int) -> bool:
        """Does the structure stand once ``arm`` lets go of its block (the other arm's hold kept)?"""
        asm = self.task.assembly
        piece = asm.release(arm)
        assert piece is not None  # called only for an arm that holds a block
        stands = asm.check().stable is True
        asm.hold(arm, piece)
        return stands

    def _probe_children(self, arm: int, children: list) -> list:
        """Drop the children whose own first release would collapse, without playing them.

        A child's first move is the other arm letting go of its block while ``arm`` holds the new one, so
        its verdict is one LP on this structure plus the new block. The probe adds the block to the LP model
        alone (contacts read off the occupancy grid, as :class:`~sb3_span.envs.structure.Structure` does),
        solves, and removes it; the verdict goes into the cache, where the child finds it. Children that
        link the two sides are kept: they may succeed without a further release.
        """
        asm = self.task.assembly
        model, occ = asm.model, asm.structure.occ
        released = [asm.held[a] for a in (arm, 1 - arm) if a in asm.held]
        for piece in released:
            model.hold(piece, False)
        base = frozenset(self._pids)
        kept = []
        try:
            for item in children:
                pid, _, child, unlinked = item
                if not unlinked:
                    kept.append(item)
                    continue
                key = (base | {pid}, frozenset((pid,)))
                verdict = self._verdicts.get(key)
                if verdict is None:
                    weight, centroid, sides = self._geometry(pid)
                    contacts = [(int(occ[x, y, o]), e0, e1, n) for (x, y, o), e0, e1, n in sides if occ[x, y, o] >= 0]
                    idx = model.add_block(weight, centroid, contacts)
                    model.hold(idx, True)
                    verdict = self._verdicts[key] = model.check()
                    model.remove_last()
                if verdict.stable is True:
                    kept.append(item)
                else:
                    self._seen[child] = UNREACHABLE
        finally:
            for piece in released:
                model.hold(piece, True)
        return kept

    def _geometry(self, pid: int) -> tuple:
        """Weight, centroid and outer sides (neighbour cell on the grid, end points, normal into the block)."""
        geo = self._geo.get(pid)
        if geo is None:
            shape = self.task.shapes[int(self.relax.types[pid])]
            off = self.relax.offsets[pid]
            nb_rel, ends_rel, normals = shape.outer_sides
            nb = nb_rel + np.array([off[0], off[1], 0])
            ends = ends_rel + lt.to_real(off.astype(float))
            s = self.task.assembly.structure
            inside = lt.in_grid(nb, s.n_cols, s.n_rows)
            sides = [
                (tuple(int(v) for v in nb[h]), tuple(ends[h][0]), tuple(ends[h][1]), tuple(-normals[h]))
                for h in np.flatnonzero(inside)
            ]
            geo = self._geo[pid] = (shape.weight, shape.centroid() + lt.to_real(off.astype(float)), sides)
        return geo

    def _child_pids(self, subs: np.ndarray) -> np.ndarray:
        """Placement id of each legal sub-action (vectorised :meth:`SpanTask.placement`)."""
        task = self.task
        slot, t, k, i_sup, i_new = np.unravel_index(subs, task.sub_shape)
        piece = np.full(len(subs), task.last_piece) if task.support == "last" else slot
        targets = np.stack(task._targets)
        off = targets[piece, k, i_sup, :2] - task.encoding.side_cell[t, k, i_new]
        pids = self.relax.lookup(t, off)
        assert (pids >= 0).all(), "a legal placement is missing from the lattice relaxation"
        return pids

    # ------------------------------------------------------------------ LP verdict cache
    def _install_cache(self) -> None:
        self.task.assembly.verdict_cache = self._cached_verdict

    def _cached_verdict(self, asm: Assembly, solve: Callable[[], Verdict]) -> Verdict:
        """The verdict of the searched state, keyed by its placements and held placements (LPs shared across
        orders that reach the same state)."""
        n = len(asm.structure.pieces) - 2
        if n > len(self._pids):  # a block the search did not place (the task's own lookahead): no key for it
            return solve()
        key = (frozenset(self._pids[:n]), frozenset(self._pids[p - 2] for p in asm.held.values()))
        verdict = self._verdicts.get(key)
        if verdict is None:
            verdict = self._verdicts[key] = solve()
        return verdict

    def _remove_cache(self) -> None:
        self.task.assembly.verdict_cache = None


def _solves(task: SpanTask) -> int:
    return sum(a.model.n_solves for a, *_ in task._assemblies.values())


def make_task(env_id: str, **env_kwargs: Any) -> SpanTask:
    """The :class:`~sb3_span.envs.task.SpanTask` of a registered env id (kwargs override its defaults)."""
    if env_id not in ENV_IDS:
        raise ValueError(f"unknown env id {env_id!r}; allowed: {', '.join(ENV_IDS)}")
    kwargs = {**ENV_IDS[env_id], **{k: v for k, v in env_kwargs.items() if k not in ENV_ONLY_KWARGS}}
    check_kwarg_names(kwargs, ENV_ONLY_KWARGS)
    return SpanTask(**kwargs)


def plan(
    env_id: str,
    gap: int,
    max_blocks: int | None = None,
    time_limit: float = 60.0,
    node_limit: int = 2_000_000,
    max_solutions: int = 20,
    **env_kwargs: Any,
) -> PlanResult:
    """Fewest-block design for ``gap`` under the rules of a registered env id (kwargs override its defaults).

    :param env_id: a registered id (its grid, blocks, support rule, layout, LP settings and ``max_steps``)
    :param gap: any gap the grid holds (1..``n_cols - 2``), not only the id's training range
    :param max_blocks: block limit (default and cap: the env's ``max_steps``)
    :param time_limit: seconds; the search then stops with ``stop_reason="time_limit"``
    :param node_limit: search states; the search then stops with ``stop_reason="node_limit"``
    :param max_solutions: minimum-block designs compared for the margin tie-break
    :raises ValueError: unknown id or keyword, a gap the grid cannot hold, a limit < 1
    """
    task = make_task(env_id, **env_kwargs)
    if isinstance(gap, bool) or not isinstance(gap, (int, np.integer)) or not 1 <= gap <= max_gap(task.n_cols):
        raise ValueError(f"gap={gap!r} does not fit {env_id}'s grid; allowed: integers 1..{max_gap(task.n_cols)}")
    return Planner(task, time_limit, node_limit, max_solutions).plan(int(gap), max_blocks)
