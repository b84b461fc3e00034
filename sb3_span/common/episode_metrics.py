"""The paper's episode metrics, one recorder for every way of training (issue #32).

:class:`EpisodeMetrics` takes the info dict of each finished episode and keeps what the paper reports: the
success EMA per gap and per category, the totals of each way an episode ends, the mean blocks and length of
the last 100 episodes and the restarted episodes. It writes them to an SB3
:class:`~stable_baselines3.common.logger.Logger` under one set of ``span/`` tags (listed in
``docs/tensorboard.md``), whoever drives the episodes: :class:`~sb3_span.common.callbacks.SpanMetricsCallback`
in SB3's ``learn()`` (Gymnasium runs and ``--marl shared``) and the team metrics of the decentralised
runners' own loops (``--marl independent`` and ``distil``, :mod:`sb3_span.marl.training`).
"""

from __future__ import annotations

from collections import defaultdict, deque
from typing import Any

import numpy as np
from stable_baselines3.common.logger import Logger

from sb3_span.common.success_rate import PAPER_EMA, updated_rate
from sb3_span.envs.constants import COLLAPSE, COLLISION, DEAD_END, INVALID, OVERLOADED, TRUNCATED

#: ``info["termination"]`` -> the ``span/<name>`` running total of the episodes that ended so (success is
#: in the success rates; a restarted episode is counted in ``span/restarts`` only).
TERMINATION_TOTALS = {
    COLLAPSE: "collapses",
    TRUNCATED: "truncations",
    DEAD_END: "dead_ends",
    INVALID: "invalid_actions",
    COLLISION: "collisions",
    OVERLOADED: "overloaded",
}
#: Episodes in the blocks and length means.
WINDOW = 100


class EpisodeMetrics:
    """Success EMAs, termination totals, blocks and length means and restarts over finished episodes.

    * ``span/success_rate_gap_<g>``, ``span/success_rate_<category>``: ``s <- s + ema ([success] - s)``
      over the finished episodes of that gap / category, from 0;
    * ``span/collapses``, ``span/truncations``, ``span/dead_ends``, ``span/invalid_actions``,
      ``span/collisions``, ``span/overloaded`` (totals, :data:`TERMINATION_TOTALS`);
    * ``span/blocks_used``, ``span/episode_length``: means over the last :data:`WINDOW` episodes (the length
      from ``length=`` or the Monitor's ``info["episode"]["l"]``; without either, no length);
    * ``span/restarts``, ``span/restart_successes`` (totals): episodes that began from a partial design
      (``info["start_steps"] > 0``); every other tag counts only the episodes from the bare grounds.

    :param ema: weight of the newest episode in the moving averages (0.01 in the paper)
    """

    def __init__(self, ema: float = PAPER_EMA) -> None:
        if not 0 < ema <= 1:
            raise ValueError(f"ema={ema!r} must be in (0, 1]")
        self.ema = ema
        self.success_gap: dict[int, float] = defaultdict(float)
        self.success_category: dict[str, float] = defaultdict(float)
        self.counts: dict[str, int] = defaultdict(int)
        self.lengths: deque[int] = deque(maxlen=WINDOW)
        self.blocks: deque[int] = deque(maxlen=WINDOW)

    def add(self, info: dict[str, Any], logger: Logger | None = None, length: int | None = None) -> dict[str, float]:
        """Count one finished episode (its last ``info``); :return: the tags it updates and their values, which
        are also recorded in ``logger`` when one is given (written out at the logger's next ``dump``)."""
        values = self._update(info, length)
        if logger is not None:
            for tag, value in values.items():
                logger.record(tag, value)
        return values

    def _update(self, info: dict[str, Any], length: int | None) -> dict[str, float]:
        success = bool(info.get("is_success"))
        if info.get("start_steps", 0):  # began from a partial design (restarts): not a success from the bare grounds
            self.counts["restarts"] += 1
            self.counts["restart_successes"] += int(success)
            return {"span/restarts": self.counts["restarts"], "span/restart_successes": self.counts["restart_successes"]}
        gap, category = int(info["gap"]), str(info.get("category", "all"))
        self.success_gap[gap] = updated_rate(self.success_gap[gap], success, self.ema)
        self.success_category[category] = updated_rate(self.success_category[category], success, self.ema)
        values: dict[str, float] = {
            f"span/success_rate_gap_{gap}": self.success_gap[gap],
            f"span/success_rate_{category}": self.success_category[category],
        }
        self.counts["episodes"] += 1
        termination = info.get("termination")
        for key, name in TERMINATION_TOTALS.items():
            self.counts[name] += termination == key
            values[f"span/{name}"] = self.counts[name]
        self.blocks.append(int(info.get("n_blocks", 0)))
        if length is None and "episode" in info:
            length = int(info["episode"]["l"])
        if length is not None:
            self.lengths.append(int(length))
        values["span/blocks_used"] = float(np.mean(self.blocks))
        if self.lengths:
            values["span/episode_length"] = float(np.mean(self.lengths))
        return values

    def state_dict(self) -> dict[str, Any]:
        """:return: the statistics that continue across a resumed run, as JSON-friendly values."""
        return {
            "success_gap": [[g, v] for g, v in sorted(self.success_gap.items())],
            "success_category": dict(self.success_category),
            "counts": dict(self.counts),
            "lengths": list(self.lengths),
            "blocks": list(self.blocks),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Take up the statistics of :meth:`state_dict` (a checkpoint's; one saved before a total existed
        starts that total at 0)."""
        self.success_gap.update({int(g): float(v) for g, v in state["success_gap"]})
        self.success_category.update({str(c): float(v) for c, v in state["success_category"].items()})
        self.counts.update({str(k): int(v) for k, v in state["counts"].items()})
        self.lengths.extend(int(v) for v in state["lengths"])
        self.blocks.extend(int(v) for v in state["blocks"])
