"""Greedy, mask-aware episodes of a trained model (used by the metrics callback, ``sb3-span-enjoy``, the
experiments and the decentralised runs)."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

import numpy as np

from sb3_span.common.masking import masked_action


def size_agnostic(model) -> bool:
    """Whether ``model``'s features extractor runs on a grid of any size (a class attribute ``size_agnostic``,
    e.g. :class:`~sb3_span.common.extractors.SupportCropCNN`)."""
    return bool(getattr(model.policy_kwargs.get("features_extractor_class"), "size_agnostic", False))


def load_for_env(cls, path, env, device: str = "cpu"):
    """``cls.load(path)`` for ``env``: a model whose extractor is size-agnostic is loaded with ``env``'s
    observation space when its own grid has another size (the weights do not depend on it).

    :raises ValueError: the grids differ and the extractor reads a grid of fixed size
    """
    model = cls.load(path, device=device)
    if model.observation_space == env.observation_space:
        return model
    if not size_agnostic(model):
        extractor = getattr(model.policy_kwargs.get("features_extractor_class"), "__name__", "the default extractor")
        raise ValueError(
            f"the model was trained on observations {model.observation_space}, the env gives {env.observation_space}, "
            f"and its extractor {extractor} reads a grid of fixed size; allowed: the env kwargs it was trained with, "
            "or an agent with a size-agnostic extractor (SupportCropCNN)"
        )
    return cls.load(path, device=device, custom_objects={"observation_space": env.observation_space})


def greedy_episode(
    model,
    env,
    gap: int,
    seed: int | None = None,
    first_action: int | None = None,
    deterministic: bool = True,
    frames: list | None = None,
) -> dict[str, Any]:
    """Play one episode with masks; returns the final info (with ``return`` and ``actions`` added).

    :param first_action: force this first action (the paper's Figure 14 robustness test); must be legal
    :param frames: if a list is given, rendered RGB frames are appended (env needs render_mode="rgb_array")
    """
    obs, info = env.reset(seed=seed, options={"gap": gap})
    total = 0.0
    actions: list[int] = []
    if frames is not None:
        frames.append(env.render())
    while True:
        mask = env.unwrapped.action_masks()
        if first_action is not None and not actions:
            if not mask[first_action]:
                raise ValueError(
                    f"first_action={first_action} is not legal at the start of gap {gap}; "
                    f"legal: {np.flatnonzero(mask)[:20].tolist()}..."
                )
            action = first_action
        else:
            action = masked_action(model, obs, mask, deterministic=deterministic)
        obs, reward, terminated, truncated, info = env.step(action)
        total += float(reward)
        actions.append(action)
        if frames is not None:
            frames.append(env.render())
        if terminated or truncated:
            return {**info, "return": total, "actions": actions}


def replay_actions(env, gap: int, actions: Iterable[int], seed: int | None = 0, frames: list | None = None) -> dict[str, Any]:
    """Play ``actions`` (a design) on ``gap`` from a reset, stopping where the episode ends; returns the last
    info with ``return``, ``actions`` and ``final_structure`` added (the structure also when the actions stop
    before the episode ends: a partial design). After it, ``env.render()`` draws the structure they built.

    :param frames: if a list is given, rendered RGB frames are appended (env needs render_mode="rgb_array")
    :raises ValueError: an action that is not legal where it is played
    """
    actions = [int(a) for a in actions]
    _, info = env.reset(seed=seed, options={"gap": gap})
    total = 0.0
    if frames is not None:
        frames.append(env.render())
    for i, action in enumerate(actions):
        if not env.unwrapped.action_masks()[action]:
            raise ValueError(f"action {action} (step {i}) of the sequence is not legal on gap {gap}")
        _, reward, terminated, truncated, info = env.step(action)
        total += float(reward)
        if frames is not None:
            frames.append(env.render())
        if terminated or truncated:
            break
    final = info.get("final_structure") or env.unwrapped.export_structure()
    return {**info, "return": total, "actions": actions, "final_structure": final}


def greedy_success_by_gap(model, env, gaps: Iterable[int], episodes_per_gap: int = 1) -> dict[int, float]:
    """Success rate of greedy masked episodes for each gap."""
    return {
        int(g): float(np.mean([greedy_episode(model, env, int(g), seed=k)["is_success"] for k in range(episodes_per_gap)]))
        for g in gaps
    }


def parallel_episode(
    env,
    predict: Callable[[dict[str, Any]], dict[str, int]],
    gap: int,
    seed: int | None = None,
    first_actions: dict[str, int] | None = None,
    frames: list | None = None,
) -> dict[str, Any]:
    """Play one episode of a PettingZoo parallel env (``span_parallel_v0``) until no agent is left.

    :param predict: observations per agent -> action per agent (a decentralised policy)
    :param first_actions: force this first joint action (the Figure-14 test), then ``predict``
    :param frames: if a list is given, rendered frames are appended (env needs ``render_mode="rgb_array"``)
    :return: the first agent's last info (the team's outcome: ``is_success``, ``termination``, ``n_blocks``)
    """
    obs, _ = env.reset(seed=seed, options={"gap": gap})
    agent = env.agents[0]
    if frames is not None:
        frames.append(env.render())
    actions, info = first_actions, {}
    while env.agents:
        obs, _, _, _, infos = env.step(actions if actions is not None else predict(obs))
        actions, info = None, infos[agent]
        if frames is not None:
            frames.append(env.render())
    return info
