"""Lattice invariants and block shapes."""

import math

import numpy as np
import pytest

from sb3_span.envs import lattice as lt
from sb3_span.envs.blocks import BLOCK_TYPES, BlockShape, block_shape, boundary_of, ground_shape
from sb3_span.envs.polygons import polygon_centroid, signed_area

CELLS = [(x, y, o) for x in range(-2, 3) for y in range(-2, 3) for o in (0, 1)]


@pytest.mark.parametrize("cell", CELLS)
def test_neighbour_is_an_involution_and_sides_mate(cell):
    for d in range(3):
        nb = lt.neighbour(*cell, d)
        assert nb[2] == 1 - cell[2]
        assert lt.neighbour(*nb, d) == cell
        k, k_nb = lt.side_orientation(cell[2], d), lt.side_orientation(nb[2], d)
        assert k_nb == lt.mating_orientation(k)
        # the shared side is the same edge, traversed in opposite directions (both cells counter-clockwise)
        a, b = lt.side_vertices(*cell, d)
        assert lt.side_vertices(*nb, d) == (b, a)
        # outward normals are opposite
        assert np.allclose(lt.SIDE_NORMALS[k], -lt.SIDE_NORMALS[k_nb])


@pytest.mark.parametrize("cell", CELLS)
def test_real_geometry_of_cells(cell):
    tri = lt.to_real(np.array(lt.cell_vertices(*cell), dtype=float))
    assert signed_area(tri) == pytest.approx(math.sqrt(3) / 4)  # counter-clockwise, unit edges
    assert np.allclose(tri.mean(axis=0), lt.cell_centroid(*cell))
    for d in range(3):
        a, b = lt.to_real(np.array(lt.side_vertices(*cell, d), dtype=float))
        assert np.linalg.norm(b - a) == pytest.approx(1.0)
        # the outward normal points away from the centroid
        assert np.dot((a + b) / 2 - lt.cell_centroid(*cell), lt.SIDE_NORMALS[lt.side_orientation(cell[2], d)]) > 0


def test_up_is_above_and_down_below_its_line():
    up, down = lt.cell_centroid(0, 0, lt.UP), lt.cell_centroid(0, 0, lt.DOWN)
    assert up[1] > 0 > down[1]
    assert lt.SIDE_NORMAL_DEG == (-90.0, 30.0, 150.0, 90.0, 210.0, -30.0)


def test_rotation_by_six_steps_is_identity_and_cells_round_trip():
    for cell in CELLS:
        assert lt.rotate_cell(cell, 6) == cell
        assert lt.cell_from_vertices(lt.cell_vertices(*cell)) == cell
        assert lt.rotate_cell(cell, 1)[2] == 1 - cell[2]
    with pytest.raises(ValueError, match="not the corners"):
        lt.cell_from_vertices([(0, 0), (2, 0), (0, 1)])
    with pytest.raises(ValueError, match="side index"):
        lt.neighbour(0, 0, 0, 3)


def test_neighbours_array_matches_scalar_rule():
    arr = lt.neighbours_array(np.array(CELLS))
    for i, cell in enumerate(CELLS):
        for d in range(3):
            assert tuple(arr[i, d]) == lt.neighbour(*cell, d)


HEX_AREA = 6 * math.sqrt(3) / 4


@pytest.mark.parametrize(
    "name,counts",
    [
        ("hexagon", (1, 1, 1, 1, 1, 1)),
        ("hourglass-0", (2, 1, 1, 2, 1, 1)),
        ("hourglass-60", (1, 1, 2, 1, 1, 2)),
        ("hourglass-120", (1, 2, 1, 1, 2, 1)),
    ],
)
def test_block_shapes(name, counts):
    shape = block_shape(name)
    assert len(shape.cells) == 6 and shape.weight == 6.0
    assert shape.side_counts() == counts
    poly = lt.to_real(np.array(shape.boundary(), dtype=float))
    assert len(poly) == shape.n_sides  # every unit edge listed
    assert signed_area(poly) == pytest.approx(HEX_AREA)
    assert np.allclose(polygon_centroid(poly), shape.centroid())


def test_hexagon_is_regular_around_its_vertex():
    poly = lt.to_real(np.array(block_shape("hexagon").boundary(), dtype=float))
    assert np.allclose(np.linalg.norm(poly, axis=1), 1.0)
    assert np.allclose(block_shape("hexagon").centroid(), 0.0)
    angles = sorted(np.degrees(np.arctan2(poly[:, 1], poly[:, 0])) % 360)
    assert np.allclose(angles, [0, 60, 120, 180, 240, 300])


def test_hourglass_waist_is_one_edge_and_rotations_are_rotations():
    base = block_shape("hourglass-0")
    poly = lt.to_real(np.array(base.boundary(), dtype=float))
    width = lambda y: np.ptp(poly[np.isclose(poly[:, 1], y), 0])  # noqa: E731
    h = math.sqrt(3) / 2
    assert width(0) == pytest.approx(2) and width(2 * h) == pytest.approx(2) and width(h) == pytest.approx(1)
    for steps, name in ((1, "hourglass-60"), (2, "hourglass-120")):
        rotated = sorted(lt.rotate_cell(c, steps) for c in base.cells)
        assert rotated == sorted(block_shape(name).cells)


@pytest.mark.parametrize("name", BLOCK_TYPES)
@pytest.mark.parametrize("shift", [(3, 0), (0, 2), (-4, 5)])
def test_side_numbering_is_translation_invariant(name, shift):
    """The i-th side of orientation k of a translated block is the translated i-th side of the block."""
    shape = block_shape(name)
    moved = BlockShape(name, tuple((x + shift[0], y + shift[1], o) for x, y, o in shape.cells))
    assert [len(g) for g in moved.sides_by_k] == [len(g) for g in shape.sides_by_k]
    for k, (sides, moved_sides) in enumerate(zip(shape.sides_by_k, moved.sides_by_k, strict=True)):
        for i, (side, moved_side) in enumerate(zip(sides, moved_sides, strict=True)):
            expected = tuple((vx + shift[0], vy + shift[1]) for vx, vy in side.vertices())
            assert moved_side.vertices() == expected and moved_side.d == side.d, (name, shift, k, i)


def test_sides_are_ordered_along_the_tangent():
    shape = block_shape("hourglass-0")
    xs = [lt.to_real(np.mean(s.vertices(), axis=0))[0] for s in shape.sides_by_k[0]]
    t = np.array([-lt.SIDE_NORMALS[0][1], lt.SIDE_NORMALS[0][0]])  # tangent of k0 is +x
    assert np.dot(t, [1, 0]) == pytest.approx(1) and xs == sorted(xs) and len(set(xs)) == len(xs)


def test_bad_block_input():
    with pytest.raises(ValueError, match=r"unknown block type 'triangle'.*hexagon"):
        block_shape("triangle")
    with pytest.raises(ValueError, match="hourglass-45"):
        block_shape("hourglass-45")
    with pytest.raises(ValueError, match="at least 1 triangle"):
        ground_shape(0)
    with pytest.raises(ValueError, match=r"simple polygon|simply connected"):
        boundary_of([(0, 0, 1), (1, 0, 1)])  # two ground triangles touch at a vertex only


def test_all_block_types_listed():
    assert BLOCK_TYPES == ("hexagon", "hourglass-0", "hourglass-60", "hourglass-120")
