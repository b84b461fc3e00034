"""Figures of the TensorBoard page, read back from a tiny TensorBoard run made at build time.

The first call trains MaskablePPO on ``Span-Easy-v0`` for a few hundred steps with
:class:`~sb3_span.common.callbacks.SpanMetricsCallback` writing to a temporary TensorBoard folder (about 10-20 s
on one CPU thread) and loads the event file with TensorBoard's ``EventAccumulator``; both figures of
``docs/tensorboard.md`` use that one run (module-level cache).

The page documents every key that the callback logs. :func:`check_documented_keys` fails the build when the
run logs a ``span/`` or ``eval/greedy_`` key that :data:`DOCUMENTED` does not know, or when a documented key
is missing from the run, so the page cannot drift from the code.
"""

from __future__ import annotations

import io
import logging
import os
import re
import shutil
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt

FAST = os.environ.get("SB3_SPAN_DOCS_FAST") == "1"
#: Environment steps of the build-time run (4 envs, one logger dump per 64 steps).
N_STEPS = 512 if FAST else 1024
#: EMA weight of the build-time run: larger than the paper's 0.01 so that a run this short shows a curve.
EMA = 0.05

#: Key patterns of SpanMetricsCallback that docs/tensorboard.md explains (checked against the run).
DOCUMENTED = (
    r"span/success_rate_gap_\d+",
    r"span/success_rate_[a-z]+",
    r"span/episode_length",
    r"span/blocks_used",
    r"span/collapses",
    r"span/truncations",
    r"span/dead_ends",
    r"span/invalid_actions",
    r"span/collisions",
    r"span/overloaded",
    r"span/last_structure",
    r"eval/greedy_success_[a-z]+",
)

_RUN: dict = {}


def _accumulator():
    """The EventAccumulator of the build-time run (trained on the first call)."""
    if "acc" in _RUN:
        return _RUN["acc"]
    import torch
    from sb3_contrib import MaskablePPO
    from stable_baselines3.common.env_util import make_vec_env
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    import sb3_span  # noqa: F401  (registers the env ids)
    from sb3_span.common.callbacks import SpanMetricsCallback
    from sb3_span.common.extractors import TriangleGridCNN

    torch.set_num_threads(1)
    logging.getLogger("tensorboard").setLevel(logging.WARNING)  # its INFO lines would clutter the build output
    folder = Path(tempfile.mkdtemp(prefix="sb3_span_tb_"))
    env = make_vec_env("Span-Easy-v0", n_envs=4, seed=0, monitor_kwargs=dict(info_keywords=("is_success", "gap")))
    model = MaskablePPO(
        "MultiInputPolicy",
        env,
        n_steps=16,
        batch_size=64,
        n_epochs=4,
        gamma=0.95,
        learning_rate=5e-4,
        ent_coef=0.01,
        seed=0,
        tensorboard_log=str(folder),
        policy_kwargs=dict(
            net_arch=[64, 64],
            features_extractor_class=TriangleGridCNN,
            features_extractor_kwargs=dict(n_channels=16, n_conv_layers=2, padding=1),
        ),
    )
    # image_freq and eval_freq count callback calls, i.e. steps of the 4-env VecEnv
    callback = SpanMetricsCallback(ema=EMA, image_freq=N_STEPS // 16, eval_freq=N_STEPS // 32)
    model.learn(N_STEPS, callback=callback)
    env.close()
    run = next(folder.iterdir())  # MaskablePPO_1
    _RUN["acc"] = EventAccumulator(str(run), size_guidance={"images": 0, "scalars": 0}).Reload()  # in memory now
    shutil.rmtree(folder, ignore_errors=True)
    return _RUN["acc"]


def check_documented_keys() -> None:
    """Raise if the run's span/ and eval/greedy_ keys and :data:`DOCUMENTED` disagree."""
    acc = _accumulator()
    tags = acc.Tags()["scalars"] + acc.Tags()["images"]
    ours = [t for t in tags if t.startswith("span/") or t.startswith("eval/greedy_")]
    undocumented = [t for t in ours if not any(re.fullmatch(p, t) for p in DOCUMENTED)]
    unseen = [p for p in DOCUMENTED if not any(re.fullmatch(p, t) for t in ours)]
    if undocumented or unseen:
        raise RuntimeError(
            f"docs/tensorboard.md is out of date with SpanMetricsCallback: undocumented keys "
            f"{undocumented}, documented patterns the run did not log {unseen}"
        )


def success_curves() -> None:
    """The success-rate scalars of the run, against environment steps, as TensorBoard draws them."""
    check_documented_keys()
    acc = _accumulator()
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10, 3.4))
    for tag, style in (
        ("span/success_rate_gap_1", "-"),
        ("span/success_rate_gap_2", "-"),
        ("span/success_rate_easy", "--"),
        ("rollout/success_rate", ":"),
    ):
        events = acc.Scalars(tag)
        ax.plot([e.step for e in events], [e.value for e in events], style, marker=".", label=tag)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("value")
    ax.set_ylim(-0.02, 1.02)
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title("success EMAs (span/) and SB3's rollout/success_rate", fontsize=10)
    events = acc.Scalars("eval/greedy_success_easy")
    ax2.step([e.step for e in events], [e.value for e in events], where="post", marker="o", label="eval/greedy_success_easy")
    ax2.set_ylim(-0.05, 1.05)
    ax2.set_xlabel("environment steps")
    ax2.set_title("greedy masked evaluation", fontsize=10)
    ax2.legend(fontsize=8, loc="upper left")
    fig.tight_layout()


def last_structure() -> None:
    """The ``span/last_structure`` images of the run, decoded from the event file (two per row)."""
    acc = _accumulator()
    images = acc.Images("span/last_structure")
    nrows = (len(images) + 1) // 2
    fig, axes = plt.subplots(nrows, 2, figsize=(10, 2.9 * nrows), squeeze=False)
    for ax in axes.flat:
        ax.axis("off")
    for ax, event in zip(axes.flat, images, strict=False):
        ax.imshow(plt.imread(io.BytesIO(event.encoded_image_string), format="png"))
        ax.set_title(f"span/last_structure at TensorBoard step {event.step}", fontsize=9)
    fig.tight_layout()


def counters() -> None:
    """The termination counters and the means of the run."""
    acc = _accumulator()
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10, 3.0))
    for tag in ("span/collapses", "span/dead_ends", "span/truncations", "span/invalid_actions"):
        events = acc.Scalars(tag)
        ax.plot([e.step for e in events], [e.value for e in events], marker=".", label=tag)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("episodes (running total)")
    ax.legend(fontsize=8)
    for tag in ("span/blocks_used", "span/episode_length", "rollout/ep_len_mean"):
        events = acc.Scalars(tag)
        ax2.plot([e.step for e in events], [e.value for e in events], marker=".", label=tag)
    ax2.set_xlabel("environment steps")
    ax2.legend(fontsize=8)
    fig.tight_layout()
