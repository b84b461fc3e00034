"""Shared check of the learner contracts: one real update leaves masked logits exactly untouched, on hand-made
replay (SACD) or rollout (MaskableA2C, MaskablePPO) batches."""

from collections.abc import Callable

import numpy as np
import torch as th
from sb3_contrib.common.maskable.buffers import MaskableDictRolloutBufferSamples
from stable_baselines3.common.type_aliases import DictReplayBufferSamples
from torch import nn


def assert_masked_logits_frozen(
    hooked: nn.Module, head: nn.Linear, valid: th.Tensor, update: Callable[[], None], never_valid: int = 5
) -> None:
    """Run ``update`` (one optimizer step of the algorithm's own loss) with a hook on ``hooked`` (whose output
    are the raw logits) and check: masked logits get exactly zero gradient, valid ones some, and the output
    weights of the action ``never_valid`` (masked in every row) get no gradient and do not move."""
    logits_grads: list[th.Tensor] = []

    def keep_grad(module, inputs, output):
        if output.requires_grad:
            output.register_hook(lambda grad: logits_grads.append(grad.clone()))

    handle = hooked.register_forward_hook(keep_grad)
    before = head.weight.detach().clone(), head.bias.detach().clone()
    try:
        update()
    finally:
        handle.remove()
    assert len(logits_grads) == 1
    grad = logits_grads[0]
    assert th.all(grad[~valid] == 0.0)  # exactly zero, not merely small
    assert th.any(grad[valid] != 0.0)
    assert th.all(head.weight.grad[never_valid] == 0.0) and head.bias.grad[never_valid] == 0.0
    assert th.equal(head.weight[never_valid], before[0][never_valid]) and head.bias[never_valid] == before[1][never_valid]
    assert not th.equal(head.weight, before[0])


def replay_batch(n: int = 48, n_actions: int = 6, seed: int = 0) -> tuple[DictReplayBufferSamples, th.Tensor]:
    """Random masks at s and s' (action 5 masked everywhere, rows with a single valid action, an all-zero
    terminal next mask), valid taken actions, random rewards. :return: the batch and the validity at s."""
    rng = np.random.default_rng(seed)
    masks = rng.random((n, n_actions)) < 0.5
    masks[:, 5] = False
    masks[np.arange(n), rng.integers(0, 5, n)] = True
    masks[:4] = np.eye(n_actions, dtype=bool)[[0, 1, 2, 3]]  # single valid action
    next_masks = np.roll(masks, 1, axis=0)
    next_masks[-1] = False
    actions = np.array([rng.choice(np.flatnonzero(row)) for row in masks])
    dones = np.zeros(n)
    dones[-1] = 1.0
    grid = lambda: th.as_tensor(rng.integers(0, 2, (n, 2, 2, 2)), dtype=th.float32)  # noqa: E731
    obs = {"observation": grid(), "action_mask": th.as_tensor(masks, dtype=th.float32)}
    next_obs = {"observation": grid(), "action_mask": th.as_tensor(next_masks, dtype=th.float32)}
    column = lambda values: th.as_tensor(values, dtype=th.float32).reshape(-1, 1)  # noqa: E731
    data = DictReplayBufferSamples(obs, column(actions), next_obs, column(dones), column(rng.normal(size=n)))
    return data, th.as_tensor(masks)


def rollout_batch(
    n: int = 40, n_actions: int = 6, route: str = "obs", seed: int = 0
) -> tuple[MaskableDictRolloutBufferSamples, th.Tensor]:
    """Random masks (action 5 masked everywhere, rows with one valid action) in the observation (``route="obs"``),
    as explicit rollout masks (``"explicit"``) or split between both (``"both"``, combined by AND), valid taken
    actions, random advantages and returns. :return: the batch and the combined validity."""
    rng = np.random.default_rng(seed)
    valid = rng.random((n, n_actions)) < 0.5
    valid[:, 5] = False
    valid[np.arange(n), rng.integers(0, 5, n)] = True
    valid[:3] = np.eye(n_actions, dtype=bool)[[0, 2, 4]]
    obs_mask, explicit = valid.copy(), np.ones_like(valid)
    if route == "explicit":
        obs_mask, explicit = explicit, obs_mask
    elif route == "both":
        extra = rng.random(valid.shape) < 0.5  # obs mask = valid | extra, explicit = valid | ~extra
        obs_mask, explicit = valid | extra, valid | ~extra
    actions = np.array([rng.choice(np.flatnonzero(row)) for row in valid])
    obs = {
        "observation": th.as_tensor(rng.integers(0, 2, (n, 2, 2, 2)), dtype=th.float32),
        "action_mask": th.as_tensor(obs_mask, dtype=th.float32),
    }
    floats = lambda values: th.as_tensor(values, dtype=th.float32)  # noqa: E731
    data = MaskableDictRolloutBufferSamples(
        observations=obs,
        actions=floats(actions).reshape(-1, 1),
        old_values=floats(rng.normal(size=n)),
        old_log_prob=floats(np.log(1.0 / valid.sum(axis=1))),
        advantages=floats(rng.normal(size=n)),
        returns=floats(rng.normal(size=n)),
        action_masks=floats(explicit),
    )
    return data, th.as_tensor(valid)
