"""Simulator and environments of sb3-span (numpy, scipy and HiGHS only: no torch, no SB3).

Importing this package registers the Gymnasium ids listed in :data:`~sb3_span.envs.registration.ENV_IDS`.
"""

from sb3_span.envs.registration import ENV_IDS, register_envs

register_envs()

__all__ = ["ENV_IDS", "register_envs"]
