"""Policies for MaskableA2C: sb3-contrib's maskable actor-critic policies plus two additions.

1. **Observation masks.** A Dict observation's ``"action_mask"`` is applied in every method (rollout,
   update, ``predict``), combined by AND with the explicit ``action_masks`` of sb3-contrib's API. So plain SB3
   ``evaluate_policy`` / ``EvalCallback`` and the rl-zoo are masked without passing masks, and an env
   without an ``action_masks()`` method can still be trained.
2. **Paper-style exploration** in :meth:`forward` (the rollout action only): with probability epsilon a
   uniform *valid* action, else the policy's argmax (``exploration_greedy``) or a sample.
3. **Exact masking**: invalid logits are masked before the distribution normalises them, so they get exactly
   zero probability *and* exactly zero gradient (sb3-contrib's masking leaves rounding-size gradients), and
   acting on a state whose mask is all zero raises a ``ValueError`` instead of sampling an invalid action.

These policies also work with sb3-contrib's ``MaskablePPO``.
"""

from __future__ import annotations

from sb3_contrib.common.maskable.policies import (
    MaskableActorCriticCnnPolicy,
    MaskableActorCriticPolicy,
    MaskableMultiInputActorCriticPolicy,
)

from sb3_span.common.maskable_policies import ObservationMaskMixin  # its home; importable from here as before


class MaskableA2CPolicy(ObservationMaskMixin, MaskableActorCriticPolicy):
    """sb3-contrib's ``MaskableActorCriticPolicy`` with observation masks and epsilon-greedy rollouts."""


class MaskableA2CCnnPolicy(ObservationMaskMixin, MaskableActorCriticCnnPolicy):
    """sb3-contrib's ``MaskableActorCriticCnnPolicy`` with observation masks and epsilon-greedy rollouts."""


class MaskableA2CMultiInputPolicy(ObservationMaskMixin, MaskableMultiInputActorCriticPolicy):
    """sb3-contrib's ``MaskableMultiInputActorCriticPolicy`` with observation masks and epsilon-greedy rollouts."""


MlpPolicy = MaskableA2CPolicy
CnnPolicy = MaskableA2CCnnPolicy
MultiInputPolicy = MaskableA2CMultiInputPolicy
