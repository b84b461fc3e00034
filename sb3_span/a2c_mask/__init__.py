"""MaskableA2C: synchronous Advantage Actor-Critic with invalid-action masking."""

from sb3_span.a2c_mask.a2c_mask import MaskableA2C
from sb3_span.a2c_mask.policies import CnnPolicy, MlpPolicy, MultiInputPolicy

__all__ = ["CnnPolicy", "MaskableA2C", "MlpPolicy", "MultiInputPolicy"]
