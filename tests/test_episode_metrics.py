"""One recorder of the paper's episode metrics (sb3_span.common.episode_metrics), in every way of training:
the Gymnasium callback and the three ``--marl`` modes log the same ``span/`` tags, collisions included."""

from pathlib import Path

import numpy as np
import pytest
from stable_baselines3.common.logger import Logger
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from sb3_span import SACD
from sb3_span.common.callbacks import STATE_ATTRIBUTE, SpanMetricsCallback
from sb3_span.common.episode_metrics import TERMINATION_TOTALS, EpisodeMetrics
from sb3_span.common.extractors import TriangleGridCNN
from sb3_span.envs import span_parallel_v0
from sb3_span.envs.constants import COLLISION, TERMINATIONS
from sb3_span.marl.independent import AgentSpaceEnv
from sb3_span.marl.training import TeamMetrics, train_distil, train_independent, train_shared

TEACHER = Path(__file__).resolve().parents[1] / "zoo" / "trained_agents" / "sacd" / "Span-v0_5" / "Span-v0.zip"
EXP1 = {"gap_range": (1, 5), "categories": {"easy": (1, 2), "hard": (3, 5)}}
TINY = {
    "buffer_size": 100,
    "learning_starts": 10_000,  # never trains: the runs below only play
    "policy_kwargs": {
        "net_arch": [8],
        "features_extractor_class": TriangleGridCNN,
        "features_extractor_kwargs": {"n_channels": 4, "features_dim": 8},
    },
}

#: Hand-made ends of five episodes (ema 0.5) and what the recorder must give after each, worked out by hand.
EPISODES = [
    ({"gap": 1, "category": "easy", "is_success": True, "termination": "success", "n_blocks": 3}, 4),
    ({"gap": 2, "category": "easy", "is_success": False, "termination": COLLISION, "n_blocks": 0}, 1),
    ({"gap": 1, "category": "easy", "is_success": False, "termination": "collapse", "n_blocks": 2, "episode": {"l": 3}}, None),
    ({"gap": 1, "category": "easy", "is_success": True, "termination": "success", "n_blocks": 4, "start_steps": 2}, 2),
    ({"gap": 3, "category": "hard", "is_success": False, "termination": "truncated", "n_blocks": 5}, None),
]


def test_known_answers_of_five_episodes_with_a_collision_and_a_restart():
    metrics, logger = EpisodeMetrics(ema=0.5), Logger(folder=None, output_formats=[])
    out = [metrics.add(info, logger, length=length) for info, length in EPISODES]
    zero = {f"span/{name}": 0 for name in TERMINATION_TOTALS.values()}
    assert out[0] == {
        "span/success_rate_gap_1": 0.5,
        "span/success_rate_easy": 0.5,
        **zero,
        "span/blocks_used": 3.0,
        "span/episode_length": 4.0,
    }
    assert out[1] == {
        "span/success_rate_gap_2": 0.0,
        "span/success_rate_easy": 0.25,  # 0.5 + 0.5 (0 - 0.5)
        **zero,
        "span/collisions": 1,
        "span/blocks_used": 1.5,
        "span/episode_length": 2.5,
    }
    assert out[2] == {
        "span/success_rate_gap_1": 0.25,
        "span/success_rate_easy": 0.125,
        **zero,
        "span/collisions": 1,
        "span/collapses": 1,
        "span/blocks_used": 5 / 3,
        "span/episode_length": 8 / 3,  # the Monitor's length (4 + 1 + 3) / 3
    }
    # a restarted episode counts only in the restart totals: no success from the bare grounds, no length
    assert out[3] == {"span/restarts": 1, "span/restart_successes": 1}
    assert out[4] == {
        "span/success_rate_gap_3": 0.0,
        "span/success_rate_hard": 0.0,
        **zero,
        "span/collisions": 1,
        "span/collapses": 1,
        "span/truncations": 1,
        "span/blocks_used": 2.5,  # (3 + 0 + 2 + 5) / 4
        "span/episode_length": 8 / 3,  # no length given: the mean of the three so far
    }
    assert logger.name_to_value["span/success_rate_gap_1"] == 0.25 and logger.name_to_value["span/collisions"] == 1
    assert logger.name_to_value["span/restarts"] == 1 and logger.name_to_value["span/success_rate_easy"] == 0.125
    assert metrics.counts["episodes"] == 4
    assert EpisodeMetrics().add(EPISODES[0][0])["span/success_rate_gap_1"] == pytest.approx(0.01)  # the paper's ema


def test_every_termination_but_success_has_a_total():
    assert sorted(TERMINATION_TOTALS) == sorted(set(TERMINATIONS) - {"success"})


def test_state_dict_continues_the_history_and_takes_up_a_checkpoint_from_before_collisions():
    metrics = EpisodeMetrics(ema=0.5)
    for info, length in EPISODES[:3]:
        metrics.add(info, length=length)
    resumed = EpisodeMetrics(ema=0.5)
    resumed.load_state_dict(metrics.state_dict())
    assert resumed.state_dict() == metrics.state_dict()
    assert resumed.add(EPISODES[0][0], length=4) == metrics.add(EPISODES[0][0], length=4)
    old = metrics.state_dict()
    old["counts"] = {k: v for k, v in old["counts"].items() if k not in ("collisions", "overloaded")}
    before = EpisodeMetrics(ema=0.5)
    before.load_state_dict(old)
    assert before.add(EPISODES[1][0])["span/collisions"] == 1


def test_the_gymnasium_callback_logs_the_recorders_tags():
    model = SACD("MultiInputPolicy", span_parallel_v0_as_gym(), **TINY)
    model.set_logger(Logger(folder=None, output_formats=[]))
    callback = SpanMetricsCallback(ema=0.5)
    callback.init_callback(model)
    callback.on_training_start({}, {})
    metrics = EpisodeMetrics(ema=0.5)
    for info, length in EPISODES:
        if length is not None:  # the Monitor's length
            info = {**info, "episode": {"l": length}}
        callback.update_locals({"dones": [True], "infos": [info]})
        callback.on_step()
        expected = metrics.add(info)
        assert {tag: model.logger.name_to_value[tag] for tag in expected} == expected
    assert getattr(model, STATE_ATTRIBUTE) == metrics.state_dict()
    assert callback.counts["collisions"] == 1 and callback.success_gap[1] == 0.25


def span_parallel_v0_as_gym():
    env = span_parallel_v0.parallel_env()
    return AgentSpaceEnv(env.observation_space("arm_0"), env.action_space("arm_0"))


class CollidingArms(span_parallel_v0.raw_env):
    """Both arms place the same block at the same place on every step, whatever they chose: a collision."""

    def step(self, actions):
        both = self.action_mask("arm_0")[:-1] & self.action_mask("arm_1")[:-1]
        return super().step(dict.fromkeys(self.agents, int(np.flatnonzero(both)[0])))


def test_a_collision_is_one_collision_to_the_team_metrics():
    env = CollidingArms()
    env.reset(seed=0, options={"gap": 3})
    *_, infos = env.step({"arm_0": 0, "arm_1": 0})
    assert infos["arm_0"]["termination"] == infos["arm_1"]["termination"] == COLLISION

    class Runner:
        num_timesteps, episodes = 1, 1

    metrics = TeamMetrics(None, verbose=0)
    metrics(Runner(), infos)
    assert metrics.metrics.counts["collisions"] == 1 and metrics.logger.name_to_value["span/collisions"] == 1
    assert metrics.logger.name_to_value["span/episode_length"] == 1.0
    assert metrics.episodes == [{"steps": 1, "gap": 3, "success": False, "termination": COLLISION, "blocks": 0}]


def scalars(folder: Path) -> dict[str, float]:
    """The last value of every scalar of the one TensorBoard event file under ``folder``."""
    (events,) = folder.rglob("events.out.tfevents.*")
    acc = EventAccumulator(str(events.parent)).Reload()
    return {tag: acc.Scalars(tag)[-1].value for tag in acc.Tags()["scalars"]}


def test_independent_runs_count_collisions_under_the_callbacks_tags(tmp_path):
    make_env = lambda: CollidingArms(gap_range=(1, 2), categories={"easy": (1, 2)})  # noqa: E731
    tb = tmp_path / "tb"
    runner = train_independent(SACD, TINY, make_env, 50, tmp_path / "run", {}, tensorboard_log=str(tb), verbose=0)
    assert runner.callback.metrics.counts["collisions"] == 50  # every joint step is a collision episode
    logged = scalars(tb / "IndependentSACD" / "team")
    assert logged["span/collisions"] == 50 and logged["span/episode_length"] == 1.0
    assert logged["span/success_rate_easy"] == 0.0 and logged["span/collapses"] == 0
    assert not [t for t in logged if t.startswith("span/termination_")]  # the old --marl tags are gone


def test_shared_runs_count_each_collision_once(tmp_path):
    make_env = lambda: CollidingArms(gap_range=(1, 2))  # noqa: E731
    model = train_shared(SACD, {**TINY, "n_envs": 2}, make_env, 20, tmp_path / "run", {}, verbose=0)
    counts = getattr(model, STATE_ATTRIBUTE)["counts"]
    # 2 copies of the game, 2 arms each: 4 sub-envs, 5 VecEnv steps of 4; each episode counted once, from arm_0
    assert counts["collisions"] == counts["episodes"] == 10


@pytest.mark.skipif(not TEACHER.exists(), reason="the shipped teacher is not in this checkout")
def test_distil_runs_count_collisions(tmp_path):
    make_env = lambda: CollidingArms(**EXP1)  # noqa: E731
    hp = {"steps_per_iteration": 20, "gradient_steps": 1, "batch_size": 8}
    runner = train_distil(SACD, hp, make_env, 20, tmp_path / "run", {}, teacher=TEACHER, device="cpu", verbose=0)
    assert runner.callback.metrics.counts["collisions"] == 20
    assert runner.callback.logger.name_to_value["span/collisions"] == 20
