"""Sample efficiency of experiment setups: greedy gaps bridged at every checkpoint of every (setup, seed).

Reads the rl-zoo checkpoints ``rl_model_<N>_steps.zip`` that ``sb3-span-experiment`` leaves under
``<log-folder>/<setup>/seed<k>/<algo>/<env>_<id>/`` (continued runs included), plays one deterministic greedy
episode per gap with masks, and prints (as Markdown), per setup, a row per checkpoint step with the number of gaps
bridged by each seed and their min / median / max. This is how issue #15 compares recipes at equal environment steps
(the speed of a recipe is ``bench_train.py``'s job, not this script's).

Example::

    python benchmarks/sample_efficiency.py exp2 sacd_demos_tf4 sacd_demos_lr2x -f logs/exp2

Not a test: it reports what the runs on disk learned.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch as th

import sb3_span  # noqa: F401  (registers the env ids)
from sb3_span.common.evaluation import greedy_success_by_gap
from sb3_span.zoo.algos import algorithm_classes
from sb3_span.zoo.experiments import EXPERIMENTS, Experiment
from sb3_span.zoo.run_folders import CHECKPOINT, CHECKPOINT_GLOB


def checkpoints(seed_dir: Path) -> dict[int, Path]:
    """:return: the checkpoints of one (setup, seed) by step count (a continued run's own steps win)."""
    found: dict[int, Path] = {}
    for path in sorted(seed_dir.glob(f"*/*/{CHECKPOINT_GLOB}")):
        match = CHECKPOINT.search(path.name)
        assert match is not None  # the glob and the pattern describe the same names
        found[int(match.group(1))] = path
    return found


def gaps_bridged(model_zip: Path, algo: str, env_id: str, gaps: tuple[int, ...]) -> int:
    """:return: how many of ``gaps`` one greedy episode each bridges."""
    model = algorithm_classes()[algo].load(model_zip, device="cpu")
    env = gym.make(env_id)
    try:
        return int(sum(greedy_success_by_gap(model, env, gaps).values()))
    finally:
        env.close()


def parse_runs(description: str, argv: list[str] | None, seeds: list[int]) -> tuple[argparse.Namespace, Experiment, Path]:
    """The command line of a script over the runs of an experiment log folder: ``experiment setups... [-f FOLDER]
    [--seeds ...]`` (one torch thread). :return: the arguments, the experiment and the log folder."""
    p = argparse.ArgumentParser(description=description)
    p.add_argument("experiment", choices=sorted(EXPERIMENTS))
    p.add_argument("setups", nargs="+")
    p.add_argument("-f", "--log-folder", help="default logs/<experiment>")
    p.add_argument("--seeds", type=int, nargs="+", default=seeds)
    args = p.parse_args(argv)
    th.set_num_threads(1)
    exp = EXPERIMENTS[args.experiment]
    unknown = [s for s in args.setups if s not in exp.setups]
    if unknown:
        p.error(f"setups {unknown} are not in {args.experiment}; allowed: {', '.join(exp.setups)}")
    return args, exp, Path(args.log_folder or f"logs/{args.experiment}")


def main(argv: list[str] | None = None) -> None:
    args, exp, folder = parse_runs(__doc__.split("\n\n")[0], argv, [0, 1, 2])
    gaps = tuple(exp.robust_gaps)
    print(
        f"Greedy gaps bridged out of {len(gaps)} (one deterministic episode per gap) at each checkpoint, seeds "
        f"{', '.join(map(str, args.seeds))}."
    )
    for setup in args.setups:
        algo = exp.setups[setup]["algo"]
        per_seed = {seed: checkpoints(folder / setup / f"seed{seed}") for seed in args.seeds}
        steps = sorted(set().union(*per_seed.values()))
        print(f"\n**{setup}**\n\n| steps | " + " | ".join(f"seed {s}" for s in args.seeds) + " | min / median / max |")
        print("|---|" + "---|" * (len(args.seeds) + 1))
        for step in steps:
            counts = [
                gaps_bridged(per_seed[s][step], algo, exp.env_id, gaps) if step in per_seed[s] else None for s in args.seeds
            ]
            done = [c for c in counts if c is not None]
            stats = f"{min(done)} / {np.median(done):g} / {max(done)}" if len(done) == len(counts) else "(seeds missing)"
            print(f"| {step:,} | " + " | ".join("-" if c is None else str(c) for c in counts) + f" | {stats} |", flush=True)


if __name__ == "__main__":
    main()
