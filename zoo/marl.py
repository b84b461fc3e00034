"""``sb3-span-train --marl independent|shared|distil`` and ``sb3-span-enjoy`` on the PettingZoo env: the
command line. The runs themselves are :mod:`sb3_span.marl.training`'s:

* ``independent`` (the paper's setup): one SACD per arm with its own replay buffer
  (:func:`~sb3_span.marl.training.train_independent`);
* ``shared``: one policy for both arms through :class:`~sb3_span.marl.PettingZooVecEnv` (any of our
  algorithms, e.g. ``--algo ppo_mask``; :func:`~sb3_span.marl.training.train_shared`), with the YAML's
  callbacks built by rl-zoo;
* ``distil``: one policy for both arms distilled by DAgger from a centralised model (``--teacher``;
  :func:`~sb3_span.marl.training.train_distil`), hyperparameters from ``zoo/hyperparams/distil.yml``.

Runs are saved like rl-zoo's: ``<log-folder>/<algo>/span_parallel_v0_<id>/`` with the models and a
``marl.json`` manifest; TensorBoard logs go to ``<tensorboard-log>/span_parallel_v0/``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch as th
import yaml
from rl_zoo3.utils import get_callback_list, get_latest_run_id
from torch import nn

from sb3_span.common import extractors
from sb3_span.common.evaluation import parallel_episode
from sb3_span.common.masking import masked_action
from sb3_span.envs import span_parallel_v0
from sb3_span.envs.constants import MASK_KEY, PARALLEL_ENV
from sb3_span.envs.render import save_episode
from sb3_span.marl import IndependentLearners
from sb3_span.marl.independent import MANIFEST
from sb3_span.marl.training import train_distil, train_independent, train_shared
from sb3_span.zoo.algos import DEFAULT_THREADS, HYPERPARAMS_DIR, algorithm_classes, default_conf_file
from sb3_span.zoo.cli_checks import UsageError, check_hyperparam_keys, check_model_file, check_steps, parse_store_dict

ENV_NAME = PARALLEL_ENV
MODES = ("independent", "shared", "distil")
DISTIL_CONF = HYPERPARAMS_DIR / "distil.yml"
#: Hyperparameters of ``--marl distil`` (the rest of its YAML entry: n_timesteps, env_kwargs).
DISTIL_KEYS = (
    "steps_per_iteration",
    "gradient_steps",
    "batch_size",
    "learning_rate",
    "beta_decay",
    "teacher_sampling",
    "random_placement",
    "init_from_teacher",
)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="sb3-span-train", description=f"sb3-span-train --marl: decentralised training on {ENV_NAME}"
    )
    p.add_argument("--algo", default="sacd")
    p.add_argument("--env", default=ENV_NAME, choices=[ENV_NAME])
    p.add_argument("--env-kwargs", type=str, nargs="+", default=[])
    p.add_argument("-n", "--n-timesteps", type=int)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("-f", "--log-folder", default="logs")
    p.add_argument("-tb", "--tensorboard-log", default="tensorboard/")
    p.add_argument("-conf", "--conf-file", help="hyperparameter YAML (default: ours for the algo)")
    p.add_argument("-params", "--hyperparams", type=str, nargs="+", default=[])
    p.add_argument("--device", default="auto")
    p.add_argument(
        "--num-threads",
        type=int,
        default=int(DEFAULT_THREADS),
        help="torch threads (default 1, as sb3-span-train without --marl; -1: torch's default)",
    )
    p.add_argument("--teacher", help="with --marl distil: the centralised model (.zip) of the same task to distil")
    p.add_argument("--verbose", type=int, default=1)
    return p


def load_hyperparams(algo: str, conf_file: str | None, overrides: dict[str, Any]) -> dict[str, Any]:
    """The ``span_parallel_v0`` entry of the YAML, with policy_kwargs strings evaluated like rl-zoo does."""
    path = Path(conf_file) if conf_file else default_conf_file(algo)
    data = yaml.safe_load(path.read_text())
    if ENV_NAME not in data:
        raise ValueError(f"{path} has no {ENV_NAME!r} entry; entries: {sorted(data)}")
    hp = {**data[ENV_NAME], **overrides}
    namespace = {
        "nn": nn,
        "th": th,
        **extractors.EXTRACTORS,
    }
    for key in ("policy_kwargs", "env_kwargs"):
        if isinstance(hp.get(key), str):
            hp[key] = eval(hp[key], namespace)
    hp.pop("monitor_kwargs", None)  # the runners record their episodes themselves
    unsupported = {"normalize", "frame_stack", "env_wrapper", "vec_env_wrapper"} & set(hp)
    if unsupported:
        raise ValueError(f"{sorted(unsupported)} are not supported with --marl")
    return hp


#: The metrics callback of Gymnasium runs: always on in --marl runs (the runners' team metrics), so dropped.
METRICS_CALLBACK = "sb3_span.common.callbacks.SpanMetricsCallback"


def _yaml_callbacks(entry: Any) -> list[Any]:
    """The YAML ``callback`` entries other than our metrics callback (rl-zoo's forms: a name, a one-key
    mapping of name to kwargs, or a list of them)."""
    entries = [] if entry is None else entry if isinstance(entry, list) else [entry]
    name = lambda e: next(iter(e)) if isinstance(e, dict) else e  # noqa: E731
    return [e for e in entries if name(e) != METRICS_CALLBACK]


def _pop_callbacks(mode: str, hp: dict[str, Any]) -> list[Any]:
    """Take the YAML callbacks out of ``hp``; only ``shared`` runs an SB3 ``learn()`` that can call them."""
    callbacks = _yaml_callbacks(hp.pop("callback", None))
    if callbacks and mode != "shared":
        raise UsageError(
            f"callback {callbacks!r} in the hyperparameters: --marl {mode} runs its own loop, "
            "not SB3's learn(), so it cannot call SB3 callbacks; remove it (or use --marl shared)"
        )
    return callbacks


def _run_folder(log_folder: str, algo: str) -> Path:
    base = Path(log_folder) / algo
    return base / f"{ENV_NAME}_{get_latest_run_id(str(base), ENV_NAME) + 1}"


def train_marl(mode: str, argv: list[str]) -> int:
    if mode not in MODES:
        print(f"sb3-span-train: error: --marl {mode!r} is not allowed; allowed: {', '.join(MODES)}", file=sys.stderr)
        return 2
    args = _parser().parse_args(argv)

    classes = algorithm_classes()
    if args.algo not in classes or (mode in ("independent", "distil") and args.algo != "sacd"):
        allowed = "sacd" if mode in ("independent", "distil") else ", ".join(classes)
        print(f"sb3-span-train: error: --algo {args.algo!r} with --marl {mode}; allowed: {allowed}", file=sys.stderr)
        return 2
    try:
        check_steps("-n", args.n_timesteps)
        args.hyperparams = parse_store_dict("-params", args.hyperparams)
        args.env_kwargs = parse_store_dict("--env-kwargs", args.env_kwargs)
        hp = load_hyperparams(args.algo, args.conf_file or (str(DISTIL_CONF) if mode == "distil" else None), args.hyperparams)
        args.yaml_callbacks = _pop_callbacks(mode, hp)
        if mode == "distil":
            _check_distil_args(args, hp)
        else:
            if args.teacher is not None:
                raise UsageError(f"--teacher is for --marl distil only, not --marl {mode}")
            check_hyperparam_keys(classes[args.algo], hp, "-params / -conf")
        env_kwargs = {**hp.pop("env_kwargs", {}), **args.env_kwargs}
        n_timesteps = int(args.n_timesteps if args.n_timesteps is not None else hp.pop("n_timesteps"))
        hp.pop("n_timesteps", None)
        make_env = lambda: span_parallel_v0.parallel_env(**env_kwargs)  # noqa: E731
        make_env()  # validates env_kwargs before anything is written
    except ValueError as exc:
        print(f"sb3-span-train: error: {exc}", file=sys.stderr)
        return 2

    if args.num_threads > 0:  # rl-zoo's rule for --num-threads
        torch.set_num_threads(args.num_threads)
    save = _run_folder(args.log_folder, args.algo)
    manifest = {
        "env": ENV_NAME,
        "env_kwargs": env_kwargs,
        "algo": args.algo,
        "seed": args.seed,
        "hyperparams": str(hp),
        "num_threads": torch.get_num_threads(),
    }
    try:
        _train(mode, args, classes[args.algo], hp, make_env, n_timesteps, save, manifest)
    except ValueError as exc:  # e.g. a teacher of another task: found when the models meet
        print(f"sb3-span-train: error: {exc}", file=sys.stderr)
        return 2
    print(f"saved the {mode} run to {save}")
    return 0


def _tensorboard(args: argparse.Namespace) -> str | None:
    return str(Path(args.tensorboard_log) / ENV_NAME) if args.tensorboard_log else None


def _train(mode: str, args: argparse.Namespace, algo_class, hp, make_env, n_timesteps: int, save: Path, manifest) -> None:
    """Hand the parsed run to its trainer in :mod:`sb3_span.marl.training` (rl-zoo builds the YAML callbacks)."""
    common = dict(seed=args.seed, device=args.device, tensorboard_log=_tensorboard(args), verbose=args.verbose)
    if mode == "independent":
        train_independent(algo_class, hp, make_env, n_timesteps, save, manifest, **common)
    elif mode == "shared":
        callbacks = get_callback_list({"callback": args.yaml_callbacks})
        train_shared(algo_class, hp, make_env, n_timesteps, save, manifest, callbacks=callbacks, **common)
    else:
        train_distil(algo_class, hp, make_env, n_timesteps, save, manifest, teacher=args.teacher, **common)


def _check_distil_args(args: argparse.Namespace, hp: dict[str, Any]) -> None:
    if args.teacher is None:
        raise UsageError(
            "--marl distil needs --teacher MODEL.zip: a centralised model of the same task "
            "(e.g. zoo/trained_agents/sacd/Span-v0_4/Span-v0.zip)"
        )
    check_model_file(args.teacher, "--teacher")
    unknown = sorted(set(hp) - set(DISTIL_KEYS) - {"n_timesteps", "env_kwargs"})
    if unknown:
        raise UsageError(
            f"-params / -conf: unknown hyperparameter(s) {unknown} for --marl distil; allowed: "
            f"{sorted({*DISTIL_KEYS, 'n_timesteps', 'env_kwargs'})}"
        )


def load_marl_policy(folder: Path, env):
    """The policy of a saved decentralised run: ``predict(observations, deterministic) -> {agent: action}``,
    each arm's action from its own observation (two models for ``independent``, one shared otherwise)."""
    info = json.loads((folder / MANIFEST).read_text())
    algo_class = algorithm_classes()[info["algo"]]
    if info["mode"] == "independent":
        return IndependentLearners.load(folder, env, algo_class)
    model = algo_class.load(folder / f"{ENV_NAME}.zip")

    class _Shared:  # shared and distil runs: one model that every arm queries with its own observation
        def predict(self, observations, deterministic=True):
            return {a: masked_action(model, o, deterministic=deterministic) for a, o in observations.items()}

    return _Shared()


def enjoy_marl(
    folder: Path,
    gaps: list[int] | None,
    episodes_per_gap: int,
    seed: int,
    out: Path | None,
    render: bool,
    deterministic: bool = True,
) -> list[dict[str, Any]]:
    """Episodes of a saved decentralised run (greedy unless ``deterministic=False``); prints success per gap.

    With ``out``: each episode's final structure as JSON and, with ``render``, a PNG of it and a GIF of every step."""
    info = json.loads((folder / MANIFEST).read_text())
    env = span_parallel_v0.parallel_env(**info["env_kwargs"], render_mode="rgb_array" if render and out else None)
    policy = load_marl_policy(folder, env)
    th.manual_seed(seed)  # the draws of sampled actions
    lo, hi = env.task.gap_range
    rows = []
    for gap in gaps or range(lo, hi + 1):
        for k in range(episodes_per_gap):
            frames: list = []
            last = parallel_episode(
                env,
                lambda o: policy.predict(o, deterministic=deterministic),
                gap,
                seed=seed + k,
                frames=frames if env.render_mode else None,
            )
            rows.append(
                {
                    "gap": gap,
                    "episode": k,
                    "success": bool(last["is_success"]),
                    "termination": last["termination"],
                    "blocks": last["n_blocks"],
                }
            )
            print(json.dumps(rows[-1]))
            if out is not None:
                save_episode(
                    out / f"gap{gap:02d}_ep{k}", env.export_structure(), frames, f"{ENV_NAME} gap {gap}: {last['termination']}"
                )
    _print_summary(rows)
    return rows


def _print_summary(rows: list[dict[str, Any]]) -> None:
    """Success per gap and episode ends per 1,000 episodes of :func:`enjoy_marl`'s episodes."""
    by_gap: dict[int, list[bool]] = {}
    for r in rows:
        by_gap.setdefault(r["gap"], []).append(r["success"])
    print("success per gap: " + ", ".join(f"{g}: {sum(v)}/{len(v)}" for g, v in sorted(by_gap.items())))
    ends: dict[str, int] = {}
    for r in rows:
        ends[str(r["termination"])] = ends.get(str(r["termination"]), 0) + 1
    print("episode ends per 1,000 episodes: " + ", ".join(f"{k} {1000 * v / len(rows):.1f}" for k, v in sorted(ends.items())))


def forced_first_action(folder: Path, gaps: list[int]) -> dict[int, list[bool]]:
    """The paper's Figure-14 robustness test for a decentralised run: for every legal first placement of arm 0
    that is not the policy's own first move, force it (arm 1 keeps its hands free), let the policy play on
    greedily and record the success; :return: gap -> successes."""
    info = json.loads((folder / MANIFEST).read_text())
    env = span_parallel_v0.parallel_env(**info["env_kwargs"])
    policy = load_marl_policy(folder, env)
    out: dict[int, list[bool]] = {}
    for gap in gaps:
        obs, _ = env.reset(seed=0, options={"gap": gap})
        own = policy.predict(obs)
        out[gap] = []
        for action in np.flatnonzero(obs["arm_0"][MASK_KEY][:-1]):
            forced = {"arm_0": int(action), "arm_1": env.keep_holding}
            if forced == own:
                continue
            out[gap].append(bool(parallel_episode(env, policy.predict, gap, seed=0, first_actions=forced)["is_success"]))
    return out
