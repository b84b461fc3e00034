"""The gap curriculum: the env draws only the training gaps; the callback widens them on success at the frontier."""

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.logger import configure

import sb3_span  # noqa: F401
from sb3_span import SACD
from sb3_span.common.curriculum import GapCurriculumCallback


def _gaps_drawn(env, n=200):
    return {env.reset()[1]["gap"] for _ in range(n)}


def test_training_gaps_restrict_the_draw_and_none_restores_it():
    env = gym.make("SpanHourglass-v0")
    env.reset(seed=0)
    env.unwrapped.set_training_gaps([2, 5])
    assert _gaps_drawn(env) == {2, 5}
    # an explicit gap is not affected by the curriculum
    assert env.reset(options={"gap": 11})[1]["gap"] == 11
    env.unwrapped.set_training_gaps(None)
    assert len(_gaps_drawn(env, 400)) > 15


@pytest.mark.parametrize("bad", [[], [0], [20], [1.5], "abc", [True]])
def test_bad_training_gaps_name_the_value(bad):
    env = gym.make("SpanHourglass-v0")
    with pytest.raises(ValueError, match=r"training gaps .* allowed: a non-empty list of integers in 1\.\.19"):
        env.unwrapped.set_training_gaps(bad)


def _callback(**kwargs):
    venv = make_vec_env("SpanHourglass-v0", n_envs=1, seed=0)
    model = SACD("MultiInputPolicy", venv, learning_starts=10**6, policy_kwargs=dict(net_arch=[8]), buffer_size=100)
    model.set_logger(configure(None, []))
    cb = GapCurriculumCallback(**kwargs)
    cb.init_callback(model)
    cb.on_training_start({}, {})
    return cb, venv


def _episodes(cb, gap, successes):
    for s in successes:
        cb.update_locals({"dones": np.array([True]), "infos": [{"gap": gap, "is_success": s}]})
        cb.on_step()


def test_frontier_moves_when_the_window_at_the_frontier_succeeds_enough():
    cb, venv = _callback(start=4, threshold=0.6, window=20)
    assert venv.env_method("get_wrapper_attr", "task")[0].training_gaps == (1, 2, 3, 4)
    _episodes(cb, 4, [False] * 9 + [True] * 11)  # 0.55 < 0.6
    assert cb.frontier == 4
    _episodes(cb, 3, [True] * 40)  # successes below the frontier do not move it
    assert cb.frontier == 4
    _episodes(cb, 4, [True])  # the oldest failure drops out: 12 / 20 = 0.6
    assert cb.frontier == 5
    assert venv.env_method("get_wrapper_attr", "task")[0].training_gaps == (1, 2, 3, 4, 5)
    _episodes(cb, 5, [True] * 19)
    assert cb.frontier == 5  # the window at gap 5 is not full yet
    _episodes(cb, 5, [True])
    assert cb.frontier == 6


def test_frontier_stops_at_the_end_of_the_gap_range():
    cb, venv = _callback(start=18, threshold=1.0, window=1)
    _episodes(cb, 18, [True])
    _episodes(cb, 19, [True])
    assert cb.frontier == 19
    assert venv.env_method("get_wrapper_attr", "task")[0].training_gaps == tuple(range(1, 20))


@pytest.mark.parametrize(
    "kwargs, match", [({"start": 0}, "start=0"), ({"threshold": 0}, "threshold=0"), ({"window": 0}, "window=0")]
)
def test_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        GapCurriculumCallback(**kwargs)


def test_start_outside_the_gap_range():
    with pytest.raises(ValueError, match=r"start=25 is outside the env's gap range 1\.\.19"):
        _callback(start=25)
