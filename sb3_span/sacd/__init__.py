"""SACD: Soft Actor-Critic for discrete actions with invalid-action masking."""

from sb3_span.sacd.policies import CnnPolicy, MlpPolicy, MultiInputPolicy
from sb3_span.sacd.sacd import SACD

__all__ = ["SACD", "CnnPolicy", "MlpPolicy", "MultiInputPolicy"]
