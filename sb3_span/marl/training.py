"""Decentralised training runs on the PettingZoo env, as ``sb3-span-train --marl`` makes them.

* :func:`train_independent` (the paper's setup): one model per arm with its own replay buffer
  (:class:`~sb3_span.marl.IndependentLearners`);
* :func:`train_shared`: one policy for both arms through :class:`~sb3_span.marl.PettingZooVecEnv` (any of
  our algorithms), with ``VecMonitor`` outside and SB3's ``learn()``;
* :func:`train_distil`: one policy for both arms distilled by DAgger from a centralised model
  (:class:`~sb3_span.marl.TeacherDistillation`).

Each saves its run in ``save`` (the models, then the ``marl.json`` manifest). Every mode logs the episode
tags of :class:`~sb3_span.common.episode_metrics.EpisodeMetrics`, the Gymnasium runs' tags: ``shared``
through :class:`~sb3_span.common.callbacks.SpanMetricsCallback`, ``independent`` and ``distil`` through
:class:`TeamMetrics`, the callback of their own loops. The command line (argument parsing, rl-zoo's
hyperparameter files and callbacks) is :mod:`sb3_span.zoo.marl`'s.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import configure
from stable_baselines3.common.vec_env import VecMonitor

from sb3_span.common.callbacks import SpanMetricsCallback
from sb3_span.common.episode_metrics import EpisodeMetrics
from sb3_span.envs.constants import OBS_KEY, PARALLEL_ENV
from sb3_span.marl.distillation import CentralisedTeacher, TeacherDistillation, copy_shared_layers
from sb3_span.marl.independent import AgentSpaceEnv, IndependentLearners, write_manifest
from sb3_span.marl.vec_env import PettingZooVecEnv

#: ``episodes.json``: one row per training episode of ``independent`` and ``distil`` (their monitor file).
EPISODES_FILE = "episodes.json"
#: Episodes between two writes of the team metrics.
DUMP_EVERY = 50


class TeamMetrics:
    """The team's episode metrics of a runner's own loop (``callback(runner, infos)`` when an episode ends):
    the tags of :class:`~sb3_span.common.episode_metrics.EpisodeMetrics`, written every :data:`DUMP_EVERY`
    episodes to TensorBoard in ``<folder>/<run_name>/team`` (and to stdout with ``verbose``), and the rows of
    ``episodes.json`` in :attr:`episodes`.

    Every arm ends the episode with the same info (the team's outcome, a collision included): it is counted
    once, from ``arm_0``'s.
    """

    def __init__(self, folder: str | None, verbose: int, run_name: str = "IndependentSACD") -> None:
        formats = (["stdout"] if verbose else []) + (["tensorboard"] if folder else [])
        self.logger = configure(str(Path(folder) / run_name / "team") if folder else None, formats)
        self.metrics = EpisodeMetrics()
        self.episodes: list[dict[str, Any]] = []  # saved as episodes.json (the monitor file of this runner)
        self._last_end = 0  # the runner's steps at the end of the previous episode

    def __call__(self, runner: Any, infos: dict[str, dict]) -> None:
        info = infos["arm_0"]
        self.episodes.append(
            {
                "steps": runner.num_timesteps,
                "gap": info["gap"],
                "success": bool(info["is_success"]),
                "termination": info["termination"],
                "blocks": info["n_blocks"],
            }
        )
        self.metrics.add(info, self.logger, length=runner.num_timesteps - self._last_end)
        self._last_end = runner.num_timesteps
        if runner.episodes % DUMP_EVERY == 0:
            self.logger.dump(runner.num_timesteps)

    def save_episodes(self, folder: Path) -> None:
        (folder / EPISODES_FILE).write_text(json.dumps(self.episodes))


def train_independent(
    algo_class: Any,
    hp: dict[str, Any],
    make_env: Callable[[], Any],
    n_timesteps: int,
    save: Path,
    manifest: dict[str, Any],
    *,
    seed: int = 0,
    device: str = "auto",
    tensorboard_log: str | None = None,
    verbose: int = 1,
) -> IndependentLearners:
    """One ``algo_class`` model per arm (``hp``: its keyword arguments, ``policy`` among them), trained side by
    side for ``n_timesteps`` joint steps; saves the models, ``episodes.json`` and the manifest in ``save``."""
    hp = dict(hp)
    policy = hp.pop("policy", "MultiInputPolicy")
    hp.pop("n_envs", None)
    metrics = TeamMetrics(tensorboard_log, verbose)
    runner = IndependentLearners(
        make_env(),
        lambda agent, env: algo_class(policy, env, seed=seed, device=device, verbose=0, **hp),
        callback=metrics,
    )
    runner.learn(n_timesteps, seed=seed, tensorboard_log=tensorboard_log)
    save.mkdir(parents=True, exist_ok=True)
    metrics.save_episodes(save)
    runner.save(save, **manifest)
    return runner


def train_shared(
    algo_class: Any,
    hp: dict[str, Any],
    make_env: Callable[[], Any],
    n_timesteps: int,
    save: Path,
    manifest: dict[str, Any],
    *,
    seed: int = 0,
    device: str = "auto",
    tensorboard_log: str | None = None,
    verbose: int = 1,
    callbacks: Sequence[BaseCallback] = (),
) -> Any:
    """One ``algo_class`` policy for both arms (``hp["n_envs"]`` copies of the game), trained by its own
    ``learn()`` with :class:`~sb3_span.common.callbacks.SpanMetricsCallback` and ``callbacks``; saves the
    model (``span_parallel_v0.zip``), the VecMonitor file and the manifest in ``save``."""
    hp = dict(hp)
    policy = hp.pop("policy", "MultiInputPolicy")
    n_envs = int(hp.pop("n_envs", 1))
    venv = VecMonitor(PettingZooVecEnv(make_env, n_copies=n_envs), str(save / "monitor"), info_keywords=("is_success", "gap"))
    save.mkdir(parents=True, exist_ok=True)
    model = algo_class(policy, venv, seed=seed, device=device, verbose=verbose, tensorboard_log=tensorboard_log, **hp)
    model.learn(
        n_timesteps, callback=[SpanMetricsCallback(image_freq=0), *callbacks], tb_log_name=f"Shared{type(model).__name__}"
    )
    model.save(save / f"{PARALLEL_ENV}.zip")
    write_manifest(save, {"mode": "shared", **manifest})
    return model


def train_distil(
    algo_class: Any,
    hp: dict[str, Any],
    make_env: Callable[[], Any],
    n_timesteps: int,
    save: Path,
    manifest: dict[str, Any],
    *,
    teacher: str | Path,
    seed: int = 0,
    device: str = "auto",
    tensorboard_log: str | None = None,
    verbose: int = 1,
) -> TeacherDistillation:
    """A student of ``algo_class`` with the architecture of the centralised model ``teacher`` (a .zip of the
    same task), distilled by DAgger for ``n_timesteps`` joint steps (``hp``: the
    :class:`~sb3_span.marl.TeacherDistillation` settings and ``init_from_teacher``); saves the student,
    ``episodes.json``, ``evaluations.json`` and the manifest in ``save``.

    :raises ValueError: a teacher whose observations are not this task's
    """
    env = make_env()
    teacher_model = algo_class.load(teacher, device=device)
    if teacher_model.observation_space[OBS_KEY] != env.observation_space("arm_0")[OBS_KEY]:
        raise ValueError(
            f"--teacher {teacher}: its observations {teacher_model.observation_space[OBS_KEY]} are not this "
            f"task's {env.observation_space('arm_0')[OBS_KEY]}; train it on the Gymnasium env of the same task"
        )
    # The student has the teacher's architecture, for one arm's actions (its placements + keep holding)
    student = algo_class(
        "MultiInputPolicy",
        AgentSpaceEnv(env.observation_space("arm_0"), env.action_space("arm_0")),
        policy_kwargs=teacher_model.policy_kwargs,
        seed=seed,
        device=device,
        buffer_size=1,
        learning_starts=0,
        verbose=0,
    )
    hp = dict(hp)
    init = hp.pop("init_from_teacher", False)  # the documented default (docs/decentralised.md, distil.yml)
    if not isinstance(init, bool):
        raise ValueError(f"init_from_teacher={init!r} must be True or False")
    if init:
        copy_shared_layers(teacher_model, student)
    metrics = TeamMetrics(tensorboard_log, verbose, run_name="DistilledSACD")
    runner = TeacherDistillation(env, student, CentralisedTeacher(teacher_model, env.task.n_sub), callback=metrics, **hp)
    th.manual_seed(seed)
    runner.learn(n_timesteps, seed=seed)
    save.mkdir(parents=True, exist_ok=True)
    metrics.save_episodes(save)
    runner.save(save, PARALLEL_ENV, teacher=str(teacher), **manifest)
    return runner
