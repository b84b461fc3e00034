"""Action-mask helpers shared by :class:`~sb3_span.SACD` and :class:`~sb3_span.MaskableA2C`.

Masks reach a policy by two routes:

1. inside a Dict observation under :data:`MASK_KEY` (the PettingZoo convention, canonical in sb3-span):
   plain SB3 ``evaluate_policy``, ``EvalCallback`` and the rl-zoo are then masked for free;
2. from an ``action_masks()`` env method (sb3-contrib's convention), passed explicitly as ``action_masks``.

When both are present they are combined with a logical AND.

A row with no valid action (PettingZoo emits all-zero masks at game end) is legitimate only at a terminal
state, which is never acted on. So the two uses differ (``on_empty``):

- **acting** (``predict``, rollouts, off-policy warm-up): an all-zero mask is an error, raised as a
  :class:`ValueError` that names the rows (a masked sampler would otherwise pick an invalid action silently);
- **learning** (next states in a critic target, stored states in a loss): the row is treated as all-valid,
  since masked logits everywhere would give NaN and terminal values are multiplied by ``1 - done`` anyway.

If an observation space declares the mask key, a Dict observation without it is an error as well
(:func:`check_mask_key`). Without any mask (a Box observation and no ``action_masks``) the policies act
unmasked, as sb3-contrib's ``predict`` does: nothing promised masking there.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.type_aliases import PyTorchObs

from sb3_span.envs.constants import MASK_KEY  # the mask's key in a Dict observation, defined with the envs

#: Logit given to invalid actions; finite (as sb3-contrib's ``HUGE_NEG``) so that 0 * logit stays 0, not NaN.
HUGE_NEG = -1e8
#: Accepted values of ``on_empty``.
ON_EMPTY = ("all_valid", "raise")


def mask_dims(action_space: spaces.Space) -> int:
    """
    Number of mask entries for an action space, following sb3-contrib's layout.

    :param action_space: Discrete, MultiDiscrete or MultiBinary action space
    :return: length of one mask row
    """
    if isinstance(action_space, spaces.Discrete):
        return int(action_space.n)
    if isinstance(action_space, spaces.MultiDiscrete):
        return int(np.sum(action_space.nvec))
    if isinstance(action_space, spaces.MultiBinary):
        return 2 * int(np.prod(action_space.shape))
    raise ValueError(f"Action masks need a Discrete, MultiDiscrete or MultiBinary action space, got {action_space}")


def has_mask_key(observation_space: spaces.Space) -> bool:
    """:return: whether the observation space is a Dict holding an action mask under :data:`MASK_KEY`."""
    return isinstance(observation_space, spaces.Dict) and MASK_KEY in observation_space.spaces


def mask_chunks(action_space: spaces.Space) -> list[int]:
    """
    :param action_space: Discrete, MultiDiscrete or MultiBinary action space
    :return: sizes of the independent parts of one mask row (each needs a valid entry): ``[n]`` for
        ``Discrete(n)``, ``nvec`` for MultiDiscrete, ``[2] * n`` for MultiBinary
    """
    if isinstance(action_space, spaces.Discrete):
        return [int(action_space.n)]
    if isinstance(action_space, spaces.MultiDiscrete):
        return [int(n) for n in np.asarray(action_space.nvec).reshape(-1)]
    if isinstance(action_space, spaces.MultiBinary):
        return [2] * int(np.prod(action_space.shape))
    raise ValueError(f"Action masks need a Discrete, MultiDiscrete or MultiBinary action space, got {action_space}")


def empty_mask_rows(masks: th.Tensor, chunks: list[int] | None = None) -> th.Tensor:
    """
    :param masks: boolean masks of shape ``(batch, n_mask)``
    :param chunks: sizes of the independent parts of a row (:func:`mask_chunks`); None: the whole row
    :return: boolean ``(batch,)``: rows where a part has no valid entry
    """
    if chunks is None or len(chunks) == 1:
        return ~masks.any(dim=1)
    return ~th.stack([part.any(dim=1) for part in masks.split(chunks, dim=1)], dim=1).all(dim=1)


def raise_empty_masks(empty: th.Tensor) -> None:
    """Raise the error of an all-zero mask at a state being acted on (``empty``: boolean ``(batch,)``)."""
    rows = th.nonzero(empty).flatten().tolist()
    shown = ", ".join(str(r) for r in rows[:10]) + (", ..." if len(rows) > 10 else "")
    raise ValueError(
        f"the action mask has no valid action (all zero) in row(s) [{shown}] of a batch of {empty.numel()}, "
        "at a state that is being acted on. An all-zero mask is only allowed at terminal states, which are "
        "never acted on: reset the env once the episode has ended, or fix its mask "
        "(observation['action_mask'] / action_masks())"
    )


def resolve_action_masks(
    obs: PyTorchObs,
    action_masks: np.ndarray | th.Tensor | None,
    n_mask: int,
    device: th.device,
    on_empty: str = "all_valid",
    chunks: list[int] | None = None,
) -> th.Tensor | None:
    """
    Combine the explicit masks and the masks found in the observation into one boolean tensor.

    :param obs: observation batch as given to the policy (a tensor or a dict of tensors, not preprocessed)
    :param action_masks: explicit masks (``True``/1 = valid) of shape ``(batch, n_mask)`` or ``(n_mask,)``, or None
    :param n_mask: length of one mask row
    :param device: device of the returned tensor
    :param on_empty: what a row without any valid action gives: ``"all_valid"`` (learning: terminal
        next states) or ``"raise"`` (acting: a :class:`ValueError` naming the rows)
    :param chunks: sizes of the independent parts of a row (:func:`mask_chunks`), for ``on_empty="raise"``
        with MultiDiscrete/MultiBinary spaces; None: the whole row
    :return: boolean masks of shape ``(batch, n_mask)``, or None when there is no mask at all
    """
    if on_empty not in ON_EMPTY:
        raise ValueError(f"on_empty must be one of {ON_EMPTY}, got {on_empty!r}")
    masks = None
    if isinstance(obs, Mapping) and MASK_KEY in obs:
        masks = th.as_tensor(obs[MASK_KEY], device=device).reshape(-1, n_mask) > 0.5
    if action_masks is not None:
        explicit = th.as_tensor(action_masks, device=device).reshape(-1, n_mask) > 0.5
        masks = explicit if masks is None else masks & explicit
    if masks is None:
        return None
    if on_empty == "raise":
        empty = empty_mask_rows(masks, chunks)
        if bool(empty.any()):
            raise_empty_masks(empty)
        return masks
    # A row without any valid action would give NaN probabilities: treat it as all-valid.
    empty = ~masks.any(dim=1, keepdim=True)
    return masks | empty


def check_mask_key(observation_space: spaces.Space, observation: Any) -> None:
    """
    Raise if the observation space declares :data:`MASK_KEY` but a Dict observation lacks it: the policy was
    built to act on masked actions, and would otherwise act unmasked or fail inside a features extractor.
    Explicit ``action_masks`` do not excuse it (the observation does not match its space).

    :param observation_space: the policy's observation space
    :param observation: the observation handed to the policy
    """
    if has_mask_key(observation_space) and isinstance(observation, Mapping) and MASK_KEY not in observation:
        raise ValueError(
            f"the observation space has an {MASK_KEY!r} key (the policy acts on masked actions) but the "
            f"observation has none (keys {sorted(observation)}): pass the observation as the env returns it"
        )


def masked_probs(log_probs: th.Tensor, valid: th.Tensor) -> th.Tensor:
    """
    ``exp(log_probs)`` with exactly 0 (and a zero gradient) at invalid actions.

    Not ``log_probs.exp()``: the log-probabilities of masked actions are about ``HUGE_NEG``, and a vectorised
    ``exp`` of such values takes a slow path (about 15x slower on CPU for the env's 1848 actions).

    :param log_probs: log-probabilities, shape ``(batch, n_actions)``
    :param valid: boolean validity of the same shape
    :return: the probabilities
    """
    zeros = th.zeros_like(log_probs)
    return th.where(valid, th.where(valid, log_probs, zeros).exp(), zeros)


def all_valid(batch_size: int, n_mask: int, device: th.device) -> th.Tensor:
    """:return: an all-True mask of shape ``(batch_size, n_mask)``."""
    return th.ones((batch_size, n_mask), dtype=th.bool, device=device)


def sample_valid_action(action_space: spaces.Discrete, mask: np.ndarray | None) -> int:
    """
    Uniform random action that respects a mask (used for off-policy warm-up).

    gymnasium 1.x ``Discrete.sample(mask=...)`` asserts an ``int8`` mask.

    :param action_space: the Discrete action space (seeded by SB3's ``set_random_seed``)
    :param mask: mask row (bool or 0/1), or None (no mask: any action)
    :return: the sampled action
    :raises ValueError: for an all-zero mask (no valid action at a state being acted on)
    """
    if mask is None:
        return int(action_space.sample())
    mask_int8 = (np.asarray(mask) > 0.5).astype(np.int8)
    if not mask_int8.any():
        raise_empty_masks(th.ones(1, dtype=th.bool))
    return int(action_space.sample(mask=mask_int8))


def masked_action(model, obs: Any, mask: np.ndarray | None = None, deterministic: bool = True) -> int:
    """One action of ``model`` for one observation as a plain ``int``, masked by ``mask`` (default: the Dict
    observation's ``"action_mask"``); for models whose ``predict`` takes ``action_masks`` (ours, MaskablePPO)."""
    mask = obs[MASK_KEY] if mask is None else mask
    action, _ = model.predict(obs, deterministic=deterministic, action_masks=np.asarray(mask, dtype=bool))
    return int(np.asarray(action).reshape(-1)[0])
