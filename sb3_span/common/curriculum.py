"""A curriculum over gaps: train on the small gaps first and widen the range as the agent masters them.

The environment's rules stay as they are (the paper's rules, whatever ``env_kwargs`` say); only the
distribution of the gaps drawn at reset changes, through ``SpanningEnv.set_training_gaps``. In an rl-zoo
hyperparameter file::

    SpanHourglass-v0:
      ...
      callback:
        - sb3_span.common.callbacks.SpanMetricsCallback:
            image_freq: 5000
        - sb3_span.common.curriculum.GapCurriculumCallback:
            start: 4
            threshold: 0.6
"""

from __future__ import annotations

from collections import defaultdict, deque

from stable_baselines3.common.callbacks import BaseCallback


class GapCurriculumCallback(BaseCallback):
    """Widens the training gaps one at a time: episodes draw gaps uniformly from ``lo..frontier``.

    The frontier starts at ``start`` and moves one gap on once the last ``window`` training episodes at the
    frontier gap succeeded at a rate of at least ``threshold`` (stochastic policy, as it trains). The smaller
    gaps stay in the draw so that they are not forgotten. ``curriculum/frontier`` goes to the logger.
    The frontier is saved with nothing: after ``sb3-span-train -i`` it starts again from ``start`` and climbs
    back within a few windows when the agent still masters those gaps.

    :param start: first frontier (largest gap drawn at first)
    :param threshold: success rate at the frontier gap that moves the frontier, in (0, 1]
    :param window: frontier episodes the rate is measured over
    """

    def __init__(self, start: int = 4, threshold: float = 0.6, window: int = 20, verbose: int = 0) -> None:
        super().__init__(verbose)
        if isinstance(start, bool) or not isinstance(start, int) or start < 1:
            raise ValueError(f"start={start!r} must be an integer >= 1 (a gap)")
        if not 0 < threshold <= 1:
            raise ValueError(f"threshold={threshold!r} must be in (0, 1]")
        if isinstance(window, bool) or not isinstance(window, int) or window < 1:
            raise ValueError(f"window={window!r} must be an integer >= 1")
        self.start, self.threshold, self.window = start, float(threshold), window
        self.frontier = start
        self._results: dict[int, deque[bool]] = defaultdict(lambda: deque(maxlen=self.window))
        self._lo = self._hi = 1

    def _on_training_start(self) -> None:
        ranges = self.training_env.get_attr("task")
        self._lo, self._hi = ranges[0].gap_range
        if not self._lo <= self.start <= self._hi:
            raise ValueError(f"start={self.start} is outside the env's gap range {self._lo}..{self._hi}")
        self.frontier = self.start
        self._apply()

    def _apply(self) -> None:
        self.training_env.env_method("set_training_gaps", list(range(self._lo, self.frontier + 1)))
        self.logger.record("curriculum/frontier", self.frontier)
        if self.verbose:
            print(f"curriculum: gaps {self._lo}..{self.frontier} at step {self.num_timesteps}")

    def _on_step(self) -> bool:
        for done, info in zip(self.locals["dones"], self.locals["infos"], strict=False):
            if done and "gap" in info:
                self._results[int(info["gap"])].append(bool(info.get("is_success")))
        results = self._results[self.frontier]
        if self.frontier < self._hi and len(results) == self.window and sum(results) >= self.threshold * self.window:
            self.frontier += 1
            self._apply()
        return True
