"""Policies that learn the easy construction task (slow: run with ``make test-slow``)."""

import gymnasium as gym
import pytest
import torch

import sb3_span  # noqa: F401
from sb3_span.common.evaluation import greedy_success_by_gap
from sb3_span.common.extractors import TriangleGridCNN

CNN = dict(
    net_arch=[128, 128],
    features_extractor_class=TriangleGridCNN,
    features_extractor_kwargs=dict(n_channels=32, n_conv_layers=2, padding=1),
)


@pytest.fixture(autouse=True)
def one_thread():
    torch.set_num_threads(1)


@pytest.mark.slow
def test_maskable_ppo_learns_to_bridge_gaps_1_and_2():
    from sb3_contrib import MaskablePPO
    from stable_baselines3.common.env_util import make_vec_env

    env = make_vec_env("Span-Easy-v0", n_envs=4, seed=0)
    model = MaskablePPO(
        "MultiInputPolicy",
        env,
        n_steps=128,
        batch_size=128,
        n_epochs=4,
        gamma=0.95,
        learning_rate=5e-4,
        ent_coef=0.01,
        policy_kwargs=CNN,
        seed=0,
    )
    model.learn(12_000)
    assert greedy_success_by_gap(model, gym.make("Span-Easy-v0"), [1, 2]) == {1: 1.0, 2: 1.0}
