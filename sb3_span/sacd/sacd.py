"""Soft Actor-Critic for discrete actions (SAC-Discrete) with invalid-action masking."""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar, TypeVar

import numpy as np
import torch as th
from gymnasium import spaces
from sb3_contrib.common.maskable.utils import is_masking_supported
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.save_util import load_from_zip_file
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, Schedule
from stable_baselines3.common.utils import get_parameters_by_name, polyak_update

from sb3_span.common.buffers import (
    CompactDictReplayBuffer,
    CompactReplayBuffer,
    MaskableDictReplayBuffer,
    MaskableReplayBuffer,
)
from sb3_span.common.masking import has_mask_key, masked_probs, sample_valid_action
from sb3_span.common.utils import check_action_space
from sb3_span.sacd import losses
from sb3_span.sacd.acting_only import check_acting_only_fit, is_acting_only
from sb3_span.sacd.arguments import check_arguments
from sb3_span.sacd.collection import current_action_masks, infos_with_masks
from sb3_span.sacd.policies import Actor, CnnPolicy, DiscreteCritic, MlpPolicy, MultiInputPolicy, SACDPolicy
from sb3_span.sacd.target_entropy import parse_target_entropy

SelfSACD = TypeVar("SelfSACD", bound="SACD")


class SACD(OffPolicyAlgorithm):
    """
    Soft Actor-Critic for discrete actions (SAC-Discrete) with invalid-action masking.
    Paper: https://arxiv.org/abs/1910.07207 (Christodoulou 2019); structure and defaults from SB3's SAC,
    losses as in CleanRL's ``sac_atari.py``: the critic target, actor loss and temperature loss are exact
    sums over the (masked) action distribution, no action is sampled.

    Masks come from a Dict observation key ``"action_mask"`` (preferred: the replay buffer then stores the
    masks of ``s`` and ``s'``, and plain SB3 evaluation is masked too) or from an ``action_masks()`` env
    method (they are then stored by :class:`~sb3_span.common.buffers.MaskableReplayBuffer`). Masks are applied
    to the policy at ``s`` (actor and temperature losses, sampling) and at ``s'`` (critic target); a masked
    action is never sampled, warm-up included. Acting on a state whose mask is all zero raises a ``ValueError``
    (only terminal states may have one; inside the critic target such a next state counts as all-valid), and so
    does a Dict observation without the ``"action_mask"`` key that the observation space declares. Without any
    mask (Box observation, no ``action_masks()``) SACD is plain discrete SAC.

    :param policy: The policy model to use (MlpPolicy, CnnPolicy, MultiInputPolicy)
    :param env: The environment to learn from (if registered in Gym, can be str); Discrete actions only
    :param learning_rate: learning rate for adam optimizer (actor, critics and temperature),
        it can be a function of the current progress remaining (from 1 to 0)
    :param buffer_size: size of the replay buffer
    :param learning_starts: how many steps of the model to collect transitions for before learning starts
        (uniform random *valid* actions)
    :param batch_size: Minibatch size for each gradient update
    :param tau: the soft update coefficient ("Polyak update", in (0, 1]; 1 is a hard copy)
    :param gamma: the discount factor
    :param train_freq: Update the model every ``train_freq`` steps. Alternatively pass a tuple of frequency and unit
        like ``(5, "step")`` or ``(2, "episode")``.
    :param gradient_steps: How many gradient steps to do after each rollout (``-1``: as many as env steps)
    :param replay_buffer_class: Replay buffer class to use. If ``None``, it is chosen automatically: SB3's
        ``(Dict)ReplayBuffer`` pickled without its unfilled rows (``Compact(Dict)ReplayBuffer``) for masks inside
        the observation, a maskable buffer for ``action_masks()`` envs.
    :param replay_buffer_kwargs: Keyword arguments to pass to the replay buffer on creation.
    :param optimize_memory_usage: Enable a memory efficient variant of the replay buffer (Box observations only)
    :param ent_coef: Entropy coefficient alpha: ``'auto'`` to learn it (``'auto_0.1'``: initial value 0.1), or a float
    :param target_update_interval: update the target networks every ``target_update_interval`` gradient steps,
        counted over the whole run (SB3's SAC counts inside one ``train()`` call, see SB3 #2158)
    :param target_entropy: target entropy when learning ``ent_coef``: ``'auto'`` (per state,
        0.89 * log(number of valid actions), as CleanRL's scale), ``'auto_<scale>'`` (per state,
        scale * log(number of valid actions), scale in (0, 1]) or a finite float (absolute value in nats, as the
        paper's 1.8)
    :param huber_loss: use the Huber loss (delta = 1, as the paper) instead of the squared error for the critics
    :param max_grad_norm: clip the gradient norm of the actor and critic updates (None: no clipping;
        the paper clips the actor at 2)
    :param paper_mode: reproduce the paper's target quirk: a terminal next state gets V = alpha * H_target(s')
        instead of 0 (the paper's relu/elu temperature and unmasked dueling mean are not reproduced)
    :param value_lower_bound: clamp V(s') from below before bootstrapping (the paper uses -2); None: no clamp
    :param reuse_critic_q: the actor loss uses the (detached) Q-values of the critic-loss forward pass, taken
        before the critic step, instead of a second critic pass after it (CleanRL's order); saves about 10 %
        of an update
    :param stats_window_size: Window size for the rollout logging, specifying the number of episodes to average
        the reported success rate, mean episode length, and mean reward over
    :param tensorboard_log: the log location for tensorboard (if None, no logging)
    :param policy_kwargs: additional arguments to be passed to the policy on creation (e.g. ``net_arch``,
        ``dueling``, ``features_extractor_class``)
    :param verbose: Verbosity level: 0 for no output, 1 for info messages, 2 for debug messages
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
    policy: SACDPolicy
    actor: Actor
    critic: DiscreteCritic
    critic_target: DiscreteCritic
    action_space: spaces.Discrete

    def __init__(
        self,
        policy: str | type[SACDPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 3e-4,
        buffer_size: int = 1_000_000,
        learning_starts: int = 100,
        batch_size: int = 256,
        tau: float = 0.005,
        gamma: float = 0.99,
        train_freq: int | tuple[int, str] = 1,
        gradient_steps: int = 1,
        replay_buffer_class: type[ReplayBuffer] | None = None,
        replay_buffer_kwargs: dict[str, Any] | None = None,
        optimize_memory_usage: bool = False,
        ent_coef: str | float = "auto",
        target_update_interval: int = 1,
        target_entropy: str | float = "auto",
        huber_loss: bool = False,
        max_grad_norm: float | None = None,
        paper_mode: bool = False,
        value_lower_bound: float | None = None,
        reuse_critic_q: bool = False,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ):
        check_arguments(
            tau=tau,
            gamma=gamma,
            target_update_interval=target_update_interval,
            max_grad_norm=max_grad_norm,
            reuse_critic_q=reuse_critic_q,
            target_entropy=target_entropy,
            ent_coef=ent_coef,
        )
        env = check_action_space(env, (spaces.Discrete,), "SACD", verbose)
        super().__init__(
            policy,
            env,
            learning_rate,
            buffer_size,
            learning_starts,
            batch_size,
            tau,
            gamma,
            train_freq,
            gradient_steps,
            action_noise=None,
            replay_buffer_class=replay_buffer_class,
            replay_buffer_kwargs=replay_buffer_kwargs,
            optimize_memory_usage=optimize_memory_usage,
            n_steps=1,  # n-step targets would need the mask of the n-th next state
            policy_kwargs=policy_kwargs,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            device=device,
            seed=seed,
            sde_support=False,
            supported_action_spaces=(spaces.Discrete,),
            support_multi_env=True,
        )
        self.ent_coef = ent_coef
        self.target_entropy = target_entropy
        self.target_update_interval = target_update_interval
        self.huber_loss = huber_loss
        self.max_grad_norm = max_grad_norm
        self.paper_mode = paper_mode
        self.value_lower_bound = value_lower_bound
        self.reuse_critic_q = reuse_critic_q
        self.log_ent_coef: th.Tensor | None = None
        self.ent_coef_optimizer: th.optim.Adam | None = None
        # Masks used to pick the last actions (action_masks() route), handed to the replay buffer
        self._last_action_masks: np.ndarray | None = None
        # True once weights without the critics were loaded (an acting-only save): the model predicts, never learns
        self.acting_only = False
        if _init_setup_model:
            self._setup_model()

    def _setup_model(self) -> None:
        if self.replay_buffer_class is None:
            dict_obs = isinstance(self.observation_space, spaces.Dict)
            if self.env is not None and not has_mask_key(self.observation_space) and is_masking_supported(self.env):
                # Masks from an action_masks() method must be stored next to the transitions
                self.replay_buffer_class = MaskableDictReplayBuffer if dict_obs else MaskableReplayBuffer
            else:  # SB3's buffers, checkpointed without their unfilled rows
                self.replay_buffer_class = CompactDictReplayBuffer if dict_obs else CompactReplayBuffer
        super()._setup_model()
        self._create_aliases()
        self.batch_norm_stats = get_parameters_by_name(self.critic, ["running_"])
        self.batch_norm_stats_target = get_parameters_by_name(self.critic_target, ["running_"])
        self._target_entropy_kind, self._target_entropy_value = parse_target_entropy(self.target_entropy)

        if isinstance(self.ent_coef, str):
            init_value = float(self.ent_coef.split("_", 1)[1]) if "_" in self.ent_coef else 1.0
            # Optimise log(alpha), as SB3's SAC (softlearning #37): alpha stays positive
            self.log_ent_coef = th.log(th.ones(1, device=self.device) * init_value).requires_grad_(True)
            self.ent_coef_optimizer = th.optim.Adam([self.log_ent_coef], lr=self.lr_schedule(1))
        else:
            self.ent_coef_tensor = th.tensor(float(self.ent_coef), device=self.device)

    def _create_aliases(self) -> None:
        self.actor = self.policy.actor
        self.critic = self.policy.critic
        self.critic_target = self.policy.critic_target

    def target_entropy_for(self, valid: th.Tensor) -> th.Tensor:
        """
        :param valid: boolean validity of the actions, shape ``(batch, n_actions)``
        :return: the target entropy of each state, shape ``(batch,)``: scale * log(n_valid) or the absolute value
        """
        if self._target_entropy_kind == "absolute":
            return th.full((valid.shape[0],), self._target_entropy_value, device=valid.device)
        # One valid action gives a target of 0: such states do not push alpha up
        return self._target_entropy_value * th.log(valid.sum(dim=1).float())

    def _target_q_values(self, replay_data: Any, next_valid: th.Tensor, ent_coef: th.Tensor) -> th.Tensor:
        """
        Soft TD target y = r + gamma * (1 - done) * V(s') (:func:`~sb3_span.sacd.losses.soft_td_target`) under the
        target critics, with this model's ``paper_mode`` and ``value_lower_bound``.

        :param replay_data: a replay-buffer sample (rewards, dones, next_observations, discounts)
        :param next_valid: boolean validity of the actions at s'
        :param ent_coef: the entropy coefficient alpha
        :return: targets of shape ``(batch, 1)``
        """
        next_log_probs = self.actor.action_log_probs(replay_data.next_observations, next_valid)
        next_q = losses.min_q(self.critic_target(replay_data.next_observations, next_valid))
        return losses.soft_td_target(
            next_log_probs,
            next_q,
            next_valid,
            ent_coef,
            replay_data.rewards,
            replay_data.dones,
            replay_data.discounts if replay_data.discounts is not None else self.gamma,
            terminal_entropy=self.target_entropy_for(next_valid) if self.paper_mode else None,
            value_lower_bound=self.value_lower_bound,
        )

    def _step(self, optimizer: th.optim.Optimizer, loss: th.Tensor, parameters: Any) -> None:
        optimizer.zero_grad()
        loss.backward()
        if self.max_grad_norm is not None:
            th.nn.utils.clip_grad_norm_(parameters, self.max_grad_norm)
        optimizer.step()

    def train(self, gradient_steps: int, batch_size: int = 64) -> None:
        self.policy.set_training_mode(True)
        optimizers: list[th.optim.Optimizer] = [self.actor.optimizer, self.critic.optimizer]
        if self.ent_coef_optimizer is not None:
            optimizers.append(self.ent_coef_optimizer)
        self._update_learning_rate(optimizers)

        logs: dict[str, list[float]] = {k: [] for k in ("ent_coef", "entropy", "target_entropy", "critic", "actor", "alpha")}
        for _ in range(gradient_steps):
            replay_data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)  # type: ignore[union-attr]
            # Masks from the observations (Dict route) or stored beside them (action_masks() route)
            valid = self.actor.valid_actions(replay_data.observations, getattr(replay_data, "action_masks", None))
            next_masks = getattr(replay_data, "next_action_masks", None)
            next_valid = self.actor.valid_actions(replay_data.next_observations, next_masks)

            log_probs = self.actor.action_log_probs(replay_data.observations, valid)
            probs = masked_probs(log_probs, valid)
            entropy = losses.masked_entropy(probs, log_probs, valid)
            target_entropy = self.target_entropy_for(valid)

            if self.ent_coef_optimizer is not None and self.log_ent_coef is not None:
                # Detach alpha from the graph so that other losses do not change it (softlearning #60)
                ent_coef = th.exp(self.log_ent_coef.detach())
                ent_coef_loss = losses.temperature_loss(self.log_ent_coef, entropy, target_entropy)
                self.ent_coef_optimizer.zero_grad()
                ent_coef_loss.backward()
                self.ent_coef_optimizer.step()
                logs["alpha"].append(ent_coef_loss.item())
            else:
                ent_coef = self.ent_coef_tensor

            with th.no_grad():
                target_q = self._target_q_values(replay_data, next_valid, ent_coef)
            actions = replay_data.actions.long().reshape(-1, 1)
            all_q = self.critic(replay_data.observations, valid)
            current_q = [q.gather(1, actions) for q in all_q]
            critic_loss = losses.critic_loss(current_q, target_q, self.huber_loss)
            self._step(self.critic.optimizer, critic_loss, self.critic.parameters())

            # Expectation over actions instead of reparameterisation; Q is a constant for the actor
            if self.reuse_critic_q:
                min_q = losses.min_q(tuple(q.detach() for q in all_q))
            else:
                with th.no_grad():
                    min_q = losses.min_q(self.critic(replay_data.observations, valid))
            actor_loss = losses.actor_loss(probs, log_probs, min_q, valid, ent_coef)
            self._step(self.actor.optimizer, actor_loss, self.actor.parameters())

            self._n_updates += 1
            if self._n_updates % self.target_update_interval == 0:
                polyak_update(self.critic.parameters(), self.critic_target.parameters(), self.tau)
                # Copy running stats, see SB3 #996
                polyak_update(self.batch_norm_stats, self.batch_norm_stats_target, 1.0)

            for key, value in (("ent_coef", ent_coef), ("entropy", entropy.mean()), ("target_entropy", target_entropy.mean())):
                logs[key].append(value.item())
            logs["critic"].append(critic_loss.item())
            logs["actor"].append(actor_loss.item())

        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/ent_coef", np.mean(logs["ent_coef"]))
        self.logger.record("train/entropy", np.mean(logs["entropy"]))
        self.logger.record("train/target_entropy", np.mean(logs["target_entropy"]))
        self.logger.record("train/actor_loss", np.mean(logs["actor"]))
        self.logger.record("train/critic_loss", np.mean(logs["critic"]))
        if len(logs["alpha"]) > 0:
            self.logger.record("train/ent_coef_loss", np.mean(logs["alpha"]))

    def _sample_action(
        self,
        learning_starts: int,
        action_noise: ActionNoise | None = None,
        n_envs: int = 1,
    ) -> tuple[np.ndarray, np.ndarray]:
        # SB3 samples the warm-up actions unmasked and calls predict() without masks: both must see the masks
        masks = current_action_masks(self._last_obs, self.env)
        self._last_action_masks = masks
        if self.num_timesteps < learning_starts:
            env_masks = [None] * n_envs if masks is None else list(masks)
            action = np.array([sample_valid_action(self.action_space, mask) for mask in env_masks])
        else:
            assert self._last_obs is not None, "self._last_obs was not set"
            action, _ = self.predict(self._last_obs, deterministic=False, action_masks=masks)
        return action, action

    def _store_transition(
        self,
        replay_buffer: ReplayBuffer,
        buffer_action: np.ndarray,
        new_obs: np.ndarray | dict[str, np.ndarray],
        reward: np.ndarray,
        dones: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        if isinstance(replay_buffer, (MaskableReplayBuffer, MaskableDictReplayBuffer)) and self.env is not None:
            infos = infos_with_masks(infos, dones, self._last_action_masks, self.env)
        super()._store_transition(replay_buffer, buffer_action, new_obs, reward, dones, infos)

    def predict(  # type: ignore[override]
        self,
        observation: np.ndarray | dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
        action_masks: np.ndarray | None = None,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """
        Get the policy action from an observation. A Dict observation's ``"action_mask"`` is always applied;
        ``action_masks`` (sb3-contrib's keyword, e.g. from ``get_action_masks(env)``) is combined with it by AND.

        :param observation: the input observation
        :param state: unused (no recurrent policy)
        :param episode_start: unused
        :param deterministic: masked argmax instead of a sample
        :param action_masks: optional masks, ``True``/1 = valid
        :return: the model's action and the (unchanged) state
        """
        return self.policy.predict(observation, state, episode_start, deterministic, action_masks=action_masks)

    def learn(
        self: SelfSACD,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 4,
        tb_log_name: str = "SACD",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfSACD:
        if self.acting_only:
            raise ValueError(
                "this SACD model was loaded from an acting-only save (actor weights, no critics): it can "
                "predict but not learn; continue training from a full checkpoint of the run instead"
            )
        return super().learn(
            total_timesteps=total_timesteps,
            callback=callback,
            log_interval=log_interval,
            tb_log_name=tb_log_name,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )

    def set_parameters(
        self,
        load_path_or_dict: str | Path | dict[str, Any],
        exact_match: bool = True,
        device: th.device | str = "auto",
    ) -> None:
        """SB3's ``set_parameters``; also takes an acting-only save (a policy state without the critics).

        Such a state must hold every actor entry (checked as ``exact_match`` asks); the critics keep their
        initial weights and ``acting_only`` becomes True, so that ``learn`` refuses.
        """
        if isinstance(load_path_or_dict, dict):
            params: dict[str, Any] = load_path_or_dict
        else:
            _, loaded, _ = load_from_zip_file(load_path_or_dict, device=device, load_data=False)
            params = dict(loaded or {})
        policy_state: dict[str, th.Tensor] | None = params.get("policy")
        if policy_state is None or not is_acting_only(policy_state):
            super().set_parameters(params, exact_match=exact_match, device=device)
            return
        if exact_match:
            check_acting_only_fit(policy_state, self.policy.state_dict())
        self.policy.load_state_dict(policy_state, strict=False)
        rest = {name: value for name, value in params.items() if name != "policy"}
        if rest:
            super().set_parameters(rest, exact_match=False, device=device)
        self.acting_only = True

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "actor", "critic", "critic_target", "_last_action_masks"]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        state_dicts = ["policy", "actor.optimizer", "critic.optimizer"]
        if self.ent_coef_optimizer is not None:
            return [*state_dicts, "ent_coef_optimizer"], ["log_ent_coef"]
        return state_dicts, ["ent_coef_tensor"]
