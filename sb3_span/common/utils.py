"""Argument checks shared by the algorithms: ValueErrors that name the bad value and what is allowed."""

from __future__ import annotations

import math
from typing import overload

from gymnasium import spaces
from stable_baselines3.common.type_aliases import GymEnv
from stable_baselines3.common.base_class import maybe_make_env

#: Per-state target-entropy scale used by ``target_entropy="auto"``. CleanRL uses 0.89 and reports the
#: paper's 0.98 as less stable; with few valid actions a high scale forces near-uniform play.
DEFAULT_TARGET_ENTROPY_SCALE = 0.89


@overload
def check_action_space(env: GymEnv | str, allowed: tuple[type[spaces.Space], ...], algo: str, verbose: int = 0) -> GymEnv: ...


@overload
def check_action_space(env: None, allowed: tuple[type[spaces.Space], ...], algo: str, verbose: int = 0) -> None: ...


def check_action_space(
    env: GymEnv | str | None, allowed: tuple[type[spaces.Space], ...], algo: str, verbose: int = 0
) -> GymEnv | None:
    """
    Make the env (if given by id) and check its action space before SB3's constructor asserts it.

    :param env: the env, an env id, or None (loading)
    :param allowed: the allowed action-space classes
    :param algo: algorithm name for the message
    :param verbose: verbosity passed to ``maybe_make_env``
    :return: the env (made from its id if needed)
    """
    if env is None:
        return None
    env = maybe_make_env(env, verbose)
    action_space = env.action_space
    if not isinstance(action_space, allowed):
        names = ", ".join(cls.__name__ for cls in allowed)
        raise ValueError(f"{algo} only supports {names} action spaces, got {action_space}")
    return env


def parse_target_entropy(target_entropy: str | float) -> tuple[str, float]:
    """
    Parse SACD's ``target_entropy`` argument.

    :param target_entropy: ``'auto'``, ``'auto_<scale>'`` (scale in (0, 1]: a scale <= 0 would drive the
        temperature to 0, i.e. no entropy regularisation at all) or a finite float (absolute nats)
    :return: ``("scale", s)`` for a per-state target s * log(n_valid), or ``("absolute", value)``
    """
    allowed = "'auto', 'auto_<scale>' with scale in (0, 1] (per-state scale * log(n_valid)) or a float (absolute nats)"
    if isinstance(target_entropy, str):
        if target_entropy == "auto":
            return "scale", DEFAULT_TARGET_ENTROPY_SCALE
        if target_entropy.startswith("auto_"):
            try:
                scale = float(target_entropy[len("auto_") :])
            except ValueError:
                scale = float("nan")
            if 0.0 < scale <= 1.0:
                return "scale", scale
        raise ValueError(f"target_entropy must be {allowed}, got {target_entropy!r}")
    if isinstance(target_entropy, bool) or not isinstance(target_entropy, (int, float)):
        raise ValueError(f"target_entropy must be {allowed}, got {target_entropy!r}")
    if not math.isfinite(target_entropy):
        raise ValueError(f"target_entropy must be {allowed}; a float must be finite, got {target_entropy!r}")
    return "absolute", float(target_entropy)
