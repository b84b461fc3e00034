"""
2. Train SACD on an easy gap and watch it in TensorBoard
========================================================

:class:`sb3_span.SACD` (discrete soft actor-critic with action masks, the paper's algorithm) learns to bridge the
easy gaps of ``Span-Easy-v0`` (gaps 1 and 2, drawn at random each episode).
:class:`~sb3_span.common.callbacks.SpanMetricsCallback` logs the paper's success rates to TensorBoard; we read
the event file back, plot the curves as TensorBoard would, and let the trained agent build greedily with masks
(:func:`~sb3_span.common.evaluation.greedy_episode`, what ``sb3-span-enjoy`` plays).

The budget is tiny so that the docs build stays short (1500 steps in the fast build, 4000 otherwise, about a
minute on one CPU thread): the agent is far from trained, and the numbers below are whatever this build got.
``sb3-span-train --algo sacd --env Span-Easy-v0`` trains 30000 steps with the full network of
``zoo/hyperparams/sacd.yml``; see :doc:`/zoo` and :doc:`/tensorboard`.
"""

import io
import os
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import matplotlib.pyplot as plt
import torch
from stable_baselines3.common.monitor import Monitor
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

import sb3_span  # noqa: F401  (registers the env ids)
from sb3_span import SACD
from sb3_span.common.callbacks import SpanMetricsCallback
from sb3_span.common.evaluation import greedy_episode
from sb3_span.common.extractors import TriangleGridCNN

FAST = os.environ.get("SB3_SPAN_DOCS_FAST") == "1"
STEPS = 1500 if FAST else 4000
torch.set_num_threads(1)  # small networks: one thread is fastest, and the docs build shares the machine

# %%
# The environment
# ---------------
# ``Span-Easy-v0`` with 5 grid rows instead of 10: structures over gaps 1 and 2 are at most a few rows high,
# and a smaller grid makes the CNN cheaper. The Monitor records ``is_success`` and ``gap`` per episode, as our
# hyperparameter files ask it to.

env = Monitor(gym.make("Span-Easy-v0", n_rows=5), info_keywords=("is_success", "gap"))
print("actions:", env.action_space, " grid:", env.observation_space["observation"].shape)

# %%
# The agent
# ---------
# The hyperparameters of ``zoo/hyperparams/sacd.yml`` scaled down: a triangle-grid CNN with 16 instead of 32
# channels, ``net_arch=[64, 64]`` instead of ``[128, 128]``, batches of 32, and learning from step 300 (warm-up
# steps are uniform over the legal actions). ``target_entropy="auto_0.3"`` sets each state's target entropy to
# 0.3 log(number of legal actions).
#
# The callback uses ``ema=0.05`` instead of the paper's 0.01 so that a run this short shows a curve, draws the
# last finished structure every 500 steps and runs a greedy evaluation on both gaps every 250 steps.

tensorboard_dir = Path(tempfile.mkdtemp(prefix="sacd_tb_"))
model = SACD(
    "MultiInputPolicy",
    env,
    buffer_size=STEPS,
    learning_starts=300,
    batch_size=32,
    train_freq=4,
    gamma=0.95,
    tau=0.01,
    learning_rate=5e-4,
    target_entropy="auto_0.3",
    seed=0,
    tensorboard_log=str(tensorboard_dir),
    policy_kwargs=dict(
        net_arch=[64, 64],
        features_extractor_class=TriangleGridCNN,
        features_extractor_kwargs=dict(n_channels=16, n_conv_layers=2, padding=1),
    ),
)
callback = SpanMetricsCallback(ema=0.05, image_freq=500, eval_freq=250)
start = time.perf_counter()
model.learn(STEPS, callback=callback)
print(f"{STEPS} steps in {time.perf_counter() - start:.0f} s; TensorBoard run:", [p.name for p in tensorboard_dir.iterdir()])

# %%
# Reading TensorBoard's event file
# --------------------------------
# ``tensorboard --logdir <folder>`` would show these curves in a browser. Here TensorBoard's
# ``EventAccumulator`` reads the same event file; ``size_guidance`` 0 keeps every event.

run = next(tensorboard_dir.iterdir())  # SACD_1
acc = EventAccumulator(str(run), size_guidance={"scalars": 0, "images": 0}).Reload()
print("scalars:", acc.Tags()["scalars"])
print("images:", acc.Tags()["images"])
for tag in ("span/collapses", "span/dead_ends", "span/truncations", "span/invalid_actions"):
    print(f"{tag}: {acc.Scalars(tag)[-1].value:.0f} episodes in all")


def curve(tag):
    events = acc.Scalars(tag)
    return [e.step for e in events], [e.value for e in events]


fig, axes = plt.subplots(2, 2, figsize=(10, 6))
ax = axes[0, 0]
for tag in ("span/success_rate_gap_1", "span/success_rate_gap_2", "span/success_rate_easy"):
    ax.plot(*curve(tag), label=tag)
ax.plot(*curve("rollout/success_rate"), ":", label="rollout/success_rate")
ax.set_ylim(-0.02, 1.02)
ax.set_title("success while training (exploring policy)", fontsize=10)
ax.legend(fontsize=7)
ax = axes[0, 1]
ax.step(*curve("eval/greedy_success_easy"), where="post", marker="o", label="eval/greedy_success_easy")
ax.set_ylim(-0.05, 1.05)
ax.set_title("greedy masked evaluation (both gaps)", fontsize=10)
ax.legend(fontsize=7)
ax = axes[1, 0]
ax.plot(*curve("train/entropy"), label="train/entropy")
ax.plot(*curve("train/target_entropy"), "--", label="train/target_entropy")
ax.plot(*curve("train/ent_coef"), label="train/ent_coef (alpha)")
ax.set_title("policy entropy and temperature", fontsize=10)
ax.legend(fontsize=7)
ax = axes[1, 1]
ax.plot(*curve("span/episode_length"), label="span/episode_length")
ax.plot(*curve("span/blocks_used"), label="span/blocks_used")
ax.set_title("placements and blocks per episode (last 100)", fontsize=10)
ax.legend(fontsize=7)
for ax in axes.flat:
    ax.set_xlabel("environment steps", fontsize=8)
fig.tight_layout()

# %%
# SACD lowers the temperature α while the policy's entropy is above its target and raises it while it is
# below; the target is set per state from the number of legal actions, so it moves with the states in each
# batch. α starts at 1 and changes slowly, so a run this short shows only the beginning of that. See
# :doc:`/tensorboard` for every key.
#
# The Images tab
# --------------
# ``span/last_structure`` is a picture of the last finished episode (success or not), taken every
# ``image_freq`` steps. Decoded from the event file:

images = acc.Images("span/last_structure")
fig, axes = plt.subplots(1, len(images), figsize=(3.4 * len(images), 2.0), squeeze=False)
for ax, event in zip(axes[0], images, strict=True):
    ax.imshow(plt.imread(io.BytesIO(event.encoded_image_string), format="png"))
    ax.set_title(f"step {event.step}", fontsize=9)
    ax.axis("off")
fig.tight_layout()

# %%
# Greedy masked play
# ------------------
# :func:`~sb3_span.common.evaluation.greedy_episode` resets the env to a given gap and plays the most probable
# legal action until the episode ends; with ``frames=[]`` it also renders every step. It returns the final
# ``info`` with the episode's ``return`` and ``actions``.

play_env = gym.make("Span-Easy-v0", n_rows=5, render_mode="rgb_array")
results = {}
for gap in (1, 2):
    frames = []
    info = greedy_episode(model, play_env, gap, seed=0, frames=frames)
    results[gap] = (info, frames)
    print(
        f"gap {gap}: {info['termination']}, {info['n_blocks']} blocks, return {info['return']:+.2f}, actions {info['actions']}"
    )

fig, axes = plt.subplots(1, 2, figsize=(10, 2.6))
for ax, (gap, (info, frames)) in zip(axes, results.items(), strict=True):
    ax.imshow(frames[-1])
    ax.set_title(f"gap {gap}: {info['termination']} after {len(info['actions'])} placements", fontsize=10)
    ax.axis("off")
fig.tight_layout()

# %%
# Step by step, the episode on gap 2 (the env renders held blocks hatched: an arm keeps holding the block it
# placed last until it places its next one):

info, frames = results[2]
fig, axes = plt.subplots(1, len(frames), figsize=(2.6 * len(frames), 1.8), squeeze=False)
for i, (ax, frame) in enumerate(zip(axes[0], frames, strict=True)):
    ax.imshow(frame[frame.shape[0] // 3 :])  # the lower part of the grid: where the blocks are
    ax.set_title("reset" if i == 0 else f"placement {i}", fontsize=9)
    ax.axis("off")
fig.tight_layout()

# %%
# ``info["final_structure"]`` is the finished structure in the stability checker's JSON form:
# ``sb3-span-check`` re-checks it, and :doc:`plot_fabrication` builds such a file with two simulated robot arms.

from sb3_span.envs.polygons import check_structure  # noqa: E402

for gap, (info, _) in results.items():
    print(
        f"gap {gap}: {sum(b['support'] != 'ground' for b in info['final_structure']['blocks'])} blocks,",
        "checker:",
        check_structure(info["final_structure"]),
    )

# %%
# Saving and loading work as in SB3: ``model.save("sacd_easy")`` and ``SACD.load("sacd_easy")``. With the
# zoo, the same run is ``sb3-span-train --algo sacd --env Span-Easy-v0 -n 4000 --env-kwargs n_rows:5``
# (with the full network), ``sb3-span-enjoy --algo sacd --env Span-Easy-v0`` plays it, and
# ``tensorboard --logdir tensorboard/`` shows its curves.
