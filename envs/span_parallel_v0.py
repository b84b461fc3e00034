"""Versioned PettingZoo module: ``from sb3_span.envs import span_parallel_v0; span_parallel_v0.parallel_env()``."""

from sb3_span.envs.span_parallel import env, parallel_env, raw_env

__all__ = ["env", "parallel_env", "raw_env"]
