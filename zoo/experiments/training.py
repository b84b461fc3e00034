"""Training an experiment: the ``sb3-span-train`` command of each (setup, seed), resumed from its newest
checkpoint, run here one after the other (:func:`train_all`) or as ``--jobs`` processes (:func:`train_parallel`;
:mod:`~sb3_span.zoo.experiments.cluster` runs the same commands on Ray).

A run counts as finished when its saved model has at least ``-n`` steps; a stopped run continues from its newest
checkpoint with ``sb3-span-train -i`` (model, replay buffer, step count) in a new rl-zoo run folder.
"""

from __future__ import annotations

import ctypes
import os
import shlex
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from sb3_span.zoo import train
from sb3_span.zoo.algos import HYPERPARAMS_DIR
from sb3_span.zoo.experiments.agents import shipped_model
from sb3_span.zoo.experiments.registry import Experiment, setup_env_name
from sb3_span.zoo.experiments.runs import run_status, set_aside_stale_run
from sb3_span.zoo.run_folders import saved_steps

#: the module whose ``--train-only`` command trains one (setup, seed) in its own process
HARNESS_MODULE = "sb3_span.zoo.experiments"


def train_command(
    exp: Experiment, setup_name: str, seed: int, steps: int, log_folder: Path, save_freq: int, resume_from: Path | None = None
) -> list[str]:
    """The ``sb3-span-train`` arguments of one (setup, seed); ``steps`` are the steps still to train."""
    setup = exp.setups[setup_name]
    argv = ["--algo", setup["algo"], "-n", str(steps), "--seed", str(seed), "-f", str(log_folder / setup_name / f"seed{seed}")]
    if setup.get("marl"):
        argv = ["--marl", setup["marl"], *argv, "--verbose", "0"]
        if "teacher" in setup:
            argv += ["--teacher", os.path.relpath(shipped_model(setup["teacher"].format(seed=seed)))]
    else:
        argv += [
            "--env",
            exp.env_id,
            "--eval-freq",
            "-1",
            "--save-freq",
            str(save_freq),
            "--num-threads",
            "1",
            "--log-interval",
            "-1",
        ]
    if "conf" in setup:
        argv += ["-conf", str(HYPERPARAMS_DIR / setup["conf"])]
    if exp.env_kwargs:
        argv += ["--env-kwargs", *(f"{k}:{v!r}".replace(" ", "") for k, v in exp.env_kwargs.items())]
    if setup.get("params"):
        argv += ["-params", *setup["params"]]
    if resume_from is not None:
        argv += ["-i", str(resume_from)]
    return argv


def train_all(exp: Experiment, setups: list[str], seeds: list[int], steps: int, log_folder: Path, save_freq: int) -> int:

    for name in setups:
        setup = exp.setups[name]
        if "checkpoint_of" in setup:
            print(
                f"== {name}: the {setup['checkpoint_of'][1]}-step checkpoints of {setup['checkpoint_of'][0]}, "
                "trained with it ==",
                flush=True,
            )
            continue
        for seed in seeds:
            seed_dir = log_folder / name / f"seed{seed}"
            set_aside_stale_run(seed_dir, setup["algo"], setup_env_name(exp, setup), bool(setup.get("marl")))
            done, final, checkpoint = run_status(seed_dir, setup["algo"], setup_env_name(exp, setup), bool(setup.get("marl")))
            if final is not None and (done >= steps or setup.get("marl")):
                print(f"== {name} seed {seed}: finished ({done} steps) ==", flush=True)
                continue
            if final is not None and checkpoint is None:
                raise SystemExit(
                    f"{seed_dir}: the saved model has {done} < {steps} steps and no checkpoint to continue "
                    "from; continue it by hand with sb3-span-train -i, or delete the folder"
                )
            if checkpoint is not None:
                # a stopped run (final model saved on Ctrl-C, or none) continues from its newest checkpoint: only
                # a checkpoint has the replay buffer of its step
                done = saved_steps(checkpoint)
            argv = train_command(exp, name, seed, steps - done, log_folder, save_freq, checkpoint)
            print(f"== {name} seed {seed}: sb3-span-train {shlex.join(argv)} ==", flush=True)
            seed_dir.mkdir(parents=True, exist_ok=True)
            with open(seed_dir / "commands.txt", "a") as fh:
                fh.write("sb3-span-train " + shlex.join(argv) + "\n")
            start = time.time()
            rc = train.main(argv)
            if rc:
                return rc
            with open(seed_dir / "train_wall.txt", "a") as fh:
                fh.write(f"{time.time() - start:.1f}\n")
    return 0


def seed_command(exp_name: str, setup: str, seed: int, steps: int, save_freq: int, log_folder: Path) -> list[str]:
    """The ``sb3-span-experiment --train-only`` command of one (setup, seed): resumable, one torch thread."""
    return [
        sys.executable,
        "-m",
        HARNESS_MODULE,
        exp_name,
        "--setups",
        setup,
        "--seeds",
        str(seed),
        "-n",
        str(steps),
        "--save-freq",
        str(save_freq),
        "-f",
        str(log_folder),
        "--jobs",
        "1",
        "--train-only",
    ]


def _die_with_parent() -> None:
    """In the child, before exec: SIGKILL when the parent dies (Linux prctl PR_SET_PDEATHSIG)."""

    ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)


def run_logged(cmd: list[str], seed_dir: Path, cwd: str | None = None, die_with_parent: bool = False) -> int:
    """Run ``cmd`` with its output appended to ``<seed_dir>/train.log``; ``die_with_parent``: the command is
    killed when this process dies (Linux), so a killed cluster worker leaves no orphan training behind."""

    seed_dir.mkdir(parents=True, exist_ok=True)
    preexec = _die_with_parent if die_with_parent and sys.platform.startswith("linux") else None
    with open(seed_dir / "train.log", "a") as log:
        return subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, cwd=cwd, preexec_fn=preexec).returncode


def train_parallel(
    exp_name: str, setups: list[str], seeds: list[int], steps: int, log_folder: Path, save_freq: int, jobs: int
) -> int:
    """Train every (setup, seed) as its own ``sb3-span-experiment --train-only`` process, ``jobs`` at a time.

    Each process is resumable as a sequential run is (it continues from its newest checkpoint) and writes its
    output to ``<log-folder>/<setup>/seed<k>/train.log``. :return: 0, or the first non-zero exit status.
    """

    def one(pair: tuple[str, int]) -> int:
        name, seed = pair
        seed_dir = log_folder / name / f"seed{seed}"
        print(f"== {name} seed {seed}: started, output in {seed_dir / 'train.log'} ==", flush=True)
        rc = run_logged(seed_command(exp_name, name, seed, steps, save_freq, log_folder), seed_dir)
        print(f"== {name} seed {seed}: {'done' if rc == 0 else f'exit status {rc}'} ==", flush=True)
        return rc

    pairs = [(name, seed) for name in setups for seed in seeds]
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        codes = list(pool.map(one, pairs))
    return next((rc for rc in codes if rc), 0)
