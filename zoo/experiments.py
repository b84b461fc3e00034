"""Experiment harnesses of the paper, at a budget you choose: ``python -m sb3_span.zoo.experiments exp1|exp2``.

``exp1`` (the paper's section 4.1, Figure 6): centralised SACD (one agent, both arms, ``Span-v0`` rules) vs
decentralised SACD (one independent SACD per arm, ``span_parallel_v0``), hexagons, any support, gaps 1-5,
categories easy (1-2) and hard (3-5). Both runs go through ``sb3-span-train`` (rl-zoo layout in
``--log-folder``); the harness then draws the success-rate EMA per category against environment steps and
writes a Markdown table with the final EMAs and greedy success per gap (``--out``).

``exp2`` (section 4.2, Figures 10 and 14): each of ``--algos`` (default sacd, a2c_mask, ppo_mask) on
``SpanHourglass-v0`` (hexagons and hourglasses, last-block rule, gaps 1-19) for each of ``--seeds``, with
checkpoints every ``--save-freq`` steps so a run can be continued (``sb3-span-train -i``); then greedy
success per category over ``--episodes-per-gap`` episodes per gap, the Figure-14 robustness test (success
when the first action is forced to each legal non-greedy choice) and the success curves (``sb3-span-plot``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

CATEGORIES = {"easy": (1, 2), "hard": (3, 5)}


def _centralised(args) -> Path:
    from rl_zoo3.utils import get_latest_run_id

    from sb3_span.zoo import train

    kwargs = ["--env-kwargs", "gap_range:(1,5)", "categories:{'easy':(1,2),'hard':(3,5)}"]
    rc = train.main(["--algo", "sacd", "--env", "Span-v0", "-n", str(args.n_timesteps), "--seed", str(args.seed),
                     "-f", args.log_folder, "--eval-freq", "-1", "--num-threads", "1", "--log-interval", "-1",
                     "-params", f"learning_starts:{args.learning_starts}", *kwargs])
    if rc:
        raise SystemExit(rc)
    base = Path(args.log_folder) / "sacd"
    return base / f"Span-v0_{get_latest_run_id(str(base), 'Span-v0')}"


def _decentralised(args) -> Path:
    from rl_zoo3.utils import get_latest_run_id

    from sb3_span.zoo import train

    rc = train.main(["--marl", "independent", "-n", str(args.n_timesteps), "--seed", str(args.seed), "-f", args.log_folder,
                     "--env-kwargs", "gap_range:(1,5)", "--verbose", "0", "-params", f"learning_starts:{args.learning_starts}"])
    if rc:
        raise SystemExit(rc)
    base = Path(args.log_folder) / "sacd"
    return base / f"span_parallel_v0_{get_latest_run_id(str(base), 'span_parallel_v0')}"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("experiment", choices=["exp1", "exp2"])
    p.add_argument("--algos", nargs="+", default=["sacd", "a2c_mask", "ppo_mask"], help="exp2: algorithms")
    p.add_argument("--seeds", type=int, nargs="+", default=[0], help="exp2: seeds")
    p.add_argument("--episodes-per-gap", type=int, default=50, help="exp2: greedy episodes per gap")
    p.add_argument("--save-freq", type=int, default=10_000, help="exp2: checkpoint frequency")
    p.add_argument("-n", "--n-timesteps", type=int, default=20_000, help="env steps per setup")
    p.add_argument("--learning-starts", type=int, default=1000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("-f", "--log-folder", default="logs/exp1")
    p.add_argument("--out", type=Path, default=Path("out/experiments"), help="table and figures (default out/experiments)")
    args = p.parse_args(list(sys.argv[1:] if argv is None else argv))
    import torch

    torch.set_num_threads(1)
    if args.experiment == "exp2":
        return _exp2(args)
    central = _centralised(args)
    decentral = _decentralised(args)
    args.out.mkdir(parents=True, exist_ok=True)
    table = _report(central, decentral, args)
    (args.out / "results.md").write_text(table)
    print(table)
    return 0


def _report(central: Path, decentral: Path, args) -> str:
    import gymnasium as gym
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sb3_span.sacd import SACD
    from sb3_span.zoo.evaluation import greedy_success_by_gap
    from sb3_span.zoo.marl import enjoy_marl
    from sb3_span.zoo.plot import load_episodes, success_ema

    curves = {"centralised": load_episodes(central), "decentralised": _marl_episodes(decentral)}
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    final = {}
    for name, episodes in curves.items():
        for ax, (cat, rng) in zip(axes, CATEGORIES.items()):
            x, y = success_ema(episodes, rng)
            ax.plot(x, y, label=name)
            ax.set_title(f"{cat}: gaps {rng[0]}-{rng[1]}")
            final[(name, cat)] = float(y[-1]) if len(y) else 0.0
    for ax in axes:
        ax.set_xlabel("environment steps")
        ax.set_ylim(-0.02, 1.02)
        ax.legend(fontsize=8)
    axes[0].set_ylabel("success rate (EMA, 0.99)")
    fig.tight_layout()
    fig.savefig(args.out / "success_rate.png", dpi=90)
    env = gym.make("Span-v0", gap_range=(1, 5))
    greedy_c = greedy_success_by_gap(SACD.load(central / "Span-v0.zip"), env, range(1, 6))
    rows = enjoy_marl(decentral, list(range(1, 6)), 1, args.seed, None, False)
    greedy_d = {r["gap"]: float(r["success"]) for r in rows}
    lines = [f"Budget: {args.n_timesteps} env steps per setup, seed {args.seed}, SACD with the `Span-Easy-v0` "
             "hyperparameters of `zoo/hyperparams/sacd.yml` (centralised) and its `span_parallel_v0` entry "
             "(decentralised, one SACD per arm).", "",
             "| setup | success EMA easy (1-2) | success EMA hard (3-5) | greedy success per gap 1..5 |",
             "|---|---|---|---|"]
    for name, greedy in (("centralised", greedy_c), ("decentralised", greedy_d)):
        per_gap = " ".join(f"{int(greedy[g])}" for g in range(1, 6))
        lines.append(f"| {name} | {final[(name, 'easy')]:.2f} | {final[(name, 'hard')]:.2f} | {per_gap} |")
    return "\n".join(lines) + "\n"


def _exp2(args) -> int:
    import gymnasium as gym
    from rl_zoo3.utils import get_latest_run_id

    from sb3_span.zoo import plot, train
    from sb3_span.zoo.algos import algorithm_classes
    from sb3_span.zoo.evaluation import greedy_episode

    env_id = "SpanHourglass-v0"
    args.out.mkdir(parents=True, exist_ok=True)
    lines = [f"Budget: {args.n_timesteps} env steps per run; {args.episodes_per_gap} greedy episodes per gap.", "",
             "| algo | seed | easy | intermediate | hard | extreme | forced first action (Fig. 14) |", "|---|---|---|---|---|---|---|"]
    for algo in args.algos:
        for seed in args.seeds:
            rc = train.main(["--algo", algo, "--env", env_id, "-n", str(args.n_timesteps), "--seed", str(seed),
                             "-f", args.log_folder, "--eval-freq", "-1", "--save-freq", str(args.save_freq),
                             "--num-threads", "1", "--log-interval", "-1"])
            if rc:
                return rc
            base = Path(args.log_folder) / algo
            run = base / f"{env_id}_{get_latest_run_id(str(base), env_id)}"
            model = algorithm_classes()[algo].load(run / f"{env_id}.zip")
            env = gym.make(env_id)
            task = env.unwrapped.task
            per_cat = {c: [] for c in task.categories}
            for gap in range(task.gap_range[0], task.gap_range[1] + 1):
                for k in range(args.episodes_per_gap):
                    per_cat[task.category(gap)].append(greedy_episode(model, env, gap, seed=k)["is_success"])
            robust = _forced_first_action(model, env, greedy_episode)
            cells = " | ".join(f"{np.mean(per_cat[c]):.2f}" for c in ("easy", "intermediate", "hard", "extreme"))
            lines.append(f"| {algo} | {seed} | {cells} | {robust:.2f} |")
    plot.main(["--algo", *args.algos, "--env", env_id, "-f", args.log_folder, "-o", str(args.out / "success_rate.png")])
    (args.out / "results.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


def _forced_first_action(model, env, greedy_episode, gaps=(8, 10, 14)) -> float:
    """Success rate over episodes whose first action is forced to each legal non-greedy choice (Figure 14)."""
    results = []
    for gap in gaps:
        obs, _ = env.reset(seed=0, options={"gap": gap})
        mask = env.unwrapped.action_masks()
        greedy, _ = model.predict(obs, deterministic=True, action_masks=mask)
        for a in np.flatnonzero(mask):
            if int(a) != int(np.asarray(greedy).reshape(-1)[0]):
                results.append(greedy_episode(model, env, gap, seed=0, first_action=int(a))["is_success"])
    return float(np.mean(results)) if results else float("nan")


def _marl_episodes(run: Path) -> np.ndarray:
    """(steps, gap, success) per finished episode of the independent runner, from its TensorBoard-free log."""
    data = json.loads((run / "episodes.json").read_text())
    return np.array([[e["steps"], e["gap"], e["success"]] for e in data], dtype=float).reshape(-1, 3)


if __name__ == "__main__":
    raise SystemExit(main())
