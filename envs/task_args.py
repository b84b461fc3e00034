"""Checks of the construction game's keyword arguments, shared by both env faces (through :class:`SpanTask`).

Each check names the argument, the value given and what is allowed; nothing is coerced (``n_cols=15.7``
or ``"15"`` is refused, not turned into 15). Sizes have upper bounds so that a typo cannot ask for a grid
or an action space that does not fit in memory: the mask and the action table grow with
``n_slots x block types x 6 x sides x sides`` and every observation carries the mask.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from sb3_span.envs.assembly import max_gap

#: (lowest, highest) allowed value of the integer size arguments
INT_LIMITS = {"n_cols": (3, 100), "n_rows": (2, 100), "max_steps": (1, 500)}
#: largest action space (both arms) a task may have: 2e5 int8 mask entries per observation
MAX_ACTIONS = 200_000


def check_int(name: str, value: Any) -> int:
    lo, hi = INT_LIMITS[name]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or not lo <= value <= hi:
        raise ValueError(f"{name}={value!r} is not allowed; {name} must be an integer in [{lo}, {hi}]")
    return int(value)


def check_flag(name: str, value: Any) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name}={value!r} is not allowed; {name} must be True or False")
    return bool(value)


def check_choice(name: str, value: Any, allowed: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in allowed:
        raise ValueError(f"{name}={value!r} is not allowed; allowed: {', '.join(map(repr, allowed))}")
    return value


def check_block_types(value: Any, known: tuple[str, ...]) -> tuple[str, ...]:
    if isinstance(value, str) or not isinstance(value, (list, tuple)) or not value:
        raise ValueError(
            f"block_types={value!r} is not allowed; it must be a non-empty list of names from {known}, e.g. ['hexagon']"
        )
    for name in value:
        if not isinstance(name, str) or name not in known:
            raise ValueError(f"block_types={value!r}: {name!r} is not a block type; allowed: {known}")
    if len(set(value)) != len(value):
        raise ValueError(f"block_types={value!r} names a type twice; each at most once")
    return tuple(value)


def _is_int_pair(value: Any) -> bool:
    """A list or tuple of exactly two integers (numpy integers too; bools are not integers here)."""
    return (
        isinstance(value, (list, tuple))
        and len(value) == 2
        and all(isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)) for v in value)
    )


def category_of(categories: Mapping[str, tuple[int, int]], gap: int) -> str:
    """The name of the category whose gap range holds ``gap`` (the first, should ranges overlap), else
    ``"other"``: the one rule of :meth:`~sb3_span.envs.task.SpanTask.category` and of the experiments' report
    categories (:func:`~sb3_span.zoo.experiments.registry.exp_category`)."""
    for name, (lo, hi) in categories.items():
        if lo <= gap <= hi:
            return name
    return "other"


def check_categories(categories: Any, gap_range: tuple[int, int], n_cols: int) -> dict[str, tuple[int, int]]:
    """Named gap ranges (default: one category ``"all"``, the gap range).

    Each range must lie inside the gaps the grid holds (``1..n_cols - 2``), not only ``gap_range``:
    ``reset(options={"gap": g})`` takes any of those, and a sub-range id (``Span-Easy-v0``) reports a wider
    gap with the paper's category name.
    """
    if categories is None:
        return {"all": gap_range}
    if not isinstance(categories, dict) or not categories:
        raise ValueError(f"categories must be a non-empty dict name -> (lo, hi), got {categories!r}")
    out: dict[str, tuple[int, int]] = {}
    for name, rng in categories.items():
        if not isinstance(name, str) or not name.strip():
            raise ValueError(f"category name {name!r} is not allowed; names are non-empty strings, e.g. 'easy'")
        if not _is_int_pair(rng):
            raise ValueError(f"category {name!r}: range {rng!r} must be (lo, hi) integers")
        lo, hi = int(rng[0]), int(rng[1])
        if not 1 <= lo <= hi <= max_gap(n_cols):
            raise ValueError(
                f"category {name!r}: range {rng!r} must satisfy 1 <= lo <= hi <= {max_gap(n_cols)} "
                f"(the gaps a grid of {n_cols} columns holds)"
            )
        for other, (olo, ohi) in out.items():  # a gap belongs to one category (its success counts once)
            if lo <= ohi and olo <= hi:
                raise ValueError(
                    f"categories {other!r} {(olo, ohi)} and {name!r} {(lo, hi)} overlap; each gap may "
                    "belong to one category only"
                )
        out[name] = (lo, hi)
    return out


def check_action_count(n_actions: int, sub_shape: tuple[int, ...]) -> None:
    if n_actions > MAX_ACTIONS:
        raise ValueError(
            f"these arguments make {n_actions:,} actions (sub-action shape {sub_shape} per arm); at most "
            f"{MAX_ACTIONS:,} are allowed: lower max_steps (support='any' has 2 + max_steps slots) "
            f"or the block types"
        )


def check_gap(gap: Any, n_cols: int) -> int:
    """An episode's gap asked for by ``reset(options={"gap": g})``: an integer the grid holds, ``1..max_gap``."""
    if isinstance(gap, bool) or not isinstance(gap, (int, np.integer)) or not 1 <= gap <= max_gap(n_cols):
        raise ValueError(f"options['gap']={gap!r} does not fit the grid; allowed: integers 1..{max_gap(n_cols)}")
    return int(gap)


def check_training_gaps(gaps: Any, gap_range: tuple[int, int]) -> tuple[int, ...] | None:
    """The gaps of a curriculum, sorted and distinct: a non-empty list of integers in ``gap_range``; None stays None."""
    if gaps is None:
        return None
    try:
        values = [int(g) for g in gaps]
        ok = len(values) > 0 and all(not isinstance(g, bool) and int(g) == g for g in gaps)
    except (TypeError, ValueError):
        ok = False
    if not ok or not all(gap_range[0] <= g <= gap_range[1] for g in values):
        raise ValueError(
            f"training gaps {gaps!r} are not allowed; allowed: a non-empty list of integers in "
            f"{gap_range[0]}..{gap_range[1]} (the env's gap_range), or None"
        )
    return tuple(sorted(set(values)))


def check_gap_range(gap_range: Any, n_cols: int) -> tuple[int, int]:
    """``(lo, hi)`` integers with ``1 <= lo <= hi <=`` the widest gap ``n_cols`` columns hold."""
    if not _is_int_pair(gap_range) or not 1 <= gap_range[0] <= gap_range[1] <= max_gap(n_cols):
        raise ValueError(
            f"gap_range={gap_range!r} does not fit a grid of {n_cols} columns; "
            f"allowed: (lo, hi) integers with 1 <= lo <= hi <= {max_gap(n_cols)}"
        )
    return int(gap_range[0]), int(gap_range[1])
