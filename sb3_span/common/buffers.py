"""Replay buffers that store the action masks of ``s`` and ``s'`` (the ``action_masks()`` env-method route).

With masks inside a Dict observation the plain :class:`~stable_baselines3.common.buffers.DictReplayBuffer`
already stores both masks, since they are part of ``obs`` and ``next_obs``. With masks that come from an
``action_masks()`` method they have to be stored separately. :class:`~sb3_span.SACD` passes them through
``infos`` (keys :data:`MASK_INFO_KEY` and :data:`NEXT_MASK_INFO_KEY`) so that SB3's ``_store_transition``
and ``add`` signatures stay untouched. The next mask of a finished episode must be the terminal state's
mask (``info["action_mask"]`` from the env), not the post-reset mask that ``env_method`` returns:
truncated transitions bootstrap from it.

``_get_samples`` is re-implemented rather than extended: the parent draws the env index of every sample
internally, so the masks could not be aligned with the transitions otherwise.

Every buffer here pickles only its filled rows while it is not full (:class:`CompactPickle`): SB3's
``save_replay_buffer`` pickles the whole preallocated buffer, 2.7 GB for experiment 2's 100,000 transitions,
at every checkpoint, however few transitions it holds.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import DictReplayBuffer, ReplayBuffer
from stable_baselines3.common.type_aliases import TensorDict
from stable_baselines3.common.vec_env import VecNormalize

from sb3_span.common.masking import mask_dims

#: ``info`` key under which the algorithm hands the mask of ``s`` to :meth:`add`.
MASK_INFO_KEY = "sb3_span.action_mask"
#: ``info`` key under which the algorithm hands the mask of ``s'`` to :meth:`add`.
NEXT_MASK_INFO_KEY = "sb3_span.next_action_mask"


class MaskableReplayBufferSamples(NamedTuple):
    observations: th.Tensor
    actions: th.Tensor
    next_observations: th.Tensor
    dones: th.Tensor
    rewards: th.Tensor
    discounts: th.Tensor | None
    action_masks: th.Tensor
    next_action_masks: th.Tensor


class MaskableDictReplayBufferSamples(NamedTuple):
    observations: TensorDict
    actions: th.Tensor
    next_observations: TensorDict
    dones: th.Tensor
    rewards: th.Tensor
    discounts: th.Tensor | None
    action_masks: th.Tensor
    next_action_masks: th.Tensor


class CompactPickle:
    """Pickle (``save_replay_buffer``, checkpoints) only the rows a replay buffer has filled while it is not full.

    Every array attribute with ``buffer_size`` rows (observations, also per key of a Dict, actions, rewards,
    dones, timeouts, masks) is cut to ``[:pos]`` with one unfilled row kept as the fill value, and is grown back
    to ``buffer_size`` rows on unpickling: the loaded buffer equals the saved one, row for row. A full buffer
    pickles as SB3's does, and SB3 pickles of these classes load as before.
    """

    buffer_size: int
    pos: int
    full: bool

    def _row_arrays(self) -> dict[str, np.ndarray | dict[str, np.ndarray]]:
        out: dict[str, np.ndarray | dict[str, np.ndarray]] = {}
        for name, value in self.__dict__.items():
            arrays = value if isinstance(value, dict) else {"": value}
            if arrays and all(
                isinstance(a, np.ndarray) and a.ndim >= 1 and len(a) == self.buffer_size for a in arrays.values()
            ):
                out[name] = value
        return out

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        if self.full or self.pos >= self.buffer_size:
            return state
        fills = {}
        for name, value in self._row_arrays().items():
            if isinstance(value, dict):
                state[name] = {k: a[: self.pos] for k, a in value.items()}
                fills[name] = {k: a[self.pos].copy() for k, a in value.items()}
            else:
                state[name], fills[name] = value[: self.pos], value[self.pos].copy()
        state["_compact_fills"] = fills
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        fills = state.pop("_compact_fills", None)
        self.__dict__.update(state)
        for name, fill in (fills or {}).items():
            value = getattr(self, name)
            if isinstance(value, dict):
                setattr(self, name, {k: self._grown(a, fill[k]) for k, a in value.items()})
            else:
                setattr(self, name, self._grown(value, fill))

    def _grown(self, rows: np.ndarray, fill: np.ndarray) -> np.ndarray:
        out = np.empty((self.buffer_size, *rows.shape[1:]), dtype=rows.dtype)
        out[: len(rows)] = rows
        out[len(rows) :] = fill
        return out


class CompactReplayBuffer(CompactPickle, ReplayBuffer):
    """SB3's :class:`~stable_baselines3.common.buffers.ReplayBuffer`, pickled compactly (:class:`CompactPickle`)."""


class CompactDictReplayBuffer(CompactPickle, DictReplayBuffer):
    """SB3's :class:`~stable_baselines3.common.buffers.DictReplayBuffer`, pickled compactly (:class:`CompactPickle`);
    SACD's buffer for Dict observations that carry their masks."""


class _MaskStorage:
    """Mask arrays of shape ``(buffer_size, n_envs, mask_dims)``; all-valid until written."""

    buffer_size: int
    n_envs: int
    pos: int
    action_masks: np.ndarray
    next_action_masks: np.ndarray

    def _init_masks(self, action_space: spaces.Space) -> None:
        shape = (self.buffer_size, self.n_envs, mask_dims(action_space))
        self.action_masks = np.ones(shape, dtype=bool)
        self.next_action_masks = np.ones(shape, dtype=bool)

    def _store_masks(self, infos: list[dict[str, Any]]) -> None:
        # Must run before the parent's ``add`` advances ``self.pos``.
        for env_idx, info in enumerate(infos):
            self.action_masks[self.pos, env_idx] = np.asarray(info.get(MASK_INFO_KEY, True)) > 0.5
            self.next_action_masks[self.pos, env_idx] = np.asarray(info.get(NEXT_MASK_INFO_KEY, True)) > 0.5


class MaskableReplayBuffer(CompactPickle, _MaskStorage, ReplayBuffer):
    """
    :class:`~stable_baselines3.common.buffers.ReplayBuffer` that also stores the masks of ``s`` and ``s'``.

    :param buffer_size: Max number of element in the buffer
    :param observation_space: Observation space
    :param action_space: Action space (Discrete, MultiDiscrete or MultiBinary)
    :param device: PyTorch device
    :param n_envs: Number of parallel environments
    :param optimize_memory_usage: Enable a memory efficient variant of the replay buffer
    :param handle_timeout_termination: Handle timeout termination (due to timelimit) separately
    """

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        device: th.device | str = "auto",
        n_envs: int = 1,
        optimize_memory_usage: bool = False,
        handle_timeout_termination: bool = True,
    ):
        super().__init__(
            buffer_size,
            observation_space,
            action_space,
            device,
            n_envs=n_envs,
            optimize_memory_usage=optimize_memory_usage,
            handle_timeout_termination=handle_timeout_termination,
        )
        self._init_masks(action_space)

    def add(
        self,
        obs: np.ndarray,
        next_obs: np.ndarray,
        action: np.ndarray,
        reward: np.ndarray,
        done: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        self._store_masks(infos)
        super().add(obs, next_obs, action, reward, done, infos)

    def _get_samples(  # type: ignore[override]
        self, batch_inds: np.ndarray, env: VecNormalize | None = None
    ) -> MaskableReplayBufferSamples:
        env_indices = np.random.randint(0, high=self.n_envs, size=(len(batch_inds),))
        if self.optimize_memory_usage:
            next_obs = self.observations[(batch_inds + 1) % self.buffer_size, env_indices, :]
        else:
            next_obs = self.next_observations[batch_inds, env_indices, :]
        # Only use dones that are not due to timeouts (as the parent does)
        dones = self.dones[batch_inds, env_indices] * (1 - self.timeouts[batch_inds, env_indices])
        data = (
            self._normalize_obs(self.observations[batch_inds, env_indices, :], env),
            self.actions[batch_inds, env_indices, :],
            self._normalize_obs(next_obs, env),
            dones.reshape(-1, 1),
            self._normalize_reward(self.rewards[batch_inds, env_indices].reshape(-1, 1), env),
        )
        obs, actions, next_obs_t, dones_t, rewards = tuple(map(self.to_torch, data))
        return MaskableReplayBufferSamples(
            obs,
            actions,
            next_obs_t,
            dones_t,
            rewards,
            None,
            self.to_torch(self.action_masks[batch_inds, env_indices]),
            self.to_torch(self.next_action_masks[batch_inds, env_indices]),
        )


class MaskableDictReplayBuffer(CompactPickle, _MaskStorage, DictReplayBuffer):
    """
    :class:`~stable_baselines3.common.buffers.DictReplayBuffer` that also stores the masks of ``s`` and ``s'``,
    for Dict observations whose masks come from an ``action_masks()`` method instead of an ``"action_mask"`` key.

    :param buffer_size: Max number of element in the buffer
    :param observation_space: Observation space
    :param action_space: Action space (Discrete, MultiDiscrete or MultiBinary)
    :param device: PyTorch device
    :param n_envs: Number of parallel environments
    :param optimize_memory_usage: Not supported by the parent, must be False
    :param handle_timeout_termination: Handle timeout termination (due to timelimit) separately
    """

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Dict,
        action_space: spaces.Space,
        device: th.device | str = "auto",
        n_envs: int = 1,
        optimize_memory_usage: bool = False,
        handle_timeout_termination: bool = True,
    ):
        super().__init__(
            buffer_size,
            observation_space,
            action_space,
            device,
            n_envs=n_envs,
            optimize_memory_usage=optimize_memory_usage,
            handle_timeout_termination=handle_timeout_termination,
        )
        self._init_masks(action_space)

    def add(  # type: ignore[override]
        self,
        obs: dict[str, np.ndarray],
        next_obs: dict[str, np.ndarray],
        action: np.ndarray,
        reward: np.ndarray,
        done: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        self._store_masks(infos)
        super().add(obs, next_obs, action, reward, done, infos)

    def _get_samples(  # type: ignore[override]
        self, batch_inds: np.ndarray, env: VecNormalize | None = None
    ) -> MaskableDictReplayBufferSamples:
        env_indices = np.random.randint(0, high=self.n_envs, size=(len(batch_inds),))
        obs = self._normalize_obs({key: obs[batch_inds, env_indices, :] for key, obs in self.observations.items()}, env)
        next_obs = self._normalize_obs(
            {key: obs[batch_inds, env_indices, :] for key, obs in self.next_observations.items()}, env
        )
        assert isinstance(obs, dict) and isinstance(next_obs, dict)
        dones = self.dones[batch_inds, env_indices] * (1 - self.timeouts[batch_inds, env_indices])
        return MaskableDictReplayBufferSamples(
            observations={key: self.to_torch(value) for key, value in obs.items()},
            actions=self.to_torch(self.actions[batch_inds, env_indices]),
            next_observations={key: self.to_torch(value) for key, value in next_obs.items()},
            dones=self.to_torch(dones).reshape(-1, 1),
            rewards=self.to_torch(self._normalize_reward(self.rewards[batch_inds, env_indices].reshape(-1, 1), env)),
            discounts=None,
            action_masks=self.to_torch(self.action_masks[batch_inds, env_indices]),
            next_action_masks=self.to_torch(self.next_action_masks[batch_inds, env_indices]),
        )
