"""The decentralised PettingZoo environment."""

import numpy as np
import pettingzoo
import pytest
from gymnasium.error import InvalidAction
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test, state_test

import sb3_span  # noqa: F401
from sb3_span.envs import span_parallel_v0


def placement_action(env, offset, block="hexagon", agent="arm_0"):
    task = env.task
    t = task.block_types.index(block)
    for a in np.flatnonzero(env.action_mask(agent)[:-1]):
        if task.placement(int(a)) == (t, offset):
            return int(a)
    raise AssertionError(f"no legal action places {block} at {offset}")


def hexagon_offset(cx, row):
    return int(round(cx - row / 2)), row  # noqa: RUF046


def test_pettingzoo_api_and_seed_tests():
    parallel_api_test(span_parallel_v0.parallel_env(), num_cycles=200)
    parallel_seed_test(span_parallel_v0.parallel_env)
    api_test(span_parallel_v0.env(), num_cycles=50)


def test_registered_with_pettingzoo_and_spaces_are_cached():
    env = pettingzoo.make("parallel", "sb3_span/span_parallel-v0")
    assert env.possible_agents == ["arm_0", "arm_1"]
    assert env.observation_space("arm_0") is env.observation_space("arm_0")
    assert env.action_space("arm_1") is env.action_space("arm_1")
    n = env.task.n_sub
    assert env.action_space("arm_0").n == n + 1  # the centralised encoding minus the arm axis, plus keep holding


def test_both_arms_place_at_once_and_share_the_reward():
    env = span_parallel_v0.parallel_env(invalid_action="raise")
    env.reset(seed=0, options={"gap": 2})
    # both arms put a hexagon on the inner end of each base at the same time
    _obs, rew, term, _trunc, info = env.step(
        {"arm_0": placement_action(env, hexagon_offset(6.5, 1)), "arm_1": placement_action(env, hexagon_offset(9.5, 1))}
    )
    assert rew["arm_0"] == rew["arm_1"] and not any(term.values())
    assert set(env.task.asm.held) == {0, 1}
    # arm 0 keeps holding; arm 1 releases its block and puts the keystone between the two
    _obs, rew, term, _trunc, info = env.step({"arm_0": env.keep_holding, "arm_1": placement_action(env, hexagon_offset(8, 2))})
    assert all(term.values()) and info["arm_0"]["is_success"] and info["arm_1"]["termination"] == "success"
    expected = -0.2 + 0.05 * 2 + 0.4 + 5.0 - 0.1  # placement, 2 contact sides, closer, success, arm 0 kept holding
    assert rew["arm_0"] == pytest.approx(expected) and rew["arm_1"] == pytest.approx(expected)
    assert env.agents == []


def test_overlapping_placements_are_a_collision():
    env = span_parallel_v0.parallel_env()
    env.reset(seed=0, options={"gap": 3})
    a = placement_action(env, hexagon_offset(4.5, 1))
    b = placement_action(env, hexagon_offset(5.5, 1))  # overlaps the first one
    _obs, rew, term, _trunc, info = env.step({"arm_0": a, "arm_1": b})
    assert all(term.values()) and rew["arm_0"] == -2.0 and info["arm_0"]["termination"] == "collision"
    env.reset(seed=0, options={"gap": 3})
    _obs, rew, term, _trunc, info = env.step({"arm_0": a, "arm_1": a})  # the very same placement
    assert info["arm_1"]["termination"] == "collision"


def test_joint_release_is_checked_once():
    env = span_parallel_v0.parallel_env(invalid_action="raise")
    env.reset(seed=0, options={"gap": 3})
    env.step({"arm_0": placement_action(env, hexagon_offset(4.5, 1)), "arm_1": env.keep_holding})
    env.step({"arm_0": env.keep_holding, "arm_1": placement_action(env, hexagon_offset(6, 2))})  # on a slant
    # both arms let go at once (both place elsewhere): the slanted block tips
    _obs, rew, _term, _trunc, info = env.step(
        {"arm_0": placement_action(env, hexagon_offset(1.5, 1)), "arm_1": placement_action(env, hexagon_offset(12.5, 1))}
    )
    assert info["arm_0"]["termination"] == "collapse" and rew["arm_1"] == -2.0


def test_bad_input():
    env = span_parallel_v0.parallel_env(invalid_action="raise")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="one entry per live agent"):
        env.step({"arm_0": env.keep_holding})
    with pytest.raises(InvalidAction, match="outside Discrete"):
        env.step({"arm_0": -1, "arm_1": env.keep_holding})
    masked = int(np.flatnonzero(env.action_mask("arm_0") == 0)[0])
    with pytest.raises(ValueError, match=r"agent 'arm_2' is not one of this env's agents \['arm_0', 'arm_1'\]"):
        env.action_mask("arm_2")
    with pytest.raises(InvalidAction, match="masked"):
        env.step({"arm_0": masked, "arm_1": env.keep_holding})
    with pytest.raises(ValueError, match="unknown keyword arguments"):
        span_parallel_v0.parallel_env(speed=3)
    with pytest.raises(ValueError, match="gap"):
        span_parallel_v0.parallel_env(gap_range=(1, 30))


def test_a_structure_built_jointly_equals_the_same_built_turn_by_turn():
    import gymnasium as gym

    from sb3_span.envs.polygons import check_structure

    par = span_parallel_v0.parallel_env(invalid_action="raise")
    par.reset(seed=0, options={"gap": 2})
    par.step({"arm_0": placement_action(par, hexagon_offset(6.5, 1)), "arm_1": placement_action(par, hexagon_offset(9.5, 1))})
    par.step({"arm_0": par.keep_holding, "arm_1": placement_action(par, hexagon_offset(8, 2))})
    joint = par.export_structure()

    cen = gym.make("Span-Easy-v0", invalid_action="raise")
    cen.reset(seed=0, options={"gap": 2})
    task = cen.unwrapped.task
    for cx, row in ((6.5, 1), (9.5, 1), (8, 2)):
        t = task.block_types.index("hexagon")
        action = next(
            int(a)
            for a in np.flatnonzero(cen.unwrapped.action_masks())
            if task.placement(int(a) % task.n_sub) == (t, hexagon_offset(cx, row))
        )
        *_, info = cen.step(action)
    assert info["is_success"]
    turn_by_turn = cen.unwrapped.export_structure()
    shapes = lambda d: sorted(tuple(map(tuple, b["vertices"])) for b in d["blocks"])  # noqa: E731
    assert shapes(joint) == shapes(turn_by_turn)
    assert check_structure(joint)["stable"] is check_structure(turn_by_turn)["stable"] is True


def test_truncated_step_keeps_the_real_mask():
    env = span_parallel_v0.parallel_env(max_steps=1)
    env.reset(seed=0, options={"gap": 7})
    obs, _rew, term, trunc, info = env.step(
        {"arm_0": placement_action(env, hexagon_offset(1.5, 1)), "arm_1": env.keep_holding}
    )
    assert trunc["arm_0"] and not term["arm_0"] and info["arm_0"]["termination"] == "truncated"
    legal = env.task.placement_mask()
    assert legal.any()
    for agent in ("arm_0", "arm_1"):
        np.testing.assert_array_equal(obs[agent]["action_mask"][:-1], legal.astype(obs[agent]["action_mask"].dtype))


def test_pettingzoo_vec_env_sub_env_indices_follow_sb3():
    """One sub-env per (copy, arm); SB3's index rules (None = all, an int = one, a list); masks per sub-env."""
    from sb3_span.marl import PettingZooVecEnv

    venv = PettingZooVecEnv(lambda: span_parallel_v0.parallel_env(gap_range=(1, 2)), n_copies=2)
    obs = venv.reset()
    assert venv.num_envs == 4 and venv.env_is_wrapped(object) == [False] * 4
    masks = venv.env_method("action_masks")
    assert len(masks) == 4 and all((m == o).all() for m, o in zip(masks, obs["action_mask"].astype(bool), strict=True))
    assert len(venv.env_method("action_masks", indices=1)) == 1 and len(venv.get_attr("render_mode", [0, 3])) == 2


def test_pettingzoo_vec_env_reports_a_finished_episodes_own_info():
    """SuperSuit's automatic reset merges the next episode's reset info over the last one; the adapter gives
    each arm the ended episode's info (its success, termination, gap), the next one's in reset_infos."""
    from sb3_span.marl import PettingZooVecEnv

    ref = span_parallel_v0.parallel_env(gap_range=(2, 2))
    ref.reset(seed=0)
    first = {"arm_0": placement_action(ref, hexagon_offset(6.5, 1)), "arm_1": placement_action(ref, hexagon_offset(9.5, 1))}
    ref.step(first)
    second = {"arm_0": ref.keep_holding, "arm_1": placement_action(ref, hexagon_offset(8, 2))}
    venv = PettingZooVecEnv(lambda: span_parallel_v0.parallel_env(gap_range=(2, 2)))
    venv.reset()
    _, _, dones, infos = venv.step(np.array([first["arm_0"], first["arm_1"]]))
    assert not dones.any() and [i["termination"] for i in infos] == [None, None]
    _, _, dones, infos = venv.step(np.array([second["arm_0"], second["arm_1"]]))
    assert (
        dones.all()
        and [(i["is_success"], i["termination"], i["gap"], i["n_blocks"]) for i in infos] == [(True, "success", 2, 3)] * 2
    )
    assert [i["agent"] for i in infos] == ["arm_0", "arm_1"] and all("terminal_observation" in i for i in infos)
    assert [(i["agent"], i["termination"], i["n_blocks"]) for i in venv.reset_infos] == [
        ("arm_0", None, 0),
        ("arm_1", None, 0),
    ]


def test_joint_placements_under_last_block_support_are_read_against_the_state_before_the_step():
    """Experiment 2's rules (the one support slot is the last placed block): the second arm's placement is the
    one its mask offered, not the same action read against the first arm's new block (it was, and legal pairs
    ended in an AssertionError or landed elsewhere)."""
    from sb3_span.envs.registration import EXPERIMENT_2

    env = span_parallel_v0.parallel_env(**EXPERIMENT_2)
    checked = 0
    for gap in (2, 6, 11):
        # at the bare grounds every two placements against the one support overlap: arm 0 places a first block
        obs, _ = env.reset(seed=0, options={"gap": gap})
        first = int(np.flatnonzero(obs["arm_0"]["action_mask"][:-1])[0])
        obs, *_ = env.step({"arm_0": first, "arm_1": env.keep_holding})
        task = env.task
        legal = np.flatnonzero(obs["arm_1"]["action_mask"][:-1] & obs["arm_0"]["action_mask"][:-1])
        pairs = [(a, b) for a in legal for b in legal if a != b and not task.overlap(int(a), int(b))][:6]
        assert pairs, gap
        for a, b in pairs:
            env.reset(seed=0, options={"gap": gap})
            env.step({"arm_0": first, "arm_1": env.keep_holding})
            expected = [env.task.placement(int(a)), env.task.placement(int(b))]  # (block type, offset) per arm
            n_before = len(env.task.assembly.structure.pieces)
            env.step({"arm_0": int(a), "arm_1": int(b)})
            pieces = env.task.assembly.structure.pieces[n_before:]
            assert [(env.task.shapes.index(p.shape), p.offset) for p in pieces] == expected, (gap, a, b)
            checked += 1
    assert checked == 18


@pytest.mark.parametrize("rules", ["exp1", "exp2"])
def test_pettingzoo_state_test_under_both_rule_sets(rules):
    """PettingZoo's ``state_test`` (the global ``state()`` against ``state_space``, AEC and parallel) for the
    default rules and experiment 2's (last-block support, hourglasses)."""
    from sb3_span.envs.registration import EXPERIMENT_2

    kwargs = {} if rules == "exp1" else EXPERIMENT_2
    state_test(span_parallel_v0.env(**kwargs), span_parallel_v0.parallel_env(**kwargs), num_cycles=100)


def test_both_faces_of_the_task_have_the_same_defaults():
    # constructed without kwargs, the PettingZoo env and the Gymnasium env are one task (SpanTask's defaults: one
    # category over the gap range); experiment 1's categories come with an id or explicit kwargs, and a smaller
    # grid no longer trips over categories nobody asked for
    from sb3_span.envs.span_env import SpanningEnv

    parallel, single = span_parallel_v0.parallel_env().task, SpanningEnv().task
    assert parallel.categories == single.categories == {"all": single.gap_range}
    assert {k: v for k, v in parallel.config().items() if k != "arms"} == {
        k: v for k, v in single.config().items() if k != "arms"
    }
    small = dict(n_cols=8, gap_range=(1, 4))
    assert span_parallel_v0.parallel_env(**small).task.categories == SpanningEnv(**small).task.categories == {"all": (1, 4)}
    easy_hard = {"easy": (1, 2), "hard": (3, 5)}
    assert span_parallel_v0.parallel_env(gap_range=(1, 5), categories=easy_hard).task.categories == easy_hard
