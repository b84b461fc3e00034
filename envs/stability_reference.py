"""The reference path of the stability LP: its dense matrices and a fresh ``scipy.optimize.linprog`` verdict.

Tests and benchmarks cross-check the incremental HiGHS model of :class:`~sb3_span.envs.stability.StabilityModel`
against a cold solve of the same LP (:meth:`~sb3_span.envs.stability.StabilityModel.matrix`, then
:func:`check_linprog`).
"""

from __future__ import annotations

import highspy
import numpy as np

from sb3_span.envs.stability_highs import Verdict


def dense_lp(h: highspy.Highs) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Dense ``(A, b, lower, upper)`` of the LP held by ``h`` (equality rows: ``b`` is the row lower bound)."""
    lp = h.getLp()
    a = np.zeros((lp.num_row_, lp.num_col_))
    m = lp.a_matrix_
    starts, index, value = np.asarray(m.start_), np.asarray(m.index_), np.asarray(m.value_)
    for j in range(lp.num_col_):
        a[index[starts[j] : starts[j + 1]], j] = value[starts[j] : starts[j + 1]]
    return a, np.asarray(lp.row_lower_), np.asarray(lp.col_lower_), np.asarray(lp.col_upper_)


def check_linprog(a: np.ndarray, b: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> Verdict:
    """Reference verdict by a fresh ``scipy.optimize.linprog`` (HiGHS) solve of the same LP."""
    from scipy.optimize import linprog

    if a.shape[0] == 0:
        return Verdict("stable")
    # None (no bound) as an object element: numpy's stubs accept no None here
    bounds = list(zip(lower, np.where(np.isinf(upper), None, upper), strict=False))  # type: ignore[call-overload]
    res = linprog(np.zeros(a.shape[1]), A_eq=a, b_eq=b, bounds=bounds, method="highs")
    return Verdict({0: "stable", 2: "unstable"}.get(res.status, f"linprog status {res.status}: {res.message}"))
