"""SACD's losses as functions of one batch: exact sums over the (masked) action distribution, nothing sampled.

As CleanRL's ``sac_atari.py``: the soft TD target, the twin critics' loss, the actor loss and the temperature
loss. ``valid`` is the boolean validity of the actions, shape ``(batch, n_actions)``; masked actions add
nothing to any sum.
"""

from __future__ import annotations

import torch as th
from torch.nn import functional as F

from sb3_span.common.masking import masked_probs


def min_q(q_values: tuple[th.Tensor, ...]) -> th.Tensor:
    """Element-wise minimum over the critics (``th.minimum``: ``th.stack(...).min(dim=0)`` is ~100x slower on CPU)."""
    out = q_values[0]
    for q in q_values[1:]:
        out = th.minimum(out, q)
    return out


def soft_td_target(
    next_log_probs: th.Tensor,
    next_q: th.Tensor,
    next_valid: th.Tensor,
    ent_coef: th.Tensor,
    rewards: th.Tensor,
    dones: th.Tensor,
    discounts: th.Tensor | float,
    terminal_entropy: th.Tensor | None = None,
    value_lower_bound: float | None = None,
) -> th.Tensor:
    """
    Soft TD target y = r + gamma * (1 - done) * V(s'), with
    V(s') = sum_a pi(a|s') [min_i Qtarget_i(s', a) - alpha * log pi(a|s')] over the valid actions of s'.

    :param next_log_probs: log pi(.|s'), shape ``(batch, n_actions)``
    :param next_q: min_i Qtarget_i(s', .), same shape
    :param next_valid: boolean validity of the actions at s'
    :param ent_coef: the entropy coefficient alpha
    :param rewards: shape ``(batch, 1)``, as ``dones``
    :param discounts: gamma, or a per-sample discount of shape ``(batch, 1)``
    :param terminal_entropy: the paper's quirk (``paper_mode``): a terminal s' gets V = alpha * H_target(s')
        (this target entropy per state, shape ``(batch,)``) instead of 0; None: terminal V = 0
    :param value_lower_bound: clamp V(s') from below before bootstrapping; None: no clamp
    :return: targets of shape ``(batch, 1)``
    """
    soft_q = masked_probs(next_log_probs, next_valid) * (next_q - ent_coef * next_log_probs)
    next_v = th.where(next_valid, soft_q, th.zeros_like(soft_q)).sum(dim=1, keepdim=True)
    not_done = 1.0 - dones
    if terminal_entropy is not None:
        # The paper bootstraps terminal states with alpha * H_target instead of 0
        terminal_v = ent_coef * terminal_entropy.reshape(-1, 1)
        next_v = not_done * next_v + (1.0 - not_done) * terminal_v
        not_done = th.ones_like(not_done)
    if value_lower_bound is not None:
        next_v = th.clamp(next_v, min=value_lower_bound)
    return rewards + not_done * discounts * next_v


def masked_entropy(probs: th.Tensor, log_probs: th.Tensor, valid: th.Tensor) -> th.Tensor:
    """Entropy of the policy over the valid actions, shape ``(batch,)``."""
    return -th.where(valid, probs * log_probs, th.zeros_like(probs)).sum(dim=1)


def temperature_loss(log_ent_coef: th.Tensor, entropy: th.Tensor, target_entropy: th.Tensor) -> th.Tensor:
    """Loss of log(alpha): alpha rises when the entropy is below its target (d loss / d log(alpha) = H - H_target)."""
    return (log_ent_coef * (entropy - target_entropy).detach()).mean()


def critic_loss(current_q: list[th.Tensor], target_q: th.Tensor, huber_loss: bool) -> th.Tensor:
    """Half the sum over the critics of the squared error (Huber with delta = 1 if ``huber_loss``) to the target."""
    loss_fn = F.smooth_l1_loss if huber_loss else F.mse_loss
    loss = 0.5 * sum(loss_fn(q, target_q) for q in current_q)
    assert isinstance(loss, th.Tensor)
    return loss


def actor_loss(probs: th.Tensor, log_probs: th.Tensor, q: th.Tensor, valid: th.Tensor, ent_coef: th.Tensor) -> th.Tensor:
    """E_s sum_a pi(a|s) [alpha * log pi(a|s) - Q(s, a)] over the valid actions (Q a constant for the actor)."""
    per_action = probs * (ent_coef * log_probs - q)
    return th.where(valid, per_action, th.zeros_like(per_action)).sum(dim=1).mean()
