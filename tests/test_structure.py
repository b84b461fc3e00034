"""Hand-built structures: layouts, placement, contacts, export/import, and incremental vs fresh LPs."""

import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sb3_span.envs.assembly import Assembly, base_widths, max_gap
from sb3_span.envs.blocks import block_shape
from sb3_span.envs.polygons import check_structure
from sb3_span.envs.stability import check_linprog
from sb3_span.envs.structure import Structure
from sb3_span.envs.task import SpanTask


def hexagon_axial(cx: float, row: int) -> tuple[int, int]:
    """Offset of the hexagon whose centre is at real x = cx on hexagon row ``row`` (centre y = row * sqrt(3)/2)."""
    return int(round(cx - row / 2)), row  # noqa: RUF046


ARCH_GAP3 = [(4.5, 1), (6, 2), (7.5, 3), (9, 2), (10.5, 1)]  # a 5-hexagon arch over a gap of 3 (centred, 15 cols)


def build(asm, seq, arms):
    for (cx, row), arm in zip(seq, arms, strict=False):
        if arm in asm.held:
            asm.release(arm)
            assert asm.check().stable
        asm.place("hexagon", hexagon_axial(cx, row), arm)


@pytest.mark.parametrize(
    "layout,gap,expected",
    [
        ("centred", 3, ((0, 6), (9, 6))),
        ("centred", 4, ((0, 6), (10, 5))),
        ("long_left", 3, ((0, 11), (14, 1))),
        ("long_left", 13, ((0, 1), (14, 1))),
    ],
)
def test_ground_layouts(layout, gap, expected):
    assert base_widths(layout, 15, gap) == expected
    asm = Assembly(15, 8, gap, layout)
    (x0, w0), (x1, _w1) = expected
    assert asm.free_distance() == pytest.approx(x1 - (x0 + w0))  # gap = clear distance between the bases
    assert x1 - (x0 + w0) == gap


def test_experiment_2_grid_fits_gap_19():
    assert max_gap(30) >= 19
    Assembly(30, 20, 19, "long_left")


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(n_cols=15, n_rows=8, gap=14), r"gap=14 does not fit.*1\.\.13"),
        (dict(n_cols=15, n_rows=8, gap=0), "gap=0"),
        (dict(n_cols=15, n_rows=8, gap=3, layout="diagonal"), "unknown layout 'diagonal'"),
        (dict(n_cols=1, n_rows=8, gap=3), "n_cols must be an integer >= 2"),
        (dict(n_cols=15, n_rows=8, gap=3, mu=-1), "mu=-1"),
        (dict(n_cols=15, n_rows=8, gap=3, kernel=1.5), "kernel=1.5"),
    ],
)
def test_bad_assembly_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Assembly(**kwargs)


def test_arch_over_gap_3_needs_alternating_holds():
    """The paper's Figure 3: an arm may release only because the other one holds."""
    asm = Assembly(15, 8, 3)
    build(asm, ARCH_GAP3[:3], [0, 1, 0])
    # now arm 0 holds block 2 (the keystone), arm 1 holds block 1; releasing arm 1 is fine only while arm 0 holds
    asm.release(1)
    assert asm.check().stable
    asm.hold(1, 3)
    asm.release(0)
    assert not asm.check().stable  # the half arch cannot stand on arm 1 alone: it rotates off the base
    asm.hold(0, 4)
    build(asm, ARCH_GAP3[3:], [1, 0])
    assert asm.linked()
    for arm in (0, 1):
        asm.release(arm)
    assert asm.check().stable
    assert asm.model.margin() > 0


def test_relative_placement_and_contacts():
    s = Structure(15, 8)
    s.add_ground(6, 0)
    hexagon = block_shape("hexagon")
    # the new hexagon's bottom side (k0) against side 1 of the ground's top sides (k3); sides of one
    # orientation are numbered counter-clockwise around their piece, so top sides run right to left
    off = s.relative_offset(0, 0, 1, hexagon, 0)
    assert off == (4, 1)
    idx = s.place(hexagon, off, arm=0)
    contacts = s.contacts_of(idx)
    assert len(contacts) == 1 and contacts[0].a == 0 and contacts[0].normal == pytest.approx((0, 1))
    assert sorted([contacts[0].p0[0], contacts[0].p1[0]]) == pytest.approx([4, 5])
    assert s.relative_offset(0, 0, 6, hexagon, 0) is None  # the base has 6 top sides: 0..5
    with pytest.raises(ValueError, match="overlaps piece 1"):
        s.place(hexagon, off, arm=1)
    with pytest.raises(ValueError, match="leaves the 15x8 grid"):
        s.place(hexagon, (0, 1), arm=1)
    # a hexagon nested between two others touches both
    s.place(hexagon, (7, 1), arm=1)
    nested = s.place(hexagon, (5, 2), arm=0)
    assert s.touching(nested) == {1, 2}


def test_export_is_the_cli_form_and_round_trips():
    asm = Assembly(15, 8, 3)
    build(asm, ARCH_GAP3, [0, 1, 0, 1, 0])
    data = asm.export()
    json.dumps(data)  # plain JSON
    blocks = [b for b in data["blocks"] if b["support"] != "ground"]
    assert [b["order"] for b in blocks] == [0, 1, 2, 3, 4]
    assert [b["arm"] for b in blocks] == [0, 1, 0, 1, 0]
    assert [b["support"] for b in blocks] == ["free", "free", "free", "held", "held"]
    assert all(b["type"] == "hexagon" for b in blocks)
    assert check_structure(data)["stable"] is asm.check().stable is True
    again = Assembly.from_export(data)
    assert again.export() == data
    for arm in (0, 1):
        asm.release(arm)
    assert check_structure(asm.export())["stable"] is True


def test_exported_ground_is_every_base_cell_and_each_export_is_its_own_copy():
    from sb3_span.envs import lattice as lt

    for layout, n_cols, gap in (("centred", 15, 3), ("long_left", 30, 11)):
        asm = Assembly(n_cols, 20, gap, layout)
        ground = [b["vertices"] for b in asm.export()["blocks"] if b["support"] == "ground"]
        cells = [c for piece in asm.structure.pieces[:2] for c in piece.cells]
        assert len(ground) == len(cells) == n_cols - gap
        for verts, cell in zip(ground, cells, strict=True):
            expected = lt.to_real(np.array(lt.cell_vertices(*map(int, cell)), dtype=float))
            np.testing.assert_allclose(verts, expected, atol=1e-12)
        first = asm.export()
        first["blocks"][0]["vertices"][0][0] = 99.0  # a consumer that edits its copy
        assert asm.export()["blocks"][0]["vertices"][0][0] != 99.0


def test_import_rejects_non_lattice_polygons():
    asm = Assembly(15, 8, 3)
    asm.place("hexagon", (4, 1), 0)
    data = asm.export()
    data["blocks"][-1]["vertices"][0][0] += 0.3
    with pytest.raises(ValueError, match=r"not lattice points|not a translated hexagon"):
        Assembly.from_export(data)
    data = asm.export()
    data["blocks"][-1]["type"] = "hourglass-0"
    with pytest.raises(ValueError, match="not a translated hourglass-0"):
        Assembly.from_export(data)
    with pytest.raises(ValueError, match="needs 'grid'"):
        Assembly.from_export({"blocks": []})


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31 - 1), hourglass=st.booleans())
def test_incremental_lp_agrees_with_fresh_solves(seed, hourglass):
    """Random legal build sequences with holds, releases and undos: the live incremental model, a fresh
    scipy linprog of its matrix and a fresh polygon build of its export give the same verdicts."""
    rng = np.random.default_rng(seed)
    blocks = ("hexagon", "hourglass-0", "hourglass-60", "hourglass-120") if hourglass else ("hexagon",)
    task = SpanTask(n_cols=12, n_rows=8, block_types=blocks, support="any", gap_range=(1, 6), max_steps=12)
    task.reset(int(rng.integers(1, 7)))
    asm = task.asm
    for step in range(10):
        legal = np.flatnonzero(task.placement_mask())
        if not len(legal):
            break
        t, off = task.placement(int(rng.choice(legal)))
        arm = step % 2
        asm.release(arm)
        idx = asm.place(task.shapes[t], off, arm, hold=bool(rng.random() < 0.7))
        task._targets.append(task._piece_targets(idx))
        if rng.random() < 0.15:
            asm.remove_last()
            task._targets.pop()
        verdict = asm.check().stable
        assert check_linprog(*asm.model.matrix()).stable is verdict
        assert check_structure(asm.export())["stable"] is verdict


def test_place_against_names_sides_that_do_not_exist():
    s = Structure(15, 8)
    s.add_ground(6, 0)
    idx = s.place_against(0, 0, 1, "hexagon", 0, arm=0)
    assert s.pieces[idx].offset == (4, 1)
    with pytest.raises(ValueError, match=r"6 side\(s\) of orientation k3: i_sup=6 must be in 0..5"):
        s.place_against(0, 0, 6, "hexagon", 0, arm=1)
    with pytest.raises(ValueError, match=r"a hexagon has 1 side\(s\) of orientation k1: i_new=1"):
        s.place_against(1, 1, 0, "hexagon", 1, arm=1)
    with pytest.raises(ValueError, match="k=7"):
        s.place_against(1, 7, 0, "hexagon", 0, arm=1)
    with pytest.raises(ValueError, match="support piece 9 does not exist"):
        s.place_against(9, 0, 0, "hexagon", 0, arm=1)
    with pytest.raises(ValueError, match="leaves the 15x8 grid"):
        s.place_against(0, 0, 5, "hexagon", 0, arm=1)  # the base's leftmost top side: the hexagon sticks out
