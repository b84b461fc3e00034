"""The HiGHS side of the stability LP: silent instances, verdicts from model statuses, an LP as plain arrays.

:class:`~sb3_span.envs.stability.StabilityModel` keeps its LP in a live HiGHS instance; this module holds what
it needs from HiGHS beyond the model itself: an instance that prints nothing (:func:`new_highs`), the
:class:`Verdict` a solve gives (:func:`status_name`), and the LP's sparse arrays for pickling
(:func:`lp_arrays`, :func:`highs_from_arrays`).
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from typing import Any

import highspy
import numpy as np

INF = highspy.kHighsInf
_BANNER_SHOWN = False


def new_highs() -> highspy.Highs:
    """A silent HiGHS instance.

    HiGHS prints a copyright banner on stdout when the first instance of a process is created, before any
    option can be set; it would corrupt the CLI's JSON lines, so that first construction runs with file
    descriptor 1 pointed at /dev/null.
    """
    global _BANNER_SHOWN
    if _BANNER_SHOWN:
        h = highspy.Highs()
    else:
        sys.stdout.flush()
        saved = os.dup(1)
        try:
            with open(os.devnull, "w") as null:
                os.dup2(null.fileno(), 1)
                h = highspy.Highs()
        finally:
            os.dup2(saved, 1)
            os.close(saved)
        _BANNER_SHOWN = True
    h.setOptionValue("output_flag", False)
    return h


@dataclass(frozen=True)
class Verdict:
    """Outcome of a stability check: ``status`` is "stable", "unstable" or HiGHS's status name."""

    status: str

    @property
    def stable(self) -> bool | None:
        """True / False for a decisive solve, None when the solver gave no verdict."""
        return {"stable": True, "unstable": False}.get(self.status)

    def __bool__(self) -> bool:
        if self.stable is None:
            raise RuntimeError(f"the stability LP gave no verdict (HiGHS status {self.status!r})")
        return self.stable


def status_name(h: highspy.Highs) -> str:
    """The :class:`Verdict` status of the last solve: "stable" (optimal), "unstable" (infeasible) or HiGHS's name."""
    s = h.getModelStatus()
    if s == highspy.HighsModelStatus.kOptimal:
        return "stable"
    if s == highspy.HighsModelStatus.kInfeasible:
        return "unstable"
    return h.modelStatusToString(s)


def lp_arrays(h: highspy.Highs) -> dict[str, np.ndarray]:
    """The LP of ``h`` as its bounds and column-wise sparse matrix (a HiGHS instance does not pickle)."""
    lp = h.getLp()
    m = lp.a_matrix_
    return {
        "row_lower": np.asarray(lp.row_lower_),
        "row_upper": np.asarray(lp.row_upper_),
        "col_lower": np.asarray(lp.col_lower_),
        "col_upper": np.asarray(lp.col_upper_),
        "start": np.asarray(m.start_, np.int32),
        "index": np.asarray(m.index_, np.int32),
        "value": np.asarray(m.value_),
    }


def highs_from_arrays(lp: dict[str, Any]) -> highspy.Highs:
    """A fresh silent instance holding the LP of :func:`lp_arrays` (zero costs; it solves cold once)."""
    h = new_highs()
    n_rows, n_cols = len(lp["row_lower"]), len(lp["col_lower"])
    if n_rows:
        h.addRows(n_rows, lp["row_lower"], lp["row_upper"], 0, np.zeros(0, np.int32), np.zeros(0, np.int32), np.zeros(0))
    if n_cols:
        h.addCols(
            n_cols,
            np.zeros(n_cols),
            lp["col_lower"],
            lp["col_upper"],
            len(lp["index"]),
            lp["start"][:n_cols],
            lp["index"],
            lp["value"],
        )
    return h
