"""Expert demonstrations from the exact planner, for off-policy replay buffers (SACD, DQN, ...).

:func:`add_plan_to_replay_buffer` plans each gap with :func:`sb3_span.envs.planner.plan` (or takes the
action sequences of a ``plans.json`` that ``sb3-span-plan --out`` wrote), replays every sequence in a fresh
``gymnasium.make(env_id)`` env and adds each step ``(obs, next_obs, action, reward, done, infos)`` to
``model.replay_buffer``, exactly as SB3's ``collect_rollouts`` would have stored it: arrays of shape
``(n_envs, ...)``, ``done = terminated or truncated`` and ``info["TimeLimit.truncated"]``. With masks inside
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
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from sb3_span.common.buffers import MASK_INFO_KEY, NEXT_MASK_INFO_KEY
from sb3_span.envs.constants import MASK_KEY, SUCCESS


def plan_actions(env_id: str, gaps, env_kwargs: dict[str, Any] | None = None, time_limit: float = 60.0,
                 plans: str | Path | dict | None = None) -> dict[int, list[int]]:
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
        data = json.loads(Path(plans).read_text())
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
        from sb3_span.envs.planner import plan

        r = plan(env_id, gap, time_limit=time_limit, **(env_kwargs or {}))
        if r.found:
            out[gap] = r.actions
        else:
            warnings.warn(f"the planner found no design for gap {gap} of {env_id} within {time_limit} s "
                          f"({r.stop_reason}); no demonstration for it", stacklevel=2)
    return out


def demonstration_transitions(env_id: str, actions_by_gap: dict[int, list[int]],
                              env_kwargs: dict[str, Any] | None = None) -> list[dict[str, Any]]:
    """Replay action sequences in ``gymnasium.make(env_id, invalid_action="raise", **env_kwargs)``.

    :return: one dict per step with ``obs``, ``next_obs`` (Dict observations), ``action``, ``reward``,
        ``terminated``, ``truncated`` and ``info``
    :raises ValueError: a sequence that does not end in success there (another rule set than it was planned for)
    """
    import gymnasium as gym

    import sb3_span  # noqa: F401  (registers the ids)

    kwargs = {k: v for k, v in (env_kwargs or {}).items() if k not in ("render_mode", "invalid_action")}
    env = gym.make(env_id, invalid_action="raise", **kwargs)
    out: list[dict[str, Any]] = []
    try:
        for gap, actions in actions_by_gap.items():
            obs, _ = env.reset(options={"gap": int(gap)})
            info: dict[str, Any] = {}
            played = 0
            for i, action in enumerate(actions):
                try:
                    next_obs, reward, terminated, truncated, info = env.step(int(action))
                except gym.error.InvalidAction as exc:
                    raise ValueError(f"gap {gap}: step {i} of the plan is illegal in {env_id}: {exc}") from None
                out.append({"obs": obs, "next_obs": next_obs, "action": int(action), "reward": float(reward),
                            "terminated": bool(terminated), "truncated": bool(truncated), "info": info})
                obs = next_obs
                played += 1
                if terminated or truncated:
                    break
            if info.get("termination") != SUCCESS or played != len(actions):
                raise ValueError(f"gap {gap}: after {played} of {len(actions)} steps the plan ends in "
                                 f"{info.get('termination')!r}, not in success, in {env_id}")
    finally:
        env.close()
    return out


def add_transitions(model, transitions: list[dict[str, Any]]) -> int:
    """Add transitions to ``model.replay_buffer`` (``n_envs`` at a time, cycling to fill the last group).

    :return: how many transitions were added (a multiple of the buffer's ``n_envs``)
    """
    buffer = getattr(model, "replay_buffer", None)
    if buffer is None:
        raise ValueError(f"{type(model).__name__} has no replay buffer: demonstrations need an off-policy model "
                         f"(SACD, DQN, ...) whose learn() or _setup_model() has run")
    if getattr(buffer, "optimize_memory_usage", False):
        raise ValueError("demonstrations cannot go into a replay buffer with optimize_memory_usage=True "
                         "(it reads next_obs from the following slot)")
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


def add_plan_to_replay_buffer(model, env_id: str, gaps, env_kwargs: dict[str, Any] | None = None, repeats: int = 1,
                              time_limit: float = 60.0, plans: str | Path | dict | None = None) -> int:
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

    :param gaps: gaps to demonstrate (default: the training env's whole gap range)
    :param repeats: copies of each demonstration
    :param time_limit: planner seconds per gap
    :param plans: a ``plans.json`` from ``sb3-span-plan --out`` (or a dict gap -> actions) to skip planning
    :param env_id: rules to plan under, instead of the training env's
    :param env_kwargs: keyword arguments of that env, instead of the training env's
    """

    def __init__(self, gaps=None, repeats: int = 1, time_limit: float = 60.0, plans: str | dict | None = None,
                 env_id: str | None = None, env_kwargs: dict[str, Any] | None = None, verbose: int = 0) -> None:
        super().__init__(verbose)
        if gaps is not None:
            _check_gaps(gaps)
        if isinstance(repeats, bool) or not isinstance(repeats, int) or repeats < 1:
            raise ValueError(f"repeats={repeats!r} must be an integer >= 1")
        self.gaps, self.repeats, self.time_limit, self.plans = gaps, repeats, time_limit, plans
        self.env_id, self.env_kwargs = env_id, env_kwargs
        self.n_added = 0
        self._done_for: int | None = None

    def _on_training_start(self) -> None:
        if self._done_for == id(self.model):  # learn() called again on the same model: already there
            return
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
        self.n_added = add_plan_to_replay_buffer(self.model, env_id, gaps, env_kwargs, self.repeats, self.time_limit,
                                                 self.plans)
        self._done_for = id(self.model)
        self.logger.record("demonstrations/transitions", self.n_added)
        if self.verbose:
            print(f"PlanDemonstrationsCallback: {self.n_added} planner transitions in the replay buffer "
                  f"({env_id}, gaps {gaps})")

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
    from gymnasium import spaces

    if isinstance(space, spaces.Dict):
        if not isinstance(obs, dict) or set(obs) != set(space.spaces):
            raise ValueError(f"demonstration observations have keys {sorted(obs) if isinstance(obs, dict) else type(obs)}, "
                             f"the model's space {sorted(space.spaces)}")
        for k, sub in space.spaces.items():
            if np.asarray(obs[k]).shape != sub.shape:
                raise ValueError(f"demonstration observation {k!r} has shape {np.asarray(obs[k]).shape}, the model's "
                                 f"space {sub.shape}: plan under the training env's id and kwargs")
    elif np.asarray(obs).shape != space.shape:
        raise ValueError(f"demonstration observations have shape {np.asarray(obs).shape}, the model's space {space.shape}")
