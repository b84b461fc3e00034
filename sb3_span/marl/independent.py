"""Independent learners: one off-policy model per arm, trained side by side on the PettingZoo env.

This is the paper's decentralised setup (section 3.2.2): each arm has its own SACD (policy, twin critics,
temperature and replay buffer); the arms are coupled only through the shared grid and the shared team
reward. SB3's ``learn()`` drives exactly one model, so :class:`IndependentLearners` runs the loop itself:
it steps the ParallelEnv, stores each arm's transition in that arm's buffer and calls each model's
``train()`` on its own schedule (``learning_starts``, ``train_freq``, ``gradient_steps``).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.logger import configure

from sb3_span.common.masking import masked_action
from sb3_span.envs.constants import MASK_KEY

MANIFEST = "marl.json"


def write_manifest(folder: Path, info: dict[str, Any]) -> None:
    """Write a decentralised run's ``marl.json`` under a temporary name, then rename it: call it after the
    models, so that the manifest appears only once everything it describes is on disk."""
    tmp = folder / (MANIFEST + ".tmp")
    tmp.write_text(json.dumps(info, indent=1))
    tmp.replace(folder / MANIFEST)


class AgentSpaceEnv(gym.Env):
    """A placeholder env with one agent's spaces: it lets an SB3 model be built for that agent."""

    def __init__(self, observation_space: gym.Space, action_space: gym.Space) -> None:
        self.observation_space, self.action_space = observation_space, action_space

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        return self.observation_space.sample(), {}

    def step(self, action):  # pragma: no cover - never stepped: the runner drives the ParallelEnv
        raise RuntimeError("AgentSpaceEnv only carries spaces; IndependentLearners steps the PettingZoo env")


class IndependentLearners:
    """One model per agent of a PettingZoo ParallelEnv, trained simultaneously.

    :param env: the ParallelEnv (e.g. ``sb3_span.envs.span_parallel_v0.parallel_env()``)
    :param make_model: ``make_model(agent, placeholder_env) -> model`` for an SB3 off-policy algorithm
    :param callback: called as ``callback(runner, infos)`` when an episode ends (logging, early stops)
    """

    def __init__(
        self,
        env,
        make_model: Callable[[str, gym.Env], Any] | None = None,
        models: dict[str, Any] | None = None,
        callback: Callable[[IndependentLearners, dict], None] | None = None,
    ):
        self.env = env
        if models is None:
            if make_model is None:
                raise ValueError("pass make_model(agent, env) or ready models")
            models = {
                a: make_model(a, AgentSpaceEnv(env.observation_space(a), env.action_space(a))) for a in env.possible_agents
            }
        if set(models) != set(env.possible_agents):
            raise ValueError(f"models for {sorted(models)} but the env's agents are {env.possible_agents}")
        self.models = models
        self.callback = callback
        self.num_timesteps = 0
        self.episodes = 0

    def learn(
        self,
        total_timesteps: int,
        seed: int | None = None,
        tensorboard_log: str | None = None,
        tb_log_name: str = "IndependentSACD",
    ) -> IndependentLearners:
        """Run ``total_timesteps`` joint env steps, training every model on its own schedule."""
        if isinstance(total_timesteps, bool) or not isinstance(total_timesteps, int) or total_timesteps < 1:
            raise ValueError(f"total_timesteps={total_timesteps!r} must be an integer >= 1")
        for agent, model in self.models.items():
            model._setup_learn(total_timesteps, None, reset_num_timesteps=True, tb_log_name=tb_log_name)
            folder = None if tensorboard_log is None else str(Path(tensorboard_log) / tb_log_name / agent)
            model.set_logger(configure(folder, ["tensorboard"] if folder else []))
        obs, _ = self.env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        for _ in range(total_timesteps):
            actions = {a: self._act(a, obs[a], rng) for a in self.env.agents}
            next_obs, rewards, terms, truncs, infos = self.env.step(actions)
            self.num_timesteps += 1
            for agent, action in actions.items():
                self._store(agent, obs[agent], next_obs[agent], action, rewards[agent], terms[agent], truncs[agent])
                self._maybe_train(agent)
            if all(terms.values()) or all(truncs.values()):
                self.episodes += 1
                if self.callback is not None:
                    self.callback(self, infos)
                obs, _ = self.env.reset()
            else:
                obs = next_obs
        return self

    def _act(self, agent: str, obs: dict[str, np.ndarray], rng: np.random.Generator) -> int:
        model = self.models[agent]
        mask = obs[MASK_KEY].astype(bool)
        if model.num_timesteps < model.learning_starts:  # warm-up: uniform over the legal actions only
            return int(rng.choice(np.flatnonzero(mask)))
        return masked_action(model, obs, mask, deterministic=False)

    def _store(self, agent, obs, next_obs, action, reward, terminated, truncated) -> None:
        model = self.models[agent]
        batch = lambda d: {k: v[None] for k, v in d.items()}  # noqa: E731  (n_envs = 1)
        model.replay_buffer.add(
            batch(obs),
            batch(next_obs),
            np.array([[action]]),
            np.array([reward], dtype=np.float32),
            np.array([terminated or truncated]),
            [{"TimeLimit.truncated": truncated and not terminated}],
        )
        model.num_timesteps += 1

    def _maybe_train(self, agent: str) -> None:
        model = self.models[agent]
        if model.num_timesteps <= model.learning_starts or model.num_timesteps % model.train_freq.frequency:
            return
        model._current_progress_remaining = 1.0 - model.num_timesteps / max(model._total_timesteps, 1)
        model.train(gradient_steps=max(model.gradient_steps, 1), batch_size=model.batch_size)
        model.logger.dump(model.num_timesteps)

    # ------------------------------------------------------------------ persistence
    def save(self, folder: str | Path, **manifest: Any) -> Path:
        """Save every model as ``<folder>/<agent>.zip`` plus a manifest (``marl.json``)."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        for agent, model in self.models.items():
            model.save(folder / f"{agent}.zip")
        info = {
            "mode": "independent",
            "agents": list(self.models),
            "algo": type(next(iter(self.models.values()))).__name__,
            "num_timesteps": self.num_timesteps,
            **manifest,
        }
        write_manifest(folder, info)
        return folder

    @classmethod
    def load(cls, folder: str | Path, env, algo_class, device: str = "auto") -> IndependentLearners:
        """Load the models saved by :meth:`save` (all of them, or an error naming the missing one)."""
        folder = Path(folder)
        if not (folder / MANIFEST).exists():
            raise ValueError(f"{folder} holds no {MANIFEST}: not a saved independent-learners run")
        info = json.loads((folder / MANIFEST).read_text())
        models = {}
        for agent in info["agents"]:
            path = folder / f"{agent}.zip"
            if not path.exists():
                raise ValueError(f"{path} is missing: the run in {folder} is incomplete")
            models[agent] = algo_class.load(path, device=device)
        return cls(env, models=models)

    def predict(self, observations: dict[str, dict[str, np.ndarray]], deterministic: bool = True) -> dict[str, int]:
        """Masked actions of every live agent."""
        return {
            agent: masked_action(self.models[agent], obs, deterministic=deterministic) for agent, obs in observations.items()
        }
