"""``sb3-span-plot``: the paper's success-rate curves (Figures 6 and 10) from rl-zoo monitor files.

Reads ``<folder>/<algo>/<env>_<id>/*.monitor.csv`` (episodes with their ``is_success`` and ``gap``, which
our hyperparameter files ask the Monitor to record; for ``--env span_parallel_v0`` the decentralised runs'
``episodes.json`` or VecMonitor file), computes the paper's moving average
``s <- 0.99 s + 0.01 [success]`` per difficulty category against environment steps, and writes a PNG.
Every run of an algorithm (one per seed) enters its curve: the line is the mean over runs and the shaded
band spans their minimum to maximum, as in the paper's Figure 10. A run continued with ``sb3-span-train -i``
from a checkpoint of another run folder is one history with it (joined at the checkpoint's step, the earlier
folder's episodes after that step dropped: they were trained over again), not another seed. Where runs end
at different steps the band covers the runs still going. Several ``--algo`` share the axes. rl-zoo's own
``plot_train`` still works on the same folders for rewards.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, cast

import gymnasium as gym
import matplotlib
import matplotlib.pyplot as plt
import numpy as np

from sb3_span.common.success_rate import PAPER_EMA
from sb3_span.envs import span_parallel_v0
from sb3_span.envs.cli_errors import FIGURE_SUFFIXES, check_output_file, error_boundary
from sb3_span.envs.constants import PARALLEL_ENV as MARL_ENV
from sb3_span.zoo.experiments import EXPERIMENTS, collect_histories, draw_curves
from sb3_span.zoo.experiments.agents import check_trained_agents_folder
from sb3_span.zoo.experiments.curves import band, band_values, save_success_figure, success_ema
from sb3_span.zoo.run_folders import MARL_MANIFEST, chain_episodes, load_episodes, load_marl_episodes, run_chains

if TYPE_CHECKING:
    from sb3_span.envs.span_env import SpanningEnv


__all__ = ["band", "band_values", "load_episodes", "main", "save_success_figure", "success_ema"]


@error_boundary("sb3-span-plot")
def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="sb3-span-plot", description=__doc__.splitlines()[0])
    p.add_argument("--algo", nargs="+", default=["sacd"], help="one or more algorithms")
    p.add_argument("--env", default="Span-Easy-v0")
    p.add_argument("-f", "--folder", default="logs")
    p.add_argument("--exp-ids", type=int, nargs="+", help="runs to use (default: every <env>_<id> run of each algo)")
    p.add_argument("--ema", type=float, default=PAPER_EMA)
    p.add_argument(
        "-o", "--output", type=Path, default=Path("out") / "success_rate.png", help="the figure (default out/success_rate.png)"
    )
    p.add_argument(
        "--experiment",
        choices=sorted(EXPERIMENTS),
        help="plot the runs of sb3-span-experiment instead: -f is its log folder (default logs/<experiment>), "
        "--setups and --seeds select the curves (--algo and --env are ignored)",
    )
    p.add_argument(
        "--agents",
        type=Path,
        metavar="DIR",
        help="with --experiment: the training histories of the agents shipped in DIR (its index.json, "
        "e.g. zoo/trained_agents) instead of a log folder",
    )
    p.add_argument("--setups", nargs="+", help="with --experiment: setups (default: all)")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="with --experiment: seeds (default 0 1 2)")
    args = p.parse_args(list(sys.argv[1:] if argv is None else argv))
    if not 0 < args.ema < 1:
        p.error(f"--ema {args.ema} is not allowed; allowed: a weight in (0, 1), e.g. 0.01")
    if any(i < 1 for i in args.exp_ids or []):
        p.error(f"--exp-ids {args.exp_ids}: run ids are integers >= 1 (the N of <env>_N)")
    if any(s < 0 for s in args.seeds):
        p.error(f"--seeds {args.seeds}: seeds are integers >= 0")
    try:
        check_output_file("-o", args.output, FIGURE_SUFFIXES)
    except ValueError as exc:
        p.error(str(exc))
    if args.agents is not None and not args.experiment:
        p.error("--agents needs --experiment (it names the experiment whose shipped agents to plot)")
    if args.experiment:
        return _plot_experiment(args, p)

    matplotlib.use("Agg")

    try:
        task = _marl_task(args) if args.env == MARL_ENV else cast("SpanningEnv", gym.make(args.env).unwrapped).task
    except (gym.error.Error, ValueError) as exc:
        print(f"sb3-span-plot: error: {exc}", file=sys.stderr)
        return 2
    lo, hi = task.gap_range
    categories = {c: r for c, r in task.categories.items() if r[0] <= hi and r[1] >= lo}  # those this env plays
    fig, axes = plt.subplots(1, len(categories), figsize=(4.5 * len(categories), 3.4), squeeze=False)
    for algo in args.algo:
        try:
            runs = _histories(Path(args.folder) / algo, args.env, args.exp_ids)
        except (ValueError, FileNotFoundError) as exc:
            print(f"sb3-span-plot: error: {exc}", file=sys.stderr)
            return 2
        for ax, (cat, rng) in zip(axes[0], categories.items(), strict=True):
            curves = [success_ema(ep, rng, args.ema) for ep in runs]
            curves = [(x, y) for x, y in curves if len(x)]
            if not curves:
                continue
            band(ax, curves, f"{algo} ({len(curves)} run{'s' * (len(curves) > 1)})")  # runs: histories (seeds)
            ax.set_title(f"{cat}: gaps {rng[0]}-{rng[1]}")
    save_success_figure(fig, axes, args.output)
    print(f"wrote {args.output}")
    return 0


def _histories(base: Path, env: str, exp_ids: list[int] | None) -> list[np.ndarray]:
    """Episodes (steps, gap, success) of each run of ``base`` (an algorithm's folder) on ``env``; continued
    runs are joined into one history."""
    ids = exp_ids or sorted(int(d.name.rsplit("_", 1)[1]) for d in base.glob(f"{env}_*") if d.is_dir())
    if not ids:
        raise ValueError(f"no runs of {base.name} on {env} in {base}")
    folders = [base / f"{env}_{i}" for i in ids]
    if env == MARL_ENV:  # decentralised runs: never continued, one history each
        return [load_marl_episodes(run) for run in folders]
    return [chain_episodes(chain)[0] for chain in run_chains(folders)]


def _marl_task(args):
    """The task of the decentralised runs to plot (from the first run's ``marl.json``: its env kwargs)."""
    base = Path(args.folder) / args.algo[0]
    ids = args.exp_ids or sorted(int(d.name.rsplit("_", 1)[1]) for d in base.glob(f"{MARL_ENV}_*") if d.is_dir())
    manifest = base / f"{MARL_ENV}_{ids[0]}" / MARL_MANIFEST if ids else None
    if manifest is None or not manifest.exists():
        raise ValueError(f"no finished decentralised run (marl.json) of {args.algo[0]} in {base}")
    return span_parallel_v0.parallel_env(**json.loads(manifest.read_text())["env_kwargs"]).task


def _plot_experiment(args, parser) -> int:
    """The curves of ``sb3-span-experiment`` runs (chained continuations joined, one band per setup)."""
    exp = EXPERIMENTS[args.experiment]
    setups = args.setups or list(exp.setups)
    unknown = [s for s in setups if s not in exp.setups]
    if unknown:
        parser.error(f"unknown setups {unknown} for {args.experiment}; allowed: {', '.join(exp.setups)}")
    folder = Path(args.folder) if args.folder != "logs" else Path("logs") / args.experiment
    try:
        if args.agents is not None:
            check_trained_agents_folder(args.agents)
        histories = collect_histories(exp, setups, args.seeds, folder, args.agents, args.experiment)
        if not histories:
            raise ValueError(f"no training runs of {setups} (seeds {args.seeds}) in {args.agents or folder}")
        draw_curves(exp, histories, args.output)
    except ValueError as exc:
        print(f"sb3-span-plot: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
