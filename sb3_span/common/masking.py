"""Action-mask helpers shared by :class:`~sb3_span.SACD` and :class:`~sb3_span.MaskableA2C`.

Masks reach a policy by two routes:

1. inside a Dict observation under :data:`MASK_KEY` (the PettingZoo convention, canonical in sb3-span):
   plain SB3 ``evaluate_policy``, ``EvalCallback`` and the rl-zoo are then masked for free;
2. from an ``action_masks()`` env method (sb3-contrib's convention), passed explicitly as ``action_masks``.

When both are present they are combined with a logical AND. A row with no valid action (PettingZoo
emits all-zero masks at game end) is treated as all-valid: ``-inf`` logits would give NaN, and those
rows only occur at terminal states whose values are multiplied by ``1 - done`` anyway.
"""

from __future__ import annotations

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.type_aliases import PyTorchObs

#: Key of the action mask in a Dict observation.
MASK_KEY = "action_mask"
#: Logit given to invalid actions; finite (as sb3-contrib's ``HUGE_NEG``) so that 0 * logit stays 0, not NaN.
HUGE_NEG = -1e8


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


def resolve_action_masks(
    obs: PyTorchObs,
    action_masks: np.ndarray | th.Tensor | None,
    n_mask: int,
    device: th.device,
) -> th.Tensor | None:
    """
    Combine the explicit masks and the masks found in the observation into one boolean tensor.

    :param obs: observation batch as given to the policy (a tensor or a dict of tensors, not preprocessed)
    :param action_masks: explicit masks (``True``/1 = valid) of shape ``(batch, n_mask)`` or ``(n_mask,)``, or None
    :param n_mask: length of one mask row
    :param device: device of the returned tensor
    :return: boolean masks of shape ``(batch, n_mask)``, or None when there is no mask at all
    """
    masks = None
    if isinstance(obs, dict) and MASK_KEY in obs:
        masks = th.as_tensor(obs[MASK_KEY], device=device).reshape(-1, n_mask) > 0.5
    if action_masks is not None:
        explicit = th.as_tensor(action_masks, device=device).reshape(-1, n_mask) > 0.5
        masks = explicit if masks is None else masks & explicit
    if masks is None:
        return None
    # A row without any valid action would give NaN probabilities: treat it as all-valid.
    empty = ~masks.any(dim=1, keepdim=True)
    return masks | empty


def all_valid(batch_size: int, n_mask: int, device: th.device) -> th.Tensor:
    """:return: an all-True mask of shape ``(batch_size, n_mask)``."""
    return th.ones((batch_size, n_mask), dtype=th.bool, device=device)


def sample_valid_action(action_space: spaces.Discrete, mask: np.ndarray | None) -> int:
    """
    Uniform random action that respects a mask (used for off-policy warm-up).

    gymnasium 1.x ``Discrete.sample(mask=...)`` asserts an ``int8`` mask; an all-zero mask samples unmasked.

    :param action_space: the Discrete action space (seeded by SB3's ``set_random_seed``)
    :param mask: mask row (bool or 0/1), or None
    :return: the sampled action
    """
    if mask is None:
        return int(action_space.sample())
    mask_int8 = (np.asarray(mask) > 0.5).astype(np.int8)
    if not mask_int8.any():
        return int(action_space.sample())
    return int(action_space.sample(mask=mask_int8))
