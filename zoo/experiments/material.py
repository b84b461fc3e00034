"""Material used by greedy designs against the exact planner's minimum, their margins, and how they build.

The planner's committed results (``docs/planner_results/<env>/plans.json``, written by ``sb3-span-plan
--out``) give the fewest blocks per gap and the stability margin lambda* of its max-margin fewest-block design.
:func:`material_table` sets a model's greedy designs against them; :func:`fabricate_designs` sends the designs
through the pybullet cell with both GoFa arms.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import matplotlib
import matplotlib.pyplot as plt
import numpy as np

from sb3_span.common.evaluation import replay_actions
from sb3_span.envs.committed_plans import PLANNER_RESULTS
from sb3_span.envs.fabrication.design import load_design
from sb3_span.envs.fabrication.fabricator import fabricate
from sb3_span.envs.fabrication.settings import FabricationSettings

#: env kwargs that do not change the rules the planner solved (rewards only change what an agent prefers)
#: (gap_range only picks which gaps are drawn: a gap's fewest-block design is the same)
RULE_NEUTRAL_KWARGS = frozenset({"rewards", "render_mode", "compute_margin", "invalid_action", "categories", "gap_range"})


def planner_results_folder(env_id: str, env_kwargs: dict[str, Any] | None = None) -> Path | None:
    """The committed planner results that hold under ``env_kwargs``: ``docs/planner_results/<env>/`` for the id's
    own rules (only reward-like kwargs differ), ``docs/planner_results/live_load/F<force>/`` for a live load on
    top (its plans.json names the env id), else None (no committed plans hold)."""
    kwargs = dict(env_kwargs or {})
    if same_rules(kwargs):
        return PLANNER_RESULTS / env_id
    load = kwargs.pop("live_load", None)
    if not same_rules(kwargs) or not isinstance(load, dict) or load.get("positions", "top") != "top":
        return None
    folder = PLANNER_RESULTS / "live_load" / f"F{load.get('force'):g}"
    plans = folder / "plans.json"
    return folder if plans.exists() and json.loads(plans.read_text()).get("env") == env_id else None


def planner_records(env_id: str, env_kwargs: dict[str, Any] | None = None) -> dict[int, dict[str, Any]]:
    """gap -> the committed planner record (found or not, as ``sb3-span-plan`` wrote it) of the results that hold
    under ``env_kwargs`` ({} if none do)."""
    folder = planner_results_folder(env_id, env_kwargs)
    path = folder / "plans.json" if folder is not None else None
    if path is None or not path.exists():
        return {}
    return {int(p["gap"]): p for p in json.loads(path.read_text())["plans"]}


def planner_designs(env_id: str, env_kwargs: dict[str, Any] | None = None) -> dict[int, dict[str, Any]]:
    """gap -> ``{"n_blocks", "margin", "actions", "proven"}`` of the committed planner results that hold under
    ``env_kwargs`` ({} if none do): the gaps it found a design of."""
    return {
        gap: {
            "n_blocks": int(p["n_blocks"]),
            "margin": p.get("margin"),
            "actions": p["actions"],
            "proven": bool(p.get("proven")),
        }
        for gap, p in planner_records(env_id, env_kwargs).items()
        if p.get("found")
    }


def same_rules(env_kwargs: dict[str, Any]) -> bool:
    """Whether the committed plans of the env id hold under these kwargs (only reward-like kwargs differ)."""
    return set(env_kwargs) <= RULE_NEUTRAL_KWARGS


def excess_by_category(
    designs: dict[int, dict[str, Any]], minimum: dict[int, int], categories: dict[str, tuple[int, int]]
) -> dict[str, tuple[float, int]]:
    """category -> (mean of blocks / minimum over the gaps the design bridges, number of such gaps)."""
    out = {}
    for name, (lo, hi) in categories.items():
        ratios = [
            designs[g]["blocks"] / minimum[g]
            for g in range(lo, hi + 1)
            if g in designs and g in minimum and designs[g]["success"]
        ]
        out[name] = (float(np.mean(ratios)) if ratios else float("nan"), len(ratios))
    return out


def _fmt_margin(m: Any) -> str:
    if m is None or (isinstance(m, float) and not np.isfinite(m)):
        return "-"
    return f"{m:.3f}"


def material_table(
    results: list[dict[str, Any]],
    env_id: str,
    categories: dict[str, tuple[int, int]],
    target: float = 1.10,
    env_kwargs: dict[str, Any] | None = None,
) -> str:
    """Markdown: per setup the category means of blocks / minimum (min / median / max over seeds), then per gap
    the minimum, the planner design's margin and every seed's blocks and margin (the committed plans that hold
    under ``env_kwargs``)."""
    plans = planner_designs(env_id, env_kwargs)
    if not plans:
        return ""
    minimum = {g: p["n_blocks"] for g, p in plans.items()}
    cats = list(categories)
    lines = [
        "Blocks of the greedy designs against the exact planner's minimum: mean over the gaps a model bridges of "
        f"blocks / minimum, per category (target: <= {target:.2f}, i.e. mean excess <= {100 * (target - 1):.0f} %), "
        "min / median / max over the seeds, and in brackets the fewest bridged gaps of a seed.",
        "",
        "| setup | seeds | " + " | ".join(f"{c} ({lo}-{hi})" for c, (lo, hi) in categories.items()) + " |",
        "|---|---|" + "---|" * len(cats),
    ]
    setups = list(dict.fromkeys(r["setup"] for r in results if r.get("designs")))
    for setup in setups:
        rows = [r for r in results if r["setup"] == setup and r.get("designs")]
        per_seed = [excess_by_category({int(g): d for g, d in r["designs"].items()}, minimum, categories) for r in rows]
        cells = []
        for c in cats:
            v = [e[c][0] for e in per_seed if np.isfinite(e[c][0])]
            n = min(e[c][1] for e in per_seed)
            cells.append(f"{min(v):.2f} / {np.median(v):.2f} / {max(v):.2f} ({n})" if v else "- (0)")
        lines.append(f"| {setup} | {len(rows)} | " + " | ".join(cells) + " |")
    for setup in setups:
        rows = [r for r in results if r["setup"] == setup and r.get("designs")]
        lines += [
            "",
            f"Per gap, `{setup}`: blocks of each seed's greedy design (its margin lambda* in brackets; "
            "x: not bridged) next to the planner's minimum and the margin of its max-margin fewest-block "
            "design.",
            "",
            "| gap | min blocks | planner lambda* | " + " | ".join(f"seed {r['seed']}" for r in rows) + " |",
            "|---|---|---|" + "---|" * len(rows),
        ]
        for g in sorted(plans):
            cells = []
            for r in rows:
                d = {int(k): v for k, v in r["designs"].items()}.get(g)
                if d is None:
                    cells.append("-")
                elif not d["success"]:
                    cells.append(f"x ({d['termination']})")
                else:
                    cells.append(f"{d['blocks']} ({_fmt_margin(d.get('margin'))})")
            lines.append(f"| {g} | {minimum[g]} | {_fmt_margin(plans[g]['margin'])} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def design_structure(env_id: str, env_kwargs: dict[str, Any], gap: int, actions: list[int]) -> dict[str, Any]:
    """Replay ``actions`` on ``gap`` and return the final structure in the checker's JSON form."""
    env = gym.make(env_id, **env_kwargs)
    info = replay_actions(env, gap, actions)
    env.close()
    return info["final_structure"]


def fabricate_designs(
    env_id: str, env_kwargs: dict[str, Any], designs: dict[int, dict[str, Any]], out: Path, gif_gaps: int = 2, seed: int = 0
) -> list[dict[str, Any]]:
    """Build every bridged design in the pybullet cell (both GoFa arms, defaults of ``sb3-span-fabricate``).

    Writes ``gapNN.json`` (structure) and ``gapNN_report.json`` per gap, and GIFs of the ``gif_gaps`` widest.
    :return: one row per gap: completed, stood, max displacement (mm), LP verdict, wall seconds
    """
    out.mkdir(parents=True, exist_ok=True)
    bridged = sorted(g for g, d in designs.items() if d["success"])
    with_gif = set(bridged[-gif_gaps:]) if gif_gaps else set()
    rows = []
    for gap in bridged:
        path = out / f"gap{gap:02d}.json"
        path.write_text(json.dumps(design_structure(env_id, env_kwargs, gap, designs[gap]["actions"]), indent=1))
        settings = FabricationSettings(seed=seed, frame_every=25 if gap in with_gif else 0)
        t0 = time.time()
        rep = fabricate(
            load_design(str(path)),
            settings=settings,
            report=str(out / f"gap{gap:02d}_report.json"),
            gif=str(out / f"gap{gap:02d}.gif") if gap in with_gif else None,
        )
        disp = (rep.get("final") or {}).get("max_displacement_m")
        rows.append(
            {
                "gap": gap,
                "blocks": designs[gap]["blocks"],
                "completed": bool(rep["completed"]),
                "placed": rep["n_placed"],
                "stood": bool(rep["final_stood"]),
                "max_displacement_mm": None if disp is None else round(1000 * disp, 3),
                "lp_stable": rep["lp_stable"],
                "wall_s": round(time.time() - t0, 1),
                "gif": gap in with_gif,
            }
        )
        print(json.dumps(rows[-1]), flush=True)
    (out / "fabrication.json").write_text(json.dumps(rows, indent=1))
    return rows


def fabrication_table(rows: list[dict[str, Any]]) -> str:
    """Markdown of :func:`fabricate_designs` rows."""
    lines = [
        "| gap | blocks | completed | stood | max displacement (mm) | LP verdict | wall (s) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lp = {True: "stable", False: "unstable", None: "n/a"}[r["lp_stable"]]
        disp = "-" if r["max_displacement_mm"] is None else f"{r['max_displacement_mm']:.2f}"
        lines.append(
            f"| {r['gap']} | {r['blocks']} | {'yes' if r['completed'] else 'no (' + str(r['placed']) + ')'} | "
            f"{'yes' if r['stood'] else 'no'} | {disp} | {lp} | {r['wall_s']:.0f} |"
        )
    return "\n".join(lines) + "\n"


def draw_designs_vs_planner(
    env_id: str, env_kwargs: dict[str, Any], designs: dict[int, dict[str, Any]], path: Path, title: str, pairs_per_row: int = 3
) -> None:
    """Every gap's greedy design next to the planner's fewest-block design, in one picture."""
    matplotlib.use("Agg")

    plans = planner_designs(env_id, env_kwargs)
    gaps = sorted(g for g in designs if g in plans)
    env = gym.make(env_id, render_mode="rgb_array", **env_kwargs)
    rows = -(-len(gaps) // pairs_per_row)
    fig, axes = plt.subplots(rows, 2 * pairs_per_row, figsize=(2.6 * 2 * pairs_per_row, 1.9 * rows), squeeze=False)
    for ax in axes.flat:
        ax.axis("off")
    for k, gap in enumerate(gaps):
        r, c = divmod(k, pairs_per_row)
        d = designs[gap]
        ax = axes[r][2 * c]
        replay_actions(env, gap, d["actions"])
        ax.imshow(env.render())
        outcome = f"{d['blocks']} blocks" if d["success"] else f"{d['termination']}"
        ax.set_title(f"gap {gap}, agent: {outcome}", fontsize=7)
        ax = axes[r][2 * c + 1]
        replay_actions(env, gap, plans[gap]["actions"])
        ax.imshow(env.render())
        ax.set_title(f"gap {gap}, planner: {plans[gap]['n_blocks']} blocks", fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    env.close()
