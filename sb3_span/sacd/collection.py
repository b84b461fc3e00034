"""Off-policy collection with action masks: the masks of the current observations, and the info entries
that the maskable replay buffers read the masks of s and s' from (``action_masks()`` envs)."""

from __future__ import annotations

from typing import Any

import numpy as np
from sb3_contrib.common.maskable.utils import get_action_masks, is_masking_supported
from stable_baselines3.common.vec_env import VecEnv

from sb3_span.common.buffers import MASK_INFO_KEY, NEXT_MASK_INFO_KEY
from sb3_span.common.masking import MASK_KEY


def current_action_masks(last_obs: Any, env: VecEnv | None) -> np.ndarray | None:
    """:return: masks of ``last_obs`` (from the observation's ``"action_mask"`` or the env method), or None."""
    if isinstance(last_obs, dict) and MASK_KEY in last_obs:
        return np.asarray(last_obs[MASK_KEY])
    if env is not None and is_masking_supported(env):
        return np.asarray(get_action_masks(env))
    return None


def infos_with_masks(
    infos: list[dict[str, Any]], dones: np.ndarray, last_masks: np.ndarray | None, env: VecEnv
) -> list[dict[str, Any]]:
    """Copies of one step's ``infos`` (the env's dicts stay as they are) that carry the masks the actions were
    picked under (``last_masks``; None: all valid) and the masks of the next states."""
    # For finished episodes env_method returns the post-reset mask: use the terminal one from info
    post_step_masks = np.asarray(get_action_masks(env))
    last_masks = last_masks if last_masks is not None else np.ones_like(post_step_masks)
    infos = [dict(info) for info in infos]  # do not modify the env's dicts
    for idx, info in enumerate(infos):
        next_mask = post_step_masks[idx]
        if dones[idx]:
            next_mask = np.asarray(info.get(MASK_KEY, np.ones_like(next_mask)))
        info[MASK_INFO_KEY] = last_masks[idx]
        info[NEXT_MASK_INFO_KEY] = next_mask
    return infos
