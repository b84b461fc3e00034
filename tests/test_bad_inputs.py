"""Bad inputs give one clear error naming the value and what is allowed: env constructors, env misuse, copies."""

from __future__ import annotations

import copy
import pickle
import re

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ResetNeeded

import sb3_span  # noqa: F401
from sb3_span.envs import ENV_IDS, span_parallel_v0
from sb3_span.envs.registration import task_kwarg_names
from sb3_span.envs.task_args import INT_LIMITS, MAX_ACTIONS

# (kwarg, bad value, what the message must say): every kwarg of both faces, several classes of mistake each
BAD_KWARGS = [
    ("n_cols", 15.7, "n_cols=15.7 is not allowed; n_cols must be an integer in [3, 100]"),
    ("n_cols", "15", "n_cols='15' is not allowed"),
    ("n_cols", 0, "n_cols=0 is not allowed"),
    ("n_cols", 10**5, "n_cols=100000 is not allowed; n_cols must be an integer in [3, 100]"),
    ("n_cols", True, "n_cols=True is not allowed"),
    ("n_rows", 8.0, "n_rows=8.0 is not allowed; n_rows must be an integer in [2, 100]"),
    ("n_rows", 10**4, "n_rows=10000 is not allowed"),
    ("block_types", "hexagon", "block_types='hexagon' is not allowed; it must be a non-empty list of names"),
    ("block_types", [3], "3 is not a block type"),
    ("block_types", [], "block_types=[] is not allowed"),
    ("block_types", ["hexagon", "hexagon"], "names a type twice"),
    ("support", "nearest", "support='nearest' is not allowed; allowed: 'any', 'last'"),
    ("layout", "diagonal", "layout='diagonal' is not allowed; allowed: 'centred', 'long_left'"),
    ("start", "middle", "start='middle' is not allowed; allowed: 'left', 'right'"),
    ("gap_range", (1, 99), r"gap_range=(1, 99) does not fit a grid of"),
    ("gap_range", (2.5, 3), "gap_range=(2.5, 3) does not fit"),
    ("gap_range", 5, "gap_range=5 does not fit"),
    ("max_steps", 0, "max_steps=0 is not allowed; max_steps must be an integer in [1, 500]"),
    ("max_steps", 10**5, "max_steps=100000 is not allowed"),
    ("max_steps", 20.0, "max_steps=20.0 is not allowed"),
    ("mu", -0.2, "mu=-0.2 is not allowed; mu must be a number in [0, 1e+06]"),
    ("mu", 1e7, "mu=10000000.0 is not allowed; mu must be a number in [0, 1e+06] (beyond it HiGHS may give no verdict)"),
    ("mu", complex(0.5, 0), "mu=(0.5+0j) is not allowed"),
    ("robot_force", 1e10, "robot_force=10000000000.0 is not allowed; robot_force must be a number in [0, 1e+09]"),
    ("mu", "0.7", "mu='0.7' is not allowed"),
    ("kernel", 1.0, "kernel=1.0 is not allowed; kernel must be a number in [0, 1)"),
    ("robot_force", float("nan"), "robot_force=nan is not allowed"),
    ("robot_torque", -1, "robot_torque=-1 is not allowed"),
    ("rewards", {"bonus": 1.0}, "unknown reward weights ['bonus']; allowed:"),
    ("rewards", "material", "rewards must be a dict of weights, got 'material'"),
    ("rewards", {"success": "5"}, "reward weight success='5' must be a finite number"),
    ("rewards", {"closer_per_width": float("nan")}, "reward weight closer_per_width=nan must be a finite number"),
    ("rewards", {"success_per_block": True}, "reward weight success_per_block=True must be a finite number"),
    ("rewards", {"success": 1e300}, "reward weight success=1e+300 is not allowed; allowed: |weight| <= 1e+06"),
    ("categories", {"x": (50, 60)}, "category 'x': range (50, 60) must satisfy 1 <= lo <= hi <="),
    ("categories", {"x": (1.5, 2)}, "category 'x': range (1.5, 2) must be (lo, hi) integers"),
    ("categories", [(1, 2)], "categories must be a non-empty dict"),
    ("categories", {None: (1, 2)}, "category name None is not allowed; names are non-empty strings"),
    ("categories", {"": (1, 2)}, "category name '' is not allowed"),
    ("categories", {"a": (1, 3), "b": (3, 4)}, "categories 'a' (1, 3) and 'b' (3, 4) overlap; each gap may belong"),
    ("mask_unstable", "no", "mask_unstable='no' is not allowed; mask_unstable must be True or False"),
    ("mask_unstable", 1, "mask_unstable=1 is not allowed"),
    ("live_load", 5, "live_load=5 is not allowed; allowed: None or a dict(force=F, positions='top')"),
    ("live_load", {"force": -1}, "live_load force=-1 is not allowed; allowed: a number in (0, 10000]"),
    ("live_load", {"force": 1, "positions": "everywhere"}, "live_load positions='everywhere' is not allowed"),
    ("render_mode", "ansi", "render_mode='ansi' is not allowed"),
    ("invalid_action", "ignore", "invalid_action='ignore' is not allowed"),
    ("compute_margin", True, "compute_margin=True is not allowed"),
    ("colour", "red", "unknown keyword arguments ['colour']; allowed:"),
]


def test_the_table_covers_every_kwarg():
    named = {k for k, _, _ in BAD_KWARGS}
    assert set(task_kwarg_names()) | {"render_mode", "invalid_action", "compute_margin"} <= named


@pytest.mark.parametrize("env_id", list(ENV_IDS))
@pytest.mark.parametrize("kwarg,value,message", BAD_KWARGS, ids=[f"{k}={v!r}" for k, v, _ in BAD_KWARGS])
def test_gymnasium_ids_refuse_bad_kwargs(env_id, kwarg, value, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        gym.make(env_id, **{kwarg: value})


@pytest.mark.parametrize("kwarg,value,message", BAD_KWARGS, ids=[f"{k}={v!r}" for k, v, _ in BAD_KWARGS])
def test_pettingzoo_env_refuses_bad_kwargs(kwarg, value, message):
    if kwarg == "compute_margin":  # not a kwarg of the decentralised env
        message = "unknown keyword arguments ['compute_margin']"
    if kwarg == "render_mode" or kwarg == "invalid_action":
        message = message.split(" is not allowed")[0]
    with pytest.raises(ValueError, match=re.escape(message)):
        span_parallel_v0.parallel_env(**{kwarg: value})


def test_size_limits_are_the_documented_ones():
    assert INT_LIMITS == {"n_cols": (3, 100), "n_rows": (2, 100), "max_steps": (1, 500)}
    gym.make("Span-v0", n_cols=100, n_rows=100, gap_range=(1, 98))  # the upper bounds themselves build
    # any support: 2 + max_steps slots x 6 orientations x the widest support side (a 50-triangle base)
    with pytest.raises(ValueError, match=f"301,200 actions .* at most {MAX_ACTIONS:,} are allowed: lower max_steps"):
        gym.make("Span-v0", n_cols=100, gap_range=(1, 98), max_steps=500)
    assert gym.make("SpanHourglass-v0", max_steps=500).action_space.n == 192  # last-block support: one slot


@pytest.mark.parametrize("env_id", ["Span-v0", "SpanHourglass-v0"])
def test_step_after_the_end_or_before_reset_raises(env_id):
    env = gym.make(env_id).unwrapped
    with pytest.raises(ResetNeeded, match="before the first reset"):
        env.step(0)
    obs, _ = env.reset(seed=0)
    masked = int(np.flatnonzero(obs["action_mask"] == 0)[0])
    _, _reward, terminated, _, info = env.step(masked)  # penalised invalid action ends the episode
    assert terminated and info["termination"] == "invalid"
    for _ in range(2):  # each further step raises, it never pays -2 again
        with pytest.raises(ResetNeeded, match="after the episode ended"):
            env.step(masked)
    env.reset(seed=0)
    env.unwrapped.task.max_steps = 1  # a truncated episode ends too
    legal = int(np.flatnonzero(env.action_masks())[0])
    _, _, terminated, truncated, _ = env.step(legal)
    assert truncated or terminated
    with pytest.raises(ResetNeeded):
        env.step(legal)


def test_pettingzoo_step_before_reset_and_after_the_end():
    env = span_parallel_v0.parallel_env()
    with pytest.raises(ResetNeeded, match="before the first reset"):
        env.step({})
    obs, _ = env.reset(seed=0)
    masked = int(np.flatnonzero(obs["arm_0"]["action_mask"] == 0)[0])
    env.step({"arm_0": masked, "arm_1": masked})
    with pytest.raises(ResetNeeded, match="on a finished episode"):
        env.step({"arm_0": masked, "arm_1": masked})


def _play(env, n: int, seed: int = 0):
    obs, _ = env.reset(seed=seed, options={"gap": 8})
    rng = np.random.default_rng(seed)
    for _ in range(n):
        obs, _, terminated, truncated, _ = env.step(int(rng.choice(np.flatnonzero(obs["action_mask"]))))
        if terminated or truncated:
            break
    return env


@pytest.mark.parametrize("clone", [copy.deepcopy, lambda e: pickle.loads(pickle.dumps(e))], ids=["deepcopy", "pickle"])
@pytest.mark.parametrize("env_id", ["Span-v0", "SpanHourglass-v0"])
def test_copies_continue_exactly_like_the_original(env_id, clone):
    env = _play(gym.make(env_id), 2)
    twin = clone(env)
    assert twin.unwrapped.export_structure() == env.unwrapped.export_structure()
    assert (twin.unwrapped.action_masks() == env.unwrapped.action_masks()).all()
    legal = np.flatnonzero(env.unwrapped.action_masks())
    for e in (env, twin):  # the same next step gives the same outcome, and the RNGs go on in step
        out = e.step(int(legal[-1]))
        e.reward_seen = (out[1], out[4]["termination"], e.unwrapped.np_random.integers(10**6))
    assert twin.reward_seen == env.reward_seen
    # the copy keeps the seed it was reset with, and reading it does not re-seed the copy's generator
    seeded = _play(gym.make(env_id), 1, seed=7)
    copied = clone(seeded)
    assert copied.unwrapped.np_random_seed == seeded.unwrapped.np_random_seed == 7
    assert copied.unwrapped.np_random.integers(10**9) == seeded.unwrapped.np_random.integers(10**9)
    fresh = clone(gym.make(env_id))  # before any reset: copies too, and still needs a reset
    with pytest.raises(ResetNeeded):
        fresh.unwrapped.step(0)


def test_pettingzoo_env_pickles_mid_episode():
    env = span_parallel_v0.parallel_env()
    obs, _ = env.reset(seed=1, options={"gap": 1})
    env.step({"arm_0": int(np.flatnonzero(obs["arm_0"]["action_mask"])[0]), "arm_1": env.keep_holding})
    twin = pickle.loads(pickle.dumps(env))
    assert twin.agents == env.agents and twin.task.n_steps == env.task.n_steps == 1
    assert (twin.state() == env.state()).all()


def test_the_task_pickles_with_its_lp_so_subprocess_vec_envs_can_hand_it_out():
    """The task holds a HiGHS model, which does not pickle: it travels as its LP's arrays and is rebuilt,
    so ``SubprocVecEnv.get_attr("task")`` works (it killed the worker) and a copied task decides alike."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    env = _play(gym.make("SpanHourglass-v0"), 3, seed=2)
    task = env.unwrapped.task
    twin = pickle.loads(pickle.dumps(task))
    assert (twin.masks == task.masks).all() and twin.gap == task.gap
    for got, want in zip(twin.assembly.model.matrix(), task.assembly.model.matrix(), strict=True):
        assert np.array_equal(got, want)
    assert twin.assembly.check().stable == task.assembly.check().stable
    vec = make_vec_env("sb3_span:Span-v0", n_envs=2, vec_env_cls=SubprocVecEnv)  # workers import sb3_span
    try:
        vec.reset()
        tasks = vec.get_attr("task")
        assert [type(t).__name__ for t in tasks] == ["SpanTask", "SpanTask"] and all(t.gap >= 1 for t in tasks)
    finally:
        vec.close()
