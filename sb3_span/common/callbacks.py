"""TensorBoard monitoring of construction training: success per gap and category, structure pictures."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import Image

from sb3_span.common.episode_metrics import EpisodeMetrics
from sb3_span.common.evaluation import greedy_success_by_gap
from sb3_span.common.success_rate import PAPER_EMA
from sb3_span.envs.assembly import Assembly
from sb3_span.envs.render import render_assembly

#: Model attribute holding :meth:`SpanMetricsCallback.state_dict` (saved with the model by SB3).
STATE_ATTRIBUTE = "span_metrics_state"


class SpanMetricsCallback(BaseCallback):
    """Logs what the paper reports, next to SB3's standard keys (which stay as they are).

    The ``span/`` episode tags come from :class:`~sb3_span.common.episode_metrics.EpisodeMetrics`, the recorder
    the decentralised runners use too:

    * ``span/success_rate_gap_<g>`` and ``span/success_rate_<category>``: the paper's exponential moving
      average ``s <- (1 - ema) s + ema [success]`` over finished episodes of that gap / category;
    * ``span/episode_length``, ``span/blocks_used`` (means over the last 100 finished episodes),
      ``span/collapses``, ``span/truncations``, ``span/dead_ends``, ``span/invalid_actions``,
      ``span/collisions`` (the decentralised env's), ``span/overloaded`` (``live_load``) (totals);
    * ``span/restarts``, ``span/restart_successes`` (totals): episodes that began from a partial design
      (``info["start_steps"] > 0``, :class:`~sb3_span.common.restarts.SelfRestartWrapper`); every other key
      counts only the episodes that began from the bare grounds;
    * ``eval/greedy_success_<category>``: every ``eval_freq`` steps, greedy masked episodes on every gap of
      each category;
    * ``span/last_structure``: every ``image_freq`` steps, a picture of the last finished structure
      (success or failure).

    A continued run (``sb3-span-train -i``) is one history: the moving averages, totals and means are kept on
    the model (attribute ``span_metrics_state``, saved with every checkpoint as SB3 saves its own episode
    buffers) and taken up again when training starts from a model that has them.

    :param ema: weight of the newest episode in the moving averages (0.01 in the paper)
    :param image_freq: steps between structure pictures (0: never)
    :param eval_freq: steps between greedy evaluations (0: never)
    :param eval_episodes_per_gap: greedy episodes per gap in each evaluation
    """

    def __init__(
        self,
        ema: float = PAPER_EMA,
        image_freq: int = 10_000,
        eval_freq: int = 0,
        eval_episodes_per_gap: int = 1,
        verbose: int = 0,
    ) -> None:
        super().__init__(verbose)
        self.metrics = EpisodeMetrics(ema)  # the span/ tags, shared with the decentralised runners
        for name, v in (
            ("image_freq", image_freq),
            ("eval_freq", eval_freq),
            ("eval_episodes_per_gap", eval_episodes_per_gap),
        ):
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ValueError(f"{name}={v!r} must be an integer >= 0")
        self.image_freq, self.eval_freq = image_freq, eval_freq
        self.eval_episodes_per_gap = max(1, eval_episodes_per_gap)
        self._last_structure: dict[str, Any] | None = None
        self._last_title = ""
        self._eval_env = None

    @property
    def ema(self) -> float:
        return self.metrics.ema

    @property
    def success_gap(self) -> dict[int, float]:
        return self.metrics.success_gap

    @property
    def success_category(self) -> dict[str, float]:
        return self.metrics.success_category

    @property
    def counts(self) -> dict[str, int]:
        return self.metrics.counts

    def state_dict(self) -> dict[str, Any]:
        """:return: the statistics that continue across a resumed run, as JSON-friendly values."""
        return self.metrics.state_dict()

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Take up the statistics of :meth:`state_dict` (a checkpoint's)."""
        self.metrics.load_state_dict(state)

    def _on_training_start(self) -> None:
        state = getattr(self.model, STATE_ATTRIBUTE, None)
        if state:
            self.load_state_dict(state)

    def _on_step(self) -> bool:
        for done, info in zip(self.locals["dones"], self.locals["infos"], strict=False):
            # a shared-policy MARL VecEnv reports each episode once per agent: count it once
            if done and "gap" in info and info.get("agent") in (None, "arm_0"):
                self._episode_end(info)
        if self.image_freq and self.n_calls % self.image_freq == 0 and self._last_structure is not None:
            self._log_picture()
        if self.eval_freq and self.n_calls % self.eval_freq == 0:
            self._greedy_eval()
        return True

    def _episode_end(self, info: dict[str, Any]) -> None:
        self.metrics.add(info, self.logger)
        if "final_structure" in info and not info.get("start_steps", 0):
            self._last_structure = info["final_structure"]
            self._last_title = (
                f"gap {int(info['gap'])}: {info.get('termination')}, {info.get('n_blocks')} blocks, step {self.num_timesteps}"
            )
        # on the model, so that every checkpoint saves it (a few hundred numbers)
        setattr(self.model, STATE_ATTRIBUTE, self.state_dict())

    def _log_picture(self) -> None:
        assert self._last_structure is not None  # _on_step calls this only once a structure was seen
        rgb = render_assembly(Assembly.from_export(self._last_structure), title=self._last_title, dpi=60)
        self.logger.record("span/last_structure", Image(rgb, "HWC"), exclude=("stdout", "log", "json", "csv"))

    def _greedy_eval(self) -> None:
        env = self._evaluation_env()
        task = env.unwrapped.task
        by_gap = greedy_success_by_gap(
            self.model, env, range(task.gap_range[0], task.gap_range[1] + 1), self.eval_episodes_per_gap
        )
        for category in task.categories:
            rates = [r for g, r in by_gap.items() if task.category(g) == category]
            if rates:
                self.logger.record(f"eval/greedy_success_{category}", float(np.mean(rates)))

    def _evaluation_env(self):
        if self._eval_env is None:
            spec = self.training_env.get_attr("spec")[0]  # the training env's id and kwargs, without its wrappers
            self._eval_env = gym.make(spec.id, **spec.kwargs)
        return self._eval_env

    def _on_training_end(self) -> None:
        if self._eval_env is not None:
            self._eval_env.close()
