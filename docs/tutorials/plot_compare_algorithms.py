"""
3. SACD vs MaskablePPO vs MaskableA2C
=====================================

The three masked algorithms of sb3-span on the same task, ``Span-Easy-v0`` (gaps 1 and 2), with the same
number of environment steps and the same triangle-grid CNN: :class:`sb3_span.SACD` (off-policy, one env, a
replay buffer), sb3-contrib's ``MaskablePPO`` and :class:`sb3_span.MaskableA2C` (on-policy, 4 envs each, as in
our hyperparameter files). We draw the paper's success curve of each from its Monitor file, with the same
functions as ``sb3-span-plot``, and tabulate how often the greedy policy of each succeeds.

The budgets are tiny so that the docs build stays short (768 steps each in the fast build, 3072 otherwise):
one seed and one short run per algorithm say nothing about which algorithm is better, only how to compare
them. For a real comparison, train several seeds each at the budgets of ``zoo/hyperparams/`` and draw
``sb3-span-plot --algo sacd ppo_mask a2c_mask`` (mean and min-max band over seeds), see :doc:`/zoo`.
"""

import os
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import matplotlib.pyplot as plt
import pandas as pd
import torch
from sb3_contrib import MaskablePPO
from stable_baselines3.common.env_util import make_vec_env

import sb3_span  # noqa: F401  (registers the env ids)
from sb3_span import SACD, MaskableA2C
from sb3_span.common.evaluation import greedy_success_by_gap
from sb3_span.common.extractors import TriangleGridCNN
from sb3_span.zoo.plot import success_ema
from sb3_span.zoo.run_folders import load_episodes

FAST = os.environ.get("SB3_SPAN_DOCS_FAST") == "1"
STEPS = 768 if FAST else 3072  # a multiple of MaskablePPO's rollout (4 envs x 64 steps): equal budgets
EMA = 0.05  # the paper uses 0.01; runs this short need a faster average to show a curve
torch.set_num_threads(1)

# the same features extractor and heads for all three (smaller than in zoo/hyperparams/, for the build)
POLICY_KWARGS = dict(
    net_arch=[64, 64],
    features_extractor_class=TriangleGridCNN,
    features_extractor_kwargs=dict(n_channels=16, n_conv_layers=2, padding=1),
)
ENV_KWARGS = dict(n_rows=5)  # gaps 1 and 2 need only a few rows; a smaller grid makes the CNN cheaper

ALGORITHMS = {
    "SACD": (
        SACD,
        1,
        dict(
            buffer_size=STEPS,
            learning_starts=200,
            batch_size=32,
            train_freq=4,
            gamma=0.95,
            tau=0.01,
            learning_rate=5e-4,
            target_entropy="auto_0.3",
        ),
    ),
    "MaskablePPO": (
        MaskablePPO,
        4,
        dict(n_steps=64, batch_size=64, n_epochs=4, gamma=0.95, learning_rate=5e-4, ent_coef=0.01),
    ),
    "MaskableA2C": (MaskableA2C, 4, dict(n_steps=16, gamma=0.95, learning_rate=7e-4, ent_coef=0.01)),
}

# %%
# Training
# --------
# ``make_vec_env`` wraps every env in a Monitor that writes ``<i>.monitor.csv`` into the run's folder, with the
# ``is_success`` and ``gap`` of every finished episode: the files that ``sb3-span-plot`` reads.

folders, models, wall = {}, {}, {}
for name, (algo, n_envs, kwargs) in ALGORITHMS.items():
    folders[name] = Path(tempfile.mkdtemp(prefix=f"{name}_"))
    venv = make_vec_env(
        "Span-Easy-v0",
        n_envs=n_envs,
        seed=0,
        env_kwargs=ENV_KWARGS,
        monitor_dir=str(folders[name]),
        monitor_kwargs=dict(info_keywords=("is_success", "gap")),
    )
    start = time.perf_counter()
    models[name] = algo("MultiInputPolicy", venv, policy_kwargs=POLICY_KWARGS, seed=0, **kwargs).learn(STEPS)
    wall[name] = time.perf_counter() - start
    print(f"{name}: {models[name].num_timesteps} steps in {wall[name]:.0f} s")
    venv.close()

# %%
# Success while training
# ----------------------
# :func:`~sb3_span.zoo.run_folders.load_episodes` reads the Monitor files of a run as rows (steps so far, gap,
# success, wall time); :func:`~sb3_span.zoo.plot.success_ema` computes the paper's moving average over the episodes of a
# range of gaps. This is the success of the *exploring* policy, the paper's curve.

episodes = {name: load_episodes(folder) for name, folder in folders.items()}
fig, axes = plt.subplots(1, 3, figsize=(12, 3.2), sharey=True)
for ax, (title, gaps) in zip(axes, (("easy: gaps 1-2", (1, 2)), ("gap 1", (1, 1)), ("gap 2", (2, 2))), strict=True):
    for name, rows in episodes.items():
        x, y = success_ema(rows, gaps, ema=EMA)
        ax.plot(x, y, label=name)
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("environment steps")
    ax.set_ylim(-0.02, 1.02)
axes[0].set_ylabel(f"success rate (EMA {EMA})")
axes[0].legend(fontsize=8)
fig.tight_layout()

# %%
# Greedy success
# --------------
# :func:`~sb3_span.common.evaluation.greedy_success_by_gap` plays greedy masked episodes (5 seeds per gap here)
# and returns the success rate for each gap: what ``sb3-span-enjoy --episodes-per-gap 5`` reports.

eval_env = gym.make("Span-Easy-v0", **ENV_KWARGS)
rows = []
for name, model in models.items():
    greedy = greedy_success_by_gap(model, eval_env, gaps=(1, 2), episodes_per_gap=5)
    done = episodes[name]
    rows.append(
        {
            "algorithm": name,
            "steps": model.num_timesteps,
            "training (s)": round(wall[name]),
            "episodes": len(done),
            "success while training": round(float(done[:, 2].mean()), 2),
            "greedy success, gap 1": greedy[1],
            "greedy success, gap 2": greedy[2],
        }
    )
table = pd.DataFrame(rows).set_index("algorithm")
table  # noqa: B018

# %%
# ``success while training`` is the fraction of all training episodes that succeeded (exploring, from the
# Monitor files), the greedy columns what the policy does when it stops exploring. With 4 envs, one step of the
# vectorised env is 4 environment steps: the budgets and the x axes count environment steps, summed over the
# envs.
#
# To see why masks matter, compare with an unmasked algorithm: ``python -m rl_zoo3.train --algo ppo --env
# Span-Easy-v0 --gym-packages sb3_span -conf my.yml`` (see :doc:`/zoo`). Of the 1848 actions only a handful are
# legal in a state (13 at the start of gap 1), so its early episodes almost all end with an invalid action.
