"""A live-load requirement: the finished span must also carry a person standing anywhere on its top.

``SpanTask(live_load={"force": F, "positions": "top"})`` (both env faces and the planner take the kwarg): when a
structure would succeed (the bases are linked and it stands with both arms released), it is checked once per
load case, a vertical point load ``(0, -F)`` at one top-surface point between the bases (one person walking
across, one position at a time); a span that fails one ends as ``"overloaded"`` instead of ``"success"``.
``F`` is in units of one lattice triangle's weight, like the block weights (a hexagon weighs 6).

Top-surface points are the end points and midpoints of the exposed upward sides of the blocks (lattice sides
whose outward normal points up and on which no other piece rests) whose x lies between the bases' inner edges;
a point shared by two blocks' sides is a load case on each of them. Each case is one warm-started solve of the
live stability LP (:meth:`~sb3_span.envs.stability.StabilityModel.add_load`), so the cost is one LP per top
point, at episode ends only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from sb3_span.envs.assembly import Assembly

#: where the load cases stand
POSITIONS = ("top",)
#: largest load accepted (in triangle weights): far beyond what any lattice span carries, small enough that the
#: LP stays well scaled
MAX_FORCE = 1e4


@dataclass(frozen=True)
class LiveLoad:
    """A vertical point load ``force`` (triangle weights) tried at every position of ``positions``."""

    force: float
    positions: str = "top"

    @classmethod
    def from_kwarg(cls, value: Any) -> LiveLoad | None:
        """Validate the ``live_load`` keyword argument (None: no requirement)."""
        if value is None or isinstance(value, LiveLoad):
            return value
        if not isinstance(value, dict) or "force" not in value or set(value) - {"force", "positions"}:
            raise ValueError(
                f"live_load={value!r} is not allowed; allowed: None or a dict(force=F, positions='top') "
                f"with F a number in (0, {MAX_FORCE:g}] triangle weights"
            )
        force, positions = value["force"], value.get("positions", "top")
        if (
            isinstance(force, bool)
            or not isinstance(force, (int, float, np.number))
            or not math.isfinite(force)
            or not 0 < force <= MAX_FORCE
        ):
            raise ValueError(
                f"live_load force={force!r} is not allowed; allowed: a number in (0, {MAX_FORCE:g}] (triangle weights)"
            )
        if positions not in POSITIONS:
            raise ValueError(f"live_load positions={positions!r} is not allowed; allowed: {', '.join(POSITIONS)}")
        return cls(float(force), positions)


def top_positions(asm: Assembly) -> list[tuple[int, tuple[float, float]]]:
    """``(piece, point)`` of every load case: points of the blocks' exposed upward sides between the bases."""
    pieces = asm.structure.pieces
    left = pieces[0].vertices_real
    right = pieces[1].vertices_real
    x_lo = left[np.isclose(left[:, 1], left[:, 1].max()), 0].max()
    x_hi = right[np.isclose(right[:, 1], right[:, 1].max()), 0].min()
    covered = {_side_key(c.p0, c.p1) for c in asm.structure.contacts}
    out: dict[tuple[int, tuple[float, float]], None] = {}
    for idx in asm.blocks:
        v = pieces[idx].boundary_real()
        for a, b in zip(v, np.roll(v, -1, axis=0), strict=True):
            # counter-clockwise boundary: a side walked right to left has the block below it
            if abs(a[1] - b[1]) > 1e-9 or b[0] >= a[0]:
                continue
            n = max(1, round(a[0] - b[0]))  # unit lattice sides
            for k in range(n):
                p0, p1 = a + (b - a) * k / n, a + (b - a) * (k + 1) / n
                if _side_key(p0, p1) in covered:
                    continue
                for p in (p0, (p0 + p1) / 2, p1):
                    if x_lo - 1e-9 <= p[0] <= x_hi + 1e-9:
                        out[(idx, (round(float(p[0]), 9), round(float(p[1]), 9)))] = None
    return list(out)


def first_failure(asm: Assembly, load: LiveLoad) -> tuple[int, tuple[float, float]] | None:
    """The first load case under which the structure (with its current holds) falls, or None if it carries all.

    The LP is left as it was: each case's load is removed before the next.
    """
    model = asm.model
    for piece, point in top_positions(asm):
        model.add_load(piece, point, (0.0, -load.force))
        try:
            stands = model.check().stable
        finally:
            model.clear_loads()
        if stands is not True:
            model.check()  # the unloaded verdict and solution again
            return piece, point
    return None


def overloaded_load_case(case: tuple[int, tuple[float, float]]) -> dict[str, Any]:
    """``info["overloaded_at"]`` of a failing load case: the loaded block's placement order (its ``"order"`` in
    the exported structure) and the point of the load."""
    piece, point = case
    return {"order": int(piece) - 2, "point": [float(point[0]), float(point[1])]}  # pieces 0 and 1 are the bases


def _side_key(p0, p1) -> tuple[tuple[float, float], tuple[float, float]]:
    a = (round(float(p0[0]), 6), round(float(p0[1]), 6))
    b = (round(float(p1[0]), 6), round(float(p1[1]), 6))
    return (a, b) if a <= b else (b, a)
