"""The stability LP's parameters: their allowed ranges and the check that names any value outside them."""

from __future__ import annotations

import math

import numpy as np

#: The largest friction coefficient and robot bounds the LP takes. Measured on the planner's 19 designs of
#: SpanHourglass-v0: HiGHS gives every verdict up to mu = 1e7 (the first 'no verdict' at 1e8, wrong verdicts by
#: 1e15) and up to robot_force = 1e19 (a held last block); the limits keep a margin below both.
MU_MAX = 1e6
ROBOT_MAX = 1e9


def validate_params(mu: float, kernel: float, robot_force: float, robot_torque: float) -> None:
    """Raise ValueError naming any LP parameter outside its allowed range."""
    checks = (
        ("mu", mu, lambda v: 0 <= v <= MU_MAX, f"a number in [0, {MU_MAX:g}] (beyond it HiGHS may give no verdict)"),
        ("kernel", kernel, lambda v: 0 <= v < 1, "a number in [0, 1)"),
        ("robot_force", robot_force, lambda v: 0 <= v <= ROBOT_MAX, f"a number in [0, {ROBOT_MAX:g}]"),
        ("robot_torque", robot_torque, lambda v: 0 <= v <= ROBOT_MAX, f"a number in [0, {ROBOT_MAX:g}]"),
    )
    for name, value, ok, allowed in checks:
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float, np.number))
            or not math.isfinite(value)
            or not ok(value)
        ):
            raise ValueError(f"{name}={value!r} is not allowed; {name} must be {allowed}")
