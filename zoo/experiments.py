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
  headline recipe, 300,000 steps); the report sets its designs against the loaded planner's minima.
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
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from sb3_span.envs.cli_errors import check_output_dir, error_boundary
from sb3_span.envs.constants import CATEGORIES_EXP1, CATEGORIES_EXP2, PARALLEL_ENV
from sb3_span.envs.progress import progress
from sb3_span.zoo.algos import HYPERPARAMS_DIR
from sb3_span.zoo.material import (
    draw_designs_vs_planner,
    fabricate_designs,
    fabrication_table,
    material_table,
    planner_designs,
)
from sb3_span.zoo.run_folders import (
    CHECKPOINT,
    CHECKPOINT_GLOB,
    MARL_MANIFEST,
    chain_episodes,
    checkpoint_name,
    load_marl_episodes,
    run_chains,
    saved_steps,
)

if TYPE_CHECKING:
    from sb3_span.envs.span_env import SpanningEnv

#: The shipped agents (rl-zoo trained-agents layout; see sb3_span.zoo.trained_agents).
TRAINED_AGENTS = Path(__file__).resolve().parent / "trained_agents"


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

    @property
    def gaps(self) -> range:
        lo = min(r[0] for r in self.categories.values())
        hi = max(r[1] for r in self.categories.values())
        return range(lo, hi + 1)


# exp2's small CNN for the on-policy baselines (exp2_sacd.yml's up to commit 6b33baf): the default 32-64-channel
# CNNs are too slow here
SMALL_CNN = (
    "policy_kwargs:dict(net_arch=[128, 128], features_extractor_class=TriangleGridCNN, features_extractor_kwargs="
    "dict(n_channels=16, n_conv_layers=2, padding=1, stride=2, features_dim=128))"
)
#: the paper's two experiment-1 categories (its runs train on gaps 1-5, so without our "wide" gaps 6-7)
EXP1_CATEGORIES = {name: CATEGORIES_EXP1[name] for name in ("easy", "hard")}
#: the wide experiment's categories: the gaps its agents train on, the held-out gaps of experiment 2's range and the
#: gaps beyond experiment 2's grid (issue #27's targets are on the last two)
WIDE_CATEGORIES = {"trained": (1, 12), "held_out": (13, 19), "beyond": (20, 30)}
EXPERIMENTS = {
    "exp1": Experiment(
        "Span-v0",
        {"gap_range": (1, 5), "categories": EXP1_CATEGORIES},
        EXP1_CATEGORIES,
        setups={
            "sacd": {"algo": "sacd", "conf": "exp1_sacd.yml"},
            "a2c_mask": {"algo": "a2c_mask"},
            "ppo_mask": {"algo": "ppo_mask"},
            "decentralised": {"algo": "sacd", "marl": "independent"},
            # the sacd runs' 100k-step checkpoints (trained with sacd, not by themselves): the distilled teachers
            "sacd_100k": {"algo": "sacd", "conf": "exp1_sacd.yml", "checkpoint_of": ("sacd", 100_000)},
            # issue #20: one policy for both arms, DAgger from the shipped 100k-step centralised SACD of the seed
            "distilled": {"algo": "sacd", "marl": "distil", "teacher": "exp1/sacd_100k/seed{seed}"},
        },
        default_steps=20_000,
        robust_gaps=(1, 2, 3, 4, 5),
        reference={
            "paper: centralised SAC (~136k steps)": {"easy": "0.96", "hard": "0.57"},
            "paper: decentralised SAC": {"easy": "1.0", "hard": "0"},
            "ours: decentralised, independent SACD (15k steps, below), mean over 3 seeds": {"easy": "0.83", "hard": "0.00"},
            "target (issue #14), centralised, minimum over 3 seeds": {"easy": ">= 0.96", "hard": ">= 0.57"},
            "target (issue #20), decentralised, minimum over 3 seeds": {"easy": ">= 0.95", "hard": ">= 0.5"},
        },
    ),
    "exp2": Experiment(
        "SpanHourglass-v0",
        {},
        CATEGORIES_EXP2,
        setups={
            "sacd": {"algo": "sacd", "conf": "exp2_sacd.yml"},
            "sacd_demos": {"algo": "sacd", "conf": "exp2_sacd_demos.yml"},
            # issue #26: nothing from the planner; restarts from its own partial designs and self-imitation
            "sacd_explore": {"algo": "sacd", "conf": "exp2_sacd_explore.yml"},
            # issue #26's generalisation check: demonstrations of gaps 1-10 only, evaluated on 11-19 too
            "sacd_demos_1_10": {"algo": "sacd", "conf": "exp2_sacd_demos_1_10.yml"},
            "sacd_material": {"algo": "sacd", "conf": "exp2_sacd_material.yml"},
            "sacd_material_heavy": {"algo": "sacd", "conf": "exp2_sacd_material_heavy.yml"},
            # issue #26's ablation of each aid at 100,000 steps: the recipe's own 100k checkpoints (both aids),
            # restarts only, self-imitation only (``sacd``: neither)
            "sacd_explore_100k": {"algo": "sacd", "conf": "exp2_sacd_explore.yml", "checkpoint_of": ("sacd_explore", 100_000)},
            "sacd_explore_no_sil": {"algo": "sacd", "conf": "exp2_sacd_explore_no_sil.yml"},
            "sacd_explore_no_restarts": {"algo": "sacd", "conf": "exp2_sacd_explore_no_restarts.yml"},
            # issue #15's sample-efficiency check: sacd_demos on the recipe before the speed-up (commit 6b33baf),
            # 40,000 steps, against the sacd_demos runs' 40,000-step checkpoints
            "sacd_demos_previous": {
                "algo": "sacd",
                "conf": "exp2_sacd_demos.yml",
                "params": ["train_freq:4", "reuse_critic_q:False", SMALL_CNN],
            },
            "sacd_demos_40k": {"algo": "sacd", "conf": "exp2_sacd_demos.yml", "checkpoint_of": ("sacd_demos", 40_000)},
            # the current network with the previous update rate (an update every 4 steps)
            "sacd_demos_tf4": {"algo": "sacd", "conf": "exp2_sacd_demos.yml", "params": ["train_freq:4"]},
            # an update every 8 steps with twice the step size (and twice the target-network rate): the
            # per-env-step learning of an update every 4 steps at half the updates, if step size is what limits
            "sacd_demos_lr2x": {"algo": "sacd", "conf": "exp2_sacd_demos.yml", "params": ["learning_rate:0.001"]},
            "sacd_demos_lr2x_tau2x": {
                "algo": "sacd",
                "conf": "exp2_sacd_demos.yml",
                "params": ["learning_rate:0.001", "tau:0.02"],
            },
            # an update every 8 steps on twice the batch: as many sampled transitions per env step as every 4
            "sacd_demos_b128": {"algo": "sacd", "conf": "exp2_sacd_demos.yml", "params": ["batch_size:128"]},
            "a2c_mask": {"algo": "a2c_mask", "params": [SMALL_CNN]},
            "ppo_mask": {"algo": "ppo_mask", "params": [SMALL_CNN]},
        },
        default_steps=100_000,
        robust_gaps=tuple(range(1, 20)),
        reference={
            "paper: SAC (~600k steps, training success)": {
                "easy": "0.48-0.7",
                "intermediate": "0.49",
                "hard": "0.2",
                "extreme": "0.02",
            },
            "paper: A2C (~600k steps)": {"easy": "learned after ~400k", "intermediate": "0", "hard": "0", "extreme": "0"},
            "target (issue #14), greedy, minimum over 5 seeds": {
                "easy": ">= 0.95",
                "intermediate": ">= 0.9",
                "hard": ">= 0.6",
                "extreme": ">= 0.3 (median >= 0.6)",
            },
        },
    ),
    # issue #29: experiment 2 whose finished span must also carry a person, a vertical load of 8 triangle weights at
    # each top-surface point between the bases (one load case at a time); it rules out 13 of the planner's 19
    # unloaded minimum designs (tests/test_live_load.py). The loaded planner's minima: docs/planner_results/live_load/F8
    "exp2_load8": Experiment(
        "SpanHourglass-v0",
        {"live_load": {"force": 8}},
        CATEGORIES_EXP2,
        setups={"sacd_explore": {"algo": "sacd", "conf": "exp2_sacd_explore.yml"}},
        default_steps=300_000,
        robust_gaps=tuple(range(1, 20)),
    ),
    # issue #27: one agent for every width. SpanHourglass-Wide-v0 (gaps 1-30), trained on gaps 1-12 only (the
    # recipe's env_kwargs), evaluated on all 30: "trained" are the gaps it trains on, the others it never sees
    "wide": Experiment(
        "SpanHourglass-Wide-v0",
        {},
        WIDE_CATEGORIES,
        setups={"sacd_explore": {"algo": "sacd", "conf": "wide_sacd_explore.yml"}},
        default_steps=300_000,
        robust_gaps=(1, 4, 8, 12),
    ),
}


# ---------------------------------------------------------------------------------------------- runs on disk
def _env_name(exp: Experiment, setup: dict[str, Any]) -> str:
    return PARALLEL_ENV if setup.get("marl") else exp.env_id


def run_folders(seed_dir: Path, algo: str, env_name: str) -> list[Path]:
    """The chained rl-zoo run folders of one (setup, seed), oldest first."""
    base = seed_dir / algo
    found = [
        (int(d.name.rsplit("_", 1)[1]), d)
        for d in base.glob(f"{env_name}_*")
        if d.is_dir() and d.name.rsplit("_", 1)[1].isdigit()
    ]
    return [d for _, d in sorted(found)]


def _final_model(run: Path, env_name: str, marl: bool) -> Path | None:
    if marl:
        return run if (run / MARL_MANIFEST).exists() else None
    path = run / f"{env_name}.zip"
    return path if path.exists() else None


def _marl_steps(run: Path) -> int:
    """Joint steps of a finished decentralised run: its manifest's count, else its last episode's."""
    manifest = json.loads((run / MARL_MANIFEST).read_text())
    if "num_timesteps" in manifest:
        return int(manifest["num_timesteps"])
    episodes = load_marl_episodes(run)
    return int(episodes[-1, 0]) if len(episodes) else 0


def run_status(seed_dir: Path, algo: str, env_name: str, marl: bool) -> tuple[int, Path | None, Path | None]:
    """(steps, final model or None, newest checkpoint or None) of one (setup, seed).

    ``steps`` are those of the final model of the newest run folder when it has one (also a run stopped with
    Ctrl-C, which rl-zoo saves), else those of the newest checkpoint.
    """
    runs = run_folders(seed_dir, algo, env_name)
    if not runs:
        return 0, None, None
    checkpoints = [(int(m.group(1)), p) for r in runs for p in r.glob(CHECKPOINT_GLOB) if (m := CHECKPOINT.search(p.name))]
    newest = max(checkpoints)[1] if checkpoints else None
    final = _final_model(runs[-1], env_name, marl)
    if final is not None:
        return (_marl_steps(runs[-1]) if marl else saved_steps(final)), final, newest
    return (max(checkpoints)[0] if checkpoints else 0), None, newest


def setup_env_kwargs(exp: Experiment, setup_name: str) -> dict[str, Any]:
    """The env kwargs a setup trains with: the experiment's (passed as ``--env-kwargs``, which replace a
    hyperparameter file's, as in rl-zoo) or else its hyperparameter file's ``env_kwargs``."""
    import yaml

    if exp.env_kwargs:
        return dict(exp.env_kwargs)
    conf = exp.setups[setup_name].get("conf")
    if conf is None:
        return {}
    entry = yaml.safe_load((HYPERPARAMS_DIR / conf).read_text()).get(exp.env_id, {})
    return dict(entry.get("env_kwargs") or {})


#: the callback that puts the exact planner's designs into the replay buffer (its gaps: the answers a run has seen)
PLAN_DEMONSTRATIONS = "sb3_span.common.demonstrations.PlanDemonstrationsCallback"


def planner_input(exp: Experiment, setup_name: str) -> str:
    """What of the exact planner a setup's training uses, read from its hyperparameter file: ``"none"``, or the
    gaps whose planner designs went into the replay buffer, marked as an ablation where they include gaps the
    report evaluates (a row trained on the answers it is graded on)."""
    import yaml

    conf = exp.setups[setup_name].get("conf")
    if conf is None:
        return "none"
    entry = yaml.safe_load((HYPERPARAMS_DIR / conf).read_text()).get(exp.env_id, {})
    for item in entry.get("callback") or []:
        if isinstance(item, dict) and PLAN_DEMONSTRATIONS in item:
            gaps = sorted((item[PLAN_DEMONSTRATIONS] or {}).get("gaps") or exp.gaps)
            shown = f"{gaps[0]}-{gaps[-1]}" if gaps == list(range(gaps[0], gaps[-1] + 1)) else ", ".join(map(str, gaps))
            unseen = [g for g in exp.gaps if g not in gaps]
            note = f"; {unseen[0]}-{unseen[-1]} unseen" if unseen else ": the evaluated gaps' answers"
            return f"ablation, planner designs of gaps {shown}{note}"
    return "none"


def _set_aside_stale_run(seed_dir: Path, algo: str, env_name: str, marl: bool) -> None:
    """Rename the newest run folder when it holds neither a model nor a checkpoint (a run killed before its
    first checkpoint): nothing in it can be continued, and left in place its episodes would join the history
    of the run that starts over. The new name (``<env>_<N>.stale``) is one rl-zoo and the report skip."""
    runs = run_folders(seed_dir, algo, env_name)
    if not runs or marl:
        return
    newest = runs[-1]
    if _final_model(newest, env_name, marl) is None and not list(newest.glob(CHECKPOINT_GLOB)):
        target = newest.with_name(newest.name + ".stale")
        k = 1
        while target.exists():
            k += 1
            target = newest.with_name(f"{newest.name}.stale{k}")
        newest.rename(target)
        print(f"== {seed_dir}: {newest.name} has no model and no checkpoint; set aside as {target.name} ==", flush=True)


def train_command(
    exp: Experiment, setup_name: str, seed: int, steps: int, log_folder: Path, save_freq: int, resume_from: Path | None = None
) -> list[str]:
    """The ``sb3-span-train`` arguments of one (setup, seed); ``steps`` are the steps still to train."""
    setup = exp.setups[setup_name]
    argv = ["--algo", setup["algo"], "-n", str(steps), "--seed", str(seed), "-f", str(log_folder / setup_name / f"seed{seed}")]
    if setup.get("marl"):
        argv = ["--marl", setup["marl"], *argv, "--verbose", "0"]
        if "teacher" in setup:
            from sb3_span.zoo.trained_agents import shipped_model  # it imports this module

            argv += ["--teacher", os.path.relpath(shipped_model(setup["teacher"].format(seed=seed)))]
    else:
        argv += [
            "--env",
            exp.env_id,
            "--eval-freq",
            "-1",
            "--save-freq",
            str(save_freq),
            "--num-threads",
            "1",
            "--log-interval",
            "-1",
        ]
    if "conf" in setup:
        argv += ["-conf", str(HYPERPARAMS_DIR / setup["conf"])]
    if exp.env_kwargs:
        argv += ["--env-kwargs", *(f"{k}:{v!r}".replace(" ", "") for k, v in exp.env_kwargs.items())]
    if setup.get("params"):
        argv += ["-params", *setup["params"]]
    if resume_from is not None:
        argv += ["-i", str(resume_from)]
    return argv


def train_all(exp: Experiment, setups: list[str], seeds: list[int], steps: int, log_folder: Path, save_freq: int) -> int:
    from sb3_span.zoo import train

    for name in setups:
        setup = exp.setups[name]
        if "checkpoint_of" in setup:
            print(
                f"== {name}: the {setup['checkpoint_of'][1]}-step checkpoints of {setup['checkpoint_of'][0]}, "
                "trained with it ==",
                flush=True,
            )
            continue
        for seed in seeds:
            seed_dir = log_folder / name / f"seed{seed}"
            _set_aside_stale_run(seed_dir, setup["algo"], _env_name(exp, setup), bool(setup.get("marl")))
            done, final, checkpoint = run_status(seed_dir, setup["algo"], _env_name(exp, setup), bool(setup.get("marl")))
            if final is not None and (done >= steps or setup.get("marl")):
                print(f"== {name} seed {seed}: finished ({done} steps) ==", flush=True)
                continue
            if final is not None and checkpoint is None:
                raise SystemExit(
                    f"{seed_dir}: the saved model has {done} < {steps} steps and no checkpoint to continue "
                    "from; continue it by hand with sb3-span-train -i, or delete the folder"
                )
            if checkpoint is not None:
                # a stopped run (final model saved on Ctrl-C, or none) continues from its newest checkpoint: only
                # a checkpoint has the replay buffer of its step
                done = saved_steps(checkpoint)
            argv = train_command(exp, name, seed, steps - done, log_folder, save_freq, checkpoint)
            print(f"== {name} seed {seed}: sb3-span-train {shlex.join(argv)} ==", flush=True)
            seed_dir.mkdir(parents=True, exist_ok=True)
            with open(seed_dir / "commands.txt", "a") as fh:
                fh.write("sb3-span-train " + shlex.join(argv) + "\n")
            start = time.time()
            rc = train.main(argv)
            if rc:
                return rc
            with open(seed_dir / "train_wall.txt", "a") as fh:
                fh.write(f"{time.time() - start:.1f}\n")
    return 0


def seed_command(exp_name: str, setup: str, seed: int, steps: int, save_freq: int, log_folder: Path) -> list[str]:
    """The ``sb3-span-experiment --train-only`` command of one (setup, seed): resumable, one torch thread."""
    return [
        sys.executable,
        "-m",
        "sb3_span.zoo.experiments",
        exp_name,
        "--setups",
        setup,
        "--seeds",
        str(seed),
        "-n",
        str(steps),
        "--save-freq",
        str(save_freq),
        "-f",
        str(log_folder),
        "--jobs",
        "1",
        "--train-only",
    ]


def _die_with_parent() -> None:
    """In the child, before exec: SIGKILL when the parent dies (Linux prctl PR_SET_PDEATHSIG)."""
    import ctypes
    import signal

    ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)


def run_logged(cmd: list[str], seed_dir: Path, cwd: str | None = None, die_with_parent: bool = False) -> int:
    """Run ``cmd`` with its output appended to ``<seed_dir>/train.log``; ``die_with_parent``: the command is
    killed when this process dies (Linux), so a killed cluster worker leaves no orphan training behind."""
    import subprocess

    seed_dir.mkdir(parents=True, exist_ok=True)
    preexec = _die_with_parent if die_with_parent and sys.platform.startswith("linux") else None
    with open(seed_dir / "train.log", "a") as log:
        return subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, cwd=cwd, preexec_fn=preexec).returncode


def train_parallel(
    exp_name: str, setups: list[str], seeds: list[int], steps: int, log_folder: Path, save_freq: int, jobs: int
) -> int:
    """Train every (setup, seed) as its own ``sb3-span-experiment --train-only`` process, ``jobs`` at a time.

    Each process is resumable as a sequential run is (it continues from its newest checkpoint) and writes its
    output to ``<log-folder>/<setup>/seed<k>/train.log``. :return: 0, or the first non-zero exit status.
    """
    from concurrent.futures import ThreadPoolExecutor

    def one(pair: tuple[str, int]) -> int:
        name, seed = pair
        seed_dir = log_folder / name / f"seed{seed}"
        print(f"== {name} seed {seed}: started, output in {seed_dir / 'train.log'} ==", flush=True)
        rc = run_logged(seed_command(exp_name, name, seed, steps, save_freq, log_folder), seed_dir)
        print(f"== {name} seed {seed}: {'done' if rc == 0 else f'exit status {rc}'} ==", flush=True)
        return rc

    pairs = [(name, seed) for name in setups for seed in seeds]
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        codes = list(pool.map(one, pairs))
    return next((rc for rc in codes if rc), 0)


# ---------------------------------------------------------------------------------------------- report
def joined_episodes(seed_dir: Path, algo: str, env_name: str, marl: bool, upto: int | None = None) -> tuple[np.ndarray, float]:
    """Episodes (steps, gap, success) of the chained runs of one (setup, seed) and their training wall time (s).

    A continued run starts at its checkpoint's step count: episodes the earlier folder logged after that
    checkpoint were trained over again and are dropped. ``upto`` (the step of the checkpoint being
    evaluated) drops the episodes after it too. The wall time is the harness's record of its
    ``sb3-span-train`` calls when there is one and ``upto`` is not given, else the Monitor's clock: all of
    every earlier folder, the last one up to its last episode kept.
    """
    runs = run_folders(seed_dir, algo, env_name)
    if marl:
        return load_marl_episodes(runs[-1]), _recorded_wall(seed_dir)
    chains = run_chains(runs)
    if len(chains) != 1:
        starts = [chain[0][0].name for chain in chains]
        raise ValueError(
            f"{seed_dir} holds {len(chains)} separate training histories (starting at {starts}); "
            "one (setup, seed) folder holds one run and its continuations (sb3-span-train -i)"
        )
    episodes, walls = chain_episodes(chains[0], upto)
    recorded = _recorded_wall(seed_dir, len(runs))
    return episodes[:, :3], (recorded if np.isfinite(recorded) and upto is None else float(sum(walls)))


def _recorded_wall(seed_dir: Path, n_runs: int | None = None) -> float:
    """Seconds the harness's ``sb3-span-train`` calls took (``train_wall.txt``); NaN without a record, or when
    the record does not cover all ``n_runs`` run folders (a run started by hand or killed)."""
    path = seed_dir / "train_wall.txt"
    values = [float(v) for v in path.read_text().split()] if path.exists() else []
    if not values or (n_runs is not None and len(values) != n_runs):
        return float("nan")
    return float(sum(values))


@dataclass
class History:
    """What the report needs of one trained (setup, seed): its newest model, training episodes and cost."""

    setup: str
    seed: int
    model: Path  #: the final model (decentralised: the run folder), else the newest checkpoint
    steps: int
    finished: bool
    episodes: np.ndarray  #: rows (steps, gap, success) of the training episodes, continued runs joined
    wall_s: float
    commands: list[str] = field(default_factory=list)


def logged_history(exp: Experiment, setup_name: str, seed: int, log_folder: Path) -> History | None:
    """The :class:`History` of one (setup, seed) in an experiment log folder; None before its first model."""
    setup = exp.setups[setup_name]
    if "checkpoint_of" in setup:
        return _checkpoint_history(exp, setup_name, seed, log_folder)
    marl, env_name = bool(setup.get("marl")), _env_name(exp, setup)
    seed_dir = log_folder / setup_name / f"seed{seed}"
    steps, final, checkpoint = run_status(seed_dir, setup["algo"], env_name, marl)
    model = final or checkpoint
    if model is None:
        return None
    episodes, wall = joined_episodes(seed_dir, setup["algo"], env_name, marl, None if final else steps)
    commands = seed_dir / "commands.txt"
    return History(
        setup_name,
        seed,
        model,
        steps,
        final is not None,
        episodes,
        wall,
        commands.read_text().splitlines() if commands.exists() else [],
    )


def _checkpoint_history(exp: Experiment, setup_name: str, seed: int, log_folder: Path) -> History | None:
    """The :class:`History` of a checkpoint setup: the source setup's run up to its ``rl_model_<N>_steps.zip``."""
    source, steps = exp.setups[setup_name]["checkpoint_of"]
    algo = exp.setups[source]["algo"]
    seed_dir = log_folder / source / f"seed{seed}"
    found = [p for r in run_folders(seed_dir, algo, exp.env_id) for p in r.glob(checkpoint_name(steps))]
    if not found:
        return None
    episodes, wall = joined_episodes(seed_dir, algo, exp.env_id, False, steps)
    commands = seed_dir / "commands.txt"
    note = f"# {setup_name}: the checkpoint {found[-1].name} of {source} seed {seed}"
    return History(
        setup_name,
        seed,
        found[-1],
        steps,
        True,
        episodes,
        wall,
        (commands.read_text().splitlines() if commands.exists() else []) + [note],
    )


def category_means(exp: Experiment, per_gap: dict[int, float]) -> dict[str, float]:
    """:return: category -> the mean of ``per_gap`` over the category's gaps."""
    return {c: float(np.mean([per_gap[g] for g in range(lo, hi + 1)])) for c, (lo, hi) in exp.categories.items()}


def evaluate(exp: Experiment, model, episodes_per_gap: int, first_actions: bool, desc: str = "evaluation") -> dict[str, Any]:
    """Greedy success per gap and category; with ``first_actions`` the Figure-14 test on ``exp.robust_gaps``
    (a progress bar named ``desc`` in a terminal)."""
    import gymnasium as gym

    from sb3_span.common.evaluation import greedy_episode
    from sb3_span.common.masking import masked_action

    env = gym.make(exp.env_id, **exp.env_kwargs)
    per_gap, designs = {}, {}
    for gap in progress(exp.gaps, f"{desc}: greedy gaps", unit="gap"):
        results = [greedy_episode(model, env, gap, seed=k) for k in range(episodes_per_gap)]
        per_gap[gap] = float(np.mean([r["is_success"] for r in results]))
        margin = results[0].get("margin")  # lambda* of the freestanding design (successful episodes)
        designs[gap] = {
            "actions": results[0]["actions"],
            "success": bool(results[0]["is_success"]),
            "blocks": int(results[0].get("n_blocks", 0)),
            "termination": results[0].get("termination"),
            "margin": None if margin is None or not np.isfinite(margin) else float(margin),
        }
    out: dict[str, Any] = {"per_gap": per_gap, "designs": designs}
    out["per_category"] = category_means(exp, per_gap)
    if first_actions:
        forced: dict[str, list[bool]] = {c: [] for c in exp.categories}
        for gap in progress(exp.robust_gaps, f"{desc}: forced first actions", unit="gap"):
            obs, _ = env.reset(seed=0, options={"gap": gap})
            mask = cast("SpanningEnv", env.unwrapped).action_masks()
            greedy = masked_action(model, obs, mask)
            category = cast("SpanningEnv", env.unwrapped).task.category(gap)
            for a in np.flatnonzero(mask):
                if int(a) != greedy:
                    forced[category].append(bool(greedy_episode(model, env, gap, seed=0, first_action=int(a))["is_success"]))
        out["forced_first_action"] = {c: (float(np.mean(v)) if v else float("nan"), len(v)) for c, v in forced.items()}
    return out


def evaluate_marl(exp: Experiment, run: Path, episodes_per_gap: int, first_actions: bool = False) -> dict[str, Any]:
    """Greedy success per gap and category of a decentralised run (and the episode ends); with ``first_actions``
    the Figure-14 test on ``exp.robust_gaps`` (arm 0's first placement forced)."""
    from sb3_span.zoo.marl import enjoy_marl, forced_first_action

    rows = enjoy_marl(run, list(exp.gaps), episodes_per_gap, 0, None, False)
    per_gap = {g: float(np.mean([r["success"] for r in rows if r["gap"] == g])) for g in exp.gaps}
    out: dict[str, Any] = {
        "per_gap": per_gap,
        "designs": {},
        "per_category": category_means(exp, per_gap),
        "terminations": {g: [r["termination"] for r in rows if r["gap"] == g] for g in exp.gaps},
    }
    if first_actions:
        forced = forced_first_action(run, list(exp.robust_gaps))
        by_category = {c: [s for g, v in forced.items() if exp_category(exp, g) == c for s in v] for c in exp.categories}
        out["forced_first_action"] = {c: (float(np.mean(v)) if v else float("nan"), len(v)) for c, v in by_category.items()}
    return out


def seed_curves(exp: Experiment, histories: list[History]) -> dict[str, list[tuple[np.ndarray, np.ndarray]]]:
    """The training success EMA per category of each history, ``category -> [(x, y)]``."""
    from sb3_span.zoo.plot import success_ema

    curves: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {c: [] for c in exp.categories}
    for history in histories:
        for c, rng in exp.categories.items():
            x, y = success_ema(history.episodes, rng)
            if len(x):
                curves[c].append((x, y))
    return curves


def draw_curves(exp: Experiment, histories: list[History], path: Path) -> None:
    """The paper's Figures 6 / 10: training success per category against steps, mean and min-max band over the
    seeds of each setup."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sb3_span.zoo.plot import band, save_success_figure

    fig, axes = plt.subplots(1, len(exp.categories), figsize=(4.2 * len(exp.categories), 3.3), squeeze=False)
    drawn = 0
    for name in dict.fromkeys(h.setup for h in histories):
        curves = seed_curves(exp, [h for h in histories if h.setup == name])
        for ax, (c, rng) in zip(axes[0], exp.categories.items(), strict=True):
            ax.set_title(f"{c}: gaps {rng[0]}-{rng[1]}")
            if not curves[c]:
                continue
            band(ax, curves[c], f"{name} ({len(curves[c])} seed{'s' * (len(curves[c]) > 1)})")
            drawn += 1
    if not drawn:
        plt.close(fig)
        raise ValueError("no training episodes to draw")
    save_success_figure(fig, axes, path)
    plt.close(fig)


def collect_histories(
    exp: Experiment, setups: list[str], seeds: list[int], log_folder: Path, agents: Path | None = None, exp_name: str = ""
) -> list[History]:
    """The histories of every (setup, seed) that has a model: from the log folder, or from shipped agents."""
    from sb3_span.zoo.trained_agents import shipped_history

    histories = []
    for name in setups:
        for seed in seeds:
            history = (
                shipped_history(agents, exp_name, name, seed)
                if agents is not None
                else logged_history(exp, name, seed, log_folder)
            )
            if history is None:
                print(f"{name} seed {seed}: no model in {agents or log_folder}, left out", file=sys.stderr)
                continue
            histories.append(history)
    return histories


def report(
    exp_name: str,
    setups: list[str],
    seeds: list[int],
    log_folder: Path,
    out: Path,
    episodes_per_gap: int,
    first_actions: bool,
    agents: Path | None = None,
    fabricate: tuple[str, ...] = (),
) -> str:
    """Evaluate every (setup, seed) with a model, draw the curves and structures, write results.md/json,
    summary.md and material.md; ``agents``: read the shipped agents of a trained-agents folder instead of
    ``log_folder``; ``fabricate``: setups whose first seed's bridged designs are built in the pybullet cell
    (``fabrication_<setup>/`` and ``fabrication_<setup>.md``)."""
    from sb3_span.zoo.algos import algorithm_classes
    from sb3_span.zoo.decentralised_report import decentralised_extras

    exp = EXPERIMENTS[exp_name]
    histories = collect_histories(exp, setups, seeds, log_folder, agents, exp_name)
    if not histories:  # an empty report would pass for one: refuse it before anything is written
        raise ValueError(
            f"nothing to report: no model of {', '.join(setups)} (seeds "
            f"{' '.join(map(str, seeds))}) in {agents or log_folder}; train them first, or give "
            "--agents with a trained-agents folder"
        )
    out.mkdir(parents=True, exist_ok=True)
    classes = algorithm_classes()
    results: list[dict[str, Any]] = []
    for h in histories:
        setup = exp.setups[h.setup]
        t0 = time.time()
        if setup.get("marl"):
            row = evaluate_marl(exp, h.model, episodes_per_gap, first_actions)
        else:
            row = evaluate(
                exp,
                classes[setup["algo"]].load(h.model, device="cpu"),
                episodes_per_gap,
                first_actions,
                f"{h.setup} seed {h.seed}",
            )
        row.update(
            setup=h.setup,
            seed=h.seed,
            steps=h.steps,
            finished=h.finished,
            wall_s=h.wall_s,
            model=str(h.model),
            eval_s=time.time() - t0,
            commands=h.commands,
        )
        results.append(row)
        print(f"{h.setup} seed {h.seed}: {h.steps} steps, greedy {row['per_category']}", flush=True)
        if h.seed == seeds[0] and row["designs"]:
            _draw_structures(
                exp, row["designs"], out / f"structures_{h.setup}.png", f"{h.setup}, seed {h.seed}, {h.steps} steps"
            )
            if planner_designs(exp.env_id, exp.env_kwargs):
                draw_designs_vs_planner(
                    exp.env_id,
                    exp.env_kwargs,
                    row["designs"],
                    out / f"designs_vs_planner_{h.setup}.png",
                    f"{h.setup}, seed {h.seed}: greedy designs (left) and the exact planner's (right)",
                )
    if results:
        draw_curves(exp, histories, out / "success_rate.png")
    decentralised_extras(exp, results, out)
    (out / "results.json").write_text(json.dumps(results, indent=1, default=str))
    table = results_table(exp, results, episodes_per_gap)
    (out / "results.md").write_text(table)
    (out / "summary.md").write_text(summary_table(exp, results))
    material = material_table(results, exp.env_id, exp.categories, env_kwargs=exp.env_kwargs)
    if material:
        (out / "material.md").write_text(material)
    if fabricate:
        for setup in [s for s in dict.fromkeys(r["setup"] for r in results) if s in fabricate]:
            first = next(r for r in results if r["setup"] == setup)
            if not first["designs"]:
                continue
            rows = fabricate_designs(exp.env_id, exp.env_kwargs, first["designs"], out / f"fabrication_{setup}")
            (out / f"fabrication_{setup}.md").write_text(
                f"Every bridged greedy design of `{setup}` seed {first['seed']} built in the pybullet cell (two GoFa "
                "arms, suction grippers, `sb3-span-fabricate` defaults):\n\n" + fabrication_table(rows)
            )
    return table


def summary_table(exp: Experiment, results: list[dict[str, Any]]) -> str:
    """Markdown: one row per setup (mean and min-max of the greedy success over its seeds), then the references."""
    cats = list(exp.categories)
    head = [
        "setup",
        "planner output in training",
        "seeds",
        "steps",
        "wall (min)",
        *(f"{c} ({lo}-{hi})" for c, (lo, hi) in exp.categories.items()),
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for setup in dict.fromkeys(r["setup"] for r in results):
        rows = [r for r in results if r["setup"] == setup]
        walls = [r["wall_s"] for r in rows if np.isfinite(r["wall_s"])]
        cells = [
            setup,
            planner_input(exp, setup),
            str(len(rows)),
            f"{int(np.mean([r['steps'] for r in rows])):,}",
            f"{np.mean(walls) / 60:.0f}" if walls else "n/a",
        ]
        for c in cats:
            v = [r["per_category"][c] for r in rows]
            cells.append(f"{min(v):.2f} / {np.median(v):.2f} / {max(v):.2f}" if len(v) > 1 else f"{v[0]:.2f}")
        lines.append("| " + " | ".join(cells) + " |")
    for label, values in exp.reference.items():
        lines.append("| " + " | ".join([label, "", "", "", "", *(values.get(c, "") for c in cats)]) + " |")
    lines += [
        "",
        "Ours: greedy success of the final models, min / median / max over the seeds (one value for a single "
        "seed); steps and wall time per run (mean).",
    ]
    return "\n".join(lines) + "\n"


def results_table(exp: Experiment, results: list[dict[str, Any]], episodes_per_gap: int) -> str:
    """Markdown: one row per (setup, seed), greedy success per category; Figure-14 columns when measured."""
    cats = list(exp.categories)
    robust = any("forced_first_action" in r for r in results)
    head = ["setup", "seed", "steps", "wall (min)", *(f"{c} ({lo}-{hi})" for c, (lo, hi) in exp.categories.items())]
    if robust:
        head += [f"forced 1st action: {c}" for c in cats]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in results:
        wall = "n/a" if not np.isfinite(r["wall_s"]) else f"{r['wall_s'] / 60:.0f}"
        steps = f"{r['steps']:,}" + ("" if r["finished"] else " (checkpoint)")
        cells = [r["setup"], str(r["seed"]), steps, wall, *(f"{r['per_category'][c]:.2f}" for c in cats)]
        if robust:
            ff = r.get("forced_first_action", {})
            cells += [f"{ff[c][0]:.2f} ({ff[c][1]})" if c in ff and ff[c][1] else "-" for c in cats]
        lines.append("| " + " | ".join(cells) + " |")
    lines += [
        "",
        f"Greedy success: mean over the gaps of a category of the success over {episodes_per_gap} greedy "
        "masked episodes per gap. Forced first action (Figure 14): success when the first action is forced "
        "to each legal non-greedy choice (number of such episodes in brackets).",
    ]
    per_gap = [
        "",
        "Greedy success per gap, and the blocks of the greedy structure (the first episode) next to the "
        "exact planner's minimum:",
        "",
        "| setup | seed | | " + " | ".join(str(g) for g in exp.gaps) + " |",
        "|---|---|---|" + "---|" * len(exp.gaps),
    ]
    for r in results:
        per_gap.append(
            f"| {r['setup']} | {r['seed']} | success | " + " | ".join(f"{r['per_gap'][g]:.2f}" for g in exp.gaps) + " |"
        )
        if r["designs"]:
            per_gap.append("| | | blocks | " + " | ".join(str(r["designs"][g]["blocks"]) for g in exp.gaps) + " |")
    minimum = planner_minimum(exp.env_id, exp.env_kwargs)
    if minimum:
        per_gap.append("| planner | | min blocks | " + " | ".join(str(minimum.get(g, "-")) for g in exp.gaps) + " |")
    return "\n".join(lines + per_gap) + "\n"


def planner_minimum(env_id: str, env_kwargs: dict[str, Any] | None = None) -> dict[int, int]:
    """Fewest blocks per gap from the committed planner results that hold under ``env_kwargs``, if present."""
    return {g: p["n_blocks"] for g, p in planner_designs(env_id, env_kwargs).items()}


def _draw_structures(exp: Experiment, designs: dict[int, dict[str, Any]], path: Path, title: str) -> None:
    """The greedy structure of every gap (replayed from its actions) in one picture."""
    import gymnasium as gym
    import matplotlib.pyplot as plt

    from sb3_span.common.evaluation import replay_actions

    env = gym.make(exp.env_id, render_mode="rgb_array", **exp.env_kwargs)
    gaps = sorted(designs)
    cols = min(5, len(gaps))
    rows = -(-len(gaps) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.3 * rows), squeeze=False)
    for ax in axes.flat:
        ax.axis("off")
    for ax, gap in zip(axes.flat, gaps, strict=False):  # the grid may have more cells than gaps
        replay_actions(env, gap, designs[gap]["actions"])
        ax.imshow(env.render())
        d = designs[gap]
        ax.set_title(
            f"gap {gap} ({exp_category(exp, gap)}): {'success' if d['success'] else d['termination']}, {d['blocks']} blocks",
            fontsize=7,
        )
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    env.close()


def exp_category(exp: Experiment, gap: int) -> str:
    for c, (lo, hi) in exp.categories.items():
        if lo <= gap <= hi:
            return c
    return "other"


# ---------------------------------------------------------------------------------------------- CLI
def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sb3-span-experiment", description=__doc__.splitlines()[0])
    p.add_argument("experiment", choices=sorted(EXPERIMENTS))
    p.add_argument("--setups", nargs="+", help="setups to run (default: every setup of the experiment)")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("-n", "--n-timesteps", type=int, help="environment steps per run (default: exp1 20000, exp2 100000)")
    p.add_argument("--save-freq", type=int, default=10_000, help="checkpoint every this many steps (default 10000)")
    p.add_argument("-f", "--log-folder", type=Path, help="default logs/<experiment>")
    p.add_argument("--out", type=Path, help="report folder (default out/<experiment>)")
    p.add_argument("--episodes-per-gap", type=int, default=50, help="greedy episodes per gap in the report (default 50)")
    p.add_argument("--no-forced-first-action", action="store_true", help="skip the Figure-14 test")
    p.add_argument("--report-only", action="store_true", help="evaluate what is on disk, train nothing")
    p.add_argument("--train-only", action="store_true", help="train what is not finished, write no report")
    p.add_argument(
        "--agents",
        type=Path,
        metavar="DIR",
        help="with --report-only: evaluate the shipped agents of DIR (its index.json, e.g. zoo/trained_agents) "
        "instead of the log folder",
    )
    p.add_argument(
        "--export-agents",
        type=Path,
        metavar="DIR",
        help="ship the final policy of every finished (setup, seed) into DIR in rl-zoo's trained-agents "
        "layout (e.g. zoo/trained_agents), then stop: trains nothing, writes no report",
    )
    p.add_argument(
        "--fabricate",
        nargs="+",
        default=[],
        metavar="SETUP",
        help="with the report: build every bridged design of these setups' first seed in the pybullet cell",
    )
    p.add_argument(
        "--ray",
        metavar="ADDRESS",
        help="train every (setup, seed) as a Ray task (one CPU each): local, auto or a cluster address; "
        "needs the distributed extra, and a log folder every node sees",
    )
    p.add_argument(
        "--jobs",
        type=int,
        default=os.cpu_count() or 1,
        help="(setup, seed) runs trained at once, each its own process with one torch thread (default: the number of cores)",
    )
    return p


def _check_args(p: argparse.ArgumentParser, args: argparse.Namespace, setups: list[str], steps: int) -> None:
    """Refuse (argparse's error: message, exit 2) flags that contradict each other or values out of range."""
    if sum(map(bool, (args.report_only, args.train_only, args.export_agents))) > 1:
        p.error("--report-only, --train-only and --export-agents exclude each other")
    if args.fabricate and (args.train_only or args.export_agents):
        p.error("--fabricate builds the designs of the report: not with --train-only or --export-agents")
    if set(args.fabricate) - set(setups):
        p.error(f"--fabricate {' '.join(args.fabricate)}: only setups of this report ({', '.join(setups)})")
    if args.ray is not None and (args.report_only or args.export_agents):
        p.error("--ray trains: not with --report-only or --export-agents")
    if args.agents is not None and not args.report_only:
        p.error("--agents DIR reads shipped agents: it needs --report-only")
    if args.agents is not None:
        from sb3_span.zoo.trained_agents import check_trained_agents_folder  # it imports this module

        try:
            check_trained_agents_folder(args.agents)
        except ValueError as exc:
            p.error(f"--agents: {exc}")
    for flag, value in (
        ("-n", steps),
        ("--save-freq", args.save_freq),
        ("--episodes-per-gap", args.episodes_per_gap),
        ("--jobs", args.jobs),
    ):
        if value < 1:
            p.error(f"{flag} {value} is not allowed; allowed: an integer >= 1")
    if any(seed < 0 for seed in args.seeds) or len(set(args.seeds)) != len(args.seeds):
        p.error(f"--seeds {' '.join(map(str, args.seeds))} is not allowed; allowed: distinct integers >= 0")
    try:  # output folders are checked before hours of training or minutes of evaluation
        for flag, folder in (("--out", args.out), ("--export-agents", args.export_agents), ("-f", args.log_folder)):
            if folder is not None:
                check_output_dir(flag, folder)
    except ValueError as exc:
        p.error(str(exc))


@error_boundary("sb3-span-experiment")
def main(argv: list[str] | None = None) -> int:
    p = _parser()
    args = p.parse_args(list(sys.argv[1:] if argv is None else argv))
    exp = EXPERIMENTS[args.experiment]
    setups = args.setups or list(exp.setups)
    unknown = [s for s in setups if s not in exp.setups]
    if unknown:
        p.error(f"unknown setups {unknown} for {args.experiment}; allowed: {', '.join(exp.setups)}")
    steps = args.n_timesteps if args.n_timesteps is not None else exp.default_steps
    _check_args(p, args, setups, steps)
    log_folder = args.log_folder or Path("logs") / args.experiment
    out = args.out or Path("out") / args.experiment
    import torch

    torch.set_num_threads(1)
    if args.export_agents is not None:
        return _export(args.experiment, setups, args.seeds, log_folder, args.export_agents)
    if not args.report_only:
        rc = _train(p, args, exp, setups, steps, log_folder)
        if rc:
            return rc
    if args.train_only:
        return 0
    print(
        report(
            args.experiment,
            setups,
            args.seeds,
            log_folder,
            out,
            args.episodes_per_gap,
            not args.no_forced_first_action,
            args.agents,
            tuple(args.fabricate),
        )
    )
    return 0


def _train(
    p: argparse.ArgumentParser, args: argparse.Namespace, exp: Experiment, setups: list[str], steps: int, log_folder: Path
) -> int:
    """Train every unfinished (setup, seed): on Ray, as ``--jobs`` processes, or one after the other here."""
    if args.ray is not None:
        from sb3_span.zoo.cluster import train_on_ray

        try:
            return train_on_ray(args.experiment, setups, args.seeds, steps, log_folder, args.save_freq, args.ray)
        except (ValueError, ConnectionError) as exc:
            p.error(str(exc))
    if args.jobs > 1 and len(setups) * len(args.seeds) > 1:
        return train_parallel(args.experiment, setups, args.seeds, steps, log_folder, args.save_freq, args.jobs)
    return train_all(exp, setups, args.seeds, steps, log_folder, args.save_freq)


def _export(exp_name: str, setups: list[str], seeds: list[int], log_folder: Path, folder: Path) -> int:
    from sb3_span.zoo.trained_agents import export_agents

    try:
        written = export_agents(exp_name, setups, seeds, log_folder, folder)
    except ValueError as exc:
        print(f"sb3-span-experiment: error: {exc}", file=sys.stderr)
        return 2
    print(f"shipped {len(written)} agents to {folder}: {', '.join(written)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
