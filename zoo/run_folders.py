"""rl-zoo run folders on disk: checkpoint names, step counts, continued runs and their joined episodes.

A run folder is ``<log-folder>/<algo>/<env>_<id>/`` as rl-zoo writes it: Monitor files, checkpoints
``rl_model_<N>_steps.zip``, the final ``<env>.zip`` and ``<env>/args.yml`` (whose ``trained_agent`` names
the model a run continued from, ``sb3-span-train -i``). Reads only numpy, pandas and zip files (no torch).
"""

from __future__ import annotations

import json
import re
import zipfile
from pathlib import Path

import numpy as np
from stable_baselines3.common.monitor import LoadMonitorResultsError, load_results

#: File name of a checkpoint (``CheckpointCallback``'s default prefix); group 1 is its step count.
CHECKPOINT = re.compile(r"rl_model_(\d+)_steps\.zip$")
#: Glob of every checkpoint model of a run folder (rl-zoo's CheckpointCallback names).
CHECKPOINT_GLOB = "rl_model_*_steps.zip"
#: Manifest of a decentralised run folder, written last (``sb3_span.marl.independent.MANIFEST``, named here
#: again because this module stays torch-free).
MARL_MANIFEST = "marl.json"


def checkpoint_name(steps: int) -> str:
    """:return: the file name of the checkpoint model at ``steps``."""
    return f"rl_model_{steps}_steps.zip"


_TRAINED_AGENT = re.compile(r"- - trained_agent\n\s*- (.*)\n")


def load_episodes(run_dir: Path, offset: int = 0) -> np.ndarray:
    """Episodes of all monitor files of a run as rows (steps, gap, success, wall time), sorted by wall time;
    ``offset`` is the step count the run started at (a continued run's checkpoint). Episodes that began from a
    partial design (a ``start_steps`` column above 0, restarts) count for the steps only."""
    try:
        df = load_results(str(run_dir))  # every monitor file, sorted by time, t from the earliest file's start
    except LoadMonitorResultsError:
        raise ValueError(f"no *.monitor.csv in {run_dir}") from None
    missing = {"is_success", "gap"} - set(df.columns)
    if missing:
        raise ValueError(
            f"the monitor files of {run_dir} lack the columns {sorted(missing)}; train with "
            "monitor_kwargs: dict(info_keywords=('is_success', 'gap')) (our hyperparameter files do)"
        )
    steps = df["l"].cumsum().to_numpy() + offset
    rows = np.stack([steps, df["gap"].to_numpy(), df["is_success"].astype(float).to_numpy(), df["t"].to_numpy()], axis=1)
    if "start_steps" in df.columns:  # episodes that began from a partial design (restarts) are no success from scratch
        rows = rows[df["start_steps"].to_numpy() == 0]
    return rows


def load_marl_episodes(run_dir: Path) -> np.ndarray:
    """Episodes of a decentralised (``span_parallel_v0``) run as rows (steps, gap, success), steps counted in
    joint env steps: the runner's ``episodes.json`` (``--marl independent`` and ``distil``), else the VecMonitor
    file of a ``shared`` run, which has one row per arm of every game (the first of each pair is kept)."""
    path = run_dir / "episodes.json"
    if path.exists():
        data = json.loads(path.read_text())
        return np.array([[e["steps"], e["gap"], e["success"]] for e in data], dtype=float).reshape(-1, 3)
    try:
        df = load_results(str(run_dir)).iloc[::2]  # arm_0's row of each game (arm_1's follows it)
    except LoadMonitorResultsError:
        raise ValueError(f"{run_dir} holds neither episodes.json nor a monitor file: not a decentralised run") from None
    return np.stack([df["l"].cumsum().to_numpy(), df["gap"].to_numpy(), df["is_success"].astype(float).to_numpy()], axis=1)


def continued_from(run_dir: Path) -> tuple[str, int] | None:
    """For a run trained with ``-i MODEL`` (rl-zoo's ``args.yml`` records it): the name of MODEL's run folder and
    the step count MODEL holds (its checkpoint number, else read from the zip); None for a run from scratch."""
    args = run_dir / run_dir.name.rsplit("_", 1)[0] / "args.yml"
    match = _TRAINED_AGENT.search(args.read_text()) if args.exists() else None
    agent = match.group(1).strip().strip("'\"") if match else ""
    if not agent:
        return None
    model = Path(agent)
    checkpoint = CHECKPOINT.search(model.name)
    if checkpoint:
        return model.parent.name, int(checkpoint.group(1))
    if not model.exists():
        raise ValueError(f"{run_dir} continued from {model}, which is gone: its step count is unknown")
    return model.parent.name, saved_steps(model)


def run_chains(runs: list[Path]) -> list[list[tuple[Path, int]]]:
    """Group run folders into histories: a run continued from a checkpoint of another of ``runs`` follows it.

    :return: one list per history, oldest first, of (run folder, step count it started at)
    """
    by_name = {run.name: run for run in runs}
    chains: list[list[tuple[Path, int]]] = []
    chain_of: dict[str, list[tuple[Path, int]]] = {}
    for run in sorted(runs, key=lambda r: int(r.name.rsplit("_", 1)[1])):
        origin = continued_from(run)
        offset = origin[1] if origin else 0
        if origin and origin[0] in chain_of:
            chain_of[origin[0]].append((run, offset))
            chain_of[run.name] = chain_of[origin[0]]
            continue
        if origin and origin[0] in by_name:  # continued from a later folder: not a history we can draw
            raise ValueError(f"{run} continued from {origin[0]}, a run folder with a higher number")
        chains.append([(run, offset)])
        chain_of[run.name] = chains[-1]
    return chains


def chain_episodes(chain: list[tuple[Path, int]], upto: int | None = None) -> tuple[np.ndarray, list[float]]:
    """Episodes of one history and the wall time each of its folders trained.

    :param upto: drop the episodes after this step too (a checkpoint being evaluated)
    :return: rows (steps, gap, success, wall time) with each folder's episodes after the next one's start
        dropped (they were trained over again), and per folder the Monitor time of its last episode (all of it,
        the time past the next folder's start included: it was spent all the same)
    """
    parts = [load_episodes(run, offset) for run, offset in chain]
    walls = [float(part[:, 3].max()) if len(part) else 0.0 for part in parts]
    for i in range(len(parts) - 1):
        parts[i] = parts[i][parts[i][:, 0] <= chain[i + 1][1]]
    if upto is not None:
        parts[-1] = parts[-1][parts[-1][:, 0] <= upto]
        walls[-1] = float(parts[-1][:, 3].max()) if len(parts[-1]) else 0.0
    return np.concatenate(parts), walls


def saved_steps(model_zip: Path) -> int:
    """``num_timesteps`` stored in an SB3 model zip (read from its ``data`` entry, without loading torch)."""
    with zipfile.ZipFile(model_zip) as zf:
        return int(json.loads(zf.read("data"))["num_timesteps"])
