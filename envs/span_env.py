"""Gymnasium environment: one agent drives both arms, turn by turn (the paper's centralised setup)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import InvalidAction, ResetNeeded

from sb3_span.envs.constants import COLLAPSE, INVALID, MASK_KEY, OBS_KEY, SUCCESS
from sb3_span.envs.live_load import overloaded_load_case
from sb3_span.envs.observation import CHANNELS
from sb3_span.envs.pickling import ReplayPickle
from sb3_span.envs.registration import check_kwarg_names
from sb3_span.envs.render import render_assembly
from sb3_span.envs.task import SpanTask

if TYPE_CHECKING:
    from matplotlib.figure import Figure

INVALID_ACTION_MODES = ("penalize", "raise")
#: Keys ``reset(options=...)`` takes: the gap, and the actions of a partial design to start from.
RESET_OPTIONS = ("gap", "actions")
MARGIN_MODES = ("final", "always", "never")


class SpanningEnv(ReplayPickle, gym.Env):
    """Two robot arms build a spanning structure between two ground bases; one agent chooses every move.

    Arms alternate (arm 0 first). An action places a new block against a support and the acting arm holds
    it; before placing, that arm releases the block it held, and the structure must stand with only the
    other arm holding, otherwise the episode ends as a collapse. Success: a chain of side contacts links
    the bases and the structure stands with both arms released.

    The action is one ``Discrete(N)`` number: ``np.ravel_multi_index((arm, slot, block_type, k, i_sup, i_new),
    env.unwrapped.action_shape)`` (see :mod:`sb3_span.envs.actions`). Observations are
    ``Dict(observation=Box(0, 1, (C, n_rows, n_cols), uint8), action_mask=Box(0, 1, (N,), int8))``.

    :param render_mode: None, "rgb_array" or "human"
    :param invalid_action: what a masked action does: "penalize" (collapse reward, episode ends with
        termination "invalid"; the default, so that unmasked random agents and env checkers can run) or
        "raise" (:class:`gymnasium.error.InvalidAction`)
    :param compute_margin: when to put the stability margin lambda* in ``info["margin"]``: "final" (the
        freestanding structure of a successful episode; default), "always" (every step while it stands, with
        the current holds: two extra LPs per step) or "never"
    :param task_kwargs: grid, blocks, support rule, layout, gaps, LP and reward settings of
        :class:`~sb3_span.envs.task.SpanTask`
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 2}  # noqa: RUF012  (gymnasium.Env declares it)
    action_space: spaces.Discrete

    def __init__(
        self,
        render_mode: str | None = None,
        invalid_action: str = "penalize",
        compute_margin: str = "final",
        **task_kwargs: Any,
    ) -> None:
        self._remember_init(
            render_mode=render_mode, invalid_action=invalid_action, compute_margin=compute_margin, **task_kwargs
        )
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode={render_mode!r} is not allowed; allowed: None, {self.metadata['render_modes']}")
        if invalid_action not in INVALID_ACTION_MODES:
            raise ValueError(f"invalid_action={invalid_action!r} is not allowed; allowed: {INVALID_ACTION_MODES}")
        check_kwarg_names(task_kwargs, ("render_mode", "invalid_action", "compute_margin"))
        self.task = SpanTask(**task_kwargs, arms="alternate")
        self.render_mode = render_mode
        self.invalid_action = invalid_action
        if compute_margin not in MARGIN_MODES:
            raise ValueError(f"compute_margin={compute_margin!r} is not allowed; allowed: {MARGIN_MODES}")
        self.compute_margin = compute_margin
        self.action_shape = self.task.encoding.action_shape
        n = self.task.n_actions
        self.action_space = spaces.Discrete(n)
        self.observation_space = spaces.Dict(
            {
                OBS_KEY: spaces.Box(0, 1, (len(CHANNELS), self.task.n_rows, self.task.n_cols), np.uint8),
                MASK_KEY: spaces.Box(0, 1, (n,), np.int8),
            }
        )
        self.observation_channels = CHANNELS
        self._window: Figure | None = None
        self._start_steps = 0  # actions of the start design of this episode (reset option "actions")

    # ------------------------------------------------------------------ API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode; the gap is drawn from the range with the env's RNG unless ``options={"gap": g}``.

        ``options={"gap": g, "actions": [a0, a1, ...]}`` starts from a partial design instead of the bare
        grounds: the actions are played first (they must be legal and must not end the episode), and the
        episode's ``info["start_steps"]`` says how many there were (0 for a start from the bare grounds).
        """
        super().reset(seed=seed)
        if options is not None and not isinstance(options, dict):
            raise ValueError(f"options={options!r} must be a dict (or None); allowed keys: {list(RESET_OPTIONS)}")
        options = dict(options or {})
        unknown = sorted(set(options) - set(RESET_OPTIONS), key=str)
        if unknown:
            raise ValueError(f"unknown reset options {unknown}; allowed: {list(RESET_OPTIONS)}")
        if "actions" in options and options.get("gap") is None:
            raise ValueError("reset option 'actions' needs the gap it was played on: options={'gap': g, 'actions': [...]}")
        self._start(self.task.choose_gap(options.get("gap"), self.np_random))
        self._play_start(options.get("actions", ()))
        return self._obs(), self._info(None)

    def _play_start(self, actions) -> None:
        """Play the actions of a start design (reset option ``actions``); each must be legal and none may end
        the episode."""
        try:
            actions = list(actions)
        except TypeError:
            raise ValueError(f"reset option actions={actions!r} must be a list of action numbers") from None
        self._start_steps = 0
        for i, action in enumerate(actions):
            try:
                self._check_action(action)
            except InvalidAction as exc:
                raise ValueError(f"reset option actions, step {i}: {exc}") from None
            arm, sub = self.task.encoding.split(action)
            if not self.task.is_legal(arm, sub):
                raise ValueError(
                    f"reset option actions: action {int(action)} (step {i}) is illegal there: "
                    f"{self.describe_action(int(action))}"
                )
            if self.task.step({arm: sub}).termination is not None:
                self._start(self.task.gap)  # leave no ended episode behind
                raise ValueError(
                    f"reset option actions: step {i} (action {int(action)}) ends the episode; a start "
                    f"design must leave it running"
                )
            self._remember_step(int(action))
            self._start_steps += 1
        if self._replay is not None:
            self._replay["start_steps"] = self._start_steps  # a copy reports the same start

    def _start(self, gap: int) -> None:
        self.task.reset(gap)
        self._remember_reset(gap)
        self._start_steps = 0

    def step(self, action):
        """Place a block with the acting arm (see the class docstring); returns Gymnasium's 5-tuple."""
        result = self._step(action)
        self._remember_step(action)  # only steps the env accepted (copies replay them)
        return result

    def _step(self, action):
        if self.task.over:
            raise ResetNeeded(
                "step() called after the episode ended (terminated or truncated) or before the "
                "first reset(); call reset() first"
            )
        self._check_action(action)
        arm, sub = self.task.encoding.split(action)
        if self.invalid_action == "raise" and not self.task.is_legal(arm, sub):
            raise InvalidAction(
                f"action {int(action)} is masked (illegal) now: {self.describe_action(int(action))}; "
                f"use env.action_masks() or the 'action_mask' observation"
            )
        out = self.task.step({arm: sub})  # the game decides how the step ends; this face translates
        if self.render_mode == "human":
            self.render()
        return self._obs(), float(out.reward), out.terminated, out.truncated, self._info(out.termination, out.overloaded_at)

    def action_masks(self) -> np.ndarray:
        """Legal actions now (bool, shape (N,)): the acting arm's legal placements."""
        return self.task.masks.reshape(-1).copy()  # arm-major, as the action numbers

    def set_training_gaps(self, gaps) -> None:
        """Draw the gaps of later resets from ``gaps`` only (a curriculum; ``None``: the whole gap range).

        ``VecEnv.env_method("set_training_gaps", gaps)`` reaches it through the wrappers; see
        :class:`sb3_span.common.curriculum.GapCurriculumCallback`.
        """
        self.task.set_training_gaps(gaps)

    def render(self):
        """RGB array of the structure ("rgb_array"), or draw it in a window ("human")."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' to gymnasium.make")
            return None

        title = f"gap {self.task.gap}, step {self.task.n_steps}"
        rgb = render_assembly(self.task.asm, title=title)
        if self.render_mode == "rgb_array":
            return rgb
        self._show(rgb)
        return None

    def close(self) -> None:
        """Close the "human" window, if any."""
        if self._window is not None:
            import matplotlib.pyplot as plt

            plt.close(self._window)
            self._window = None

    # ------------------------------------------------------------------ helpers
    def export_structure(self) -> dict[str, Any]:
        """The current structure in the stability CLI's JSON form (held blocks marked "held")."""
        return self.task.assembly.export()

    def describe_action(self, action: int) -> str:
        """The placement ``action`` asks for, in words (:meth:`~sb3_span.envs.actions.ActionEncoding.describe`)."""
        return self.task.encoding.describe(action)

    def _check_action(self, action) -> None:
        ok = isinstance(action, (int, np.integer)) or (
            isinstance(action, np.ndarray) and action.shape == () and np.issubdtype(action.dtype, np.integer)
        )
        if not ok or isinstance(action, bool) or not 0 <= int(action) < self.action_space.n:
            raise InvalidAction(
                f"action {action!r} is outside the action space Discrete({self.action_space.n}); "
                f"allowed: integers 0..{self.action_space.n - 1}"
            )

    def _obs(self) -> dict[str, np.ndarray]:
        return {OBS_KEY: self.task.observation(self.task.acting_arm), MASK_KEY: self.task.masks.reshape(-1).astype(np.int8)}

    def _info(self, termination: str | None, overloaded_at: tuple | None = None) -> dict[str, Any]:
        task = self.task
        info: dict[str, Any] = {
            "is_success": termination == SUCCESS,
            "gap": task.gap,
            "category": task.category(task.gap),
            "n_blocks": task.assembly.structure.n_blocks,
            "termination": termination,
            "acting_arm": task.acting_arm,
            "start_steps": self._start_steps,
        }
        if termination is not None:  # the finished structure, for loggers: vector envs reset before callbacks see it
            info["final_structure"] = task.assembly.export()
        if overloaded_at is not None:  # the live-load case it fell under: the block's placement order and the point
            info["overloaded_at"] = overloaded_load_case(overloaded_at)
        wanted = termination == SUCCESS if self.compute_margin == "final" else self.compute_margin == "always"
        if wanted and termination not in (COLLAPSE, INVALID):
            m = task.margin()
            if m is not None:
                info["margin"] = m if math.isfinite(m) else float("inf")
        return info

    def _show(self, rgb: np.ndarray) -> None:
        import matplotlib.pyplot as plt

        if self._window is None:
            self._window = plt.figure("sb3-span")
            self._image = self._window.add_subplot().imshow(rgb)
            self._window.axes[0].axis("off")
        else:
            self._image.set_data(rgb)
        plt.pause(1.0 / self.metadata["render_fps"])
