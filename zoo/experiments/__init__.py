"""``sb3-span-experiment``: the paper's two experiments, resumable, with their curves and results tables.

``sb3-span-experiment exp1|exp2 [--setups ...] [--seeds ...] [-n STEPS]`` trains every (setup, seed) that is not
finished yet through ``sb3-span-train`` and then writes the report; ``--report-only`` skips the training.

* ``exp1`` (paper section 4.1, Figure 6): ``Span-v0`` rules (hexagons, any support) on gaps 1-5, categories easy
  (1-2) and hard (3-5). Setups: ``sacd`` (``zoo/hyperparams/exp1_sacd.yml``), ``a2c_mask``, ``ppo_mask``
  (centralised: one agent drives both arms)
  and the decentralised ``decentralised`` (one independent SACD per arm on ``span_parallel_v0``) and
  ``distilled`` (one policy for both arms, DAgger from the seed's shipped 100k-step ``sacd`` teacher).
* ``exp2`` (section 4.2, Figures 10 and 14): ``SpanHourglass-v0`` (hexagons and hourglasses, last-block rule,
  gaps 1-19). Setups ``sacd`` (``zoo/hyperparams/exp2_sacd.yml``: the paper's training, a small CNN),
  ``sacd_demos`` (``exp2_sacd_demos.yml``: plus the planner's designs as replay-buffer demonstrations),
  ``a2c_mask`` and ``ppo_mask`` (their default hyperparameter files with exp2's small CNN), the material-aware
  ``sacd_material`` / ``sacd_material_heavy``, and issue #15's sample-efficiency checks, ``sacd_demos`` on other
  recipes: ``sacd_demos_previous`` (before the speed-up), ``sacd_demos_40k`` (the 40k checkpoints),
  ``sacd_demos_tf4`` (an update every 4 steps), ``sacd_demos_lr2x`` / ``sacd_demos_lr2x_tau2x`` (twice the step
  size, and twice the target rate) and ``sacd_demos_b128`` (twice the batch); compare them at equal steps with
  ``benchmarks/sample_efficiency.py``.
* ``exp2_load8`` (issue #29): experiment 2 with a live load (``live_load={"force": 8}``: the finished span must
  also carry 8 triangle weights at each top-surface point, one at a time). Setup ``sacd_explore`` (the unloaded
  headline recipe, 100,000 steps, as exp2's ``sacd_explore_100k``); the report sets its designs against the
  loaded planner's minima.
* ``wide`` (issue #27): ``SpanHourglass-Wide-v0`` (experiment 2's rules on a 40 x 32 grid, gaps 1-30). Setup
  ``sacd_explore`` (``zoo/hyperparams/wide_sacd_explore.yml``: the headline recipe with the size-agnostic
  ``SupportCropCNN``) trains on gaps 1-12 only; the report's categories ``held_out`` (13-19) and ``beyond``
  (20-30) are gaps training never saw.

Layout: ``<log-folder>/<setup>/seed<k>/`` is the rl-zoo log folder of one (setup, seed). A run that was
stopped continues from its newest checkpoint with ``sb3-span-train -i`` (model, replay buffer, step count) in a
new rl-zoo run folder; the report joins the chained folders. A run counts as finished when its saved model has
at least ``-n`` steps. The report (``--out``) holds ``results.md`` (per setup and seed: training steps, wall
time, greedy success per category over ``--episodes-per-gap`` episodes per gap, the Figure-14 forced-first-
action success), ``results.json``, ``success_rate.png`` (the paper's success EMA per category, mean and min-max
band over seeds) and ``structures_<setup>.png`` (the greedy structures of seed 0, one per gap).

The package, by job: :mod:`~sb3_span.zoo.experiments.registry` (the experiments and setups, read from
``experiments.yml``), :mod:`~sb3_span.zoo.experiments.runs` (runs on disk and their histories),
:mod:`~sb3_span.zoo.experiments.training` and :mod:`~sb3_span.zoo.experiments.cluster` (training, here or on Ray),
:mod:`~sb3_span.zoo.experiments.evaluation`, :mod:`~sb3_span.zoo.experiments.curves`,
:mod:`~sb3_span.zoo.experiments.report` and :mod:`~sb3_span.zoo.experiments.decentralised` (the report),
:mod:`~sb3_span.zoo.experiments.material` (the designs against the planner's minima and their builds),
:mod:`~sb3_span.zoo.experiments.agents` (the shipped agents' index and their export) and
:mod:`~sb3_span.zoo.experiments.cli` (the command line; ``python -m sb3_span.zoo.experiments`` runs it).
"""

from __future__ import annotations

from sb3_span.zoo.experiments.agents import export_agents, shipped_history, shipped_model
from sb3_span.zoo.experiments.cli import main
from sb3_span.zoo.experiments.curves import draw_curves, seed_curves
from sb3_span.zoo.experiments.evaluation import evaluate, evaluate_marl
from sb3_span.zoo.experiments.registry import (
    EXPERIMENTS,
    PLAN_DEMONSTRATIONS,
    TRAINED_AGENTS,
    Experiment,
    category_means,
    exp_category,
    planner_input,
    setup_env_kwargs,
)
from sb3_span.zoo.experiments.report import collect_histories, planner_minimum, report, results_table, summary_table
from sb3_span.zoo.experiments.runs import History, joined_episodes, logged_history, run_folders, run_status
from sb3_span.zoo.experiments.training import run_logged, seed_command, train_all, train_command, train_parallel
from sb3_span.zoo.run_folders import saved_steps

__all__ = [
    "EXPERIMENTS",
    "PLAN_DEMONSTRATIONS",
    "TRAINED_AGENTS",
    "Experiment",
    "History",
    "category_means",
    "collect_histories",
    "draw_curves",
    "evaluate",
    "evaluate_marl",
    "exp_category",
    "export_agents",
    "joined_episodes",
    "logged_history",
    "main",
    "planner_input",
    "planner_minimum",
    "report",
    "results_table",
    "run_folders",
    "run_logged",
    "run_status",
    "saved_steps",
    "seed_command",
    "seed_curves",
    "setup_env_kwargs",
    "shipped_history",
    "shipped_model",
    "summary_table",
    "train_all",
    "train_command",
    "train_parallel",
]
