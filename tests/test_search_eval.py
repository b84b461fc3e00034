"""Policy-guided search in experiment reports (issue #27 items 4-5): the ``search`` entry, the evaluation of a
model and ``search.md``, against the exact planner's committed designs."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import gymnasium as gym
import pytest
import torch as th

import sb3_span  # noqa: F401  (registers the ids)
from sb3_span import SACD
from sb3_span.common.extractors import SupportCropCNN
from sb3_span.zoo.experiments.registry import EXPERIMENTS, Experiment, search_settings
from sb3_span.zoo.experiments.search_eval import evaluate_search, search_categories, search_table

th.set_num_threads(1)
PLANS = Path(__file__).resolve().parents[1] / "docs" / "planner_results" / "SpanHourglass-v0" / "plans.json"
CATEGORIES = {"easy": (1, 2), "hard": (3, 4)}


def small_experiment(**search) -> Experiment:
    """SpanHourglass-v0 (whose planner designs are committed) with a search of gaps 1-3."""
    return Experiment("SpanHourglass-v0", {}, CATEGORIES, search=search_settings({"gaps": [1, 3], **search}))


def test_the_wide_experiment_searches_the_gaps_it_never_trains_on():
    settings = EXPERIMENTS["wide"].search
    assert settings is not None and settings["gaps"] == (13, 30)
    assert settings["budget"] <= 32 and settings["time_limit"] <= 10  # issue #27 item 4: N <= 32, <= 10 s per design
    # what the report warns of (issue #27 item 6): its gaps 13-30 lie outside the recipe's training gaps
    from sb3_span.zoo.experiments.registry import setup_env_kwargs
    from sb3_span.zoo.training_scope import outside_training

    wide = EXPERIMENTS["wide"]
    warning = outside_training(wide.env_id, setup_env_kwargs(wide, "sacd_explore"), dict(wide.env_kwargs), list(wide.gaps))
    assert warning == f"outside the agent's training: gaps {list(range(13, 31))} (trained on gaps 1-12)"


@pytest.mark.parametrize(
    "entry, message",
    [
        ({"gaps": [1, 3], "budjet": 4}, r"unknown keys \['budjet'\]; allowed: gaps, budget"),
        ({"gaps": [5, 3]}, r"gaps=\[5, 3\]; allowed: first <= last"),
        ({"gaps": 3}, r"gaps=3; allowed: \[first, last\]"),
        ({"gaps": [1, 3], "method": "mcts"}, "method='mcts'; allowed: dfs, dfs_fewest, beam"),
        ({"gaps": [1, 3], "budget": 0}, "budget=0; allowed: an integer >= 1"),
        ({"gaps": [1, 3], "budget": 4, "width": 8}, "width=8 > budget=4; allowed: width <= budget"),
        ({"gaps": [1, 3], "time_limit": -1}, "time_limit=-1; allowed: seconds > 0"),
        ([1, 3], r"\[1, 3\]; allowed: a mapping"),
    ],
)
def test_a_bad_search_entry_is_named(entry, message):
    with pytest.raises(ValueError, match=message):
        search_settings(entry, "wide: search")


def test_an_exhaustive_search_in_the_report_finds_the_planners_designs():
    """A beam that covers every legal placement finds the planner's fewest blocks (2, 2, 3) on gaps 1-3 whatever
    the prior (an untrained policy); the category rates and the table's blocks / planner follow from them."""
    env = gym.make("SpanHourglass-v0")
    kwargs = dict(net_arch=[16], features_extractor_class=SupportCropCNN, features_extractor_kwargs=dict(features_dim=16))
    model = SACD("MultiInputPolicy", env, buffer_size=100, seed=0, policy_kwargs=kwargs)
    exp = small_experiment(budget=400, method="beam", width=400, time_limit=60)
    found = evaluate_search(exp, model)
    assert sorted(found) == [1, 2, 3]
    assert [found[g]["blocks"] for g in (1, 2, 3)] == [2, 2, 3] and all(found[g]["success"] for g in found)
    assert all(found[g]["lp_calls"] > 0 and len(found[g]["actions"]) == found[g]["blocks"] for g in found)
    assert search_categories(exp, found) == {"easy": 1.0, "hard": 1.0}  # gap 4 is not searched


def _row(seed: int, greedy: dict[int, float], searched: dict[int, tuple[bool, int]]) -> dict:
    exp = small_experiment()
    search = {
        g: {"success": ok, "blocks": b, "lp_calls": 10 * b, "seconds": 0.5 * b, "termination": "success" if ok else "budget"}
        for g, (ok, b) in searched.items()
    }
    per_gap = {**greedy, 4: 0.0}
    return {
        "setup": "s",
        "seed": seed,
        "per_gap": per_gap,
        "per_category": {c: sum(per_gap[g] for g in range(lo, hi + 1)) / (hi - lo + 1) for c, (lo, hi) in CATEGORIES.items()},
        "search": search,
        "search_per_category": search_categories(exp, search),
    }


def test_the_search_table_sets_seeds_beside_the_planner():
    """Two hand-made seeds on gaps 1-3: the planner's committed records (2, 2, 3 blocks, proven), how many seeds
    bridge each gap greedily and by search, the search's blocks over the planner's, and per category the min /
    median / max of the success rates over the seeds; read back from JSON (string keys) the same."""
    plans = {p["gap"]: p for p in json.loads(PLANS.read_text())["plans"]}
    rows = [
        _row(0, {1: 1.0, 2: 1.0, 3: 0.0}, {1: (True, 2), 2: (True, 3), 3: (True, 3)}),
        _row(1, {1: 1.0, 2: 0.0, 3: 0.0}, {1: (True, 2), 2: (True, 2), 3: (False, 5)}),
    ]
    exp = small_experiment()
    table = search_table(exp, rows)
    assert table == search_table(exp, json.loads(json.dumps(rows)))
    lines = {line.split(" | ")[0].lstrip("| "): line for line in table.splitlines() if line.startswith("| ")}
    wall = {g: f"{plans[g]['wall_s']:.0f}" for g in (1, 2, 3)}
    one = "| 2 | 2 | 2 / 2 / 2 | 1.00 / 1.00 / 1.00 | 20 / 20 / 20 | 1.0 / 1.0 / 1.0 |  |"
    assert lines["1"] == f"| 1 | easy | yes | yes | 2 | {wall[1]} {one}"
    two = "| 1 | 2 | 2 / 2 / 3 | 1.00 / 1.25 / 1.50 | 20 / 25 / 30 | 1.0 / 1.2 / 1.5 |  |"
    assert lines["2"] == f"| 2 | easy | yes | yes | 2 | {wall[2]} {two}"
    assert (
        lines["3"]
        == f"| 3 | hard | yes | yes | 3 | {wall[3]} | 0 | 1 | 3 | 1.00 | 30 / 40 / 50 | 1.5 / 2.0 / 2.5 | 1 budget |"
    )
    assert lines["greedy"] == "| greedy | 0.50 / 0.75 / 1.00 | 0.00 / 0.00 / 0.00 |"
    assert lines["search"] == "| search | 1.00 / 1.00 / 1.00 | 0.00 / 0.50 / 1.00 |"
    assert "budget 32 candidate placements per placement" in table


def test_the_search_table_says_why_each_failed_seed_stopped():
    """Three seeds fail gap 3, two of them with every placement tried (no_candidates), one out of time."""
    rows = [_row(k, {1: 1.0, 2: 1.0, 3: 0.0}, {1: (True, 2), 2: (True, 2), 3: (False, 4)}) for k in range(3)]
    rows[0]["search"][3]["termination"] = rows[1]["search"][3]["termination"] = "no_candidates"
    rows[2]["search"][3]["termination"] = "time_limit"
    line = next(x for x in search_table(small_experiment(), rows).splitlines() if x.startswith("| 3 |"))
    assert line.endswith("| 0 | - | - | 40 / 40 / 40 | 2.0 / 2.0 / 2.0 | 2 exhausted, 1 time |")


def test_no_search_no_table():
    exp = replace(small_experiment(), search=None)
    assert search_table(exp, [_row(0, {1: 1.0, 2: 1.0, 3: 1.0}, {1: (True, 2)})]) == ""
    assert evaluate_search(exp, None) == {}


def test_a_gap_the_planner_found_nothing_for_shows_its_proven_lower_bound():
    """SpanHourglass-Wide-v0's committed planner results: gap 24 found nothing in 600 s with every design below
    17 blocks refuted, so the table's planner cells read 'no', '>= 17' and the seconds."""
    plans = json.loads((PLANS.parents[1] / "SpanHourglass-Wide-v0" / "plans.json").read_text())["plans"]
    record = next(p for p in plans if p["gap"] == 24)
    assert not record["found"] and record["lower_bound"] == 17
    exp = Experiment("SpanHourglass-Wide-v0", {}, {"beyond": (24, 24)}, search=search_settings({"gaps": [24, 24]}))
    row = {
        "setup": "s",
        "seed": 0,
        "per_gap": {24: 0.0},
        "per_category": {"beyond": 0.0},
        "search": {24: {"success": True, "blocks": 23, "lp_calls": 1921, "seconds": 4.1}},
        "search_per_category": {"beyond": 1.0},
    }
    line = next(x for x in search_table(exp, [row]).splitlines() if x.startswith("| 24 "))
    assert line == f"| 24 | beyond | no |  | >= 17 | {record['wall_s']:.0f} | 0 | 1 | 23 | - | 1921 | 4.1 |  |"
