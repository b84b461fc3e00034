"""External point loads in the stability LP: known answers from statics, on both LP paths, and the JSON checks."""

import json
import subprocess
import sys

import pytest

from sb3_span.envs.polygons import build_model, check_structure, parse_loads, parse_structure
from sb3_span.envs.stability import StabilityModel, check_linprog

KERNEL = 0.2


def box(x0: float, y0: float, x1: float, y1: float) -> list[list[float]]:
    return [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]


def block_on_ground(mu: float, push_height: float, scale: float = 1.0) -> dict:
    """A 2 x 1 block of weight 10 on the ground, pushed horizontally on its left side at ``push_height``."""
    return {
        "mu": mu,
        "kernel": KERNEL,
        "blocks": [
            {"vertices": box(-2, -1, 2, 0), "support": "ground"},
            {"vertices": box(-1, 0, 1, 1), "support": "free", "mass": 10},
        ],
        "loads": [{"block": 1, "point": [-1, push_height], "force": [scale, 0]}],
    }


def verdicts(structure: dict) -> tuple[bool | None, bool | None]:
    """The incremental HiGHS verdict and the fresh linprog verdict of the same loaded LP."""
    params, polys = parse_structure(structure)
    model, _ = build_model(params, polys, parse_loads(structure, polys))
    return model.check().stable, check_linprog(*model.matrix()).stable


@pytest.mark.parametrize("mu, height", [(1.0, 0.9), (1.0, 0.3), (0.5, 0.9)])
def test_a_pushed_block_slides_or_tips_at_the_closed_form_load(mu, height):
    # sliding at mu W; tipping about the kernel-shrunk far corner: P h = W (b / 2)(1 - kernel)
    collapse = min(mu * 10, 10 * 1.0 * (1 - KERNEL) / height)
    assert check_structure(block_on_ground(mu, height), margin=True)["load_margin"] == pytest.approx(collapse, rel=1e-6)
    assert verdicts(block_on_ground(mu, height, 0.99 * collapse)) == (True, True)
    assert verdicts(block_on_ground(mu, height, 1.01 * collapse)) == (False, False)


def cantilever(at: float, force: float = 1.0) -> dict:
    """A 3 x 0.5 beam of weight 6 (centroid x = 0.5) on a support spanning x = 0..1, loaded down at ``at``."""
    return {
        "kernel": KERNEL,
        "blocks": [
            {"vertices": box(0, -1, 1, 0), "support": "ground"},
            {"vertices": box(-1, 0, 2, 0.5), "support": "free", "mass": 6},
        ],
        "loads": [{"block": 1, "point": [at, 0.5], "force": [0, -force]}],
    }


def test_a_cantilever_tips_once_the_load_passes_the_support_edge():
    edge = 1 - KERNEL / 2  # the support's contact point nearest the tip
    for at in (0.2, 0.5, edge):  # over the support: no load tips it
        assert check_structure(cantilever(at), margin=True)["load_margin"] is None
        assert verdicts(cantilever(at, 1e3)) == (True, True)
    for at in (1.5, 2.0):  # beyond it: F (a - edge) = W (edge - 0.5)
        collapse = 6 * (edge - 0.5) / (at - edge)
        assert check_structure(cantilever(at), margin=True)["load_margin"] == pytest.approx(collapse, rel=1e-6)
        assert verdicts(cantilever(at, 0.99 * collapse)) == (True, True)
        assert verdicts(cantilever(at, 1.01 * collapse)) == (False, False)


def tower(scale: float = 1.0) -> dict:
    """Two 2 x 1 blocks stacked on the ground (bottom weight 2, top weight 20), the top one pushed at y = 1.9."""
    return {
        "mu": 1.0,
        "kernel": KERNEL,
        "blocks": [
            {"vertices": box(-2, -1, 2, 0), "support": "ground"},
            {"vertices": box(-1, 0, 1, 1), "support": "free", "mass": 2},
            {"vertices": box(-1, 1, 1, 2), "support": "free", "mass": 20},
        ],
        "loads": [{"block": 2, "point": [-1, 1.9], "force": [scale, 0]}],
    }


def test_a_two_block_tower_fails_by_its_weakest_joint():
    # each joint carries the resultant of what lies above it: top joint slides at 20 or tips at P 0.9 = 20 * 0.8;
    # the ground joint slides at 22 or tips at P 1.9 = 22 * 0.8 (the whole tower about its foot): the least wins
    collapse = min(20.0, 20 * 0.8 / 0.9, 22.0, 22 * 0.8 / 1.9)
    assert collapse == pytest.approx(22 * 0.8 / 1.9)
    result = check_structure(tower(), margin=True)
    assert result["load_margin"] == pytest.approx(collapse, rel=1e-6)
    assert verdicts(tower(0.99 * collapse)) == (True, True)
    assert verdicts(tower(1.01 * collapse)) == (False, False)
    assert check_structure(tower(1.01 * collapse))["moving_blocks"] == [1, 2]  # both blocks tip together


def two_block_arch(mu: float, scale: float = 1.0) -> dict:
    """Two 2 x 1 blocks of weight 6 on piers x = -3..-1 and 1..3, leaning on each other at x = 0; a downward
    load on each at the crown (0, 1)."""
    return {
        "mu": mu,
        "kernel": KERNEL,
        "blocks": [
            {"vertices": box(-3, -1, -1, 0), "support": "ground"},
            {"vertices": box(1, -1, 3, 0), "support": "ground"},
            {"vertices": box(-2, 0, 0, 1), "support": "free", "mass": 6},
            {"vertices": box(0, 0, 2, 1), "support": "free", "mass": 6},
        ],
        "loads": [{"block": b, "point": [0, 1], "force": [0, -scale]} for b in (2, 3)],
    }


@pytest.mark.parametrize("mu", [0.3, 0.7, 1.0])
def test_a_two_block_arch_spreads_at_the_hand_computed_crown_load(mu):
    # By symmetry the joint carries a thrust H only. Each block about its pier's inner contact point (x = -1.1)
    # needs the thrust moment y H = 1.1 P + 0.1 W, and can get at most 0.9 mu (W + P) (the thrust at the joint's
    # top point y = 0.9, limited by the pier's friction): the piers slide apart at
    # P = W (0.9 mu - 0.1) / (1.1 - 0.9 mu) on each block.
    collapse = 6 * (0.9 * mu - 0.1) / (1.1 - 0.9 * mu)
    assert check_structure(two_block_arch(mu), margin=True)["load_margin"] == pytest.approx(collapse, rel=1e-6)
    assert verdicts(two_block_arch(mu, 0.99 * collapse)) == (True, True)
    assert verdicts(two_block_arch(mu, 1.01 * collapse)) == (False, False)


def test_loads_on_the_incremental_model_add_up_clear_and_leave_with_their_block():
    model = StabilityModel(mu=1.0, kernel=KERNEL)
    model.add_support()
    b = model.add_block(10.0, (0.0, 0.5), [(0, (1.0, 0.0), (-1.0, 0.0), (0.0, 1.0))])
    model.add_load(b, (-1.0, 0.9), (5.0, 0.0))
    model.add_load(b, (-1.0, 0.9), (5.0, 0.0))  # 10 in all: beyond tipping (8.89)
    assert model.loaded and model.check().stable is False
    assert model.load_margin() == pytest.approx(8.0 / 0.9 / 10, rel=1e-6)
    assert model.check().stable is False  # the margin computation leaves the loads applied
    model.clear_loads()
    assert not model.loaded and model.check().stable is True
    model.add_load(b, (-1.0, 0.9), (10.0, 0.0))
    model.remove_last()
    model.add_block(10.0, (0.0, 0.5), [(0, (1.0, 0.0), (-1.0, 0.0), (0.0, 1.0))])
    assert not model.loaded and model.check().stable is True
    with pytest.raises(ValueError, match="needs external loads"):
        model.load_margin()
    for piece in (0, 5, True):
        with pytest.raises(ValueError, match="loads go on free blocks"):
            model.add_load(piece, (0, 0), (1, 0))
    with pytest.raises(ValueError, match="must be finite numbers"):
        model.add_load(1, (0, float("nan")), (1, 0))


def test_a_load_can_hold_up_what_would_fall_alone():
    overhanging = cantilever(-0.9, 4.0)  # a counterweight on the back end of a beam that tips forward alone
    overhanging["blocks"][1]["vertices"] = box(-1, 0, 3, 0.5)  # centroid x = 1 beyond the support edge 0.9
    assert check_structure({**overhanging, "loads": []})["stable"] is False
    assert check_structure(overhanging)["stable"] is True
    assert check_structure({**overhanging, "loads": [{**overhanging["loads"][0], "point": [2.5, 0.5]}]}, margin=True) == {
        "stable": False,
        "status": "unstable",
        "load_margin": None,
        "stable_without_loads": False,
        "moving_blocks": [1],
    }


@pytest.mark.parametrize(
    "loads, match",
    [
        ({"block": 1, "point": [0, 0.5]}, r"load 0: must be an object with exactly the keys \['block', 'point', 'force'\]"),
        ({"block": 2, "point": [0, 0.5], "force": [0, -1]}, r"load 0: block 2 is not allowed; allowed: a block index 0..1"),
        ({"block": True, "point": [0, 0.5], "force": [0, -1]}, r"block True is not allowed"),
        ({"block": 0, "point": [0, -0.5], "force": [0, -1]}, r"block 0 is a ground; loads go on free or held blocks"),
        ({"block": 1, "point": [5, 0.5], "force": [0, -1]}, r"point \[5.0, 0.5\] is not inside or on block 1"),
        ({"block": 1, "point": [0, 0.5], "force": [0, "heavy"]}, r"load 0: force must be a pair of finite numbers"),
        ({"block": 1, "point": [0, 0.5, 1], "force": [0, -1]}, r"load 0: point must be a pair of finite numbers"),
        ({"block": 1, "point": [0, 0.5], "force": [0, 1e300]}, r"force must be a pair of finite numbers \[a, b\] with"),
    ],
)
def test_bad_loads_name_the_value(loads, match):
    with pytest.raises(ValueError, match=match):
        check_structure({**cantilever(0.5), "loads": [loads]})
    with pytest.raises(ValueError, match=r"'loads' must be a list"):
        check_structure({**cantilever(0.5), "loads": loads})


def test_the_check_command_reports_the_load_margin(tmp_path):
    path = tmp_path / "beam.json"
    outside = {**cantilever(1.5), "loads": [{"block": 1, "point": [9, 0], "force": [0, 1]}]}
    path.write_text(json.dumps([cantilever(1.5), outside]))
    cmd = [sys.executable, "-m", "sb3_span.envs.stability", "check", str(path), "--margin"]
    done = subprocess.run(cmd, capture_output=True, text=True)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.strip().endswith("load 0: point [9.0, 0.0] is not inside or on block 1")
    path.write_text(json.dumps(cantilever(1.5)))
    done = subprocess.run(cmd, capture_output=True, text=True)
    assert done.returncode == 0 and json.loads(done.stdout)["load_margin"] == pytest.approx(4.0, rel=1e-6)
