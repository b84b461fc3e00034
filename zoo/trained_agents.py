"""Trained agents shipped with the project, in rl-baselines3-zoo's ``rl-trained-agents`` layout.

``<folder>/<algo>/<env>_<k>/<env>.zip`` is the final model of one training run with its optimiser *states*
emptied (the policy's weights only, loadable with ``<Algo>.load`` and by ``sb3-span-enjoy -f <folder>
--exp-id k``: a few MB instead of 11, and no replay buffer); SACD agents exported since issue #31 are
*acting-only* (the actor without the critics: ``SACD.load`` gives a model that predicts and refuses to learn,
about a third of the size), ``<env>/config.yml`` and ``<env>/args.yml`` are
rl-zoo's records of the run (hyperparameters; command line, env kwargs included; paths below the checkout
written relative to it), and ``history.csv`` holds
its training episodes (``steps,gap,success``, continued runs joined) for the curves; ``replay.gif`` shows its
greedy episode of one gap step by step (``python -m sb3_span.zoo.trained_agents gif``). ``index.json`` maps each
experiment run ``<experiment>/<setup>/seed<k>`` to its folder with its step count, wall time and commands,
so that ``sb3-span-experiment ... --report-only --agents <folder>`` regenerates the tables and curves.
"""

from __future__ import annotations

import argparse
import io
import json
import shutil
import zipfile
from pathlib import Path
from typing import Any

import gymnasium as gym
import imageio.v3 as iio
import numpy as np
import torch as th

from sb3_span.common.evaluation import greedy_episode, parallel_episode
from sb3_span.envs import span_parallel_v0
from sb3_span.envs.cli_errors import error_boundary
from sb3_span.envs.render import render_assembly
from sb3_span.sacd import SACD
from sb3_span.sacd.acting_only import CRITIC_PREFIXES
from sb3_span.zoo.algos import algorithm_classes
from sb3_span.zoo.experiments.agents import (
    INDEX,
    POLICY_ENTRY,
    PROJECT_ROOT,
    check_trained_agents_folder,
    export_agents,
    find_shipped,
    policy_only,
    read_index,
    relative_to_project,
    run_path_parts,
    shipped_history,
    shipped_model,
)
from sb3_span.zoo.experiments.registry import EXPERIMENTS, TRAINED_AGENTS, setup_env_kwargs
from sb3_span.zoo.marl import load_marl_policy
from sb3_span.zoo.run_folders import MARL_MANIFEST

__all__ = [
    "INDEX",
    "PROJECT_ROOT",
    "REPLAY_GIF",
    "check_trained_agents_folder",
    "export_agents",
    "find_shipped",
    "is_acting_only",
    "main",
    "policy_only",
    "relative_to_project",
    "replay_gap",
    "run_path_parts",
    "shipped_history",
    "shipped_model",
    "shrink_to_acting_only",
    "write_replay_gif",
]

#: Each agent folder's replay (issue #31: rl-zoo's Hub layout has one): the greedy design of one gap, step by step.
REPLAY_GIF = "replay.gif"
#: Its resolution (the env's picture at this many dots per inch: a few hundred pixels wide, some 10-100 kB a GIF)
#: and the time each frame shows, the last (the finished design) longest.
REPLAY_DPI, REPLAY_STEP_MS, REPLAY_END_MS = 40, 400, 2500


def shrink_to_acting_only(key: str, folder: Path = TRAINED_AGENTS) -> tuple[int, int]:
    """Rewrite the shipped SACD agent ``key`` acting-only in place (agents shipped before issue #31 carry their
    critics), once its greedy design of every gap of its experiment is checked to be the same, action for action,
    as the full model's. A decentralised run has every model of its folder rewritten, its greedy joint actions
    checked gap by gap in its own env (:func:`_shrink_decentralised`). :return: the zips' bytes before and after."""

    exp_name, setup, _ = key.split("/")
    exp = EXPERIMENTS[exp_name]
    if exp.setups[setup]["algo"] != "sacd":
        raise ValueError(f"{key} is not a SACD agent: only those have critics to leave out")
    if exp.setups[setup].get("marl"):
        return _shrink_decentralised(key, folder)
    model_zip = shipped_model(key, folder)
    full = SACD.load(model_zip, device="cpu")
    if full.acting_only:
        return model_zip.stat().st_size, model_zip.stat().st_size
    acting_zip = model_zip.with_name(model_zip.stem + ".acting.zip")
    policy_only(model_zip, acting_zip, acting_only=True)
    acting = SACD.load(acting_zip, device="cpu")
    env = gym.make(exp.env_id, **setup_env_kwargs(exp, setup))
    for gap in exp.gaps:
        want, got = (greedy_episode(m, env, gap, seed=0)["actions"] for m in (full, acting))
        if want != got:
            acting_zip.unlink()
            raise ValueError(f"{key}: the acting-only save plays {got} on gap {gap}, the full model {want}; kept")
    before = model_zip.stat().st_size
    acting_zip.replace(model_zip)
    return before, model_zip.stat().st_size


def _shrink_decentralised(key: str, folder: Path) -> tuple[int, int]:
    """:func:`shrink_to_acting_only` of a decentralised SACD run: its models (``span_parallel_v0.zip``, or
    ``arm_0.zip`` and ``arm_1.zip``) are written acting-only beside a copy of its manifest, the greedy joint
    actions of every gap of its env are checked to be the same as the full models', then they replace them."""

    run = folder / read_index(folder)[key]["path"]
    models = sorted(p for p in run.glob("*.zip") if not p.name.endswith(".acting.zip"))
    before = sum(m.stat().st_size for m in models)
    if not models or all(is_acting_only(m) for m in models):
        return before, before
    staged = run / ".acting"  # the acting-only run, laid out as a run folder, until it is checked
    shutil.rmtree(staged, ignore_errors=True)
    staged.mkdir()
    try:
        shutil.copyfile(run / MARL_MANIFEST, staged / MARL_MANIFEST)
        for model in models:
            policy_only(model, staged / model.name, acting_only=True)
        env = span_parallel_v0.parallel_env(**json.loads((run / MARL_MANIFEST).read_text())["env_kwargs"])
        full, acting = load_marl_policy(run, env), load_marl_policy(staged, env)
        lo, hi = env.task.gap_range
        for gap in range(lo, hi + 1):
            want, got = (_parallel_actions(policy, env, gap) for policy in (full, acting))
            if want != got:
                raise ValueError(f"{key}: the acting-only save plays {got} on gap {gap}, the full models {want}; kept")
        for model in models:
            (staged / model.name).replace(model)
    finally:
        shutil.rmtree(staged, ignore_errors=True)
    return before, sum(m.stat().st_size for m in models)


def is_acting_only(model_zip: Path) -> bool:
    """Whether a SACD zip holds the actor only (no critic weights)."""

    with zipfile.ZipFile(model_zip) as z:
        if POLICY_ENTRY not in z.namelist():
            return False
        state = th.load(io.BytesIO(z.read(POLICY_ENTRY)), map_location="cpu", weights_only=True)
    return not any(name.startswith(CRITIC_PREFIXES) for name in state)


def _parallel_actions(policy, env, gap: int) -> list[dict[str, int]]:
    """The greedy joint actions of ``policy`` (a decentralised run's) in one episode of ``gap``."""

    actions: list[dict[str, int]] = []

    def predict(observations):
        actions.append({agent: int(a) for agent, a in policy.predict(observations, deterministic=True).items()})
        return actions[-1]

    parallel_episode(env, predict, gap, seed=0)
    return actions


def replay_gap(per_gap: dict[str, float]) -> int:
    """The gap that an agent's :data:`REPLAY_GIF` shows: the widest it bridges greedily (``per_gap`` of its
    report), else the narrowest of its experiment."""
    bridged = [int(gap) for gap, success in per_gap.items() if success]
    return max(bridged) if bridged else min(int(gap) for gap in per_gap)


def write_replay_gif(key: str, folder: Path = TRAINED_AGENTS, dpi: int = REPLAY_DPI) -> Path:
    """Write ``<agent folder>/replay.gif``: the greedy episode of the shipped agent ``key`` on its
    :func:`replay_gap`, one frame per step (the env's own picture, :func:`~sb3_span.envs.render.render_assembly`,
    at ``dpi``), the finished design held longest. The gap comes from the agent's ``results.json`` (written by
    ``python -m sb3_span.zoo.model_cards write``). :return: the GIF."""

    index = check_trained_agents_folder(folder)
    if key not in index:
        raise ValueError(f"{key!r} is not a shipped agent of {folder}; shipped: {', '.join(sorted(index))}")
    path = index[key]["path"]
    target = folder / path
    results = target / "results.json"
    if not results.exists():
        raise ValueError(f"{results} is missing: write the records first (python -m sb3_span.zoo.model_cards write)")
    gap = replay_gap(json.loads(results.read_text())["per_gap"])
    frames = _replay_frames(key, folder, path, gap, dpi)
    if len({frame.shape for frame in frames}) != 1:
        raise ValueError(f"{key}: the frames of gap {gap} differ in size: {sorted({f.shape for f in frames})}")
    gif = target / REPLAY_GIF
    partial = gif.with_suffix(".partial.gif")
    steps_ms = [REPLAY_STEP_MS] * (len(frames) - 1) + [REPLAY_END_MS]
    iio.imwrite(partial, np.stack(frames), extension=".gif", duration=steps_ms, loop=0)
    partial.replace(gif)
    return gif


def _replay_frames(key: str, folder: Path, path: str, gap: int, dpi: int) -> list[np.ndarray]:
    """Frames of the greedy episode of the agent ``key`` (index path ``path`` of ``folder``) on ``gap``: before
    each step, and the finished design."""

    exp_name, setup, _ = key.split("/")
    exp = EXPERIMENTS[exp_name]
    target = folder / path
    frames: list[np.ndarray] = []

    def frame(task, outcome: str | None = None) -> None:
        title = f"{key}: gap {gap}, " + (outcome or f"step {task.n_steps}")
        frames.append(render_assembly(task.asm, title=title, dpi=dpi))

    if exp.setups[setup].get("marl"):
        parallel = span_parallel_v0.parallel_env(**json.loads((target / MARL_MANIFEST).read_text())["env_kwargs"])
        policy = load_marl_policy(target, parallel)

        def predict(observations):
            frame(parallel.task)
            return policy.predict(observations, deterministic=True)

        last = parallel_episode(parallel, predict, gap, seed=0)
        task = parallel.task
    else:
        algo, env_name, _ = run_path_parts(path)
        model = algorithm_classes()[algo].load(target / f"{env_name}.zip", device="cpu")
        env: Any = gym.make(exp.env_id, **setup_env_kwargs(exp, setup))  # a SpanningEnv inside gymnasium's wrappers
        last = greedy_episode(model, env, gap, seed=0)
        env.reset(seed=0, options={"gap": gap})  # the env is deterministic given the gap: the same episode again
        task = env.unwrapped.task
        for action in last["actions"]:
            frame(task)
            env.step(action)
    outcome = "bridged" if last["is_success"] else str(last["termination"])
    frame(task, f"{outcome} after {task.n_steps} steps, {last['n_blocks']} blocks")
    return frames


@error_boundary("python -m sb3_span.zoo.trained_agents")
def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m sb3_span.zoo.trained_agents",
        description=(
            f"maintain the shipped agents: shrink KEY... rewrites SACD agents acting-only; gif [KEY...] writes "
            f"each agent's {REPLAY_GIF} (every agent without KEY)"
        ),
    )
    p.add_argument("command", choices=["shrink", "gif"])
    p.add_argument("keys", nargs="*", metavar="KEY", help="index keys, e.g. exp2/sacd/seed0")
    p.add_argument("-f", "--folder", type=Path, default=TRAINED_AGENTS)
    args = p.parse_args(argv)
    index = check_trained_agents_folder(args.folder)
    unknown = [k for k in args.keys if k not in index]
    if unknown:
        p.error(f"{unknown[0]!r} is not a shipped agent of {args.folder}; shipped: {', '.join(sorted(index))}")
    if args.command == "shrink":
        if not args.keys:
            p.error("shrink needs the KEY of at least one agent")
        for key in args.keys:
            before, after = shrink_to_acting_only(key, args.folder)
            print(f"{key}: {before / 1e6:.2f} MB -> {after / 1e6:.2f} MB", flush=True)
        return 0
    for key in args.keys or sorted(index):
        gif = write_replay_gif(key, args.folder)
        print(f"{key}: {gif} ({gif.stat().st_size / 1e3:.0f} kB)", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
