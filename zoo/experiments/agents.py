"""The shipped agents' index and their export from an experiment log folder (rl-baselines3-zoo's
``rl-trained-agents`` layout; the layout is described in :mod:`sb3_span.zoo.trained_agents`).

``index.json`` maps each experiment run ``<experiment>/<setup>/seed<k>`` to its folder with its step count, wall
time and commands, so that ``sb3-span-experiment ... --report-only --agents <folder>`` regenerates the tables and
curves from the shipped agents (:func:`shipped_history`).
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
import torch as th

from sb3_span.envs.constants import PARALLEL_ENV as MARL_ENV
from sb3_span.sacd.acting_only import acting_only_policy_state
from sb3_span.zoo.algos import HYPERPARAMS_DIR
from sb3_span.zoo.experiments.registry import EXPERIMENTS, TRAINED_AGENTS
from sb3_span.zoo.experiments.runs import History, logged_history, run_folders
from sb3_span.zoo.run_folders import MARL_MANIFEST

INDEX = "index.json"
#: Optimiser entries of an SB3 zip: their per-parameter states (Adam moments) are dropped, param groups kept.
_OPTIMISER_SUFFIX = "optimizer.pth"
#: The policy's weights in an SB3 zip.
POLICY_ENTRY = "policy.pth"
#: The checkout the hyperparameter files lie in (records of runs name them by absolute path).
PROJECT_ROOT = HYPERPARAMS_DIR.parent.parent


def policy_only(model_zip: Path, target: Path, acting_only: bool = False) -> None:
    """Write ``model_zip`` to ``target`` with every optimiser's state emptied (a fresh optimiser on load).

    With ``acting_only`` (SACD), the critics and their target leave the policy's weights too and the critic
    optimiser's state goes: ``SACD.load`` then gives a model that predicts but refuses to learn.
    """

    target.parent.mkdir(parents=True, exist_ok=True)
    partial = target.with_suffix(".partial.zip")
    with zipfile.ZipFile(model_zip) as src, zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename.endswith(_OPTIMISER_SUFFIX):
                state = th.load(io.BytesIO(data), map_location="cpu", weights_only=True)
                data = _torch_bytes({"state": {}, "param_groups": state["param_groups"]})
            elif acting_only and item.filename == POLICY_ENTRY:
                data = _torch_bytes(acting_only_policy_state(th.load(io.BytesIO(data), map_location="cpu", weights_only=True)))
            dst.writestr(item.filename, data)
    partial.replace(target)  # never a half-written agent under its final name


def _torch_bytes(obj: Any) -> bytes:

    buffer = io.BytesIO()
    th.save(obj, buffer)
    return buffer.getvalue()


def relative_to_project(text: str) -> str:
    """``text`` with the checkout's absolute path taken out of every path below it (shipped records are relative
    to the project root, so that they read the same on every machine)."""
    return text.replace(f"{PROJECT_ROOT}{os.sep}", "").replace(str(PROJECT_ROOT), ".")


def read_index(folder: Path) -> dict[str, Any]:
    """The index of a trained-agents folder (empty when it has none)."""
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
    index = read_index(folder)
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
    index = read_index(folder)
    if key not in index:
        raise ValueError(f"{key!r} is not a shipped agent of {folder}; shipped: {', '.join(sorted(index)) or 'none'}")
    path = index[key]["path"]
    return folder / path / f"{run_path_parts(path)[1]}.zip"


def check_trained_agents_folder(folder: Path) -> dict[str, Any]:
    """The index of a trained-agents folder; a folder without one is named (ValueError)."""
    index = read_index(folder)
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
    entry = read_index(folder).get(f"{exp_name}/{setup_name}/seed{seed}")
    if entry is None:
        return None
    target = folder / entry["path"]
    env_name = run_path_parts(entry["path"])[1]
    episodes = np.loadtxt(target / "history.csv", delimiter=",", skiprows=1, ndmin=2)
    model = target if env_name == MARL_ENV else target / f"{env_name}.zip"  # a decentralised run is its folder
    return History(
        setup_name, seed, model, int(entry["steps"]), True, episodes, float(entry["wall_s"]), list(entry.get("commands", []))
    )
