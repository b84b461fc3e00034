"""MaskableA2C: SB3 A2C equivalence, defaults, masked learning, exact masking (also with MaskablePPO), paper exploration,
evaluation, save/load, every registered env, errors."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from masked_update import assert_masked_logits_frozen, rollout_batch
from sb3_contrib import MaskablePPO
from sb3_contrib.common.maskable.policies import MaskableMultiInputActorCriticPolicy
from stable_baselines3 import A2C
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.logger import configure
from stable_baselines3.common.monitor import Monitor
from toy_envs import Corridor, MaskedBanditEnv, MaskedCorridorEnv

from sb3_span import MaskableA2C
from sb3_span.a2c_mask import MultiInputPolicy

th.set_num_threads(1)  # tiny networks: threads cost more than they save on 2 cores

CORRIDOR = dict(step_reward=-0.25)


def test_defaults_follow_sb3_a2c():
    model = MaskableA2C("MultiInputPolicy", MaskedCorridorEnv(), device="cpu")
    reference = A2C("MultiInputPolicy", Corridor(), device="cpu")
    names = ("learning_rate", "n_steps", "gamma", "gae_lambda", "ent_coef", "vf_coef", "max_grad_norm", "normalize_advantage")
    for name in names:
        assert getattr(model, name) == getattr(reference, name), name
    assert (model.learning_rate, model.n_steps, model.ent_coef, model.vf_coef, model.max_grad_norm) == (7e-4, 5, 0.0, 0.5, 0.5)
    optimizer = model.policy.optimizer
    assert isinstance(optimizer, th.optim.RMSprop)
    assert optimizer.defaults["alpha"] == 0.99 and optimizer.defaults["eps"] == 1e-5 and optimizer.defaults["lr"] == 7e-4


def test_update_equals_sb3_a2c_without_masks():
    # With nothing masked the algorithm must reproduce SB3's A2C exactly: same rollouts, same update
    def trained_parameters(algo, **learn_kwargs) -> th.Tensor:
        venv = make_vec_env(Corridor, n_envs=2, seed=0, env_kwargs=dict(dict_obs=False))
        model = algo("MlpPolicy", venv, seed=3, device="cpu")
        model.learn(60, **learn_kwargs)
        return th.nn.utils.parameters_to_vector(model.policy.parameters()).detach()

    expected = trained_parameters(A2C)
    assert th.allclose(trained_parameters(MaskableA2C, use_masking=False), expected, atol=1e-6)


def test_learns_the_masked_corridor_from_observation_masks_only():
    # (with action_masks() as well: tests/test_contracts.py, for every learner)
    venv = make_vec_env(Corridor, n_envs=4, seed=0, env_kwargs=CORRIDOR)
    model = MaskableA2C("MultiInputPolicy", venv, ent_coef=0.01, seed=0, device="cpu").learn(10_000)
    eval_env = MaskedCorridorEnv(**CORRIDOR)
    mean_reward, _ = evaluate_policy(model, Monitor(eval_env), n_eval_episodes=200)  # plain SB3: obs masks
    assert sum(venv.get_attr("n_invalid")) == 0 and eval_env.n_invalid == 0
    always_step = 1.0 + (eval_env.length - 1) * eval_env.step_reward  # best return without the mask: -0.25
    assert mean_reward > always_step + 0.3
    assert mean_reward == pytest.approx(eval_env.optimal_return(), abs=0.06)


def rollout_actions(model: MaskableA2C) -> tuple[np.ndarray, np.ndarray]:
    buffer = model.rollout_buffer
    return buffer.actions.reshape(-1).astype(int), buffer.action_masks.reshape(-1, buffer.mask_dims)


def test_epsilon_one_takes_uniform_valid_actions():
    venv = make_vec_env(MaskedBanditEnv, n_envs=4, seed=0, env_kwargs=dict(n_actions=4))
    model = MaskableA2C("MultiInputPolicy", venv, n_steps=500, exploration_epsilon=1.0, seed=0, device="cpu")
    model.learn(2000)
    actions, masks = rollout_actions(model)
    assert masks[np.arange(len(actions)), actions].all()
    # Uniform over the valid set: P(a) = E[1{a valid} / n_valid] is the same for every action
    assert np.bincount(actions, minlength=4) / len(actions) == pytest.approx([0.25] * 4, abs=0.04)
    assert sum(venv.get_attr("n_invalid")) == 0


def test_greedy_rollouts_take_the_argmax_and_predict_is_unaffected():
    env = MaskedBanditEnv(n_actions=4)
    model = MaskableA2C("MultiInputPolicy", env, n_steps=64, exploration_greedy=True, seed=0, device="cpu")
    model.learn(64)  # a single rollout, collected before the only update
    assert model.policy.exploration_greedy and not model.policy.exploration_epsilon
    buffer = model.rollout_buffer  # flattened by the update to (n_steps * n_envs, ...)
    obs = {key: th.as_tensor(value) for key, value in buffer.observations.items()}
    logits_model = MaskableA2C("MultiInputPolicy", env, n_steps=64, seed=0, device="cpu")  # same initial weights
    with th.no_grad():
        expected = logits_model.policy.get_distribution(obs).get_actions(deterministic=True).numpy()
    assert np.array_equal(buffer.actions.reshape(-1).astype(int), expected)
    # predict() samples as usual: with a uniform initial policy the actions vary across identical states
    sampled = {int(logits_model.predict(env.reset(seed=0)[0])[0]) for _ in range(50)}
    assert len(sampled) > 1


@pytest.mark.parametrize("route", ["explicit", "both"])  # "obs": tests/test_contracts.py
@pytest.mark.parametrize(
    "algo, kwargs",
    [
        (MaskableA2C, dict(ent_coef=0.01, use_rms_prop=False)),
        (MaskableA2C, dict(ent_coef=0.01)),
        (MaskablePPO, dict(n_steps=64, batch_size=40, n_epochs=1, ent_coef=0.01)),
    ],
    ids=["a2c_adam", "a2c_rmsprop", "ppo"],
)
def test_explicit_and_combined_masks_get_zero_probability_and_zero_gradient(algo, kwargs, route):
    # sb3-contrib masks after normalising the logits, which leaves ~1e-9 gradients on masked logits (Adam
    # turns them into real steps); this package's policies must give exact zeros
    model = algo(
        MultiInputPolicy, MaskedBanditEnv(n_actions=6), policy_kwargs=dict(net_arch=[16]), seed=0, device="cpu", **kwargs
    )
    model.set_logger(configure(None, []))
    data, valid = rollout_batch(route=route)
    with th.no_grad():
        probs = model.policy.get_distribution(data.observations, data.action_masks).distribution.probs
    assert th.all(probs[~valid] == 0.0) and th.allclose(probs.sum(dim=1), th.ones(len(valid)))
    model.rollout_buffer.get = lambda batch_size=None: iter([data])  # type: ignore[method-assign]
    # the algorithm's own loss (policy, value and entropy terms) and optimizer step
    assert_masked_logits_frozen(model.policy.action_net, model.policy.action_net, valid, model.train)


def test_all_zero_mask_of_a_multi_discrete_sub_action_raises():
    # (Discrete: tests/test_contracts.py, for every learner). MultiDiscrete: every sub-action needs a valid choice
    multi = MaskableA2C("MlpPolicy", multi_discrete_env(), seed=0, device="cpu")
    grid = np.zeros((2, 2, 2, 2), dtype=np.uint8)
    action, _ = multi.predict(grid, action_masks=np.array([[1, 0, 0, 0, 1], [0, 1, 1, 0, 0]], dtype=bool))
    assert action.tolist() == [[0, 2], [1, 0]]
    with pytest.raises(ValueError, match=r"row\(s\) \[1\]"):
        multi.predict(grid, action_masks=np.array([[1, 0, 0, 0, 1], [1, 1, 0, 0, 0]], dtype=bool))


def test_missing_masks_raise_where_masking_is_promised():
    # learn(use_masking=True), the default, needs masks: a Box env without action_masks() has none
    with pytest.raises(ValueError, match="does not support action masking"):
        MaskableA2C("MlpPolicy", Corridor(dict_obs=False), seed=0, device="cpu").learn(10)
    MaskableA2C("MlpPolicy", Corridor(dict_obs=False), seed=0, device="cpu").learn(10, use_masking=False)  # plain A2C
    # An observation space with an "action_mask" key promises masks: an observation without it is an error
    model = MaskableA2C("MultiInputPolicy", MaskedBanditEnv(n_actions=6), seed=0, device="cpu")
    grid = np.zeros((2, 2, 2), dtype=np.uint8)
    for action_masks in (None, np.ones(6, dtype=bool)):
        with pytest.raises(ValueError, match=r"observation space has an 'action_mask' key.*has none"):
            model.predict({"observation": grid}, action_masks=action_masks)
    # A Box observation without masks promises nothing: predict acts unmasked, as in sb3-contrib
    box = MaskableA2C("MlpPolicy", MaskedBanditEnv(dict_obs=False), seed=0, device="cpu")
    assert 0 <= int(box.predict(grid, action_masks=None)[0]) < 6


def test_save_load_keeps_the_exploration_settings_and_optimiser(tmp_path):
    # (predictions and parameters with the defaults: tests/test_contracts.py, for every learner)
    env = MaskedCorridorEnv(**CORRIDOR)
    model = MaskableA2C("MultiInputPolicy", env, exploration_epsilon=0.05, exploration_greedy=True, seed=0, device="cpu")
    model.learn(200)
    model.save(tmp_path / "a2c.zip")
    loaded = MaskableA2C.load(tmp_path / "a2c.zip", env=env, device="cpu")
    obs = {
        "observation": np.stack([env.grid_for(p) for p in range(6) for _ in (0, 1)]),
        "action_mask": np.stack([env.mask_for(p, jv) for p in range(6) for jv in (False, True)]),
    }
    assert np.array_equal(model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0])
    for p1, p2 in zip(model.policy.parameters(), loaded.policy.parameters(), strict=True):
        assert th.equal(p1, p2)
    assert (loaded.policy.exploration_epsilon, loaded.policy.exploration_greedy) == (0.05, True)
    assert isinstance(loaded.policy.optimizer, th.optim.RMSprop)


def test_bad_arguments_raise():
    with pytest.raises(ValueError, match=r"exploration_epsilon must be in \[0, 1\], got 1\.5"):
        MaskableA2C("MultiInputPolicy", MaskedBanditEnv(), exploration_epsilon=1.5)
    with pytest.raises(ValueError, match="only supports Discrete, MultiDiscrete, MultiBinary action spaces, got Box"):
        MaskableA2C("MlpPolicy", gym.make("Pendulum-v1"))
    with pytest.raises(ValueError, match=r"policy from sb3_span\.a2c_mask\.policies, got MaskableMultiInputActorCriticPolicy"):
        MaskableA2C(MaskableMultiInputActorCriticPolicy, MaskedBanditEnv(), exploration_epsilon=0.1)
    with pytest.raises(ValueError, match="exploration_epsilon > 0 needs a Discrete action space, got MultiDiscrete"):
        MaskableA2C("MlpPolicy", multi_discrete_env(), exploration_epsilon=0.1)


def multi_discrete_env() -> MaskedBanditEnv:
    env = MaskedBanditEnv(dict_obs=False)
    env.action_space = spaces.MultiDiscrete([2, 3])
    return env
