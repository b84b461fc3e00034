"""The LP's hold forces for a partial structure, in newtons (numpy and the simulator's LP, no pybullet).

The stability LP models a robot hold as a bounded force at the held block's
centroid (plus a torque only if ``robot_torque`` > 0) whose value the LP is free
to choose. A feasible state may therefore rely on the holding arm *pushing* its
block into the structure. The 5-hexagon arch needs exactly that: after arm 1
lets go of block 1, that block lies between two parallel 60° faces (block 0
below, the held block 2 above). Sliding along parallel faces opens no gap and
closes none, so no contact force builds up by itself. Block 1 stands only if
block 2 is pressed into it, and the LP does that with a force of about 0.7 of a
block weight. A stiff position hold at the designed pose leaves the 0.2 mm
clearance open and presses with nothing. This module computes the force that
the cell's force-controlled hold applies (see :meth:`Suction.press
<sb3_span.envs.fabrication.suction.Suction.press>`).

Of all LP solutions it picks the smallest hold in the max-norm (bisection on
the hold bound), solved with the friction coefficient reduced by
``friction_reserve`` (default 0.4, so μ = 0.7 becomes 0.42). This leaves every
contact of the LP's solution some friction in reserve. If the state is
infeasible at the reduced μ, the smallest feasible μ between the two is used
(bisection): as much reserve as the state allows.

A real cell's hold is bounded by what its gripper carries (the GoFa's suction cup:
its 5 kg payload, 49 N). With ``max_hold`` (that limit in weights of the held
block) a state whose smallest hold exceeds it is not stable for the cell: the LP
refuses it (``HoldForce.beyond_limit``), so the arm never pushes harder than a
suction gripper holds. The LP's hold bound is per component, the gripper's on
the force's magnitude: the search runs with the box bound at the limit and, if
the hold it finds is longer than the limit, again at limit / √2 (every hold of
that box is within it); a state that neither finds is refused.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from sb3_span.envs.polygons import build_model, parse_structure

#: fraction by which μ is reduced when choosing the press force (a reserve against sliding)
FRICTION_RESERVE = 0.4


@dataclass(frozen=True)
class HoldForce:
    """The LP's hold on one block of a partial structure.

    :param stable: LP verdict of the state (only ``held`` holding)
    :param force_lp: (F_x, F_y, M) in the LP's units (block weight = triangle count, lattice lengths)
    :param mu: the friction coefficient the force was chosen with
    :param bound: the smallest hold bound (max-norm, LP units) that was feasible at ``mu``
    :param weight_lp: the held block's LP weight
    :param beyond_limit: the state would stand only with a hold above ``max_hold`` (then ``stable`` is False)
    """

    stable: bool
    force_lp: tuple[float, ...] | None = None  # (F_x, F_y, M)
    mu: float | None = None
    bound: float | None = None
    weight_lp: float | None = None
    beyond_limit: bool = False

    def world(self, weight_n: float, scale: float) -> tuple[np.ndarray, np.ndarray]:
        """(force N, torque N·m) in the world frame for a held block of ``weight_n`` newtons.

        Lattice x → world x and lattice y → world z. A counter-clockwise lattice moment turns x
        towards z, which is a rotation about world −y.
        """
        if self.force_lp is None or not self.weight_lp:
            raise ValueError("no hold force: the state is not LP-stable")
        k = weight_n / self.weight_lp
        fx, fy, m = self.force_lp
        return np.array([k * fx, 0.0, k * fy]), np.array([0.0, -k * scale * m, 0.0])


def partial_structure(raw: Mapping[str, Any], placed: Iterable[int], held: Iterable[int]) -> dict[str, Any]:
    """The structure dict with only the ``placed`` orders (plus ground), ``held`` ones marked "held"."""
    placed, held = set(placed), set(held)
    blocks = []
    for b in raw["blocks"]:
        if b.get("support") == "ground":
            blocks.append(dict(b))
        elif b.get("order") in placed:
            blocks.append({**b, "support": "held" if b["order"] in held else "free"})
    return {**dict(raw), "blocks": blocks}


def released(raw: Mapping[str, Any]) -> dict[str, Any]:
    """The structure dict with every block free: the state the final measurement compares with."""
    return {**dict(raw), "blocks": [b if b.get("support") == "ground" else {**b, "support": "free"} for b in raw["blocks"]]}


def lp_hold_force(
    structure: Mapping[str, Any],
    held_order: int,
    friction_reserve: float = FRICTION_RESERVE,
    rel_tol: float = 1e-3,
    max_hold: float | None = None,
) -> HoldForce:
    """Smallest LP hold on the block with placement order ``held_order``.

    ``structure`` must mark exactly the blocks that are held as ``"held"`` (see :func:`partial_structure`).

    :param max_hold: the gripper's limit on the hold's magnitude, in weights of the held block (None: the
        structure's ``robot_force`` only)
    :raises ValueError: if the simulator's LP rejects the structure dict, or that block is not held, or
        ``max_hold`` is not a number >= 0
    """
    found = [i for i, b in enumerate(structure["blocks"]) if b.get("support") != "ground" and b.get("order") == held_order]
    if len(found) != 1 or structure["blocks"][found[0]].get("support") != "held":
        raise ValueError(f"block order {held_order!r} is not exactly one block marked 'held'")
    held_index = found[0]
    if max_hold is not None and not (isinstance(max_hold, (int, float)) and max_hold >= 0):
        raise ValueError(f"max_hold = {max_hold!r} is not allowed: it must be a number >= 0 (block weights)")
    params, polys = parse_structure(dict(structure))
    weight_lp = float(polys[held_index].mass)
    cap = None if max_hold is None else float(max_hold) * weight_lp
    limit = params["robot_force"] if cap is None else min(params["robot_force"], cap)

    def solve(mu: float, bound: float):
        p = dict(params, mu=mu, robot_force=bound)
        model, rank = build_model(p, polys)
        if model.check().stable is not True:
            return None
        return model.hold_forces()[rank[held_index]]

    # with a gripper limit, first whether the state stands at all (at the LP's own bound): a state that stands
    # only with more than the limit is "beyond the limit", not unstable; without one, _smallest_hold's first
    # solve is that very LP
    if cap is not None and solve(params["mu"], params["robot_force"]) is None:
        return HoldForce(stable=False)
    # the box bound ``cap`` admits holds up to sqrt(2) cap in magnitude; the box cap / sqrt(2) only holds within it
    for bound in [params["robot_force"]] if cap is None else [limit, limit / np.sqrt(2.0)]:
        found = _smallest_hold(solve, params["mu"], bound, friction_reserve, rel_tol)
        if found is not None and (cap is None or float(np.hypot(*found[0][:2])) <= cap * (1.0 + rel_tol)):
            force, mu, hi = found
            return HoldForce(True, tuple(float(v) for v in force), mu, hi, weight_lp)
    return HoldForce(stable=False) if cap is None else HoldForce(stable=False, beyond_limit=True)


def _smallest_hold(solve, mu_full: float, limit: float, friction_reserve: float, rel_tol: float):
    """(force, mu, bound) of the smallest hold (max-norm) within ``limit``, with as much friction reserve as the
    state allows, up to ``friction_reserve``; None when the state needs more than ``limit`` even at ``mu_full``."""
    if solve(mu_full, limit) is None:
        return None
    mu = (1.0 - friction_reserve) * mu_full
    if mu <= 0 or solve(mu, limit) is None:
        lo, hi = max(mu, 0.0), mu_full
        while hi - lo > rel_tol * hi:
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if solve(mid, limit) is not None else (mid, hi)
        mu = hi
    lo, hi = 0.0, limit
    if solve(mu, 0.0) is not None:  # stands without the hold
        hi = 0.0
    while hi - lo > rel_tol * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if solve(mu, mid) is not None else (mid, hi)
    return solve(mu, hi), mu, hi
