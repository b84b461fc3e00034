"""Decentralised training on the PettingZoo env: independent learners, a shared-policy VecEnv and distillation
of a centralised teacher."""

from sb3_span.marl.distillation import CentralisedTeacher, TeacherDistillation
from sb3_span.marl.independent import IndependentLearners
from sb3_span.marl.vec_env import PettingZooVecEnv

__all__ = ["CentralisedTeacher", "IndependentLearners", "PettingZooVecEnv", "TeacherDistillation"]
