"""What the exact planner reports: the result record, and the tie-break that picks the reported design.

Among the minimum-block designs the search collected, :func:`record_best_design` replays each on the task
with fresh LPs (no verdict cache) and keeps the one with the largest stability margin :math:`\\lambda^*` of
the final structure, then the largest minimum margin over the construction steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from sb3_span.envs.constants import SUCCESS
from sb3_span.envs.task import SpanTask


@dataclass
class PlanResult:
    """Outcome of :func:`~sb3_span.envs.planner.plan`.

    ``proven`` is True only when the search ran to completion: then ``n_blocks`` is the minimum (or, when
    nothing was found, no design exists within ``max_blocks``) and every minimum-block design the search
    enumerated (up to ``max_solutions``) was compared for the margin. When a time or node limit stops the
    search, ``proven`` is False and ``stop_reason`` says which limit; ``lower_bound`` still holds: every
    bound below it was searched completely, so no design has fewer blocks. A design found before the stop
    is returned (``found`` True); iterative deepening only finds designs at the current bound, so its
    ``n_blocks`` equals ``lower_bound`` (the minimum), but fewer designs were compared for the margin.
    """

    gap: int
    found: bool
    proven: bool
    n_blocks: int | None
    actions: list[int] = field(default_factory=list)  # centralised action numbers, replayable in the env
    margin: float | None = None  # lambda* of the final (freestanding) structure
    min_step_margin: float | None = None  # smallest lambda* over the construction steps, holds as in the env
    step_margins: list[float] = field(default_factory=list)  # lambda* after each step (inf: held or jammed)
    lower_bound: int = 1  # proven: no design with fewer blocks exists
    candidates: int = 0  # minimum-block designs compared for the margin
    first_design_s: float | None = None  # seconds until the first minimum-block design was found
    nodes: int = 0
    lp_calls: int = 0
    wall_s: float = 0.0
    cpu_s: float = 0.0  # process CPU time (wall_s also counts waiting for a shared CPU)
    stop_reason: str = "done"  # "done", "time_limit", "node_limit"
    structure: dict[str, Any] | None = None

    @property
    def optimal(self) -> bool:
        """A design was found and no design with fewer blocks exists (even if the tie-break was cut short)."""
        return self.found and self.n_blocks == self.lower_bound

    def summary(self) -> dict[str, Any]:
        """The scalar fields, times rounded to ms (one JSON line of ``sb3-span-plan``)."""
        keys = (
            "gap",
            "found",
            "proven",
            "n_blocks",
            "lower_bound",
            "margin",
            "min_step_margin",
            "candidates",
            "nodes",
            "lp_calls",
            "stop_reason",
        )
        d = {k: getattr(self, k) for k in keys}
        d["first_design_s"] = None if self.first_design_s is None else round(self.first_design_s, 3)
        d["wall_s"] = round(self.wall_s, 3)
        d["cpu_s"] = round(self.cpu_s, 3)
        return d


def record_best_design(result: PlanResult, task: SpanTask, solutions: list[list[int]], n_blocks: int) -> None:
    """Replay every design of ``solutions`` and record the best by margin in ``result`` (its final structure
    included); the task is left at the end of that design."""
    best, best_key = None, None
    for actions in solutions:
        scores = replay_margins(task, actions)
        if scores is None:  # pragma: no cover - a cached verdict disagreed with a fresh LP
            continue
        steps = [m for m in scores if m is not None]
        final, lowest = scores[-1], (min(steps) if steps else None)
        key = (_margin_key(final), _margin_key(lowest))
        if best_key is None or key > best_key:
            best, best_key = actions, key
            result.margin, result.min_step_margin, result.step_margins = final, lowest, steps
        result.candidates += 1
    if best is None:  # pragma: no cover
        return
    result.found, result.n_blocks, result.actions = True, n_blocks, best
    replay_margins(task, best)
    result.structure = task.assembly.export()


def replay_margins(task: SpanTask, actions: list[int]) -> list[float | None] | None:
    """Play a plan on the task (fresh LPs): the margin after each step, None if the plan fails."""
    task.reset(task.gap)
    margins = []
    out = None
    for a in actions:
        arm, sub = task.encoding.split(a)
        if not task.placement_mask()[sub] or arm != task.acting_arm:
            return None
        out = task.apply({arm: sub})
        if out.terminated and out.termination != SUCCESS:
            return None
        margins.append(task.margin())
    if out is None or out.termination != SUCCESS:
        return None
    return margins


def _margin_key(v: float | None) -> float:
    """A margin as a sort key (no margin sorts lowest)."""
    return -math.inf if v is None else v
