"""Small masked envs with the sb3-span observation contract, for the algorithm and extractor tests.

Observation: ``Dict(observation=Box(0, 1, (C, Y, X), uint8), action_mask=Box(0, 1, (N,), int8))``, channel
``2f`` = feature f on up triangles, ``2f + 1`` on down triangles; or the grid alone (``dict_obs=False``).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces


class Corridor(gym.Env):
    """
    Masked corridor: walk from position 0 to ``length``. Actions: 0 = jump (+2), 1 = step (+1), 2 = back (-1).

    The jump is the best action by value but is valid only with probability ``jump_prob``, redrawn every step
    and shown only by the mask (not by the grid); back is invalid at position 0. An invalid action ends the
    episode with reward -1, reaching the goal gives +1, every other move ``step_reward``. A learner that ignores
    the mask can at best always step (return ``1 + (length - 1) * step_reward``); the optimal masked policy
    jumps whenever it may (:meth:`optimal_return`).

    Positions are lit on the triangular grid: position p is cell (x, y, o) with o = p % 2 and
    x + X * y = p // 2; feature 0 is the agent, feature 1 the goal. Terminal states carry an all-zero mask
    (the PettingZoo convention); truncated ones keep their real mask. This class has no ``action_masks()``.

    :param length: goal position
    :param jump_prob: probability that the jump is valid at a step
    :param step_reward: reward of a move that does not reach the goal
    :param max_steps: episode length limit (truncation)
    :param n_x: grid columns X
    :param n_y: grid rows Y
    :param dict_obs: Dict observation with the mask (True) or the grid alone (False)
    """

    JUMP, STEP, BACK = 0, 1, 2

    def __init__(
        self,
        length: int = 6,
        jump_prob: float = 0.5,
        step_reward: float = -0.1,
        max_steps: int = 12,
        n_x: int = 4,
        n_y: int = 3,
        dict_obs: bool = True,
    ):
        if 2 * n_x * n_y < length + 1:
            raise ValueError(f"a {n_x}x{n_y} grid has {2 * n_x * n_y} cells, fewer than length + 1 = {length + 1}")
        self.length, self.jump_prob, self.step_reward, self.max_steps = length, jump_prob, step_reward, max_steps
        self.n_x, self.n_y, self.dict_obs = n_x, n_y, dict_obs
        grid = spaces.Box(0, 1, (4, n_y, n_x), np.uint8)
        self.observation_space = (
            spaces.Dict({"observation": grid, "action_mask": spaces.Box(0, 1, (3,), np.int8)}) if dict_obs else grid
        )
        self.action_space = spaces.Discrete(3)
        self.n_invalid = 0
        self.pos, self.t, self.jump_valid, self.done = 0, 0, False, False

    def _cell(self, pos: int) -> tuple[int, int, int]:
        cell = min(pos, self.length) // 2
        return cell % self.n_x, cell // self.n_x, min(pos, self.length) % 2

    def grid_for(self, pos: int) -> np.ndarray:
        grid = np.zeros((4, self.n_y, self.n_x), dtype=np.uint8)
        x, y, o = self._cell(pos)
        grid[0 + o, y, x] = 1
        gx, gy, go = self._cell(self.length)
        grid[2 + go, gy, gx] = 1
        return grid

    @staticmethod
    def mask_for(pos: int, jump_valid: bool, done: bool = False) -> np.ndarray:
        if done:
            return np.zeros(3, dtype=np.int8)
        return np.array([jump_valid, True, pos > 0], dtype=np.int8)

    def observation_for(self, pos: int, jump_valid: bool, done: bool = False) -> Any:
        grid = self.grid_for(pos)
        if not self.dict_obs:
            return grid
        return {"observation": grid, "action_mask": self.mask_for(pos, jump_valid, done)}

    def optimal_actions(self, pos: int, jump_valid: bool) -> set[int]:
        """:return: the optimal actions: jump when valid (from length - 1 a step reaches the goal just as well)."""
        if not jump_valid:
            return {self.STEP}
        return {self.JUMP, self.STEP} if pos + 1 >= self.length else {self.JUMP}

    def optimal_return(self) -> float:
        """:return: expected undiscounted return of the optimal masked policy from position 0."""
        value = np.zeros(self.length + 2)
        for pos in range(self.length - 1, -1, -1):
            moves = [self._move_value(pos, pos + 2, value), self._move_value(pos, pos + 1, value)]
            value[pos] = self.jump_prob * moves[0] + (1 - self.jump_prob) * moves[1]
        return float(value[0])

    def _move_value(self, pos: int, new_pos: int, value: np.ndarray) -> float:
        return 1.0 if new_pos >= self.length else self.step_reward + value[new_pos]

    def _mask(self) -> np.ndarray:
        return self.mask_for(self.pos, self.jump_valid, self.done)

    def _obs(self) -> Any:
        return self.observation_for(self.pos, self.jump_valid, self.done)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        super().reset(seed=seed)
        self.pos, self.t, self.done = 0, 0, False
        self.jump_valid = bool(self.np_random.random() < self.jump_prob)
        return self._obs(), {"action_mask": self._mask()}

    def step(self, action: int) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        action = int(action)
        self.t += 1
        if not self._mask()[action]:
            self.n_invalid += 1
            self.done = True
            return self._obs(), -1.0, True, False, {"is_success": False, "action_mask": self._mask()}
        self.pos += {self.JUMP: 2, self.STEP: 1, self.BACK: -1}[action]
        self.jump_valid = bool(self.np_random.random() < self.jump_prob)
        reached = self.pos >= self.length
        self.done = reached
        reward = 1.0 if reached else self.step_reward
        truncated = not reached and self.t >= self.max_steps
        return self._obs(), reward, reached, truncated, {"is_success": reached, "action_mask": self._mask()}


class MaskedCorridorEnv(Corridor):
    """:class:`Corridor` that also exposes ``action_masks()`` (sb3-contrib's method route)."""

    def action_masks(self) -> np.ndarray:
        return self._mask().astype(bool)


class MaskedBanditEnv(gym.Env):
    """
    One-step bandit with a random mask (each action valid with probability 1/2, at least one valid).
    Action a pays ``a / (n - 1)`` (so the best actions are often masked); an invalid one pays -1.

    :param n_actions: number of actions
    :param dict_obs: Dict observation with the mask (True) or a constant grid alone (False)
    """

    def __init__(self, n_actions: int = 6, dict_obs: bool = True):
        self.n_actions, self.dict_obs = n_actions, dict_obs
        grid = spaces.Box(0, 1, (2, 2, 2), np.uint8)
        mask_space = spaces.Box(0, 1, (n_actions,), np.int8)
        self.observation_space = spaces.Dict({"observation": grid, "action_mask": mask_space}) if dict_obs else grid
        self.action_space = spaces.Discrete(n_actions)
        self.mask = np.ones(n_actions, dtype=np.int8)
        self.n_invalid = 0
        self.n_steps = 0

    def _obs(self) -> Any:
        grid = np.zeros((2, 2, 2), dtype=np.uint8)
        return {"observation": grid, "action_mask": self.mask.copy()} if self.dict_obs else grid

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        super().reset(seed=seed)
        self.mask = (self.np_random.random(self.n_actions) < 0.5).astype(np.int8)
        if not self.mask.any():
            self.mask[self.np_random.integers(self.n_actions)] = 1
        return self._obs(), {"action_mask": self.mask.copy()}

    def step(self, action: int) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        self.n_steps += 1
        valid = bool(self.mask[int(action)])
        self.n_invalid += int(not valid)
        reward = int(action) / (self.n_actions - 1) if valid else -1.0
        return self._obs(), reward, True, False, {"action_mask": self.mask.copy()}

    def action_masks(self) -> np.ndarray:
        return self.mask.astype(bool)


class DropMaskKey(gym.ObservationWrapper):
    """Removes ``"action_mask"`` from a Dict observation: the masks then come only from ``action_masks()``."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        assert isinstance(env.observation_space, spaces.Dict)
        kept = {key: space for key, space in env.observation_space.spaces.items() if key != "action_mask"}
        self.observation_space = spaces.Dict(kept)

    def observation(self, observation: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        return {key: value for key, value in observation.items() if key != "action_mask"}


class EmptyMaskBanditEnv(MaskedBanditEnv):
    """A faulty :class:`MaskedBanditEnv`: its (non-terminal) first state has an all-zero mask."""

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        super().reset(seed=seed)
        self.mask[:] = 0
        return self._obs(), {"action_mask": self.mask.copy()}


def registered_env_groups() -> list[tuple[str, ...]]:
    """
    Every id of :data:`sb3_span.envs.ENV_IDS`, grouped by observation and action spaces (one group can train
    a single model on a vector env with one copy of each id: the ids of a group share one step budget).

    :return: tuples of env ids, in registration order
    """
    import sb3_span.envs

    groups: dict[tuple[Any, ...], list[str]] = {}
    for env_id in sb3_span.envs.ENV_IDS:
        env = gym.make(env_id)
        key = (str(env.observation_space), str(env.action_space))
        env.close()
        groups.setdefault(key, []).append(env_id)
    return [tuple(ids) for ids in groups.values()]


def group_id(env_ids: tuple[str, ...]) -> str:
    """:return: a pytest id for a group of :func:`registered_env_groups`: its first id, and how many more."""
    return env_ids[0] if len(env_ids) == 1 else f"{env_ids[0]}+{len(env_ids) - 1}"
