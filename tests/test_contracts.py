"""The contracts every masked learner of this package keeps, once per contract, parametrised over SACD,
MaskableA2C and sb3-contrib's MaskablePPO (with this package's policies), as sb3-contrib's test_save_load.py:
every registered env, save/load, masked evaluation, logger keys, a refused action space, masked logits with zero
probability and zero gradient, the all-zero mask, and learning the masked corridor."""

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from masked_update import assert_masked_logits_frozen, replay_batch, rollout_batch
from sb3_contrib import MaskablePPO
from sb3_contrib.common.maskable.evaluation import evaluate_policy as maskable_evaluate_policy
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.logger import configure
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv
from toy_envs import Corridor, EmptyMaskBanditEnv, MaskedBanditEnv, MaskedCorridorEnv, group_id, registered_env_groups

import sb3_span
from sb3_span import SACD, MaskableA2C
from sb3_span.a2c_mask import MlpPolicy, MultiInputPolicy
from sb3_span.algorithms import ALGORITHMS, algorithm_class
from sb3_span.zoo import algos

th.set_num_threads(1)  # tiny networks: threads cost more than they save on 2 cores

CORRIDOR = dict(step_reward=-0.25)  # a step cost above alpha * H for SACD, so that walking in circles does not pay


@dataclass(frozen=True)
class Learner:
    """How the contracts build one algorithm: its policies, small settings, and what it logs."""

    cls: type
    dict_policy: Any  # the Dict-observation policy (masks read from the observation)
    box_policy: Any
    small: dict[str, Any]  # a few updates on a toy env
    logger_keys: tuple[str, ...]
    tb_name: str
    corridor: dict[str, Any] = field(default_factory=dict)  # settings and steps that learn the corridor
    corridor_envs: int = 1
    corridor_steps: int = 0

    def make(self, env, dict_obs: bool = True, **kwargs):
        settings = {**self.small, "policy_kwargs": dict(net_arch=[16]), "seed": 0, "device": "cpu", **kwargs}
        return self.cls(self.dict_policy if dict_obs else self.box_policy, env, **settings)


LEARNERS = {
    "sacd": Learner(
        SACD,
        "MultiInputPolicy",
        "MlpPolicy",
        dict(learning_starts=20, batch_size=16, buffer_size=1000),
        ("train/ent_coef", "train/entropy", "train/critic_loss", "train/actor_loss", "train/target_entropy"),
        "SACD",
        dict(
            learning_starts=200,
            batch_size=64,
            buffer_size=10_000,
            learning_rate=1e-3,
            gamma=0.95,
            policy_kwargs=dict(net_arch=[64, 64]),
        ),
        1,
        1500,
    ),
    "a2c_mask": Learner(
        MaskableA2C,
        "MultiInputPolicy",
        "MlpPolicy",
        dict(n_steps=8),
        ("train/policy_loss", "train/value_loss", "train/entropy_loss", "train/explained_variance"),
        "MaskableA2C",
        dict(ent_coef=0.01, policy_kwargs=dict(net_arch=[64, 64])),
        4,
        10_000,
    ),
    "ppo_mask": Learner(
        MaskablePPO,
        MultiInputPolicy,
        MlpPolicy,
        dict(n_steps=8, batch_size=8, n_epochs=1),
        ("train/policy_gradient_loss", "train/value_loss", "train/entropy_loss", "train/approx_kl"),
        "MaskablePPO",
        dict(n_steps=64, batch_size=64, n_epochs=4, ent_coef=0.01, policy_kwargs=dict(net_arch=[64, 64])),
        4,
        10_000,
    ),
}
ALL = pytest.mark.parametrize("name", sorted(ALGORITHMS))  # the one table: a new row needs a Learner above


def test_the_one_algorithm_table_is_what_the_contracts_the_zoo_and_the_lazy_exports_read():
    assert set(LEARNERS) == set(ALGORITHMS)
    assert all(LEARNERS[name].cls is algorithm_class(name) for name in ALGORITHMS)
    assert algos.OUR_ALGOS == tuple(ALGORITHMS) and set(algos.algorithm_classes()) == set(ALGORITHMS)
    # the shipped algorithms have their Optuna search space (a new one trains without; -optimize refuses it)
    assert set(algos.SAMPLERS) <= set(ALGORITHMS) and {"sacd", "a2c_mask", "ppo_mask"} <= set(algos.SAMPLERS)
    ours = {cls for module, cls in ALGORITHMS.values() if module.startswith("sb3_span.")}
    assert set(sb3_span.__all__) - {"__version__"} == ours
    assert all(getattr(sb3_span, name) is algorithm_class(key) for key, (_, name) in ALGORITHMS.items() if name in ours)
    with pytest.raises(ValueError, match="unknown algorithm 'dqn'; allowed: sacd, a2c_mask, ppo_mask"):
        algorithm_class("dqn")


@ALL
@pytest.mark.parametrize("env_ids", registered_env_groups(), ids=group_id)
def test_trains_on_every_registered_env(name, env_ids):
    # One copy of each id of a group (same spaces) in one vector env, 64 steps each; invalid_action="raise"
    # makes any masked action fail the test
    learner = LEARNERS[name]
    venv = DummyVecEnv([lambda env_id=env_id: Monitor(gym.make(env_id, invalid_action="raise")) for env_id in env_ids])
    model = learner.make(venv, **({"learning_starts": 24 * len(env_ids)} if name == "sacd" else {}))
    model.learn(64 * len(env_ids))
    assert model.num_timesteps == 64 * len(env_ids) and model._n_updates > 0
    assert venv.env_method("get_total_steps") == [64] * len(env_ids)


def corridor_batch(env: Corridor) -> dict[str, np.ndarray]:
    """Every corridor state with the jump valid and invalid: 12 observations."""
    return {
        "observation": np.stack([env.grid_for(p) for p in range(env.length) for _ in (0, 1)]),
        "action_mask": np.stack([env.mask_for(p, jv) for p in range(env.length) for jv in (False, True)]),
    }


@ALL
def test_save_load_identical_predictions(tmp_path, name):
    learner = LEARNERS[name]
    env = MaskedCorridorEnv(**CORRIDOR)
    model = learner.make(env).learn(150)
    model.save(tmp_path / f"{name}.zip")
    loaded = learner.cls.load(tmp_path / f"{name}.zip", env=env, device="cpu")
    obs = corridor_batch(env)
    assert np.array_equal(model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0])
    th.manual_seed(7)
    sampled = model.predict(obs)[0]
    th.manual_seed(7)
    assert np.array_equal(sampled, loaded.predict(obs)[0])  # the same distribution, not only the same argmax
    for p1, p2 in zip(model.policy.parameters(), loaded.policy.parameters(), strict=True):
        assert th.equal(p1, p2)
    loaded.learn(50)  # training continues after loading


@ALL
def test_evaluation_is_masked_by_plain_sb3_and_by_contrib(name):
    # Untrained models: every evaluation action must still be valid, through the observation's mask (plain SB3
    # evaluate_policy) and through action_masks() (sb3-contrib's evaluate_policy, Box observations)
    learner = LEARNERS[name]
    plain_env, contrib_env = MaskedBanditEnv(), MaskedBanditEnv(dict_obs=False)
    evaluate_policy(learner.make(MaskedBanditEnv()), Monitor(plain_env), n_eval_episodes=300, deterministic=False)
    box_model = learner.make(MaskedBanditEnv(dict_obs=False), dict_obs=False)
    maskable_evaluate_policy(box_model, Monitor(contrib_env), n_eval_episodes=300, deterministic=False)
    assert plain_env.n_steps == contrib_env.n_steps == 300
    assert plain_env.n_invalid == 0 and contrib_env.n_invalid == 0


@ALL
def test_logger_keys_and_tensorboard_name(tmp_path, name):
    learner = LEARNERS[name]
    model = learner.make(MaskedBanditEnv(), tensorboard_log=str(tmp_path))
    model.learn(64, log_interval=1)
    assert (tmp_path / f"{learner.tb_name}_1").is_dir()
    model.set_logger(configure(str(tmp_path / "csv"), ["csv"]))
    model.learn(64, log_interval=1, reset_num_timesteps=False)
    header = (tmp_path / "csv" / "progress.csv").read_text().splitlines()[0].split(",")
    assert set(learner.logger_keys) <= set(header)


@ALL
def test_a_continuous_action_space_is_refused_by_name(name):
    # our algorithms raise ValueError; SB3's base class (MaskablePPO) an AssertionError, both naming the space
    with pytest.raises((ValueError, AssertionError), match="Box"):
        LEARNERS[name].make(gym.make("Pendulum-v1"), dict_obs=False)


def _replay_update(model) -> tuple[th.nn.Module, th.nn.Linear, th.Tensor, Callable[[], None]]:
    data, valid = replay_batch()
    with th.no_grad():
        log_probs = model.actor.action_log_probs(data.observations, model.actor.valid_actions(data.observations))
    probs = log_probs.exp()
    assert th.all(probs[~valid] == 0.0) and th.allclose(probs.sum(dim=1), th.ones(len(valid)))
    model.replay_buffer.sample = lambda batch_size, env=None: data  # one real update on this batch
    return (
        model.actor.logits_net,
        model.actor.logits_net[-1],
        valid,
        lambda: model.train(gradient_steps=1, batch_size=len(valid)),
    )


def _rollout_update(model) -> tuple[th.nn.Module, th.nn.Linear, th.Tensor, Callable[[], None]]:
    data, valid = rollout_batch()
    with th.no_grad():
        probs = model.policy.get_distribution(data.observations, data.action_masks).distribution.probs
    assert th.all(probs[~valid] == 0.0) and th.allclose(probs.sum(dim=1), th.ones(len(valid)))
    model.rollout_buffer.get = lambda batch_size=None: iter([data])  # one real update on this batch
    return model.policy.action_net, model.policy.action_net, valid, model.train


@ALL
def test_masked_logits_get_zero_probability_and_zero_gradient(name):
    # sb3-contrib masks after normalising the logits, which leaves ~1e-9 gradients on masked logits (Adam turns
    # them into real steps); with this package's policies every algorithm must give exact zeros, through its own
    # loss and optimiser step
    model = LEARNERS[name].make(
        MaskedBanditEnv(n_actions=6),
        ent_coef=0.01 if name != "sacd" else "auto",
        **({"batch_size": 40} if name == "ppo_mask" else {}),
    )
    model.set_logger(configure(None, []))
    hooked, head, valid, update = (_replay_update if name == "sacd" else _rollout_update)(model)
    assert_masked_logits_frozen(hooked, head, valid, update)


@ALL
def test_all_zero_mask_at_a_state_acted_on_raises(name):
    # Only terminal states may have no valid action, and they are never acted on: acting on one is an error
    learner = LEARNERS[name]
    model = learner.make(MaskedBanditEnv(n_actions=6))
    masks = np.ones((3, 6), dtype=bool)
    masks[1] = False
    obs = {"observation": np.zeros((3, 2, 2, 2), dtype=np.uint8), "action_mask": np.ones((3, 6), dtype=np.int8)}
    for deterministic in (False, True):
        with pytest.raises(ValueError, match=r"no valid action \(all zero\) in row\(s\) \[1\] of a batch of 3"):
            model.predict(obs, deterministic=deterministic, action_masks=masks)
    obs["action_mask"][2] = 0
    with pytest.raises(ValueError, match="only allowed at terminal states"):
        model.predict(obs)
    # a faulty env whose mask is empty: training refuses to act on it (method and observation routes)
    for dict_obs in (True, False):
        env = EmptyMaskBanditEnv(dict_obs=dict_obs)
        with pytest.raises(ValueError, match="no valid action"):
            learner.make(env, dict_obs=dict_obs).learn(5)
        assert env.n_steps == 0


@ALL
def test_learns_the_masked_corridor(name):
    # The jump is the best action by value but masked half of the time, visible only through the mask
    learner = LEARNERS[name]
    venv = make_vec_env(MaskedCorridorEnv, n_envs=learner.corridor_envs, seed=0, env_kwargs=CORRIDOR)
    model = learner.cls(learner.dict_policy, venv, seed=0, device="cpu", **learner.corridor).learn(learner.corridor_steps)
    eval_env = MaskedCorridorEnv(**CORRIDOR)
    mean_reward, _ = evaluate_policy(model, Monitor(eval_env), n_eval_episodes=200)  # plain SB3: obs masks
    assert sum(venv.get_attr("n_invalid")) == 0 and eval_env.n_invalid == 0
    always_step = 1.0 + (eval_env.length - 1) * eval_env.step_reward  # best return without the mask: -0.25
    assert mean_reward > always_step + 0.3
    assert mean_reward == pytest.approx(eval_env.optimal_return(), abs=0.06)  # optimum 0.195
    greedy = [
        int(model.predict(eval_env.observation_for(p, jv), deterministic=True)[0]) in eval_env.optimal_actions(p, jv)
        for p in range(eval_env.length)
        for jv in (False, True)
    ]
    assert all(greedy)


def test_every_learner_is_exported():
    assert sb3_span.SACD is SACD and sb3_span.MaskableA2C is MaskableA2C
