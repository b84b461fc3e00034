"""``sb3-span-train``: rl-zoo's ``train`` with sb3-span's algorithms, envs and hyperparameter files.

Every rl-zoo flag keeps its meaning. Defaults that differ: ``--algo sacd``, ``--env Span-Easy-v0``,
``--conf-file`` = ``sb3_span/zoo/hyperparams/<algo>.yml``, ``--tensorboard-log tensorboard/`` and
``--num-threads 1`` (rl-zoo leaves torch's default, one thread per core: on this project's 2-core machines a
second thread made every SACD update 1.3-4.7x slower whenever another job ran, see docs/modules/sacd.md; a
second core serves a second seed better).
Mistakes on the command line (unknown env id or hyperparameter, bad ``--env-kwargs``, a missing ``-i`` or
``-conf`` file, ``-n`` below 1) are reported on one line with exit status 2 before anything is written
(:mod:`sb3_span.zoo.cli_checks`); Ctrl-C saves the model and exits 130.
Extra: ``--marl independent|shared|distil`` trains the decentralised setup (two arms, PettingZoo env), also
with one torch thread unless ``--num-threads`` says otherwise.
"""

from __future__ import annotations

import argparse
import sys

import rl_zoo3.train

from sb3_span.algorithms import ALGORITHMS
from sb3_span.envs.cli_errors import error_boundary
from sb3_span.zoo.algos import DEFAULT_THREADS, default_conf_file, register
from sb3_span.zoo.cli_checks import check_train_argv
from sb3_span.zoo.exp_manager import TrainingInterrupted
from sb3_span.zoo.marl import train_marl

DEFAULT_ALGO = "sacd"
DEFAULT_ENV = "Span-Easy-v0"
DEFAULT_TB = "tensorboard/"


def _defaults_parser() -> argparse.ArgumentParser:
    """The rl-zoo flags we give other defaults (and ``--marl``, ours); everything else passes through."""
    p = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    p.add_argument("--marl")
    p.add_argument("--algo", default=DEFAULT_ALGO)
    p.add_argument("--env", default=DEFAULT_ENV)
    p.add_argument("-conf", "--conf-file")
    p.add_argument("--num-threads", default=DEFAULT_THREADS)
    p.add_argument("-tb", "--tensorboard-log", default=DEFAULT_TB)
    return p


def build_argv(argv: list[str]) -> list[str]:
    """rl-zoo's argv with our defaults filled in: SACD on ``Span-Easy-v0``, our hyperparameter file of the
    algorithm, one torch thread, TensorBoard logs in ``tensorboard/``."""
    ours, rest = _defaults_parser().parse_known_args(argv)
    conf = ours.conf_file or (str(default_conf_file(ours.algo)) if ours.algo in ALGORITHMS else None)
    return [
        *rest,
        "--algo",
        ours.algo,
        "--env",
        ours.env,
        "--num-threads",
        ours.num_threads,
        "--tensorboard-log",
        ours.tensorboard_log,
        *(["--conf-file", conf] if conf else []),
    ]


@error_boundary("sb3-span-train")
def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    marl_parser = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    marl_parser.add_argument("--marl")
    flags, argv = marl_parser.parse_known_args(argv)
    marl = flags.marl
    if marl is not None:
        return train_marl(marl, argv)

    register()

    try:
        zoo_argv = build_argv(argv)
        check_train_argv(zoo_argv)
    except ValueError as exc:
        print(f"sb3-span-train: error: {exc}", file=sys.stderr)
        return 2
    saved = sys.argv
    sys.argv = ["sb3-span-train", *zoo_argv]
    try:
        rl_zoo3.train.train()
    except TrainingInterrupted as exc:
        # 130 = 128 + SIGINT, what a shell reports for a command stopped by Ctrl-C
        print(f"sb3-span-train: {exc}; continue it with -i and its newest checkpoint", file=sys.stderr)
        return 130
    finally:
        sys.argv = saved
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
