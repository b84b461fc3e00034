"""Where the exact planner's committed designs live: ``docs/planner_results/`` in a checkout, and the package data
``sb3_span/planner_results/`` in an installed wheel (``setup.cfg`` maps the one folder to the other), so that a
wheel and a checkout find the same files."""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent.parent  # the sb3_span package of an install (envs/ is sb3_span.envs)
_CHECKOUT = _PACKAGE / "docs" / "planner_results"  # in a checkout envs/ sits beside docs/
#: The folder of the committed planner results: ``<env id>/plans.json`` and ``live_load/F<force>/plans.json``.
PLANNER_RESULTS = _CHECKOUT if _CHECKOUT.is_dir() else _PACKAGE / "planner_results"
#: How the recipes (``plans:`` of the zoo YAML files) name a committed plans file: relative to a checkout's root.
RECIPE_PREFIX = ("docs", "planner_results")


def resolve_plans(path: str | Path) -> Path:
    """A plans path as given: the file itself if it exists, else a ``docs/planner_results/...`` path of the
    recipes read from the committed results (so that a recipe runs outside a checkout too)."""
    path = Path(path)
    if path.exists() or path.parts[: len(RECIPE_PREFIX)] != RECIPE_PREFIX:
        return path
    return PLANNER_RESULTS.joinpath(*path.parts[len(RECIPE_PREFIX) :])
