"""Restarts from the agent's own earlier partial designs (Go-Explore style), a training-only wrapper.

The env is deterministic and starts from any legal partial design (``reset(options={"gap": g, "actions":
[...]})``), so an agent can return to the furthest structures it has built itself and explore on from there,
instead of rebuilding them from the bare grounds every episode. Nothing comes from outside the agent's own
experience: the archive holds only action sequences the agent played in training.

:class:`SelfRestartWrapper` keeps an archive of *cells* (gap, free gap left in half widths, blocks placed),
each with the first action sequence that reached it, and starts a share ``restart_prob`` of the episodes from a
cell. A state enters the archive once the step after it stood: a step's release decides a collapse whatever is
placed, so the state before a collapse is doomed. The gap of a restart is drawn with weight ``1 - s_g`` (``s_g``:
the moving success rate of episodes from the bare grounds on gap ``g``; gaps the agent already bridges are rarely
revisited), the cell with weight ``(0.1 + progress)^2 / sqrt(1 + times chosen)`` (``progress``: the share of the
gap closed; the frontier first, each cell less the more often it was tried). Every finished episode's
``info["episode_actions"]`` holds its whole action sequence from the bare grounds, start design included, for
:class:`~sb3_span.common.self_imitation.SelfImitationCallback`. Resets with explicit ``options`` (evaluation,
demonstrations) are passed through.

In an rl-zoo hyperparameter file (training envs only; evaluation and ``sb3-span-enjoy`` build bare envs)::

    env_wrapper:
      - sb3_span.common.restarts.SelfRestartWrapper:
          restart_prob: 0.5

Monitor files and :class:`~sb3_span.common.callbacks.SpanMetricsCallback` tell restarted episodes by
``info["start_steps"] > 0``; success rates count episodes from the bare grounds only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import gymnasium as gym

from sb3_span.common.success_rate import updated_rate
from sb3_span.envs.constants import COLLAPSE

#: ``info`` key of a finished episode's whole action sequence from the bare grounds.
EPISODE_ACTIONS_KEY = "episode_actions"


@dataclass
class Cell:
    """One archived partial design: the first action sequence that reached it, and how often it was a start."""

    actions: tuple[int, ...]
    progress: float  # share of the gap closed, 0..1
    chosen: int = 0

    @property
    def weight(self) -> float:
        return (0.1 + self.progress) ** 2 / math.sqrt(1 + self.chosen)


class SelfRestartWrapper(gym.Wrapper):
    """Starts a share of the training episodes from the agent's own archived partial designs (module doc).

    :param env: a :class:`~sb3_span.envs.span_env.SpanningEnv` (possibly wrapped, e.g. by ``Monitor``)
    :param restart_prob: share of the resets without options that start from an archived cell, in [0, 1]
    :param ema: weight of the newest episode in the per-gap success rates that steer the choice of gap
    :param min_progress: cells that closed less than this share of their gap are not archived
    """

    def __init__(self, env: gym.Env, restart_prob: float = 0.5, ema: float = 0.05, min_progress: float = 0.0) -> None:
        super().__init__(env)
        for name, value, lo in (("restart_prob", restart_prob, 0.0), ("ema", ema, 1e-9), ("min_progress", min_progress, 0.0)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not lo <= value <= 1:
                raise ValueError(f"{name}={value!r} must be a number in [{lo:g}, 1]")
        task = getattr(env.unwrapped, "task", None)
        if task is None or not hasattr(task, "distance"):
            raise ValueError(f"SelfRestartWrapper needs a sb3-span construction env, got {env.unwrapped!r}")
        self.restart_prob, self.ema, self.min_progress = float(restart_prob), float(ema), float(min_progress)
        self._task = task  # the env's rules and state (SpanTask), read after every reset and step
        #: gap -> cell key (free gap left in half widths, blocks) -> cell
        self.archive: dict[int, dict[tuple[int, int], Cell]] = {}
        self.success: dict[int, float] = {}  # gap -> moving success rate of starts from the bare grounds
        self._start_distance: dict[int, float] = {}  # gap -> free gap of the bare grounds
        self._actions: list[int] = []
        self._pending: tuple[int, tuple[int, int], Cell] | None = None  # the state before the last step
        self._restarted = False
        self.n_restarts = 0

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if options is None and self.archive and self.np_random.random() < self.restart_prob:
            gap, chosen = self._choose_cell()
            chosen.chosen += 1
            obs, info = self.env.reset(seed=seed, options={"gap": gap, "actions": list(chosen.actions)})
            self._actions, self._restarted, self._pending = list(chosen.actions), True, None
            self.n_restarts += 1
            return obs, info
        obs, info = self.env.reset(seed=seed, options=options)
        task = self._task
        self._start_distance.setdefault(task.gap, task.distance)
        self._actions, self._restarted, self._pending = [], bool(info.get("start_steps", 0)), None
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._actions.append(int(action))
        task = self._task
        # The step's release decides a collapse whatever is placed, so the state before a collapsing step is
        # doomed: a state enters the archive only once the step after it stood.
        if self._pending is not None and info.get("termination") != COLLAPSE:
            self._archive(*self._pending)
        self._pending = None
        if terminated or truncated:
            info = dict(info)
            info[EPISODE_ACTIONS_KEY] = list(self._actions)
            if not self._restarted:
                self.success[task.gap] = updated_rate(self.success.get(task.gap, 0.0), bool(info.get("is_success")), self.ema)
        else:
            self._pending = self._cell_of(task)
        return obs, reward, terminated, truncated, info

    # ------------------------------------------------------------------ archive
    def _cell_of(self, task) -> tuple[int, tuple[int, int], Cell] | None:
        """The archive cell of the state now, or None for a state too close to the bare grounds."""
        start = self._start_distance.get(task.gap)
        if start is None or start <= 0:
            return None
        progress = min(1.0, max(0.0, 1.0 - task.distance / start))
        if progress < self.min_progress:
            return None
        key = (round(2 * task.distance), int(task.assembly.structure.n_blocks))
        return task.gap, key, Cell(tuple(self._actions), progress)

    def _archive(self, gap: int, key: tuple[int, int], cell: Cell) -> None:
        # one block per action, so every sequence to a cell is as long: the first one stays
        self.archive.setdefault(gap, {}).setdefault(key, cell)

    def _choose_cell(self) -> tuple[int, Cell]:
        # every gap in the archive has a cell: _archive adds a gap together with its first cell
        rng = self.np_random
        gaps = sorted(self.archive)
        gap = gaps[_draw(rng, [max(1e-3, 1.0 - self.success.get(g, 0.0)) for g in gaps])]
        cells = list(self.archive[gap].values())
        return gap, cells[_draw(rng, [c.weight for c in cells])]


def _draw(rng, weights: list[float]) -> int:
    total = sum(weights)
    return int(rng.choice(len(weights), p=[w / total for w in weights]))
