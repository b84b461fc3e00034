"""Plug sb3-span into rl-baselines3-zoo: algorithms, Optuna samplers, mask-aware evaluation.

rl-zoo has no plugin mechanism; like its own SBX recipe we extend its global ``ALGOS`` dict (the same
object in ``rl_zoo3``, ``rl_zoo3.train``, ``rl_zoo3.exp_manager`` and ``rl_zoo3.enjoy``) and its sampler
tables in place, and install :class:`~sb3_span.zoo.exp_manager.SpanExperimentManager` by name.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import optuna
import rl_zoo3
import rl_zoo3.callbacks
import rl_zoo3.exp_manager
import rl_zoo3.hyperparams_opt as opt
import rl_zoo3.utils

from sb3_span.algorithms import ALGORITHMS, algorithm_class
from sb3_span.common import extractors
from sb3_span.common.extractors import TriangleGridCNN
from sb3_span.zoo.exp_manager import install

if TYPE_CHECKING:
    from stable_baselines3.common.base_class import BaseAlgorithm

HYPERPARAMS_DIR = Path(__file__).parent / "hyperparams"
#: The algorithms of sb3_span.algorithms.ALGORITHMS (the one table), in its order: rl-zoo's --algo names
OUR_ALGOS = tuple(ALGORITHMS)
#: torch threads of a training run unless ``--num-threads`` says otherwise (sb3-span-train, with or without
#: ``--marl``; see :mod:`sb3_span.zoo.train`)
DEFAULT_THREADS = "1"
_REGISTERED = False


def algorithm_classes() -> dict[str, type[BaseAlgorithm]]:
    return {name: algorithm_class(name) for name in ALGORITHMS}


def _net_arch(trial) -> list[int]:
    return {"small": [64, 64], "medium": [128, 128], "large": [256, 256]}[
        trial.suggest_categorical("net_arch", ["small", "medium", "large"])
    ]


def _extractor(trial) -> dict[str, Any]:
    channels = trial.suggest_categorical("cnn_channels", [16, 32, 64])
    layers = trial.suggest_int("cnn_layers", 1, 4)
    return dict(
        features_extractor_class=TriangleGridCNN,
        features_extractor_kwargs=dict(n_channels=channels, n_conv_layers=layers, padding=1),
    )


def sample_sacd_params(trial, n_actions: int, n_envs: int, additional_args: dict) -> dict[str, Any]:
    """Optuna search space for SACD."""
    gamma = 1 - trial.suggest_float("one_minus_gamma", 0.01, 0.2, log=True)
    scale = trial.suggest_float("target_entropy_scale", 0.05, 0.8)
    return {
        "gamma": gamma,
        "learning_rate": trial.suggest_float("learning_rate", 1e-5, 2e-3, log=True),
        "batch_size": 2 ** trial.suggest_int("batch_size_pow", 5, 9),
        "buffer_size": trial.suggest_categorical("buffer_size", [10_000, 30_000, 100_000]),
        "learning_starts": trial.suggest_categorical("learning_starts", [100, 500, 2000]),
        "tau": trial.suggest_float("tau", 1e-3, 0.05, log=True),
        "train_freq": trial.suggest_categorical("train_freq", [1, 4, 8]),
        "target_entropy": f"auto_{scale:.3f}",
        "policy_kwargs": dict(net_arch=_net_arch(trial), **_extractor(trial)),
    }


def sample_a2c_mask_params(trial, n_actions: int, n_envs: int, additional_args: dict) -> dict[str, Any]:
    """Optuna search space for MaskableA2C."""
    return {
        "gamma": 1 - trial.suggest_float("one_minus_gamma", 0.01, 0.2, log=True),
        "n_steps": trial.suggest_categorical("n_steps", [5, 16, 32, 64, 128]),
        "learning_rate": trial.suggest_float("learning_rate", 1e-5, 2e-3, log=True),
        "ent_coef": trial.suggest_float("ent_coef", 1e-8, 0.05, log=True),
        "gae_lambda": 1 - trial.suggest_float("one_minus_gae_lambda", 1e-4, 0.1, log=True),
        "max_grad_norm": trial.suggest_float("max_grad_norm", 0.3, 2.0),
        "policy_kwargs": dict(net_arch=_net_arch(trial), **_extractor(trial)),
    }


def sample_ppo_mask_params(trial, n_actions: int, n_envs: int, additional_args: dict) -> dict[str, Any]:
    """Optuna search space for MaskablePPO (keeps the triangle CNN, unlike rl-zoo's plain PPO sampler)."""
    n_steps = trial.suggest_categorical("n_steps", [64, 128, 256, 512])
    return {
        "gamma": 1 - trial.suggest_float("one_minus_gamma", 0.01, 0.2, log=True),
        "n_steps": n_steps,
        "batch_size": min(trial.suggest_categorical("batch_size", [32, 64, 128]), n_steps * n_envs),
        "learning_rate": trial.suggest_float("learning_rate", 1e-5, 2e-3, log=True),
        "ent_coef": trial.suggest_float("ent_coef", 1e-8, 0.05, log=True),
        "clip_range": trial.suggest_categorical("clip_range", [0.1, 0.2, 0.3]),
        "n_epochs": trial.suggest_categorical("n_epochs", [1, 5, 10]),
        "policy_kwargs": dict(net_arch=_net_arch(trial), **_extractor(trial)),
    }


#: The Optuna search spaces (``-optimize``, ``--trial-id``) of the algorithms of
#: :data:`~sb3_span.algorithms.ALGORITHMS`; an algorithm without one trains, and is refused by ``-optimize``.
SAMPLERS = {"sacd": sample_sacd_params, "a2c_mask": sample_a2c_mask_params, "ppo_mask": sample_ppo_mask_params}


def _converter(sampler):
    """Hyperparameters from a stored trial's raw parameters (``--trial-id``): replay the sampler on them."""

    def convert(params: dict[str, Any]) -> dict[str, Any]:
        return sampler(optuna.trial.FixedTrial(dict(params)), 0, 1, {})

    return convert


def register() -> None:
    """Make rl-zoo know our algorithms, samplers, extractor names and mask-aware evaluation (idempotent)."""
    global _REGISTERED
    if _REGISTERED:
        return

    rl_zoo3.ALGOS.update(algorithm_classes())  # one dict object shared by train, enjoy and exp_manager
    tunable = [name for name in ALGORITHMS if name in SAMPLERS]
    opt.HYPERPARAMS_SAMPLER.update({name: SAMPLERS[name] for name in tunable})
    opt.HYPERPARAMS_CONVERTER.update({name: _converter(SAMPLERS[name]) for name in tunable})
    # The zoo evaluates YAML strings in exp_manager's namespace and -params values in rl_zoo3.utils': give our
    # extractors names in both.

    for name, cls in extractors.EXTRACTORS.items():
        setattr(rl_zoo3.exp_manager, name, cls)
        setattr(rl_zoo3.utils, name, cls)
    # resumable runs, honest interrupts and masked evaluation: an ExperimentManager subclass installed by name

    install()
    _REGISTERED = True


def default_conf_file(algo: str) -> Path:
    path = HYPERPARAMS_DIR / f"{algo}.yml"
    if not path.exists():
        raise ValueError(f"no hyperparameter file for algo {algo!r} in {HYPERPARAMS_DIR}; ours: {', '.join(ALGORITHMS)}")
    return path
