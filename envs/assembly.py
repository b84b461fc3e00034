"""A structure under construction by two arms: lattice state, live stability LP and robot holds.

:class:`Assembly` keeps :class:`~sb3_span.envs.structure.Structure` (geometry, contacts) and
:class:`~sb3_span.envs.stability.StabilityModel` (equilibrium LP) in step, with one piece numbering.
It also holds the ground layouts and the JSON export / import of lattice structures.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from sb3_span.envs import lattice as lt
from sb3_span.envs.blocks import BLOCK_TYPES, BlockShape, block_shape
from sb3_span.envs.stability import StabilityModel, Verdict
from sb3_span.envs.structure import Structure

LAYOUTS = ("centred", "long_left")
N_ARMS = 2


def max_gap(n_cols: int) -> int:
    """Largest gap a grid of ``n_cols`` columns holds (both bases keep at least one triangle)."""
    return n_cols - 2


def base_widths(layout: str, n_cols: int, gap: int) -> tuple[tuple[int, int], tuple[int, int]]:
    """``((x0, width), (x0, width))`` of the left and right base for a layout and gap."""
    if layout not in LAYOUTS:
        raise ValueError(f"unknown layout {layout!r}; allowed: {', '.join(LAYOUTS)}")
    if isinstance(gap, bool) or not isinstance(gap, (int, np.integer)) or not 1 <= gap <= max_gap(n_cols):
        raise ValueError(f"gap={gap!r} does not fit a grid of {n_cols} columns; allowed: integers 1..{max_gap(n_cols)}")
    if layout == "centred":
        w_left = math.ceil((n_cols - gap) / 2)
        return (0, w_left), (w_left + gap, (n_cols - gap) // 2)
    return (0, n_cols - gap - 1), (n_cols - 1, 1)


class Assembly:
    """Two ground bases, blocks placed by arms, and which arm holds which block.

    Piece 0 is the left base, piece 1 the right base, pieces 2.. are blocks in placement order.
    """

    def __init__(
        self,
        n_cols: int,
        n_rows: int,
        gap: int,
        layout: str = "centred",
        mu: float = 0.7,
        kernel: float = 0.2,
        robot_force: float = 1000.0,
        robot_torque: float = 0.0,
    ) -> None:
        self.structure = Structure(n_cols, n_rows)
        self.model = StabilityModel(mu, kernel, robot_force, robot_torque)
        self.gap, self.layout = int(gap), layout
        for x0, width in base_widths(layout, n_cols, gap):
            self.structure.add_ground(width, x0)
            self.model.add_support()
        self.held: dict[int, int] = {}  # arm -> piece
        self._distance, self._distance_n = math.inf, -1
        self._ground_distance: float | None = None  # the bare grounds' free distance, kept across rewinds
        #: optional hook ``(assembly, solve) -> Verdict`` that answers :meth:`check` from a cache of its own
        #: (the planner's search keys verdicts by the set of placements and holds); None: every check solves
        self.verdict_cache: Callable[[Assembly, Callable[[], Verdict]], Verdict] | None = None

    # ------------------------------------------------------------------ state changes
    def place(self, shape: BlockShape | str, offset: tuple[int, int], arm: int, hold: bool = True) -> int:
        """Place a block at an absolute offset; the arm holds it (``hold=True``). Returns its piece index."""
        if arm not in range(N_ARMS):
            raise ValueError(f"arm={arm!r} is not allowed; arms are 0 and 1")
        if hold and arm in self.held:
            raise ValueError(f"arm {arm} still holds piece {self.held[arm]}; release it first")
        idx = self.structure.place(shape, offset, arm)
        piece = self.structure.pieces[idx]
        contacts = [(c.a, c.p0, c.p1, c.normal) for c in self.structure.contacts_of(idx)]
        self.model.add_block(piece.weight, piece.centroid(), contacts)
        if hold:
            self.hold(arm, idx)
        return idx

    def hold(self, arm: int, piece: int) -> None:
        self.model.hold(piece, True)
        self.held[arm] = piece

    def release(self, arm: int) -> int | None:
        """Release whatever ``arm`` holds; returns that piece or None."""
        piece = self.held.pop(arm, None)
        if piece is not None:
            self.model.hold(piece, False)
        return piece

    def remove_last(self) -> None:
        """Undo the last placement (and its hold)."""
        idx = len(self.structure.pieces) - 1
        if idx < 2:
            raise ValueError("no block to remove")
        for arm, piece in list(self.held.items()):
            if piece == idx:
                del self.held[arm]
        self.structure.remove_last()
        self.model.remove_last()
        self._distance_n = -1

    def rewind(self) -> None:
        """Back to the bare ground layout (cheaper than a new Assembly: the LP model is kept)."""
        for arm in list(self.held):
            self.release(arm)
        while len(self.structure.pieces) > 2:
            self.remove_last()
        if self._ground_distance is not None:  # the grounds never change: no distance to recompute
            self._distance, self._distance_n = self._ground_distance, 2

    def check(self) -> Verdict:
        """The stability LP's verdict on the structure with the current holds (through :attr:`verdict_cache` if set)."""
        if self.verdict_cache is not None:
            return self.verdict_cache(self, self.model.check)
        return self.model.check()

    # ------------------------------------------------------------------ queries
    @property
    def blocks(self) -> range:
        return range(2, len(self.structure.pieces))

    def linked(self) -> bool:
        """True if a chain of side contacts links the two bases."""
        comp = self.structure.components()
        return bool(comp[0] == comp[1])

    def free_distance(self) -> float:
        """Smallest distance between a vertex of the left base's component and one of the right base's.

        Cached and updated per placement: a new block can only bring its own component closer.
        """
        n = len(self.structure.pieces)
        if self._distance_n == n:
            return self._distance
        comp = self.structure.components()
        if self._distance_n == n - 1 and comp[-1] in (comp[0], comp[1]) and comp[0] != comp[1]:
            other = 1 if comp[-1] == comp[0] else 0
            d = self._region_distance(self.structure.pieces[-1].vertices_real, comp, comp[other])
            self._distance = min(self._distance, d)
        else:
            self._distance = self._full_distance(comp)
            if n == 2:
                self._ground_distance = self._distance
        self._distance_n = n
        return self._distance

    def _region_distance(self, pts: np.ndarray, comp: np.ndarray, root: int) -> float:
        other = np.concatenate([p.vertices_real for i, p in enumerate(self.structure.pieces) if comp[i] == root])
        return float(np.sqrt(((pts[:, None, :] - other[None, :, :]) ** 2).sum(-1)).min())

    def _full_distance(self, comp: np.ndarray) -> float:
        if comp[0] == comp[1]:
            return 0.0
        pts: list[list[np.ndarray]] = [[], []]
        for i, piece in enumerate(self.structure.pieces):
            for side, root in enumerate((comp[0], comp[1])):
                if comp[i] == root:
                    pts[side].append(piece.vertices_real)
        a, b = np.concatenate(pts[0]), np.concatenate(pts[1])
        return float(np.sqrt(((a[:, None, :] - b[None, :, :]) ** 2).sum(-1)).min())

    # ------------------------------------------------------------------ JSON export / import
    def export(self) -> dict[str, Any]:
        """This structure in the stability CLI's JSON form (held blocks marked ``"held"``)."""
        m = self.model
        # the ground triangles depend on the layout, width and gap only: computed once (most of an export's cost)
        ground = _ground_triangles(self.layout, self.structure.n_cols, self.structure.n_rows, self.gap)
        blocks: list[dict[str, Any]] = [{"vertices": [list(v) for v in verts], "support": "ground"} for verts in ground]
        held = set(self.held.values())
        for idx in self.blocks:
            piece = self.structure.pieces[idx]
            blocks.append(
                {
                    "vertices": _rounded(piece.boundary_real()),
                    "support": "held" if idx in held else "free",
                    "type": piece.shape.name,
                    "order": piece.order,
                    "arm": piece.arm,
                }
            )
        return {
            "mu": m.mu,
            "kernel": m.kernel,
            "robot_force": m.robot_force,
            "robot_torque": m.robot_torque,
            "grid": [self.structure.n_cols, self.structure.n_rows],
            "gap": self.gap,
            "layout": self.layout,
            "blocks": blocks,
        }

    @classmethod
    def from_export(cls, data: dict[str, Any]) -> Assembly:
        """Rebuild a lattice assembly from :meth:`export` output (needs the lattice keys)."""
        try:
            n_cols, n_rows = data["grid"]
            asm = cls(
                int(n_cols),
                int(n_rows),
                int(data["gap"]),
                data.get("layout", "centred"),
                data.get("mu", 0.7),
                data.get("kernel", 0.2),
                data.get("robot_force", 1000.0),
                data.get("robot_torque", 0.0),
            )
        except (KeyError, TypeError) as exc:
            raise ValueError(f"a lattice structure needs 'grid': [n_cols, n_rows] and 'gap' keys ({exc})") from None
        lattice_blocks = [b for b in data.get("blocks", []) if b.get("support") != "ground"]
        for b in sorted(lattice_blocks, key=lambda b: b.get("order", 0)):
            shape = block_shape(b.get("type", ""))
            asm.place(shape, _offset_of(shape, b["vertices"]), int(b.get("arm", 0)), hold=False)
        for b in lattice_blocks:
            if b.get("support") == "held":
                asm.hold(int(b["arm"]), 2 + int(b["order"]))
        return asm


@functools.lru_cache(maxsize=128)
def _ground_triangles(layout: str, n_cols: int, n_rows: int, gap: int) -> tuple[tuple[tuple[float, ...], ...], ...]:
    """Rounded real vertices of every ground cell of a layout, built as :class:`Assembly` builds its bases."""
    structure = Structure(n_cols, n_rows)
    for x0, width in base_widths(layout, n_cols, gap):
        structure.add_ground(width, x0)
    return tuple(
        tuple(map(tuple, _rounded(lt.to_real(np.array(lt.cell_vertices(*map(int, cell)), dtype=float)))))
        for piece in structure.pieces
        for cell in piece.cells
    )


def _rounded(v: np.ndarray) -> list[list[float]]:
    return [[round(float(x), 12), round(float(y), 12)] for x, y in v]


def _offset_of(shape: BlockShape, vertices) -> tuple[int, int]:
    """Axial translation that maps ``shape`` onto the polygon ``vertices`` (real coordinates)."""
    v = np.asarray(vertices, dtype=float)
    axial = np.stack([v[:, 0] - v[:, 1] / lt.SQRT3, v[:, 1] * 2 / lt.SQRT3], axis=1)
    rounded = np.rint(axial)
    if np.abs(axial - rounded).max() > 1e-6:
        raise ValueError(f"{shape.name} vertices {vertices!r} are not lattice points")
    got = sorted(map(tuple, rounded.astype(int)))
    ref = sorted(shape.boundary())
    off = (got[0][0] - ref[0][0], got[0][1] - ref[0][1])
    if sorted((a + off[0], b + off[1]) for a, b in ref) != got:
        raise ValueError(f"vertices {vertices!r} are not a translated {shape.name}; allowed types: {', '.join(BLOCK_TYPES)}")
    return off
