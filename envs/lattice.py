"""Isometric triangular lattice in integer axial coordinates.

Conventions (those of the paper's code, see ``docs/concepts.md``):

* basis ``e1 = (1, 0)``, ``e2 = (1/2, sqrt(3)/2)``, edge length 1; a lattice *vertex* ``(a, b)`` sits at
  ``a * e1 + b * e2``;
* a *cell* is a triangle ``(x, y, o)``: ``o = 0`` is the **up** triangle with vertices
  ``p, p + e1, p + e2`` (above line ``y``), ``o = 1`` the **down** triangle with vertices
  ``p, p + e1, p + e1 - e2`` (below line ``y``), where ``p = x * e1 + y * e2``;
* a *side* ``(x, y, o, d)`` with ``d`` in ``{0, 1, 2}``; for an up triangle ``d = 0`` is the bottom,
  ``d = 1`` the right and ``d = 2`` the left side; the side orientation is ``k = 3 * o + d`` with
  outward normals k0 down, k1 30 deg, k2 150 deg, k3 up, k4 210 deg, k5 -30 deg;
* a side of orientation ``k`` always mates with a side of orientation ``(k + 3) % 6``.

Everything is integer arithmetic; real coordinates are only produced for geometry output.
"""

from __future__ import annotations

import numpy as np

SQRT3 = float(np.sqrt(3.0))

UP, DOWN = 0, 1

#: Outward normal angle (degrees) of each side orientation k = 3 * o + d.
SIDE_NORMAL_DEG = (-90.0, 30.0, 150.0, 90.0, 210.0, -30.0)

#: Unit outward normals, shape (6, 2).
SIDE_NORMALS = np.array([[np.cos(np.radians(a)), np.sin(np.radians(a))] for a in SIDE_NORMAL_DEG])

# Vertex offsets (axial) of each cell orientation, counter-clockwise.
_CELL_VERTICES = {
    UP: ((0, 0), (1, 0), (0, 1)),
    DOWN: ((0, 0), (1, -1), (1, 0)),
}

# Side d of an orientation as a pair of vertex offsets (start, end), counter-clockwise around the cell.
_SIDE_VERTICES = {
    (UP, 0): ((0, 0), (1, 0)),
    (UP, 1): ((1, 0), (0, 1)),
    (UP, 2): ((0, 1), (0, 0)),
    (DOWN, 0): ((1, 0), (0, 0)),
    (DOWN, 1): ((0, 0), (1, -1)),
    (DOWN, 2): ((1, -1), (1, 0)),
}


def mating_orientation(k: int) -> int:
    """Orientation of the side that mates with a side of orientation ``k``."""
    return (k + 3) % 6


def side_orientation(o: int, d: int) -> int:
    """Orientation ``k = 3 * o + d`` of side ``d`` of a cell with orientation ``o``."""
    return 3 * o + d


def neighbour(x: int, y: int, o: int, d: int) -> tuple[int, int, int]:
    """Cell across side ``d`` of cell ``(x, y, o)`` (the side index ``d`` is the same on both cells)."""
    if d == 0:
        return x, y, 1 - o
    if d == 1:
        return x, y + 1 - 2 * o, 1 - o
    if d == 2:
        return x - 1 + 2 * o, y + 1 - 2 * o, 1 - o
    raise ValueError(f"side index d={d!r} is not one of 0, 1, 2")


def neighbours_array(cells: np.ndarray) -> np.ndarray:
    """Vectorised :func:`neighbour`: ``cells`` (n, 3) -> neighbours (n, 3, 3) indexed [cell, d, xyo]."""
    cells = np.asarray(cells, dtype=np.int64).reshape(-1, 3)
    x, y, o = cells[:, 0], cells[:, 1], cells[:, 2]
    s = 1 - 2 * o
    out = np.empty((len(cells), 3, 3), dtype=np.int64)
    out[:, :, 2] = (1 - o)[:, None]
    out[:, 0, 0], out[:, 0, 1] = x, y
    out[:, 1, 0], out[:, 1, 1] = x, y + s
    out[:, 2, 0], out[:, 2, 1] = x - s, y + s
    return out


def cell_vertices(x: int, y: int, o: int) -> list[tuple[int, int]]:
    """The three axial vertices of a cell, counter-clockwise."""
    return [(x + dx, y + dy) for dx, dy in _CELL_VERTICES[o]]


def side_vertices(x: int, y: int, o: int, d: int) -> tuple[tuple[int, int], tuple[int, int]]:
    """Axial end points (start, end) of side ``d`` of a cell, counter-clockwise around that cell."""
    (ax, ay), (bx, by) = _SIDE_VERTICES[(o, d)]
    return (x + ax, y + ay), (x + bx, y + by)


_AXIAL_TO_REAL = np.array([[1.0, 0.0], [0.5, SQRT3 / 2.0]])


def to_real(axial: np.ndarray | tuple[float, float]) -> np.ndarray:
    """Convert axial coordinates (..., 2) to real Cartesian coordinates with edge length 1."""
    return np.asarray(axial, dtype=float) @ _AXIAL_TO_REAL


def cell_centroid(x: int, y: int, o: int) -> np.ndarray:
    """Real centroid of a cell."""
    return np.array([x + y / 2.0 + 0.5, y * SQRT3 / 2.0 + (1 - 2 * o) / (2.0 * SQRT3)])


def cell_from_vertices(verts: list[tuple[int, int]]) -> tuple[int, int, int]:
    """Identify the cell whose three axial vertices are ``verts`` (any order)."""
    vs = sorted(verts)
    a, b = vs[0]
    for o in (UP, DOWN):
        for cand in ((a, b), (a, b + 1), (a - 1, b + 1)):
            if sorted(cell_vertices(*cand, o)) == vs:
                return cand[0], cand[1], o
    raise ValueError(f"vertices {verts!r} are not the corners of one lattice triangle")


def rotate_axial(a: int, b: int, steps: int) -> tuple[int, int]:
    """Rotate axial vertex ``(a, b)`` about the origin by ``steps`` x 60 deg counter-clockwise.

    A 60 deg rotation maps e1 -> e2 and e2 -> e2 - e1, hence (a, b) -> (-b, a + b).
    """
    for _ in range(steps % 6):
        a, b = -b, a + b
    return a, b


def rotate_cell(cell: tuple[int, int, int], steps: int) -> tuple[int, int, int]:
    """Rotate a cell about the origin vertex by ``steps`` x 60 deg (up and down swap on odd steps)."""
    return cell_from_vertices([rotate_axial(a, b, steps) for a, b in cell_vertices(*cell)])


def in_grid(cells: np.ndarray, n_cols: int, n_rows: int) -> np.ndarray:
    """Boolean mask of cells (..., 3) inside a grid of ``n_cols`` x ``n_rows`` (all orientations)."""
    c = np.asarray(cells)
    return (c[..., 0] >= 0) & (c[..., 0] < n_cols) & (c[..., 1] >= 0) & (c[..., 1] < n_rows)
