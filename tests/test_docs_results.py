"""Figures in the docs' running text and the README come from the results files (docs/_ext/span_results.py)."""

from __future__ import annotations

import json
import statistics
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "docs" / "_ext"))
import span_results  # noqa: E402

EXP2 = json.loads((ROOT / "docs" / "experiments" / "exp2" / "results.json").read_text())


def test_the_readme_paragraph_is_what_the_reports_say():
    assert span_results.check_readme() is None


def test_a_stale_readme_is_caught(tmp_path):
    stale = tmp_path / "README.md"
    text = (ROOT / "README.md").read_text()
    stale.write_text(text.replace("greedy easy / hard 1.00 /", "greedy easy / hard 0.99 /"))
    assert "differs from the reports" in span_results.check_readme(stale)
    span_results.write_readme(stale)
    assert span_results.check_readme(stale) is None and stale.read_text() == text


@pytest.mark.parametrize("setup", ["sacd", "sacd_explore", "sacd_demos_1_10"])
def test_result_figures_are_the_reports_statistics(setup):
    rows = [r for r in EXP2 if r["setup"] == setup]
    hard = [r["per_category"]["hard"] for r in rows]
    assert span_results.result(f"exp2 {setup} hard min") == f"{min(hard):.2f}"
    assert span_results.result(f"exp2 {setup} hard median") == f"{statistics.median(hard):.2f}"
    assert span_results.result(f"exp2 {setup} hard") == " / ".join(
        f"{v:.2f}" for v in (min(hard), statistics.median(hard), max(hard))
    )
    assert span_results.result(f"exp2 {setup} seeds") == str(len(rows))
    bridged = [sum(v > 0 for v in r["per_gap"].values()) for r in rows]
    assert span_results.result(f"exp2 {setup} bridged min") == str(min(bridged))
    seed = rows[-1]["seed"]
    assert span_results.result(f"exp2 {setup} gap19 seed{seed}") == f"{rows[-1]['per_gap']['19']:.2f}"
    assert span_results.result(f"exp2 {setup} steps max") == f"{max(r['steps'] for r in rows):,}"


def test_a_seed_without_a_figure_is_left_out_of_the_statistics():
    # exp2_load8 sacd_explore: seed 2 bridges no hard gap (no blocks ratio there); seed 0 bridges gap 8 with the
    # loaded planner's 7 blocks (1.00), seed 1 gaps 8 and 9 with 9 and 10 blocks against 7 and 8: (9/7 + 10/8) / 2
    seed1 = (9 / 7 + 10 / 8) / 2
    assert span_results.result("exp2_load8 sacd_explore blocks_ratio_hard seed2") == "-"
    assert span_results.result("exp2_load8 sacd_explore blocks_ratio_hard") == f"1.00 / {(1 + seed1) / 2:.2f} / {seed1:.2f}"
    assert span_results.result("exp2_load8 sacd_explore blocks_ratio_extreme") == "-"


def test_json_values_follow_a_dotted_path():
    plans = json.loads((ROOT / "docs" / "planner_results" / "SpanHourglass-v0" / "plans.json").read_text())["plans"]
    file = "planner_results/SpanHourglass-v0/plans.json"
    assert span_results.json_value(f"{file} plans.18.n_blocks") == str(plans[18]["n_blocks"])
    assert span_results.json_value(f"{file} plans.len") == str(len(plans))
    assert span_results.json_value(f"{file} plans.5.margin .3f") == f"{plans[5]['margin']:.3f}"


@pytest.mark.parametrize(
    "text, match",
    [
        ("exp9 sacd hard", r"no report 'exp9'"),
        ("exp2 nope hard", r"report 'exp2' has no setup 'nope'; it has sacd, "),
        ("exp2 sacd roof", r"unknown field 'roof'; allowed: a category \(easy, intermediate, hard, extreme\)"),
        ("exp2 sacd gap44", r"gap 44 is not in the report"),
        ("exp2 sacd hard mode", r"unknown statistic 'mode'"),
        ("exp2 sacd hard seed77", r"has no seed 77"),
        ("exp2 sacd", r"expected REPORT SETUP FIELD \[STAT\]"),
    ],
)
def test_a_figure_the_reports_lack_is_an_error(text, match):
    with pytest.raises(span_results.ResultError, match=match):
        span_results.result(text)


@pytest.mark.parametrize(
    "text, match",
    [
        ("nofile.json a", r"nofile.json does not exist under docs/"),
        ("planner_results/SpanHourglass-v0/plans.json plans.99.n_blocks", r"has no 'plans.99.n_blocks' \(no '99'"),
    ],
)
def test_a_json_value_that_is_not_there_is_an_error(text, match):
    with pytest.raises(span_results.ResultError, match=match):
        span_results.json_value(text)


@pytest.mark.parametrize(
    "role, ok",
    [
        ("{result}`exp2 sacd_explore extreme min`", True),
        ("{result}`exp2 sacd_explore roof min`", False),
        ("{json}`planner_results/SpanHourglass-v0/plans.json plans.len`", True),
        ("{json}`planner_results/SpanHourglass-v0/plans.json nothing`", False),
    ],
)
def test_a_page_with_a_figure_the_files_lack_fails_the_warnings_as_errors_build(tmp_path, role, ok):
    import subprocess

    (tmp_path / "conf.py").write_text(
        f"import sys\nsys.path.insert(0, {str(ROOT / 'docs' / '_ext')!r})\nextensions = ['myst_parser', 'span_results']\n"
    )
    (tmp_path / "index.md").write_text(f"# Page\n\nThe minimum is {role}.\n")
    run = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "-q", "-b", "html", str(tmp_path), str(tmp_path / "_b")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert (run.returncode == 0) == ok, run.stderr
    if ok:
        shown = (
            span_results.result(role.split("`")[1])
            if role.startswith("{result}")
            else span_results.json_value(role.split("`")[1])
        )
        assert f"The minimum is {shown}." in (tmp_path / "_b" / "index.html").read_text()
    else:
        assert "not" in run.stderr or "unknown" in run.stderr


def test_the_planner_page_tables_are_the_committed_plans():
    import span_planner_tables

    plans = json.loads((ROOT / "docs" / "planner_results" / "SpanHourglass-v0" / "plans.json").read_text())["plans"]
    text = span_planner_tables.planner_page_fragment(ROOT / "docs", "SpanHourglass-v0")
    rows = [line for line in text.splitlines() if line.startswith("| ") and line[2].isdigit()]
    assert [int(r.split("|")[1]) for r in rows] == [p["gap"] for p in plans]
    gap19 = rows[18].split(" | ")
    assert gap19[1:4] == [str(plans[18]["n_blocks"]), "minimum; tie-break cut (time_limit)", str(plans[18]["lower_bound"])]
    assert f"In all: {sum(p['wall_s'] for p in plans):.0f} s wall" in text
    assert text.count("![SpanHourglass-v0 gap ") == sum(p["found"] for p in plans)
