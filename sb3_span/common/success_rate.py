"""The paper's success rate: an exponential moving average over finished episodes (section 4.1.2).

``s <- s + ema * ([success] - s)`` with ``ema = 0.01``, starting at 0. One home for the rule: the metrics
callback and the decentralised runners update it episode by episode, ``sb3-span-plot`` and the experiment
reports draw it over whole runs.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

#: Weight of the newest episode in the paper's moving average.
PAPER_EMA = 0.01


def updated_rate(rate: float, success: bool | float, ema: float = PAPER_EMA) -> float:
    """:return: the success rate after one more episode."""
    return rate + ema * (float(success) - rate)


def rate_curve(successes: Iterable[bool | float], ema: float = PAPER_EMA) -> np.ndarray:
    """:return: the success rate after each episode of ``successes`` (from 0)."""
    rate, out = 0.0, []
    for success in successes:
        rate = updated_rate(rate, success, ema)
        out.append(rate)
    return np.array(out)
