"""``sb3-span-experiment``: the paper's two experiments, resumable, with their curves and results tables.

The command line of :mod:`sb3_span.zoo.experiments` (its docstring describes the experiments and the layout).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import torch

from sb3_span.envs.cli_errors import check_output_dir, error_boundary
from sb3_span.zoo.experiments.agents import check_trained_agents_folder, export_agents
from sb3_span.zoo.experiments.cluster import train_on_ray
from sb3_span.zoo.experiments.registry import EXPERIMENTS, Experiment
from sb3_span.zoo.experiments.report import report
from sb3_span.zoo.experiments.training import train_all, train_parallel


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sb3-span-experiment", description=__doc__.splitlines()[0])
    p.add_argument("experiment", choices=sorted(EXPERIMENTS))
    p.add_argument("--setups", nargs="+", help="setups to run (default: every setup of the experiment)")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("-n", "--n-timesteps", type=int, help="environment steps per run (default: exp1 20000, exp2 100000)")
    p.add_argument("--save-freq", type=int, default=10_000, help="checkpoint every this many steps (default 10000)")
    p.add_argument("-f", "--log-folder", type=Path, help="default logs/<experiment>")
    p.add_argument("--out", type=Path, help="report folder (default out/<experiment>)")
    p.add_argument("--episodes-per-gap", type=int, default=50, help="greedy episodes per gap in the report (default 50)")
    p.add_argument("--no-forced-first-action", action="store_true", help="skip the Figure-14 test")
    p.add_argument("--report-only", action="store_true", help="evaluate what is on disk, train nothing")
    p.add_argument("--train-only", action="store_true", help="train what is not finished, write no report")
    p.add_argument(
        "--agents",
        type=Path,
        metavar="DIR",
        help="with --report-only: evaluate the shipped agents of DIR (its index.json, e.g. zoo/trained_agents) "
        "instead of the log folder",
    )
    p.add_argument(
        "--export-agents",
        type=Path,
        metavar="DIR",
        help="ship the final policy of every finished (setup, seed) into DIR in rl-zoo's trained-agents "
        "layout (e.g. zoo/trained_agents), then stop: trains nothing, writes no report",
    )
    p.add_argument(
        "--fabricate",
        nargs="+",
        default=[],
        metavar="SETUP",
        help="with the report: build every bridged design of these setups' first seed in the pybullet cell",
    )
    p.add_argument(
        "--ray",
        metavar="ADDRESS",
        help="train every (setup, seed) as a Ray task (one CPU each): local, auto or a cluster address; "
        "needs the distributed extra, and a log folder every node sees",
    )
    p.add_argument(
        "--jobs",
        type=int,
        default=os.cpu_count() or 1,
        help="(setup, seed) runs trained at once, each its own process with one torch thread (default: the number of cores)",
    )
    return p


def _check_args(p: argparse.ArgumentParser, args: argparse.Namespace, setups: list[str], steps: int) -> None:
    """Refuse (argparse's error: message, exit 2) flags that contradict each other or values out of range."""
    if sum(map(bool, (args.report_only, args.train_only, args.export_agents))) > 1:
        p.error("--report-only, --train-only and --export-agents exclude each other")
    if args.fabricate and (args.train_only or args.export_agents):
        p.error("--fabricate builds the designs of the report: not with --train-only or --export-agents")
    if set(args.fabricate) - set(setups):
        p.error(f"--fabricate {' '.join(args.fabricate)}: only setups of this report ({', '.join(setups)})")
    if args.ray is not None and (args.report_only or args.export_agents):
        p.error("--ray trains: not with --report-only or --export-agents")
    if args.agents is not None and not args.report_only:
        p.error("--agents DIR reads shipped agents: it needs --report-only")
    if args.agents is not None:
        try:
            check_trained_agents_folder(args.agents)
        except ValueError as exc:
            p.error(f"--agents: {exc}")
    for flag, value in (
        ("-n", steps),
        ("--save-freq", args.save_freq),
        ("--episodes-per-gap", args.episodes_per_gap),
        ("--jobs", args.jobs),
    ):
        if value < 1:
            p.error(f"{flag} {value} is not allowed; allowed: an integer >= 1")
    if any(seed < 0 for seed in args.seeds) or len(set(args.seeds)) != len(args.seeds):
        p.error(f"--seeds {' '.join(map(str, args.seeds))} is not allowed; allowed: distinct integers >= 0")
    try:  # output folders are checked before hours of training or minutes of evaluation
        for flag, folder in (("--out", args.out), ("--export-agents", args.export_agents), ("-f", args.log_folder)):
            if folder is not None:
                check_output_dir(flag, folder)
    except ValueError as exc:
        p.error(str(exc))


@error_boundary("sb3-span-experiment")
def main(argv: list[str] | None = None) -> int:
    p = _parser()
    args = p.parse_args(list(sys.argv[1:] if argv is None else argv))
    exp = EXPERIMENTS[args.experiment]
    setups = args.setups or list(exp.setups)
    unknown = [s for s in setups if s not in exp.setups]
    if unknown:
        p.error(f"unknown setups {unknown} for {args.experiment}; allowed: {', '.join(exp.setups)}")
    steps = args.n_timesteps if args.n_timesteps is not None else exp.default_steps
    _check_args(p, args, setups, steps)
    log_folder = args.log_folder or Path("logs") / args.experiment
    out = args.out or Path("out") / args.experiment

    torch.set_num_threads(1)
    if args.export_agents is not None:
        return _export(args.experiment, setups, args.seeds, log_folder, args.export_agents)
    if not args.report_only:
        rc = _train(p, args, exp, setups, steps, log_folder)
        if rc:
            return rc
    if args.train_only:
        return 0
    print(
        report(
            args.experiment,
            setups,
            args.seeds,
            log_folder,
            out,
            args.episodes_per_gap,
            not args.no_forced_first_action,
            args.agents,
            tuple(args.fabricate),
        )
    )
    return 0


def _train(
    p: argparse.ArgumentParser, args: argparse.Namespace, exp: Experiment, setups: list[str], steps: int, log_folder: Path
) -> int:
    """Train every unfinished (setup, seed): on Ray, as ``--jobs`` processes, or one after the other here."""
    if args.ray is not None:
        try:
            return train_on_ray(args.experiment, setups, args.seeds, steps, log_folder, args.save_freq, args.ray)
        except (ValueError, ConnectionError) as exc:
            p.error(str(exc))
    if args.jobs > 1 and len(setups) * len(args.seeds) > 1:
        return train_parallel(args.experiment, setups, args.seeds, steps, log_folder, args.save_freq, args.jobs)
    return train_all(exp, setups, args.seeds, steps, log_folder, args.save_freq)


def _export(exp_name: str, setups: list[str], seeds: list[int], log_folder: Path, folder: Path) -> int:

    try:
        written = export_agents(exp_name, setups, seeds, log_folder, folder)
    except ValueError as exc:
        print(f"sb3-span-experiment: error: {exc}", file=sys.stderr)
        return 2
    print(f"shipped {len(written)} agents to {folder}: {', '.join(written)}")
    return 0
