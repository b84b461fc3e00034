"""Static stability of rigid blocks: a 2-D equilibrium LP solved incrementally with HiGHS.

Formulation (after Whiting et al. 2009 and Frick et al. 2015; see ``docs/concepts.md``):

* 3 equality rows per free block (force x, force y, moment about the block's centroid); supports
  (ground) have no rows; the right-hand side is the weight ``(0, m, 0)`` that contact forces must carry;
* every contact side contributes its two end points, moved inward by ``kernel / 2`` of the side length;
  at each point the force of the older piece on the newer one is ``a (n + mu t) + b (n - mu t)`` with
  ``a, b >= 0`` (generator form: compression only and Coulomb friction, exact in 2-D);
* a robot hold adds bounded free columns ``F_x, F_y`` at the centroid (``|F| <= robot_force``) and a
  torque column (``|M| <= robot_torque``, 0 by default: robots apply no torque);
* external point loads (:meth:`StabilityModel.add_load`, in units of one lattice triangle's weight, like the
  block weights) move to the right-hand side: a block's rows carry its weight minus the loads' wrench about
  its centroid; :meth:`StabilityModel.load_margin` is the largest factor on the loads before collapse;
* stable <=> the LP is feasible. HiGHS statuses other than optimal / infeasible are reported, not
  guessed.

:class:`StabilityModel` mirrors a build: adding a block appends rows and columns to the live HiGHS
model, a hold or release changes column bounds, :meth:`StabilityModel.remove_last` deletes, and each
:meth:`StabilityModel.check` warm-starts from the previous basis.

Its helpers live beside it, and the names are re-exported here: parameter ranges and their check in
:mod:`~sb3_span.envs.stability_params`, HiGHS instances, :class:`~sb3_span.envs.stability_highs.Verdict` and
LP arrays in :mod:`~sb3_span.envs.stability_highs`, the contact generators in
:mod:`~sb3_span.envs.stability_contacts`, the dense matrices and ``linprog`` cross-check in
:mod:`~sb3_span.envs.stability_reference`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sb3_span.envs.stability_contacts import _generators as _generators
from sb3_span.envs.stability_contacts import contact_generators as contact_generators
from sb3_span.envs.stability_highs import INF, Verdict, highs_from_arrays, lp_arrays, new_highs, status_name
from sb3_span.envs.stability_params import MU_MAX as MU_MAX
from sb3_span.envs.stability_params import ROBOT_MAX as ROBOT_MAX
from sb3_span.envs.stability_params import validate_params
from sb3_span.envs.stability_reference import check_linprog as check_linprog
from sb3_span.envs.stability_reference import dense_lp

_MARGIN_CAP = 1e3  # a load factor this large means "held or jammed": reported as inf


@dataclass
class _Group:
    """Columns created together with one free block: its contact generators, then its 3 hold columns."""

    start: int
    n_contact: int
    points: np.ndarray  # (n_contact, 2) application points
    forces: np.ndarray  # (n_contact, 2) unit-generator force vectors (of the older piece on the newer one)
    older: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))  # supporting piece per column

    @property
    def hold_start(self) -> int:
        return self.start + self.n_contact


class StabilityModel:
    """Incremental equilibrium LP of a structure built piece by piece.

    Pieces are numbered in the order they are added (supports and blocks share one numbering, like
    :class:`sb3_span.envs.structure.Structure`).

    :param mu: Coulomb friction coefficient (>= 0)
    :param kernel: safety kernel, fraction of each contact side removed (in [0, 1))
    :param robot_force: bound on each force component of a robot hold
    :param robot_torque: bound on the torque of a robot hold (0: robots apply no torque)
    """

    def __init__(self, mu: float = 0.7, kernel: float = 0.2, robot_force: float = 1000.0, robot_torque: float = 0.0):
        validate_params(mu, kernel, robot_force, robot_torque)
        self.mu, self.kernel = float(mu), float(kernel)
        self.robot_force, self.robot_torque = float(robot_force), float(robot_torque)
        self._h = new_highs()
        self._row_of: list[int] = []  # first row of each piece, -1 for supports
        self._centroid: list[np.ndarray | None] = []
        self._weight: list[float] = []
        self._group: list[_Group | None] = []
        self._held: set[int] = set()
        self._load: list[np.ndarray] = []  # per piece: external wrench (F_x, F_y, M about the centroid)
        self._n_rows = 0
        self._n_cols = 0
        self.last_verdict: Verdict | None = None
        self.n_solves = 0  # HiGHS runs so far (benchmarks, planner statistics)

    # ------------------------------------------------------------------ pickling
    def __getstate__(self) -> dict[str, Any]:
        """Everything but the HiGHS instance (it does not pickle): the LP goes as its sparse arrays."""
        state = {k: v for k, v in self.__dict__.items() if k != "_h"}
        state["_lp"] = lp_arrays(self._h)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        lp = state.pop("_lp")
        self.__dict__.update(state)
        self._h = highs_from_arrays(lp)  # the same LP, built afresh (a copy solves cold once, then warm again)

    # ------------------------------------------------------------------ building
    @property
    def n_pieces(self) -> int:
        return len(self._row_of)

    def add_support(self) -> int:
        """Register a fixed support (ground): it has no equilibrium rows."""
        self._row_of.append(-1)
        self._centroid.append(None)
        self._weight.append(0.0)
        self._group.append(None)
        self._load.append(np.zeros(3))
        return self.n_pieces - 1

    def add_block(self, weight: float, centroid, contacts) -> int:
        """Add a free block resting on earlier pieces.

        :param weight: its weight (triangle count on the lattice)
        :param centroid: its centre of mass (x, y)
        :param contacts: iterable of ``(other, p0, p1, normal)`` with ``other`` an earlier piece and
            ``normal`` pointing from ``other`` into the new block
        :return: the new piece's index
        """
        idx = self.n_pieces
        c = np.asarray(centroid, float)
        row = self._n_rows
        self._h.addRows(
            3,
            np.array([0.0, weight, 0.0]),
            np.array([0.0, weight, 0.0]),
            0,
            np.zeros(0, np.int32),
            np.zeros(0, np.int32),
            np.zeros(0),
        )
        self._n_rows += 3
        self._row_of.append(row)
        self._centroid.append(c)
        self._weight.append(float(weight))
        self._load.append(np.zeros(3))
        group = self._assemble(idx, c, list(contacts))
        self._group.append(group)
        return idx

    def _assemble(self, idx: int, c: np.ndarray, contacts: list) -> _Group:
        # Plain Python floats: a block has a handful of contacts, where per-call numpy overhead dominates.
        mu, half_k = self.mu, 0.5 * self.kernel
        cx, cy = float(c[0]), float(c[1])
        own = self._row_of[idx]
        index: list[int] = []
        value: list[float] = []
        starts, points, forces, older = [], [], [], []
        for other, p0, p1, n in contacts:
            if not 0 <= other < idx:
                raise ValueError(f"contact with piece {other!r}: only earlier pieces 0..{idx - 1} can support block {idx}")
            (x0, y0), (x1, y1), (nx, ny) = p0, p1, n
            dx, dy = half_k * (x1 - x0), half_k * (y1 - y0)
            tx, ty = -ny, nx
            gens = ((nx + mu * tx, ny + mu * ty), (nx - mu * tx, ny - mu * ty))
            orow = self._row_of[other]
            ocx, ocy = (self._centroid[other][0], self._centroid[other][1]) if orow >= 0 else (0.0, 0.0)
            for px, py in ((x0 + dx, y0 + dy), (x1 - dx, y1 - dy)):
                for fx, fy in gens:
                    starts.append(len(index))
                    index += (own, own + 1, own + 2)
                    value += (fx, fy, (px - cx) * fy - (py - cy) * fx)
                    if orow >= 0:  # Newton's third law on a free supporting block
                        index += (orow, orow + 1, orow + 2)
                        value += (-fx, -fy, -((px - ocx) * fy - (py - ocy) * fx))
                    points.append((px, py))
                    forces.append((fx, fy))
                    older.append(other)
        for k in range(3):  # hold columns F_x, F_y, M on the block's own rows: bounds (0, 0) until held
            starts.append(len(index))
            index.append(own + k)
            value.append(1.0)
        n_contact = len(points)
        n_new = n_contact + 3
        upper = np.full(n_new, INF)
        upper[n_contact:] = 0.0
        self._h.addCols(
            n_new,
            np.zeros(n_new),
            np.zeros(n_new),
            upper,
            len(index),
            np.array(starts, np.int32),
            np.array(index, np.int32),
            np.array(value),
        )
        group = _Group(
            self._n_cols,
            n_contact,
            np.array(points).reshape(-1, 2),
            np.array(forces).reshape(-1, 2),
            np.array(older, np.int64),
        )
        self._n_cols += n_new
        return group

    def hold(self, piece: int, held: bool = True) -> None:
        """Let a robot hold (``held=True``) or release a free block."""
        g = self._group[piece] if 0 <= piece < self.n_pieces else None
        if g is None:
            raise ValueError(f"piece {piece!r} is not a free block of this model (0..{self.n_pieces - 1}, grounds excluded)")
        f, t = (self.robot_force, self.robot_torque) if held else (0.0, 0.0)
        cols = np.arange(g.hold_start, g.hold_start + 3, dtype=np.int32)
        self._h.changeColsBounds(3, cols, np.array([-f, -f, -t]), np.array([f, f, t]))
        (self._held.add if held else self._held.discard)(piece)

    @property
    def held(self) -> frozenset[int]:
        return frozenset(self._held)

    # ------------------------------------------------------------------ external loads
    def add_load(self, piece: int, point, force) -> None:
        """Apply an external point force ``force = (f_x, f_y)`` at ``point = (x, y)`` of free block ``piece``,
        in units of one lattice triangle's weight (a hexagon weighs 6; ``(0, -1)`` pushes down like a triangle's
        weight). Loads on one block add up; they stay until :meth:`clear_loads` or the block is removed."""
        index_ok = isinstance(piece, (int, np.integer)) and not isinstance(piece, bool) and 0 <= piece < self.n_pieces
        g = self._group[piece] if index_ok else None
        if g is None:
            raise ValueError(
                f"a load on piece {piece!r}: loads go on free blocks of this model (0..{self.n_pieces - 1}, grounds excluded)"
            )
        (px, py), (fx, fy) = (float(v) for v in point), (float(v) for v in force)
        if not all(math.isfinite(v) for v in (px, py, fx, fy)):
            raise ValueError(f"a load on piece {piece}: point {point!r} and force {force!r} must be finite numbers")
        c = self._centroid[piece]
        assert c is not None  # free blocks have a centroid
        self._load[piece] = self._load[piece] + (fx, fy, (px - c[0]) * fy - (py - c[1]) * fx)
        self._set_rhs(piece, 1.0)

    def clear_loads(self) -> None:
        """Remove every external load."""
        for piece, load in enumerate(self._load):
            if load.any():
                self._load[piece] = np.zeros(3)
                self._set_rhs(piece, 1.0)

    @property
    def loaded(self) -> bool:
        """Whether any external load is applied."""
        return any(load.any() for load in self._load)

    def _set_rhs(self, piece: int, factor: float) -> None:
        """Right-hand side of ``piece``'s rows: its weight minus ``factor`` times its loads' wrench."""
        row = self._row_of[piece]
        rhs = np.array([0.0, self._weight[piece], 0.0]) - factor * self._load[piece]
        self._h.changeRowsBounds(3, np.arange(row, row + 3, dtype=np.int32), rhs, rhs)  # type: ignore[attr-defined]  # missing from highspy's stubs

    def load_margin(self) -> float | None:
        """Largest factor lambda* on the external loads (self-weight unchanged) for which the structure stands.

        ``None`` if it does not stand under its self-weight alone (lambda = 0); ``inf`` if lambda* exceeds 1000
        (the loads cannot make it fall, or a hold carries them); below 1 the structure falls under the loads.
        :raises ValueError: without loads
        """
        loaded = [i for i, load in enumerate(self._load) if load.any()]
        if not loaded:
            raise ValueError("load_margin() needs external loads (add_load)")
        for i in loaded:
            self._set_rhs(i, 0.0)
        col = self._n_cols
        try:
            if self.check().stable is not True:
                return None
            rows = [self._row_of[i] + k for i in loaded for k in range(3)]
            values = [self._load[i][k] for i in loaded for k in range(3)]
            # A x + lambda L = weights: lambda times the loads moved to the left; maximise lambda
            self._h.addCol(-1.0, 0.0, _MARGIN_CAP, len(rows), np.array(rows, np.int32), np.array(values))
            self._h.run()
            self.n_solves += 1
            status = status_name(self._h)
            if status != "stable":
                raise RuntimeError(f"the load-margin LP ended with HiGHS status {status!r}")
            lam = float(self._h.getSolution().col_value[col])
        finally:
            if self._h.getNumCol() > col:
                self._h.deleteCols(1, np.array([col], np.int32))
            for i in loaded:
                self._set_rhs(i, 1.0)
        self.check()  # restore the verdict, basis and solution under the loads
        return math.inf if lam >= _MARGIN_CAP * (1 - 1e-9) else lam

    def remove_last(self) -> None:
        """Delete the last added piece, its rows and its columns."""
        if not self.n_pieces:
            raise ValueError("remove_last() on an empty model")
        idx = self.n_pieces - 1
        g = self._group.pop()
        row = self._row_of.pop()
        self._centroid.pop()
        self._weight.pop()
        self._load.pop()
        self._held.discard(idx)
        if g is not None:
            n = self._n_cols - g.start
            self._h.deleteCols(n, np.arange(g.start, self._n_cols, dtype=np.int32))
            self._h.deleteRows(3, np.arange(row, row + 3, dtype=np.int32))
            self._n_cols, self._n_rows = g.start, row

    # ------------------------------------------------------------------ solving
    def check(self) -> Verdict:
        """Solve the feasibility LP (warm-started) and return the verdict."""
        if self._n_rows == 0:
            self.last_verdict = Verdict("stable")
            return self.last_verdict
        self._h.run()
        self.n_solves += 1
        self.last_verdict = Verdict(status_name(self._h))
        return self.last_verdict

    def contact_forces(self) -> list[tuple[int, int, np.ndarray, np.ndarray]]:
        """Forces of the last feasible solution: ``(older, newer, point, force on newer)`` per nonzero column."""
        if self.last_verdict is None or self.last_verdict.stable is not True or self._n_rows == 0:
            raise ValueError("contact_forces() needs a preceding check() that found the structure stable")
        x = np.asarray(self._h.getSolution().col_value)
        out = []
        for newer, g in enumerate(self._group):
            if g is None:
                continue
            for k in range(g.n_contact):
                v = x[g.start + k]
                if v > 1e-9:
                    out.append((int(g.older[k]), newer, g.points[k], v * g.forces[k]))
        return out

    def hold_forces(self) -> dict[int, np.ndarray]:
        """Robot wrench (F_x, F_y, M) on each held block in the last feasible solution."""
        if self.last_verdict is None or self.last_verdict.stable is not True or self._n_rows == 0:
            raise ValueError("hold_forces() needs a preceding check() that found the structure stable")
        x = np.asarray(self._h.getSolution().col_value)
        out = {}
        for p in sorted(self._held):
            g = self._group[p]
            assert g is not None  # hold() accepts only free blocks, which have a column group
            out[p] = x[g.hold_start : g.hold_start + 3].copy()
        return out

    def margin(self) -> float | None:
        """Maximum horizontal load factor lambda* (body load lambda * weight, worst direction).

        None if the structure is not stable now; ``inf`` if it exceeds 1000 (held or jammed).
        """
        if self._n_rows == 0:
            return math.inf
        if self.check().stable is not True:
            return None
        lam = min(self._max_load(+1.0), self._max_load(-1.0))
        self.check()  # restore the feasibility basis and solution
        return math.inf if lam >= _MARGIN_CAP * (1 - 1e-9) else lam

    def _max_load(self, sign: float) -> float:
        rows = [r for r in self._row_of if r >= 0]
        w = [self._weight[i] for i, r in enumerate(self._row_of) if r >= 0]
        col = self._n_cols
        self._h.addCol(-1.0, 0.0, _MARGIN_CAP, len(rows), np.array(rows, np.int32), sign * np.array(w))
        try:
            self._h.run()
            self.n_solves += 1
            status = status_name(self._h)
            if status != "stable":
                raise RuntimeError(f"the load-factor LP ended with HiGHS status {status!r}")
            return float(self._h.getSolution().col_value[col])
        finally:
            self._h.deleteCols(1, np.array([col], np.int32))

    def mechanism(self) -> dict[int, np.ndarray]:
        """Collapse mechanism of an unstable structure: virtual velocity (v_x, v_y, omega) per moving block.

        Read from HiGHS's Farkas certificate (dual ray) of the infeasible LP; normalised so that the largest
        component (``|v_x|``, ``|v_y|`` or ``|omega|``) over all blocks is 1. Empty dict if the structure is stable.
        """
        if self.check().stable is not False:
            return {}
        _, has_ray, ray = self._h.getDualRay()  # type: ignore[attr-defined]  # missing from highspy's stubs
        if not has_ray:  # pragma: no cover - HiGHS gives a ray for infeasible LPs solved by simplex
            raise RuntimeError("HiGHS returned no dual ray for the infeasible stability LP")
        # Farkas: y^T A <= 0, y^T b > 0. With v = -y the weights do positive work and no contact column
        # can absorb it: v is a kinematically admissible motion in which gravity pulls the blocks.
        v = -np.asarray(ray)
        scale = max(np.abs(v).max(), 1e-300)
        out = {}
        for i, r in enumerate(self._row_of):
            if r >= 0 and np.abs(v[r : r + 3]).max() > 1e-6 * scale:
                out[i] = v[r : r + 3] / scale
        return out

    # ------------------------------------------------------------------ matrix export (references, benchmarks)
    def matrix(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Dense ``(A, b, lower, upper)`` of the current LP (for reference solvers and tests)."""
        return dense_lp(self._h)


if __name__ == "__main__":  # python -m sb3_span.envs.stability: the CLI of sb3_span.envs.stability_cli
    from sb3_span.envs.stability_cli import main

    raise SystemExit(main())
