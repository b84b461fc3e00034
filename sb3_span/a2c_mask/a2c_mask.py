"""Advantage Actor-Critic (A2C) with invalid-action masking."""

from __future__ import annotations

from typing import Any, ClassVar, TypeVar

import torch as th
from gymnasium import spaces
from sb3_contrib import MaskablePPO
from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy
from sb3_contrib.common.maskable.utils import is_masking_supported
from stable_baselines3.common.buffers import RolloutBuffer
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, Schedule
from stable_baselines3.common.utils import explained_variance
from torch.nn import functional as F

from sb3_span.a2c_mask.policies import CnnPolicy, MlpPolicy, MultiInputPolicy, ObservationMaskMixin
from sb3_span.common.masking import has_mask_key
from sb3_span.common.utils import check_action_space

SelfMaskableA2C = TypeVar("SelfMaskableA2C", bound="MaskableA2C")


class MaskableA2C(MaskablePPO):
    """
    Advantage Actor-Critic (A2C) with Invalid Action Masking: SB3's synchronous A2C update
    (one full-batch step per rollout, RMSprop, no clipping) on sb3-contrib's maskable rollout machinery
    (``MaskableRolloutBuffer``, ``MaskableActorCriticPolicy``, ``get_action_masks``).

    Paper: https://arxiv.org/abs/1602.01783; invalid action masking: https://arxiv.org/abs/2006.14171.
    It subclasses ``MaskablePPO`` only to reuse its masked ``collect_rollouts``, ``predict`` and
    ``_setup_model``; the PPO update is replaced (the inherited ``clip_range``/``n_epochs``/``batch_size``
    attributes are unused).

    Masks come from an ``action_masks()`` env method (sb3-contrib's convention) or, with this package's
    policies, from a Dict observation's ``"action_mask"``.

    ``exploration_epsilon`` reproduces the paper's A2C baseline exploration: with probability epsilon
    the rollout takes a uniform valid action, otherwise the policy's argmax (``exploration_greedy=True``,
    as the paper) or a sample. No importance weighting corrects the resulting off-policy actions, exactly
    as in the paper's baseline; the policy-gradient estimate is then biased. Default 0 = standard A2C.

    :param policy: The policy model to use (MlpPolicy, CnnPolicy, MultiInputPolicy)
    :param env: The environment to learn from (if registered in Gym, can be str)
    :param learning_rate: The learning rate, it can be a function of the current progress remaining (from 1 to 0)
    :param n_steps: The number of steps to run for each environment per update
        (i.e. batch size is n_steps * n_env where n_env is number of environment copies running in parallel)
    :param gamma: Discount factor
    :param gae_lambda: Factor for trade-off of bias vs variance for Generalized Advantage Estimator.
        Equivalent to classic advantage when set to 1.
    :param ent_coef: Entropy coefficient for the loss calculation
    :param vf_coef: Value function coefficient for the loss calculation
    :param max_grad_norm: The maximum value for the gradient clipping
    :param rms_prop_eps: RMSProp epsilon. It stabilizes square root computation in denominator of RMSProp update
    :param use_rms_prop: Whether to use RMSprop (default) or Adam as optimizer
    :param normalize_advantage: Whether to normalize or not the advantage
    :param exploration_epsilon: probability of a uniform random valid action during rollouts (Discrete only)
    :param exploration_greedy: in rollouts, take the policy's argmax instead of a sample when not exploring
    :param rollout_buffer_class: Rollout buffer class to use. If ``None``, it will be automatically selected.
    :param rollout_buffer_kwargs: Keyword arguments to pass to the rollout buffer on creation.
    :param stats_window_size: Window size for the rollout logging, specifying the number of episodes to average
        the reported success rate, mean episode length, and mean reward over
    :param tensorboard_log: the log location for tensorboard (if None, no logging)
    :param policy_kwargs: additional arguments to be passed to the policy on creation
    :param verbose: the verbosity level: 0 no output, 1 info, 2 debug
    :param seed: Seed for the pseudo random generators
    :param device: Device (cpu, cuda, ...) on which the code should be run.
        Setting it to auto, the code will be run on the GPU if possible.
    :param _init_setup_model: Whether or not to build the network at the creation of the instance
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        "MlpPolicy": MlpPolicy,
        "CnnPolicy": CnnPolicy,
        "MultiInputPolicy": MultiInputPolicy,
    }

    def __init__(
        self,
        policy: str | type[MaskableActorCriticPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 7e-4,
        n_steps: int = 5,
        gamma: float = 0.99,
        gae_lambda: float = 1.0,
        ent_coef: float = 0.0,
        vf_coef: float = 0.5,
        max_grad_norm: float = 0.5,
        rms_prop_eps: float = 1e-5,
        use_rms_prop: bool = True,
        normalize_advantage: bool = False,
        exploration_epsilon: float = 0.0,
        exploration_greedy: bool = False,
        rollout_buffer_class: type[RolloutBuffer] | None = None,
        rollout_buffer_kwargs: dict[str, Any] | None = None,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ):
        if not 0.0 <= exploration_epsilon <= 1.0:
            raise ValueError(f"exploration_epsilon must be in [0, 1], got {exploration_epsilon}")
        if not (isinstance(n_steps, int) and n_steps >= 1):
            raise ValueError(f"n_steps must be an integer >= 1, got {n_steps!r}")
        env = check_action_space(env, (spaces.Discrete, spaces.MultiDiscrete, spaces.MultiBinary), "MaskableA2C", verbose)
        super().__init__(
            policy,
            env,
            learning_rate=learning_rate,
            n_steps=n_steps,
            batch_size=None,
            n_epochs=1,
            gamma=gamma,
            gae_lambda=gae_lambda,
            normalize_advantage=normalize_advantage,
            ent_coef=ent_coef,
            vf_coef=vf_coef,
            max_grad_norm=max_grad_norm,
            rollout_buffer_class=rollout_buffer_class,
            rollout_buffer_kwargs=rollout_buffer_kwargs,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            seed=seed,
            device=device,
            _init_setup_model=False,
        )
        self.exploration_epsilon = exploration_epsilon
        self.exploration_greedy = exploration_greedy
        # RMSprop as in the original A2C (and SB3's A2C), unless the user chose an optimizer
        if use_rms_prop and "optimizer_class" not in self.policy_kwargs:
            self.policy_kwargs["optimizer_class"] = th.optim.RMSprop
            self.policy_kwargs["optimizer_kwargs"] = dict(alpha=0.99, eps=rms_prop_eps, weight_decay=0)
        if _init_setup_model:
            self._setup_model()

    def _setup_model(self) -> None:
        super()._setup_model()
        if isinstance(self.policy, ObservationMaskMixin):
            self.policy.set_exploration(self.exploration_epsilon, self.exploration_greedy)
        elif self.exploration_epsilon > 0.0 or self.exploration_greedy:
            raise ValueError(
                f"exploration_epsilon/exploration_greedy need a policy from sb3_span.a2c_mask.policies, "
                f"got {type(self.policy).__name__}"
            )

    def train(self) -> None:
        """Update policy using the currently gathered rollout buffer (one gradient step over the whole data)."""
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)

        # This will only loop once (get all data in one go)
        for rollout_data in self.rollout_buffer.get(batch_size=None):
            actions = rollout_data.actions
            if isinstance(self.action_space, spaces.Discrete):
                actions = actions.long().flatten()
            values, log_prob, entropy = self.policy.evaluate_actions(
                rollout_data.observations, actions, action_masks=rollout_data.action_masks
            )
            values = values.flatten()
            advantages = rollout_data.advantages
            if self.normalize_advantage:
                advantages = (advantages - advantages.mean()) / (advantages.std() + 1e-8)

            policy_loss = -(advantages * log_prob).mean()
            value_loss = F.mse_loss(rollout_data.returns, values)
            # Masked entropy: invalid actions contribute nothing (sb3-contrib's MaskableCategorical)
            entropy_loss = -th.mean(-log_prob) if entropy is None else -th.mean(entropy)
            loss = policy_loss + self.ent_coef * entropy_loss + self.vf_coef * value_loss

            self.policy.optimizer.zero_grad()
            loss.backward()
            th.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
            self.policy.optimizer.step()

        explained_var = explained_variance(self.rollout_buffer.values.flatten(), self.rollout_buffer.returns.flatten())
        self._n_updates += 1
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/explained_variance", explained_var)
        self.logger.record("train/entropy_loss", entropy_loss.item())
        self.logger.record("train/policy_loss", policy_loss.item())
        self.logger.record("train/value_loss", value_loss.item())

    def learn(  # type: ignore[override]
        self: SelfMaskableA2C,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 100,
        tb_log_name: str = "MaskableA2C",
        reset_num_timesteps: bool = True,
        use_masking: bool = True,
        progress_bar: bool = False,
    ) -> SelfMaskableA2C:
        """
        Return a trained model (see ``MaskablePPO.learn``).

        :param use_masking: Whether to use invalid action masks during training. An env without an
            ``action_masks()`` method but with an ``"action_mask"`` observation key is masked through the
            observation (this package's policies read it), so contrib's env-method check is skipped.
        """
        obs_masks_only = self.env is not None and has_mask_key(self.observation_space) and not is_masking_supported(self.env)
        if use_masking and obs_masks_only:
            if not isinstance(self.policy, ObservationMaskMixin):
                raise ValueError(
                    "The env has no action_masks() method; observation masks need a policy from "
                    f"sb3_span.a2c_mask.policies, got {type(self.policy).__name__}"
                )
            use_masking = False  # the policy reads the masks from the observation
        return super().learn(
            total_timesteps=total_timesteps,
            callback=callback,
            log_interval=log_interval,
            tb_log_name=tb_log_name,
            reset_num_timesteps=reset_num_timesteps,
            use_masking=use_masking,
            progress_bar=progress_bar,
        )
