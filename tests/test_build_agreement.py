"""The agreement arithmetic of the two-arm build benchmark (benchmarks/build_agreement.py, issue #28 item 4):
hand-made build lines with known counts."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

import build_agreement as ba


def line(design: str, seed: int, lp: bool, in_plane: bool, out_plane: bool = True, planar: bool = True) -> dict:
    return {
        "design": design,
        "source": "planner",
        "seed": seed,
        "planar": planar,
        "blocks": 5,
        "lp_stable": lp,
        "stood_in_plane": in_plane,
        "out_of_plane_ok": out_plane,
        "stood": in_plane and out_plane,
        "max_displacement_mm": 1.0 + seed,
        "error": None if in_plane else "step 4 did not stand; later steps were not executed",
    }


def test_agreement_counts_a_design_only_when_every_seed_agrees(tmp_path):
    """a: stable, stood in-plane on 3/3 seeds (one twisted out of the plane); b: stable, fell once (a miss);
    c: unstable, fell 3/3; d: unstable with the LP's kernel, stable with whole contacts, stood (a marginal miss);
    e: stable, not built on seed 0 (no IK), stood on 1 and 2 (judged on those); f: built on no seed (the arms'
    planning failed on each, the old lines' way and the recorded way); g: stable, not built on seed 0, fell on
    seed 1 (a miss); a free 3-D line is kept apart. Read back from a JSON-lines file."""
    no_ik = {"error": "arm 0: no collision-free IK at [0, 0, 0.4]"}
    rows = [line("a", s, True, True, out_plane=s != 2) for s in range(3)]
    rows += [line("b", s, True, s != 1) for s in range(3)]
    rows += [line("c", s, False, False) for s in range(3)]
    rows += [line("d", s, False, True) | {"lp_stable_without_kernel": True} for s in range(3)]  # marginal: stood
    rows += [line("e", s, True, s != 0) | (no_ik if s == 0 else {}) for s in range(3)]
    rows += [line("f", 0, True, False) | no_ik, line("f", 1, True, False) | {"planning_failed": True}]
    rows += [line("g", 0, True, False) | no_ik, line("g", 1, True, False)]
    rows.append(line("a", 0, True, False, planar=False))
    path = tmp_path / "builds.jsonl"
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    assert ba.read_builds(path) == rows and ba.read_builds(tmp_path / "none.jsonl") == []
    assert ba.modes(rows) == [ba.Mode(True), ba.Mode(False)]
    table = ba.per_design(ba.read_builds(path), ba.Mode(True))
    assert [(d["design"], d["in_plane"], d["out_of_plane"], d["stood"], d["not_built"]) for d in table] == [
        ("a", 3, 2, 2, 0),
        ("b", 2, 3, 2, 0),
        ("c", 0, 3, 0, 0),
        ("d", 3, 3, 3, 0),
        ("e", 2, 3, 2, 1),
        ("f", 0, 2, 0, 2),
        ("g", 0, 2, 0, 1),
    ]
    a = ba.agreement(table)
    stable = (a["lp_stable"], a["lp_stable_stood_in_plane_every_seed"], a["lp_stable_stood_out_of_plane_every_seed"])
    assert stable == (4, 2, 1)  # a, b, e, g; a and e stood in-plane; e alone also out of the plane on its seeds
    assert (a["lp_unstable"], a["lp_unstable_fell_every_seed"], a["rate_stable"]) == (2, 1, 0.5)
    assert a["misses"] == ["b", "g", "d"] and a["not_built"] == ["f"] and a["partly_built"] == ["e", "g"]
    assert ba.planning_failed(rows[12]) and not ba.planning_failed(rows[4])
    text = ba.markdown(rows)
    assert "2 of 4 LP-stable designs stood in-plane on every seed (50.0 %)" in text
    assert "1 of 2 LP-unstable designs fell on every seed (of the 1 that stood, 1 stable with whole contacts" in text
    assert "1 design was built on no seed and 2 on some seeds only (judged on those): the arms' planning" in text
    assert (
        "| b | 5 | stable | 0, 1, 2 | 2/3 | 3/3 | 2/3 | 3.00 | step 4 did not stand; later steps were not executed |  |"
        in text
    )
    pictured = ba.markdown(rows, {"b": "/lp/builds/" + ba.picture_name("b 1")})
    assert "| step 4 did not stand; later steps were not executed | ![b](/lp/builds/b-1.png) |" in pictured
    assert ba.picture_name("exp1/baselines_15k sacd seed 0 gap 5") == "exp1-baselines_15k-sacd-seed-0-gap-5.png"
    assert "| c | 5 | unstable | 0, 1, 2 | 0/3 |" in text and "| d | 5 | unstable (stable, κ = 0) | 0, 1, 2 | 3/3 |" in text
    assert "**free 3-D build**: 0 of 1 LP-stable designs" in text


def test_builds_in_a_deeper_cell_are_a_mode_of_their_own(tmp_path):
    """Free 3-D lines of design a: two in the default cell (lines from before the cell was recorded, and one
    that names it), two with 0.1 m prisms and the arms moved back to 0.575 m: two tables, each with its cell."""
    rows = [line("a", s, True, False, planar=False) for s in range(2)]
    rows[1] |= {"depth_m": 0.05, "arm_y_m": 0.55}
    deep = [line("a", s, True, True, planar=False) | {"depth_m": 0.1, "arm_y_m": ba.reach_arm_y(0.1)} for s in range(2)]
    assert ba.reach_arm_y(0.1) == 0.575 and ba.reach_arm_y(ba.DEFAULT_DEPTH) == ba.DEFAULT_ARM_Y
    assert ba.modes(rows + deep) == [ba.Mode(False), ba.Mode(False, 0.1, 0.575)]
    assert [d["in_plane"] for d in ba.per_design(rows + deep, ba.Mode(False, 0.1, 0.575))] == [2]
    text = ba.markdown(rows + deep)
    assert "**free 3-D build**: 0 of 1 LP-stable designs stood in-plane" in text
    assert "**free 3-D build, prisms 0.1 m deep, arm bases 0.575 m from the build plane**: 1 of 1" in text


def test_old_lines_of_random_designs_get_the_exact_verdict():
    """random 16 of the benchmark's random designs (seed 0) is LP-unstable only through the kernel (an
    hourglass leaning on a hexagon), random 00 with whole contacts too; a line that has the verdict keeps it."""

    def rnd(name: str, seed: int, blocks: int, **extra) -> dict:
        return line(name, seed, False, False) | {"source": "random", "blocks": blocks, **extra}

    rows = [rnd("random 16", 0, 2), rnd("random 00", 0, 3), line("a", 0, True, True)]
    rows.append(rnd("random 00", 1, 3, lp_stable_without_kernel="kept"))
    filled = ba.fill_exact_verdicts(rows, 17, 0)
    assert [r.get("lp_stable_without_kernel") for r in filled] == [True, False, None, "kept"]
    with pytest.raises(ValueError, match=r"'random 16' of --seed 1 has \d+ blocks, its builds 2: use the --n and --seed"):
        ba.fill_exact_verdicts(rows, 17, 1)
    with pytest.raises(ValueError, match=r"'random 16' is not among --n 5 random designs"):
        ba.fill_exact_verdicts(rows, 5, 0)


def test_an_unknown_design_source_is_named():
    with pytest.raises(ValueError, match=r"--designs \['plans'\]: allowed: planner, agents, random"):
        ba.designs(["plans"], 0, 0)


def test_depth_table_keeps_cells_with_other_arm_distances_apart():
    """Depth 0.2 m built twice: with the arms at the default 0.55 m (a line from before the distance was
    recorded: 0/2 completed, its error named) and moved back to 0.625 m (2/2 stood, one twisted 0.03 rad)."""
    import twist_vs_depth as tvd

    def row(seed: int, arm_y: float | None, completed: bool, twist: float | None, error: str | None = None) -> dict:
        r = {"depth_m": 0.2, "seed": seed, "completed": completed, "placed": 12 if completed else 9, "blocks": 12}
        r |= {"stood": completed, "stood_in_plane": completed, "out_of_plane_ok": completed and twist < 0.02}
        r |= {"max_out_of_plane_rotation_rad": twist, "max_in_plane_rotation_rad": 0.001, "error": error}
        return r if arm_y is None else {**r, "arm_y_m": arm_y}

    rows = [row(s, None, False, None, "arm 0: no reachable pose") for s in (0, 1)]
    rows += [row(0, 0.625, True, 0.01), row(1, 0.625, True, 0.03)]
    table = tvd.markdown(rows, "gap14.json").splitlines()
    assert "| 0.2 | 0.55 | 0, 1 | 0/2 | 0/2 | 0/2 | 0/2 | - | arm 0: no reachable pose |" in table
    assert "| 0.2 | 0.625 | 0, 1 | 2/2 | 2/2 | 2/2 | 1/2 | 0.0300 |  |" in table


def test_the_table_draws_its_misses_beside_it(tmp_path):
    """random 16 (LP-unstable, stood on both seeds) is a miss: its picture is drawn into builds/ beside a table
    written outside docs/, linked from the table's folder, and its exact verdict filled in."""
    import lp_vs_physics

    rows = [line("random 16", s, False, True) | {"source": "random", "blocks": 2} for s in range(2)]
    builds = tmp_path / "builds.jsonl"
    builds.write_text("".join(json.dumps(r) + "\n" for r in rows))
    table = tmp_path / "out" / "builds.md"
    lp_vs_physics.main(["--builds", str(builds), "--markdown", str(table)])
    text = table.read_text()
    assert (tmp_path / "out" / "builds" / "random-16.png").stat().st_size > 0
    assert "| random 16 | 2 | unstable (stable, κ = 0) | 0, 1 | 2/2 |" in text
    row = next(x for x in text.splitlines() if x.startswith("| random 16 |"))
    assert row.endswith("| ![random 16](builds/random-16.png) |")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--designs", "planner", "--depth", "3"], "--depth: depth 3.0 m is not allowed: allowed: a prism depth in (0, 1] m"),
        (["--keep-reach"], "--depth and --keep-reach choose the cell of new builds: they need --designs"),
    ],
)
def test_the_build_benchmark_refuses_a_bad_cell_by_name(tmp_path, capsys, argv, message):
    import lp_vs_physics

    with pytest.raises(SystemExit):
        lp_vs_physics.main(["--builds", str(tmp_path / "b.jsonl"), *argv])
    assert message in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--depths", "0.1", "--arm-y", "2"], "arm_y = 2.0 is not allowed: it must be in [0.3, 1.5] m"),
        (["--depths", "1.5"], "depth 1.5 m is not allowed: allowed: a prism depth in (0, 1] m"),
        (["--arm-y", "0.6", "--keep-reach"], "--arm-y 0.6 and --keep-reach: allowed: one of them"),
    ],
)
def test_the_depth_sweep_refuses_a_bad_cell_by_name(tmp_path, capsys, argv, message):
    import twist_vs_depth as tvd

    with pytest.raises(SystemExit):
        tvd.main(["design.json", "--out", str(tmp_path / "t.jsonl"), *argv])
    assert message in capsys.readouterr().err
