"""Argument checks shared by the algorithms: ValueErrors that name the bad value and what is allowed."""

from __future__ import annotations

from typing import overload

from gymnasium import spaces
from stable_baselines3.common.base_class import maybe_make_env
from stable_baselines3.common.type_aliases import GymEnv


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
