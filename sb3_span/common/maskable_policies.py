"""Observation masks for sb3-contrib's maskable actor-critic policies (the home of that code, as sb3-contrib's
``common/maskable/``): :class:`ObservationMaskMixin` adds the Dict observation's ``"action_mask"`` to every
method (combined by AND with the explicit ``action_masks``), exact masking and epsilon-greedy rollouts. Used by
:class:`~sb3_span.MaskableA2C`'s policies, which also work with sb3-contrib's ``MaskablePPO``.
"""

from __future__ import annotations

import numpy as np
import torch as th
from gymnasium import spaces
from sb3_contrib.common.maskable.distributions import MaskableDistribution
from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy
from stable_baselines3.common.policies import BaseModel
from stable_baselines3.common.type_aliases import PyTorchObs

from sb3_span.common.masking import HUGE_NEG, check_mask_key, mask_chunks, mask_dims, resolve_action_masks


class ObservationMaskMixin:
    """Mixin for ``MaskableActorCriticPolicy`` subclasses: observation masks and epsilon-greedy rollouts."""

    action_space: spaces.Space
    observation_space: spaces.Space
    device: th.device
    exploration_epsilon: float = 0.0
    exploration_greedy: bool = False

    def set_exploration(self, epsilon: float, greedy: bool) -> None:
        """
        Configure the rollout exploration used by :meth:`forward` (``predict`` is not affected).

        :param epsilon: probability of a uniform random valid action (Discrete action spaces only)
        :param greedy: take the argmax of the policy instead of a sample in the non-random branch
        """
        if not 0.0 <= epsilon <= 1.0:
            raise ValueError(f"exploration_epsilon must be in [0, 1], got {epsilon}")
        if epsilon > 0.0 and not isinstance(self.action_space, spaces.Discrete):
            raise ValueError(f"exploration_epsilon > 0 needs a Discrete action space, got {self.action_space}")
        self.exploration_epsilon = float(epsilon)
        self.exploration_greedy = bool(greedy)

    def _masks(self, obs: PyTorchObs, action_masks: np.ndarray | th.Tensor | None, acting: bool = False) -> th.Tensor | None:
        """
        Observation and explicit masks combined by AND; when ``acting``, an all-zero mask is an error.
        A Dict observation without the ``"action_mask"`` key that its space declares is an error.
        """
        check_mask_key(self.observation_space, obs)
        on_empty = "raise" if acting else "all_valid"
        chunks = mask_chunks(self.action_space)
        return resolve_action_masks(obs, action_masks, mask_dims(self.action_space), self.device, on_empty, chunks)

    def _latents(self, obs: PyTorchObs) -> tuple[th.Tensor, th.Tensor]:
        """:return: the actor and critic latents, as in ``MaskableActorCriticPolicy.forward``."""
        policy: MaskableActorCriticPolicy = self  # type: ignore[assignment]
        features = policy.extract_features(obs)  # type: ignore[arg-type]
        if policy.share_features_extractor:
            return policy.mlp_extractor(features)
        pi_features, vf_features = features
        return policy.mlp_extractor.forward_actor(pi_features), policy.mlp_extractor.forward_critic(vf_features)

    def _masked_distribution(self, latent_pi: th.Tensor, masks: th.Tensor | None) -> MaskableDistribution:
        """
        The action distribution with the invalid logits masked *before* the distribution normalises them.

        sb3-contrib normalises the raw logits (a log-sum-exp over all of them, masked ones included) and masks
        afterwards: the masked logits then get rounding-size gradients (about 1e-9) instead of exact zeros,
        which Adam's per-parameter scaling turns into real updates of their weights.
        """
        policy: MaskableActorCriticPolicy = self  # type: ignore[assignment]
        logits = policy.action_net(latent_pi)
        if masks is not None:
            huge_neg = th.as_tensor(HUGE_NEG, dtype=logits.dtype, device=logits.device)
            logits = th.where(masks.reshape(logits.shape), logits, huge_neg)
        distribution = policy.action_dist.proba_distribution(action_logits=logits)  # type: ignore[attr-defined]
        if masks is not None:
            distribution.apply_masking(masks)
        return distribution

    def forward(
        self, obs: th.Tensor, deterministic: bool = False, action_masks: np.ndarray | None = None
    ) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        masks = self._masks(obs, action_masks, acting=True)
        latent_pi, latent_vf = self._latents(obs)
        values = self.value_net(latent_vf)  # type: ignore[attr-defined]
        distribution = self._masked_distribution(latent_pi, masks)
        actions = distribution.get_actions(deterministic=deterministic or self.exploration_greedy)
        if self.exploration_epsilon > 0.0:
            actions = self._explore(actions, masks)
        log_prob = distribution.log_prob(actions)
        shape = self.action_space.shape
        assert shape is not None  # Discrete, MultiDiscrete and MultiBinary spaces all have one
        return actions.reshape((-1, *shape)), values, log_prob

    def _explore(self, actions: th.Tensor, masks: th.Tensor | None) -> th.Tensor:
        n_actions = int(self.action_space.n)  # type: ignore[attr-defined]
        weights = th.ones((actions.shape[0], n_actions), device=actions.device) if masks is None else masks.float()
        uniform_valid = th.multinomial(weights, 1).reshape(actions.shape)
        explore = th.rand(actions.shape, device=actions.device) < self.exploration_epsilon
        return th.where(explore, uniform_valid, actions)

    def evaluate_actions(
        self, obs: th.Tensor, actions: th.Tensor, action_masks: th.Tensor | None = None
    ) -> tuple[th.Tensor, th.Tensor, th.Tensor | None]:
        masks = self._masks(obs, action_masks)
        latent_pi, latent_vf = self._latents(obs)
        distribution = self._masked_distribution(latent_pi, masks)
        log_prob = distribution.log_prob(actions)
        values = self.value_net(latent_vf)  # type: ignore[attr-defined]
        return values, log_prob, distribution.entropy()

    def get_distribution(self, obs: PyTorchObs, action_masks: np.ndarray | None = None) -> MaskableDistribution:
        masks = self._masks(obs, action_masks, acting=True)  # used by predict()
        policy: MaskableActorCriticPolicy = self  # type: ignore[assignment]
        features = BaseModel.extract_features(policy, obs, policy.pi_features_extractor)
        return self._masked_distribution(policy.mlp_extractor.forward_actor(features), masks)
