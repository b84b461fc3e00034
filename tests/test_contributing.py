"""CONTRIBUTING.md's recipes, each followed once for real, and the guide's references checked against the tree.

A recipe is followed in the test's scope: its new row goes into the table the recipe names (``monkeypatch``, so
the table is whole again after the test), its new code into a test-local subclass or a module in ``tmp_path``,
and every place the recipe lists is shown to be needed (the check that fails without it) and enough (the new
thing then works, by a known answer). When a recipe changes, this module changes with it.
"""

from __future__ import annotations

import dataclasses
import inspect
import json
import re
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import rl_zoo3
import rl_zoo3.hyperparams_opt as opt
import test_bad_inputs
import yaml
from sphinx.errors import ExtensionError

import sb3_span  # noqa: F401
from sb3_span.algorithms import ALGORITHMS, algorithm_class
from sb3_span.envs import ENV_IDS, blocks, registration, span_env, span_parallel, span_parallel_v0
from sb3_span.envs import lattice as lt
from sb3_span.envs import rewards as rewards_module
from sb3_span.envs import task as task_module
from sb3_span.envs.assembly import max_gap
from sb3_span.envs.committed_plans import PLANNER_RESULTS
from sb3_span.envs.rewards import Rewards
from sb3_span.envs.task import SpanTask
from sb3_span.zoo import algos, train
from sb3_span.zoo import experiments as ex
from sb3_span.zoo.experiments import registry

ROOT = Path(__file__).resolve().parent.parent
GUIDE = ROOT / "CONTRIBUTING.md"
sys.path.insert(0, str(ROOT / "docs" / "_ext"))
import span_envref  # noqa: E402  (the docs' Sphinx extension: the generated reference tables)


# ------------------------------------------------------------------ a new block type
def test_recipe_block_type(monkeypatch):
    """One row of BLOCK_CELLS: a two-triangle diamond, usable by block_types at once; no id changes."""
    diamond = ((0, 0, lt.UP), lt.neighbour(0, 0, lt.UP, 1))  # an up triangle and the down one across its side 1
    monkeypatch.setitem(blocks.BLOCK_CELLS, "diamond", diamond)
    blocks.block_shape.cache_clear()  # and again at the end: the cache must not outlive the row
    try:
        shape = blocks.block_shape("diamond")
        assert shape.weight == 2.0 and shape.n_sides == 4  # a rhombus: four sides, one of each of 4 orientations
        assert shape.side_counts() == (1, 0, 1, 1, 0, 1)  # a flat bottom (k0) and top (k3)

        plain = gym.make("Span-v0").unwrapped
        both = gym.make("Span-v0", block_types=["hexagon", "diamond"]).unwrapped
        # the block-type axis grows from 1 to 2 and the diamond has no orientation with two sides, as the hexagon:
        # twice the actions, the other axes unchanged
        assert plain.task.sub_shape[1] == 1 and both.task.sub_shape == (
            *plain.task.sub_shape[:1],
            2,
            *plain.task.sub_shape[2:],
        )
        assert both.action_space.n == 2 * plain.action_space.n == 2 * 2 * 22 * 1 * 6 * plain.task.sub_shape[3]
        # a diamond placement is legal and plays
        obs, _ = both.reset(seed=0, options={"gap": 3})
        legal = [int(a) for a in np.flatnonzero(obs["action_mask"]) if both.task.encoding.decode(int(a))[1] == 1]
        assert legal
        both.step(legal[0])
        assert both.task.assembly.structure.pieces[-1].shape.name == "diamond"
        # no existing id changes: each pins its block list
        assert "diamond" not in ENV_IDS["SpanHourglass-v0"]["block_types"]
        assert gym.make("SpanHourglass-v0").action_space.n == 192
        assert gym.make("Span-v0").action_space.n == plain.action_space.n
        # the docs' kwargs table names the new type (read from the table, not typed)
        assert "`diamond`" in span_envref.kwargs_table()
        with pytest.raises(ValueError, match=r"'triangle' is not a block type; allowed: .*'diamond'"):
            gym.make("Span-v0", block_types=["triangle"])
    finally:
        blocks.block_shape.cache_clear()


# ------------------------------------------------------------------ a new reward term
@dataclasses.dataclass(frozen=True)
class RewardsWithCells(Rewards):
    """The recipe's new field: ``Rewards`` with one more weight (off by default)."""

    per_cell: float = 0.0  # per triangle of each placed block: a material cost by weight


class TaskPayingCells(SpanTask):
    """The recipe's payment in ``SpanTask.apply``, next to the placement terms."""

    def apply(self, placements):
        out = super().apply(placements)
        rw = self.rewards
        out.reward += rw.per_cell * sum(len(self.assembly.structure.pieces[i].shape.cells) for i in out.placed)
        return out


def _scripted_return(task: SpanTask, gap: int, actions: list[int]) -> tuple[float, int, str]:
    """Return, blocks placed and termination of the episode that plays ``actions`` (centralised action numbers)."""
    task.reset(gap)
    total, n_blocks, termination = 0.0, 0, None
    for action in actions:
        arm, sub = task.encoding.split(action)
        out = task.step({arm: sub})
        total, n_blocks, termination = total + out.reward, n_blocks + len(out.placed), out.termination
    return total, n_blocks, str(termination)


def test_recipe_reward_term(monkeypatch):
    """A field of Rewards paid in SpanTask.apply: the planner's gap-3 design of Span-v0 (5 hexagons) returns
    weight x 30 triangles more."""
    plan = next(p for p in json.loads((PLANNER_RESULTS / "Span-v0" / "plans.json").read_text())["plans"] if p["gap"] == 3)
    monkeypatch.setattr(task_module, "Rewards", RewardsWithCells)  # SpanTask reads its weights through it
    base, n_blocks, termination = _scripted_return(SpanTask(), 3, plan["actions"])
    off, _, _ = _scripted_return(TaskPayingCells(), 3, plan["actions"])
    paid, n_paid, termination_paid = _scripted_return(TaskPayingCells(rewards=dict(per_cell=-0.05)), 3, plan["actions"])
    assert (n_blocks, termination) == (n_paid, termination_paid) == (5, "success")  # a term changes no rule
    assert off == pytest.approx(base)  # off by default: the paper's rewards
    assert paid - base == pytest.approx(-0.05 * 6 * 5)  # five hexagons of six triangles each
    # the field's checks come from the dataclass
    with pytest.raises(ValueError, match="reward weight per_cell='x' must be a finite number"):
        SpanTask(rewards=dict(per_cell="x"))
    # the docs' rewards table refuses a weight without its meaning in REWARDS, and shows it with one
    monkeypatch.setattr(rewards_module, "Rewards", RewardsWithCells)
    with pytest.raises(ExtensionError, match=r"REWARDS is out of date with the code: undocumented \['per_cell'\]"):
        span_envref.rewards_table()
    monkeypatch.setitem(span_envref.REWARDS, "per_cell", "per triangle of each placed block")
    assert "| `per_cell` | +0 | per triangle of each placed block |" in span_envref.rewards_table()


# ------------------------------------------------------------------ a new algorithm
TINY_MODULE = '''"""A trivial algorithm for tests/test_contributing.py: MaskableA2C under another name."""

from sb3_span.a2c_mask import MaskableA2C


class TinyA2C(MaskableA2C):
    """MaskableA2C, registered as a new row of sb3_span.algorithms.ALGORITHMS."""
'''


def test_recipe_algorithm(tmp_path, monkeypatch, capsys):
    """A row of ALGORITHMS and its hyperparameter file: sb3-span-train --algo trains it; without a search space
    in SAMPLERS, -optimize refuses it by name (the sampler is the optional step of the recipe)."""
    (tmp_path / "span_tiny_algo.py").write_text(TINY_MODULE)
    monkeypatch.syspath_prepend(str(tmp_path))
    hyperparams = tmp_path / "hyperparams"
    hyperparams.mkdir()
    (hyperparams / "tiny_a2c.yml").write_text(
        "Span-Easy-v0:\n  n_timesteps: 16\n  policy: MultiInputPolicy\n  n_envs: 1\n  n_steps: 8\n"
        '  policy_kwargs: "dict(net_arch=[16], features_extractor_class=TriangleGridCNN, '
        'features_extractor_kwargs=dict(n_channels=4, n_conv_layers=1, padding=1))"\n'
    )
    monkeypatch.setitem(ALGORITHMS, "tiny_a2c", ("span_tiny_algo", "TinyA2C"))  # 1. the row
    monkeypatch.setattr(algos, "HYPERPARAMS_DIR", hyperparams)  # its file, zoo/hyperparams/tiny_a2c.yml
    # rl-zoo's tables are global: entries the registration adds are taken out again after the test
    for table in (rl_zoo3.ALGOS, opt.HYPERPARAMS_SAMPLER, opt.HYPERPARAMS_CONVERTER):
        monkeypatch.setitem(table, "tiny_a2c", None)
    monkeypatch.setattr(algos, "_REGISTERED", False)
    monkeypatch.chdir(tmp_path)

    tiny = algorithm_class("tiny_a2c")
    assert tiny.__name__ == "TinyA2C"
    argv = ["--algo", "tiny_a2c", "--env", "Span-Easy-v0", "-n", "16", "--seed", "0", "-f", "logs", "--eval-freq", "-1"]
    assert train.main([*argv, "--log-interval", "-1", "-tb", "tb", "--verbose", "0"]) == 0
    assert rl_zoo3.ALGOS["tiny_a2c"] is tiny and opt.HYPERPARAMS_SAMPLER["tiny_a2c"] is None  # no search space added
    model = tiny.load(tmp_path / "logs" / "tiny_a2c" / "Span-Easy-v0_1" / "Span-Easy-v0.zip", device="cpu")
    assert type(model) is tiny and model.num_timesteps == 16
    monkeypatch.delitem(opt.HYPERPARAMS_SAMPLER, "tiny_a2c")
    assert train.main([*argv, "-optimize", "--n-trials", "1"]) == 2
    err = capsys.readouterr().err
    assert "-optimize: --algo 'tiny_a2c' has no Optuna search space; tunable: a2c, a2c_mask," in err and "sacd" in err
    # without its hyperparameter file the zoo names what is missing
    (hyperparams / "tiny_a2c.yml").unlink()
    assert train.main(argv) == 2


# ------------------------------------------------------------------ a new experiment or setup
EXTRA_EXPERIMENT = """
  contrib_demo:
    env_id: Span-Easy-v0
    env_kwargs: {}
    categories: {easy: [1, 2]}
    setups:
      ppo_mask: {algo: ppo_mask, params: ["n_steps:16", "batch_size:16", "n_epochs:1", "n_envs:1"]}
    default_steps: 16
    robust_gaps: [1, 2]
"""


def test_recipe_experiment(tmp_path, monkeypatch, capsys):
    """An entry of a copy of experiments.yml is read by the registry, and sb3-span-experiment trains it."""
    table = tmp_path / "experiments.yml"
    table.write_text(registry.EXPERIMENTS_FILE.read_text() + EXTRA_EXPERIMENT)
    read = registry.load_experiments(table)
    assert set(read) == {*registry.EXPERIMENTS, "contrib_demo"}  # the entry, and the shipped ones unchanged
    assert all(read[name] == exp for name, exp in registry.EXPERIMENTS.items())
    demo = read["contrib_demo"]
    assert demo.gaps == range(1, 3) and registry.exp_category(demo, 2) == "easy"
    monkeypatch.setitem(registry.EXPERIMENTS, "contrib_demo", demo)
    monkeypatch.chdir(tmp_path)  # the zoo's default TensorBoard folder
    logs = tmp_path / "logs"
    assert ex.main(["contrib_demo", "--seeds", "0", "-f", str(logs), "--train-only", "--jobs", "1"]) == 0
    assert (logs / "ppo_mask" / "seed0" / "ppo_mask" / "Span-Easy-v0_1" / "Span-Easy-v0.zip").exists()
    assert "== ppo_mask seed 0: sb3-span-train --algo ppo_mask -n 16" in capsys.readouterr().out


@pytest.mark.parametrize("exp_name", sorted(registry.EXPERIMENTS))
def test_every_setup_names_a_known_algorithm_and_an_existing_recipe(exp_name):
    exp = registry.EXPERIMENTS[exp_name]
    assert exp.env_id in ENV_IDS
    for name, setup in exp.setups.items():
        assert setup["algo"] in ALGORITHMS, (exp_name, name)
        if "conf" in setup:
            recipe = yaml.safe_load((algos.HYPERPARAMS_DIR / setup["conf"]).read_text())
            assert exp.env_id in recipe, (exp_name, name, setup["conf"])
        if "checkpoint_of" in setup:
            assert setup["checkpoint_of"][0] in exp.setups, (exp_name, name)


# ------------------------------------------------------------------ a new env kwarg
def check_fixed_gap(value, n_cols: int) -> int | None:
    """The recipe's check (envs/task_args.py): None, or a gap the grid holds."""
    if value is None:
        return None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or not 1 <= value <= max_gap(n_cols):
        raise ValueError(f"fixed_gap={value!r} is not allowed; allowed: None or an integer 1..{max_gap(n_cols)}")
    return int(value)


class TaskWithFixedGap(SpanTask):
    """The recipe's parameter of SpanTask.__init__ (``fixed_gap``: every reset plays that gap), its check, its use
    and its entry in config()."""

    def __init__(self, *args, fixed_gap: int | None = None, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.fixed_gap = check_fixed_gap(fixed_gap, self.n_cols)

    def choose_gap(self, gap, rng):
        return super().choose_gap(self.fixed_gap if gap is None else gap, rng)

    def config(self):
        return {**super().config(), "fixed_gap": self.fixed_gap}


# the signature the faces read: SpanTask's with the new parameter before the face's own `arms`
_params = list(inspect.signature(SpanTask.__init__).parameters.values())
_new = inspect.Parameter("fixed_gap", inspect.Parameter.POSITIONAL_OR_KEYWORD, default=None)
TaskWithFixedGap.__init__.__signature__ = inspect.signature(
    SpanTask.__init__
).replace(  # type: ignore[attr-defined]
    parameters=[*_params[:-1], _new, _params[-1]]
)


def test_recipe_env_kwarg(monkeypatch):
    """A SpanTask parameter: both env faces take it, bad values get one line, and the docs and the bad-input
    table each refuse a kwarg they do not know."""
    for module in (registration, span_env, span_parallel, task_module):
        monkeypatch.setattr(module, "SpanTask", TaskWithFixedGap)
    env = gym.make("Span-v0", fixed_gap=4)
    assert {env.reset(seed=seed)[1]["gap"] for seed in range(6)} == {4}
    assert env.unwrapped.task.config()["fixed_gap"] == 4
    assert len({gym.make("Span-v0").reset(seed=seed)[1]["gap"] for seed in range(6)}) > 1  # off by default
    parallel = span_parallel_v0.parallel_env(fixed_gap=2)
    _, infos = parallel.reset(seed=0)
    assert {info["gap"] for info in infos.values()} == {2}
    message = "fixed_gap=99 is not allowed; allowed: None or an integer 1..13"
    with pytest.raises(ValueError, match=re.escape(message)):
        gym.make("Span-v0", fixed_gap=99)
    with pytest.raises(ValueError, match=re.escape("unknown keyword arguments ['fixd_gap']")):
        gym.make("Span-v0", fixd_gap=2)
    # the docs' kwargs table refuses a kwarg without its meaning in TASK_KWARGS
    with pytest.raises(ExtensionError, match=r"TASK_KWARGS is out of date with the code: undocumented \['fixed_gap'\]"):
        span_envref.kwargs_table()
    monkeypatch.setitem(span_envref.TASK_KWARGS, "fixed_gap", "None, or the gap every reset plays")
    assert "| `fixed_gap` | `None` | `None` | `None` | None, or the gap every reset plays |" in span_envref.kwargs_table()
    # the bad-input table must name it; then every id refuses its bad value
    with pytest.raises(AssertionError):
        test_bad_inputs.test_the_table_covers_every_kwarg()
    monkeypatch.setattr(test_bad_inputs, "BAD_KWARGS", [*test_bad_inputs.BAD_KWARGS, ("fixed_gap", 99, message)])
    test_bad_inputs.test_the_table_covers_every_kwarg()
    test_bad_inputs.test_gymnasium_ids_refuse_bad_kwargs("SpanHourglass-v0", "fixed_gap", 99, "fixed_gap=99 is not allowed")


# ------------------------------------------------------------------ the guide itself
def _guide_without_code_blocks() -> str:
    return re.sub(r"^```.*?^```", "", GUIDE.read_text(), flags=re.S | re.M)


def _tracked_top_level() -> set[str]:
    return {p.name for p in ROOT.iterdir() if not p.name.startswith(".") or p.name == ".ci"}


def test_every_path_the_guide_names_exists():
    """A path in backticks (first part a top-level entry of the checkout) exists; one with a placeholder
    (``zoo/hyperparams/<algo>.yml``) has its folder."""
    names = re.findall(r"`([^`\s]+)`", _guide_without_code_blocks())
    tops = _tracked_top_level() - {"out", "logs", "build"}
    paths = [n.split("::")[0] for n in names if "/" in n and n.split("/")[0] in tops]
    assert len(paths) > 30, paths  # the walk sees the guide's paths
    for path in paths:
        if "<" in path:
            path = path[: path.index("<")].rpartition("/")[0]
        assert (ROOT / path).exists(), f"CONTRIBUTING.md names {path}, which does not exist"


def test_every_test_and_constant_the_guide_names_exists():
    text = _guide_without_code_blocks()
    sources = "\n".join(
        p.read_text() for d in ("envs", "zoo", "sb3_span", "tests", "docs/_ext") for p in (ROOT / d).rglob("*.py")
    )
    for file, name in re.findall(r"`(tests/test_\w+\.py)::(\w+)`", text):
        assert re.search(rf"^def {name}\(", (ROOT / file).read_text(), re.M), f"{file}::{name} does not exist"
    tests = "\n".join(p.read_text() for p in (ROOT / "tests").glob("test_*.py"))
    for name in set(re.findall(r"`(test_\w+)`", text)):
        assert re.search(rf"^def {name}\(", tests, re.M), f"CONTRIBUTING.md names the test {name}, which does not exist"
    constants = set(re.findall(r"`([A-Z][A-Z0-9_]{2,})`", text))
    assert {"BLOCK_CELLS", "ALGORITHMS", "SAMPLERS", "REWARDS", "TASK_KWARGS", "BAD_KWARGS", "LEARNERS"} <= constants
    for name in constants:
        assert re.search(rf"\b{name}\b", sources), f"CONTRIBUTING.md names {name}, which the code does not"


def test_each_recipe_names_the_test_that_follows_it_and_at_most_three_places():
    recipes = re.split(r"^### ", _guide_without_code_blocks().split("\n## Recipes", 1)[1].split("\n## ", 1)[0], flags=re.M)[1:]
    assert [r.splitlines()[0] for r in recipes] == [
        "A new block type",
        "A new reward term",
        "A new algorithm",
        "A new experiment or setup",
        "A new env kwarg",
    ]
    here = Path(__file__).read_text()
    for recipe in recipes:
        followed = re.findall(r"Followed by `tests/test_contributing\.py::(test_recipe_\w+)`", recipe)
        assert len(followed) == 1 and f"\ndef {followed[0]}(" in here, recipe.splitlines()[0]
        steps = re.findall(r"^(\d+)\. `", recipe, re.M)
        assert steps and len(steps) <= 3, recipe.splitlines()[0]  # the places outside the new thing itself
