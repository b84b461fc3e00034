"""Decentralised training on the PettingZoo env: independent learners and a shared-policy VecEnv."""

from sb3_span.marl.independent import IndependentLearners
from sb3_span.marl.vec_env import PettingZooVecEnv

__all__ = ["IndependentLearners", "PettingZooVecEnv"]
