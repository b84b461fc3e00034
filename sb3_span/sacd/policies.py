"""Policies for SACD: a categorical actor and twin critics that output Q(s, ·) for every action.

The shapes follow SB3's SAC (``Actor``, ``ContinuousCritic``, ``SACPolicy``) with DQN's all-actions Q head:
there is no reparameterisation in discrete SAC, every expectation is an exact sum over actions.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import BaseModel, BasePolicy
from stable_baselines3.common.torch_layers import (
    BaseFeaturesExtractor,
    CombinedExtractor,
    FlattenExtractor,
    NatureCNN,
    create_mlp,
    get_actor_critic_arch,
)
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from torch import nn

from sb3_span.common.masking import HUGE_NEG, all_valid, check_mask_key, resolve_action_masks

MaybeMasks = np.ndarray | th.Tensor | None


def _valid_or_all(
    obs: PyTorchObs, action_masks: MaybeMasks, n_actions: int, device: th.device, on_empty: str = "all_valid"
) -> th.Tensor:
    valid = resolve_action_masks(obs, action_masks, n_actions, device, on_empty=on_empty)
    if valid is None:
        batch_size = next(iter(obs.values())).shape[0] if isinstance(obs, dict) else obs.shape[0]
        valid = all_valid(batch_size, n_actions, device)
    return valid


class Actor(BasePolicy):
    """
    Categorical actor for SACD: features extractor, MLP, one logit per action; invalid logits set to ``HUGE_NEG``.

    :param observation_space: Observation space
    :param action_space: Discrete action space
    :param net_arch: Hidden layer sizes
    :param features_extractor: Network to extract features
    :param features_dim: Number of features
    :param activation_fn: Activation function
    :param normalize_images: Whether to normalize images or not, dividing by 255.0 (True by default)
    """

    action_space: spaces.Discrete

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Discrete,
        net_arch: list[int],
        features_extractor: BaseFeaturesExtractor,
        features_dim: int,
        activation_fn: type[nn.Module] = nn.ReLU,
        normalize_images: bool = True,
    ):
        super().__init__(
            observation_space, action_space, features_extractor=features_extractor, normalize_images=normalize_images
        )
        self.net_arch = net_arch
        self.features_dim = features_dim
        self.activation_fn = activation_fn
        self.n_actions = int(action_space.n)
        self.logits_net = nn.Sequential(*create_mlp(features_dim, self.n_actions, net_arch, activation_fn))

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            dict(
                net_arch=self.net_arch,
                features_dim=self.features_dim,
                activation_fn=self.activation_fn,
                features_extractor=self.features_extractor,
            )
        )
        return data

    def valid_actions(self, obs: PyTorchObs, action_masks: MaybeMasks = None, on_empty: str = "all_valid") -> th.Tensor:
        """
        :param obs: observation batch (its ``"action_mask"`` key, if any, is used)
        :param action_masks: explicit masks, combined with the observation's by AND
        :param on_empty: a row without any valid action is all-valid (``"all_valid"``: learning, terminal
            next states) or an error (``"raise"``: acting)
        :return: boolean validity of every action, shape ``(batch, n_actions)`` (all True without masks)
        """
        return _valid_or_all(obs, action_masks, self.n_actions, self.device, on_empty)

    def action_log_probs(self, obs: PyTorchObs, valid: th.Tensor) -> th.Tensor:
        """
        :param obs: observation batch
        :param valid: boolean validity from :meth:`valid_actions`
        :return: log pi(a|s) for every action; invalid actions get exactly zero probability
        """
        logits = self.logits_net(self.extract_features(obs, self.features_extractor))
        logits = th.where(valid, logits, th.as_tensor(HUGE_NEG, dtype=logits.dtype, device=logits.device))
        return th.log_softmax(logits, dim=-1)

    def forward(self, obs: PyTorchObs, deterministic: bool = False, action_masks: MaybeMasks = None) -> th.Tensor:
        # Acting: an all-zero mask is an error here (only terminal states, never acted on, may have one)
        log_probs = self.action_log_probs(obs, self.valid_actions(obs, action_masks, on_empty="raise"))
        if deterministic:
            return th.argmax(log_probs, dim=1)
        return th.distributions.Categorical(logits=log_probs).sample()

    def _predict(  # type: ignore[override]
        self, observation: PyTorchObs, deterministic: bool = False, action_masks: MaybeMasks = None
    ) -> th.Tensor:
        return self(observation, deterministic, action_masks)


class QHead(nn.Module):
    """
    MLP giving Q(s, ·); with ``dueling`` it is V(s) + A(s, ·) - mean of A over the *valid* actions
    (the paper averages over all actions, masked or not, which lets invalid advantages shift valid Q-values).

    :param features_dim: Number of input features
    :param n_actions: Number of actions
    :param net_arch: Hidden layer sizes
    :param activation_fn: Activation function
    :param dueling: Whether to use a dueling head
    """

    def __init__(self, features_dim: int, n_actions: int, net_arch: list[int], activation_fn: type[nn.Module], dueling: bool):
        super().__init__()
        self.trunk = nn.Sequential(*create_mlp(features_dim, -1, net_arch, activation_fn))
        last_dim = net_arch[-1] if len(net_arch) > 0 else features_dim
        self.q_out = nn.Linear(last_dim, n_actions)
        self.v_out = nn.Linear(last_dim, 1) if dueling else None

    def forward(self, features: th.Tensor, valid: th.Tensor | None = None) -> th.Tensor:
        latent = self.trunk(features)
        out = self.q_out(latent)
        if self.v_out is None:
            return out
        if valid is None:
            mean_adv = out.mean(dim=1, keepdim=True)
        else:
            mean_adv = (out * valid).sum(dim=1, keepdim=True) / valid.sum(dim=1, keepdim=True)
        return self.v_out(latent) + out - mean_adv


class DiscreteCritic(BaseModel):
    """
    ``n_critics`` Q-networks over a common features extractor, each returning Q(s, ·) for all actions.

    :param observation_space: Observation space
    :param action_space: Discrete action space
    :param net_arch: Hidden layer sizes
    :param features_extractor: Network to extract features
    :param features_dim: Number of features
    :param activation_fn: Activation function
    :param normalize_images: Whether to normalize images or not, dividing by 255.0 (True by default)
    :param n_critics: Number of critic networks to create
    :param share_features_extractor: Whether the features extractor is shared with the actor; it is then
        trained by the actor loss only (as in SB3's SAC)
    :param dueling: Whether to use dueling heads
    """

    action_space: spaces.Discrete
    features_extractor: BaseFeaturesExtractor  # required by __init__ (as in SB3's ContinuousCritic)

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Discrete,
        net_arch: list[int],
        features_extractor: BaseFeaturesExtractor,
        features_dim: int,
        activation_fn: type[nn.Module] = nn.ReLU,
        normalize_images: bool = True,
        n_critics: int = 2,
        share_features_extractor: bool = False,
        dueling: bool = False,
    ):
        super().__init__(
            observation_space, action_space, features_extractor=features_extractor, normalize_images=normalize_images
        )
        self.share_features_extractor = share_features_extractor
        self.n_critics = n_critics
        self.q_networks: list[QHead] = []
        for idx in range(n_critics):
            q_net = QHead(features_dim, int(action_space.n), net_arch, activation_fn, dueling)
            self.add_module(f"qf{idx}", q_net)
            self.q_networks.append(q_net)

    def forward(self, obs: PyTorchObs, valid: th.Tensor | None = None) -> tuple[th.Tensor, ...]:
        # A shared features extractor is trained by the actor loss only (see SB3's ContinuousCritic)
        with th.set_grad_enabled(not self.share_features_extractor):
            features = self.extract_features(obs, self.features_extractor)
        return tuple(q_net(features, valid) for q_net in self.q_networks)


class SACDPolicy(BasePolicy):
    """
    Policy class (actor, twin critics and their targets) for SACD.

    :param observation_space: Observation space
    :param action_space: Discrete action space
    :param lr_schedule: Learning rate schedule (could be constant)
    :param net_arch: The specification of the actor and critic networks (a list, or ``dict(pi=..., qf=...)``)
    :param activation_fn: Activation function
    :param features_extractor_class: Features extractor to use
    :param features_extractor_kwargs: Keyword arguments to pass to the features extractor
    :param normalize_images: Whether to normalize images or not, dividing by 255.0 (True by default)
    :param optimizer_class: The optimizer to use, ``th.optim.Adam`` by default
    :param optimizer_kwargs: Additional keyword arguments, excluding the learning rate, to pass to the optimizer
    :param n_critics: Number of critic networks to create
    :param share_features_extractor: Whether to share the features extractor between the actor and the critic
    :param dueling: Whether the critics use dueling heads (masked mean of the advantages)
    """

    actor: Actor
    critic: DiscreteCritic
    critic_target: DiscreteCritic
    action_space: spaces.Discrete

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Discrete,
        lr_schedule: Schedule,
        net_arch: list[int] | dict[str, list[int]] | None = None,
        activation_fn: type[nn.Module] = nn.ReLU,
        features_extractor_class: type[BaseFeaturesExtractor] = FlattenExtractor,
        features_extractor_kwargs: dict[str, Any] | None = None,
        normalize_images: bool = True,
        optimizer_class: type[th.optim.Optimizer] = th.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
        n_critics: int = 2,
        share_features_extractor: bool = False,
        dueling: bool = False,
    ):
        super().__init__(
            observation_space,
            action_space,
            features_extractor_class,
            features_extractor_kwargs,
            optimizer_class=optimizer_class,
            optimizer_kwargs=optimizer_kwargs,
            normalize_images=normalize_images,
        )
        if net_arch is None:
            net_arch = [256, 256]
        actor_arch, critic_arch = get_actor_critic_arch(net_arch)
        self.net_arch = net_arch
        self.activation_fn = activation_fn
        self.share_features_extractor = share_features_extractor
        self.dueling = dueling
        net_args = dict(
            observation_space=self.observation_space,
            action_space=self.action_space,
            activation_fn=activation_fn,
            normalize_images=normalize_images,
        )
        self.actor_kwargs = dict(net_args, net_arch=actor_arch)
        self.critic_kwargs = dict(
            net_args,
            net_arch=critic_arch,
            n_critics=n_critics,
            share_features_extractor=share_features_extractor,
            dueling=dueling,
        )
        self._build(lr_schedule)

    def _build(self, lr_schedule: Schedule) -> None:
        self.actor = self.make_actor()
        self.actor.optimizer = self.optimizer_class(
            self.actor.parameters(),
            lr=lr_schedule(1),
            **self.optimizer_kwargs,  # type: ignore[call-arg]
        )
        if self.share_features_extractor:
            self.critic = self.make_critic(features_extractor=self.actor.features_extractor)
            # The shared extractor is optimised by the actor only (as in SAC)
            critic_parameters = [param for name, param in self.critic.named_parameters() if "features_extractor" not in name]
        else:
            self.critic = self.make_critic(features_extractor=None)
            critic_parameters = list(self.critic.parameters())
        # The target never shares the extractor: it must lag behind the online networks
        self.critic_target = self.make_critic(features_extractor=None)
        self.critic_target.load_state_dict(self.critic.state_dict())
        self.critic.optimizer = self.optimizer_class(
            critic_parameters,
            lr=lr_schedule(1),
            **self.optimizer_kwargs,  # type: ignore[call-arg]
        )
        self.critic_target.set_training_mode(False)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            dict(
                net_arch=self.net_arch,
                activation_fn=self.activation_fn,
                n_critics=self.critic_kwargs["n_critics"],
                share_features_extractor=self.share_features_extractor,
                dueling=self.dueling,
                lr_schedule=self._dummy_schedule,  # not needed for loading the policy alone
                optimizer_class=self.optimizer_class,
                optimizer_kwargs=self.optimizer_kwargs,
                features_extractor_class=self.features_extractor_class,
                features_extractor_kwargs=self.features_extractor_kwargs,
            )
        )
        return data

    def make_actor(self, features_extractor: BaseFeaturesExtractor | None = None) -> Actor:
        actor_kwargs = self._update_features_extractor(self.actor_kwargs, features_extractor)
        return Actor(**actor_kwargs).to(self.device)

    def make_critic(self, features_extractor: BaseFeaturesExtractor | None = None) -> DiscreteCritic:
        critic_kwargs = self._update_features_extractor(self.critic_kwargs, features_extractor)
        return DiscreteCritic(**critic_kwargs).to(self.device)

    def forward(self, obs: PyTorchObs, deterministic: bool = False, action_masks: MaybeMasks = None) -> th.Tensor:
        return self._predict(obs, deterministic=deterministic, action_masks=action_masks)

    def _predict(  # type: ignore[override]
        self, observation: PyTorchObs, deterministic: bool = False, action_masks: MaybeMasks = None
    ) -> th.Tensor:
        return self.actor(observation, deterministic, action_masks)

    def predict(  # type: ignore[override]
        self,
        observation: np.ndarray | dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
        action_masks: np.ndarray | None = None,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """
        Get the policy action from an observation, as SB3's ``BasePolicy.predict`` plus sb3-contrib's ``action_masks``.

        :param observation: the input observation (a Dict observation may carry its own ``"action_mask"``)
        :param state: unused (no recurrent policy), returned as is
        :param episode_start: unused
        :param deterministic: whether to return the masked argmax instead of a sample
        :param action_masks: optional masks (``True``/1 = valid), combined with an observation mask by AND
        :return: the model's action and the (unchanged) state
        :raises ValueError: if a state to act on has an all-zero mask, or if the observation space has an
            ``"action_mask"`` key that a Dict observation lacks
        """
        check_mask_key(self.observation_space, observation)
        self.set_training_mode(False)
        if isinstance(observation, tuple) and len(observation) == 2 and isinstance(observation[1], dict):
            raise ValueError(
                "You have passed a tuple to the predict() function instead of a Numpy array or a Dict. "
                "You are probably mixing Gym API with SB3 VecEnv API: `obs, info = env.reset()` (Gym) "
                "vs `obs = vec_env.reset()` (SB3 VecEnv)."
            )
        obs_tensor, vectorized_env = self.obs_to_tensor(observation)
        with th.no_grad():
            actions = self._predict(obs_tensor, deterministic=deterministic, action_masks=action_masks)
        shape = self.action_space.shape
        assert shape is not None  # () for a Discrete space
        actions_np = actions.cpu().numpy().reshape((-1, *shape))
        if not vectorized_env:
            actions_np = actions_np.squeeze(axis=0)
        return actions_np, state

    def set_training_mode(self, mode: bool) -> None:
        self.actor.set_training_mode(mode)
        self.critic.set_training_mode(mode)
        self.training = mode


MlpPolicy = SACDPolicy


class CnnPolicy(SACDPolicy):
    """SACD policy with SB3's ``NatureCNN`` features extractor by default (image observations)."""

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Discrete,
        lr_schedule: Schedule,
        net_arch: list[int] | dict[str, list[int]] | None = None,
        activation_fn: type[nn.Module] = nn.ReLU,
        features_extractor_class: type[BaseFeaturesExtractor] = NatureCNN,
        features_extractor_kwargs: dict[str, Any] | None = None,
        normalize_images: bool = True,
        optimizer_class: type[th.optim.Optimizer] = th.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
        n_critics: int = 2,
        share_features_extractor: bool = False,
        dueling: bool = False,
    ):
        super().__init__(
            observation_space,
            action_space,
            lr_schedule,
            net_arch,
            activation_fn,
            features_extractor_class,
            features_extractor_kwargs,
            normalize_images,
            optimizer_class,
            optimizer_kwargs,
            n_critics,
            share_features_extractor,
            dueling,
        )


class MultiInputPolicy(SACDPolicy):
    """SACD policy for Dict observations, with SB3's ``CombinedExtractor`` by default (it also reads the mask key)."""

    def __init__(
        self,
        observation_space: spaces.Dict,
        action_space: spaces.Discrete,
        lr_schedule: Schedule,
        net_arch: list[int] | dict[str, list[int]] | None = None,
        activation_fn: type[nn.Module] = nn.ReLU,
        features_extractor_class: type[BaseFeaturesExtractor] = CombinedExtractor,
        features_extractor_kwargs: dict[str, Any] | None = None,
        normalize_images: bool = True,
        optimizer_class: type[th.optim.Optimizer] = th.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
        n_critics: int = 2,
        share_features_extractor: bool = False,
        dueling: bool = False,
    ):
        super().__init__(
            observation_space,
            action_space,
            lr_schedule,
            net_arch,
            activation_fn,
            features_extractor_class,
            features_extractor_kwargs,
            normalize_images,
            optimizer_class,
            optimizer_kwargs,
            n_critics,
            share_features_extractor,
            dueling,
        )
