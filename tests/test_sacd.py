"""SACD: masked learning, mask safety (zero probability and gradient), per-state target entropy, exact critic target,
save/load, evaluation, every registered env, errors."""

import math

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from masked_update import assert_masked_logits_frozen, replay_batch
from sb3_contrib.common.maskable.evaluation import evaluate_policy as maskable_evaluate_policy
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.logger import configure
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.type_aliases import DictReplayBufferSamples
from toy_envs import (
    Corridor,
    DropMaskKey,
    EmptyMaskBanditEnv,
    MaskedBanditEnv,
    MaskedCorridorEnv,
)

from sb3_span import SACD
from sb3_span.common.buffers import MaskableDictReplayBuffer, MaskableReplayBuffer
from sb3_span.sacd.policies import QHead

th.set_num_threads(1)  # tiny networks: threads cost more than they save on 2 cores

CORRIDOR = dict(step_reward=-0.25)  # a step cost above alpha * H, so that walking in circles does not pay
LEARN_KWARGS = dict(
    learning_starts=200,
    batch_size=64,
    buffer_size=10_000,
    learning_rate=1e-3,
    gamma=0.95,
    policy_kwargs=dict(net_arch=[64, 64]),
    device="cpu",
)


def greedy_matches_optimum(model: SACD, env: Corridor) -> bool:
    for pos in range(env.length):
        for jump_valid in (False, True):
            obs, mask = env.observation_for(pos, jump_valid), env.mask_for(pos, jump_valid)
            action, _ = model.predict(obs, deterministic=True, action_masks=mask)
            if int(action) not in env.optimal_actions(pos, jump_valid):
                return False
    return True


def always_step_return(env: Corridor) -> float:
    """Best return without seeing the mask: a jump is invalid half the time, so never jump."""
    return 1.0 + (env.length - 1) * env.step_reward


@pytest.mark.slow
def test_mask_blind_learner_fails_where_masked_learners_succeed():
    blind_env = Corridor(dict_obs=False, **CORRIDOR)  # no mask anywhere: plain discrete SAC
    blind = SACD("MlpPolicy", blind_env, seed=0, **LEARN_KWARGS).learn(3000)
    blind_reward, _ = evaluate_policy(blind, Monitor(Corridor(dict_obs=False, **CORRIDOR)), n_eval_episodes=200)
    method_env = MaskedCorridorEnv(dict_obs=False, **CORRIDOR)  # masks from action_masks() only
    method = SACD("MlpPolicy", method_env, seed=0, **LEARN_KWARGS).learn(3000)
    assert isinstance(method.replay_buffer, MaskableReplayBuffer)
    method_reward, _ = maskable_evaluate_policy(method, Monitor(MaskedCorridorEnv(dict_obs=False, **CORRIDOR)), 200)
    assert blind_reward < always_step_return(blind_env) + 0.1 < method_reward - 0.2
    assert method_env.n_invalid == 0 and greedy_matches_optimum(method, method_env)


ROUTES = {
    "obs_mask": (dict(dict_obs=True), None, "MultiInputPolicy"),
    "method_mask_box": (dict(dict_obs=False), None, "MlpPolicy"),
    "method_mask_dict": (dict(dict_obs=True), DropMaskKey, "MultiInputPolicy"),
}


@pytest.mark.parametrize("route", sorted(ROUTES))
@pytest.mark.parametrize("n_envs", [1, 3])
def test_never_samples_masked_action(route, n_envs):
    env_kwargs, wrapper, policy = ROUTES[route]
    venv = make_vec_env(MaskedBanditEnv, n_envs=n_envs, seed=0, env_kwargs=env_kwargs, wrapper_class=wrapper)
    model = SACD(policy, venv, learning_starts=150, batch_size=32, policy_kwargs=dict(net_arch=[32]), seed=0, device="cpu")
    model.learn(450)  # warm-up (uniform valid actions), then the policy
    assert sum(venv.get_attr("n_steps")) >= 450
    assert sum(venv.get_attr("n_invalid")) == 0
    if route != "obs_mask":
        assert isinstance(model.replay_buffer, (MaskableReplayBuffer, MaskableDictReplayBuffer))
        # Stored masks stay aligned with their transitions when samples come from several envs
        batch = model.replay_buffer.sample(256)
        actions = batch.actions.long().flatten()
        assert batch.action_masks[th.arange(256), actions].all()


def test_predict_respects_masks():
    model = SACD("MlpPolicy", MaskedBanditEnv(n_actions=6, dict_obs=False), policy_kwargs=dict(net_arch=[16]), seed=0)
    rng = np.random.default_rng(0)
    masks = rng.integers(0, 2, (500, 6)).astype(bool)
    masks[~masks.any(axis=1), 0] = True
    obs = np.zeros((500, 2, 2, 2), dtype=np.uint8)
    for deterministic in (False, True):
        actions, _ = model.predict(obs, deterministic=deterministic, action_masks=masks)
        assert masks[np.arange(500), actions].all()
    dict_model = SACD("MultiInputPolicy", MaskedBanditEnv(n_actions=6), policy_kwargs=dict(net_arch=[16]), seed=0)
    actions, _ = dict_model.predict({"observation": obs, "action_mask": masks.astype(np.int8)})  # mask read from obs
    assert masks[np.arange(500), actions].all()


def test_all_zero_mask_in_the_warm_up_and_of_combined_masks_raises():
    # (an all-zero mask given or observed, and on a faulty env: tests/test_contracts.py, for every learner)
    model = SACD("MlpPolicy", MaskedBanditEnv(n_actions=6, dict_obs=False), policy_kwargs=dict(net_arch=[16]), seed=0)
    masks = np.ones((4, 6), dtype=bool)
    masks[2] = False
    with pytest.raises(ValueError, match=r"no valid action \(all zero\) in row\(s\) \[2\] of a batch of 4"):
        model.predict(np.zeros((4, 2, 2, 2), dtype=np.uint8), action_masks=masks)  # Box observations
    dict_model = SACD("MultiInputPolicy", MaskedBanditEnv(n_actions=6), policy_kwargs=dict(net_arch=[16]), seed=0)
    obs = {"observation": np.zeros((2, 2, 2), dtype=np.uint8), "action_mask": np.zeros(6, dtype=np.int8)}
    obs["action_mask"][3] = 1  # AND of two non-empty masks that leaves nothing valid
    with pytest.raises(ValueError, match="no valid action"):
        dict_model.predict(obs, action_masks=np.eye(6, dtype=bool)[0])
    # A faulty env: warm-up (uniform valid actions) and policy steps both refuse the all-zero mask
    for learning_starts, policy in ((100, "MultiInputPolicy"), (0, "MultiInputPolicy"), (100, "MlpPolicy")):
        env = EmptyMaskBanditEnv(dict_obs=policy == "MultiInputPolicy")
        model = SACD(policy, env, learning_starts=learning_starts, policy_kwargs=dict(net_arch=[16]), seed=0)
        with pytest.raises(ValueError, match="no valid action"):
            model.learn(5)
        assert env.n_steps == 0


def test_observation_without_declared_mask_key_raises():
    model = SACD("MultiInputPolicy", MaskedBanditEnv(n_actions=6), policy_kwargs=dict(net_arch=[16]), seed=0)
    grid = np.zeros((2, 2, 2), dtype=np.uint8)
    for action_masks in (None, np.ones(6, dtype=bool)):
        with pytest.raises(
            ValueError, match=r"observation space has an 'action_mask' key.*has none \(keys \['observation'\]\)"
        ):
            model.predict({"observation": grid}, action_masks=action_masks)
    # Nothing promises masking for a Box observation without action_masks: SACD is then plain discrete SAC
    box_model = SACD("MlpPolicy", Corridor(dict_obs=False), policy_kwargs=dict(net_arch=[16]), seed=0)
    assert not isinstance(box_model.replay_buffer, MaskableReplayBuffer)
    action, _ = box_model.predict(Corridor(dict_obs=False).grid_for(0), action_masks=None)
    assert 0 <= int(action) < 3


@pytest.mark.parametrize("target_entropy, scale", [("auto", 0.89), ("auto_0.5", 0.5), ("auto_1", 1.0)])
def test_target_entropy_per_state(target_entropy, scale):
    model = SACD("MultiInputPolicy", MaskedBanditEnv(n_actions=6), target_entropy=target_entropy, seed=0)
    valid = th.tensor([[1, 1, 1, 1, 1, 1], [1, 0, 1, 0, 0, 0], [0, 0, 0, 1, 0, 0], [0, 0, 0, 0, 0, 0]])
    valid = model.actor.valid_actions({"action_mask": valid}, None)
    expected = [scale * math.log(6), scale * math.log(2), 0.0, scale * math.log(6)]  # all-zero row = all valid
    assert model.target_entropy_for(valid).tolist() == pytest.approx(expected)
    absolute = SACD("MultiInputPolicy", MaskedBanditEnv(n_actions=6), target_entropy=1.8, seed=0)
    assert absolute.target_entropy_for(valid).tolist() == pytest.approx([1.8] * 4)


def two_action_model(**kwargs) -> SACD:
    """SACD whose actor logits are (1, 0) and whose target critics give Q1 = (2, 1), Q2 = (1.5, 3) everywhere."""
    model = SACD("MultiInputPolicy", MaskedBanditEnv(n_actions=2), ent_coef=0.5, gamma=0.9, seed=0, **kwargs)
    with th.no_grad():
        head = model.actor.logits_net[-1]
        head.weight.zero_()
        head.bias.copy_(th.tensor([1.0, 0.0]))
        for q_net, bias in zip(model.critic_target.q_networks, ([2.0, 1.0], [1.5, 3.0]), strict=True):
            q_net.q_out.weight.zero_()
            q_net.q_out.bias.copy_(th.tensor(bias))
    return model


def batch(next_masks: list[list[int]], dones: list[float], rewards: list[float]) -> DictReplayBufferSamples:
    n = len(dones)
    obs = {"observation": th.zeros((n, 2, 2, 2)), "action_mask": th.tensor(next_masks, dtype=th.int8)}
    column = lambda values: th.tensor(values, dtype=th.float32).reshape(-1, 1)  # noqa: E731
    return DictReplayBufferSamples(obs, th.zeros((n, 1)), obs, column(dones), column(rewards))


def test_masked_logits_get_zero_gradient_with_a_fixed_entropy_coefficient():
    # (the learned coefficient: tests/test_contracts.py, for every learner)
    model = SACD("MultiInputPolicy", MaskedBanditEnv(n_actions=6), ent_coef=0.2, policy_kwargs=dict(net_arch=[16]), seed=0)
    model.set_logger(configure(None, []))
    data, valid = replay_batch()
    with th.no_grad():
        log_probs = model.actor.action_log_probs(data.observations, model.actor.valid_actions(data.observations))
    assert th.all(log_probs.exp()[~valid] == 0.0) and th.allclose(log_probs.exp().sum(dim=1), th.ones(len(valid)))
    # One real update on this batch, the gradient of the actor's raw logits at s kept by a hook
    model.replay_buffer.sample = lambda batch_size, env=None: data  # type: ignore[method-assign]
    assert_masked_logits_frozen(
        model.actor.logits_net, model.actor.logits_net[-1], valid, lambda: model.train(gradient_steps=1, batch_size=len(valid))
    )


def test_critic_target_matches_hand_computation():
    model = two_action_model()
    data = batch(next_masks=[[1, 1], [1, 0], [1, 1]], dones=[0.0, 0.0, 1.0], rewards=[0.3, -1.0, 2.0])
    next_valid = model.actor.valid_actions(data.next_observations)
    with th.no_grad():
        target = model._target_q_values(data, next_valid, th.tensor(0.5)).flatten().tolist()
    # Both valid: pi = softmax(1, 0), min Q = (1.5, 1); V = sum pi (min Q - alpha log pi)
    p = math.e / (1 + math.e)
    v_both = p * (1.5 - 0.5 * math.log(p)) + (1 - p) * (1.0 - 0.5 * math.log(1 - p))
    # Only action 0 valid at s': pi = (1, 0) and V = min Q(s', 0) = 1.5, whatever the masked action's Q
    assert target == pytest.approx([0.3 + 0.9 * v_both, -1.0 + 0.9 * 1.5, 2.0], abs=1e-6)


def test_paper_mode_terminal_value_and_lower_bound():
    model = two_action_model(paper_mode=True, target_entropy=1.8, value_lower_bound=1.45)
    data = batch(next_masks=[[1, 1], [0, 0]], dones=[0.0, 1.0], rewards=[0.0, 1.0])
    next_valid = model.actor.valid_actions(data.next_observations)
    with th.no_grad():
        target = model._target_q_values(data, next_valid, th.tensor(0.5)).flatten().tolist()
    p = math.e / (1 + math.e)
    v_both = p * (1.5 - 0.5 * math.log(p)) + (1 - p) * (1.0 - 0.5 * math.log(1 - p))
    # Terminal s' is bootstrapped with alpha * H_target = 0.5 * 1.8 = 0.9, then clamped at 1.45
    assert target == pytest.approx([0.9 * max(v_both, 1.45), 1.0 + 0.9 * 1.45], abs=1e-6)


def test_dueling_head_uses_masked_mean():
    head = QHead(features_dim=4, n_actions=3, net_arch=[8], activation_fn=th.nn.ReLU, dueling=True)
    features = th.randn(5, 4)
    valid = th.tensor([[1, 1, 1], [1, 0, 1], [0, 1, 0], [1, 1, 0], [0, 0, 1]], dtype=th.bool)
    q = head(features, valid)
    value = head.v_out(head.trunk(features)).flatten()
    masked_mean = (q * valid).sum(dim=1) / valid.sum(dim=1)
    assert th.allclose(masked_mean, value, atol=1e-6)  # the valid actions' Q-values average to V(s)


DUELING_HUBER = dict(policy_kwargs=dict(dueling=True, net_arch=[32]), huber_loss=True, ent_coef=0.1)


def test_save_load_keeps_the_dueling_head_and_entropy_settings(tmp_path):
    # (save/load with the defaults: tests/test_contracts.py, for every learner)
    env = MaskedCorridorEnv(**CORRIDOR)
    kwargs = dict(dict(learning_starts=50, batch_size=32, policy_kwargs=dict(net_arch=[32])), **DUELING_HUBER)
    model = SACD("MultiInputPolicy", env, seed=0, device="cpu", **kwargs).learn(150)
    obs = {
        "observation": np.stack([env.grid_for(p) for p in range(6) for _ in (0, 1)]),
        "action_mask": np.stack([env.mask_for(p, jv) for p in range(6) for jv in (False, True)]),
    }
    model.save(tmp_path / "sacd.zip")
    loaded = SACD.load(tmp_path / "sacd.zip", env=env, device="cpu")
    assert np.array_equal(model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0])
    th.manual_seed(7)
    sampled = model.predict(obs)[0]
    th.manual_seed(7)
    assert np.array_equal(sampled, loaded.predict(obs)[0])
    for p1, p2 in zip(model.policy.parameters(), loaded.policy.parameters(), strict=True):
        assert th.equal(p1, p2)
    if model.log_ent_coef is not None:
        assert th.equal(model.log_ent_coef, loaded.log_ent_coef)
    assert loaded.policy.dueling == model.policy.dueling and loaded.target_entropy == model.target_entropy
    loaded.learn(50)  # training continues after loading


def test_replay_buffer_round_trip_and_truncated_next_masks(tmp_path):
    # Method route, episodes of 2 steps: every truncation must store the terminal state's mask, not the reset one
    env = MaskedCorridorEnv(dict_obs=False, max_steps=2, **CORRIDOR)
    model = SACD("MlpPolicy", env, learning_starts=1000, policy_kwargs=dict(net_arch=[16]), seed=0).learn(200)
    buffer = model.replay_buffer
    assert isinstance(buffer, MaskableReplayBuffer)
    n = buffer.pos
    truncated = buffer.timeouts[:n, 0] > 0
    assert truncated.any()
    # "Back" is valid iff the agent is not at position 0 (cell (0, 0, up)) of the stored next observation;
    # the post-reset mask (position 0) would always forbid it
    away_from_start = buffer.next_observations[:n, 0, 0, 0, 0] == 0
    assert np.array_equal(buffer.next_action_masks[:n, 0, Corridor.BACK][truncated], away_from_start[truncated])
    assert away_from_start[truncated].any()
    model.save_replay_buffer(tmp_path / "buffer.pkl")
    model.load_replay_buffer(tmp_path / "buffer.pkl")
    assert np.array_equal(model.replay_buffer.next_action_masks, buffer.next_action_masks)


def test_masked_action_is_a_legal_int_for_one_observation():
    """The one helper for the predict-to-int idiom: the Dict observation's own mask, or the mask given."""
    from sb3_contrib import MaskablePPO

    from sb3_span.common.masking import masked_action

    env = MaskedBanditEnv()
    for model in (
        SACD("MultiInputPolicy", env, policy_kwargs=dict(net_arch=[16]), seed=0),
        MaskablePPO("MultiInputPolicy", env, n_steps=16, batch_size=16, seed=0),
    ):
        for seed in range(20):
            obs, _ = env.reset(seed=seed)
            mask = obs["action_mask"].astype(bool)
            action = masked_action(model, obs, deterministic=False)
            assert type(action) is int and mask[action]
            only = np.zeros_like(mask)
            only[np.flatnonzero(mask)[-1]] = True  # a stricter mask given explicitly wins
            assert masked_action(model, obs, only) == int(np.flatnonzero(mask)[-1])


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(target_entropy="high"), "target_entropy must be 'auto', 'auto_<scale>'.*got 'high'"),
        (dict(target_entropy="auto_x"), "got 'auto_x'"),
        (dict(target_entropy="auto_1.5"), "scale in \\(0, 1\\].*got 'auto_1.5'"),
        (dict(target_entropy=None), "got None"),
        (dict(tau=0.0), "tau must be in \\(0, 1\\].*got 0.0"),
        (dict(tau=1.5), "got 1.5"),
        (dict(ent_coef="auto_-1"), "ent_coef must be 'auto'.*got 'auto_-1'"),
        (dict(ent_coef=None), "ent_coef must be .*got None"),
        (dict(target_update_interval=0), "target_update_interval must be an integer >= 1, got 0"),
        (dict(target_entropy="auto_-0.5"), "scale in \\(0, 1\\].*got 'auto_-0.5'"),
        (dict(target_entropy="auto_0"), "scale in \\(0, 1\\].*got 'auto_0'"),
        (dict(target_entropy="auto_nan"), "got 'auto_nan'"),
        (dict(target_entropy=float("nan")), "a float must be finite, got nan"),
        (dict(reuse_critic_q="yes"), "reuse_critic_q must be True or False, got 'yes'"),
    ],
)
def test_bad_arguments_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SACD("MultiInputPolicy", MaskedBanditEnv(), **kwargs)


def test_non_discrete_action_space_raises():
    with pytest.raises(ValueError, match="SACD only supports Discrete action spaces, got Box"):
        SACD("MlpPolicy", gym.make("Pendulum-v1"))
    with pytest.raises(ValueError, match="only supports Discrete"):
        SACD("MlpPolicy", "Pendulum-v1")
    for space in (spaces.MultiDiscrete([2, 3]), spaces.MultiBinary(3)):
        env = MaskedBanditEnv(dict_obs=False)
        env.action_space = space
        with pytest.raises(ValueError, match=f"SACD only supports Discrete action spaces, got {type(space).__name__}"):
            SACD("MlpPolicy", env)


def _critic_calls(model: SACD) -> list[int]:
    calls = [0]
    model.critic.register_forward_hook(lambda *_: calls.__setitem__(0, calls[0] + 1))
    return calls


class CriticLrSACD(SACD):
    """SACD whose critic learns at its own rate ``critic_lr`` (0: the critic step changes nothing)."""

    critic_lr = 0.0

    def _update_learning_rate(self, optimizers):
        super()._update_learning_rate(optimizers)
        for group in self.critic.optimizer.param_groups:
            group["lr"] = self.critic_lr


def test_reuse_critic_q_saves_a_critic_pass_and_equals_a_second_pass_of_an_unchanged_critic():
    def trained(reuse: bool, critic_lr: float):
        kwargs = {**LEARN_KWARGS, "learning_starts": 1000}
        model = CriticLrSACD("MultiInputPolicy", MaskedCorridorEnv(), seed=3, reuse_critic_q=reuse, **kwargs)
        model.critic_lr = critic_lr
        model.learn(300)  # warm-up only (no update yet): fills the buffer
        calls = _critic_calls(model)
        np.random.seed(0)  # the same replay batch
        model.train(gradient_steps=1, batch_size=64)
        return [p.detach().clone() for p in model.actor.parameters()], calls[0]

    # an unchanged critic (lr 0) gives the same Q before and after its step: the same actor update
    (fresh, fresh_calls), (reused, reused_calls) = trained(False, 0.0), trained(True, 0.0)
    assert (fresh_calls, reused_calls) == (2, 1)  # critic loss (+ actor loss) passes; the target net is another module
    for a, b in zip(fresh, reused, strict=True):
        th.testing.assert_close(a, b)
    # a critic that moves gives the actor other Q-values: the option changes what it claims to change
    (fresh, _), (reused, _) = trained(False, 1e-1), trained(True, 1e-1)
    assert any(not th.allclose(a, b) for a, b in zip(fresh, reused, strict=True))


def test_checkpointed_buffers_keep_only_their_filled_rows_and_load_back_identical(tmp_path):
    """SB3 pickles the whole preallocated buffer at every checkpoint (2.7 GB on experiment 2 however few
    transitions it holds); ours write the filled rows only and grow back to the same buffer, row for row."""
    import pickle

    from stable_baselines3.common.buffers import DictReplayBuffer

    from sb3_span.common.buffers import CompactDictReplayBuffer, CompactReplayBuffer

    env = MaskedCorridorEnv(**CORRIDOR)
    model = SACD(
        "MultiInputPolicy", env, buffer_size=5000, learning_starts=1000, policy_kwargs=dict(net_arch=[16]), seed=0
    ).learn(100)
    buffer = model.replay_buffer
    assert type(buffer) is CompactDictReplayBuffer and buffer.pos == 100 and not buffer.full
    sb3_copy = DictReplayBuffer.__new__(DictReplayBuffer)
    sb3_copy.__dict__.update(buffer.__dict__)
    assert len(pickle.dumps(buffer)) < 0.05 * len(pickle.dumps(sb3_copy))  # 100 of 5,000 rows
    model.save_replay_buffer(tmp_path / "buffer.pkl")
    model.load_replay_buffer(tmp_path / "buffer.pkl")
    loaded = model.replay_buffer
    assert loaded is not buffer and (loaded.pos, loaded.full, loaded.buffer_size) == (100, False, 5000)
    for key in ("observations", "next_observations"):
        for k in buffer.observations:
            np.testing.assert_array_equal(getattr(loaded, key)[k], getattr(buffer, key)[k])
    for name in ("actions", "rewards", "dones", "timeouts"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(buffer, name))
    np.random.seed(3)
    a = buffer.sample(32)
    np.random.seed(3)
    b = loaded.sample(32)
    assert th.equal(a.actions, b.actions) and th.equal(a.observations["observation"], b.observations["observation"])
    model.learn(50, reset_num_timesteps=False)  # and it keeps filling
    assert model.replay_buffer.pos == 150
    # a full buffer pickles whole; the Box and method-mask routes keep their rows too
    small = CompactReplayBuffer(4, spaces.Box(0, 1, (2,)), spaces.Discrete(3))
    for k in range(5):
        small.add(np.full((1, 2), k / 10), np.zeros((1, 2)), np.array([[k % 3]]), np.ones(1), np.zeros(1), [{}])
    again = pickle.loads(pickle.dumps(small))
    assert again.full and np.array_equal(again.observations, small.observations) and again.pos == small.pos == 1
    masked = SACD(
        "MlpPolicy",
        MaskedCorridorEnv(dict_obs=False, max_steps=2, **CORRIDOR),
        buffer_size=500,
        learning_starts=1000,
        policy_kwargs=dict(net_arch=[16]),
        seed=0,
    ).learn(40)
    restored = pickle.loads(pickle.dumps(masked.replay_buffer))
    assert isinstance(restored, MaskableReplayBuffer) and restored.action_masks.shape == (500, 1, 3)
    np.testing.assert_array_equal(restored.action_masks, masked.replay_buffer.action_masks)  # unfilled rows: all valid
    np.testing.assert_array_equal(restored.next_action_masks, masked.replay_buffer.next_action_masks)
