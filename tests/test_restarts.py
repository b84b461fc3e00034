"""Learning from the agent's own experience: start designs, restarts from an archive, self-imitation."""

import copy
import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.monitor import Monitor

import sb3_span
from sb3_span.common.callbacks import SpanMetricsCallback
from sb3_span.common.extractors import TriangleGridCNN
from sb3_span.common.restarts import EPISODE_ACTIONS_KEY, SelfRestartWrapper
from sb3_span.common.self_imitation import SelfImitationCallback
from sb3_span.envs.constants import COLLAPSE, OBS_KEY, SUCCESS
from sb3_span.zoo.run_folders import load_episodes

PLANS = Path(__file__).resolve().parents[1] / "docs" / "planner_results" / "SpanHourglass-v0" / "plans.json"


def plan(gap: int) -> list[int]:
    """The exact planner's design of ``gap`` (a known legal, successful sequence; tests only)."""
    return next(p["actions"] for p in json.loads(PLANS.read_text())["plans"] if p["gap"] == gap)


def test_a_start_design_is_the_state_its_actions_reach():
    actions = plan(5)
    played = gym.make("SpanHourglass-v0")
    played.reset(options={"gap": 5})
    for a in actions[:3]:
        obs_played, *_ = played.step(a)
    started = gym.make("SpanHourglass-v0")
    obs, info = started.reset(options={"gap": 5, "actions": actions[:3]})
    for key in obs:
        np.testing.assert_array_equal(obs[key], obs_played[key])
    assert info["start_steps"] == 3 and info["n_blocks"] == 3
    assert started.unwrapped.task.distance == played.unwrapped.task.distance
    for a in actions[3:]:
        _, _, terminated, _, info = started.step(a)
    assert terminated and info["termination"] == SUCCESS and info["start_steps"] == 3
    # a copy is the same episode, start included
    twin = copy.deepcopy(gym.make("SpanHourglass-v0").unwrapped)
    twin.reset(options={"gap": 5, "actions": actions[:2]})
    clone = copy.deepcopy(twin)
    assert clone._info(None)["start_steps"] == 2
    np.testing.assert_array_equal(clone._obs()[OBS_KEY], twin._obs()[OBS_KEY])
    # a plain reset starts from the bare grounds again
    _, info = started.reset(options={"gap": 5})
    assert info["start_steps"] == 0 and info["n_blocks"] == 0


@pytest.mark.parametrize(
    "options, match",
    [
        ({"gap": 5, "actions": [10**6]}, r"step 0: action 1000000 is outside the action space"),
        ({"gap": 3, "actions": "abc"}, r"step 0: action 'a' is outside"),
        ({"gap": 3, "actions": 7}, r"actions=7 must be a list of action numbers"),
        ({"actions": [25]}, r"'actions' needs the gap"),
        ({"gap": 3, "start": [25]}, r"unknown reset options \['start'\]; allowed: \['gap', 'actions'\]"),
        ([("gap", 3)], r"options=\[\('gap', 3\)\] must be a dict"),
    ],
)
def test_bad_start_designs_name_the_value(options, match):
    env = gym.make("SpanHourglass-v0")
    with pytest.raises(ValueError, match=match):
        env.reset(options=options)


def test_a_start_design_must_be_legal_and_leave_the_episode_running():
    env = gym.make("SpanHourglass-v0")
    first = plan(5)[0]
    with pytest.raises(ValueError, match=rf"action {first} \(step 1\) is illegal there"):
        env.reset(options={"gap": 5, "actions": [first, first]})
    with pytest.raises(ValueError, match=r"step 2 \(action 28\) ends the episode"):
        env.reset(options={"gap": 3, "actions": plan(3)})  # the whole design: it succeeds
    _, info = env.reset(options={"gap": 3, "actions": plan(3)[:2]})  # the env is usable afterwards
    assert info["start_steps"] == 2


def random_episodes(env, n_episodes: int, seed: int = 0):
    """Finished episodes' last infos, under a uniform random legal policy."""
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    ends = []
    while len(ends) < n_episodes:
        obs, _, terminated, truncated, info = env.step(int(rng.choice(np.flatnonzero(obs["action_mask"]))))
        if terminated or truncated:
            ends.append(info)
            obs, _ = env.reset()
    return ends


def test_restarts_start_from_the_agents_own_designs_and_report_the_whole_sequence():
    env = SelfRestartWrapper(gym.make("SpanHourglass-v0"), restart_prob=0.5)
    ends = random_episodes(env, 400)
    restarted = [info for info in ends if info["start_steps"] > 0]
    assert 0.3 < len(restarted) / len(ends) < 0.7 and env.n_restarts == len(restarted)
    # every archived cell is a state the agent reached: its actions replay legally from the bare grounds
    fresh = gym.make("SpanHourglass-v0")
    for gap, cells in env.archive.items():
        for (half_widths, n_blocks), cell in cells.items():
            obs, info = fresh.reset(options={"gap": gap, "actions": list(cell.actions)})
            assert info["n_blocks"] == n_blocks == len(cell.actions)
            assert round(2 * fresh.unwrapped.task.distance) == half_widths
            # not a doomed state: the next release stands, whatever is placed
            *_, after = fresh.step(int(np.flatnonzero(obs["action_mask"])[-1]))
            assert after["termination"] != COLLAPSE
    # the whole sequence of a restarted episode rebuilds its final structure from the bare grounds
    for info in restarted[:10]:
        actions = info[EPISODE_ACTIONS_KEY]
        assert len(actions) > info["start_steps"]
        fresh.reset(options={"gap": info["gap"], "actions": actions[:-1]})
        *_, last = fresh.step(actions[-1])
        assert last["final_structure"] == info["final_structure"]


def test_no_restart_when_the_caller_chooses_the_start_or_the_share_is_zero():
    env = SelfRestartWrapper(gym.make("SpanHourglass-v0"), restart_prob=1.0)
    random_episodes(env, 30)
    assert env.archive
    for _ in range(10):
        _, info = env.reset(options={"gap": 4})
        assert info["start_steps"] == 0 and info["gap"] == 4
    never = SelfRestartWrapper(gym.make("SpanHourglass-v0"), restart_prob=0.0)
    assert all(info["start_steps"] == 0 for info in random_episodes(never, 50))


def test_gaps_bridged_from_the_bare_grounds_are_not_revisited():
    env = SelfRestartWrapper(gym.make("SpanHourglass-v0", gap_range=(1, 4)), restart_prob=1.0)
    random_episodes(env, 60)
    env.success.update({1: 1.0, 2: 1.0, 3: 1.0})  # 4 is the only gap not bridged yet
    gaps = [env.reset()[1]["gap"] for _ in range(200)]
    assert np.mean(np.array(gaps) == 4) > 0.95


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"restart_prob": 1.5}, r"restart_prob=1.5 must be a number in \[0, 1\]"),
        ({"ema": 0}, r"ema=0 must be"),
        ({"restart_prob": True}, "restart_prob=True"),
    ],
)
def test_bad_restart_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SelfRestartWrapper(gym.make("SpanHourglass-v0"), **kwargs)
    with pytest.raises(ValueError, match="needs a sb3-span construction env"):
        SelfRestartWrapper(gym.make("CartPole-v1"))


def sacd_on_hourglass():
    model = sb3_span.SACD(
        "MultiInputPolicy",
        gym.make("SpanHourglass-v0"),
        buffer_size=500,
        learning_starts=10,
        policy_kwargs={
            "net_arch": [8],
            "features_extractor_class": TriangleGridCNN,
            "features_extractor_kwargs": {"n_channels": 4, "features_dim": 8},
        },
    )
    model.set_logger(Logger(folder=None, output_formats=[]))  # what learn() sets up
    return model


def feed(callback, infos):
    callback.update_locals({"dones": [True] * len(infos), "infos": infos})
    callback.on_step()


def test_self_imitation_adds_a_new_success_from_the_bare_grounds_once():
    model = sacd_on_hourglass()
    callback = SelfImitationCallback(repeats=3, below=0.5, ema=0.5)
    callback.init_callback(model)
    callback.on_training_start({}, {})
    design = plan(4)
    success = {"gap": 4, "is_success": True, "start_steps": 2, EPISODE_ACTIONS_KEY: design}
    feed(callback, [success])
    buffer = model.replay_buffer
    assert buffer.pos == 3 * len(design) and callback.n_designs == 1
    np.testing.assert_array_equal(buffer.actions[: len(design), 0, 0], design)  # from the bare grounds, start included
    assert buffer.dones[len(design) - 1, 0] == 1 and buffer.rewards[len(design) - 1, 0] > 4
    feed(callback, [success])  # its copies are still in the buffer
    assert buffer.pos == 3 * len(design)
    # from-the-grounds successes on gap 4 lift its rate to 0.75 >= below: gap 4 is learned, no more copies
    feed(callback, [{**success, "start_steps": 0, EPISODE_ACTIONS_KEY: design[:1] + design[1:]}] * 2)
    assert callback.success[4] == 0.75
    other = plan(6)
    feed(callback, [{"gap": 4, "is_success": True, "start_steps": 1, EPISODE_ACTIONS_KEY: other}])
    assert buffer.pos == 3 * len(design) and callback.n_designs == 1
    feed(callback, [{"gap": 6, "is_success": False, "start_steps": 0, EPISODE_ACTIONS_KEY: other}])  # failures: never
    assert callback.n_designs == 1


@pytest.mark.parametrize(
    "kwargs, match",
    [({"repeats": 0}, "repeats=0 must be an integer >= 1"), ({"below": 0}, r"below=0 must be a number in \(0, 1\]")],
)
def test_bad_self_imitation_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SelfImitationCallback(**kwargs)


def test_success_rates_count_only_episodes_from_the_bare_grounds(tmp_path):
    model = sacd_on_hourglass()
    callback = SpanMetricsCallback(ema=0.5)
    callback.init_callback(model)
    callback.on_training_start({}, {})
    feed(callback, [{"gap": 7, "category": "intermediate", "is_success": True, "start_steps": 3, "termination": SUCCESS}])
    assert callback.success_gap[7] == 0.0 and callback.counts["restarts"] == 1 and callback.counts["restart_successes"] == 1
    assert callback.counts["episodes"] == 0
    feed(callback, [{"gap": 7, "category": "intermediate", "is_success": True, "start_steps": 0, "termination": SUCCESS}])
    assert callback.success_gap[7] == 0.5 and callback.counts["episodes"] == 1
    # monitor files: restarted episodes count for the steps, not for the success curve
    env = SelfRestartWrapper(
        Monitor(gym.make("SpanHourglass-v0"), str(tmp_path / "run"), info_keywords=("is_success", "gap", "start_steps")),
        restart_prob=0.5,
    )  # rl-zoo's order
    ends = random_episodes(env, 100)
    env.close()
    rows = load_episodes(tmp_path)
    fresh = np.array([info["start_steps"] == 0 for info in ends])
    steps = np.cumsum([info["episode"]["l"] for info in ends])
    assert 20 < fresh.sum() < 80
    np.testing.assert_array_equal(rows[:, 0], steps[fresh])
    np.testing.assert_array_equal(rows[:, 1], [info["gap"] for info, f in zip(ends, fresh, strict=True) if f])
