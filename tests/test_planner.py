"""The exact planner: known optima, replay in the envs, brute force on tiny grids, limits, demonstrations, CLI."""

import json

import gymnasium as gym
import numpy as np
import pytest

import sb3_span  # noqa: F401  (registers the env ids)
from sb3_span.envs.assembly import Assembly
from sb3_span.envs.constants import SUCCESS
from sb3_span.envs.planner import Planner, PlanResult, make_task, plan
from sb3_span.envs.planner_cli import crop
from sb3_span.envs.planner_cli import main as plan_main
from sb3_span.envs.task import SpanTask

HOURGLASS_TYPES = ("hexagon", "hourglass-0", "hourglass-60", "hourglass-120")
# gaps cheap enough for CI (each well under a second; the full tables are in docs/planner_results.md)
CHEAP = {"Span-v0": [1, 2, 3, 4, 5], "SpanHourglass-v0": [1, 2, 3, 4, 5, 6, 8]}


@pytest.fixture(scope="module")
def plans() -> dict[tuple[str, int], PlanResult]:
    out = {}
    for env_id, gaps in CHEAP.items():
        planner = Planner(make_task(env_id), time_limit=60)
        for gap in gaps:
            out[env_id, gap] = planner.plan(gap)
    return out


# ---------------------------------------------------------------------------------------------- known optima
@pytest.mark.parametrize("gap", [1, 2])
def test_experiment_1_gaps_1_and_2_need_three_hexagons(plans, gap):
    # Hexagons touch a ground only with their bottom side (one unit, lying on the ground's top at y = 0):
    # the ground triangles below y = 0 meet each other at vertices only, so nothing reaches into the gap.
    # One hexagon therefore touches one base. Two hexagons, one on each base, stand side by side at the
    # same height, and flat-bottomed hexagons side by side meet at a vertex, not a side. So 3 are needed,
    # and 3 suffice: one on each base's inner edge (bottoms [6, 7] and [9, 10] for both gaps, the centred
    # layout's left base ends at 7 and the right one starts at 8 or 9) and a keystone against both.
    r = plans["Span-v0", gap]
    assert (r.found, r.proven, r.n_blocks, r.lower_bound, r.stop_reason) == (True, True, 3, 3, "done")
    assert r.optimal and 0 < r.min_step_margin <= r.margin  # the minimum over the steps includes the last one


@pytest.mark.parametrize("gap", [1, 2])
def test_experiment_2_gaps_1_and_2_need_two_blocks(plans, gap):
    # Experiment 2: the right base is one triangle in the grid's last column (top side [29, 30]) and the
    # left base ends at 29 - gap. A block touches a ground only with a downward side on the ground's top,
    # so one block would need such sides on both [28 - gap, 29 - gap] and [29, 30]: a bottom 3 (gap 2: 4)
    # units long, or two separate ones that far apart. The hexagon's bottom is 1 long, the hourglasses'
    # at most 2, so one block never links the bases (the lattice bound already says 2). Two do: the first
    # sits on the right triangle, the second goes against it (support "last") and lands on the left base.
    r = plans["SpanHourglass-v0", gap]
    assert (r.found, r.proven, r.n_blocks, r.lower_bound, r.stop_reason) == (True, True, 2, 2, "done")
    planner = Planner(make_task("SpanHourglass-v0"))
    planner.plan(gap, max_blocks=1)
    assert planner._root_bound(1) == 2  # the relaxation alone rules one block out


def test_no_design_within_the_block_limit_is_proven():
    r = plan("SpanHourglass-v0", 8, max_blocks=5)
    assert (r.found, r.proven, r.n_blocks, r.stop_reason) == (False, True, None, "done")
    assert r.lower_bound == 6 and not r.optimal and r.actions == []


# ---------------------------------------------------------------------------------------------- replay
@pytest.mark.parametrize("env_id,gap", [(e, g) for e, gaps in CHEAP.items() for g in gaps])
def test_every_plan_replays_in_the_env(plans, env_id, gap):
    r = plans[env_id, gap]
    assert r.found and r.proven and r.optimal and len(r.actions) == r.n_blocks
    env = gym.make(env_id, invalid_action="raise", compute_margin="always")
    env.reset(seed=0, options={"gap": gap})
    margins = []
    for i, action in enumerate(r.actions):
        _, _, terminated, truncated, info = env.step(action)
        margins.append(info["margin"])
        assert not truncated and terminated == (i == len(r.actions) - 1)
    assert info["is_success"] and info["termination"] == SUCCESS and info["n_blocks"] == r.n_blocks == len(r.actions)
    assert info["margin"] == pytest.approx(r.margin, rel=1e-6)
    assert min(margins) == pytest.approx(r.min_step_margin, rel=1e-6)
    assert r.step_margins == pytest.approx(margins, rel=1e-6)
    assert env.unwrapped.export_structure() == r.structure
    env.close()


def test_plan_json_is_the_checker_and_fabrication_format(plans):
    from sb3_span.envs.fabrication.design import parse_design
    from sb3_span.envs.polygons import check_structure

    r = plans["SpanHourglass-v0", 6]
    data = json.loads(json.dumps(r.structure))
    assert check_structure(data, margin=True)["stable"] is True
    assert check_structure(data, margin=True)["margin"] == pytest.approx(r.margin, abs=1e-5)
    assert Assembly.from_export(data).structure.n_blocks == r.n_blocks
    parse_design(data)  # what sb3-span-fabricate reads


# ---------------------------------------------------------------------------------------------- brute force
def brute_force_minimum(task: SpanTask, gap: int, max_blocks: int) -> int | None:
    """Fewest blocks of a successful episode, by enumerating every legal action sequence (no pruning)."""
    task.reset(gap)
    best = None

    def visit(depth: int) -> None:
        nonlocal best
        arm = task.acting_arm
        for sub in np.flatnonzero(task.placement_mask()):
            out = task.apply({arm: int(sub)})
            if out.termination == SUCCESS:
                best = depth if best is None else min(best, depth)
            elif not out.terminated and depth < max_blocks:
                visit(depth + 1)
            task.undo(out)

    visit(1)
    return best


TINY = {
    # hexagons, any support: gaps 1-2 need 3 blocks, a 6x4 grid holds no design for gaps 3-4 (4 blocks at most)
    "hex-any": dict(
        n_cols=6, n_rows=4, block_types=("hexagon",), support="any", layout="centred", gap_range=(1, 4), max_steps=4
    ),
    # low friction: no design within 4 blocks for gap 1, although the lattice bound is 3
    "hex-any-mu0.3": dict(
        n_cols=7, n_rows=4, block_types=("hexagon",), support="any", layout="centred", gap_range=(1, 5), max_steps=4, mu=0.3
    ),
    # experiment-2 rules on 7 columns: gap 4 needs 4 blocks where the lattice bound says 3 (stability costs one)
    "hourglass-last": dict(
        n_cols=7,
        n_rows=4,
        block_types=HOURGLASS_TYPES,
        support="last",
        layout="long_left",
        start="right",
        gap_range=(1, 5),
        max_steps=4,
    ),
}


@pytest.mark.parametrize(
    "name,gap",
    [("hex-any", g) for g in (1, 2, 3, 4)] + [("hex-any-mu0.3", 1)] + [("hourglass-last", g) for g in (1, 2, 3, 4, 5)],
)
def test_planner_matches_brute_force_on_tiny_grids(name, gap):
    cfg = TINY[name]
    expected = brute_force_minimum(SpanTask(**cfg), gap, cfg["max_steps"])
    r = Planner(SpanTask(**cfg), time_limit=60).plan(gap)
    assert r.proven and r.stop_reason == "done"
    assert (r.n_blocks if r.found else None) == expected
    if expected is None:
        assert r.lower_bound > cfg["max_steps"]
    else:
        assert r.lower_bound == expected


def test_stability_can_cost_more_blocks_than_the_lattice_bound():
    planner = Planner(SpanTask(**TINY["hourglass-last"]))
    r = planner.plan(4)
    assert planner._root_bound(4) == 3 and r.n_blocks == 4


# ---------------------------------------------------------------------------------------------- limits
@pytest.mark.parametrize("limits,reason", [(dict(node_limit=3), "node_limit"), (dict(time_limit=1e-3), "time_limit")])
def test_a_limit_before_any_design_returns_nothing_unproven(limits, reason):
    r = plan("SpanHourglass-v0", 10, **limits)
    assert (r.found, r.proven, r.n_blocks, r.stop_reason, r.actions) == (False, False, None, reason, [])
    assert 1 <= r.lower_bound <= 8 and not r.optimal  # 8 is the minimum: the bound never overshoots


def test_a_limit_after_a_design_at_the_current_bound_returns_it_unproven():
    full = plan("SpanHourglass-v0", 5)
    assert full.proven and full.candidates > 1
    lo, hi = 1, full.nodes  # smallest node limit that still finds a design: the search is deterministic
    while lo < hi:
        mid = (lo + hi) // 2
        if plan("SpanHourglass-v0", 5, node_limit=mid).found:
            hi = mid
        else:
            lo = mid + 1
    r = plan("SpanHourglass-v0", 5, node_limit=lo)
    assert (r.found, r.proven, r.stop_reason) == (True, False, "node_limit")
    assert r.n_blocks == r.lower_bound == full.n_blocks and r.optimal  # smaller bounds were exhausted
    assert r.candidates < full.candidates


# ---------------------------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "args,kwargs,match",
    [
        (("Nope-v0", 1), {}, "unknown env id 'Nope-v0'"),
        (("Span-v0", 14), {}, r"gap=14 does not fit Span-v0's grid; allowed: integers 1\.\.13"),
        (("Span-v0", 0), {}, "gap=0"),
        (("SpanHourglass-v0", 3.0), {}, "gap=3.0"),
        (("Span-v0", 3), dict(max_blocks=0), "max_blocks=0 must be an integer >= 1"),
        (("Span-v0", 3), dict(time_limit=0), "time_limit=0"),
        (("Span-v0", 3), dict(node_limit=0), "node_limit=0"),
        (("Span-v0", 3), dict(max_solutions=0), "max_solutions=0"),
        (("Span-v0", 3), dict(colour="red"), r"unknown keyword arguments \['colour'\]"),
    ],
)
def test_bad_input(args, kwargs, match):
    with pytest.raises(ValueError, match=match):
        plan(*args, **kwargs)


def test_env_kwargs_change_the_rules():
    assert plan("Span-v0", 3, invalid_action="raise").n_blocks == 5  # env-only keywords are accepted, ignored
    r = plan("Span-v0", 3, max_steps=4)  # the env's max_steps caps the blocks
    assert (r.found, r.proven, r.lower_bound) == (False, True, 5)


@pytest.mark.parametrize(
    "argv,match",
    [
        (["--env", "Nope-v0", "--gaps", "1"], "unknown env id 'Nope-v0'"),
        (["--env", "SpanHourglass-v0", "--gaps", "3", "29"], "gap 29 does not fit SpanHourglass-v0's grid of 30 columns"),
        (["--gaps", "3", "--max-blocks", "0"], "--max-blocks 0 must be >= 1"),
        (["--gaps", "3", "--time-limit", "-1"], "time_limit=-1.0"),
        (["--gaps", "3-x"], "'3-x' is not a gap or a range"),
    ],
)
def test_cli_bad_input_exits_2_with_one_message(argv, match, capsys):
    try:
        code = plan_main(argv)
    except SystemExit as exc:  # argparse's own errors (a malformed --gaps)
        code = exc.code
    captured = capsys.readouterr()
    assert code == 2 and captured.out == ""  # nothing was planned
    assert "sb3-span-plan: error:" in captured.err and match in captured.err and "Traceback" not in captured.err


def test_cli_writes_table_structures_and_pictures(tmp_path, capsys):
    out = tmp_path / "res"
    assert plan_main(["--env", "SpanHourglass-v0", "--gaps", "1-2", "12", "--node-limit", "5", "--out", str(out)]) == 0
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [d["gap"] for d in lines] == [1, 2, 12] and lines[2]["stop_reason"] == "node_limit"
    assert sorted(p.name for p in out.iterdir()) == [
        "gap01.json",
        "gap01.png",
        "gap02.json",
        "gap02.png",
        "plans.json",
        "table.md",
    ]
    assert all(p.stat().st_size < 60_000 for p in out.glob("*.png"))
    table = (out / "table.md").read_text()
    assert "sb3-span-plan --env SpanHourglass-v0 --gaps 1-2 12 --node-limit 5" in table
    assert "| 1 | 2 | yes | 2 |" in table and "| 12 | - | no (node_limit); >= " in table
    saved = json.loads((out / "plans.json").read_text())
    assert saved["env"] == "SpanHourglass-v0" and [p["found"] for p in saved["plans"]] == [True, True, False]
    assert Assembly.from_export(json.loads((out / "gap02.json").read_text())).structure.n_blocks == 2


def test_crop_keeps_the_ink():
    rgb = np.full((200, 300, 3), 255, np.uint8)
    rgb[5:15, 100:200] = 0  # a title
    rgb[150:180, 20:280] = 0  # a structure
    out = crop(rgb)
    assert out.shape[0] < 120 and (out < 200).any(axis=2).sum() == (rgb < 200).any(axis=2).sum()


# ---------------------------------------------------------------------------------------------- demonstrations
def small_sacd(env_id: str = "Span-Easy-v0"):
    from sb3_span import SACD

    return SACD(
        "MultiInputPolicy",
        gym.make(env_id),
        buffer_size=200,
        learning_starts=1000,
        batch_size=8,
        policy_kwargs=dict(net_arch=[8]),
        seed=0,
        verbose=0,
    )


def test_demonstrations_fill_the_replay_buffer_with_successful_transitions(plans):
    from sb3_span.common.demonstrations import add_plan_to_replay_buffer

    model = small_sacd()  # the replay buffer exists once the model is built
    n = add_plan_to_replay_buffer(model, "Span-Easy-v0", [1, 2], repeats=2)
    lengths = [plans["Span-v0", g].n_blocks for g in (1, 2)]
    assert n == 2 * sum(lengths) == model.replay_buffer.pos
    buf = model.replay_buffer
    ends = np.cumsum(lengths * 2) - 1
    assert np.flatnonzero(buf.dones[:n, 0]).tolist() == ends.tolist()
    assert (buf.rewards[ends, 0] > 4).all() and not buf.timeouts[:n].any()  # success reward 5 at each end
    actions = buf.actions[:n, 0, 0].astype(int)
    for i in range(n):  # every stored action is legal in its stored observation
        assert buf.observations["action_mask"][i, 0, actions[i]] == 1
        if i not in ends:  # and the episodes chain: s' of one step is s of the next
            assert (buf.next_observations["observation"][i] == buf.observations["observation"][i + 1]).all()
    first = plan("Span-Easy-v0", 1).actions
    assert actions[: len(first)].tolist() == first


def test_demonstrations_callback_in_training(tmp_path):
    from sb3_span.common.demonstrations import PlanDemonstrationsCallback

    model = small_sacd()
    callback = PlanDemonstrationsCallback(gaps=[1, 2])
    model.learn(5, callback=callback)
    assert callback.n_added == 6 and model.replay_buffer.pos == 6 + 5
    model.learn(3, callback=callback, reset_num_timesteps=False)  # a second learn() does not add them again
    assert callback.n_added == 6 and model.replay_buffer.pos == 6 + 8


def test_demonstrations_from_a_plans_file_and_bad_input(tmp_path):
    from sb3_span.common.demonstrations import PlanDemonstrationsCallback, add_plan_to_replay_buffer

    assert plan_main(["--env", "Span-Easy-v0", "--gaps", "1", "--out", str(tmp_path)]) == 0
    model = small_sacd()
    assert add_plan_to_replay_buffer(model, "Span-Easy-v0", [1], plans=tmp_path / "plans.json") == 3
    with pytest.raises(ValueError, match="holds plans for 'Span-Easy-v0', not 'Span-v0'"):
        add_plan_to_replay_buffer(model, "Span-v0", [1], plans=tmp_path / "plans.json")
    with pytest.raises(ValueError, match="shape"):  # another env's spaces
        add_plan_to_replay_buffer(model, "SpanHourglass-Easy-v0", [1])
    with pytest.raises(ValueError, match="gaps=\\[\\] must be a non-empty list"):
        add_plan_to_replay_buffer(model, "Span-Easy-v0", [])
    with pytest.raises(ValueError, match="repeats=0"):
        PlanDemonstrationsCallback(gaps=[1], repeats=0)
    with pytest.raises(ValueError, match="the plan ends in"):
        add_plan_to_replay_buffer(model, "Span-Easy-v0", [1], plans={1: plan("Span-Easy-v0", 1).actions[:2]})
    from stable_baselines3 import A2C

    with pytest.raises(ValueError, match="A2C has no replay buffer"):
        add_plan_to_replay_buffer(A2C("MultiInputPolicy", gym.make("Span-Easy-v0"), n_steps=2), "Span-Easy-v0", [1])
