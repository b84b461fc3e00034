"""The report of an experiment: every (setup, seed) with a model evaluated, its curves and greedy structures
drawn, and ``results.md`` (per setup and seed: training steps, wall time, greedy success per category, the
Figure-14 forced-first-action success), ``results.json``, ``summary.md`` (per setup, over its seeds),
``material.md`` and, for an experiment with a ``search`` entry, ``search.md`` written; ``--fabricate`` builds
the designs in the pybullet cell."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import matplotlib.pyplot as plt
import numpy as np

from sb3_span.common.evaluation import replay_actions
from sb3_span.zoo.algos import algorithm_classes
from sb3_span.zoo.experiments.agents import shipped_history
from sb3_span.zoo.experiments.curves import draw_curves
from sb3_span.zoo.experiments.decentralised import decentralised_extras
from sb3_span.zoo.experiments.evaluation import evaluate, evaluate_marl
from sb3_span.zoo.experiments.material import (
    draw_designs_vs_planner,
    fabricate_designs,
    fabrication_table,
    material_table,
    planner_designs,
)
from sb3_span.zoo.experiments.registry import EXPERIMENTS, Experiment, exp_category, planner_input, setup_env_kwargs
from sb3_span.zoo.experiments.runs import History, logged_history
from sb3_span.zoo.experiments.search_eval import evaluate_search, search_categories, search_table
from sb3_span.zoo.training_scope import outside_training


def collect_histories(
    exp: Experiment, setups: list[str], seeds: list[int], log_folder: Path, agents: Path | None = None, exp_name: str = ""
) -> list[History]:
    """The histories of every (setup, seed) that has a model: from the log folder, or from shipped agents."""

    histories = []
    for name in setups:
        for seed in seeds:
            history = (
                shipped_history(agents, exp_name, name, seed)
                if agents is not None
                else logged_history(exp, name, seed, log_folder)
            )
            if history is None:
                print(f"{name} seed {seed}: no model in {agents or log_folder}, left out", file=sys.stderr)
                continue
            histories.append(history)
    return histories


def report(
    exp_name: str,
    setups: list[str],
    seeds: list[int],
    log_folder: Path,
    out: Path,
    episodes_per_gap: int,
    first_actions: bool,
    agents: Path | None = None,
    fabricate: tuple[str, ...] = (),
) -> str:
    """Evaluate every (setup, seed) with a model, draw the curves and structures, write results.md/json,
    summary.md and material.md; ``agents``: read the shipped agents of a trained-agents folder instead of
    ``log_folder``; ``fabricate``: setups whose first seed's bridged designs are built in the pybullet cell
    (``fabrication_<setup>/`` and ``fabrication_<setup>.md``)."""

    exp = EXPERIMENTS[exp_name]
    histories = collect_histories(exp, setups, seeds, log_folder, agents, exp_name)
    if not histories:  # an empty report would pass for one: refuse it before anything is written
        raise ValueError(
            f"nothing to report: no model of {', '.join(setups)} (seeds "
            f"{' '.join(map(str, seeds))}) in {agents or log_folder}; train them first, or give "
            "--agents with a trained-agents folder"
        )
    out.mkdir(parents=True, exist_ok=True)
    classes = algorithm_classes()
    results: list[dict[str, Any]] = []
    for h in histories:
        setup = exp.setups[h.setup]
        t0 = time.time()
        if setup.get("marl"):
            row = evaluate_marl(exp, h.model, episodes_per_gap, first_actions)
        else:
            warning = outside_training(exp.env_id, setup_env_kwargs(exp, h.setup), dict(exp.env_kwargs), list(exp.gaps))
            if warning:
                print(f"{h.setup} seed {h.seed}: warning: {warning}", file=sys.stderr)
            model = classes[setup["algo"]].load(h.model, device="cpu")
            row = evaluate(exp, model, episodes_per_gap, first_actions, f"{h.setup} seed {h.seed}")
            if exp.search is not None:
                row["search"] = evaluate_search(exp, model, f"{h.setup} seed {h.seed}")
                row["search_per_category"] = search_categories(exp, row["search"])
        row.update(
            setup=h.setup,
            seed=h.seed,
            steps=h.steps,
            finished=h.finished,
            wall_s=h.wall_s,
            model=str(h.model),
            eval_s=time.time() - t0,
            commands=h.commands,
        )
        results.append(row)
        print(f"{h.setup} seed {h.seed}: {h.steps} steps, greedy {row['per_category']}", flush=True)
        if h.seed == seeds[0] and row["designs"]:
            _draw_structures(
                exp, row["designs"], out / f"structures_{h.setup}.png", f"{h.setup}, seed {h.seed}, {h.steps} steps"
            )
            if row.get("search"):
                _draw_structures(
                    exp,
                    row["search"],
                    out / f"search_designs_{h.setup}.png",
                    f"{h.setup}, seed {h.seed}: the designs of policy-guided search",
                )
            if planner_designs(exp.env_id, exp.env_kwargs):
                draw_designs_vs_planner(
                    exp.env_id,
                    exp.env_kwargs,
                    row["designs"],
                    out / f"designs_vs_planner_{h.setup}.png",
                    f"{h.setup}, seed {h.seed}: greedy designs (left) and the exact planner's (right)",
                )
    if results:
        draw_curves(exp, histories, out / "success_rate.png")
    decentralised_extras(exp, results, out)
    (out / "results.json").write_text(json.dumps(results, indent=1, default=str))
    table = results_table(exp, results, episodes_per_gap)
    (out / "results.md").write_text(table)
    (out / "summary.md").write_text(summary_table(exp, results))
    material = material_table(results, exp.env_id, exp.categories, env_kwargs=exp.env_kwargs)
    if material:
        (out / "material.md").write_text(material)
    searched = search_table(exp, results)
    if searched:
        (out / "search.md").write_text(searched)
    if fabricate:
        for setup in [s for s in dict.fromkeys(r["setup"] for r in results) if s in fabricate]:
            first = next(r for r in results if r["setup"] == setup)
            if not first["designs"]:
                continue
            rows = fabricate_designs(exp.env_id, exp.env_kwargs, first["designs"], out / f"fabrication_{setup}")
            (out / f"fabrication_{setup}.md").write_text(
                f"Every bridged greedy design of `{setup}` seed {first['seed']} built in the pybullet cell (two GoFa "
                "arms, suction grippers, `sb3-span-fabricate` defaults):\n\n" + fabrication_table(rows)
            )
    return table


def summary_table(exp: Experiment, results: list[dict[str, Any]]) -> str:
    """Markdown: one row per setup (mean and min-max of the greedy success over its seeds), then the references."""
    cats = list(exp.categories)
    head = [
        "setup",
        "planner output in training",
        "seeds",
        "steps",
        "wall (min)",
        *(f"{c} ({lo}-{hi})" for c, (lo, hi) in exp.categories.items()),
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for setup in dict.fromkeys(r["setup"] for r in results):
        rows = [r for r in results if r["setup"] == setup]
        walls = [r["wall_s"] for r in rows if np.isfinite(r["wall_s"])]
        cells = [
            setup,
            planner_input(exp, setup),
            str(len(rows)),
            f"{int(np.mean([r['steps'] for r in rows])):,}",
            f"{np.mean(walls) / 60:.0f}" if walls else "n/a",
        ]
        for c in cats:
            v = [r["per_category"][c] for r in rows]
            cells.append(f"{min(v):.2f} / {np.median(v):.2f} / {max(v):.2f}" if len(v) > 1 else f"{v[0]:.2f}")
        lines.append("| " + " | ".join(cells) + " |")
    for label, values in exp.reference.items():
        lines.append("| " + " | ".join([label, "", "", "", "", *(values.get(c, "") for c in cats)]) + " |")
    lines += [
        "",
        "Ours: greedy success of the final models, min / median / max over the seeds (one value for a single "
        "seed); steps and wall time per run (mean).",
    ]
    return "\n".join(lines) + "\n"


def results_table(exp: Experiment, results: list[dict[str, Any]], episodes_per_gap: int) -> str:
    """Markdown: one row per (setup, seed), greedy success per category; Figure-14 columns when measured."""
    cats = list(exp.categories)
    robust = any("forced_first_action" in r for r in results)
    head = ["setup", "seed", "steps", "wall (min)", *(f"{c} ({lo}-{hi})" for c, (lo, hi) in exp.categories.items())]
    if robust:
        head += [f"forced 1st action: {c}" for c in cats]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in results:
        wall = "n/a" if not np.isfinite(r["wall_s"]) else f"{r['wall_s'] / 60:.0f}"
        steps = f"{r['steps']:,}" + ("" if r["finished"] else " (checkpoint)")
        cells = [r["setup"], str(r["seed"]), steps, wall, *(f"{r['per_category'][c]:.2f}" for c in cats)]
        if robust:
            ff = r.get("forced_first_action", {})
            cells += [f"{ff[c][0]:.2f} ({ff[c][1]})" if c in ff and ff[c][1] else "-" for c in cats]
        lines.append("| " + " | ".join(cells) + " |")
    lines += [
        "",
        f"Greedy success: mean over the gaps of a category of the success over {episodes_per_gap} greedy "
        "masked episodes per gap. Forced first action (Figure 14): success when the first action is forced "
        "to each legal non-greedy choice (number of such episodes in brackets).",
    ]
    per_gap = [
        "",
        "Greedy success per gap, and the blocks of the greedy structure (the first episode) next to the "
        "exact planner's minimum:",
        "",
        "| setup | seed | | " + " | ".join(str(g) for g in exp.gaps) + " |",
        "|---|---|---|" + "---|" * len(exp.gaps),
    ]
    for r in results:
        per_gap.append(
            f"| {r['setup']} | {r['seed']} | success | " + " | ".join(f"{r['per_gap'][g]:.2f}" for g in exp.gaps) + " |"
        )
        if r["designs"]:
            per_gap.append("| | | blocks | " + " | ".join(str(r["designs"][g]["blocks"]) for g in exp.gaps) + " |")
    minimum = planner_minimum(exp.env_id, exp.env_kwargs)
    if minimum:
        per_gap.append("| planner | | min blocks | " + " | ".join(str(minimum.get(g, "-")) for g in exp.gaps) + " |")
    return "\n".join(lines + per_gap) + "\n"


def planner_minimum(env_id: str, env_kwargs: dict[str, Any] | None = None) -> dict[int, int]:
    """Fewest blocks per gap from the committed planner results that hold under ``env_kwargs``, if present."""
    return {g: p["n_blocks"] for g, p in planner_designs(env_id, env_kwargs).items()}


def _draw_structures(exp: Experiment, designs: dict[int, dict[str, Any]], path: Path, title: str) -> None:
    """The greedy structure of every gap (replayed from its actions) in one picture."""
    env = gym.make(exp.env_id, render_mode="rgb_array", **exp.env_kwargs)
    gaps = sorted(designs)
    cols = min(5, len(gaps))
    rows = -(-len(gaps) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.3 * rows), squeeze=False)
    for ax in axes.flat:
        ax.axis("off")
    for ax, gap in zip(axes.flat, gaps, strict=False):  # the grid may have more cells than gaps
        replay_actions(env, gap, designs[gap]["actions"])
        ax.imshow(env.render())
        d = designs[gap]
        ax.set_title(
            f"gap {gap} ({exp_category(exp, gap)}): {'success' if d['success'] else d['termination']}, {d['blocks']} blocks",
            fontsize=7,
        )
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    env.close()
