"""The experiments and their setups: :data:`EXPERIMENTS`, read from ``experiments.yml`` beside this module.

Also what a setup's recipe says about it (:func:`setup_env_kwargs`, :func:`planner_input`) and the categories'
arithmetic (:func:`exp_category`, :func:`category_means`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from sb3_span.common.search import SEARCH_METHODS
from sb3_span.envs.constants import PARALLEL_ENV
from sb3_span.envs.task_args import category_of
from sb3_span.zoo.algos import HYPERPARAMS_DIR

#: The experiments' table (YAML: the data a new setup is one entry of).
EXPERIMENTS_FILE = Path(__file__).resolve().parent / "experiments.yml"
#: The shipped agents (rl-zoo trained-agents layout; see sb3_span.zoo.trained_agents).
TRAINED_AGENTS = Path(__file__).resolve().parent.parent / "trained_agents"
#: the callback that puts the exact planner's designs into the replay buffer (its gaps: the answers a run has seen)
PLAN_DEMONSTRATIONS = "sb3_span.common.demonstrations.PlanDemonstrationsCallback"


@dataclass(frozen=True)
class Experiment:
    """One of the paper's experiments: the env and the categories it reports."""

    env_id: str
    env_kwargs: dict[str, Any]
    categories: dict[str, tuple[int, int]]
    setups: dict[str, dict[str, Any]] = field(default_factory=dict)
    default_steps: int = 20_000
    robust_gaps: tuple[int, ...] = ()
    # rows the summary table quotes for comparison: label -> category -> text
    reference: dict[str, dict[str, str]] = field(default_factory=dict)
    # policy-guided search of the report (see search_settings; None: the report runs none)
    search: dict[str, Any] | None = None

    @property
    def gaps(self) -> range:
        lo = min(r[0] for r in self.categories.values())
        hi = max(r[1] for r in self.categories.values())
        return range(lo, hi + 1)


#: the keys of an experiment's ``search`` entry, with their defaults (``gaps`` has none)
SEARCH_DEFAULTS: dict[str, Any] = {"budget": 32, "method": "dfs", "width": 2, "time_limit": 10.0}


def search_settings(entry: dict[str, Any] | None, where: str = "search entry") -> dict[str, Any] | None:
    """An experiment's ``search`` entry, checked, with the defaults filled in (None: the experiment has none).

    :raises ValueError: an unknown key, a gap range that is not two ordered gaps, or a bad budget, method, width
        or time limit, named with what is allowed
    """
    if entry is None:
        return None
    if not isinstance(entry, dict):
        raise ValueError(f"{where}: {entry!r}; allowed: a mapping with gaps, {', '.join(SEARCH_DEFAULTS)}")
    unknown = sorted(set(entry) - set(SEARCH_DEFAULTS) - {"gaps"})
    if unknown:
        raise ValueError(f"{where}: unknown keys {unknown}; allowed: gaps, {', '.join(SEARCH_DEFAULTS)}")
    settings = {**SEARCH_DEFAULTS, **entry}
    gaps = settings.get("gaps")
    if not (isinstance(gaps, (list, tuple)) and len(gaps) == 2 and all(isinstance(g, int) and g >= 1 for g in gaps)):
        raise ValueError(f"{where}: gaps={gaps!r}; allowed: [first, last], two gaps >= 1")
    if gaps[0] > gaps[1]:
        raise ValueError(f"{where}: gaps={list(gaps)!r}; allowed: first <= last")
    if settings["method"] not in SEARCH_METHODS:
        raise ValueError(f"{where}: method={settings['method']!r}; allowed: {', '.join(SEARCH_METHODS)}")
    for key in ("budget", "width"):
        if not isinstance(settings[key], int) or settings[key] < 1:
            raise ValueError(f"{where}: {key}={settings[key]!r}; allowed: an integer >= 1")
    if settings["width"] > settings["budget"]:
        raise ValueError(f"{where}: width={settings['width']} > budget={settings['budget']}; allowed: width <= budget")
    if not isinstance(settings["time_limit"], (int, float)) or not settings["time_limit"] > 0:
        raise ValueError(f"{where}: time_limit={settings['time_limit']!r}; allowed: seconds > 0")
    settings["gaps"] = (int(gaps[0]), int(gaps[1]))
    return settings


def _tuples(value: Any) -> Any:
    """``value`` with every list a tuple, nested ones too (env kwargs as ``--env-kwargs`` writes them)."""
    if isinstance(value, list):
        return tuple(_tuples(v) for v in value)
    if isinstance(value, dict):
        return {k: _tuples(v) for k, v in value.items()}
    return value


def _setup(entry: dict[str, Any]) -> dict[str, Any]:
    setup = dict(entry)
    if "checkpoint_of" in setup:
        setup["checkpoint_of"] = tuple(setup["checkpoint_of"])
    return setup


def load_experiments(path: Path = EXPERIMENTS_FILE) -> dict[str, Experiment]:
    """The experiments of a YAML table (see ``experiments.yml`` for its keys)."""
    table = yaml.safe_load(path.read_text())["experiments"]
    return {
        name: Experiment(
            entry["env_id"],
            _tuples(entry.get("env_kwargs") or {}),
            {c: (int(lo), int(hi)) for c, (lo, hi) in entry["categories"].items()},
            setups={s: _setup(v) for s, v in entry["setups"].items()},
            default_steps=int(entry["default_steps"]),
            robust_gaps=tuple(entry.get("robust_gaps") or ()),
            reference=dict(entry.get("reference") or {}),
            search=search_settings(entry.get("search"), f"{path.name}, experiment {name!r}: search"),
        )
        for name, entry in table.items()
    }


EXPERIMENTS = load_experiments()


def setup_env_name(exp: Experiment, setup: dict[str, Any]) -> str:
    """The env a setup's runs are named by: the parallel env for a decentralised setup."""
    return PARALLEL_ENV if setup.get("marl") else exp.env_id


def _recipe_entry(exp: Experiment, setup_name: str) -> dict[str, Any] | None:
    conf = exp.setups[setup_name].get("conf")
    if conf is None:
        return None
    return yaml.safe_load((HYPERPARAMS_DIR / conf).read_text()).get(exp.env_id, {})


def setup_env_kwargs(exp: Experiment, setup_name: str) -> dict[str, Any]:
    """The env kwargs a setup trains with: the experiment's (passed as ``--env-kwargs``, which replace a
    hyperparameter file's, as in rl-zoo) or else its hyperparameter file's ``env_kwargs``."""
    if exp.env_kwargs:
        return dict(exp.env_kwargs)
    entry = _recipe_entry(exp, setup_name)
    return dict(entry.get("env_kwargs") or {}) if entry is not None else {}


def planner_input(exp: Experiment, setup_name: str) -> str:
    """What of the exact planner a setup's training uses, read from its hyperparameter file: ``"none"``, or the
    gaps whose planner designs went into the replay buffer, marked as an ablation where they include gaps the
    report evaluates (a row trained on the answers it is graded on)."""
    entry = _recipe_entry(exp, setup_name)
    for item in (entry or {}).get("callback") or []:
        if isinstance(item, dict) and PLAN_DEMONSTRATIONS in item:
            gaps = sorted((item[PLAN_DEMONSTRATIONS] or {}).get("gaps") or exp.gaps)
            shown = f"{gaps[0]}-{gaps[-1]}" if gaps == list(range(gaps[0], gaps[-1] + 1)) else ", ".join(map(str, gaps))
            unseen = [g for g in exp.gaps if g not in gaps]
            note = f"; {unseen[0]}-{unseen[-1]} unseen" if unseen else ": the evaluated gaps' answers"
            return f"ablation, planner designs of gaps {shown}{note}"
    return "none"


def exp_category(exp: Experiment, gap: int) -> str:
    """The report category of ``gap`` in ``exp`` (its own table, which may differ from its env's: SpanTask's rule)."""
    return category_of(exp.categories, gap)


def category_means(exp: Experiment, per_gap: dict[int, float]) -> dict[str, float]:
    """:return: category -> the mean of ``per_gap`` over the category's gaps."""
    return {c: float(np.mean([per_gap[g] for g in range(lo, hi + 1)])) for c, (lo, hi) in exp.categories.items()}
