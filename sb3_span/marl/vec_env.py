"""A PettingZoo ParallelEnv as an SB3 VecEnv with one sub-env per agent: one *shared* policy for all arms.

SuperSuit does the vectorisation (``pettingzoo_env_to_vec_env_v1`` then ``concat_vec_envs_v1`` with the
gymnasium base class). Its SB3 wrapper breaks with SB3 2.9 (no ``get_attr``/``env_method``, so no masks for
MaskablePPO; any ``seed=`` crashes; truncation is not reported; see ``shared/design/sb3-ecosystem.md``),
so this adapter replaces that wrapper: it keeps the seed for the next reset, reports
``TimeLimit.truncated``, serves ``action_masks()`` from the observation and tags infos with the agent.
SuperSuit's automatic reset merges the next episode's reset info over the last info of the episode that ended
(its ``is_success``, ``gap``, ``termination``, ...); the adapter carries the last info across
(:class:`KeepLastInfo`), so that a finished episode's info is its own, as SB3's VecEnvs give it, and the next
episode's reset info goes to ``reset_infos``. Put :class:`~stable_baselines3.common.vec_env.VecMonitor`
outside it for episode statistics.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import supersuit as ss
from gymnasium import spaces
from pettingzoo.utils.wrappers import BaseParallelWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from sb3_span.envs.constants import MASK_KEY

#: Info key that carries an episode's last info across SuperSuit's automatic reset.
LAST_INFO_KEY = "sb3_span_last_info"


class KeepLastInfo(BaseParallelWrapper):
    """A ParallelEnv whose last step of an episode puts a copy of each agent's info under
    :data:`LAST_INFO_KEY`, a key the next episode's reset info does not overwrite."""

    def step(self, actions):
        obs, rewards, terms, truncs, infos = self.env.step(actions)
        if all(terms[a] or truncs[a] for a in terms):  # SuperSuit's rule for an episode's end
            infos = {a: {**info, LAST_INFO_KEY: dict(info)} for a, info in infos.items()}
        return obs, rewards, terms, truncs, infos


class PettingZooVecEnv(VecEnv):
    """``n_copies`` copies of a ParallelEnv, each agent one sub-env (sub-env i is agent i % n_agents).

    :param make_env: builds one ParallelEnv
    :param n_copies: independent copies of the game
    """

    action_space: spaces.Discrete  # each agent's action space (the masks below need its size)

    def __init__(self, make_env: Callable[[], Any], n_copies: int = 1) -> None:
        if isinstance(n_copies, bool) or not isinstance(n_copies, int) or n_copies < 1:
            raise ValueError(f"n_copies={n_copies!r} must be an integer >= 1")
        par = KeepLastInfo(make_env())
        self.agents = list(par.possible_agents)
        self.venv = ss.concat_vec_envs_v1(ss.pettingzoo_env_to_vec_env_v1(par), n_copies, num_cpus=0, base_class="gymnasium")
        super().__init__(self.venv.num_envs, self.venv.observation_space, self.venv.action_space)
        self._seed: int | None = None
        self._masks = np.ones((self.num_envs, self.action_space.n), dtype=bool)
        self._actions: np.ndarray | None = None

    def _tag(self, infos: list[dict]) -> list[dict]:
        for i, info in enumerate(infos):
            info["agent"] = self.agents[i % len(self.agents)]
        return infos

    def reset(self):
        obs, infos = self.venv.reset(seed=self._seed)
        self._seed = None
        self.reset_infos = self._tag([dict(i) for i in infos])
        self._masks = obs[MASK_KEY].astype(bool)
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        obs, rewards, terms, truncs, infos = self.venv.step(self._actions)
        infos = [dict(i) for i in infos]
        for i, info in enumerate(infos):
            last = info.pop(LAST_INFO_KEY, None)
            if last is not None:  # the episode ended: its own last info; the reset info is the next episode's
                self.reset_infos[i] = {k: v for k, v in info.items() if k != "terminal_observation"}
                self.reset_infos[i]["agent"] = self.agents[i % len(self.agents)]
                infos[i] = {**last, "terminal_observation": info["terminal_observation"]}
        infos = self._tag(infos)
        terms, truncs = np.asarray(terms, bool), np.asarray(truncs, bool)
        for i, info in enumerate(infos):
            info["TimeLimit.truncated"] = bool(truncs[i] and not terms[i])
        self._masks = obs[MASK_KEY].astype(bool)
        return obs, np.asarray(rewards, dtype=np.float32), terms | truncs, infos

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        self._seed = seed
        return [seed] * self.num_envs

    def close(self) -> None:
        self.venv.close()

    def action_masks(self) -> np.ndarray:
        return self._masks.copy()

    def _indices(self, indices: VecEnvIndices) -> list[int]:
        return list(self._get_indices(indices))  # SB3's VecEnv rule: None = all, an int = that one

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        idx = self._indices(indices)
        if attr_name == "render_mode":
            return [None] * len(idx)
        if attr_name == "action_masks":
            return [lambda i=i: self._masks[i].copy() for i in idx]
        raise AttributeError(f"PettingZooVecEnv has no per-env attribute {attr_name!r}")

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError(f"PettingZooVecEnv cannot set {attr_name!r} on its sub-envs")

    def env_method(self, method_name: str, *args, indices: VecEnvIndices = None, **kwargs) -> list[Any]:
        if method_name == "action_masks":
            return [self._masks[i].copy() for i in self._indices(indices)]
        raise AttributeError(f"PettingZooVecEnv sub-envs have no method {method_name!r}")

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return [False] * len(self._indices(indices))
