"""PettingZoo environment: one agent per arm, both act at once (the paper's decentralised setup).

It plays the same :class:`~sb3_span.envs.task.SpanTask` as :class:`~sb3_span.envs.span_env.SpanningEnv`;
only the turn structure differs. Each agent's action is a placement (the centralised encoding without the
arm axis) or **keep holding** (the last action number). Arms that place release their previous block first;
stability is checked once for the joint release; two placements that overlap are a collision (a cost, and
the episode ends). The team reward is shared.
"""

from __future__ import annotations

import functools
from typing import Any, ClassVar

import numpy as np
from gymnasium import logger as gym_logger
from gymnasium import spaces
from gymnasium.error import InvalidAction, ResetNeeded
from pettingzoo import ParallelEnv
from pettingzoo.utils import parallel_to_aec

from sb3_span.envs.assembly import N_ARMS
from sb3_span.envs.constants import MASK_KEY, OBS_KEY, PARALLEL_ENV, SUCCESS
from sb3_span.envs.live_load import overloaded_load_case
from sb3_span.envs.observation import CHANNELS
from sb3_span.envs.pickling import ReplayPickle
from sb3_span.envs.registration import check_kwarg_names
from sb3_span.envs.render import render_assembly
from sb3_span.envs.rewards import StepOutcome
from sb3_span.envs.task import SpanTask

AGENTS = tuple(f"arm_{i}" for i in range(N_ARMS))


class raw_env(ReplayPickle, ParallelEnv):
    """Two arms, one agent each, acting simultaneously.

    :param render_mode: None or "rgb_array"
    :param invalid_action: "penalize" (collapse reward, episode ends; default) or "raise"
    :param task_kwargs: as for :class:`~sb3_span.envs.task.SpanTask`, with its defaults, as
        :class:`~sb3_span.envs.span_env.SpanningEnv` (experiment 1's rules: hexagons, any support, centred bases
        on 15 columns, gaps 1-7, one category ``"all"``; pass ``categories`` for experiment 1's easy / hard / wide)
    """

    metadata: ClassVar[dict[str, Any]] = {
        "name": PARALLEL_ENV,
        "render_modes": ["rgb_array"],
        "is_parallelizable": True,
        "render_fps": 2,
    }

    def __init__(self, render_mode: str | None = None, invalid_action: str = "penalize", **task_kwargs: Any) -> None:
        self._remember_init(render_mode=render_mode, invalid_action=invalid_action, **task_kwargs)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode={render_mode!r} is not allowed; allowed: None, {self.metadata['render_modes']}")
        if invalid_action not in ("penalize", "raise"):
            raise ValueError(f"invalid_action={invalid_action!r} is not allowed; allowed: ('penalize', 'raise')")
        check_kwarg_names(task_kwargs, ("render_mode", "invalid_action"))
        # SpanTask's defaults, as SpanningEnv(): the two faces of one task agree (experiment 1's categories come
        # with the id Span-v0 and the experiments' env kwargs, not with the class)
        self.task = SpanTask(**task_kwargs, arms="simultaneous")
        self.render_mode, self.invalid_action = render_mode, invalid_action
        self.possible_agents = list(AGENTS)
        self.agents: list[str] = []
        self.keep_holding = self.task.n_sub  # action number of "keep holding"
        n = self.task.n_sub + 1
        grid = spaces.Box(0, 1, (len(CHANNELS), self.task.n_rows, self.task.n_cols), np.uint8)
        self._obs_space = {a: spaces.Dict({OBS_KEY: grid, MASK_KEY: spaces.Box(0, 1, (n,), np.int8)}) for a in AGENTS}
        self._act_space = {a: spaces.Discrete(n) for a in AGENTS}
        self.state_space = grid
        self.np_random = np.random.default_rng()

    @functools.cache  # noqa: B019  (PettingZoo requires the identical object every call)
    def observation_space(self, agent: str) -> spaces.Space:
        return self._obs_space[agent]

    @functools.cache  # noqa: B019
    def action_space(self, agent: str) -> spaces.Space:
        return self._act_space[agent]

    # ------------------------------------------------------------------ API
    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode (``options={"gap": g}`` fixes the gap); returns observations and infos per agent."""
        if seed is not None:
            self.np_random = np.random.default_rng(seed)
        options = dict(options or {})
        gap = options.pop("gap", None)
        if options:  # PettingZoo's parallel_api_test passes arbitrary options, so only warn
            gym_logger.warn(f"ignoring unknown reset options {sorted(options)}; known: ['gap']")
        self._start(self.task.choose_gap(gap, self.np_random))
        return self._observations(), {a: self._info(None) for a in self.agents}

    def _start(self, gap: int) -> None:
        self.task.reset(gap)
        self.agents = list(AGENTS)
        self._remember_reset(gap)

    def step(self, actions: dict[str, int]):
        """Both arms act at once; returns PettingZoo's per-agent 5-tuple (shared team reward)."""
        result = self._step(actions)
        self._remember_step(actions)  # only steps the env accepted (copies replay them)
        return result

    def _step(self, actions: dict[str, int]):
        if not self.agents:
            when = "on a finished episode" if self.task.asm is not None else "before the first reset()"
            raise ResetNeeded(f"step() called {when}; call reset() first")
        if set(actions) != set(self.agents):
            raise ValueError(f"actions must have one entry per live agent {self.agents}, got keys {sorted(actions)}")
        arm_actions: dict[int, int | None] = {}
        for agent, action in actions.items():
            a = self._check_action(agent, action)
            arm = AGENTS.index(agent)
            arm_actions[arm] = None if a == self.keep_holding else a
            if self.invalid_action == "raise" and a != self.keep_holding and not self.task.is_legal(arm, a):
                raise InvalidAction(f"{agent}: action {a} is masked (illegal) now; use the 'action_mask' observation")
        return self._finish(self.task.step(arm_actions))  # the game decides how the step ends; this face translates

    def state(self) -> np.ndarray:
        """The global grid (the observation channels, turn plane 0)."""
        return self.task.observation(0)

    def render(self):
        """RGB array of the structure, or None without a render mode."""
        if self.render_mode is None:
            return None

        return render_assembly(self.task.asm, title=f"gap {self.task.gap}, step {self.task.n_steps}")

    def close(self) -> None:
        """Nothing to release."""

    def export_structure(self) -> dict[str, Any]:
        return self.task.assembly.export()

    # ------------------------------------------------------------------ helpers
    def _check_action(self, agent: str, action) -> int:
        n = self._act_space[agent].n
        ok = isinstance(action, (int, np.integer)) or (
            isinstance(action, np.ndarray) and action.shape == () and np.issubdtype(action.dtype, np.integer)
        )
        if not ok or isinstance(action, bool) or not 0 <= int(action) < n:
            raise InvalidAction(
                f"{agent}: action {action!r} is outside Discrete({n}); allowed: integers 0..{n - 1} ({n - 1} = keep holding)"
            )
        return int(action)

    def action_mask(self, agent: str) -> np.ndarray:
        """Legal actions of ``agent`` now (int8, its placements then keep holding, which is always allowed)."""
        if agent not in AGENTS:
            raise ValueError(f"agent {agent!r} is not one of this env's agents {list(AGENTS)}")
        return np.append(self.task.masks[AGENTS.index(agent)], True).astype(np.int8)

    def _observations(self) -> dict[str, dict[str, np.ndarray]]:
        return {
            a: {OBS_KEY: self.task.observation(i), MASK_KEY: self.action_mask(a)}
            for i, a in enumerate(AGENTS)
            if a in self.agents
        }

    def _info(self, termination: str | None, overloaded_at: tuple | None = None) -> dict[str, Any]:
        task = self.task
        info = {
            "is_success": termination == SUCCESS,
            "gap": task.gap,
            "category": task.category(task.gap),
            "n_blocks": task.assembly.structure.n_blocks,
            "termination": termination,
        }
        if overloaded_at is not None:
            info["overloaded_at"] = overloaded_load_case(overloaded_at)
        return info

    def _finish(self, out: StepOutcome):
        obs = self._observations()  # the task cleared the masks of a terminal state, kept a truncated one's
        agents = list(self.agents)
        infos = {a: self._info(out.termination, out.overloaded_at) for a in agents}
        if out.terminated or out.truncated:
            self.agents = []
        return (
            obs,
            {a: float(out.reward) for a in agents},
            {a: out.terminated for a in agents},
            {a: out.truncated for a in agents},
            infos,
        )


def parallel_env(**kwargs: Any) -> raw_env:
    """The ParallelEnv (PettingZoo's ``parallel_env`` entry point)."""
    return raw_env(**kwargs)


def env(**kwargs: Any):
    """The AEC version, through ``parallel_to_aec``."""
    return parallel_to_aec(raw_env(**kwargs))
