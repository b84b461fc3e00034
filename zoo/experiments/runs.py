"""Runs on disk: the chained rl-zoo run folders of each (setup, seed) of an experiment log folder, their status
(steps, final model, newest checkpoint) and their :class:`History` (training episodes and cost).

Layout: ``<log-folder>/<setup>/seed<k>/`` is the rl-zoo log folder of one (setup, seed); a run that was stopped
continues from its newest checkpoint in a new rl-zoo run folder, and the history joins the chained folders.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sb3_span.zoo.experiments.registry import Experiment, setup_env_name
from sb3_span.zoo.run_folders import (
    CHECKPOINT,
    CHECKPOINT_GLOB,
    MARL_MANIFEST,
    chain_episodes,
    checkpoint_name,
    load_marl_episodes,
    run_chains,
    saved_steps,
)


def run_folders(seed_dir: Path, algo: str, env_name: str) -> list[Path]:
    """The chained rl-zoo run folders of one (setup, seed), oldest first."""
    base = seed_dir / algo
    found = [
        (int(d.name.rsplit("_", 1)[1]), d)
        for d in base.glob(f"{env_name}_*")
        if d.is_dir() and d.name.rsplit("_", 1)[1].isdigit()
    ]
    return [d for _, d in sorted(found)]


def _final_model(run: Path, env_name: str, marl: bool) -> Path | None:
    if marl:
        return run if (run / MARL_MANIFEST).exists() else None
    path = run / f"{env_name}.zip"
    return path if path.exists() else None


def _marl_steps(run: Path) -> int:
    """Joint steps of a finished decentralised run: its manifest's count, else its last episode's."""
    manifest = json.loads((run / MARL_MANIFEST).read_text())
    if "num_timesteps" in manifest:
        return int(manifest["num_timesteps"])
    episodes = load_marl_episodes(run)
    return int(episodes[-1, 0]) if len(episodes) else 0


def run_status(seed_dir: Path, algo: str, env_name: str, marl: bool) -> tuple[int, Path | None, Path | None]:
    """(steps, final model or None, newest checkpoint or None) of one (setup, seed).

    ``steps`` are those of the final model of the newest run folder when it has one (also a run stopped with
    Ctrl-C, which rl-zoo saves), else those of the newest checkpoint.
    """
    runs = run_folders(seed_dir, algo, env_name)
    if not runs:
        return 0, None, None
    checkpoints = [(int(m.group(1)), p) for r in runs for p in r.glob(CHECKPOINT_GLOB) if (m := CHECKPOINT.search(p.name))]
    newest = max(checkpoints)[1] if checkpoints else None
    final = _final_model(runs[-1], env_name, marl)
    if final is not None:
        return (_marl_steps(runs[-1]) if marl else saved_steps(final)), final, newest
    return (max(checkpoints)[0] if checkpoints else 0), None, newest


def set_aside_stale_run(seed_dir: Path, algo: str, env_name: str, marl: bool) -> None:
    """Rename the newest run folder when it holds neither a model nor a checkpoint (a run killed before its
    first checkpoint): nothing in it can be continued, and left in place its episodes would join the history
    of the run that starts over. The new name (``<env>_<N>.stale``) is one rl-zoo and the report skip."""
    runs = run_folders(seed_dir, algo, env_name)
    if not runs or marl:
        return
    newest = runs[-1]
    if _final_model(newest, env_name, marl) is None and not list(newest.glob(CHECKPOINT_GLOB)):
        target = newest.with_name(newest.name + ".stale")
        k = 1
        while target.exists():
            k += 1
            target = newest.with_name(f"{newest.name}.stale{k}")
        newest.rename(target)
        print(f"== {seed_dir}: {newest.name} has no model and no checkpoint; set aside as {target.name} ==", flush=True)


def joined_episodes(seed_dir: Path, algo: str, env_name: str, marl: bool, upto: int | None = None) -> tuple[np.ndarray, float]:
    """Episodes (steps, gap, success) of the chained runs of one (setup, seed) and their training wall time (s).

    A continued run starts at its checkpoint's step count: episodes the earlier folder logged after that
    checkpoint were trained over again and are dropped. ``upto`` (the step of the checkpoint being
    evaluated) drops the episodes after it too. The wall time is the harness's record of its
    ``sb3-span-train`` calls when there is one and ``upto`` is not given, else the Monitor's clock: all of
    every earlier folder, the last one up to its last episode kept.
    """
    runs = run_folders(seed_dir, algo, env_name)
    if marl:
        return load_marl_episodes(runs[-1]), _recorded_wall(seed_dir)
    chains = run_chains(runs)
    if len(chains) != 1:
        starts = [chain[0][0].name for chain in chains]
        raise ValueError(
            f"{seed_dir} holds {len(chains)} separate training histories (starting at {starts}); "
            "one (setup, seed) folder holds one run and its continuations (sb3-span-train -i)"
        )
    episodes, walls = chain_episodes(chains[0], upto)
    recorded = _recorded_wall(seed_dir, len(runs))
    return episodes[:, :3], (recorded if np.isfinite(recorded) and upto is None else float(sum(walls)))


def _recorded_wall(seed_dir: Path, n_runs: int | None = None) -> float:
    """Seconds the harness's ``sb3-span-train`` calls took (``train_wall.txt``); NaN without a record, or when
    the record does not cover all ``n_runs`` run folders (a run started by hand or killed)."""
    path = seed_dir / "train_wall.txt"
    values = [float(v) for v in path.read_text().split()] if path.exists() else []
    if not values or (n_runs is not None and len(values) != n_runs):
        return float("nan")
    return float(sum(values))


@dataclass
class History:
    """What the report needs of one trained (setup, seed): its newest model, training episodes and cost."""

    setup: str
    seed: int
    model: Path  #: the final model (decentralised: the run folder), else the newest checkpoint
    steps: int
    finished: bool
    episodes: np.ndarray  #: rows (steps, gap, success) of the training episodes, continued runs joined
    wall_s: float
    commands: list[str] = field(default_factory=list)


def logged_history(exp: Experiment, setup_name: str, seed: int, log_folder: Path) -> History | None:
    """The :class:`History` of one (setup, seed) in an experiment log folder; None before its first model."""
    setup = exp.setups[setup_name]
    if "checkpoint_of" in setup:
        return _checkpoint_history(exp, setup_name, seed, log_folder)
    marl, env_name = bool(setup.get("marl")), setup_env_name(exp, setup)
    seed_dir = log_folder / setup_name / f"seed{seed}"
    steps, final, checkpoint = run_status(seed_dir, setup["algo"], env_name, marl)
    model = final or checkpoint
    if model is None:
        return None
    episodes, wall = joined_episodes(seed_dir, setup["algo"], env_name, marl, None if final else steps)
    commands = seed_dir / "commands.txt"
    return History(
        setup_name,
        seed,
        model,
        steps,
        final is not None,
        episodes,
        wall,
        commands.read_text().splitlines() if commands.exists() else [],
    )


def _checkpoint_history(exp: Experiment, setup_name: str, seed: int, log_folder: Path) -> History | None:
    """The :class:`History` of a checkpoint setup: the source setup's run up to its ``rl_model_<N>_steps.zip``."""
    source, steps = exp.setups[setup_name]["checkpoint_of"]
    algo = exp.setups[source]["algo"]
    seed_dir = log_folder / source / f"seed{seed}"
    found = [p for r in run_folders(seed_dir, algo, exp.env_id) for p in r.glob(checkpoint_name(steps))]
    if not found:
        return None
    episodes, wall = joined_episodes(seed_dir, algo, exp.env_id, False, steps)
    commands = seed_dir / "commands.txt"
    note = f"# {setup_name}: the checkpoint {found[-1].name} of {source} seed {seed}"
    return History(
        setup_name,
        seed,
        found[-1],
        steps,
        True,
        episodes,
        wall,
        (commands.read_text().splitlines() if commands.exists() else []) + [note],
    )
