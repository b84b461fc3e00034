"""Material against the planner's minimum: category means, the table, the committed plans, enjoy --compare-optimal."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from sb3_span.envs.constants import CATEGORIES_EXP2
from sb3_span.zoo.experiments.material import (
    design_structure,
    excess_by_category,
    material_table,
    planner_designs,
    planner_results_folder,
    same_rules,
)

ROOT = Path(__file__).resolve().parents[1]
MINIMUM_EXP2 = [2, 2, 3, 4, 5, 5, 6, 7, 8, 8, 9, 10, 10, 11, 12, 12, 13, 14, 14]  # gaps 1-19, the planner's table


def test_committed_plans_are_the_planners_minimum():
    plans = planner_designs("SpanHourglass-v0")
    assert [plans[g]["n_blocks"] for g in range(1, 20)] == MINIMUM_EXP2
    assert all(plans[g]["proven"] for g in range(1, 17))
    assert plans[6]["margin"] == pytest.approx(0.0268, abs=1e-3)
    assert planner_designs("NoSuchEnv-v0") == {}


def test_excess_is_the_mean_ratio_over_bridged_gaps_only():
    minimum = {1: 2, 2: 2, 3: 3, 4: 4}
    designs = {
        1: {"blocks": 2, "success": True},
        2: {"blocks": 3, "success": True},
        3: {"blocks": 9, "success": False},
        4: {"blocks": 6, "success": True},
    }
    out = excess_by_category(designs, minimum, {"easy": (1, 2), "hard": (3, 4), "none": (5, 6)})
    assert out["easy"] == (pytest.approx((1 + 1.5) / 2), 2)
    assert out["hard"] == (pytest.approx(1.5), 1)  # the failed gap 3 does not count
    assert math.isnan(out["none"][0]) and out["none"][1] == 0


def test_material_table_reports_min_median_max_over_seeds_and_every_gap():
    def seed_designs(extra: int) -> dict[str, dict]:
        return {
            str(g): {
                "blocks": m + (extra if g == 5 else 0),
                "success": g != 19,
                "termination": "success" if g != 19 else "truncated",
                "margin": 0.1,
                "actions": [],
            }
            for g, m in zip(range(1, 20), MINIMUM_EXP2, strict=True)
        }

    results = [{"setup": "x", "seed": s, "designs": seed_designs(e)} for s, e in ((0, 0), (1, 1), (2, 3))]
    table = material_table(results, "SpanHourglass-v0", CATEGORIES_EXP2)
    # intermediate (gaps 5-7): gap 5 uses 5, 6 or 8 blocks against 5: means 1.00, 1.067, 1.20
    assert (
        "| x | 3 | 1.00 / 1.00 / 1.00 (4) | 1.00 / 1.07 / 1.20 (3) | 1.00 / 1.00 / 1.00 (3) | 1.00 / 1.00 / 1.00 (8) |"
    ) in table
    assert "| 5 | 5 | 0.428 | 5 (0.100) | 6 (0.100) | 8 (0.100) |" in table
    assert "| 19 | 14 |" in table and "x (truncated)" in table


def test_rewards_do_not_change_the_rules_the_plans_hold_for():
    assert same_rules({"rewards": {"success_per_block": -0.3}})
    assert not same_rules({"max_steps": 30})


def test_a_live_load_reads_the_loaded_planners_results_and_other_rules_none():
    results = ROOT / "docs" / "planner_results"
    assert planner_results_folder("SpanHourglass-v0", {"rewards": {"collapse": -2}}) == results / "SpanHourglass-v0"
    loaded = planner_designs("SpanHourglass-v0", {"live_load": {"force": 8}})
    assert planner_results_folder("SpanHourglass-v0", {"live_load": {"force": 8.0, "positions": "top"}}) == (
        results / "live_load" / "F8"
    )
    # docs/planner_results/live_load/F8/table.md: the minimum grows on gaps 2, 6, 7 and 10 under the load
    assert {g: p["n_blocks"] for g, p in loaded.items()} == {**dict(enumerate(MINIMUM_EXP2[:12], 1)), 2: 3, 6: 6, 7: 7, 10: 9}
    assert planner_designs("SpanHourglass-v0", {"live_load": {"force": 3}}) == {}  # no committed table at F=3
    assert planner_designs("Span-v0", {"live_load": {"force": 8}}) == {}  # the F=8 table is SpanHourglass-v0's
    assert planner_designs("SpanHourglass-v0", {"max_steps": 30}) == {}


def test_a_planned_design_replays_to_the_committed_structure():
    plans = planner_designs("SpanHourglass-v0")
    structure = design_structure("SpanHourglass-v0", {}, 6, plans[6]["actions"])
    committed = json.loads((ROOT / "docs" / "planner_results" / "SpanHourglass-v0" / "gap06.json").read_text())
    assert len([b for b in structure["blocks"] if b["support"] != "ground"]) == 5
    assert [b["vertices"] for b in structure["blocks"]] == [b["vertices"] for b in committed["blocks"]]


def test_enjoy_compare_optimal_uses_the_committed_plans(capsys, tmp_path):
    from sb3_span.zoo import enjoy

    index = json.loads((ROOT / "zoo" / "trained_agents" / "index.json").read_text())
    exp_id = int(index["exp2/sacd_material/seed0"]["path"].rsplit("_", 1)[1])
    rc = enjoy.main(
        [
            "-f",
            str(ROOT / "zoo" / "trained_agents"),
            "--env",
            "SpanHourglass-v0",
            "--exp-id",
            str(exp_id),
            "--gaps",
            "1",
            "6",
            "--no-render",
            "--compare-optimal",
            "--out",
            str(tmp_path),
        ]
    )
    out = capsys.readouterr().out
    assert rc == 0
    assert "gap | success | blocks | min blocks | margin | planner margin" in out
    assert "\n6 | yes | 5 | 5 | " in out and "| 0.027" in out  # gap 6: the minimum, and the planner's margin
