"""The paper's success rate (section 4.1.2): one rule, used by the callback, the MARL runners and the plots."""

import numpy as np
import pytest

from sb3_span.common.success_rate import PAPER_EMA, rate_curve, updated_rate
from sb3_span.zoo.plot import success_ema


def test_known_values():
    assert PAPER_EMA == 0.01
    assert np.allclose(rate_curve([1, 1, 0], ema=0.5), [0.5, 0.75, 0.375])
    assert updated_rate(0.2, True) == pytest.approx(0.2 + 0.01 * 0.8)
    assert rate_curve([]).shape == (0,)


def test_plot_curve_is_the_rule_over_the_episodes_of_the_category():
    episodes = np.array([[10, 1, 1], [20, 4, 1], [30, 2, 0], [40, 1, 1]], dtype=float)  # steps, gap, success
    steps, rate = success_ema(episodes, (1, 2), ema=0.5)
    assert steps.tolist() == [10, 30, 40] and np.allclose(rate, [0.5, 0.25, 0.625])
