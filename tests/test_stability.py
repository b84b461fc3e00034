"""The stability LP against analytic cases (shared/design/stability.md section 6), on both sides of each
boundary with a relative margin of 1e-3, plus holds, margins, mechanisms and the reference solvers."""

import math

import numpy as np
import pytest

from sb3_span.envs.assembly import Assembly
from sb3_span.envs.polygons import build_model, check_structure, parse_structure
from sb3_span.envs.stability import StabilityModel, Verdict, _generators, check_linprog, contact_generators

D = 1e-3  # relative distance from each boundary


def rect(x0, y0, x1, y1):
    return [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]


def rot(pts, th):
    c, s = math.cos(th), math.sin(th)
    return [[c * x - s * y, s * x + c * y] for x, y in pts]


def incline(w, h, mu, theta, kernel=0.0):
    return {
        "mu": mu,
        "kernel": kernel,
        "blocks": [
            {"vertices": rot(rect(-5, -1, 5, 0), theta), "support": "ground"},
            {"vertices": rot(rect(-w / 2, 0, w / 2, h), theta), "support": "free"},
        ],
    }


def stable(data) -> bool:
    return check_structure(data)["stable"]


# ---------------------------------------------------------------- T1: block on an incline
@pytest.mark.parametrize(
    "w,h,mu,kernel,deg",
    [
        (1, 1, 0.5, 0.0, 26.57),
        (1, 2, 0.8, 0.0, 26.57),
        (1, 0.5, 0.3, 0.0, 16.70),  # sliding, tipping, sliding
        (1, 2, 0.8, 0.2, 21.80),
        (1, 1, 0.9, 0.2, 38.66),  # kernel variant: tipping at tan = (1 - k) w / h
    ],
)
def test_t1_incline(w, h, mu, kernel, deg):
    crit = math.atan(min(mu, (1 - kernel) * w / h))
    assert math.degrees(crit) == pytest.approx(deg, abs=0.01)
    assert stable(incline(w, h, mu, crit * (1 - D), kernel))
    assert not stable(incline(w, h, mu, crit * (1 + D), kernel))


@pytest.mark.parametrize("w,h,mu", [(1, 1, 0.5), (1, 2, 0.8), (1, 0.5, 0.3), (1, 2, 0.9)])
@pytest.mark.parametrize("kernel", [0.0, 0.2])
def test_t1b_tilt_margin_is_exact(w, h, mu, kernel):
    out = check_structure(incline(w, h, mu, 0.0, kernel), margin=True)
    assert out["margin"] == pytest.approx(min(mu, (1 - kernel) * w / h), abs=1e-7)


# ---------------------------------------------------------------- T2: harmonic stack
def harmonic(n, s, kernel=0.0, h=0.2, mu=0.7):
    blocks = [{"vertices": rect(-5, -1, 0, 0), "support": "ground"}]
    for k in range(n, 0, -1):  # bottom block first; block k from the top overhangs the one below by 1/(2k)
        right = s * sum(1 / (2 * i) for i in range(k, n + 1))
        y0 = (n - k) * h
        blocks.append({"vertices": rect(right - 1, y0, right, y0 + h), "support": "free"})
    return {"mu": mu, "kernel": kernel, "blocks": blocks}


@pytest.mark.parametrize("n", [1, 2, 3, 5, 8, 12])
def test_t2_harmonic_stack(n):
    assert stable(harmonic(n, 0.99))
    assert not stable(harmonic(n, 1.01))


@pytest.mark.parametrize("n,s_crit", [(1, 8 / 9), (2, 0.8421), (3, 0.8276), (5, 0.8163)])
def test_t2_harmonic_stack_with_kernel(n, s_crit):
    assert stable(harmonic(n, s_crit * (1 - D), kernel=0.2))
    assert not stable(harmonic(n, s_crit * (1 + D), kernel=0.2))


def test_t2_collapse_mechanism_is_the_top_block_falling():
    out = check_structure(harmonic(5, 1.05))
    assert out["moving_blocks"] == [5]  # the last listed block is the top one
    params, polys = parse_structure(harmonic(5, 1.05))
    model, _ = build_model(params, polys)
    mech = model.mechanism()
    assert list(mech) == [5]
    _vx, vy, omega = mech[5]
    assert vy < 0 and omega < 0  # it tips clockwise over the edge of the block below and drops


# ---------------------------------------------------------------- T3: counterweight
def counterweight(a_centre, b_centre=None, kernel=0.0):
    blocks = [
        {"vertices": rect(-5, -1, 0, 0), "support": "ground"},
        {"vertices": rect(a_centre - 0.5, 0, a_centre + 0.5, 0.2), "support": "free"},
    ]
    if b_centre is not None:
        blocks.append({"vertices": rect(b_centre - 0.5, 0.2, b_centre + 0.5, 0.4), "support": "free"})
    return {"mu": 0.7, "kernel": kernel, "blocks": blocks}


def test_t3_counterweight_is_not_monotone():
    assert not stable(counterweight(0.2))
    assert stable(counterweight(0.2, -0.25))
    assert not stable(counterweight(0.2, -0.25, kernel=0.2))
    for kernel in (0.0, 0.2):  # the kernel-robust variant
        assert not stable(counterweight(0.1, kernel=kernel))
        assert stable(counterweight(0.1, -0.25, kernel=kernel))


# ---------------------------------------------------------------- H1-H3: hexagons on the lattice
def hexagons(centres_axial, grounds, mu):
    from sb3_span.envs import lattice as lt
    from sb3_span.envs.blocks import block_shape

    ref = np.array(block_shape("hexagon").boundary(), dtype=float)
    blocks = []
    for i, c in enumerate(centres_axial):
        blocks.append(
            {"vertices": lt.to_real(ref + np.array(c, dtype=float)).tolist(), "support": "ground" if i in grounds else "free"}
        )
    return {"mu": mu, "kernel": 0.2, "blocks": blocks}


ABOVE, UPPER_RIGHT, UPPER_LEFT = (-1, 2), (1, 1), (-2, 1)  # axial offsets between hexagon centres


def test_h1_hexagon_on_a_hexagon_without_friction():
    assert stable(hexagons([(0, 0), ABOVE], {0}, mu=0.0))


def test_h2_hexagon_nested_in_a_v_without_friction():
    # the top hexagon's lower-left neighbour is at -UPPER_RIGHT, its lower-right one at -UPPER_LEFT
    top = (5, 5)
    left = (top[0] - UPPER_RIGHT[0], top[1] - UPPER_RIGHT[1])
    right = (top[0] - UPPER_LEFT[0], top[1] - UPPER_LEFT[1])
    assert stable(hexagons([left, right, top], {0, 1}, mu=0.0))


@pytest.mark.parametrize("mu", [0.0, 0.7, 10.0])
def test_h3_hexagon_on_a_single_slanted_face_tips(mu):
    assert not stable(hexagons([(0, 0), UPPER_RIGHT], {0}, mu=mu))


# ---------------------------------------------------------------- robot holds
def test_held_block_needs_its_weight_in_robot_force():
    for force, expected in ((6 * (1 + D), True), (6 * (1 - D), False)):
        m = StabilityModel(robot_force=force)
        m.add_support()
        b = m.add_block(6.0, (0, 5), [])
        assert m.check().stable is False  # free in the air
        m.hold(b)
        assert m.check().stable is expected
        m.hold(b, False)
        assert m.check().stable is False


def test_robot_torque_bound_matters():
    # a plank bridges a ground pillar and the top of a held square, resting only on the square's corner
    # region: with mu = 0.5 the square can only be balanced by a robot torque
    blocks = [
        {"vertices": rect(-0.5, -0.5, 0.5, 0.5), "support": "held"},
        {"vertices": rect(2.5, -1, 3.0, 0.5), "support": "ground"},
        {"vertices": rect(0.4, 0.5, 3.0, 0.7), "support": "free"},
    ]
    base = {"mu": 0.5, "kernel": 0.0, "blocks": blocks}
    assert not stable(base)
    assert stable({**base, "robot_torque": 100})
    assert stable({**base, "mu": 1.0})  # enough friction to balance it without torque


# ---------------------------------------------------------------- model mechanics
def test_contact_generators_are_the_friction_cone_edges():
    """The LP's force columns (``_generators``, vectorised over segments): per segment, per end point moved in
    by half the kernel, the two cone edges n + mu t and n - mu t (t = n turned +90 degrees)."""
    p0, p1, n = np.array([[0.0, 0.0], [2.0, 0.0]]), np.array([[1.0, 0.0], [2.0, 2.0]]), np.array([[0.0, 1.0], [-1.0, 0.0]])
    pts, frc = _generators(p0, p1, n, 0.5, 0.2)
    assert np.allclose(pts, [[0.1, 0], [0.1, 0], [0.9, 0], [0.9, 0], [2, 0.2], [2, 0.2], [2, 1.8], [2, 1.8]])
    assert np.allclose(frc, [[-0.5, 1], [0.5, 1], [-0.5, 1], [0.5, 1], [-1, -0.5], [-1, 0.5], [-1, -0.5], [-1, 0.5]])
    one_pts, one_frc = contact_generators((0, 0), (1, 0), (0, 1), mu=0.5, kernel=0.2)  # the one-segment form
    assert np.allclose(one_pts, pts[:4]) and np.allclose(one_frc, frc[:4])


def test_unstable_free_block_mechanism_falls_straight_down():
    m = StabilityModel()
    m.add_support()
    m.add_block(6.0, (0, 5), [])
    mech = m.mechanism()
    assert list(mech) == [1] and np.allclose(mech[1], [0.0, -1.0, 0.0])


def test_verdict_reports_other_statuses():
    v = Verdict("Time limit reached")
    assert v.stable is None
    with pytest.raises(RuntimeError, match="no verdict"):
        bool(v)
    assert Verdict("stable") and not Verdict("unstable")


def test_remove_last_restores_the_previous_lp():
    asm = Assembly(15, 8, 3)
    asm.place("hexagon", (4, 1), 0, hold=False)
    a0, b0, _l0, u0 = asm.model.matrix()
    asm.place("hexagon", (5, 2), 1)
    asm.remove_last()
    a1, b1, _l1, u1 = asm.model.matrix()
    assert np.array_equal(a0, a1) and np.array_equal(b0, b1) and np.array_equal(u0, u1)
    assert asm.check().stable


def test_forces_balance_the_weights():
    asm = Assembly(15, 8, 3)
    asm.place("hexagon", (4, 1), 0, hold=False)
    asm.place("hexagon", (3, 3), 1, hold=False)  # directly above
    assert asm.check().stable
    forces = asm.model.contact_forces()
    ground_push = sum(f for older, newer, p, f in forces if older in (0, 1))
    assert np.allclose(ground_push, [0, 12], atol=1e-6)  # the ground carries both hexagons' weight


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"mu": -0.1}, "mu=-0.1"),
        ({"kernel": 1.0}, r"kernel=1.0.*\[0, 1\)"),
        ({"kernel": -0.5}, "kernel=-0.5"),
        ({"robot_force": -1}, "robot_force=-1"),
        ({"robot_torque": float("nan")}, "robot_torque=nan"),
        ({"mu": "high"}, "mu='high'"),
    ],
)
def test_bad_lp_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        StabilityModel(**kwargs)


def test_bad_hold_and_contact():
    m = StabilityModel()
    g = m.add_support()
    with pytest.raises(ValueError, match="not a free block"):
        m.hold(g)
    with pytest.raises(ValueError, match="only earlier pieces"):
        m.add_block(6.0, (0, 0), [(5, (0, 0), (1, 0), (0, 1))])


def test_linprog_reference_agrees_on_the_analytic_cases():
    for data in (harmonic(5, 0.99), harmonic(5, 1.01), counterweight(0.2, -0.25), counterweight(0.2)):
        params, polys = parse_structure(data)
        model, _ = build_model(params, polys)
        assert check_linprog(*model.matrix()).stable == model.check().stable


def test_the_lp_gives_a_verdict_on_every_planner_design_at_the_parameter_limits():
    """Where the allowed ranges end (MU_MAX, ROBOT_MAX), HiGHS still answers: each of the planner's 19 stable
    designs of SpanHourglass-v0 stays stable (more friction, a stronger hold: never less stable)."""
    import copy
    import json
    from pathlib import Path

    from sb3_span.envs.polygons import check_structure
    from sb3_span.envs.stability import MU_MAX, ROBOT_MAX

    designs = sorted((Path(__file__).resolve().parents[1] / "docs" / "planner_results" / "SpanHourglass-v0").glob("gap*.json"))
    assert len(designs) == 19
    for path in designs:
        design = json.loads(path.read_text())
        at_mu = {**copy.deepcopy(design), "mu": MU_MAX}
        held = copy.deepcopy(design)
        held["robot_force"] = ROBOT_MAX
        held["blocks"][-1]["support"] = "held"
        assert check_structure(at_mu)["stable"] is True, path.name
        assert check_structure(held)["stable"] is True, path.name
