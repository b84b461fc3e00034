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

import io
import json
import os
import shutil
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from sb3_span.envs.cli_errors import error_boundary
from sb3_span.envs.constants import PARALLEL_ENV as MARL_ENV
from sb3_span.zoo.algos import HYPERPARAMS_DIR
from sb3_span.zoo.experiments import EXPERIMENTS, TRAINED_AGENTS, History, logged_history, run_folders
from sb3_span.zoo.run_folders import MARL_MANIFEST

INDEX = "index.json"
#: Each agent folder's replay (issue #31: rl-zoo's Hub layout has one): the greedy design of one gap, step by step.
REPLAY_GIF = "replay.gif"
#: Its resolution (the env's picture at this many dots per inch: a few hundred pixels wide, some 10-100 kB a GIF)
#: and the time each frame shows, the last (the finished design) longest.
REPLAY_DPI, REPLAY_STEP_MS, REPLAY_END_MS = 40, 400, 2500
#: Optimiser entries of an SB3 zip: their per-parameter states (Adam moments) are dropped, param groups kept.
_OPTIMISER_SUFFIX = "optimizer.pth"
#: The policy's weights in an SB3 zip.
_POLICY_ENTRY = "policy.pth"
#: The checkout the hyperparameter files lie in (records of runs name them by absolute path).
PROJECT_ROOT = HYPERPARAMS_DIR.parent.parent


def policy_only(model_zip: Path, target: Path, acting_only: bool = False) -> None:
    """Write ``model_zip`` to ``target`` with every optimiser's state emptied (a fresh optimiser on load).

    With ``acting_only`` (SACD), the critics and their target leave the policy's weights too and the critic
    optimiser's state goes: ``SACD.load`` then gives a model that predicts but refuses to learn.
    """
    import torch as th

    from sb3_span.sacd.sacd import acting_only_policy_state

    target.parent.mkdir(parents=True, exist_ok=True)
    partial = target.with_suffix(".partial.zip")
    with zipfile.ZipFile(model_zip) as src, zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename.endswith(_OPTIMISER_SUFFIX):
                state = th.load(io.BytesIO(data), map_location="cpu", weights_only=True)
                data = _torch_bytes({"state": {}, "param_groups": state["param_groups"]})
            elif acting_only and item.filename == _POLICY_ENTRY:
                data = _torch_bytes(acting_only_policy_state(th.load(io.BytesIO(data), map_location="cpu", weights_only=True)))
            dst.writestr(item.filename, data)
    partial.replace(target)  # never a half-written agent under its final name


def _torch_bytes(obj: Any) -> bytes:
    import torch as th

    buffer = io.BytesIO()
    th.save(obj, buffer)
    return buffer.getvalue()


def relative_to_project(text: str) -> str:
    """``text`` with the checkout's absolute path taken out of every path below it (shipped records are relative
    to the project root, so that they read the same on every machine)."""
    return text.replace(f"{PROJECT_ROOT}{os.sep}", "").replace(str(PROJECT_ROOT), ".")


def _read_index(folder: Path) -> dict[str, Any]:
    path = folder / INDEX
    return json.loads(path.read_text()) if path.exists() else {}


def _free_id(folder: Path, algo: str, env_name: str, taken: set[str]) -> str:
    k = 1
    while (folder / algo / f"{env_name}_{k}").exists() or f"{algo}/{env_name}_{k}" in taken:
        k += 1
    return f"{algo}/{env_name}_{k}"


def export_agents(exp_name: str, setups: list[str], seeds: list[int], log_folder: Path, folder: Path) -> list[str]:
    """Ship the final model(s) of every finished (setup, seed) of ``log_folder`` into ``folder``.

    A centralised run ships as rl-zoo's ``<algo>/<env>_<k>/<env>.zip`` with its records; a decentralised one
    as ``<algo>/span_parallel_v0_<k>/`` with every model of the run (``arm_0.zip``, ``arm_1.zip`` or the one
    shared ``span_parallel_v0.zip``), its ``marl.json`` and, if any, ``evaluations.json``. An agent already
    in the index keeps its folder (it is overwritten). :return: the folders written.
    """
    exp = EXPERIMENTS[exp_name]
    index = _read_index(folder)
    runs = []
    for name in setups:  # every run checked before anything is written: a refused export leaves no folder
        for seed in seeds:
            history = logged_history(exp, name, seed, log_folder)
            if history is None or not history.finished:
                raise ValueError(f"{exp_name} {name} seed {seed} has no finished run in {log_folder}: train it first")
            runs.append((name, seed, history))
    written = []
    for name, seed, history in runs:
        setup = exp.setups[name]
        key = f"{exp_name}/{name}/seed{seed}"
        env_name = MARL_ENV if setup.get("marl") else exp.env_id
        path = index.get(key, {}).get("path") or _free_id(folder, setup["algo"], env_name, {v["path"] for v in index.values()})
        target = folder / path
        acting_only = setup["algo"] == "sacd"
        if setup.get("marl"):
            _copy_marl_run(run_folders(log_folder / name / f"seed{seed}", setup["algo"], env_name)[-1], target, acting_only)
        else:  # the final model, or the checkpoint of a checkpoint setup (rl-zoo's records lie beside both)
            _copy_run(history.model, history.model.parent, env_name, target, acting_only)
        _write_history(target, history.episodes)
        index[key] = {
            "path": path,
            "steps": history.steps,
            "wall_s": history.wall_s,
            "commands": [relative_to_project(command) for command in history.commands],
        }
        written.append(path)
    _write_index(folder, index)
    return written


def _copy_run(model: Path, run: Path, env_name: str, target: Path, acting_only: bool) -> None:
    policy_only(model, target / f"{env_name}.zip", acting_only)
    (target / env_name).mkdir(parents=True, exist_ok=True)
    for record in ("config.yml", "args.yml"):
        text = (run / env_name / record).read_text()
        (target / env_name / record).write_text(relative_to_project(text))


def _copy_marl_run(run: Path, target: Path, acting_only: bool) -> None:
    target.mkdir(parents=True, exist_ok=True)
    for model in sorted(run.glob("*.zip")):
        policy_only(model, target / model.name, acting_only)
    for record in ("episodes.json", "evaluations.json", MARL_MANIFEST):  # the manifest last: a complete run
        if (run / record).exists():
            shutil.copyfile(run / record, target / record)


def _write_history(target: Path, episodes: np.ndarray) -> None:
    np.savetxt(target / "history.csv", episodes, fmt="%d", delimiter=",", header="steps,gap,success", comments="")


def _write_index(folder: Path, index: dict[str, Any]) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    tmp = folder / (INDEX + ".tmp")
    tmp.write_text(json.dumps(dict(sorted(index.items())), indent=1) + "\n")
    tmp.replace(folder / INDEX)


def run_path_parts(path: str) -> tuple[str, str, int]:
    """``(algo, env, k)`` of an index path ``<algo>/<env>_<k>`` (rl-zoo's run folder of an agent)."""
    algo, run = path.split("/", 1)
    env, k = run.rsplit("_", 1)
    return algo, env, int(k)


def shipped_model(key: str, folder: Path = TRAINED_AGENTS) -> Path:
    """The model file of the shipped agent ``<experiment>/<setup>/seed<k>`` (a key of the trained-agents index)."""
    index = _read_index(folder)
    if key not in index:
        raise ValueError(f"{key!r} is not a shipped agent of {folder}; shipped: {', '.join(sorted(index)) or 'none'}")
    path = index[key]["path"]
    return folder / path / f"{run_path_parts(path)[1]}.zip"


def check_trained_agents_folder(folder: Path) -> dict[str, Any]:
    """The index of a trained-agents folder; a folder without one is named (ValueError)."""
    index = _read_index(folder)
    if not index:
        raise ValueError(
            f"{folder} is not a trained-agents folder (no {INDEX} in it; such a folder is written by "
            "sb3-span-experiment --export-agents)"
        )
    return index


def find_shipped(setup: str, seed: int, folder: Path = TRAINED_AGENTS) -> tuple[str, str]:
    """``(index key, folder path)`` of the agent of ``folder`` named by what it is: its setup (``SETUP`` or
    ``EXP/SETUP``, e.g. ``exp2/sacd_explore``) and its training seed. A bare setup name must be unique."""
    index = check_trained_agents_folder(folder)
    exp_name, _, name = setup.rpartition("/")
    runs = [key.split("/") for key in index]
    matches = [f"{e}/{n}/{s}" for e, n, s in runs if n == name and s == f"seed{seed}" and exp_name in ("", e)]
    if len(matches) > 1:
        raise ValueError(
            f"--setup {setup!r} --seed {seed} names {len(matches)} shipped agents ({', '.join(matches)}); "
            f"name the experiment, e.g. {matches[0].rsplit('/', 1)[0]}"
        )
    if not matches:
        shipped: dict[str, list[str]] = {}
        for e, n, s in runs:
            shipped.setdefault(f"{e}/{n}", []).append(s[len("seed") :])
        allowed = "; ".join(f"{k} (seeds {', '.join(sorted(v, key=int))})" for k, v in sorted(shipped.items()))
        raise ValueError(f"no shipped agent --setup {setup!r} --seed {seed} in {folder}; shipped: {allowed}")
    return matches[0], index[matches[0]]["path"]


def shipped_history(folder: Path, exp_name: str, setup_name: str, seed: int) -> History | None:
    """The :class:`~sb3_span.zoo.experiments.History` of a shipped agent, or None when the index lacks it."""
    entry = _read_index(folder).get(f"{exp_name}/{setup_name}/seed{seed}")
    if entry is None:
        return None
    target = folder / entry["path"]
    env_name = run_path_parts(entry["path"])[1]
    episodes = np.loadtxt(target / "history.csv", delimiter=",", skiprows=1, ndmin=2)
    model = target if env_name == MARL_ENV else target / f"{env_name}.zip"  # a decentralised run is its folder
    return History(
        setup_name, seed, model, int(entry["steps"]), True, episodes, float(entry["wall_s"]), list(entry.get("commands", []))
    )


def shrink_to_acting_only(key: str, folder: Path = TRAINED_AGENTS) -> tuple[int, int]:
    """Rewrite the shipped SACD agent ``key`` acting-only in place (agents shipped before issue #31 carry their
    critics), once its greedy design of every gap of its experiment is checked to be the same, action for action,
    as the full model's. A decentralised run has every model of its folder rewritten, its greedy joint actions
    checked gap by gap in its own env (:func:`_shrink_decentralised`). :return: the zips' bytes before and after."""
    import gymnasium as gym

    from sb3_span.common.evaluation import greedy_episode
    from sb3_span.sacd import SACD
    from sb3_span.zoo.experiments import setup_env_kwargs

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
    from sb3_span.envs import span_parallel_v0
    from sb3_span.zoo.marl import load_marl_policy

    run = folder / _read_index(folder)[key]["path"]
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
    import torch as th

    from sb3_span.sacd.sacd import CRITIC_PREFIXES

    with zipfile.ZipFile(model_zip) as z:
        if _POLICY_ENTRY not in z.namelist():
            return False
        state = th.load(io.BytesIO(z.read(_POLICY_ENTRY)), map_location="cpu", weights_only=True)
    return not any(name.startswith(CRITIC_PREFIXES) for name in state)


def _parallel_actions(policy, env, gap: int) -> list[dict[str, int]]:
    """The greedy joint actions of ``policy`` (a decentralised run's) in one episode of ``gap``."""
    from sb3_span.common.evaluation import parallel_episode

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
    import imageio.v3 as iio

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
    from sb3_span.envs.render import render_assembly

    exp_name, setup, _ = key.split("/")
    exp = EXPERIMENTS[exp_name]
    target = folder / path
    frames: list[np.ndarray] = []

    def frame(task, outcome: str | None = None) -> None:
        title = f"{key}: gap {gap}, " + (outcome or f"step {task.n_steps}")
        frames.append(render_assembly(task.asm, title=title, dpi=dpi))

    if exp.setups[setup].get("marl"):
        from sb3_span.common.evaluation import parallel_episode
        from sb3_span.envs import span_parallel_v0
        from sb3_span.zoo.marl import load_marl_policy

        parallel = span_parallel_v0.parallel_env(**json.loads((target / MARL_MANIFEST).read_text())["env_kwargs"])
        policy = load_marl_policy(target, parallel)

        def predict(observations):
            frame(parallel.task)
            return policy.predict(observations, deterministic=True)

        last = parallel_episode(parallel, predict, gap, seed=0)
        task = parallel.task
    else:
        import gymnasium as gym

        from sb3_span.common.evaluation import greedy_episode
        from sb3_span.zoo.algos import algorithm_classes
        from sb3_span.zoo.experiments import setup_env_kwargs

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
    import argparse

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
