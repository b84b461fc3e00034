"""Policy-guided search in an experiment's report (issue #27 items 4 and 5): every seed's agent searches a design
of each gap of the experiment's ``search`` entry (:func:`sb3_span.common.search.search_design`, the budget in
candidate placements, each checked by the LP, per placement), and ``search.md`` sets the results beside the exact
planner's committed designs and greedy play, per gap.

The ``search`` entry of an experiment in ``experiments.yml``::

    search: {gaps: [13, 30], budget: 32, method: dfs, width: 2, time_limit: 10}

``time_limit`` is seconds per design: a search that has found no design by then fails, so a success is one found
in time (``dfs_fewest`` keeps the fewest blocks it found by then).
"""

from __future__ import annotations

import statistics
from collections import Counter
from typing import Any

import gymnasium as gym
import numpy as np

from sb3_span.common.search import search_design
from sb3_span.envs.progress import progress
from sb3_span.zoo.experiments.material import planner_records
from sb3_span.zoo.experiments.registry import Experiment, exp_category


def search_gaps(exp: Experiment) -> range:
    """The gaps the experiment's search is asked (none without a ``search`` entry)."""
    if exp.search is None:
        return range(0)
    lo, hi = exp.search["gaps"]
    return range(lo, hi + 1)


def evaluate_search(exp: Experiment, model, desc: str = "search") -> dict[int, dict[str, Any]]:
    """gap -> the search's design of it (``success``, ``blocks``, ``lp_calls``, ``candidates``, ``seconds``,
    ``termination``, ``actions``) under the experiment's ``search`` settings."""
    settings = exp.search
    if settings is None:
        return {}
    env = gym.make(exp.env_id, **exp.env_kwargs)
    out = {}
    for gap in progress(search_gaps(exp), f"{desc}: search gaps", unit="gap"):
        result = search_design(
            model,
            env,
            gap,
            budget=settings["budget"],
            method=settings["method"],
            width=settings["width"],
            time_limit=float(settings["time_limit"]),
        )
        out[gap] = result.as_dict()
    env.close()
    return out


def search_categories(exp: Experiment, per_gap: dict[int, dict[str, Any]]) -> dict[str, float]:
    """category -> the search's success rate over the category's searched gaps (categories it asks no gap of are
    left out)."""
    out = {}
    for name, (lo, hi) in exp.categories.items():
        wins = [bool(per_gap[g]["success"]) for g in range(lo, hi + 1) if g in per_gap]
        if wins:
            out[name] = float(np.mean(wins))
    return out


def _min_med_max(values: list[float], spec: str) -> str:
    if not values:
        return "-"
    if len(values) == 1:
        return format(values[0], spec)
    return " / ".join(format(v, spec) for v in (min(values), statistics.median(values), max(values)))


def _planner_cells(record: dict[str, Any] | None) -> list[str]:
    if record is None:
        return ["not run", "", "", ""]
    if not record.get("found"):
        return [
            "no",
            "",
            f">= {record['lower_bound']}" if record.get("lower_bound") else "",  # the proven bound: none with fewer
            f"{record['wall_s']:.0f}",
        ]
    return ["yes", "yes" if record.get("proven") else "no", str(record["n_blocks"]), f"{record['wall_s']:.0f}"]


def search_table(exp: Experiment, results: list[dict[str, Any]]) -> str:
    """Markdown: per setup, per searched gap, the planner's committed record, greedy success and the search's
    success, blocks, blocks / planner, LP calls and seconds over the seeds; then per category, min / median / max
    over the seeds of greedy and search success ('' when no result has a search)."""
    settings = exp.search
    rows = [r for r in results if r.get("search")]
    if settings is None or not rows:
        return ""
    planner = planner_records(exp.env_id, exp.env_kwargs)
    lines = [
        f"Search: `{settings['method']}`, width {settings['width']}, budget {settings['budget']} candidate "
        f"placements per placement (each one LP solve), at most {settings['time_limit']:g} s per design; "
        "a design found later counts as a failure.",
        "",
    ]
    for setup in dict.fromkeys(r["setup"] for r in rows):
        runs = [r for r in rows if r["setup"] == setup]
        n = len(runs)
        head = [
            "gap",
            "category",
            "planner found",
            "proven",
            "blocks",
            "s",
            f"greedy (of {n})",
            f"search (of {n})",
            "blocks",
            "/ planner",
            "LP calls",
            "s",
            "failed: why",
        ]
        lines += [f"`{setup}`, seeds {', '.join(str(r['seed']) for r in runs)}:", ""]
        lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for gap in search_gaps(exp):
            found = [_at(r["search"], gap) for r in runs]
            wins = [f for f in found if f["success"]]
            record = planner.get(gap)
            best = record["n_blocks"] if record and record.get("found") else None
            cells = [
                str(gap),
                exp_category(exp, gap),
                *_planner_cells(record),
                str(sum(bool(_at(r["per_gap"], gap)) for r in runs)),
                str(len(wins)),
                _min_med_max([float(f["blocks"]) for f in wins], ".0f"),
                _min_med_max([f["blocks"] / best for f in wins], ".2f") if best else "-",
                _min_med_max([float(f["lp_calls"]) for f in found], ".0f"),
                _min_med_max([float(f["seconds"]) for f in found], ".1f"),
                _failures(f["termination"] for f in found if not f["success"]),
            ]
            lines.append("| " + " | ".join(cells) + " |")
        lines += ["", *_category_lines(exp, runs), ""]
    lines.append(
        "Planner: the exact planner's committed result (`sb3-span-plan`, its time limit per gap; *proven*: no "
        "design with fewer blocks exists; where it found none, *blocks* is its proven lower bound). Greedy / "
        "search: how many seeds bridge the gap; blocks, LP calls and seconds: min / median / max over the seeds "
        "(blocks over the seeds that bridge it). *Failed: why*: per seed that does not bridge it, where its search "
        "stopped: *exhausted* (nothing left to try within the width: depth first, every placement the width allows "
        "below every state ended in a collapse or a dead end; a beam, no partial design survived), *budget* (the "
        "candidate placements were spent), *time* (the time limit), *max steps* (the episode's length)."
    )
    return "\n".join(lines) + "\n"


#: how the table names a failed search's termination
_STOPPED = {"no_candidates": "exhausted", "budget": "budget", "time_limit": "time", "max_steps": "max steps"}


def _failures(terminations: Any) -> str:
    """'2 exhausted, 1 budget': how many failed seeds stopped for each reason ('' when none failed)."""
    counts = Counter(_STOPPED.get(t, "-" if t is None else str(t)) for t in terminations)
    return ", ".join(f"{n} {name}" for name, n in counts.items())


def _at(per_gap: dict, gap: int) -> Any:
    # results read back from results.json have string keys
    return per_gap[gap] if gap in per_gap else per_gap[str(gap)]


def _category_lines(exp: Experiment, runs: list[dict[str, Any]]) -> list[str]:
    cats = [c for c in exp.categories if c in runs[0].get("search_per_category", {})]
    head = ["", *(f"{c} ({exp.categories[c][0]}-{exp.categories[c][1]})" for c in cats)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines.append("| greedy | " + " | ".join(_min_med_max([r["per_category"][c] for r in runs], ".2f") for c in cats) + " |")
    lines.append(
        "| search | " + " | ".join(_min_med_max([r["search_per_category"][c] for r in runs], ".2f") for c in cats) + " |"
    )
    return [*lines, "", "Success rate over the category's gaps, min / median / max over the seeds."]
