"""``sb3-span-enjoy``: greedy, mask-aware episodes of a trained agent; success per gap; pictures and JSON.

rl-zoo's own ``enjoy`` calls ``predict`` without masks (and may download agents from a hub), so this is our
loop over the zoo's log layout, keeping its flags: ``--algo --env -f/--folder --exp-id --load-best
--load-checkpoint --load-last-checkpoint --seed --env-kwargs --deterministic/--stochastic -n
--no-render --device``. Extra: ``--gaps``, ``--episodes-per-gap``, ``--first-action`` (the paper's
Figure 14 robustness test), ``--out``, ``--compare-optimal`` (the exact planner's
block count and margin per gap, from the committed planner results when the rules are the env id's).
"""

from __future__ import annotations

import argparse
import json
import pickle
import sys
import zipfile
from pathlib import Path
from typing import Any

import yaml
from rl_zoo3.utils import get_latest_run_id, get_model_path

from sb3_span.algorithms import ALGORITHMS
from sb3_span.common.evaluation import greedy_episode, load_for_env, replay_actions
from sb3_span.common.search import SEARCH_METHODS, search_design
from sb3_span.envs.assembly import max_gap
from sb3_span.envs.cli_errors import check_output_dir, error_boundary
from sb3_span.envs.constants import PARALLEL_ENV
from sb3_span.envs.planner import plan
from sb3_span.envs.render import save_episode
from sb3_span.zoo.algos import algorithm_classes, register
from sb3_span.zoo.cli_checks import (
    UsageError,
    check_env_id,
    check_model_algorithm,
    check_model_file,
    make_env,
    parse_store_dict,
)
from sb3_span.zoo.experiments.agents import find_shipped, run_path_parts
from sb3_span.zoo.experiments.material import planner_designs
from sb3_span.zoo.experiments.registry import TRAINED_AGENTS
from sb3_span.zoo.marl import ENV_NAME, enjoy_marl
from sb3_span.zoo.run_folders import MARL_MANIFEST
from sb3_span.zoo.training_scope import outside_training

DEFAULT_ENV, DEFAULT_ALGO = "Span-Easy-v0", "sacd"


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="sb3-span-enjoy", description=__doc__.splitlines()[0])
    p.add_argument("--env", help=f"environment id (default {DEFAULT_ENV})")
    p.add_argument("--algo", choices=sorted(ALGORITHMS), help=f"algorithm (default {DEFAULT_ALGO})")
    p.add_argument(
        "-f",
        "--folder",
        help="log folder (rl-zoo layout: <folder>/<algo>/<env>_<id>/; default logs, with --setup the shipped agents)",
    )
    p.add_argument("--exp-id", type=int, help="experiment id (0: latest, the default; -1: no <env>_<id> sub-folder)")
    p.add_argument(
        "--setup",
        metavar="[EXP/]SETUP",
        help="a trained-agents folder's agent by what it is (index.json): its setup, e.g. "
        "exp2/sacd_explore, and its training seed --seed (which also seeds the episodes); "
        "instead of --algo/--env/--exp-id",
    )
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
    p.add_argument("--env-kwargs", type=str, nargs="+", help="override env kwargs (key:value, values as Python)")
    p.add_argument("--no-render", action="store_true", help="do not write PNG/GIF pictures")
    p.add_argument("--out", type=Path, help="output folder (default: out/enjoy/<algo>/<run folder>)")
    p.add_argument("--compare-optimal", action="store_true", help="report the planner's minimum block count per gap")
    p.add_argument(
        "--search",
        type=int,
        metavar="N",
        help="policy-guided search instead of greedy play: N candidate placements per placement, each played on "
        "the env (its release checked by the LP), the policy's likeliest first",
    )
    p.add_argument(
        "--search-method",
        choices=SEARCH_METHODS,
        default="dfs",
        help="dfs: depth first with backtracking (N x max_steps candidates in all), the first design; dfs_fewest: "
        "the same, then fewer blocks with the rest of the budget; beam: N per placement",
    )
    p.add_argument(
        "--search-width", type=int, help="placements tried per state (dfs*) or designs kept (beam); default min(4, N)"
    )
    p.add_argument("--device", default="auto")
    args = p.parse_args(argv)
    if args.setup is not None:
        given = [
            flag
            for flag, value in (("--algo", args.algo), ("--env", args.env), ("--exp-id", args.exp_id))
            if value is not None
        ]
        if given:
            p.error(f"--setup names the agent; {', '.join(given)} would name another (drop it)")
    args.env = args.env or DEFAULT_ENV
    args.algo = args.algo or DEFAULT_ALGO
    args.exp_id = args.exp_id or 0
    if args.episodes_per_gap < 1:
        p.error(f"--episodes-per-gap {args.episodes_per_gap}: must be >= 1")
    if args.n_timesteps < 1:
        p.error(f"-n {args.n_timesteps}: must be >= 1")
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
            items = dict(data)  # config.yml is a list of pairs, args.yml a mapping: dict() takes both
            if isinstance(items.get("env_kwargs"), dict):
                kwargs.update(items["env_kwargs"])
    return kwargs


def default_out(algo: str, run_folder: Path) -> Path:
    """Where a replay writes without ``--out``: ``out/enjoy/<algo>/<run folder name>`` under the working directory
    (ignored by git), never into the run folder itself, which may be a shipped agent's."""
    return Path("out") / "enjoy" / algo / run_folder.name


def run(args: argparse.Namespace) -> int:
    register()
    try:
        if args.setup is not None:
            _pick_shipped(args)
        args.folder = args.folder or "logs"
        args.env_kwargs = parse_store_dict("--env-kwargs", args.env_kwargs)
        if args.env == PARALLEL_ENV:
            return _run_marl(args)
        check_env_id(args.env)
    except UsageError as exc:
        print(f"sb3-span-enjoy: error: {exc}", file=sys.stderr)
        return 2
    try:
        _, model_path, log_path = get_model_path(
            args.exp_id,
            args.folder,
            args.algo,
            args.env,
            args.load_best,
            None if args.load_checkpoint is None else str(args.load_checkpoint),
            args.load_last_checkpoint,
        )
    except (AssertionError, ValueError) as exc:
        print(f"sb3-span-enjoy: error: no trained {args.algo} agent for {args.env} in {args.folder!r}: {exc}", file=sys.stderr)
        return 2
    trained = saved_env_kwargs(Path(log_path), args.env)
    env_kwargs = {**trained, **args.env_kwargs}
    out = args.out or default_out(args.algo, Path(log_path))
    try:
        check_output_dir("--out", out)
        check_model_file(model_path, "model")
        env = make_env(args.env, env_kwargs, "--env-kwargs", render_mode=None if args.no_render else "rgb_array")
        model = _load_model(algorithm_classes()[args.algo], model_path, args.device, env)
        gaps = _check_enjoy_args(args, env)
        warning = outside_training(args.env, trained, args.env_kwargs, gaps)
        if warning:
            print(f"sb3-span-enjoy: warning: {warning}", file=sys.stderr)
        optimum = _optimal_designs(args.env, gaps, env_kwargs) if args.compare_optimal else {}
        print(f"loaded {model_path}")
        results = _play(args, model, env, gaps, optimum, out)
    except UsageError as exc:
        print(f"sb3-span-enjoy: error: {exc}", file=sys.stderr)
        return 2
    _print_summary(results, env.unwrapped.task)
    if optimum:
        _print_material(results)
    (out / "results.json").write_text(json.dumps(results, indent=1))
    print(f"wrote pictures and structures to {out}")
    return 0


def _play(
    args: argparse.Namespace, model, env, gaps: list[int], optimum: dict[int, tuple[int, float | None]], out: Path
) -> list[dict[str, Any]]:
    """``--episodes-per-gap`` episodes per gap (until ``-n`` steps), each saved to ``out``; :return: one row each."""
    out.mkdir(parents=True, exist_ok=True)
    results: list[dict[str, Any]] = []
    steps = 0
    for gap in gaps:
        for k in range(args.episodes_per_gap):
            if steps >= args.n_timesteps:
                return results
            frames: list | None = None if args.no_render else []
            searched = None
            try:
                if args.search is not None:
                    searched = search_design(model, env, gap, args.search, args.search_method, args.search_width)
                    info = replay_actions(env, gap, searched.actions, seed=args.seed + k, frames=frames)
                else:
                    info = greedy_episode(
                        model,
                        env,
                        gap,
                        seed=args.seed + k,
                        first_action=args.first_action,
                        deterministic=not args.stochastic,
                        frames=frames,
                    )
            except ValueError as exc:  # a --first-action that is illegal on this gap
                raise UsageError(str(exc)) from None
            steps += len(info["actions"])
            row = {
                "gap": gap,
                "episode": k,
                "success": bool(info["is_success"]),
                "termination": info["termination"] if searched is None or searched.success else searched.termination,
                "blocks": info["n_blocks"],
                "return": round(info["return"], 3),
            }
            if searched is not None:
                row.update(lp_calls=searched.lp_calls, candidates=searched.candidates, seconds=round(searched.seconds, 3))
            if info.get("margin") is not None:
                row["margin"] = round(float(info["margin"]), 4)
            if gap in optimum:
                row["optimal_blocks"], row["optimal_margin"] = optimum[gap]
            results.append(row)
            save_episode(
                out / f"gap{gap:02d}_ep{k}",
                info["final_structure"],
                frames,
                f"{args.env} gap {gap}: {row['termination']}, {row['blocks']} blocks",
            )
            print(json.dumps(row))
    return results


def _load_model(cls, path: str, device: str, env):
    """Load ``path`` as ``cls``; a file SB3 cannot read, or a model for other spaces, is a UsageError."""
    check_model_algorithm(path, cls)
    try:
        model = load_for_env(cls, path, env, device=device)  # a size-agnostic extractor runs on another grid
    except (zipfile.BadZipFile, EOFError, KeyError, ValueError, RuntimeError, pickle.UnpicklingError) as exc:
        raise UsageError(f"model {path!r} cannot be loaded as {cls.__name__}: {type(exc).__name__}: {exc}") from None
    if model.action_space != env.action_space:
        raise UsageError(
            f"model {path!r} was trained for {model.action_space}, the env has {env.action_space} (other env kwargs?)"
        )
    return model


def _pick_shipped(args: argparse.Namespace) -> None:
    """``--setup [EXP/]SETUP --seed K``: the algorithm, env and run folder of that agent of ``-f`` (default: the
    shipped agents), from its ``index.json``."""
    args.folder = args.folder or str(TRAINED_AGENTS)
    try:
        key, path = find_shipped(args.setup, args.seed, Path(args.folder))
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    args.algo, args.env, args.exp_id = run_path_parts(path)
    print(f"{key}: {Path(args.folder) / path}")


def _check_enjoy_args(args: argparse.Namespace, env) -> list[int]:
    """The gaps to play; refuses a first action or gap the env does not have."""
    task = env.unwrapped.task
    n = env.action_space.n
    if args.first_action is not None and not 0 <= args.first_action < n:
        raise UsageError(f"--first-action {args.first_action} is outside the action space; allowed: 0..{n - 1}")
    if args.search is not None:
        if args.search < 1:
            raise UsageError(f"--search {args.search}: allowed: an integer >= 1 (candidate placements per placement)")
        args.search_width = min(4, args.search) if args.search_width is None else args.search_width
        if not 1 <= args.search_width <= args.search:
            raise UsageError(f"--search-width {args.search_width}: allowed: 1..{args.search} (at most --search)")
        clash = [
            f for f, used in (("--first-action", args.first_action is not None), ("--stochastic", args.stochastic)) if used
        ]
        if clash:
            raise UsageError(f"--search plays no greedy episode; it cannot be combined with {', '.join(clash)}")
    elif args.search_width is not None:
        raise UsageError("--search-width needs --search N")
    widest = max_gap(task.n_cols)
    bad = [g for g in args.gaps or [] if not 1 <= g <= widest]
    if bad:
        raise UsageError(f"--gaps {bad}: the grid of {args.env} holds gaps 1..{widest}")
    return args.gaps or list(range(task.gap_range[0], task.gap_range[1] + 1))


def _run_marl(args: argparse.Namespace) -> int:
    """``sb3-span-enjoy --env span_parallel_v0``: a decentralised run, replayed from its final save."""
    unsupported = [
        flag
        for flag, used in (
            ("--first-action", args.first_action is not None),
            ("--compare-optimal", args.compare_optimal),
            ("--search", args.search is not None),
            ("--load-best", args.load_best),
            ("--load-checkpoint", args.load_checkpoint is not None),
            ("--load-last-checkpoint", args.load_last_checkpoint),
        )
        if used
    ]
    if unsupported:
        raise UsageError(
            f"{', '.join(unsupported)} not supported with --env span_parallel_v0 "
            "(decentralised runs are replayed from their final save)"
        )

    base = Path(args.folder) / args.algo
    exp_id = args.exp_id or get_latest_run_id(str(base), ENV_NAME)
    folder = base / f"{ENV_NAME}_{exp_id}" if exp_id > 0 else base
    if not (folder / MARL_MANIFEST).exists():
        print(f"sb3-span-enjoy: error: no decentralised run (marl.json) in {folder}", file=sys.stderr)
        return 2
    out = check_output_dir("--out", args.out or default_out(args.algo, folder))
    enjoy_marl(folder, args.gaps, args.episodes_per_gap, args.seed, out, not args.no_render, deterministic=not args.stochastic)
    return 0


def _optimal_designs(env_id: str, gaps: list[int], env_kwargs: dict[str, Any]) -> dict[int, tuple[int, float | None]]:
    """gap -> (fewest blocks, margin of the planner's max-margin fewest-block design): the committed planner
    results that hold under the env's rules (the id's, reward weights aside, or a committed live load), else
    planned now (60 s per gap)."""
    committed = planner_designs(env_id, env_kwargs)
    out = {}
    for gap in gaps:
        if gap in committed:
            out[gap] = (committed[gap]["n_blocks"], committed[gap]["margin"])
            continue
        r = plan(env_id, gap, time_limit=60.0, **{k: v for k, v in env_kwargs.items() if k != "rewards"})
        if r.found:
            out[gap] = (r.n_blocks, r.margin)
    return out


def _print_material(results: list[dict[str, Any]]) -> None:
    """Blocks and margins against the planner, per episode, and the mean of blocks / minimum over successes."""
    print("gap | success | blocks | min blocks | margin | planner margin")
    for r in results:
        if "optimal_blocks" not in r:
            continue
        m, om = r.get("margin"), r.get("optimal_margin")
        print(
            f"{r['gap']} | {'yes' if r['success'] else 'no'} | {r['blocks']} | {r['optimal_blocks']} | "
            f"{'-' if m is None else f'{m:.3f}'} | {'-' if om is None else f'{om:.3f}'}"
        )
    ratios = [r["blocks"] / r["optimal_blocks"] for r in results if r["success"] and "optimal_blocks" in r]
    if ratios:
        print(f"blocks / minimum over {len(ratios)} successful episodes: mean {sum(ratios) / len(ratios):.3f}")


def _print_summary(results: list[dict[str, Any]], task) -> None:
    by_gap: dict[int, list[bool]] = {}
    for r in results:
        by_gap.setdefault(r["gap"], []).append(r["success"])
    print("success per gap: " + ", ".join(f"{g}: {sum(v)}/{len(v)}" for g, v in sorted(by_gap.items())))
    for cat in task.categories:
        vals = [s for g, v in by_gap.items() if task.category(g) == cat for s in v]
        if vals:
            print(f"success {cat}: {sum(vals) / len(vals):.2f} ({len(vals)} episodes)")


@error_boundary("sb3-span-enjoy")
def main(argv: list[str] | None = None) -> int:
    return run(parse_args(list(sys.argv[1:] if argv is None else argv)))


if __name__ == "__main__":
    raise SystemExit(main())
