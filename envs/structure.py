"""A structure on a bounded lattice grid: grounds, placed blocks, relative placement and contacts.

Occupancy is an integer array ``occ[x, y, o]`` (-1 empty, otherwise the index of the piece in
``Structure.pieces``). Contacts are read off lattice adjacency, never searched geometrically.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from sb3_span.envs import lattice as lt
from sb3_span.envs.blocks import BlockShape, Side, block_shape, ground_shape


@dataclass
class Piece:
    """A ground base or a placed block."""

    shape: BlockShape
    offset: tuple[int, int]  # axial translation of the shape's cells
    is_ground: bool
    arm: int = -1  # arm that placed it (-1 for grounds)
    order: int = -1  # 0-based placement index (-1 for grounds)

    def __post_init__(self) -> None:
        c = self.shape.cell_array + np.array([self.offset[0], self.offset[1], 0])
        c.flags.writeable = False
        self.cells = c  # absolute cells (n, 3), fixed: pieces never move

    @cached_property
    def vertices_real(self) -> np.ndarray:
        """Distinct real vertices of all cells (n, 2)."""
        return lt.to_real((self.shape.vertex_array + np.array(self.offset)).astype(float))

    @property
    def weight(self) -> float:
        return self.shape.weight

    def centroid(self) -> np.ndarray:
        return self.shape.centroid() + lt.to_real(np.array(self.offset, dtype=float))

    def cell_index(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(o, y, x) index arrays of the cells, for stamping observation channels."""
        return self.cells[:, 2], self.cells[:, 1], self.cells[:, 0]

    def side(self, k: int, i: int) -> tuple[int, int, int, int]:
        """Absolute (x, y, o, d) of the i-th outer side of orientation k."""
        s: Side = self.shape.sides_by_k[k][i]
        return s.cell[0] + self.offset[0], s.cell[1] + self.offset[1], s.cell[2], s.d

    def boundary_real(self) -> np.ndarray:
        b = np.array(self.shape.boundary(), dtype=float) + np.array(self.offset, dtype=float)
        return lt.to_real(b)


@dataclass(frozen=True)
class Contact:
    """A shared unit side between piece ``a`` (the older one) and piece ``b`` (the newer one).

    ``p0, p1`` are the real end points; ``normal`` is the unit normal pointing from ``a`` into ``b``.
    """

    a: int
    b: int
    p0: tuple[float, float]
    p1: tuple[float, float]
    normal: tuple[float, float]


PAD = 12  # border of the padded occupancy: wider than any candidate's reach beyond the grid (<= 7 cells)


def blocked_at(blocked: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """``blocked`` looked up at cells (..., 3): True where off the grid or occupied.

    Cells must lie within PAD of the grid, which holds for every candidate placement (a candidate touches a
    placed piece, and no block is more than 4 cells across); :meth:`Structure.fits` checks arbitrary offsets.
    """
    return blocked[cells[..., 0] + PAD, cells[..., 1] + PAD, cells[..., 2]]


class Structure:
    """Grounds and blocks on an ``n_cols`` x ``n_rows`` grid (cells with 0 <= x < n_cols, 0 <= y < n_rows)."""

    def __init__(self, n_cols: int, n_rows: int) -> None:
        for name, v in (("n_cols", n_cols), ("n_rows", n_rows)):
            if not isinstance(v, (int, np.integer)) or v < 2:
                raise ValueError(f"{name} must be an integer >= 2, got {v!r}")
        self.n_cols, self.n_rows = int(n_cols), int(n_rows)
        self.occ = np.full((self.n_cols, self.n_rows, 2), -1, dtype=np.int64)
        # ``blocked`` is occupancy padded by PAD cells of "blocked" border: one gather answers both
        # "on the grid?" and "free?" for candidate cells (indices are clipped into the padded array).
        self.blocked = np.ones((self.n_cols + 2 * PAD, self.n_rows + 2 * PAD, 2), dtype=bool)
        self.blocked[PAD:-PAD, PAD:-PAD] = False
        self.pieces: list[Piece] = []
        self.contacts: list[Contact] = []
        self._contacts_of: list[list[int]] = []  # per piece: indices into self.contacts
        self._components: np.ndarray | None = None  # cache, reset on every change

    # ------------------------------------------------------------------ construction
    def add_ground(self, n_triangles: int, x0: int) -> int:
        """Add a ground base of ``n_triangles`` down triangles on row 0 from column ``x0``; returns its index."""
        return self._add(Piece(ground_shape(n_triangles), (x0, 0), True))

    def place(self, shape: BlockShape | str, offset: tuple[int, int], arm: int) -> int:
        """Place a block at an absolute axial offset (must be on the grid and free); returns its index."""
        shape = block_shape(shape) if isinstance(shape, str) else shape
        n_blocks = sum(not p.is_ground for p in self.pieces)
        return self._add(Piece(shape, (int(offset[0]), int(offset[1])), False, arm=arm, order=n_blocks))

    def _add(self, piece: Piece) -> int:
        cells = piece.cells
        if not lt.in_grid(cells, self.n_cols, self.n_rows).all():
            raise ValueError(f"{piece.shape.name} at offset {piece.offset} leaves the {self.n_cols}x{self.n_rows} grid")
        occupied = self.occ[cells[:, 0], cells[:, 1], cells[:, 2]]
        if occupied.max() >= 0:
            raise ValueError(f"{piece.shape.name} at offset {piece.offset} overlaps piece {int(occupied.max())}")
        idx = len(self.pieces)
        self._components = None
        self.pieces.append(piece)
        self.occ[cells[:, 0], cells[:, 1], cells[:, 2]] = idx
        self.blocked[cells[:, 0] + PAD, cells[:, 1] + PAD, cells[:, 2]] = True
        self._contacts_of.append([])
        for c in self._new_contacts(idx):
            self._contacts_of[c.a].append(len(self.contacts))
            self._contacts_of[c.b].append(len(self.contacts))
            self.contacts.append(c)
        return idx

    def remove_last(self) -> Piece:
        """Undo the last addition."""
        idx = len(self.pieces) - 1
        self._components = None
        piece = self.pieces.pop()
        cells = piece.cells
        self.occ[cells[:, 0], cells[:, 1], cells[:, 2]] = -1
        self.blocked[cells[:, 0] + PAD, cells[:, 1] + PAD, cells[:, 2]] = False
        n_own = len(self._contacts_of.pop())
        for ci in range(len(self.contacts) - n_own, len(self.contacts)):
            self._contacts_of[self.contacts[ci].a].remove(ci)
        del self.contacts[len(self.contacts) - n_own :]
        assert all(c.b < idx for c in self.contacts)
        return piece

    def _new_contacts(self, idx: int) -> list[Contact]:
        piece = self.pieces[idx]
        nb_rel, ends_rel, normals = piece.shape.outer_sides
        nb = nb_rel + np.array([piece.offset[0], piece.offset[1], 0])
        inside = lt.in_grid(nb, self.n_cols, self.n_rows)
        other = np.full(len(nb), -1, dtype=np.int64)
        other[inside] = self.occ[nb[inside, 0], nb[inside, 1], nb[inside, 2]]
        hit = np.flatnonzero(other >= 0)
        if not len(hit):
            return []
        shift = lt.to_real(np.array(piece.offset, dtype=float))
        ends = ends_rel[hit] + shift
        # The new piece's outward normal points into the other piece: flip it (normals point older -> newer).
        return [
            Contact(int(other[h]), idx, tuple(e[0]), tuple(e[1]), tuple(-normals[h])) for h, e in zip(hit, ends, strict=True)
        ]

    # ------------------------------------------------------------------ queries
    @property
    def n_blocks(self) -> int:
        return sum(not p.is_ground for p in self.pieces)

    def contacts_of(self, idx: int) -> list[Contact]:
        return [self.contacts[i] for i in self._contacts_of[idx]]

    def touching(self, idx: int) -> set[int]:
        """Pieces sharing at least one side with piece ``idx``."""
        return {c.a if c.b == idx else c.b for c in self.contacts_of(idx)}

    def relative_offset(self, support: int, k_new: int, i_sup: int, shape: BlockShape, i_new: int) -> tuple[int, int] | None:
        """Offset that puts side ``i_new`` of orientation ``k_new`` of ``shape`` against side ``i_sup`` of
        orientation ``(k_new + 3) % 6`` of piece ``support``; None if either side number does not exist."""
        k_sup = lt.mating_orientation(k_new)
        sup = self.pieces[support]
        if i_sup >= len(sup.shape.sides_by_k[k_sup]) or i_new >= len(shape.sides_by_k[k_new]):
            return None
        x, y, o, d = sup.side(k_sup, i_sup)
        target = lt.neighbour(x, y, o, d)  # the cell the new block's side cell must land on
        s = shape.sides_by_k[k_new][i_new]
        return target[0] - s.cell[0], target[1] - s.cell[1]

    def place_against(self, support: int, k_new: int, i_sup: int, shape: BlockShape | str, i_new: int, arm: int) -> int:
        """Place ``shape`` with its side ``i_new`` of orientation ``k_new`` against side ``i_sup`` of orientation
        ``(k_new + 3) % 6`` of piece ``support``; raises ValueError naming any side that does not exist."""
        shape = block_shape(shape) if isinstance(shape, str) else shape
        if not 0 <= support < len(self.pieces):
            raise ValueError(f"support piece {support!r} does not exist; pieces are 0..{len(self.pieces) - 1}")
        if k_new not in range(6):
            raise ValueError(f"side orientation k={k_new!r} is not allowed; allowed: 0..5")
        k_sup = lt.mating_orientation(k_new)
        n_sup = len(self.pieces[support].shape.sides_by_k[k_sup])
        if not 0 <= i_sup < n_sup:
            raise ValueError(
                f"piece {support} has {n_sup} side(s) of orientation k{k_sup}: i_sup={i_sup!r} must be in 0..{n_sup - 1}"
            )
        n_new = len(shape.sides_by_k[k_new])
        if not 0 <= i_new < n_new:
            raise ValueError(
                f"a {shape.name} has {n_new} side(s) of orientation k{k_new}: i_new={i_new!r} must be in 0..{n_new - 1}"
            )
        offset = self.relative_offset(support, k_new, i_sup, shape, i_new)
        assert offset is not None  # both side numbers were checked above
        return self.place(shape, offset, arm)

    def fits(self, shape: BlockShape, offset: tuple[int, int]) -> bool:
        """True if ``shape`` at ``offset`` is on the grid and overlaps nothing."""
        c = shape.cell_array + np.array([offset[0], offset[1], 0])
        if not lt.in_grid(c, self.n_cols, self.n_rows).all():
            return False
        return not blocked_at(self.blocked, c).any()

    def components(self) -> np.ndarray:
        """Connected component label of every piece under side contacts (the smallest piece index in it)."""
        if self._components is None:
            self._components = self._label_components()
        return self._components

    def _label_components(self) -> np.ndarray:
        n = len(self.pieces)
        label = np.arange(n)

        def find(i: int) -> int:
            while label[i] != i:
                label[i] = label[label[i]]
                i = label[i]
            return i

        for c in self.contacts:
            ra, rb = find(c.a), find(c.b)
            if ra != rb:
                label[max(ra, rb)] = min(ra, rb)
        return np.array([find(i) for i in range(n)])
