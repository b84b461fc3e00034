"""The paper's success-rate curves (Figures 6 and 10): the success EMA of training episodes per category, and
bands over seeds (mean, min-max) drawn on shared axes. ``sb3-span-plot`` and the report draw with these."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt
import numpy as np

from sb3_span.common.success_rate import PAPER_EMA, rate_curve
from sb3_span.zoo.experiments.registry import Experiment
from sb3_span.zoo.experiments.runs import History


def success_ema(episodes: np.ndarray, gaps: tuple[int, int], ema: float = PAPER_EMA) -> tuple[np.ndarray, np.ndarray]:
    """The paper's success rate over the episodes whose gap lies in ``gaps`` (inclusive): (steps, rate)."""
    sel = (episodes[:, 1] >= gaps[0]) & (episodes[:, 1] <= gaps[1])
    return episodes[sel, 0], rate_curve(episodes[sel, 2], ema)


def band_values(curves: list[tuple[np.ndarray, np.ndarray]], n_points: int = 300) -> tuple[np.ndarray, ...]:
    """:return: (steps, mean, min, max) of the curves on a common grid up to the longest curve; at each step only
    the curves that reach it count (a shorter run is not stretched, nor does it cut the others)."""
    grid = np.linspace(0, max(x[-1] for x, _ in curves), n_points)
    ys = np.ma.masked_array(
        np.stack([np.interp(grid, x, y) for x, y in curves]), mask=np.stack([grid > x[-1] for x, _ in curves])
    )
    return grid, ys.mean(0).filled(np.nan), ys.min(0).filled(np.nan), ys.max(0).filled(np.nan)


def band(ax, curves: list[tuple[np.ndarray, np.ndarray]], label: str) -> None:
    """Mean of the curves on a common step grid, with their min-max band (the paper's Figure 10 style)."""
    grid, mean, low, high = band_values(curves)
    (line,) = ax.plot(grid, mean, label=label)
    ax.fill_between(grid, low, high, color=line.get_color(), alpha=0.25)


def save_success_figure(fig, axes, path: Path) -> None:
    """Common axes of the success-rate figures, then save (creating the folder)."""
    for ax in axes[0]:
        ax.set_xlabel("environment steps")
        ax.set_ylim(-0.02, 1.02)
        ax.legend(fontsize=7)
    axes[0][0].set_ylabel("training success (EMA)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)


def seed_curves(exp: Experiment, histories: list[History]) -> dict[str, list[tuple[np.ndarray, np.ndarray]]]:
    """The training success EMA per category of each history, ``category -> [(x, y)]``."""

    curves: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {c: [] for c in exp.categories}
    for history in histories:
        for c, rng in exp.categories.items():
            x, y = success_ema(history.episodes, rng)
            if len(x):
                curves[c].append((x, y))
    return curves


def draw_curves(exp: Experiment, histories: list[History], path: Path) -> None:
    """The paper's Figures 6 / 10: training success per category against steps, mean and min-max band over the
    seeds of each setup."""
    matplotlib.use("Agg")

    fig, axes = plt.subplots(1, len(exp.categories), figsize=(4.2 * len(exp.categories), 3.3), squeeze=False)
    drawn = 0
    for name in dict.fromkeys(h.setup for h in histories):
        curves = seed_curves(exp, [h for h in histories if h.setup == name])
        for ax, (c, rng) in zip(axes[0], exp.categories.items(), strict=True):
            ax.set_title(f"{c}: gaps {rng[0]}-{rng[1]}")
            if not curves[c]:
                continue
            band(ax, curves[c], f"{name} ({len(curves[c])} seed{'s' * (len(curves[c]) > 1)})")
            drawn += 1
    if not drawn:
        plt.close(fig)
        raise ValueError("no training episodes to draw")
    save_success_figure(fig, axes, path)
    plt.close(fig)
