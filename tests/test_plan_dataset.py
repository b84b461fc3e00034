"""The planner's designs as a Minari dataset: written by sb3-span-plan --minari, read back as the same transitions,
and into a replay buffer by PlanDemonstrationsCallback(dataset=...)."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import minari
import numpy as np
import pytest

import sb3_span  # noqa: F401
from sb3_span.common.demonstrations import PlanDemonstrationsCallback, plan_actions
from sb3_span.envs.plan_dataset import dataset_transitions, demonstration_transitions, write_plan_dataset
from sb3_span.envs.planner_cli import main as plan_main

ROOT = Path(__file__).resolve().parents[1]
PLANS = ROOT / "docs" / "planner_results" / "SpanHourglass-v0" / "plans.json"
DATASET = "sb3span/SpanHourglass-v0/plans-v0"


@pytest.fixture(autouse=True)
def minari_root(tmp_path, monkeypatch) -> Path:
    """Every dataset of these tests goes to a fresh folder, never into ~/.minari."""
    root = tmp_path / "minari"
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    return root


def committed_actions(gaps=range(1, 20)) -> dict[int, list[int]]:
    return plan_actions("SpanHourglass-v0", gaps, plans=PLANS)


def assert_same_transitions(got: list[dict], want: list[dict]) -> None:
    assert len(got) == len(want)
    for g, w in zip(got, want, strict=True):
        assert (g["action"], g["reward"], g["terminated"], g["truncated"], g["gap"]) == (
            w["action"],
            w["reward"],
            w["terminated"],
            w["truncated"],
            w["gap"],
        )
        for key in ("obs", "next_obs"):
            assert set(g[key]) == set(w[key])
            for k in w[key]:
                np.testing.assert_array_equal(g[key][k], w[key][k])
                assert np.asarray(g[key][k]).dtype == np.asarray(w[key][k]).dtype


def test_the_dataset_holds_exactly_todays_demonstrations():
    actions = committed_actions()
    dataset = write_plan_dataset(DATASET, "SpanHourglass-v0", actions)
    assert dataset.total_episodes == 19 and dataset.total_steps == sum(map(len, actions.values()))
    env_id, env_kwargs, transitions = dataset_transitions(DATASET)
    assert env_id == "SpanHourglass-v0" and env_kwargs["support"] == "last"
    assert_same_transitions(transitions, demonstration_transitions("SpanHourglass-v0", actions))
    # a standard Minari dataset: its spaces are the env's, and recover_environment gives the env back
    loaded = minari.load_dataset(DATASET)
    assert loaded.observation_space == gym.make("SpanHourglass-v0").observation_space
    assert loaded.recover_environment().spec.id == "SpanHourglass-v0"
    # one episode per gap, in order, each ends in success (the planner's designs)
    assert [int(e.terminations[-1]) for e in loaded.iterate_episodes()] == [1] * 19
    _, _, gap_3 = dataset_transitions(DATASET, gaps=[3])
    assert [t["gap"] for t in gap_3] == [3] * len(actions[3]) and [t["action"] for t in gap_3] == actions[3]


def test_the_callback_fills_the_buffer_from_the_dataset_as_from_the_plans():
    from test_planner import small_sacd  # the planner tests' small SACD, here on the dataset's env

    write_plan_dataset(DATASET, "SpanHourglass-v0", committed_actions([1, 2, 5]))

    def buffer_after(callback):
        model = small_sacd("SpanHourglass-v0")
        model.learn(1, callback=callback)
        return callback.n_added, model.replay_buffer

    n_data, from_data = buffer_after(PlanDemonstrationsCallback(dataset=DATASET, gaps=[1, 5], repeats=2))
    n_plan, from_plans = buffer_after(PlanDemonstrationsCallback(plans=str(PLANS), gaps=[1, 5], repeats=2))
    actions = committed_actions([1, 5])
    assert n_data == n_plan == 2 * (len(actions[1]) + len(actions[5]))
    for name in ("actions", "rewards", "dones", "timeouts"):
        np.testing.assert_array_equal(getattr(from_data, name)[:n_data], getattr(from_plans, name)[:n_plan])
    for k in from_data.observations:
        np.testing.assert_array_equal(from_data.observations[k][:n_data], from_plans.observations[k][:n_plan])
        np.testing.assert_array_equal(from_data.next_observations[k][:n_data], from_plans.next_observations[k][:n_plan])


def test_sb3_span_plan_writes_the_dataset_and_refuses_to_overwrite_it(capsys, minari_root):
    argv = ["--env", "SpanHourglass-v0", "--gaps", "1-3", "--minari", "sb3span/SpanHourglass-v0/small-v0"]
    assert plan_main(argv) == 0
    assert "Minari dataset sb3span/SpanHourglass-v0/small-v0: 3 episodes (gaps 1, 2, 3)" in capsys.readouterr().out
    _, _, transitions = dataset_transitions("sb3span/SpanHourglass-v0/small-v0")
    assert sorted({t["gap"] for t in transitions}) == [1, 2, 3]
    metadata = json.loads(next(minari_root.rglob("metadata.json")).read_text())
    assert metadata["code_permalink"].startswith("sb3-span-plan --env SpanHourglass-v0 --gaps 1-3 --minari")
    assert plan_main(argv) == 2  # the same id again: refused before any search
    assert "exists already" in capsys.readouterr().err


def test_a_live_load_is_kept_in_the_datasets_env_spec():
    write_plan_dataset("sb3span/loaded-v0", "SpanHourglass-v0", {1: [0, 124]}, {"live_load": {"force": 8}})
    _, env_kwargs, transitions = dataset_transitions("sb3span/loaded-v0")
    assert env_kwargs["live_load"] == {"force": 8} and transitions[-1]["terminated"]


@pytest.mark.parametrize(
    "dataset_id, match",
    [
        ("plans", r"dataset id 'plans' is not allowed; allowed: \(namespace/\)name-v<version>"),
        ("sb3span/plans-vX", r"dataset id 'sb3span/plans-vX' is not allowed"),
        ("sb3span/none-v0", r"no Minari dataset sb3span/none-v0 here; write one with sb3-span-plan --minari"),
    ],
)
def test_bad_dataset_ids_name_the_value(dataset_id, match):
    with pytest.raises(ValueError, match=match):
        dataset_transitions(dataset_id)


def test_a_gap_the_dataset_lacks_and_mixed_sources_are_refused():
    write_plan_dataset(DATASET, "SpanHourglass-v0", committed_actions([1, 2]))
    with pytest.raises(ValueError, match=r"holds no episode of gap 7; allowed: 1, 2"):
        dataset_transitions(DATASET, gaps=[1, 7])
    with pytest.raises(ValueError, match="holds its own designs and env: not with plans"):
        PlanDemonstrationsCallback(dataset=DATASET, plans=str(PLANS))
    with pytest.raises(ValueError, match="exists already"):
        write_plan_dataset(DATASET, "SpanHourglass-v0", committed_actions([1]))


def test_bad_minari_ids_on_the_command_line_exit_2_before_any_search(capsys):
    assert plan_main(["--env", "SpanHourglass-v0", "--gaps", "19", "--minari", "no version"]) == 2
    assert "dataset id 'no version' is not allowed" in capsys.readouterr().err
