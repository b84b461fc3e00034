"""End-to-end SACD training throughput of the experiment-2 recipe on ``SpanHourglass-v0`` (CPU, one process).

For each recipe, a SACD model is built from its hyperparameters exactly as ``sb3-span-train`` would (the
``SpanHourglass-v0`` entry of a zoo YAML file), trained through its ``learning_starts`` warm-up (uniform valid
actions, not timed) and then timed over ``--steps`` steady-state environment steps (policy actions and
updates), repeated ``--repeats`` times with the recipes interleaved, so that the load of the machine hits
every recipe alike. Printed per recipe: environment steps/s and updates/s (median over the repeats), the
ratio to the first recipe, and, from one more steady-state stretch run under ``cProfile``, the share of
time per part: the update (``SACD.train``) split into backward, optimiser steps and the rest (forward
passes, losses, replay sampling), acting (``_sample_action``: the policy's forward pass), the env
(``SpanningEnv.step``/``reset``) and everything else (wrappers, replay-buffer adds, callbacks). The
profiler slows Python-heavy parts a little; the steps/s figures come from the unprofiled stretches.

Recipes:

``previous``
    ``zoo/hyperparams/exp2_sacd.yml`` as it was up to commit 6b33baf, on that code path: 16 channels, two
    3x3 convs with stride 1 then 2, separate actor and critic extractors, the actor loss from a second
    critic pass.
``current``
    ``zoo/hyperparams/exp2_sacd.yml`` as it is now.
``size-agnostic``
    ``zoo/hyperparams/wide_sacd_explore.yml``'s network (issue #27: ``SupportCropCNN``, a window around the support
    block plus global features), on ``SpanHourglass-v0`` like the others.
``--conf FILE``
    any further YAML file with a ``SpanHourglass-v0`` entry (repeatable), for candidates.

Examples::

    python benchmarks/bench_train.py                       # previous vs current, 1 torch thread
    python benchmarks/bench_train.py --steps 4000 --repeats 3 --conf my_recipe.yml

Not a test: the figures depend on the machine and on what else runs on it; compare the ratios of one run.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from bench_algos import zoo_entry  # the zoo-entry reader of the sibling benchmark (benchmarks/ is on sys.path)
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.monitor import Monitor

import sb3_span  # noqa: F401  (registers the env ids)
from sb3_span import SACD
from sb3_span.common.extractors import TriangleGridCNN

ENV_ID = "SpanHourglass-v0"
CURRENT = Path(__file__).resolve().parents[1] / "zoo" / "hyperparams" / "exp2_sacd.yml"
#: issue #27's size-agnostic recipe (SupportCropCNN), timed on SpanHourglass-v0 (its network does not depend on the
#: grid, and SpanHourglass-v0 is what the other recipes run on)
WIDE = CURRENT.with_name("wide_sacd_explore.yml")
#: exp2_sacd.yml's SACD settings up to commit 6b33baf (the recipe of the single-seed results).
PREVIOUS: dict[str, Any] = dict(
    ent_coef="auto_0.1",
    target_entropy="auto_0.3",
    buffer_size=100_000,
    learning_starts=1000,
    batch_size=64,
    train_freq=4,
    gradient_steps=1,
    gamma=0.95,
    tau=0.01,
    learning_rate=5e-4,
    policy_kwargs=dict(
        net_arch=[128, 128],
        features_extractor_class=TriangleGridCNN,
        features_extractor_kwargs=dict(n_channels=16, n_conv_layers=2, padding=1, stride=2, features_dim=128),
    ),
)


def build(recipe: dict[str, Any], seed: int) -> SACD:
    """:return: a SACD model of ``recipe`` on a Monitor-wrapped ``SpanHourglass-v0``, trained through its warm-up."""
    env = Monitor(gym.make(ENV_ID), info_keywords=("is_success", "gap"))
    model = SACD("MultiInputPolicy", env, seed=seed, device="cpu", **recipe)
    model.set_logger(Logger(folder=None, output_formats=[]))
    model.learn(model.learning_starts, log_interval=None)
    return model


def timed_stretch(model: SACD, steps: int) -> tuple[float, int]:
    """:return: (seconds, updates) of ``steps`` more training steps."""
    updates, start = model._n_updates, time.perf_counter()
    model.learn(steps, reset_num_timesteps=False, log_interval=None)
    return time.perf_counter() - start, model._n_updates - updates


def update_ms(model: SACD, calls: int) -> float:
    """:return: mean milliseconds of one update (one gradient step of ``model.batch_size``) over ``calls`` calls."""
    start = time.perf_counter()
    for _ in range(calls):
        model.train(gradient_steps=1, batch_size=model.batch_size)
    return (time.perf_counter() - start) / calls * 1e3


def _cumulative(stats: pstats.Stats, file_part: str, name: str) -> float:
    """Cumulative seconds of the functions called ``name`` defined in a file whose path contains ``file_part``
    (outermost calls only: pstats' cumulative time already counts recursion once)."""
    return sum(
        value[3]
        for (path, _, func), value in stats.stats.items()  # type: ignore[attr-defined]
        if func == name and file_part in path
    )


def profile_shares(model: SACD, steps: int) -> dict[str, float]:
    """:return: the share of wall time per part over ``steps`` profiled training steps."""
    profiler = cProfile.Profile()
    start = time.perf_counter()
    profiler.enable()
    model.learn(steps, reset_num_timesteps=False, log_interval=None)
    profiler.disable()
    total = time.perf_counter() - start
    stats = pstats.Stats(profiler)
    update = _cumulative(stats, "sb3_span/sacd/sacd.py", "train")
    backward = _cumulative(stats, "torch/autograd/__init__.py", "backward")
    optimiser = _cumulative(stats, "torch/optim/optimizer.py", "wrapper")  # Optimizer.step's profiling wrapper
    acting = _cumulative(stats, "sb3_span/sacd/sacd.py", "_sample_action")
    env = _cumulative(stats, "envs/span_env.py", "step") + _cumulative(stats, "envs/span_env.py", "reset")
    return {
        "update: forward, losses, sampling": (update - backward - optimiser) / total,
        "update: backward": backward / total,
        "update: optimiser steps": optimiser / total,
        "acting (policy forward)": acting / total,
        "env step/reset": env / total,
        "other (wrappers, buffer, callbacks)": (total - update - acting - env) / total,
    }


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=2000, help="timed steady-state steps per repeat (default 2000)")
    p.add_argument("--repeats", type=int, default=2, help="timed stretches per recipe, interleaved (default 2)")
    p.add_argument("--profile-steps", type=int, default=1000, help="profiled steps per recipe (default 1000; 0: none)")
    p.add_argument("--update-calls", type=int, default=50, help="updates per timed round of the update cost (default 50)")
    p.add_argument("--threads", type=int, default=1, help="torch threads (default 1, as sb3-span-train)")
    p.add_argument("--conf", type=Path, action="append", default=[], help="more recipes: zoo YAML files")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    for name in ("steps", "repeats", "threads", "update_calls"):
        if getattr(args, name) < 1:
            p.error(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    if args.profile_steps < 0:
        p.error(f"--profile-steps must be >= 0, got {args.profile_steps}")
    th.set_num_threads(args.threads)
    wide = {k: v for k, v in zoo_entry("SpanHourglass-Wide-v0", WIDE).items() if k != "env_kwargs"}
    recipes = {
        "previous (exp2_sacd.yml at 6b33baf)": PREVIOUS,
        f"current ({CURRENT.name})": zoo_entry(ENV_ID, CURRENT),
        f"size-agnostic ({WIDE.name})": wide,
    }
    recipes.update({f"{path}": zoo_entry(ENV_ID, path) for path in args.conf})
    print(
        f"== SACD training throughput on {ENV_ID}, {args.threads} torch thread(s), {args.steps} steady-state steps "
        f"x {args.repeats} interleaved repeats per recipe ==",
        flush=True,
    )
    models = {name: build(recipe, args.seed) for name, recipe in recipes.items()}
    seconds: dict[str, list[float]] = {name: [] for name in models}
    updates: dict[str, list[int]] = {name: [] for name in models}
    for _ in range(args.repeats):
        for name, model in models.items():
            s, u = timed_stretch(model, args.steps)
            seconds[name].append(s)
            updates[name].append(u)
    base = None
    print(f"{'recipe':48s} {'env steps/s':>12s} {'updates/s':>10s} {'ratio':>7s}")
    for name in models:
        rate = args.steps / float(np.median(seconds[name]))
        update_rate = float(np.median(np.array(updates[name]) / np.array(seconds[name])))
        base = base or rate
        print(f"{name:48s} {rate:12.1f} {update_rate:10.2f} {rate / base:7.2f}x", flush=True)
    costs: dict[str, list[float]] = {name: [] for name in models}
    for _ in range(5 * args.repeats):  # rounds, interleaved like the stretches
        for name, model in models.items():
            costs[name].append(update_ms(model, args.update_calls))
    reference = list(models)[1] if len(models) > 1 else next(iter(models))
    ref_ms = float(np.median(costs[reference]))
    print(f"\n{'recipe':48s} {'ms/update':>10s} {'vs ' + reference.split(' ')[0]:>12s}")
    for name in models:
        ms = float(np.median(costs[name]))
        print(f"{name:48s} {ms:10.2f} {ms / ref_ms:11.2f}x", flush=True)
    if args.profile_steps:
        print(f"\nshare of wall time per part ({args.profile_steps} profiled steady-state steps):")
        shares = {name: profile_shares(model, args.profile_steps) for name, model in models.items()}
        parts = list(next(iter(shares.values())))
        print(f"{'part':38s} " + " ".join(f"{name.split(' ')[0]:>10s}" for name in shares))
        for part in parts:
            print(f"{part:38s} " + " ".join(f"{100 * shares[name][part]:9.1f}%" for name in shares))


if __name__ == "__main__":
    main()
