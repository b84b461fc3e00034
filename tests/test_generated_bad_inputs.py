"""Generated bad input (hypothesis): every env kwarg and the numeric flags of every console script.

The tables in test_bad_inputs.py and test_cli_errors.py are known answers; these tests throw values nobody
listed at the same boundaries and check the contract: a value is either accepted or refused with a
``ValueError`` that names the kwarg (envs), or with exit status 2 and one ``sb3-span-X: error:`` line, no
traceback and nothing written (console scripts).
"""

from __future__ import annotations

import importlib
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sb3_span.envs.registration import task_kwarg_names
from sb3_span.envs.task import SpanTask

#: Anything a user might pass: numbers of every kind, text, None, containers of them.
ANY_VALUE = st.recursive(
    st.one_of(
        st.none(),
        st.booleans(),
        st.integers(-(10**12), 10**12),
        st.floats(allow_nan=True, allow_infinity=True),
        st.complex_numbers(allow_nan=True),
        st.text(max_size=8),
    ),
    lambda inner: st.one_of(
        st.lists(inner, max_size=3), st.tuples(inner, inner), st.dictionaries(st.text(max_size=6), inner, max_size=3)
    ),
    max_leaves=6,
)
#: Words an error about a kwarg may name it by (a reward weight's or a category's own name, say).
NAMED_AS = {
    "rewards": ("reward",),
    "categories": ("categor",),
    "live_load": ("live_load",),
    "block_types": ("block_types", "block type"),
    "gap_range": ("gap_range",),
}
FAST = settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@pytest.mark.parametrize("kwarg", task_kwarg_names())
@FAST
@given(value=ANY_VALUE)
def test_every_task_kwarg_accepts_or_names_a_generated_value(kwarg, value):
    try:
        SpanTask(**{kwarg: value})
    except ValueError as exc:  # the one way to refuse: a ValueError that names what was wrong
        names = NAMED_AS.get(kwarg, (kwarg,))
        assert any(name in str(exc) for name in names), (kwarg, value, str(exc))


def _not_a_positive_int(text: str) -> bool:
    try:
        return int(text) < 1
    except ValueError:
        return True


def _not_a_weight(text: str) -> bool:
    try:
        return not 0 < float(text) < 1
    except ValueError:
        return True


def _not_positive(text: str) -> bool:
    try:
        return not (float(text) > 0 and math.isfinite(float(text)))
    except ValueError:
        return True


TEXT = st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"), min_size=1, max_size=12)
#: (script module, argv before the value, flag, what values are bad for it)
FLAGS = [
    ("sb3_span.zoo.train", ["--algo", "sacd", "--env", "Span-Easy-v0"], "-n", _not_a_positive_int),
    ("sb3_span.zoo.enjoy", [], "-n", _not_a_positive_int),
    ("sb3_span.zoo.enjoy", [], "--episodes-per-gap", _not_a_positive_int),
    ("sb3_span.zoo.plot", [], "--ema", _not_a_weight),
    ("sb3_span.zoo.experiments", ["exp1", "--report-only"], "--episodes-per-gap", _not_a_positive_int),
    ("sb3_span.zoo.experiments", ["exp1", "--train-only"], "--jobs", _not_a_positive_int),
    ("sb3_span.envs.planner_cli", ["--gaps", "1"], "--max-blocks", _not_a_positive_int),
    ("sb3_span.envs.planner_cli", ["--gaps", "1"], "--time-limit", _not_positive),
    ("sb3_span.envs.fabrication.cli", ["missing.json"], "--scale", _not_positive),
]


@pytest.mark.parametrize("module, before, flag, bad", FLAGS, ids=[f"{m.rsplit('.', 1)[1]}{f}" for m, _, f, _ in FLAGS])
@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(value=TEXT)
def test_console_script_flags_refuse_generated_values_in_one_line(
    module, before, flag, bad, value, tmp_path, monkeypatch, capsys
):
    if not bad(value) or value.startswith("-"):  # a valid value would start work; "-x" reads as another flag
        return
    monkeypatch.chdir(tmp_path)
    main = importlib.import_module(module).main
    try:
        rc = main([*before, f"{flag}={value}"])
    except SystemExit as exc:  # argparse's own refusals
        rc = exc.code
    err = capsys.readouterr().err
    assert rc == 2, (flag, value, err[-500:])
    assert "Traceback" not in err and err.strip().splitlines()[-1].startswith("sb3-span-"), err[-500:]
    assert not any(tmp_path.iterdir()), sorted(p.name for p in tmp_path.iterdir())  # nothing written
