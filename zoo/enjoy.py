"""``sb3-span-enjoy``: greedy, mask-aware episodes of a trained agent; success per gap; pictures and JSON.

rl-zoo's own ``enjoy`` calls ``predict`` without masks (and may download agents from a hub), so this is our
loop over the zoo's log layout, keeping its flags: ``--algo --env -f/--folder --exp-id --load-best
--load-checkpoint --load-last-checkpoint --seed --env-kwargs --deterministic/--stochastic -n
--no-render --device``. Extra: ``--gaps``, ``--episodes-per-gap``, ``--first-action`` (the paper's
Figure 14 robustness test), ``--out``, ``--compare-optimal`` (the exact planner's block count per gap).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import yaml


def parse_args(argv: list[str]) -> argparse.Namespace:
    from rl_zoo3.utils import StoreDict

    from sb3_span.zoo.algos import OUR_ALGOS

    p = argparse.ArgumentParser(prog="sb3-span-enjoy", description=__doc__.splitlines()[0])
    p.add_argument("--env", default="Span-Easy-v0", help="environment id")
    p.add_argument("--algo", default="sacd", choices=sorted(set(OUR_ALGOS)), help="algorithm")
    p.add_argument("-f", "--folder", default="logs", help="log folder (rl-zoo layout: <folder>/<algo>/<env>_<id>/)")
    p.add_argument("--exp-id", type=int, default=0, help="experiment id (0: latest, -1: no <env>_<id> sub-folder)")
    p.add_argument("--load-best", action="store_true", help="load best_model.zip (saved by the evaluation callback)")
    p.add_argument("--load-checkpoint", type=int, help="load rl_model_<N>_steps.zip")
    p.add_argument("--load-last-checkpoint", action="store_true", help="load the latest checkpoint")
    p.add_argument("-n", "--n-timesteps", type=int, default=10_000, help="stop after this many env steps in total")
    p.add_argument("--gaps", type=int, nargs="+", help="gaps to play (default: every gap of the env's range)")
    p.add_argument("--episodes-per-gap", type=int, default=1)
    p.add_argument("--first-action", type=int, help="force this first action in every episode (robustness test)")
    p.add_argument("--stochastic", action="store_true", help="sample actions instead of the greedy argmax")
    p.add_argument("--deterministic", action="store_true", help="greedy actions (the default)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--env-kwargs", type=str, nargs="+", action=StoreDict, help="override env kwargs (key:value)")
    p.add_argument("--no-render", action="store_true", help="do not write PNG/GIF pictures")
    p.add_argument("--out", type=Path, help="output folder (default: <log path>/enjoy)")
    p.add_argument("--compare-optimal", action="store_true", help="report the planner's minimum block count per gap")
    p.add_argument("--device", default="auto")
    args = p.parse_args(argv)
    if args.episodes_per_gap < 1:
        p.error(f"--episodes-per-gap {args.episodes_per_gap}: must be >= 1")
    if args.stochastic and args.deterministic:
        p.error("--stochastic and --deterministic exclude each other")
    return args


def saved_env_kwargs(log_path: Path, env_id: str) -> dict[str, Any]:
    """env_kwargs the run was trained with (hyperparameter file, then command line), as rl-zoo saved them."""
    kwargs: dict[str, Any] = {}
    for name in ("config.yml", "args.yml"):
        f = log_path / env_id / name
        if f.exists():
            data = yaml.load(f.read_text(), Loader=yaml.UnsafeLoader)
            items = dict(data) if not isinstance(data, list) else dict(data)
            if isinstance(items.get("env_kwargs"), dict):
                kwargs.update(items["env_kwargs"])
    return kwargs


def run(args: argparse.Namespace) -> int:
    import gymnasium as gym
    from rl_zoo3.utils import get_model_path

    from sb3_span.envs.render import render_assembly, save_gif, save_png
    from sb3_span.zoo.algos import algorithm_classes, register
    from sb3_span.zoo.evaluation import greedy_episode

    register()
    if args.env == "span_parallel_v0":
        unsupported = [flag for flag, used in (("--first-action", args.first_action is not None),
                                               ("--compare-optimal", args.compare_optimal),
                                               ("--stochastic", args.stochastic), ("--load-best", args.load_best),
                                               ("--load-checkpoint", args.load_checkpoint is not None),
                                               ("--load-last-checkpoint", args.load_last_checkpoint)) if used]
        if unsupported:
            print(f"sb3-span-enjoy: error: {', '.join(unsupported)} not supported with --env span_parallel_v0 "
                  "(decentralised runs are replayed greedily from their final save)", file=sys.stderr)
            return 2
        return _run_marl(args)
    try:
        _, model_path, log_path = get_model_path(args.exp_id, args.folder, args.algo, args.env, args.load_best,
                                                 None if args.load_checkpoint is None else str(args.load_checkpoint),
                                                 args.load_last_checkpoint)
    except (AssertionError, ValueError) as exc:
        print(f"sb3-span-enjoy: error: no trained {args.algo} agent for {args.env} in {args.folder!r}: {exc}", file=sys.stderr)
        return 2
    if not Path(model_path).exists():
        print(f"sb3-span-enjoy: error: model file {model_path} not found", file=sys.stderr)
        return 2
    env_kwargs = {**saved_env_kwargs(Path(log_path), args.env), **(args.env_kwargs or {})}
    env = gym.make(args.env, render_mode=None if args.no_render else "rgb_array", **env_kwargs)
    model = algorithm_classes()[args.algo].load(model_path, device=args.device)
    task = env.unwrapped.task
    gaps = args.gaps or list(range(task.gap_range[0], task.gap_range[1] + 1))
    out = args.out or Path(log_path) / "enjoy"
    out.mkdir(parents=True, exist_ok=True)
    optimum = _optimal_blocks(args.env, gaps, env_kwargs) if args.compare_optimal else {}
    print(f"loaded {model_path}")
    results, steps = [], 0
    for gap in gaps:
        for k in range(args.episodes_per_gap):
            frames: list | None = None if args.no_render else []
            try:
                info = greedy_episode(model, env, gap, seed=args.seed + k, first_action=args.first_action,
                                      deterministic=not args.stochastic, frames=frames)
            except ValueError as exc:
                print(f"sb3-span-enjoy: error: {exc}", file=sys.stderr)
                return 2
            steps += len(info["actions"])
            row = {"gap": gap, "episode": k, "success": bool(info["is_success"]), "termination": info["termination"],
                   "blocks": info["n_blocks"], "return": round(info["return"], 3)}
            if gap in optimum:
                row["optimal_blocks"] = optimum[gap]
            results.append(row)
            stem = f"gap{gap:02d}_ep{k}"
            (out / f"{stem}.json").write_text(json.dumps(info["final_structure"], indent=1))
            if frames:
                save_gif(frames, out / f"{stem}.gif")
                asm = _assembly(info["final_structure"])
                save_png(render_assembly(asm, title=f"{args.env} gap {gap}: {row['termination']}, {row['blocks']} blocks"),
                         out / f"{stem}.png")
            print(json.dumps(row))
            if steps >= args.n_timesteps:
                break
        if steps >= args.n_timesteps:
            break
    _print_summary(results, task)
    (out / "results.json").write_text(json.dumps(results, indent=1))
    print(f"wrote pictures and structures to {out}")
    return 0


def _run_marl(args: argparse.Namespace) -> int:
    from rl_zoo3.utils import get_latest_run_id

    from sb3_span.zoo.marl import ENV_NAME, enjoy_marl

    base = Path(args.folder) / args.algo
    exp_id = args.exp_id or get_latest_run_id(str(base), ENV_NAME)
    folder = base / f"{ENV_NAME}_{exp_id}" if exp_id > 0 else base
    if not (folder / "marl.json").exists():
        print(f"sb3-span-enjoy: error: no decentralised run (marl.json) in {folder}", file=sys.stderr)
        return 2
    enjoy_marl(folder, args.gaps, args.episodes_per_gap, args.seed, args.out or folder / "enjoy", not args.no_render)
    return 0


def _assembly(structure: dict[str, Any]):
    from sb3_span.envs.assembly import Assembly

    return Assembly.from_export(structure)


def _optimal_blocks(env_id: str, gaps: list[int], env_kwargs: dict[str, Any]) -> dict[int, int]:
    from sb3_span.envs.planner import plan

    out = {}
    for gap in gaps:
        r = plan(env_id, gap, time_limit=60.0, **env_kwargs)
        if r.found:
            out[gap] = r.n_blocks
    return out


def _print_summary(results: list[dict[str, Any]], task) -> None:
    by_gap: dict[int, list[bool]] = {}
    for r in results:
        by_gap.setdefault(r["gap"], []).append(r["success"])
    print("success per gap: " + ", ".join(f"{g}: {sum(v)}/{len(v)}" for g, v in sorted(by_gap.items())))
    for cat in task.categories:
        vals = [s for g, v in by_gap.items() if task.category(g) == cat for s in v]
        if vals:
            print(f"success {cat}: {sum(vals) / len(vals):.2f} ({len(vals)} episodes)")


def main(argv: list[str] | None = None) -> int:
    return run(parse_args(list(sys.argv[1:] if argv is None else argv)))


if __name__ == "__main__":
    raise SystemExit(main())
