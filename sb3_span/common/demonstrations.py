"""Expert demonstrations from the exact planner, for off-policy replay buffers (SACD, DQN, ...).

:func:`add_plan_to_replay_buffer` plans each gap with :func:`sb3_span.envs.planner.plan` (or takes the
action sequences of a ``plans.json`` that ``sb3-span-plan --out`` wrote), replays every sequence in a fresh
``gymnasium.make(env_id)`` env (:func:`~sb3_span.envs.plan_dataset.demonstration_transitions`) and adds each
step ``(obs, next_obs, action, reward, done, infos)`` to ``model.replay_buffer``, exactly as SB3's
``collect_rollouts`` would have stored it: arrays of shape ``(n_envs, ...)``, ``done = terminated or truncated``
and ``info["TimeLimit.truncated"]``. With masks inside
the Dict observation (our envs) the buffer is SB3's ``DictReplayBuffer``, which stores them with the
observations; for the maskable buffers the masks of ``s`` and ``s'`` also go into ``infos``.

:class:`PlanDemonstrationsCallback` does the same when training starts, so that it is an option of the
rl-zoo hyperparameter files::

    SpanHourglass-Easy-v0:
      ...
      callback:
        - sb3_span.common.callbacks.SpanMetricsCallback:
            image_freq: 5000
        - sb3_span.common.demonstrations.PlanDemonstrationsCallback:
            gaps: [1, 2, 3, 4]
            repeats: 10

``dataset: sb3span/SpanHourglass-v0/plans-v0`` takes the transitions from a Minari dataset that ``sb3-span-plan
--minari`` wrote instead (the same transitions; see :mod:`sb3_span.envs.plan_dataset`).
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.callbacks import BaseCallback

from sb3_span.common.buffers import MASK_INFO_KEY, NEXT_MASK_INFO_KEY
from sb3_span.envs.committed_plans import resolve_plans
from sb3_span.envs.constants import MASK_KEY
from sb3_span.envs.plan_dataset import dataset_transitions, demonstration_transitions
from sb3_span.envs.planner import plan

__all__ = [
    "PlanDemonstrationsCallback",
    "add_plan_to_replay_buffer",
    "add_transitions",
    "dataset_transitions",
    "demonstration_transitions",
    "plan_actions",
]


def plan_actions(
    env_id: str,
    gaps,
    env_kwargs: dict[str, Any] | None = None,
    time_limit: float = 60.0,
    plans: str | Path | dict | None = None,
) -> dict[int, list[int]]:
    """Action sequence of the planner's design for every gap that has one.

    :param plans: where to take the sequences from instead of planning: a ``plans.json`` written by
        ``sb3-span-plan --out`` (its ``env`` must be ``env_id``) or a dict ``gap -> actions``; gaps missing
        there are planned
    :return: ``gap -> actions``; a gap the planner finds no design for within ``time_limit`` is left out, with
        a warning
    """
    gaps = _check_gaps(gaps)
    known: dict[int, list[int]] = {}
    if isinstance(plans, (str, Path)):
        plans = resolve_plans(plans)  # a recipe's docs/planner_results/... outside a checkout: the installed copy
        data = json.loads(plans.read_text())
        if data.get("env") != env_id:
            raise ValueError(f"{plans} holds plans for {data.get('env')!r}, not {env_id!r}")
        known = {int(p["gap"]): list(p["actions"]) for p in data.get("plans", []) if p.get("found")}
    elif isinstance(plans, dict):
        known = {int(g): [int(a) for a in acts] for g, acts in plans.items()}
    elif plans is not None:
        raise ValueError(f"plans must be a plans.json path or a dict gap -> actions, got {type(plans).__name__}")
    out = {}
    for gap in gaps:
        if gap in known:
            out[gap] = known[gap]
            continue

        r = plan(env_id, gap, time_limit=time_limit, **(env_kwargs or {}))
        if r.found:
            out[gap] = r.actions
        else:
            warnings.warn(
                f"the planner found no design for gap {gap} of {env_id} within {time_limit} s "
                f"({r.stop_reason}); no demonstration for it",
                stacklevel=2,
            )
    return out


def add_transitions(model, transitions: list[dict[str, Any]]) -> int:
    """Add transitions to ``model.replay_buffer`` (``n_envs`` at a time, cycling to fill the last group).

    :return: how many transitions were added (a multiple of the buffer's ``n_envs``)
    """
    buffer = getattr(model, "replay_buffer", None)
    if buffer is None:
        raise ValueError(
            f"{type(model).__name__} has no replay buffer: demonstrations need an off-policy model "
            f"(SACD, DQN, ...) whose learn() or _setup_model() has run"
        )
    if getattr(buffer, "optimize_memory_usage", False):
        raise ValueError(
            "demonstrations cannot go into a replay buffer with optimize_memory_usage=True "
            "(it reads next_obs from the following slot)"
        )
    if not transitions:
        return 0
    _check_space(model.observation_space, transitions[0]["obs"])
    n_envs = buffer.n_envs
    n_groups = -(-len(transitions) // n_envs)
    added = 0
    for g in range(n_groups):
        group = [transitions[(g * n_envs + i) % len(transitions)] for i in range(n_envs)]
        obs = _stack([t["obs"] for t in group])
        next_obs = _stack([t["next_obs"] for t in group])
        action = np.array([[t["action"]] for t in group])
        reward = np.array([t["reward"] for t in group], dtype=np.float32)
        done = np.array([t["terminated"] or t["truncated"] for t in group])
        infos = []
        for t in group:
            info = {"TimeLimit.truncated": t["truncated"] and not t["terminated"]}
            if isinstance(t["obs"], dict) and MASK_KEY in t["obs"]:
                info[MASK_INFO_KEY] = np.asarray(t["obs"][MASK_KEY]) > 0
                info[NEXT_MASK_INFO_KEY] = np.asarray(t["next_obs"][MASK_KEY]) > 0
            infos.append(info)
        buffer.add(obs, next_obs, action, reward, done, infos)
        added += n_envs
    return added


def add_plan_to_replay_buffer(
    model,
    env_id: str,
    gaps,
    env_kwargs: dict[str, Any] | None = None,
    repeats: int = 1,
    time_limit: float = 60.0,
    plans: str | Path | dict | None = None,
) -> int:
    """Plan ``gaps`` under ``env_id``'s rules and add the designs' transitions to ``model.replay_buffer``.

    :param env_kwargs: the training env's keyword arguments (they must give the same spaces as the model's)
    :param repeats: how many times each demonstration goes in
    :param time_limit: planner seconds per gap
    :param plans: precomputed sequences, see :func:`plan_actions`
    :return: the number of transitions added
    """
    if isinstance(repeats, bool) or not isinstance(repeats, (int, np.integer)) or repeats < 1:
        raise ValueError(f"repeats={repeats!r} must be an integer >= 1")
    actions = plan_actions(env_id, gaps, env_kwargs, time_limit, plans)
    transitions = demonstration_transitions(env_id, actions, env_kwargs)
    return add_transitions(model, transitions * int(repeats))


class PlanDemonstrationsCallback(BaseCallback):
    """Pre-fills the replay buffer with the exact planner's designs when training starts (once per model).

    The env id and keyword arguments default to those of the training env (its ``spec``), so the
    demonstrations have the model's spaces.

    :param gaps: gaps to demonstrate (default: the training env's whole gap range; with ``dataset``: all it holds)
    :param repeats: copies of each demonstration
    :param time_limit: planner seconds per gap
    :param plans: a ``plans.json`` from ``sb3-span-plan --out`` (or a dict gap -> actions) to skip planning
    :param dataset: the id of a Minari dataset from ``sb3-span-plan --minari`` to take the transitions from (no
        planning, no replay); its env must give the model's spaces
    :param env_id: rules to plan under, instead of the training env's
    :param env_kwargs: keyword arguments of that env, instead of the training env's
    """

    def __init__(
        self,
        gaps=None,
        repeats: int = 1,
        time_limit: float = 60.0,
        plans: str | dict | None = None,
        env_id: str | None = None,
        env_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        dataset: str | None = None,
    ) -> None:
        super().__init__(verbose)
        if gaps is not None:
            _check_gaps(gaps)
        if isinstance(repeats, bool) or not isinstance(repeats, int) or repeats < 1:
            raise ValueError(f"repeats={repeats!r} must be an integer >= 1")
        if dataset is not None and (plans is not None or env_id is not None or env_kwargs is not None):
            raise ValueError(f"dataset={dataset!r} holds its own designs and env: not with plans, env_id or env_kwargs")
        self.gaps, self.repeats, self.time_limit, self.plans = gaps, repeats, time_limit, plans
        self.env_id, self.env_kwargs, self.dataset = env_id, env_kwargs, dataset
        self.n_added = 0
        self._done_for: int | None = None

    def _on_training_start(self) -> None:
        if self._done_for == id(self.model):  # learn() called again on the same model: already there
            return
        if self.dataset is not None:
            gaps = None if self.gaps is None else _check_gaps(self.gaps)
            env_id, _, transitions = dataset_transitions(self.dataset, gaps)
            self.n_added = add_transitions(self.model, transitions * self.repeats)
        else:
            env_id, gaps, env_kwargs = self._rules()
            self.n_added = add_plan_to_replay_buffer(
                self.model, env_id, gaps, env_kwargs, self.repeats, self.time_limit, self.plans
            )
        self._done_for = id(self.model)
        self.logger.record("demonstrations/transitions", self.n_added)
        if self.verbose:
            print(
                f"PlanDemonstrationsCallback: {self.n_added} planner transitions in the replay buffer "
                f"({env_id}, gaps {gaps or 'all of ' + str(self.dataset)})"
            )

    def _rules(self) -> tuple[str, list[int], dict[str, Any]]:
        """(env id, gaps, env kwargs) to plan under: the given ones, else the training env's."""
        env_id, env_kwargs = self.env_id, self.env_kwargs
        if env_id is None or env_kwargs is None:
            spec = self.training_env.get_attr("spec")[0]
            if spec is None:
                raise ValueError("the training env has no spec: pass env_id and env_kwargs to PlanDemonstrationsCallback")
            env_id = env_id or spec.id
            env_kwargs = dict(spec.kwargs) if env_kwargs is None else env_kwargs
        gaps = self.gaps
        if gaps is None:
            lo, hi = self.training_env.get_attr("unwrapped")[0].task.gap_range
            gaps = list(range(lo, hi + 1))
        return env_id, gaps, env_kwargs

    def _on_step(self) -> bool:
        return True


def _check_gaps(gaps) -> list[int]:
    if isinstance(gaps, (int, np.integer)) and not isinstance(gaps, bool):
        gaps = [gaps]
    try:
        out = [int(g) for g in gaps]
        ok = all(isinstance(g, (int, np.integer)) and not isinstance(g, bool) for g in gaps) and len(out) > 0
    except TypeError:
        ok = False
    if not ok:
        raise ValueError(f"gaps={gaps!r} must be a non-empty list of integers")
    return out


def _stack(items: list):
    if isinstance(items[0], dict):
        return {k: np.stack([np.asarray(it[k]) for it in items]) for k in items[0]}
    return np.stack([np.asarray(it) for it in items])


def _check_space(space, obs) -> None:
    if isinstance(space, spaces.Dict):
        if not isinstance(obs, dict) or set(obs) != set(space.spaces):
            raise ValueError(
                f"demonstration observations have keys {sorted(obs) if isinstance(obs, dict) else type(obs)}, "
                f"the model's space {sorted(space.spaces)}"
            )
        for k, sub in space.spaces.items():
            if np.asarray(obs[k]).shape != sub.shape:
                raise ValueError(
                    f"demonstration observation {k!r} has shape {np.asarray(obs[k]).shape}, the model's "
                    f"space {sub.shape}: plan under the training env's id and kwargs"
                )
    elif np.asarray(obs).shape != space.shape:
        raise ValueError(f"demonstration observations have shape {np.asarray(obs).shape}, the model's space {space.shape}")
