"""SACD throughput on the masked toy corridor (CPU): env steps/s and gradient steps/s.

Prints four figures:

- warm-up collection: env steps/s with uniform random valid actions (env + Monitor + DummyVecEnv + buffer);
- policy collection: env steps/s with masked policy sampling, no training;
- gradient steps/s of ``SACD.train`` on a filled buffer (the cost of one update, all networks);
- ``learn`` with ``train_freq=1, gradient_steps=1``: env steps/s of the whole loop.

Usage: ``python benchmarks/bench_sacd.py [--extractor mlp|cnn|graph] [--batch-size 256] [--threads 1]``.
Not a test; numbers depend on the machine.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import torch as th
from stable_baselines3.common.logger import Logger

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))  # the toy envs live with the tests
from toy_envs import MaskedCorridorEnv

from sb3_span import SACD
from sb3_span.common.extractors import TriangleGraphExtractor, TriangleGridCNN

EXTRACTORS: dict[str, dict[str, Any]] = {
    "mlp": {},
    "cnn": dict(features_extractor_class=TriangleGridCNN, features_extractor_kwargs=dict(n_channels=32, padding=1)),
    "graph": dict(features_extractor_class=TriangleGraphExtractor, features_extractor_kwargs=dict(hidden_dim=32)),
}


def make_model(args: argparse.Namespace, **kwargs: Any) -> SACD:
    policy_kwargs = dict(net_arch=args.net_arch, **EXTRACTORS[args.extractor])
    env = MaskedCorridorEnv(n_x=args.grid[0], n_y=args.grid[1], step_reward=-0.25)
    model = SACD(
        "MultiInputPolicy", env, batch_size=args.batch_size, policy_kwargs=policy_kwargs, seed=0, device="cpu", **kwargs
    )
    model.set_logger(Logger(folder=None, output_formats=[]))
    return model


def rate(count: int, seconds: float) -> str:
    return f"{count / seconds:10.1f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--extractor", choices=sorted(EXTRACTORS), default="mlp")
    parser.add_argument("--batch-size", type=int, default=256)
    parser.add_argument("--net-arch", type=int, nargs="*", default=[256, 256])
    parser.add_argument("--grid", type=int, nargs=2, default=[4, 3], metavar=("X", "Y"))
    parser.add_argument("--env-steps", type=int, default=3000)
    parser.add_argument("--gradient-steps", type=int, default=300)
    parser.add_argument("--threads", type=int, default=th.get_num_threads())
    args = parser.parse_args()
    th.set_num_threads(args.threads)
    print(
        f"SACD on MaskedCorridorEnv {args.grid[0]}x{args.grid[1]}, extractor={args.extractor}, "
        f"net_arch={args.net_arch}, batch={args.batch_size}, torch threads={args.threads}, torch {th.__version__}"
    )

    model = make_model(args, learning_starts=10**9)
    start = time.perf_counter()
    model.learn(args.env_steps)
    print(f"warm-up collection     env steps/s  {rate(args.env_steps, time.perf_counter() - start)}")

    model = make_model(args, learning_starts=0, gradient_steps=0)
    start = time.perf_counter()
    model.learn(args.env_steps)
    print(f"policy collection      env steps/s  {rate(args.env_steps, time.perf_counter() - start)}")

    model.train(gradient_steps=5, batch_size=args.batch_size)  # warm up the allocator
    start = time.perf_counter()
    model.train(gradient_steps=args.gradient_steps, batch_size=args.batch_size)
    print(f"SACD.train             grad steps/s {rate(args.gradient_steps, time.perf_counter() - start)}")

    model = make_model(args, learning_starts=args.batch_size)
    n_steps = args.gradient_steps + args.batch_size
    start = time.perf_counter()
    model.learn(n_steps)
    print(f"learn (1 grad/step)    env steps/s  {rate(n_steps, time.perf_counter() - start)}")


if __name__ == "__main__":
    main()
