"""Evaluation of a trained (setup, seed): greedy success per gap and category, the greedy design of each gap and
the paper's Figure-14 test (success when the first action is forced to each legal non-greedy choice)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import gymnasium as gym
import numpy as np

from sb3_span.common.evaluation import greedy_episode
from sb3_span.common.masking import masked_action
from sb3_span.envs.progress import progress
from sb3_span.zoo.experiments.registry import Experiment, category_means, exp_category
from sb3_span.zoo.marl import enjoy_marl, forced_first_action

if TYPE_CHECKING:
    from sb3_span.envs.span_env import SpanningEnv


def evaluate(exp: Experiment, model, episodes_per_gap: int, first_actions: bool, desc: str = "evaluation") -> dict[str, Any]:
    """Greedy success per gap and category; with ``first_actions`` the Figure-14 test on ``exp.robust_gaps``
    (a progress bar named ``desc`` in a terminal)."""

    env = gym.make(exp.env_id, **exp.env_kwargs)
    per_gap, designs = {}, {}
    for gap in progress(exp.gaps, f"{desc}: greedy gaps", unit="gap"):
        results = [greedy_episode(model, env, gap, seed=k) for k in range(episodes_per_gap)]
        per_gap[gap] = float(np.mean([r["is_success"] for r in results]))
        margin = results[0].get("margin")  # lambda* of the freestanding design (successful episodes)
        designs[gap] = {
            "actions": results[0]["actions"],
            "success": bool(results[0]["is_success"]),
            "blocks": int(results[0].get("n_blocks", 0)),
            "termination": results[0].get("termination"),
            "margin": None if margin is None or not np.isfinite(margin) else float(margin),
        }
    out: dict[str, Any] = {"per_gap": per_gap, "designs": designs}
    out["per_category"] = category_means(exp, per_gap)
    if first_actions:
        forced: dict[str, list[bool]] = {c: [] for c in exp.categories}
        for gap in progress(exp.robust_gaps, f"{desc}: forced first actions", unit="gap"):
            obs, _ = env.reset(seed=0, options={"gap": gap})
            mask = cast("SpanningEnv", env.unwrapped).action_masks()
            greedy = masked_action(model, obs, mask)
            category = exp_category(exp, gap)  # the experiment's categories, which may differ from its env's
            for a in np.flatnonzero(mask):
                if int(a) != greedy:
                    forced[category].append(bool(greedy_episode(model, env, gap, seed=0, first_action=int(a))["is_success"]))
        out["forced_first_action"] = {c: (float(np.mean(v)) if v else float("nan"), len(v)) for c, v in forced.items()}
    return out


def evaluate_marl(exp: Experiment, run: Path, episodes_per_gap: int, first_actions: bool = False) -> dict[str, Any]:
    """Greedy success per gap and category of a decentralised run (and the episode ends); with ``first_actions``
    the Figure-14 test on ``exp.robust_gaps`` (arm 0's first placement forced)."""

    rows = enjoy_marl(run, list(exp.gaps), episodes_per_gap, 0, None, False)
    per_gap = {g: float(np.mean([r["success"] for r in rows if r["gap"] == g])) for g in exp.gaps}
    out: dict[str, Any] = {
        "per_gap": per_gap,
        "designs": {},
        "per_category": category_means(exp, per_gap),
        "terminations": {g: [r["termination"] for r in rows if r["gap"] == g] for g in exp.gaps},
    }
    if first_actions:
        forced = forced_first_action(run, list(exp.robust_gaps))
        by_category = {c: [s for g, v in forced.items() if exp_category(exp, g) == c for s in v] for c in exp.categories}
        out["forced_first_action"] = {c: (float(np.mean(v)) if v else float("nan"), len(v)) for c, v in by_category.items()}
    return out
