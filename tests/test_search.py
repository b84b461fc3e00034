"""Policy-guided search (issue #27 item 4): known answers from the exact planner and from greedy play."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch as th

import sb3_span  # noqa: F401  (registers the ids)
from sb3_span import SACD
from sb3_span.common.evaluation import greedy_episode, replay_actions
from sb3_span.common.extractors import SupportCropCNN
from sb3_span.common.search import depth_first_search, policy_log_probs, policy_search, search_design

th.set_num_threads(1)
PLANS = Path(__file__).resolve().parents[1] / "docs" / "planner_results" / "SpanHourglass-v0" / "plans.json"


@pytest.fixture(scope="module")
def untrained():
    """An untrained SACD with the size-agnostic extractor: a fixed, arbitrary prior."""
    env = gym.make("SpanHourglass-v0")
    kwargs = dict(net_arch=[16], features_extractor_class=SupportCropCNN, features_extractor_kwargs=dict(features_dim=16))
    return SACD("MultiInputPolicy", env, buffer_size=100, seed=0, policy_kwargs=kwargs), env


def planner_minimum(gap: int) -> int:
    return next(p["n_blocks"] for p in json.loads(PLANS.read_text())["plans"] if p["gap"] == gap)


@pytest.mark.parametrize("gap", [1, 2, 3])
def test_an_exhaustive_beam_finds_the_planners_fewest_blocks(untrained, gap):
    """With a budget and beam that cover every legal placement, the beam search is a breadth-first search: it
    finds a design with the planner's minimum block count (2, 2, 3) whatever the prior, and the design replays
    to a success in a fresh env."""
    model, env = untrained
    result = policy_search(model, env, gap, budget=400, beam_width=400)
    assert result.success and result.termination == "success"
    assert result.blocks == len(result.actions) == planner_minimum(gap)
    info = replay_actions(gym.make("SpanHourglass-v0"), gap, result.actions)
    assert info["is_success"] and info["n_blocks"] == planner_minimum(gap)
    assert result.lp_calls > 0 and result.candidates == sum(p["candidates"] for p in result.placements)


def test_a_budget_of_one_is_greedy_play(untrained):
    """budget 1, beam 1: the search plays the policy's first choice at every placement, so its design is greedy
    play's; where greedy play collapses the search has no candidate left and stops just before."""
    model, env = untrained
    for gap in (2, 5):
        greedy = greedy_episode(model, env, gap, seed=0)
        result = policy_search(model, env, gap, budget=1, beam_width=1)
        if greedy["is_success"]:
            assert result.success and result.actions == greedy["actions"]
        else:
            assert not result.success and result.actions == greedy["actions"][: len(result.actions)]
            assert greedy["termination"] in ("collapse", "dead_end", "truncated")
            assert result.termination in ("no_candidates", "max_steps")


def test_depth_first_search_bridges_a_gap_the_shipped_agent_fails_greedily():
    """The shipped experiment-2 ``sacd`` seed 0 (no aids) bridges gaps 1-10 greedily and collapses on gap 11. Its
    policy as the prior, depth first (the likeliest placement first, the next one where everything below fails),
    bridges gap 11 within 32 candidates per placement; starved of candidates it stops and says why."""
    from sb3_span.zoo.trained_agents import shipped_model

    model = SACD.load(shipped_model("exp2/sacd/seed0"), device="cpu")
    env = gym.make("SpanHourglass-v0")
    assert greedy_episode(model, env, 10, seed=0)["is_success"]
    assert not greedy_episode(model, env, 11, seed=0)["is_success"]
    result = depth_first_search(model, env, 11, budget=32, branching=4)
    assert result.success and result.termination == "success"
    assert result.candidates <= 32 * env.unwrapped.task.max_steps
    info = replay_actions(gym.make("SpanHourglass-v0"), 11, result.actions)
    assert info["is_success"] and info["n_blocks"] == result.blocks
    starved = depth_first_search(model, env, 11, budget=1, branching=1)
    assert not starved.success and starved.termination in ("budget", "no_candidates")


@pytest.mark.parametrize("gap", [2, 3])
def test_an_exhaustive_depth_first_search_finds_a_design_of_every_small_gap(untrained, gap):
    """Branching that covers every legal placement and an ample budget: depth first finds a design (not
    necessarily the fewest blocks: it stops at its first); the beam's exhaustive form finds the fewest (above)."""
    model, env = untrained
    result = depth_first_search(model, env, gap, budget=400, branching=400)
    assert result.success and result.blocks >= planner_minimum(gap)


@pytest.mark.parametrize("gap", [2, 3, 4])
def test_depth_first_search_for_the_fewest_blocks_finds_the_planners_minimum(untrained, gap):
    """fewest=True goes on after the first design with only shorter ones (branch and bound on the block count):
    with branching over every legal placement and an ample budget it ends with the planner's minimum (2, 3, 4
    blocks) whatever the prior, never more than the first design's, and the design replays to a success."""
    model, env = untrained
    first = depth_first_search(model, env, gap, budget=400, branching=400)
    fewest = depth_first_search(model, env, gap, budget=400, branching=400, fewest=True)
    assert fewest.success and fewest.termination == "success"
    assert fewest.blocks == len(fewest.actions) == planner_minimum(gap) <= first.blocks
    info = replay_actions(gym.make("SpanHourglass-v0"), gap, fewest.actions)
    assert info["is_success"] and info["n_blocks"] == planner_minimum(gap)
    assert search_design(model, env, gap, 400, "dfs_fewest", 400).actions == fewest.actions


def test_policy_log_probs_are_masked_and_normalised(untrained):
    model, env = untrained
    obs, _ = env.reset(options={"gap": 4})
    log_probs = policy_log_probs(model, obs)
    mask = obs["action_mask"].astype(bool)
    assert np.isneginf(log_probs[~mask]).all()
    assert np.exp(log_probs[mask]).sum() == pytest.approx(1.0, abs=1e-5)
    assert int(np.argmax(log_probs)) == int(model.predict(obs, deterministic=True, action_masks=mask)[0])


@pytest.mark.parametrize(
    "kwargs,message",
    [
        (dict(budget=0), "budget=0 is not allowed"),
        (dict(budget=4, beam_width=8), "beam_width=8 exceeds budget=4"),
        (dict(time_limit=float("inf")), "time_limit=inf is not allowed"),
        (dict(budget=True), "budget=True is not allowed"),
    ],
)
def test_bad_search_arguments_are_named(untrained, kwargs, message):
    model, env = untrained
    with pytest.raises(ValueError, match=message):
        policy_search(model, env, 3, **kwargs)
    dfs_kwargs = {("branching" if k == "beam_width" else k): v for k, v in kwargs.items()}
    with pytest.raises(ValueError, match=message.replace("beam_width", "branching")):
        depth_first_search(model, env, 3, **dfs_kwargs)
    with pytest.raises(ValueError, match="fewest='yes' is not allowed; allowed: True or False"):
        depth_first_search(model, env, 3, fewest="yes")
    with pytest.raises(ValueError, match="search method 'mcts' is unknown; allowed: dfs, dfs_fewest, beam"):
        search_design(model, env, 3, 8, method="mcts")


def test_search_refuses_gaps_beyond_the_grid_and_the_simultaneous_game(untrained):
    model, env = untrained
    with pytest.raises(ValueError, match="does not fit the grid"):
        policy_search(model, env, 40)
    from sb3_span.envs.span_parallel import parallel_env

    for search in (policy_search, depth_first_search):
        with pytest.raises(ValueError, match="centralised game"):
            search(model, parallel_env(), 3)


def test_enjoy_search_writes_lp_calls_and_refuses_bad_flags(tmp_path):
    """``sb3-span-enjoy --search N`` on a shipped agent: one row per gap with the search's success, blocks, LP
    calls and seconds (gap 11, which this agent fails greedily, bridged depth first); flags that make no sense
    with it are refused in one line."""

    def enjoy(*args):
        env = {**os.environ, "OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg"}
        cmd = [sys.executable, "-m", "sb3_span.zoo.enjoy", "--setup", "exp2/sacd", "--seed", "0"]
        return subprocess.run([*cmd, *args], cwd=tmp_path, capture_output=True, text=True, timeout=600, env=env)

    out = enjoy("--gaps", "3", "11", "--search", "32", "--no-render", "--out", "dfs")
    assert out.returncode == 0, out.stderr[-3000:]
    rows = json.loads((tmp_path / "dfs" / "results.json").read_text())
    assert [r["gap"] for r in rows] == [3, 11] and all(r["success"] for r in rows), rows
    assert all(r["lp_calls"] > 0 and r["candidates"] > 0 and r["seconds"] >= 0 for r in rows)
    out = enjoy(
        "--gaps", "3", "--search", "8", "--search-method", "beam", "--search-width", "2", "--no-render", "--out", "beam"
    )
    assert out.returncode == 0, out.stderr[-3000:]
    assert json.loads((tmp_path / "beam" / "results.json").read_text())[0]["success"]
    for args, message in (
        (["--search", "0"], "--search 0"),
        (["--search", "4", "--search-width", "5"], "--search-width 5"),
        (["--search-width", "2"], "--search-width needs --search"),
        (["--search", "4", "--search-method", "mcts"], "invalid choice: 'mcts'"),
        (["--search", "8", "--stochastic"], "cannot be combined with --stochastic"),
    ):
        out = enjoy("--gaps", "2", "--no-render", *args)
        assert out.returncode == 2 and message in out.stderr and "Traceback" not in out.stderr, (args, out.stderr[-2000:])
