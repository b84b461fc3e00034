"""Block shapes on the triangular lattice: hexagon, hourglass in 3 orientations, ground triangles.

A :class:`BlockShape` is a set of lattice cells relative to the origin. Its *outer sides* are grouped by
orientation ``k`` and ordered canonically (along the side's tangent), so "the i-th side of orientation k"
means the same side wherever the block is translated. Translations are integer axial vectors, which map
up triangles to up triangles, so a placement is pure integer arithmetic.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache, cached_property

import numpy as np

from sb3_span.envs import lattice as lt

# The hexagon: the six triangles around lattice vertex (0, 0).
_HEXAGON = ((0, 0, 0), (-1, 0, 0), (0, -1, 0), (0, 0, 1), (-1, 0, 1), (-1, 1, 1))
# Vertical hourglass: trapezoid (U, D, U) on row 0 (long edge at the bottom) glued along its length-1 top
# edge to an inverted trapezoid (D, U, D) whose long edge is on top. 8 outer sides: [2, 1, 1, 2, 1, 1].
_HOURGLASS = ((0, 0, 0), (0, 1, 1), (1, 0, 0), (0, 1, 0), (-1, 2, 1), (0, 2, 1))

#: Every block type: name -> its lattice cells ``(x, y, o)`` relative to the block's origin. A new block type
#: is one row here (:func:`block_shape` and the ``block_types`` check read this table); the experiment ids
#: pin their own lists (:data:`~sb3_span.envs.registration.EXPERIMENT_2_BLOCKS`), so a new row changes no id.
BLOCK_CELLS: dict[str, tuple[tuple[int, int, int], ...]] = {
    "hexagon": _HEXAGON,
    **{f"hourglass-{60 * steps}": tuple(lt.rotate_cell(c, steps) for c in _HOURGLASS) for steps in range(3)},
}
#: Names of the block types, in the order of :data:`BLOCK_CELLS`.
BLOCK_TYPES = tuple(BLOCK_CELLS)


@dataclass(frozen=True)
class Side:
    """An outer side of a shape: the cell it belongs to, its side index d and orientation k."""

    cell: tuple[int, int, int]
    d: int

    @property
    def k(self) -> int:
        return lt.side_orientation(self.cell[2], self.d)

    def vertices(self) -> tuple[tuple[int, int], tuple[int, int]]:
        """Axial end points, counter-clockwise around the owning shape."""
        return lt.side_vertices(*self.cell, self.d)


@dataclass(frozen=True)
class BlockShape:
    """A rigid block made of lattice triangles (density 1: weight = number of triangles, g = 1)."""

    name: str
    cells: tuple[tuple[int, int, int], ...]
    sides_by_k: tuple[tuple[Side, ...], ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if len(set(self.cells)) != len(self.cells) or not self.cells:
            raise ValueError(f"block {self.name!r}: cells must be distinct and non-empty, got {self.cells!r}")
        object.__setattr__(self, "sides_by_k", _outer_sides(self.cells))

    @cached_property
    def cell_array(self) -> np.ndarray:
        a = np.array(self.cells, dtype=np.int64)
        a.flags.writeable = False
        return a

    @property
    def weight(self) -> float:
        return float(len(self.cells))

    @property
    def n_sides(self) -> int:
        return sum(len(s) for s in self.sides_by_k)

    def side_counts(self) -> tuple[int, ...]:
        """Number of outer sides per orientation k0..k5."""
        return tuple(len(s) for s in self.sides_by_k)

    def centroid(self) -> np.ndarray:
        """Real centroid (all triangles have equal area)."""
        return self._centroid.copy()

    @cached_property
    def _centroid(self) -> np.ndarray:
        return np.mean([lt.cell_centroid(*c) for c in self.cells], axis=0)

    @cached_property
    def outer_sides(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """All outer sides as arrays: neighbour cells across them (n, 3), real end points (n, 2, 2) and
        outward unit normals (n, 2), relative to offset (0, 0). Used to read contacts off the grid."""
        sides = [side for group in self.sides_by_k for side in group]
        nb = np.array([lt.neighbour(*sd.cell, sd.d) for sd in sides], dtype=np.int64)
        ends = lt.to_real(np.array([sd.vertices() for sd in sides], dtype=float))
        normals = lt.SIDE_NORMALS[[sd.k for sd in sides]]
        return nb, ends, normals

    @cached_property
    def outer_flags(self) -> np.ndarray:
        """(n_cells, 3) bool: side d of each cell is an outer side of the shape."""
        cellset = set(self.cells)
        return np.array([[lt.neighbour(*c, d) not in cellset for d in range(3)] for c in self.cells], dtype=bool)

    @cached_property
    def vertex_array(self) -> np.ndarray:
        """Distinct axial vertices of all cells (n, 2)."""
        return np.array(sorted({v for c in self.cells for v in lt.cell_vertices(*c)}), dtype=np.int64)

    def area(self) -> float:
        return len(self.cells) * lt.SQRT3 / 4.0

    def boundary(self) -> list[tuple[int, int]]:
        """Axial boundary vertices, counter-clockwise, every unit edge listed (collinear points kept)."""
        return list(self._boundary)

    @cached_property
    def _boundary(self) -> tuple[tuple[int, int], ...]:
        return tuple(boundary_of(self.cells))


def _outer_sides(cells: tuple[tuple[int, int, int], ...]) -> tuple[tuple[Side, ...], ...]:
    cellset = set(cells)
    groups: list[list[Side]] = [[] for _ in range(6)]
    for c in cells:
        for d in range(3):
            if lt.neighbour(*c, d) not in cellset:
                groups[lt.side_orientation(c[2], d)].append(Side(c, d))
    out = []
    for k, group in enumerate(groups):
        tangent = np.array([-lt.SIDE_NORMALS[k][1], lt.SIDE_NORMALS[k][0]])
        # Order along the tangent of orientation k: translation-invariant, so side numbers are stable.
        group.sort(key=lambda s: float(lt.to_real(np.mean(s.vertices(), axis=0)) @ tangent))
        out.append(tuple(group))
    return tuple(out)


def boundary_of(cells) -> list[tuple[int, int]]:
    """Counter-clockwise boundary loop of a simply connected set of cells, as axial vertices."""
    cellset: set[tuple[int, int, int]] = set(map(tuple, cells))
    nxt: dict[tuple[int, int], tuple[int, int]] = {}
    for c in cellset:
        for d in range(3):
            if lt.neighbour(*c, d) not in cellset:
                a, b = lt.side_vertices(*c, d)
                if a in nxt:
                    raise ValueError(f"cells {sorted(cellset)!r} touch themselves at vertex {a}: not a simple polygon")
                nxt[a] = b
    start = min(nxt)
    loop = [start]
    while (v := nxt[loop[-1]]) != start:
        loop.append(v)
    if len(loop) != len(nxt):
        raise ValueError(f"cells {sorted(cellset)!r} do not form one simply connected block")
    return loop


@cache
def block_shape(name: str) -> BlockShape:
    """The block shape called ``name`` (a row of :data:`BLOCK_CELLS`)."""
    if name not in BLOCK_CELLS:
        raise ValueError(f"unknown block type {name!r}; allowed: {', '.join(BLOCK_CELLS)}")
    return BlockShape(name, BLOCK_CELLS[name])


@cache
def ground_shape(n_triangles: int) -> BlockShape:
    """A ground base of ``n_triangles`` down triangles on row 0 starting at x = 0 (flat top at y = 0)."""
    if n_triangles < 1:
        raise ValueError(f"a ground base needs at least 1 triangle, got {n_triangles}")
    return BlockShape(f"ground-{n_triangles}", tuple((x, 0, lt.DOWN) for x in range(n_triangles)))
