"""Fabrication cell: URDF kinematics, IK, planning, blocks, suction, physics verdicts, report and CLI."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from sb3_span.envs.fabrication.design import down_triangle, hexagon, load_design, parse_design
from sb3_span.envs.fabrication.geometry import clean_polygon, convex_parts, second_moments, signed_area

H = math.sqrt(3) / 2
DATA = Path(__file__).resolve().parents[1] / "envs" / "fabrication" / "data"
#: the simulator's exact planner's design for gap 5 (``plan("Span-v0", 5).structure``): five hexagons
ARCH = DATA / "arch_gap5.json"
HOURGLASS_0 = [[-0.5, 0], [0.5, 0], [1.5, 0], [1.0, H], [1.5, 2 * H], [0.5, 2 * H], [-0.5, 2 * H], [0.0, H]]


def _rotated(poly: list[list[float]], degrees: float) -> list[list[float]]:
    a = math.radians(degrees)
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    return (np.array(poly) @ rot.T).tolist()


def cantilever() -> dict:
    """A hexagon whose centre sits half an edge beyond the end of the only base: falls once released."""
    return {
        "mu": 0.7,
        "blocks": [
            {"vertices": down_triangle(-2.5), "support": "ground"},
            {"vertices": down_triangle(-1.5), "support": "ground"},
            {"vertices": hexagon(0.0, H), "support": "free", "type": "hexagon", "order": 0, "arm": 1},
        ],
    }


def hourglass_on_ground() -> dict:
    """An upright hourglass standing on its long edge."""
    return {
        "mu": 0.7,
        "blocks": [{"vertices": down_triangle(x), "support": "ground"} for x in (-1.0, 0.0, 1.0)]
        + [{"vertices": HOURGLASS_0, "support": "free", "type": "hourglass-0", "order": 0, "arm": 0}],
    }


def hourglass_in_notch() -> dict:
    """An hourglass turned by 60° with its pointed end in a V-notch between two upward ground triangles."""
    hg60 = [[0.5, 0.0], [1.0, H], [1.5, 2 * H], [0.5, 2 * H], [0.0, 3 * H], [-0.5, 2 * H], [-1.0, H], [0.0, H]]
    ground = [down_triangle(-0.5), down_triangle(0.5), [[-0.5, 0], [0.5, 0], [0.0, H]], [[0.5, 0], [1.5, 0], [1.0, H]]]
    return {
        "mu": 0.7,
        "blocks": [{"vertices": g, "support": "ground"} for g in ground]
        + [{"vertices": hg60, "support": "free", "type": "hourglass-60", "order": 0, "arm": 0}],
    }


FAST = dict(settle_s=0.3, hold_s=0.2, final_s=1.0, joint_speed=4.0)


# -- pure geometry and input validation (no pybullet) ------------------------------------------------
def test_import_does_not_load_pybullet() -> None:
    code = "import sys, sb3_span.envs.fabrication as f; f.Fabricator; f.load_design; print('pybullet' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_hourglass_60_is_the_rotated_hourglass() -> None:
    hg60 = np.array(hourglass_in_notch()["blocks"][-1]["vertices"])
    expected = np.array(_rotated(HOURGLASS_0, 60))
    shift = hg60[np.argmin(hg60[:, 1])] - expected[np.argmin(expected[:, 1])]
    assert sorted(map(tuple, np.round(expected + shift, 9))) == sorted(map(tuple, np.round(hg60, 9)))


def test_hourglass_splits_into_two_convex_trapezoids() -> None:
    poly = clean_polygon(np.array(HOURGLASS_0))
    assert len(poly) == 6  # the collinear midpoints of the long edges are dropped
    parts = convex_parts(poly)
    assert len(parts) == 2
    assert [len(p) for p in parts] == [4, 4]
    assert sum(signed_area(p) for p in parts) == pytest.approx(6 * math.sqrt(3) / 4)


def test_hexagon_area_moments_match_formula() -> None:
    ixx, iyy, ixy = second_moments(np.array(hexagon(0, 0)))
    assert ixx == pytest.approx(5 * math.sqrt(3) / 16) and iyy == pytest.approx(ixx) and abs(ixy) < 1e-12


def test_example_files_parse() -> None:
    arch = load_design(DATA / "example_arch.json")
    assert [b.kind for b in arch.blocks] == ["hexagon"] and len(arch.ground) == 4
    column = load_design(DATA / "example_column.json")
    assert [b.arm for b in column.blocks] == [0, 1, 0]
    arch = load_design(ARCH)
    assert [b.arm for b in arch.blocks] == [0, 1, 0, 1, 0] and len(arch.ground) == 10
    assert [b.support for b in arch.blocks] == ["free"] * 5


def test_lp_hold_force_of_the_arch_pushes_block_2_into_block_1() -> None:
    # after arm 1 lets go of block 1, it lies between two parallel 60° faces: only a push from block 2 holds it
    from sb3_span.envs.fabrication.holds import lp_hold_force, partial_structure

    raw = json.loads(ARCH.read_text())
    hf = lp_hold_force(partial_structure(raw, (0, 1, 2), [2]), 2)
    assert hf.stable and hf.mu == pytest.approx(0.42)  # the default 40 % friction reserve
    force, torque = hf.world(1.9115, 0.05)
    assert force[0] > 0.5 and force[2] > 0.5 and force[1] == 0  # up and to the right, into block 1
    assert np.linalg.norm(force) < 1.9115 * 1.5 and not np.any(torque)
    free = lp_hold_force(partial_structure(raw, range(5), [4]), 4)
    assert free.stable and not any(free.force_lp)  # the finished arch needs no hold
    with pytest.raises(ValueError, match="not exactly one block marked 'held'"):
        lp_hold_force(partial_structure(raw, (0, 1), [1]), 2)


def test_lp_hold_force_is_clamped_to_the_grippers_limit() -> None:
    # the arch's step-3 state: with the 40 % friction reserve the smallest hold is 1.22 block weights (45 degrees
    # up and right); a gripper that holds 1.0 gets a hold within it by using less reserve, one of 0.8 is refused
    from sb3_span.envs.fabrication.holds import lp_hold_force, partial_structure

    state = partial_structure(json.loads(ARCH.read_text()), (0, 1, 2), [2])
    free = lp_hold_force(state, 2)
    assert np.hypot(*free.force_lp[:2]) / free.weight_lp == pytest.approx(1.221, abs=2e-3) and free.mu == pytest.approx(0.42)
    within = lp_hold_force(state, 2, max_hold=1.0)
    assert within.stable and not within.beyond_limit
    assert np.hypot(*within.force_lp[:2]) / within.weight_lp <= 1.0 + 1e-3 and 0.42 < within.mu < 0.7
    refused = lp_hold_force(state, 2, max_hold=0.8)
    assert not refused.stable and refused.beyond_limit and refused.force_lp is None
    # a state the LP refuses whatever the hold is not beyond the limit: at mu = 0.01 block 1 slides however hard it is pressed
    fallen = lp_hold_force(partial_structure(json.loads(ARCH.read_text()), (0, 1, 2), [2]) | {"mu": 0.01}, 2, max_hold=0.8)
    assert not fallen.stable and not fallen.beyond_limit
    with pytest.raises(ValueError, match="max_hold = -1 is not allowed"):
        lp_hold_force(state, 2, max_hold=-1)


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda s: s["blocks"][2].update(type="pentagon"), "block type 'pentagon' is not allowed"),
        (lambda s: s["blocks"][2].update(vertices=[[0, 0], [1, 0]]), "needs at least 3"),
        # the simulator's polygon checks (sb3_span.envs.polygons.parse_polygon) hold for a build spec too
        (lambda s: s["blocks"][2].update(vertices=[[0, 0], [1, 1], [1, 0], [0, 1]]), "polygon is self-intersecting"),
        (lambda s: s["blocks"][2].update(vertices=[[0, 0], [1e9, 0], [0, 1]]), "a vertex coordinate is 1e"),
        (lambda s: s["blocks"][2].update(arm=2), "arm 2 is not allowed"),
        (lambda s: s["blocks"][2].update(order=3), "must be 0, 1, ..., n-1"),
        (lambda s: s["blocks"][0].update(support="floating"), "support 'floating' is not allowed"),
        (lambda s: s.update(mu=-1), "mu = -1.0 is not allowed"),
        # overlapping blocks, and a type that its vertices do not have, are refused before the cell is built
        (lambda s: s["blocks"].append({**s["blocks"][2], "order": 1, "arm": 0}), "blocks 2 and 3 overlap"),
        (lambda s: s["blocks"][2].update(type="hourglass-0"), "its vertices are not a hourglass-0 of the lattice"),
        (
            lambda s: s["blocks"][2].update(vertices=[[-0.5, 0.0], [0.5, 0.0], [0.0, 0.866]]),
            "the type does not match the vertices",
        ),
    ],
)
def test_parse_rejects_bad_structures(mutate, message: str) -> None:
    s = cantilever()
    mutate(s)
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(".", r"\.")):
        parse_design(s)


from sb3_span.envs.fabrication.suction import quat_product, rotation_error, rotation_vector  # noqa: E402


def test_rotation_vector_and_quaternion_product_known_answers():
    """A quarter turn about y: the product of two eighth turns, and the rotation vector (0, pi/2, 0) from the
    identity to it (and back, the opposite); the double cover (q and -q) gives the same vector."""
    eighth = (0.0, math.sin(math.pi / 8), 0.0, math.cos(math.pi / 8))
    quarter = quat_product(eighth, eighth)
    assert quarter == pytest.approx((0.0, math.sin(math.pi / 4), 0.0, math.cos(math.pi / 4)))
    identity = (0.0, 0.0, 0.0, 1.0)
    assert rotation_vector(identity, quarter) == pytest.approx((0.0, math.pi / 2, 0.0))
    assert rotation_vector(quarter, identity) == pytest.approx((0.0, -math.pi / 2, 0.0))
    assert rotation_vector(identity, tuple(-v for v in quarter)) == pytest.approx((0.0, math.pi / 2, 0.0))
    assert rotation_vector(quarter, quarter) == pytest.approx((0.0, 0.0, 0.0))


#: (current, target) -> the rotation vector and product target * current of the numpy helpers the float ones
#: replaced (issue #28: builds 1.26x faster with the same reports), to the last bit
_BEFORE_FLOATS = [
    (
        ((0.0, 0.0, 0.0, 1.0), (0.0, 0.3826834323650898, 0.0, 0.9238795325112867)),
        (0.0, 0.7853981633974484, 0.0),
        (0.0, 0.3826834323650898, 0.0, 0.9238795325112867),
    ),
    (
        ((0.1, -0.2, 0.3, 0.9273618495495703), (0.0, 0.7071067811865476, 0.0, 0.7071067811865476)),
        (-0.6797872911478453, 1.9159156446218182, -0.33989364557392265),
        (0.282842712474619, 0.5143224961928905, 0.1414213562373095, 0.7971652086675096),
    ),
    (
        ((0.0012, 0.4999, -0.0007, 0.8660), (0.0, 0.5, 0.0, 0.8660254037844386)),
        (-0.0013785593363533656, 0.00014781184345054484, 0.00241260771721811),
        (0.0006892304845413262, 0.8659260993518408, -0.0012062177826491069, 0.5000279996773238),
    ),
]


@pytest.mark.parametrize(("poses", "vector", "product"), _BEFORE_FLOATS)
def test_float_quaternion_helpers_give_the_numpy_versions_bits(poses, vector, product):
    current, target = poses
    assert rotation_vector(current, target) == vector
    assert tuple(map(float, rotation_error(current, target))) == vector
    assert quat_product(target, current) == product


# -- robot model ----------------------------------------------------------------------------------------
pybullet = pytest.importorskip("pybullet")

from sb3_span.envs.fabrication import path_planner  # noqa: E402
from sb3_span.envs.fabrication.cell import CellConfig, connect  # noqa: E402
from sb3_span.envs.fabrication.collision import CollisionChecker, densify  # noqa: E402
from sb3_span.envs.fabrication.fabricator import Fabricator, fabricate  # noqa: E402
from sb3_span.envs.fabrication.ik import IKSolver, set_joints, tcp_pose  # noqa: E402
from sb3_span.envs.fabrication.prisms import PlaneMap, block_friction, create_prism, prism_spec  # noqa: E402
from sb3_span.envs.fabrication.robot import (  # noqa: E402
    LINKS,
    SUCTION_LINK,
    TCP_LINK,
    TOOL_LENGTH,
    gofa_urdf,
    joint_limits,
    load_gofa,
    shipped_urdf_path,
    write_urdf,
)
from sb3_span.envs.fabrication.settings import FabricationSettings  # noqa: E402
from sb3_span.envs.fabrication.suction import Suction  # noqa: E402


@pytest.fixture(scope="module")
def arm(tmp_path_factory: pytest.TempPathFactory):
    """A planning client with one GoFa at the origin."""
    client = connect()
    robot = load_gofa(client, write_urdf(tmp_path_factory.mktemp("urdf")), (0, 0, 0), 0.0)
    yield client, robot
    client.disconnect()


def test_zero_pose_tcp_matches_published_offsets(arm) -> None:
    client, robot = arm
    set_joints(client, robot, np.zeros(6))
    pos, orn = tcp_pose(client, robot)
    # x: joint_5 0.470 + joint_6 0.101 + our tool 0.15; z: 0.265 + 0.444 + 0.110 + 0.080
    assert TOOL_LENGTH == 0.15
    np.testing.assert_allclose(pos, (0.721, 0.0, 0.899), atol=1e-5)
    tool_z = np.array(client.getMatrixFromQuaternion(orn)).reshape(3, 3)[:, 2]
    np.testing.assert_allclose(tool_z, (1, 0, 0), atol=1e-5)  # tool0 z out of the flange along +x


@pytest.mark.parametrize(
    "q, expected",
    [
        ((math.pi / 2, 0, 0, 0, 0, 0), (0.0, 0.721, 0.899)),  # axis 1 turns the arm about z
        ((0, math.pi / 2, 0, 0, 0, 0), (0.634, 0.0, 0.265 - 0.721)),  # axis 2 tips everything above 0.265 m
    ],
)
def test_forward_kinematics_known_poses(arm, q, expected) -> None:
    client, robot = arm
    set_joints(client, robot, q)
    np.testing.assert_allclose(tcp_pose(client, robot)[0], expected, atol=1e-5)


def test_urdf_limits_masses_and_shipped_copy(arm) -> None:
    client, robot = arm
    lo, hi = joint_limits()
    assert math.degrees(lo[2]) == pytest.approx(-225) and math.degrees(hi[2]) == pytest.approx(85)
    for j in range(6):
        info = client.getJointInfo(robot, j)
        assert info[8] == pytest.approx(lo[j], abs=1e-5) and info[9] == pytest.approx(hi[j], abs=1e-5)
    assert client.getDynamicsInfo(robot, TCP_LINK)[0] < 1e-3  # not pybullet's 1 kg default
    moving = sum(client.getDynamicsInfo(robot, j)[0] for j in range(10))  # a fixed base reports mass 0
    assert moving == pytest.approx(sum(m for name, (m, _) in LINKS.items() if name != "base_link"), abs=1e-3)
    assert 25 < sum(m for m, _ in LINKS.values()) < 30  # about the datasheet's 27 kg
    assert shipped_urdf_path().read_text() == gofa_urdf()


def test_ik_reaches_random_targets_within_limits(arm) -> None:
    client, robot = arm
    lo, hi = map(np.array, joint_limits())
    rng = np.random.default_rng(3)
    ik = IKSolver(client, robot, seed=5)
    solved = 0
    for _ in range(12):
        q_true = rng.uniform(lo * 0.8, hi * 0.8)
        set_joints(client, robot, q_true)
        pos, orn = tcp_pose(client, robot)
        res = ik.solve(pos, orn, seed_q=np.zeros(6))
        if res is None:
            continue
        solved += 1
        assert np.all(res.q >= lo - 1e-9) and np.all(res.q <= hi + 1e-9)
        set_joints(client, robot, res.q)
        p, o = tcp_pose(client, robot)
        assert np.linalg.norm(np.subtract(p, pos)) < 1e-3
        assert abs(abs(float(np.dot(o, orn))) - 1) < 1e-6
    assert solved >= 10


# -- planning ------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def wall(arm):
    client, _robot = arm
    col = client.createCollisionShape(client.GEOM_BOX, halfExtents=(0.25, 0.02, 0.35))
    body = client.createMultiBody(0, col, basePosition=(0.65, 0, 0.35))
    yield body
    client.removeBody(body)


@pytest.mark.parametrize("backend", ["rrt", "ompl"])
def test_planner_path_is_collision_free(arm, wall, backend: str) -> None:
    if backend == "ompl":
        pytest.importorskip("ompl")
    client, robot = arm
    start, goal = np.array([-1.0, 0.5, 0.3, 0, 0.6, 0]), np.array([1.0, 0.5, 0.3, 0, 0.6, 0])
    chk = CollisionChecker(client, robot, [wall], safety=0.005)
    assert not CollisionChecker(client, robot, [wall], safety=0.0).check_path([start, goal])  # must detour
    res = path_planner.plan_path(start, goal, chk.is_valid, *joint_limits(), backend=backend, seed=1)
    assert res.backend == backend
    np.testing.assert_allclose(res.path[0], start)
    np.testing.assert_allclose(res.path[-1], goal)
    # an independent check at zero clearance, every interpolated state at 0.005 rad
    exact = CollisionChecker(client, robot, [wall], safety=0.0)
    dense = densify(res.path, 0.005)
    assert all(exact.is_valid(q) for q in dense)


def test_a_check_budget_gives_the_same_path_on_a_slower_machine(arm, wall) -> None:
    """Issue #28 item 1: the planners' budget counts collision checks, not seconds, so a seeded search whose
    every check is slowed (as on a loaded machine) returns the same path; a budget too small for the detour
    (spent before the first sample) fails by its count, not by the (far) time limit."""
    client, robot = arm
    start, goal = np.array([-1.0, 0.5, 0.3, 0, 0.6, 0]), np.array([1.0, 0.5, 0.3, 0, 0.6, 0])
    chk = CollisionChecker(client, robot, [wall], safety=0.005)

    def slowed(q: np.ndarray) -> bool:
        time.sleep(2e-4)
        return chk.is_valid(q)

    plan = dict(backend="rrt", seed=1, max_checks=20_000, time_limit=600.0)
    fast = path_planner.plan_path(start, goal, chk.is_valid, *joint_limits(), **plan)
    slow = path_planner.plan_path(start, goal, slowed, *joint_limits(), **plan)
    assert len(fast.path) == len(slow.path) > 2
    assert all(np.array_equal(a, b) for a, b in zip(fast.path, slow.path, strict=True))
    for backend in ("rrt", "ompl"):
        with pytest.raises(path_planner.PlanningError, match=r"in 3 x 1 checks or 600.0 s"):
            path_planner.plan_path(start, goal, chk.is_valid, *joint_limits(), backend=backend, max_checks=1, time_limit=600.0)


def test_planner_backend_names(monkeypatch: pytest.MonkeyPatch) -> None:
    assert path_planner.resolve_backend("rrt") == "rrt"
    with pytest.raises(ValueError, match="planner 'prm' is not allowed"):
        path_planner.resolve_backend("prm")
    monkeypatch.setattr(path_planner, "ompl_available", lambda: False)  # as on a machine without ompl
    assert path_planner.resolve_backend("auto") == "rrt"
    with pytest.raises(ValueError, match="needs the optional package ompl"):
        path_planner.resolve_backend("ompl")


# -- blocks, friction, suction ---------------------------------------------------------------------------
def _ramp_slides(angle_deg: float, tmp: Path, mu: float = 0.7) -> float:
    """Displacement (m) in 0.6 s of a flat block resting on a ramp tilted by ``angle_deg``."""
    c = connect()
    c.setGravity(0, 0, -9.81)
    c.setPhysicsEngineParameter(fixedTimeStep=1e-3, numSolverIterations=100)
    plane = PlaneMap(0.05, 0.05, 0.0, 0.0)
    slab = prism_spec(clean_polygon(np.array([[-4, -1], [4, -1], [4, 0], [-4, 0]], float)), plane, 600, static=True)
    block = prism_spec(clean_polygon(np.array([[-1, 0], [1, 0], [1, 0.5], [-1, 0.5]], float)), plane, 600)
    phi = math.radians(angle_deg)
    orn = (0.0, math.sin(phi / 2), 0.0, math.cos(phi / 2))
    normal = np.array([math.sin(phi), 0.0, math.cos(phi)])
    create_prism(
        c, slab, friction=block_friction(mu), rgba=(1, 1, 1, 1), mesh_dir=tmp, position=tuple(-0.025 * normal), orientation=orn
    )
    body = create_prism(
        c,
        block,
        friction=block_friction(mu),
        rgba=(1, 0, 0, 1),
        mesh_dir=tmp,
        position=tuple((0.0125 + 2e-4) * normal),
        orientation=orn,
    )
    p0 = np.array(c.getBasePositionAndOrientation(body)[0])
    for _ in range(600):
        c.stepSimulation()
    moved = float(np.linalg.norm(np.array(c.getBasePositionAndOrientation(body)[0]) - p0))
    c.disconnect()
    return moved


def test_block_block_friction_equals_lp_mu(tmp_path: Path) -> None:
    # μ = 0.7 → sliding starts at atan(0.7) = 35°; with 0.7 per body (product 0.49) it would slide at 26°
    assert block_friction(0.7) == pytest.approx(math.sqrt(0.7))
    assert _ramp_slides(31.0, tmp_path) < 2e-3
    assert _ramp_slides(39.0, tmp_path) > 2e-2


def test_block_inertia_and_hourglass_waist(tmp_path: Path) -> None:
    c = connect()
    tmp = tmp_path
    plane = PlaneMap(0.05, 0.05, 0.0, 0.3)
    hexa = prism_spec(clean_polygon(np.array(hexagon(0, H))), plane, 600)
    m, r, d = hexa.mass, 0.05, 0.05
    assert m == pytest.approx(600 * 3 * math.sqrt(3) / 2 * r * r * d)
    np.testing.assert_allclose(
        hexa.inertia_diag,
        [m * (5 * r * r / 24 + d * d / 12), 5 / 12 * m * r * r, m * (5 * r * r / 24 + d * d / 12)],
        rtol=1e-9,
    )
    body = create_prism(c, hexa, friction=0.8, rgba=(1, 0, 0, 1), mesh_dir=tmp)
    np.testing.assert_allclose(c.getDynamicsInfo(body, -1)[2], hexa.inertia_diag, rtol=1e-6)
    assert c.getDynamicsInfo(body, -1)[1] == pytest.approx(0.8)
    c.removeBody(body)
    hg60 = prism_spec(clean_polygon(np.array(_rotated(HOURGLASS_0, 60))), plane, 600)
    assert len(hg60.parts) == 2 and hg60.angle != 0.0  # principal axes are not the lattice axes
    body = create_prism(c, hg60, friction=0.8, rgba=(1, 0, 0, 1), mesh_dir=tmp)
    pos, _orn = c.getBasePositionAndOrientation(body)
    np.testing.assert_allclose(pos, hg60.position, atol=1e-9)
    hg = create_prism(
        c,
        prism_spec(clean_polygon(np.array(HOURGLASS_0)), plane, 600),
        friction=0.8,
        rgba=(1, 0, 0, 1),
        mesh_dir=tmp,
        position=(0.0, 0.0, 1.0),
        orientation=(0, 0, 0, 1),
    )
    waist_side = c.rayTest((0.035, -1, 1.0), (0.035, 1, 1.0))[0][0]
    centre = c.rayTest((0.0, -1, 1.0), (0.0, 1, 1.0))[0][0]
    assert centre == hg and waist_side == -1  # a convex hull would fill the waist
    c.disconnect()


def _arch_after_step_3_release(hold: str) -> tuple[dict, float, float]:
    """Blocks 0-2 of the arch at their designed poses, no arms: block 2 held, then block 1 let go.

    :return: the measurement 2 s after the release, block 2's hold force (N) just before it, block weight (N)
    """
    from sb3_span.envs.fabrication.cell import Cell
    from sb3_span.envs.fabrication.holds import lp_hold_force, partial_structure
    from sb3_span.envs.fabrication.report import measure

    structure = load_design(ARCH)
    with Cell(structure, CellConfig()) as cell:
        for order in (0, 1, 2):
            spec = cell.specs[order]
            cell.spawn_block(order, spec.position, spec.orientation)
        sim, bodies = cell.sim, cell.blocks["sim"]
        targets = {o: (cell.specs[o].position, cell.specs[o].orientation) for o in bodies}
        holds = {o: Suction.fixed_to_world(sim, bodies[o]) for o in (1, 2)}
        cell.before_step.append(holds[2].apply)
        weight = cell.specs[2].mass * 9.81
        if hold == "press":
            hf = lp_hold_force(partial_structure(structure.raw, (0, 1, 2), [2]), 2)
            holds[2].press(*hf.world(weight, cell.cfg.scale), ramp_steps=200)
        cell.step(0.2)
        pushed = np.array(holds[2].wrench().force)
        holds[1].release()
        cell.step(2.0)
        return measure(sim, bodies, targets, 3e-3, 0.02), pushed, weight


def test_arch_state_needs_the_lp_push_not_a_stiff_hold() -> None:
    # the cause of "step 3 did not stand": a stiff position hold carries block 2's weight and nothing more
    rigid, pushed, weight = _arch_after_step_3_release("rigid")
    np.testing.assert_allclose(pushed, (0, 0, -weight), atol=0.01 * weight)  # its weight: no push on block 1
    assert rigid["displacement_m"][1] > 0.02 and not rigid["stood"]  # block 1 slides down its 60° face
    pressed, pushed, _ = _arch_after_step_3_release("press")
    assert pushed[0] < -0.5  # the reaction of pushing block 2 towards +x, into block 1
    assert pressed["stood"] and pressed["max_displacement_m"] < 2e-3


def test_suction_holds_with_weight_and_drops_when_overloaded(tmp_path: Path) -> None:
    client = connect()
    client.setGravity(0, 0, -9.81)
    client.setPhysicsEngineParameter(fixedTimeStep=1e-3, numSolverIterations=100)
    robot = load_gofa(client, write_urdf(tmp_path), (0, 0, 0), 0.0)
    q = np.zeros(6)
    set_joints(client, robot, q)
    client.setJointMotorControlArray(robot, list(range(6)), client.POSITION_CONTROL, targetPositions=q, forces=[2000] * 6)
    spec = prism_spec(clean_polygon(np.array(hexagon(0, 0))), PlaneMap(0.05, 0.05, 0.0, 0.0), 600)
    turn = (0.0, 0.0, -math.sin(math.pi / 4), math.cos(math.pi / 4))  # prism axis along the tool axis (+x)
    block = create_prism(
        client, spec, friction=0.8, rgba=(1, 0, 0, 1), mesh_dir=tmp_path, position=(0.721 + 0.025, 0, 0.899), orientation=turn
    )
    cup = Suction(client, robot)
    assert cup.max_force == pytest.approx(5 * 9.81)
    cup.grasp(block)
    for _ in range(500):
        client.stepSimulation()
    w = cup.wrench()
    assert w.force_norm == pytest.approx(spec.mass * 9.81, rel=0.02)
    assert np.linalg.norm(np.subtract(client.getBasePositionAndOrientation(block)[0], (0.746, 0, 0.899))) < 5e-4
    client.changeConstraint(cup.constraint, maxForce=0.5)  # below the 1.9 N weight: the cup cannot hold it
    for _ in range(1000):
        client.stepSimulation()
    assert client.getBasePositionAndOrientation(block)[0][2] < 0.899 - 0.05
    assert SUCTION_LINK == TCP_LINK - 1
    client.disconnect()


# -- full runs: physics verdicts, hold protocol, report ------------------------------------------------------
def test_arch_stands_and_report_fields(tmp_path: Path) -> None:
    calls = []

    def lp(structure: dict) -> dict:
        calls.append(structure)
        return {"stable": True}

    rep = fabricate(
        DATA / "example_arch.json",
        settings=FabricationSettings(planner="rrt", **FAST),
        lp_check=lp,
        report=tmp_path / "r.json",
        gif=tmp_path / "r.gif",
        frames_dir=tmp_path / "png",
    )
    assert rep["completed"] and rep["final_stood"] and rep["final"]["max_displacement_m"] < 2e-3
    assert rep["final_stood_in_plane"] and rep["final_out_of_plane_ok"]
    final = rep["final"]  # the in-plane and out-of-plane parts never exceed the whole
    assert final["max_in_plane_displacement_m"] <= final["max_displacement_m"] + 1e-9
    assert final["max_out_of_plane_displacement_m"] <= final["max_displacement_m"] + 1e-9
    assert rep["lp_stable"] is True and rep["agrees_with_lp"] is True and calls[0]["mu"] == 0.7
    step = rep["steps"][0]
    assert step["after_release"] is None and step["after_hold"]["stood"] and step["arm"] == 0
    held = step["hold_wrench"]["0"]
    assert np.linalg.norm(held["force_N"]) == pytest.approx(held["block_weight_N"], rel=0.05)
    saved = json.loads((tmp_path / "r.json").read_text())
    for key in (
        "steps",
        "final",
        "final_stood",
        "lp_stable",
        "thresholds",
        "scale_m",
        "depth_m",
        "mu",
        "body_friction",
        "planner",
        "seconds_per_block",
    ):
        assert key in saved
    assert saved["body_friction"] == pytest.approx(math.sqrt(0.7), abs=1e-6)
    assert (tmp_path / "r.gif").stat().st_size > 0 and len(list((tmp_path / "png").glob("*.png"))) == rep["frames"]


def test_cantilever_falls_after_release() -> None:
    rep = Fabricator(
        cantilever(),
        settings=FabricationSettings(planner="ompl" if path_planner.ompl_available() else "rrt", **FAST),
        lp_check=None,
    ).run()
    assert rep["steps"][0]["after_hold"]["stood"]  # held by arm 1 it stays put
    assert rep["completed"] and not rep["final_stood"]
    assert rep["final"]["max_displacement_m"] > 0.02
    # it tips over in the build plane (the LP's question), whatever it does out of it
    assert not rep["final_stood_in_plane"] and rep["final"]["max_in_plane_displacement_m"] > 0.02
    assert rep["lp_stable"] is None and rep["agrees_with_lp"] is None


def test_alternating_arms_release_then_place() -> None:
    rep = Fabricator(DATA / "example_column.json", settings=FabricationSettings(planner="rrt", **FAST), lp_check=None).run()
    assert rep["completed"] and rep["final_stood"]
    s0, s1, s2 = rep["steps"]
    assert (s0["arm"], s1["arm"], s2["arm"]) == (0, 1, 0)
    assert s1["released"] is None and s2["released"] == 0  # arm 0 lets go of block 0 before picking block 2
    assert s2["after_release"]["stood"] and set(s2["hold_wrench"]) == {"0", "1"}


def test_arch_gap5_every_step_and_the_arch_stand() -> None:
    rep = fabricate(ARCH, settings=FabricationSettings(planner="rrt", **FAST))
    assert rep["completed"] and rep["error"] is None and rep["n_placed"] == 5
    assert [st["stood"] for st in rep["steps"]] == [True] * 5
    assert rep["final_stood"] and rep["lp_stable"] is True and rep["agrees_with_lp"] is True
    assert rep["holds"]["mode"] == "press"
    assert [st["arm"] for st in rep["steps"]] == [0, 1, 0, 1, 0]
    assert [st["released"] for st in rep["steps"]] == [None, None, 0, 1, 2]
    for st in rep["steps"][2:]:  # each release: the other arm first takes up the LP's hold
        press = st["press"]
        assert press["applied"] and press["lp_stable"] and press["arm"] == 1 - st["arm"]
        assert np.linalg.norm(press["force_N"]) <= rep["suction_limit_N"]  # within the gripper's limit
        assert st["after_release"]["stood"]
    step3 = rep["steps"][3]
    assert step3["press"]["order"] == 2 and step3["press"]["force_N"][0] > 0.5  # block 2 pushed into block 1
    assert step3["hold_wrench"]["0"]["mode"] == "press" and step3["hold_wrench"]["1"]["mode"] == "rigid"
    assert any("arm 0 took up the LP's hold on block 2" in note for note in rep["notes"])


def test_arch_gap5_with_rigid_holds_collapses_at_step_3() -> None:
    # the earlier behaviour, kept as hold="rigid": the LP-stable state after the release falls
    rep = Fabricator(ARCH, settings=FabricationSettings(planner="rrt", hold="rigid", **FAST)).run()
    assert [st["stood"] for st in rep["steps"]] == [True, True, True, False]
    step3 = rep["steps"][3]
    assert step3["after_release"]["max_displacement_m"] > 0.02  # block 1 slid down its 60° face
    assert step3["press"]["lp_stable"] is True and step3["press"]["applied"] is False
    assert rep["error"].startswith("step 3 did not stand") and not rep["final_stood"]
    assert any("the difference is the hold model" in note for note in rep["notes"])


@pytest.mark.parametrize("make", [hourglass_on_ground, hourglass_in_notch])
def test_hourglass_stands(make) -> None:
    rep = Fabricator(make(), settings=FabricationSettings(planner="rrt", **FAST), lp_check=None).run()
    assert rep["completed"] and rep["final_stood"] and rep["final"]["max_rotation_rad"] < 0.01


def test_bad_cell_and_settings_values() -> None:
    with pytest.raises(ValueError, match=r"scale = 0\.0 is not allowed"):
        CellConfig(scale=0.0)
    with pytest.raises(ValueError, match="joint_speed = -1 is not allowed"):
        FabricationSettings(joint_speed=-1)
    with pytest.raises(ValueError, match=r"hold = 'soft' is not allowed; use one of \['press', 'rigid'\]"):
        FabricationSettings(hold="soft")
    with pytest.raises(ValueError, match=r"friction_reserve = 1\.0 is not allowed"):
        FabricationSettings(friction_reserve=1.0)
    with pytest.raises(ValueError, match="planar = 'yes' is not allowed: it must be True or False"):
        FabricationSettings(planar="yes")


MATERIAL_GAP14 = Path(__file__).resolve().parents[1] / "docs/experiments/exp2/fabrication_sacd_material_heavy/gap14.json"


def test_the_material_agents_gap_14_stands_in_the_2d_agreement_mode() -> None:
    # issue #28's regression: the design that failed most reliably (12 blocks, LP-stable at every step; RRT seed 0)
    # stands when the placed blocks are held in the build plane, as the 2-D LP assumes
    rep = fabricate(MATERIAL_GAP14, settings=FabricationSettings(planner="rrt", seed=0, planar=True))
    assert rep["planar"] is True and rep["completed"] and rep["n_placed"] == 12
    assert rep["final_stood"] and rep["final_stood_in_plane"] and rep["agrees_with_lp"] is True
    assert rep["final"]["max_out_of_plane_rotation_rad"] < 1e-3 and rep["final"]["max_out_of_plane_displacement_m"] < 1e-4


@pytest.mark.slow
def test_the_material_agents_gap_14_tips_out_of_the_plane_in_the_free_3d_build() -> None:
    # the same build without the planar joint: a step tips, and what tips it is the out-of-plane twist (the 2-D LP
    # has no variable for it): in the build plane that state stands
    rep = fabricate(MATERIAL_GAP14, settings=FabricationSettings(planner="rrt", seed=0))
    assert rep["planar"] is False and not rep["completed"]
    failed = next(st for st in rep["steps"] if not st["stood"])
    measured = failed["after_hold"] or failed["after_release"]
    assert measured["stood_in_plane"] and not measured["out_of_plane_ok"]


# -- command line --------------------------------------------------------------------------------------------
def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "sb3_span.envs.fabrication", *args], capture_output=True, text=True, timeout=120
    )


def test_cli_builds_example(tmp_path: Path) -> None:
    out = _cli(
        str(DATA / "example_arch.json"),
        "--report",
        str(tmp_path / "r.json"),
        "--gif",
        str(tmp_path / "r.gif"),
        "--settle",
        "0.2",
        "--final",
        "0.5",
        "--speed",
        "4",
        "--planner",
        "rrt",
    )
    assert out.returncode == 0, out.stderr
    assert "final structure stood" in out.stdout and out.stderr == ""
    assert json.loads((tmp_path / "r.json").read_text())["final_stood"] is True


@pytest.mark.parametrize(
    "content, extra, message",
    [
        (None, [], "does not exist"),
        ("{not json", [], "is not valid JSON"),
        ("type", [], "block type 'pentagon' is not allowed; use one of ['hexagon'"),
        ("two", [], "blocks[2]: a polygon needs at least 3 vertices, got 2"),
        ("ok", ["--scale", "-0.05"], "scale = -0.05 is not allowed: it must be a positive length"),
        ("folder", [], "is a folder; give a structure JSON file"),
    ],
)
def test_cli_bad_input(tmp_path: Path, content: str | None, extra: list[str], message: str) -> None:
    path = tmp_path / "s.json"
    if content == "folder":
        path.mkdir()
    elif content == "{not json":
        path.write_text(content)
    elif content is not None:
        s = cantilever()
        if content == "type":
            s["blocks"][2]["type"] = "pentagon"
        if content == "two":
            s["blocks"][2]["vertices"] = [[0, 0], [1, 0]]
        path.write_text(json.dumps(s))
    out = _cli(str(path), *extra)
    assert out.returncode == 2
    assert message in out.stderr and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


# -- LP verdict vs physics on hand-built lattice designs; collision-free two-arm gap-3 arch -------------------
def _lattice(gap: int, *blocks: tuple[str, tuple[int, int]]) -> dict:
    """A 7 x 5 lattice assembly (centred bases) with ``blocks`` placed in order, arms alternating, all released."""
    from sb3_span.envs.assembly import Assembly

    asm = Assembly(7, 5, gap)
    for i, (kind, offset) in enumerate(blocks):
        asm.place(kind, offset, i % 2, hold=False)
    return asm.export()


def _settle_alone(structure: dict, final_s: float = 1.0) -> dict:
    """Physics only: every block spawned free at its designed pose, then ``final_s`` s of physics."""
    from sb3_span.envs.fabrication.cell import Cell
    from sb3_span.envs.fabrication.holds import released
    from sb3_span.envs.fabrication.report import measure

    with Cell(parse_design(released(structure)), CellConfig()) as cell:
        for order, spec in enumerate(cell.specs):
            cell.spawn_block(order, spec.position, spec.orientation)
        targets = {o: (cell.specs[o].position, cell.specs[o].orientation) for o in cell.blocks["sim"]}
        cell.step(final_s)
        return measure(cell.sim, cell.blocks["sim"], targets, 3e-3, 0.02)


# left base x in [0, 3] (gap 1) or [0, 2] (gap 3), right base from x = 4 (gap 1) or 5 (gap 3); lattice units
LP_STABLE = {
    "hexagon_on_left_base": (1, ("hexagon", (2, 1))),
    "hourglass_on_its_long_edge": (1, ("hourglass-0", (1, 0))),
    "two_hexagons_stacked": (1, ("hexagon", (2, 1)), ("hexagon", (1, 3))),
    "hexagon_and_hourglass_bridging_both_bases": (1, ("hexagon", (2, 1)), ("hourglass-0", (3, 0))),
    "hourglass_and_tilted_hourglass_on_both_bases": (1, ("hourglass-0", (1, 0)), ("hourglass-120", (5, 0))),
}
LP_UNSTABLE = {
    # an hourglass on its narrow end, centroid 0.25 beyond the base's end
    "hourglass_60_on_narrow_end_beyond_left_base": (1, ("hourglass-60", (4, -1))),
    "hourglass_120_on_narrow_end_beyond_right_base": (1, ("hourglass-120", (5, 0))),
    "hourglass_60_beyond_short_base": (3, ("hourglass-60", (3, -1))),
    # a hexagon resting on a single slanted (60°) face of a hexagon, its centroid beyond the base: cantilever
    "hexagon_on_slanted_face_beyond_gap_1": (1, ("hexagon", (2, 1)), ("hexagon", (3, 2))),
    "hexagon_on_slanted_face_beyond_gap_3": (3, ("hexagon", (1, 1)), ("hexagon", (2, 2))),
    "hexagon_cantilevered_off_an_hourglass": (1, ("hourglass-0", (1, 0)), ("hexagon", (3, 1))),
}


@pytest.mark.parametrize("name", sorted(LP_STABLE))
def test_lp_stable_design_stands_in_pybullet(name: str) -> None:
    from sb3_span.envs.polygons import check_structure

    s = _lattice(*LP_STABLE[name])
    assert check_structure(s)["stable"] is True
    m = _settle_alone(s)
    assert m["stood"] and m["max_displacement_m"] < 2e-3


@pytest.mark.parametrize("name", sorted(LP_UNSTABLE))
def test_lp_unstable_design_falls_in_pybullet(name: str) -> None:
    from sb3_span.envs.polygons import check_structure

    s = _lattice(*LP_UNSTABLE[name])
    assert check_structure(s)["stable"] is False
    m = _settle_alone(s)
    assert not m["stood"]


class _CollisionWatch(Fabricator):
    """A run that records pybullet contact points between the two arms and between an arm and a block.

    Checked after every executed path state (:meth:`Fabricator._on_state`) and every 10th physics step
    (a :attr:`Cell.before_step` hook, which covers settling, holds and presses). The contact of an arm's
    suction cup or tool flange with that arm's own current block (the one it picks, holds or has just let
    go) is the grasp, not a collision.
    """

    def _on_state(self) -> None:
        super()._on_state()
        if not hasattr(self, "hits"):
            self.hits, self.n_checks, self._k = [], 0, 0
            self.cell.before_step.append(self._every)
        self._check()

    def _every(self) -> None:
        self._k += 1
        if self._k % 10 == 0:
            self._check()

    def _own(self, arm: int) -> int | None:
        mine = [o for o in self.cell.blocks["sim"] if self.structure.blocks[o].arm == arm]
        return max(mine) if mine else None

    def _check(self) -> None:
        sim, (r0, r1) = self.cell.sim, self.cell.robots["sim"]
        self.n_checks += 1
        self.hits += [("arm-arm", p[3], p[4], p[8]) for p in sim.getContactPoints(r0, r1)]
        for arm, robot in enumerate((r0, r1)):
            own = self._own(arm)
            for order, body in self.cell.blocks["sim"].items():
                for p in sim.getContactPoints(robot, body):
                    if order == own and p[3] in (SUCTION_LINK, TCP_LINK):
                        continue
                    self.hits.append((f"arm {arm} - block {order}", p[3], p[4], p[8]))


def test_two_arm_gap3_arch_has_no_arm_arm_or_arm_structure_collision() -> None:
    from sb3_span.envs.planner import plan

    fab = _CollisionWatch(plan("Span-v0", 3).structure, settings=FabricationSettings(planner="rrt", **FAST))
    rep = fab.run()
    assert rep["completed"] and rep["error"] is None and rep["final_stood"] and rep["lp_stable"] is True
    assert fab.n_checks > 1000
    assert fab.hits == []


def _without_clocks(report: dict) -> dict:
    """A report without its wall-clock figures (the only part a seed does not fix)."""
    if isinstance(report, dict):
        return {
            k: _without_clocks(v)
            for k, v in report.items()
            if k not in ("wall_s", "planning_s", "seconds_per_block", "report")
        }
    if isinstance(report, list):
        return [_without_clocks(v) for v in report]
    return report


def test_the_same_seed_gives_the_same_build_and_repeats_give_a_standing_rate() -> None:
    """Each repeat is built in a fresh process, so a seed fixes every random choice, OMPL's included (the same
    --seed 0 twice gave two verdicts while OMPL was unseeded)."""
    from sb3_span.envs.fabrication.repeats import repeat_builds

    planner = "ompl" if path_planner.ompl_available() else "rrt"
    out = repeat_builds(cantilever(), [0, 0, 1], settings=FabricationSettings(planner=planner, **FAST))
    first, again, other = out["runs"]
    assert _without_clocks(first) == _without_clocks(again) and first["seed"] == 0 and first["reproducible"]
    assert other["seed"] == 1 and other["planner"]["backend"] == planner
    assert out["seeds"] == [0, 0, 1] and out["stood"] == [False, False, False] and out["standing_rate"] == 0.0
    with pytest.raises(ValueError, match=r"seeds \[-1\] are not allowed; allowed: one or more integers >= 0"):
        repeat_builds(cantilever(), [-1])


def test_progress_is_reported_block_by_block() -> None:
    calls: list[tuple[int, int]] = []
    fabricate(
        DATA / "example_column.json",
        settings=FabricationSettings(planner="rrt", **FAST),
        progress=lambda i, n: calls.append((i, n)),
    )
    n = len([b for b in json.loads((DATA / "example_column.json").read_text())["blocks"] if b["support"] != "ground"])
    assert calls == [(i, n) for i in range(1, n + 1)] and n >= 2


def test_cli_repeats_prints_each_seed_and_the_rate(tmp_path: Path) -> None:
    path = tmp_path / "cantilever.json"
    path.write_text(json.dumps(cantilever()))
    out = _cli(
        str(path),
        "--repeats",
        "2",
        "--seed",
        "3",
        "--planner",
        "rrt",
        "--settle",
        "0.2",
        "--final",
        "0.5",
        "--speed",
        "4",
        "--report",
        str(tmp_path / "r.json"),
    )
    assert out.returncode == 0, out.stderr
    assert "seed 3: 1/1 blocks placed; final structure did not stand" in out.stdout
    assert "stood in 0 of 2 builds (seeds 3-4): standing rate 0.00" in out.stdout
    assert json.loads((tmp_path / "r.json").read_text())["seeds"] == [3, 4]
    bad = _cli(str(path), "--repeats", "2", "--gif", str(tmp_path / "x.gif"))
    assert bad.returncode == 2 and "--gif and --frames draw one build: not with --repeats above 1" in bad.stderr


def test_the_displacement_limit_grows_with_the_designs_length() -> None:
    """Issue #28 item 2: 3 mm for a short design, 1/125 of the length for a long one (an arch sags by closing
    each joint's clearance), the fixed limit alone with sag_per_length 0; a bad ratio is named."""
    s = FabricationSettings()
    assert s.displacement_limit(0.25) == pytest.approx(3e-3)  # gap-5 scale: 2 mm by length, the 3 mm floor
    assert s.displacement_limit(0.7) == pytest.approx(5.6e-3)
    assert FabricationSettings(sag_per_length=0).displacement_limit(0.7) == pytest.approx(3e-3)
    with pytest.raises(ValueError, match=r"sag_per_length = 0.5 is not allowed: it must be in \[0, 0.1\)"):
        FabricationSettings(sag_per_length=0.5)
    with pytest.raises(ValueError, match="plan_checks = 0 is not allowed"):
        FabricationSettings(plan_checks=0)
