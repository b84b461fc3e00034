"""Environment ids and their default keyword arguments (kwargs passed to ``gymnasium.make`` override them),
and the keyword arguments of :class:`~sb3_span.envs.task.SpanTask` a user may pass."""

from __future__ import annotations

import inspect
from typing import Any

import gymnasium

from sb3_span.envs.constants import CATEGORIES_EXP1, CATEGORIES_EXP2, CATEGORIES_WIDE
from sb3_span.envs.task import SpanTask

try:
    import pettingzoo
except ImportError:  # pragma: no cover - pettingzoo is a dependency; the simulator works without it
    pettingzoo = None  # type: ignore[assignment]

#: :class:`~sb3_span.envs.task.SpanTask` arguments that the env faces set themselves (the turn structure is
#: what tells the Gymnasium env from the PettingZoo one), so users do not pass them.
FACE_SET = ("arms",)


def task_kwarg_names() -> tuple[str, ...]:
    """Keyword arguments of :class:`~sb3_span.envs.task.SpanTask` a user may pass (to an env or the planner)."""
    return tuple(p for p in inspect.signature(SpanTask.__init__).parameters if p not in ("self", *FACE_SET))


def task_defaults() -> dict[str, Any]:
    """The default of every user keyword of :class:`~sb3_span.envs.task.SpanTask` (experiment 1's task)."""
    params = inspect.signature(SpanTask.__init__).parameters
    return {name: params[name].default for name in task_kwarg_names()}


def check_kwarg_names(task_kwargs: dict[str, Any], face_kwargs: tuple[str, ...]) -> None:
    """Refuse keyword arguments neither the task nor the env face (or planner) takes; the one kwarg check of
    both env faces and :func:`~sb3_span.envs.planner.make_task`."""
    allowed = set(task_kwarg_names())
    unknown = set(task_kwargs) - allowed
    if unknown:
        raise ValueError(f"unknown keyword arguments {sorted(unknown)}; allowed: {sorted(allowed | set(face_kwargs))}")


#: Gymnasium entry point of every id.
ENTRY_POINT = "sb3_span.envs.span_env:SpanningEnv"

#: Experiment 1: hexagons, any support, centred bases on a 15 x 10 grid, gaps 1-7, 20 steps (the paper's
#: section 4.1): :class:`~sb3_span.envs.task.SpanTask`'s defaults (their one source) with the paper's categories.
_TASK_DEFAULTS = task_defaults()
EXPERIMENT_1: dict[str, Any] = {
    **{k: _TASK_DEFAULTS[k] for k in ("n_cols", "n_rows", "block_types", "support", "layout", "gap_range", "max_steps")},
    "categories": CATEGORIES_EXP1,
}
#: Experiment 2's blocks, pinned: the action space (and so every shipped agent) depends on this list, so a block
#: type added to :data:`~sb3_span.envs.blocks.BLOCK_TYPES` must not enter it.
EXPERIMENT_2_BLOCKS = ("hexagon", "hourglass-0", "hourglass-60", "hourglass-120")
#: Experiment 2: hexagons and hourglasses, last-block support, the paper code's 30x20 grid with a long left
#: base and a single right triangle where building starts (section 4.2).
EXPERIMENT_2: dict[str, Any] = dict(
    n_cols=30,
    n_rows=20,
    block_types=EXPERIMENT_2_BLOCKS,
    support="last",
    layout="long_left",
    start="right",
    gap_range=(1, 19),
    max_steps=40,
    categories=CATEGORIES_EXP2,
)
#: Experiment 2's rules on a grid that holds every gap 1-30 (issue #27): 40 x 32 lattice, 60 steps; the gaps
#: 20-30 lie beyond experiment 2's grid and form the category "beyond". Same action space as SpanHourglass-v0.
WIDE: dict[str, Any] = {
    **EXPERIMENT_2,
    "n_cols": 40,
    "n_rows": 32,
    "gap_range": (1, 30),
    "max_steps": 60,
    "categories": CATEGORIES_WIDE,
}

#: Registered Gymnasium ids and their default keyword arguments.
ENV_IDS: dict[str, dict[str, Any]] = {
    "Span-v0": EXPERIMENT_1,
    "Span-Easy-v0": {**EXPERIMENT_1, "gap_range": (1, 2)},
    "Span-Hard-v0": {**EXPERIMENT_1, "gap_range": (3, 5)},
    "SpanHourglass-v0": EXPERIMENT_2,
    "SpanHourglass-Easy-v0": {**EXPERIMENT_2, "gap_range": (1, 4)},
    "SpanHourglass-Intermediate-v0": {**EXPERIMENT_2, "gap_range": (5, 7)},
    "SpanHourglass-Hard-v0": {**EXPERIMENT_2, "gap_range": (8, 10)},
    "SpanHourglass-Extreme-v0": {**EXPERIMENT_2, "gap_range": (11, 19)},
    "SpanHourglass-Wide-v0": WIDE,
}


#: Id of the decentralised env in PettingZoo's registry (parallel and AEC).
PETTINGZOO_ID = "sb3_span/span_parallel-v0"


def register_envs() -> None:
    """Register every id with Gymnasium, and the decentralised env with PettingZoo (idempotent)."""
    for env_id, kwargs in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(env_id, entry_point=ENTRY_POINT, kwargs=dict(kwargs), disable_env_checker=False)
    if pettingzoo is None:
        return
    if hasattr(pettingzoo, "register") and PETTINGZOO_ID not in pettingzoo.parallel_registry:
        pettingzoo.register("parallel", PETTINGZOO_ID, entry_point="sb3_span.envs.span_parallel:parallel_env")
        pettingzoo.register("aec", PETTINGZOO_ID, entry_point="sb3_span.envs.span_parallel:env")
