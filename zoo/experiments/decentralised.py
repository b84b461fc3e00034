"""The decentralised runs' part of the ``sb3-span-experiment`` report: how episodes end, and DAgger's curves.

For every decentralised (setup, seed) of a report: the episode ends (success, collapse, collision, truncated:
the arms kept holding until ``max_steps``, dead end, invalid) per 1,000 episodes of its training (the run's
``episodes.json``) and of an evaluation with each arm *sampling* its policy (``episodes_per_gap`` episodes
per gap); and, for ``--marl distil`` runs, the student's greedy success per gap after every DAgger iteration
(``evaluations.json``) as a figure.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import matplotlib
import matplotlib.pyplot as plt
import numpy as np

from sb3_span.zoo.marl import enjoy_marl

#: Sampled evaluation episodes per gap of the report.
SAMPLED_EPISODES_PER_GAP = 100
#: Episode ends in the order of the table's columns.
ENDS = ("success", "collapse", "collision", "truncated", "dead_end", "invalid")


def episode_ends(terminations: list[str | None]) -> dict[str, float]:
    """:return: episodes per 1,000 that ended each way (:data:`ENDS`)."""
    n = max(len(terminations), 1)
    return {end: 1000.0 * sum(1 for t in terminations if t == end) / n for end in ENDS}


def training_ends(run: Path) -> dict[str, float] | None:
    """Episode ends of a decentralised run's training (None without ``episodes.json``)."""
    path = run / "episodes.json"
    if not path.exists():
        return None
    return episode_ends([e["termination"] for e in json.loads(path.read_text())])


def sampled_ends(run: Path, gaps: list[int], episodes_per_gap: int, seed: int = 0) -> dict[str, float]:
    """Episode ends when each arm samples its action from its policy (seeded)."""
    rows = enjoy_marl(run, gaps, episodes_per_gap, seed, None, False, deterministic=False)
    return episode_ends([r["termination"] for r in rows])


def ends_table(rows: list[dict[str, Any]], episodes_per_gap: int) -> str:
    """Markdown: per (setup, seed), the episode ends per 1,000 episodes in training and when sampling."""
    head = ["setup", "seed", "episodes of", *ENDS]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        for label, ends in (("training", r["training_ends"]), ("sampled evaluation", r["sampled_ends"])):
            if ends is not None:
                lines.append(f"| {r['setup']} | {r['seed']} | {label} | " + " | ".join(f"{ends[e]:.1f}" for e in ENDS) + " |")
    lines += [
        "",
        "Episode ends per 1,000 episodes: training (all of the run's episodes, exploration, the teacher's "
        f"share and random placements included) and an evaluation in which each arm samples its action from its "
        f"policy ({episodes_per_gap} episodes per gap). truncated: the arms kept holding until the step limit.",
    ]
    return "\n".join(lines) + "\n"


def draw_dagger(runs: dict[str, list[tuple[int, Path]]], gaps: list[int], path: Path) -> bool:
    """Per distilled setup, the student's greedy success (fraction of ``gaps`` bridged) after every DAgger
    iteration against its joint steps, one line per seed. :return: whether there was anything to draw."""
    matplotlib.use("Agg")

    curves = {
        name: [
            (seed, json.loads((r / "evaluations.json").read_text()))
            for seed, r in folders
            if (r / "evaluations.json").exists()
        ]
        for name, folders in runs.items()
    }
    curves = {k: v for k, v in curves.items() if v}
    if not curves:
        return False
    fig, ax = plt.subplots(figsize=(5.2, 3.3))
    for name, seeds in curves.items():
        for seed, evaluations in seeds:
            steps = [e["steps"] for e in evaluations]
            share = [np.mean([e["success"][str(g)] for g in gaps]) for e in evaluations]
            ax.plot(steps, share, marker="o", ms=3, label=f"{name}, seed {seed}")
    ax.set_xlabel("joint env steps of the student (after its teacher's)")
    ax.set_ylabel(f"greedy: gaps {gaps[0]}-{gaps[-1]} bridged")
    ax.set_ylim(-0.02, 1.02)
    ax.legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return True


def decentralised_extras(exp, results: list[dict[str, Any]], out: Path) -> None:
    """Add the episode ends to the decentralised rows of ``results`` and write ``decentralised.md`` and
    ``dagger.png`` (distilled setups) to ``out``; nothing without decentralised rows."""
    rows = [r for r in results if exp.setups[r["setup"]].get("marl")]
    if not rows:
        return
    gaps = list(exp.gaps)
    for r in rows:
        run = Path(r["model"])
        r["training_ends"] = training_ends(run)
        r["sampled_ends"] = sampled_ends(run, gaps, SAMPLED_EPISODES_PER_GAP)
    (out / "decentralised.md").write_text(ends_table(rows, SAMPLED_EPISODES_PER_GAP))
    distilled: dict[str, list[tuple[int, Path]]] = {}
    for r in rows:
        if exp.setups[r["setup"]]["marl"] == "distil":
            distilled.setdefault(r["setup"], []).append((r["seed"], Path(r["model"])))
    draw_dagger(distilled, gaps, out / "dagger.png")
