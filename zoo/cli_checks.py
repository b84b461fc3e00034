"""Checks of command lines before work starts: ``sb3-span-train`` (rl-zoo's flags), ``sb3-span-enjoy`` and the rest.

rl-zoo finds most mistakes late and as tracebacks from deep inside (an unknown ``--env-kwargs`` key fails
when the first env is built, an unknown ``-params`` key in the model's constructor, a missing ``-i`` file in
``zipfile``), and it silently ignores ``-n`` values below 1. Each check here names the bad value and what is
allowed, raised as :class:`UsageError` (the command prints it on one line and exits 2).
"""

from __future__ import annotations

import argparse
import difflib
import importlib.util
import inspect
import json
import math
import zipfile
import zlib
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import rl_zoo3
import rl_zoo3.hyperparams_opt as opt
import rl_zoo3.utils
import yaml
from stable_baselines3.common.save_util import json_to_data

if TYPE_CHECKING:
    from stable_baselines3.common.base_class import BaseAlgorithm

#: hyperparameter keys rl-zoo's ExperimentManager consumes itself (the rest go to the algorithm's constructor)
ZOO_KEYS = frozenset(
    {
        "n_timesteps",
        "policy",
        "n_envs",
        "normalize",
        "normalize_kwargs",
        "env_wrapper",
        "vec_env_wrapper",
        "callback",
        "frame_stack",
        "monitor_kwargs",
        "env_kwargs",
        "noise_type",
        "noise_std",
    }
)


class UsageError(ValueError):
    """A mistyped command line or file: reported as one line, exit status 2."""


def _parser() -> argparse.ArgumentParser:
    # only the flags checked here; rl-zoo parses the whole line again (parse_known_args leaves the rest alone)
    p = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    p.add_argument("--algo")
    p.add_argument("--env")
    p.add_argument("-conf", "--conf-file")
    p.add_argument("-i", "--trained-agent", default="")
    p.add_argument("-n", "--n-timesteps")
    p.add_argument("--env-kwargs", nargs="+")
    p.add_argument("--eval-env-kwargs", nargs="+")
    p.add_argument("-params", "--hyperparams", nargs="+")
    p.add_argument("--num-threads")
    p.add_argument("-optimize", "--optimize-hyperparameters", action="store_true")
    p.add_argument("--trial-id")
    return p


def parse_store_dict(flag: str, items: list[str] | None) -> dict[str, Any]:
    """Values of a ``key:value ...`` flag, evaluated as rl-zoo's ``StoreDict`` does (same namespace)."""
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, text = item.partition(":")
        if not sep or not key:
            raise UsageError(f"{flag} {item!r}: expected KEY:VALUE (for example gap_range:'(1,5)')")
        try:
            out[key] = eval(text, dict(vars(rl_zoo3.utils)))
        except Exception as exc:  # any Python error in the user's text
            raise UsageError(f"{flag} {item!r}: the value {text!r} is not a Python expression ({exc})") from None
    return out


def check_num_threads(value: str | None) -> None:
    """``--num-threads``: -1 (torch's default, rl-zoo's convention) or a thread count >= 1, when given (rl-zoo
    silently ignores 0 and other negative numbers)."""
    if value is None:
        return
    try:
        number = int(value)
    except ValueError:
        raise UsageError(f"--num-threads {value!r} is not allowed; allowed: -1 (torch's default) or an integer >= 1") from None
    if number == 0 or number < -1:
        raise UsageError(f"--num-threads {number} is not allowed; allowed: -1 (torch's default) or an integer >= 1")


def check_steps(flag: str, value: str | int | None) -> None:
    """A number of training steps (``-n``): an integer >= 1, when given."""
    if value is None:
        return
    try:
        steps = int(value)
    except ValueError:
        raise UsageError(f"{flag} {value!r} must be an integer >= 1") from None
    if steps < 1:
        raise UsageError(f"{flag} {steps} must be an integer >= 1 (number of training steps)")


def check_env_id(env_id: str) -> None:
    if env_id not in gym.registry:
        close = difflib.get_close_matches(env_id, list(gym.registry), n=3)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        raise UsageError(f"--env {env_id!r} is not a registered environment id{hint}")


def hyperparams_entry(conf: str, env_id: str) -> dict[str, Any]:
    """The entry of ``env_id`` (or ``default``) in a YAML hyperparameter file."""
    path = Path(conf)
    if not path.is_file():
        raise UsageError(f"-conf {conf!r}: no such file")
    try:
        table = yaml.safe_load(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError as exc:
        raise UsageError(f"-conf {conf!r} is not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except yaml.YAMLError as exc:
        raise UsageError(f"-conf {conf!r} is not valid YAML: {str(exc).splitlines()[0]}") from None
    if not isinstance(table, dict):
        raise UsageError(f"-conf {conf!r} must map env ids to hyperparameters, got {type(table).__name__}")
    entry = table.get(env_id, table.get("default"))
    if entry is None:
        raise UsageError(f"-conf {conf!r} has no entry for {env_id!r} (nor 'default'); it has: {', '.join(map(str, table))}")
    if not isinstance(entry, dict):
        raise UsageError(f"-conf {conf!r}: the entry for {env_id!r} must be a mapping, got {entry!r}")
    return entry


def check_conf_module(conf: str) -> None:
    """rl-zoo reads a ``-conf`` that is no ``.yml`` file as a Python module name (``hyperparams.python.x``)."""
    if Path(conf).exists():
        what = "a folder" if Path(conf).is_dir() else "a file without the .yml/.yaml extension"
        raise UsageError(f"-conf {conf!r} is {what}; give a YAML hyperparameter file (.yml) or a Python module name")
    try:
        found = importlib.util.find_spec(conf) is not None
    except (ImportError, ValueError):
        found = False
    if not found:
        raise UsageError(
            f"-conf {conf!r}: no such file, and no importable Python module of that name; give a YAML "
            "hyperparameter file (.yml) or a module name such as hyperparams.python.ppo_config"
        )


def check_hyperparam_keys(algo_class: type[BaseAlgorithm], keys, where: str) -> None:
    """Every key is an argument of the algorithm's constructor or one rl-zoo consumes."""
    allowed = set(inspect.signature(algo_class.__init__).parameters) - {"self", "env", "kwargs", "args"}
    unknown = sorted(set(keys) - allowed - ZOO_KEYS)
    if unknown:
        raise UsageError(
            f"{where}: unknown hyperparameter(s) {unknown} for {algo_class.__name__}; allowed: {sorted(allowed | ZOO_KEYS)}"
        )


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_real(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _prefixed(v: Any, prefix: str) -> Any:
    """The number in rl-zoo's / SB3's ``<prefix><x>`` strings (``lin_<x>``: a linear schedule from x to 0;
    ``auto_<x>``: learned from x, or our per-state target-entropy scale x); other values as they are."""
    if isinstance(v, str) and v.startswith(prefix):
        try:
            return float(v[len(prefix) :])
        except ValueError:
            return v
    return v


def _schedule_value(v: Any) -> Any:
    return _prefixed(v, "lin_")


def _auto_value(v: Any) -> Any:
    return 1.0 if v == "auto" else _prefixed(v, "auto_")


#: value rules of the hyperparameters (key -> (test, what is allowed)), checked before a run folder exists
VALUE_RULES: dict[str, tuple[Any, str]] = {
    "n_timesteps": (lambda v: _is_real(v) and v >= 1, "a number >= 1"),
    "n_envs": (lambda v: _is_int(v) and v >= 1, "an integer >= 1"),
    "buffer_size": (lambda v: _is_int(v) and v >= 1, "an integer >= 1"),
    "batch_size": (lambda v: _is_int(v) and v >= 1, "an integer >= 1"),
    "n_steps": (lambda v: _is_int(v) and v >= 1, "an integer >= 1"),
    "n_epochs": (lambda v: _is_int(v) and v >= 1, "an integer >= 1"),
    "learning_starts": (lambda v: _is_int(v) and v >= 0, "an integer >= 0"),
    "gradient_steps": (lambda v: _is_int(v) and (v >= 1 or v == -1), "an integer >= 1, or -1 (as many as env steps)"),
    "target_update_interval": (lambda v: _is_int(v) and v >= 1, "an integer >= 1"),
    "learning_rate": (
        lambda v: _is_real(_schedule_value(v)) and _schedule_value(v) > 0,
        "a number > 0 or 'lin_<x>' with x > 0",
    ),
    "clip_range": (lambda v: _is_real(_schedule_value(v)) and _schedule_value(v) > 0, "a number > 0 or 'lin_<x>' with x > 0"),
    "gamma": (lambda v: _is_real(v) and 0 < v <= 1, "a number in (0, 1]"),
    "gae_lambda": (lambda v: _is_real(v) and 0 < v <= 1, "a number in (0, 1]"),
    "tau": (lambda v: _is_real(v) and 0 < v <= 1, "a number in (0, 1]"),
    "max_grad_norm": (lambda v: _is_real(v) and v > 0, "a number > 0"),
    "vf_coef": (lambda v: _is_real(v) and v >= 0, "a number >= 0"),
    "ent_coef": (lambda v: _is_real(_auto_value(v)) and _auto_value(v) >= 0, "a number >= 0, 'auto' or 'auto_<x>' with x > 0"),
    "target_entropy": (
        lambda v: v == "auto" or (_is_real(_auto_value(v)) and (not isinstance(v, str) or _auto_value(v) > 0)),
        "a number, 'auto' or 'auto_<x>' with x > 0",
    ),
    "train_freq": (
        lambda v: (
            (_is_int(v) and v >= 1)
            or (isinstance(v, (list, tuple)) and len(v) == 2 and _is_int(v[0]) and v[0] >= 1 and v[1] in ("step", "episode"))
        ),
        "an integer >= 1 or [n, 'step' | 'episode'] with n >= 1",
    ),
}


def check_hyperparam_values(algo_class: type[BaseAlgorithm], hyperparams: dict[str, Any], where: str) -> None:
    """Every value-checked hyperparameter (:data:`VALUE_RULES`) in its domain, and the policy a name the algorithm
    knows (or a policy class)."""
    for key, value in hyperparams.items():
        rule = VALUE_RULES.get(key)
        if rule is not None and not rule[0](value):
            raise UsageError(f"{where}: {key}={value!r} is not allowed; allowed: {rule[1]}")
    policy = hyperparams.get("policy")
    aliases = sorted(getattr(algo_class, "policy_aliases", {}))
    if policy is not None and not (isinstance(policy, type) or policy in aliases):
        raise UsageError(
            f"{where}: policy={policy!r} is not a policy of {algo_class.__name__}; allowed: "
            f"{', '.join(aliases)} (or a policy class)"
        )


def check_model_file(path: str | Path, what: str = "-i") -> None:
    """A readable SB3 model zip (``what`` names the flag or role in the message)."""
    p = Path(path)
    if not p.is_file():
        raise UsageError(f"{what} {str(path)!r}: no such file (a model .zip saved by a run, e.g. rl_model_20000_steps.zip)")
    if p.suffix != ".zip" or not zipfile.is_zipfile(p):
        raise UsageError(f"{what} {str(path)!r} is not a model .zip file (empty, truncated or another format)")
    try:
        with zipfile.ZipFile(p) as z:
            names = z.namelist()
            bad = z.testzip()  # CRC of every member: a truncated or corrupted file fails here
    except (zipfile.BadZipFile, OSError, EOFError, zlib.error) as exc:
        raise UsageError(f"{what} {str(path)!r} is damaged: {exc}") from None
    if bad is not None:
        raise UsageError(f"{what} {str(path)!r} is damaged: member {bad!r} fails its checksum")
    if "data" not in names:
        raise UsageError(f"{what} {str(path)!r} is a zip file but not a saved SB3 model (no 'data' entry)")


def check_model_algorithm(path: str | Path, algo_class: type[BaseAlgorithm], what: str = "model") -> None:
    """A model zip saved by ``algo_class`` (its policy is one of the algorithm's policies), read from the zip's
    ``data`` alone: loading another algorithm's model would first build that algorithm (a 1M-transition replay
    buffer for SACD) and then fail deep inside it."""
    with zipfile.ZipFile(path) as z:
        raw = z.read("data").decode()
    saved = json_to_data(raw).get("policy_class")
    aliases = list(algo_class.policy_aliases.values())
    if not isinstance(saved, type) or not aliases:
        return  # nothing to compare (a policy that does not unpickle here fails, clearly, when it loads)
    base = next(c for c in aliases[0].__mro__ if all(issubclass(a, c) for a in aliases))  # the nearest common base
    if not issubclass(saved, base):
        module = json.loads(raw).get("policy_class", {}).get("__module__", "?")
        raise UsageError(
            f"{what} {str(path)!r} was saved with policy {saved.__name__} ({module}), not a "
            f"{algo_class.__name__} policy ({base.__name__}): give the --algo it was trained with"
        )


def make_env(env_id: str, kwargs: dict[str, Any], flag: str, **extra: Any):
    """``gymnasium.make(env_id, **extra, **kwargs)``; the env's own checks of ``kwargs`` (named by ``flag``)
    become a UsageError."""
    try:
        return gym.make(env_id, **extra, **kwargs)
    except (ValueError, TypeError, gym.error.Error) as exc:
        raise UsageError(f"{flag} for {env_id}: {exc}") from None


def check_env_kwargs(env_id: str, kwargs: dict[str, Any], flag: str) -> None:
    """Build the env once with ``kwargs``: the env's own checks name the bad value."""
    make_env(env_id, kwargs, flag).close()


def check_train_argv(argv: list[str]) -> None:
    """Check an ``sb3-span-train`` line (with our defaults filled in); :raises UsageError: the first problem."""
    args, _ = _parser().parse_known_args(argv)
    if args.algo not in rl_zoo3.ALGOS:
        raise UsageError(f"--algo {args.algo!r} is unknown; allowed: {', '.join(sorted(rl_zoo3.ALGOS))}")
    if (args.optimize_hyperparameters or args.trial_id is not None) and args.algo not in opt.HYPERPARAMS_SAMPLER:
        flag = "-optimize" if args.optimize_hyperparameters else "--trial-id"
        raise UsageError(
            f"{flag}: --algo {args.algo!r} has no Optuna search space; tunable: {', '.join(sorted(opt.HYPERPARAMS_SAMPLER))} "
            "(an algorithm's sampler goes into SAMPLERS of sb3_span/zoo/algos.py)"
        )
    check_env_id(args.env)
    check_steps("-n", args.n_timesteps)
    check_num_threads(args.num_threads)
    if args.trained_agent:
        check_model_file(args.trained_agent, "-i")
    algo_class = rl_zoo3.ALGOS[args.algo]
    if args.trained_agent:
        check_model_algorithm(args.trained_agent, algo_class, "-i")
    entry: dict[str, Any] = {}
    if args.conf_file and args.conf_file.endswith((".yml", ".yaml")):
        entry = hyperparams_entry(args.conf_file, args.env)
        check_hyperparam_keys(algo_class, entry, f"-conf {args.conf_file} ({args.env})")
    elif args.conf_file:
        check_conf_module(args.conf_file)
    params = parse_store_dict("-params", args.hyperparams)
    check_hyperparam_keys(algo_class, params, "-params")
    # the values as the run will use them: -params replace the file's
    check_hyperparam_values(
        algo_class, {k: v for k, v in entry.items() if k not in params}, f"-conf {args.conf_file} ({args.env})"
    )
    check_hyperparam_values(algo_class, params, "-params")
    cli_kwargs = parse_store_dict("--env-kwargs", args.env_kwargs)
    file_kwargs = params.get("env_kwargs", entry.get("env_kwargs")) or {}
    if not isinstance(file_kwargs, dict):
        raise UsageError(f"env_kwargs in the hyperparameters must be a mapping, got {file_kwargs!r}")
    # rl-zoo: command-line env kwargs replace the file's
    check_env_kwargs(args.env, cli_kwargs or file_kwargs, "--env-kwargs" if cli_kwargs else "env_kwargs")
    if args.eval_env_kwargs:
        check_env_kwargs(args.env, parse_store_dict("--eval-env-kwargs", args.eval_env_kwargs), "--eval-env-kwargs")
