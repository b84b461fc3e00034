"""Reward weights of the construction game, and the outcome of one step (its reward and how it ended)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

#: The largest reward weight in magnitude: a 40-step return of such weights stays far inside float32.
MAX_REWARD_WEIGHT = 1e6


@dataclass(frozen=True)
class Rewards:
    """Reward weights (defaults: the paper code's large configuration).

    ``closer_per_width`` and ``success_per_block`` are off (0) by default, so the paper's rules stay the
    default; together they make the objective material-aware. The paper's ``closer`` pays
    the same for every step that shrinks the free gap, so a design of many small steps (a high arch) collects
    more of it than a short one; ``closer_per_width`` pays per triangle width closed instead, the same total
    for every design of a gap (potential-based shaping), and ``success_per_block`` lowers the success bonus by
    its size for each block in the finished design. Neither uses the planner's answer.
    """

    collapse: float = -2.0
    placement: float = -0.2
    closer: float = 0.4
    contact_side: float = 0.05
    success: float = 5.0
    closer_per_width: float = 0.0  # per triangle width the free gap shrinks (added to `closer`)
    success_per_block: float = 0.0  # added to `success` per block of the finished design (negative: a cost)
    dead_end: float = -2.0
    collision: float = -2.0  # decentralised env: both arms place overlapping blocks
    keep_holding: float = -0.1  # decentralised env: per arm that keeps holding instead of placing
    overloaded: float = -2.0  # live_load: a finished span that falls under a load case (instead of success)

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.number)) or not math.isfinite(v):
                raise ValueError(f"reward weight {f.name}={v!r} must be a finite number")
            if abs(float(v)) > MAX_REWARD_WEIGHT:  # returns of such weights overflow the critics' float32 targets
                raise ValueError(f"reward weight {f.name}={v!r} is not allowed; allowed: |weight| <= {MAX_REWARD_WEIGHT:g}")

    @classmethod
    def from_kwargs(cls, rewards: Rewards | dict[str, float] | None) -> Rewards:
        if rewards is None or isinstance(rewards, Rewards):
            return rewards or cls()
        if not isinstance(rewards, dict):
            raise ValueError(f"rewards must be a dict of weights, got {rewards!r}")
        unknown = set(rewards) - {f.name for f in fields(cls)}
        if unknown:
            raise ValueError(f"unknown reward weights {sorted(unknown)}; allowed: {[f.name for f in fields(cls)]}")
        return cls(**rewards)


@dataclass
class StepOutcome:
    """What one step did (reward, whether and why the episode ended), with what :meth:`~sb3_span.envs.task.SpanTask.undo` needs
    to take it back. ``termination`` is one of :data:`~sb3_span.envs.constants.TERMINATIONS` when the episode
    ended (terminated or truncated), else None."""

    reward: float
    terminated: bool
    termination: str | None
    placed: list[int]
    truncated: bool = False
    released: dict[int, int | None] = field(default_factory=dict)  # arm -> piece it let go before placing
    released_at_success: dict[int, int] = field(default_factory=dict)
    last_piece: int = 0  # before the step
    distance: float = 0.0  # before the step
    overloaded_at: tuple[int, tuple[float, float]] | None = None  # the failing load case (piece, point)
