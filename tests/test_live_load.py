"""The live-load requirement: load cases on the finished span, the "overloaded" ending, and both env faces."""

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import sb3_span  # noqa: F401
from sb3_span.envs import span_parallel_v0
from sb3_span.envs.constants import OVERLOADED, SUCCESS
from sb3_span.envs.live_load import top_positions
from sb3_span.envs.polygons import check_structure
from sb3_span.envs.registration import EXPERIMENT_2
from sb3_span.envs.task import Rewards

PLANS = Path(__file__).resolve().parents[1] / "docs" / "planner_results" / "SpanHourglass-v0" / "plans.json"


def plan(gap: int) -> list[int]:
    return next(p["actions"] for p in json.loads(PLANS.read_text())["plans"] if p["gap"] == gap)


def play(env, gap: int, actions: list[int]):
    """Play a design; :return: the last step's (reward, terminated, info) and the masks seen along the way."""
    obs, _ = env.reset(options={"gap": gap})
    masks = [obs["action_mask"]]
    for a in actions:
        obs, reward, terminated, _, info = env.step(a)
        masks.append(obs["action_mask"])
    return reward, terminated, info, masks


def loaded(structure: dict, order: int, point, force: float) -> dict:
    """The exported structure with one vertical load on the block of placement ``order``."""
    index = next(i for i, b in enumerate(structure["blocks"]) if b.get("order") == order)
    return {**structure, "loads": [{"block": index, "point": list(point), "force": [0.0, -force]}]}


def test_a_span_that_stands_empty_but_not_under_a_person_ends_overloaded():
    # the planner's 5-block design of gap 6 carries itself, not a load of one triangle's weight on every top point
    reward, terminated, info, masks = play(gym.make("SpanHourglass-v0", live_load={"force": 1.0}), 6, plan(6))
    base_reward, _, base_info, base_masks = play(gym.make("SpanHourglass-v0"), 6, plan(6))
    assert base_info["termination"] == SUCCESS
    assert terminated and info["termination"] == OVERLOADED and not info["is_success"]
    rw = Rewards()
    assert reward == pytest.approx(base_reward - rw.success + rw.overloaded)
    for m, b in zip(masks[:-1], base_masks[:-1], strict=True):  # building is unchanged
        np.testing.assert_array_equal(m, b)
    # the named case is a real collapse: the exported structure under that load falls (the JSON checker agrees)
    case = info["overloaded_at"]
    assert check_structure(loaded(info["final_structure"], case["order"], case["point"], 1.0))["stable"] is False
    assert check_structure(info["final_structure"])["stable"] is True


@pytest.mark.parametrize(
    "force, falling", [(4, [2, 6, 13, 15, 16, 19]), (8, [2, 6, 7, 9, 10, 11, 12, 13, 14, 15, 16, 18, 19])]
)
def test_a_person_rules_out_part_of_the_unloaded_minimum_designs(force, falling):
    # exp2_load8 (experiments.yml) takes F=8: it rules out more than a third of the planner's 19 unloaded minima
    env = gym.make("SpanHourglass-v0", live_load={"force": force})
    ended = {g: play(env, g, plan(g))[2]["termination"] for g in range(1, 20)}
    assert sorted(g for g, t in ended.items() if t == OVERLOADED) == falling
    assert all(t == SUCCESS for g, t in ended.items() if g not in falling)


def test_the_loaded_planners_designs_carry_the_load():
    plans = json.loads((PLANS.parents[1] / "live_load" / "F8" / "plans.json").read_text())["plans"]
    env = gym.make("SpanHourglass-v0", live_load={"force": 8})
    assert [p["gap"] for p in plans] == list(range(1, 13))
    for p in plans:
        assert play(env, p["gap"], p["actions"])[2]["termination"] == SUCCESS, p["gap"]


def test_a_span_that_carries_every_load_case_succeeds():
    env = gym.make("SpanHourglass-v0", live_load={"force": 0.5})
    _, _, info, _ = play(env, 5, plan(5))
    assert info["termination"] == SUCCESS and "overloaded_at" not in info
    cases = top_positions(env.unwrapped.task.assembly)
    assert cases
    for piece, point in cases:  # each case, checked on its own by the JSON checker, stands
        assert check_structure(loaded(info["final_structure"], piece - 2, point, 0.5))["stable"] is True


def test_load_cases_are_the_exposed_top_points_between_the_bases():
    env = gym.make("SpanHourglass-v0")
    play(env, 3, plan(3))
    asm = env.unwrapped.task.assembly
    cases = top_positions(asm)
    left, right = asm.structure.pieces[0].vertices_real, asm.structure.pieces[1].vertices_real
    covered = [(np.array(c.p0), np.array(c.p1)) for c in asm.structure.contacts]
    for piece, (x, y) in cases:
        assert piece in asm.blocks
        assert left[:, 0].max() - 1e-9 <= x <= right[:, 0].max() + 1e-9
        v = asm.structure.pieces[piece].boundary_real()
        on_top = [(a, b) for a, b in zip(v, np.roll(v, -1, axis=0), strict=True) if abs(a[1] - b[1]) < 1e-9 and b[0] < a[0]]
        assert any(abs(y - a[1]) < 1e-9 and b[0] - 1e-9 <= x <= a[0] + 1e-9 for a, b in on_top), (piece, x, y)
        # no piece rests on the point (a point strictly inside a contact side is not exposed)
        for p0, p1 in covered:
            if abs(p0[1] - p1[1]) < 1e-9 and abs(p0[1] - y) < 1e-9:
                assert not min(p0[0], p1[0]) + 1e-9 < x < max(p0[0], p1[0]) - 1e-9
    assert len({(round(x, 6), round(y, 6)) for _, (x, y) in cases}) >= 3


def test_the_decentralised_env_takes_the_requirement_too():
    env = span_parallel_v0.parallel_env(**EXPERIMENT_2, live_load={"force": 1.0})
    env.reset(options={"gap": 6})
    task = env.task
    n_sub = task.n_sub
    for action in plan(6):
        arm, sub = divmod(action, n_sub)
        _, _, _, _, infos = env.step({f"arm_{arm}": sub, f"arm_{1 - arm}": n_sub})  # the other arm keeps holding
    assert task.over and infos["arm_0"]["termination"] == OVERLOADED and "overloaded_at" in infos["arm_1"]


@pytest.mark.parametrize(
    "value, match",
    [
        (5, r"live_load=5 is not allowed; allowed: None or a dict\(force=F, positions='top'\)"),
        ({"force": 1, "weight": 2}, r"live_load=\{'force': 1, 'weight': 2\} is not allowed"),
        ({"force": -1}, r"live_load force=-1 is not allowed; allowed: a number in \(0, 10000\]"),
        ({"force": float("inf")}, r"live_load force=inf is not allowed"),
        ({"force": True}, r"live_load force=True is not allowed"),
        ({"force": 1, "positions": "bottom"}, r"live_load positions='bottom' is not allowed; allowed: top"),
    ],
)
def test_bad_live_loads_name_the_value(value, match):
    with pytest.raises(ValueError, match=match):
        gym.make("SpanHourglass-v0", live_load=value)


def test_the_planner_finds_the_fewest_blocks_that_carry_the_load():
    from sb3_span.envs.planner import plan as exact_plan

    empty = exact_plan("SpanHourglass-v0", 6, time_limit=60)
    carrying = exact_plan("SpanHourglass-v0", 6, time_limit=60, live_load={"force": 1.0})
    assert empty.found and carrying.found and carrying.optimal
    assert (empty.n_blocks, carrying.n_blocks) == (5, 6)  # the 5-block minimum falls under the load (above)
    _, _, info, _ = play(gym.make("SpanHourglass-v0", live_load={"force": 1.0}), 6, carrying.actions)
    assert info["termination"] == SUCCESS


def test_the_plan_command_takes_a_live_load(capsys):
    from sb3_span.envs.planner_cli import main

    assert main(["--env", "SpanHourglass-v0", "--gaps", "6", "--live-load", "1"]) == 0
    assert json.loads(capsys.readouterr().out)["n_blocks"] == 6
    assert main(["--env", "SpanHourglass-v0", "--gaps", "6", "--live-load", "0"]) == 2
    assert "live_load force=0.0 is not allowed" in capsys.readouterr().err
