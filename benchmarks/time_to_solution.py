"""Time to solution: the environment steps and wall time at which each seed first meets the greedy targets.

For every (setup, seed) of an experiment log folder (``sb3-span-experiment`` layout) it plays one deterministic
greedy episode per gap at every checkpoint ``rl_model_<N>_steps.zip`` (on ``SpanHourglass-v0`` an episode of a gap
always starts from the same state, so one episode is the greedy success), takes the mean success per category and
prints, as Markdown, per checkpoint the category successes and, per seed, the first checkpoint at which every
category meets its target, with the training wall time up to it (the Monitor clock of the chained runs). Defaults:
issue #26's targets for experiment 2 (easy 1.00, intermediate 0.95, hard 0.8, extreme 0.6).

Example::

    python benchmarks/time_to_solution.py exp2 sacd_explore --seeds 0 1 2 3 4 -f logs/exp2

``--keep PREVIOUS.md`` keeps the rows of the seeds whose checkpoints are not on disk any more from an earlier
output of this script (e.g. the committed ``docs/experiments/exp2/time_to_solution.md``), so a table grows seed
by seed across machines: ``--seeds 0 1 2 3 4 --keep docs/experiments/exp2/time_to_solution.md`` with only seed
4's logs here evaluates seed 4 and copies seeds 0-3.

Not a test: it reports what the runs on disk learned.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
from sample_efficiency import checkpoints, parse_runs  # this folder's script

import sb3_span  # noqa: F401  (registers the env ids)
from sb3_span.common.evaluation import greedy_success_by_gap
from sb3_span.zoo.algos import algorithm_classes
from sb3_span.zoo.experiments import category_means, joined_episodes

#: issue #26's greedy targets per category of experiment 2
TARGETS_EXP2 = {"easy": 1.0, "intermediate": 0.95, "hard": 0.8, "extreme": 0.6}


def category_success(model_zip: Path, algo: str, exp, env) -> dict[str, float]:
    """:return: greedy success per category of one checkpoint (one episode per gap)."""
    model = algorithm_classes()[algo].load(model_zip, device="cpu")
    return category_means(exp, greedy_success_by_gap(model, env, exp.robust_gaps))


def previous_rows(text: str, setup: str) -> dict[int, tuple[list[str], str]]:
    """seed -> (its checkpoint rows, its 'first steps' row) in an earlier output of this script, for ``setup``."""
    section = text.split(f"**{setup}**", 1)[1].split("\n**", 1)[0] if f"**{setup}**" in text else ""
    rows: dict[int, tuple[list[str], str]] = {}
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if not line.startswith("| ") or not cells[0].isdigit():
            continue
        checkpoint_rows, _ = rows.setdefault(int(cells[0]), ([], ""))
        if len(cells) == 3:  # | seed | first steps | wall |
            rows[int(cells[0])] = (checkpoint_rows, line)
        else:
            checkpoint_rows.append(line)
    return rows


def main(argv: list[str] | None = None) -> None:
    keep = None
    if argv is None:
        import sys

        argv = sys.argv[1:]
    if "--keep" in argv:  # parse_runs' shared parser does not know it
        i = argv.index("--keep")
        if i + 1 >= len(argv):
            raise SystemExit("time_to_solution.py: error: --keep needs an earlier output of this script (a .md file)")
        try:
            keep = Path(argv[i + 1]).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise SystemExit(f"time_to_solution.py: error: --keep {argv[i + 1]!r}: {exc}") from None
        argv = argv[:i] + argv[i + 2 :]
    args, exp, folder = parse_runs(__doc__.split("\n\n")[0], argv, [0, 1, 2, 3, 4])
    targets = TARGETS_EXP2 if args.experiment == "exp2" else {c: 1.0 for c in exp.categories}
    env = gym.make(exp.env_id, **exp.env_kwargs)
    cats = list(exp.categories)
    print("Targets: " + ", ".join(f"{c} >= {targets[c]:g}" for c in cats) + " (greedy, one episode per gap).")
    for setup in args.setups:
        algo = exp.setups[setup]["algo"]
        print(f"\n**{setup}**\n\n| seed | steps | " + " | ".join(cats) + " | targets met |")
        print("|---|---|" + "---|" * (len(cats) + 1))
        first: dict[int, tuple[int, float] | None] = {}
        kept = previous_rows(keep, setup) if keep is not None else {}
        kept_first: dict[int, str] = {}
        for seed in args.seeds:
            seed_dir = folder / setup / f"seed{seed}"
            on_disk = checkpoints(seed_dir)
            if not on_disk and seed in kept:  # evaluated earlier, on another machine: its rows as they were
                print("\n".join(kept[seed][0]), flush=True)
                kept_first[seed] = kept[seed][1]
                continue
            first[seed] = None
            for step, path in sorted(on_disk.items()):
                means = category_success(path, algo, exp, env)
                met = all(means[c] >= targets[c] - 1e-9 for c in cats)
                if met and first[seed] is None:
                    _, wall = joined_episodes(seed_dir, algo, exp.env_id, False, step)
                    first[seed] = (step, wall)
                print(
                    f"| {seed} | {step:,} | " + " | ".join(f"{means[c]:.2f}" for c in cats) + f" | {'yes' if met else ''} |",
                    flush=True,
                )
        print("\n| seed | first steps meeting the targets | wall (min) up to them |\n|---|---|---|")
        hits = []
        for seed in args.seeds:
            if seed in kept_first:
                print(kept_first[seed])
                cell = kept_first[seed].strip().strip("|").split("|")[1].strip()
                if cell != "not met":
                    hits.append(int(cell.replace(",", "")))
                continue
            hit = first[seed]
            print(f"| {seed} | " + ("not met | -" if hit is None else f"{hit[0]:,} | {hit[1] / 60:.0f}") + " |")
            if hit is not None:
                hits.append(hit[0])
        if hits:
            print(
                f"\nSeeds meeting the targets: {len(hits)} of {len(args.seeds)}; steps min / median / max "
                f"{min(hits):,} / {np.median(hits):,.0f} / {max(hits):,}"
            )
    env.close()


if __name__ == "__main__":
    main()
