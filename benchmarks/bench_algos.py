"""SACD on the spanning-structure envs (CPU): update throughput, extractor cost, and time to solve Span-Easy-v0.

Three parts, each printing its figures (``all`` runs them in turn):

``grad``
    SACD gradient steps/s (``SACD.train``, twin critics, batch 256 by default) on ``SpanHourglass-v0``
    observations, for the zoo's SpanHourglass CNN settings and smaller ``TriangleGridCNN`` configs, with 1 and
    2 torch threads. The buffer is filled with real transitions (uniform valid actions) first.
``extractors``
    ``TriangleGridCNN`` vs ``TriangleGraphExtractor``: forward + backward time of the extractor alone on one
    batch of ``SpanHourglass-v0`` observations (default and matched-size configs), and their ratio.
``learn``
    SACD on ``Span-Easy-v0`` from the ``Span-Easy-v0`` entry of ``zoo/hyperparams/sacd.yml``, changed by a
    ``--preset`` (``zoo``: as is; ``zoo_alpha``: initial temperature 0.1; ``fast``: that and an 8-channel CNN) and
    by ``--set`` overrides, until greedy masked episodes reach ``--target`` success (gaps 1 and 2, ``--episodes``
    each, seeds 0..n-1), checked every ``--check-every`` steps up to ``--cap`` steps (``--confirm k``: k more
    checks after the first success, to see whether it lasts). Prints the steps and the wall-clock time it took
    (training only, the checks excluded). The env is deterministic given the gap, so the greedy episodes of one
    gap all give the same result: >= 0.9 means both gaps solved.

Examples::

    python benchmarks/bench_algos.py grad --threads 1 2
    python benchmarks/bench_algos.py extractors
    python benchmarks/bench_algos.py learn --seeds 0 1 2 --cap 12000 --confirm 1
    python benchmarks/bench_algos.py learn --preset fast --seeds 0 1 2 3 4 --confirm 3
    python benchmarks/bench_algos.py learn --set train_freq=8 --set "policy_kwargs=dict(net_arch=[64])"

Not a test: numbers depend on the machine and on what else runs on it (compare ratios within one run).
"""

from __future__ import annotations

import argparse
import ast
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
import yaml
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import Logger

import sb3_span  # noqa: F401  (registers the env ids)
from sb3_span import SACD
from sb3_span.common.evaluation import greedy_success_by_gap
from sb3_span.common.extractors import EXTRACTORS, TriangleGraphExtractor, TriangleGridCNN

HYPERPARAMS = Path(__file__).resolve().parents[1] / "zoo" / "hyperparams" / "sacd.yml"
#: Keys of a zoo entry that are not SACD arguments.
ZOO_ONLY = ("n_timesteps", "policy", "n_envs", "monitor_kwargs", "callback", "env_kwargs", "env_wrapper", "normalize")
NAMESPACE = {"dict": dict, "nn": th.nn, **EXTRACTORS}  # the names hyperparameter strings may use, as in the zoo


def zoo_entry(env_id: str, path: Path = HYPERPARAMS) -> dict[str, Any]:
    """:return: the SACD keyword arguments of ``env_id`` in a zoo YAML file (default ``zoo/hyperparams/sacd.yml``),
    policy_kwargs evaluated."""
    entries = yaml.safe_load(path.read_text())
    if not isinstance(entries, dict) or env_id not in entries:
        raise SystemExit(f"{Path(sys.argv[0]).name}: error: {path} has no {env_id!r} entry")
    entry = dict(entries[env_id])
    kwargs = {k: v for k, v in entry.items() if k not in ZOO_ONLY}
    if isinstance(kwargs.get("policy_kwargs"), str):
        kwargs["policy_kwargs"] = eval(kwargs["policy_kwargs"], NAMESPACE)
    return kwargs


def cnn_kwargs(n_channels: int, n_conv_layers: int, net_arch: list[int], features_dim: int = 128) -> dict[str, Any]:
    extractor = dict(n_channels=n_channels, n_conv_layers=n_conv_layers, padding=1, features_dim=features_dim)
    return dict(net_arch=net_arch, features_extractor_class=TriangleGridCNN, features_extractor_kwargs=extractor)


def quiet(model: SACD) -> SACD:
    model.set_logger(Logger(folder=None, output_formats=[]))
    return model


def timed(fn: Callable[[], Any], min_seconds: float, max_calls: int) -> float:
    """:return: seconds per call of ``fn``, calling it until ``min_seconds`` have passed or ``max_calls`` calls."""
    calls, start = 0, time.perf_counter()
    while calls < max_calls and (calls == 0 or time.perf_counter() - start < min_seconds):
        fn()
        calls += 1
    return (time.perf_counter() - start) / calls


# --------------------------------------------------------------------------------------------- grad steps/s
GRAD_CONFIGS: dict[str, dict[str, Any]] = {
    # name: policy_kwargs (the first is the zoo's SpanHourglass entry, read from the YAML)
    "zoo SpanHourglass (64 ch x 3 conv, fc 128, [128]*3)": {},
    "zoo Span (32 ch x 2 conv, fc 128, [128, 128])": cnn_kwargs(32, 2, [128, 128]),
    "16 ch x 2 conv, fc 128, [128, 128]": cnn_kwargs(16, 2, [128, 128]),
    "16 ch x 1 conv, fc 64, [64]": cnn_kwargs(16, 1, [64], 64),
    "8 ch x 1 conv, fc 64, [64]": cnn_kwargs(8, 1, [64], 64),
    "4 ch x 1 conv, fc 32, [32]": cnn_kwargs(4, 1, [32], 32),
}


def grad_rate(
    env: gym.Env, policy_kwargs: dict[str, Any], batch_size: int, n_threads: int, fill: int, min_seconds: float
) -> tuple[float, int]:
    """:return: SACD gradient steps/s on a buffer of ``fill`` real transitions, and the number of parameters."""
    th.set_num_threads(n_threads)
    model = quiet(
        SACD(
            "MultiInputPolicy",
            env,
            learning_starts=10**9,
            batch_size=batch_size,
            buffer_size=max(fill, 1000),
            policy_kwargs=policy_kwargs,
            seed=0,
            device="cpu",
        )
    )
    model.learn(fill)  # uniform valid actions only: fills the buffer with real observations
    model.train(gradient_steps=1, batch_size=batch_size)  # allocator warm-up
    seconds = timed(lambda: model.train(gradient_steps=1, batch_size=batch_size), min_seconds, 200)
    return 1.0 / seconds, sum(p.numel() for p in model.policy.parameters())


def bench_grad(args: argparse.Namespace) -> None:
    env = gym.make("SpanHourglass-v0")
    zoo = zoo_entry("SpanHourglass-v0")
    print(
        f"\n== SACD gradient steps/s on SpanHourglass-v0 observations {env.observation_space['observation'].shape}, "
        f"{env.action_space.n} actions, batch {args.batch_size}, twin critics (target: >= 150/s) =="
    )
    print(f"{'config':55s} {'params':>9s} " + " ".join(f"{f'{n} thr':>9s}" for n in args.threads) + "  (grad steps/s)")
    best = None
    for name, policy_kwargs in GRAD_CONFIGS.items():
        rates = []
        for n_threads in args.threads:
            rate, n_params = grad_rate(
                env, policy_kwargs or zoo["policy_kwargs"], args.batch_size, n_threads, args.fill, args.min_seconds
            )
            rates.append(rate)
        print(f"{name:55s} {n_params:9d} " + " ".join(f"{r:9.2f}" for r in rates), flush=True)
        if max(rates) >= 150 and best is None:
            best = name
    print(f"largest config with >= 150 grad steps/s at batch {args.batch_size}: {best or 'none of these'}")
    # Context: smaller batches, and the Span-Easy-v0 demo setting (15 x 10 grid, 1848 actions, batch 64)
    smallest = list(GRAD_CONFIGS)[-2:]
    print(f"\nsmaller batches, SpanHourglass-v0, {args.threads[0]} thread(s):")
    for name in smallest:
        rates = [
            grad_rate(env, GRAD_CONFIGS[name], batch, args.threads[0], args.fill, args.min_seconds)[0] for batch in (64, 32)
        ]
        print(f"{name:55s} batch 64: {rates[0]:7.2f}/s   batch 32: {rates[1]:7.2f}/s", flush=True)
    easy = gym.make("Span-Easy-v0")
    print(
        f"\nSpan-Easy-v0 observations {easy.observation_space['observation'].shape}, {easy.action_space.n} actions, "
        f"batch 64, {args.threads[0]} thread(s):"
    )
    for name, policy_kwargs in (
        ("zoo Span-Easy-v0 (32 ch x 2 conv, fc 128, [128, 128])", zoo_entry("Span-Easy-v0")["policy_kwargs"]),
        ("8 ch x 1 conv, fc 64, [64]", GRAD_CONFIGS["8 ch x 1 conv, fc 64, [64]"]),
    ):
        rate, n_params = grad_rate(easy, policy_kwargs, 64, args.threads[0], args.fill, args.min_seconds)
        print(f"{name:55s} {n_params:9d} {rate:9.2f} grad steps/s", flush=True)
    th.set_num_threads(args.threads[0])


# --------------------------------------------------------------------------------------------- extractors
def bench_extractors(args: argparse.Namespace) -> None:
    env = gym.make("SpanHourglass-v0")
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=0)
    grids = []
    while len(grids) < args.batch_size:  # real observations along random valid episodes
        grids.append(obs["observation"])
        obs, _, terminated, truncated, _ = env.step(int(rng.choice(np.flatnonzero(obs["action_mask"]))))
        if terminated or truncated:
            obs, _ = env.reset()
    batch = {
        "observation": th.as_tensor(np.stack(grids), dtype=th.float32),
        "action_mask": th.zeros((args.batch_size, env.action_space.n)),
    }
    space = env.observation_space
    configs = [
        ("CNN zoo SpanHourglass (64 ch x 3, pad 1)", TriangleGridCNN(space, n_channels=64, n_conv_layers=3, padding=1)),
        ("graph default (hidden 32 x 3 layers)", TriangleGraphExtractor(space)),
        ("CNN 32 ch x 2, pad 1", TriangleGridCNN(space, n_channels=32, n_conv_layers=2, padding=1)),
        ("graph hidden 32 x 2 layers", TriangleGraphExtractor(space, hidden_dim=32, n_layers=2)),
        ("CNN 16 ch x 2, pad 1", TriangleGridCNN(space, n_channels=16, n_conv_layers=2, padding=1)),
        ("graph hidden 16 x 2 layers", TriangleGraphExtractor(space, hidden_dim=16, n_layers=2)),
    ]
    th.set_num_threads(args.threads[0])
    print(
        f"\n== extractor forward + backward, batch {args.batch_size} SpanHourglass-v0 observations, "
        f"{args.threads[0]} torch thread(s) =="
    )
    times = {}
    for name, extractor in configs:

        def step(extractor: th.nn.Module = extractor) -> None:
            extractor.zero_grad(set_to_none=True)
            extractor(batch).sum().backward()

        step()
        times[name] = timed(step, args.min_seconds, 50)
        n_params = sum(p.numel() for p in extractor.parameters())
        print(f"{name:45s} {n_params:9d} params  {times[name] * 1e3:9.1f} ms", flush=True)
    names = [name for name, _ in configs]
    for cnn, graph in zip(names[0::2], names[1::2], strict=True):
        print(f"graph / CNN time: {times[graph] / times[cnn]:5.2f}  ({graph} vs {cnn})")


# --------------------------------------------------------------------------------------------- time to solve
#: Named overrides of the zoo's Span-Easy-v0 entry for ``learn --preset``.
PRESETS: dict[str, dict[str, Any]] = {
    "zoo": {},
    # The zoo's entry with a small CNN and a low initial temperature: 'auto' starts alpha at 1.0, and with Adam on
    # log(alpha) at lr 5e-4 it takes thousands of updates to fall to the scale of these rewards (placement -0.2)
    "fast": dict(policy_kwargs=cnn_kwargs(8, 1, [64], 64), ent_coef="auto_0.1"),
    "zoo_alpha": dict(ent_coef="auto_0.1"),
}


class GreedySuccessStop(BaseCallback):
    """Every ``check_every`` steps: greedy masked success on ``gaps``; stops training at ``target``."""

    def __init__(
        self,
        eval_env: gym.Env,
        gaps: tuple[int, ...],
        episodes: int,
        check_every: int,
        target: float,
        confirm: int = 0,
        verbose: int = 0,
    ):
        super().__init__(verbose)
        self.start = time.perf_counter()
        self.confirm = confirm
        self.solved_wall: float | None = None
        self.eval_env, self.gaps, self.episodes = eval_env, gaps, episodes
        self.check_every, self.target = check_every, target
        self.eval_seconds = 0.0
        self.history: list[tuple[int, float, dict[int, float]]] = []
        self.solved_at: int | None = None

    def _on_step(self) -> bool:
        if self.num_timesteps % self.check_every:
            return True
        start = time.perf_counter()
        by_gap = greedy_success_by_gap(self.model, self.eval_env, self.gaps, episodes_per_gap=self.episodes)
        self.eval_seconds += time.perf_counter() - start
        success = float(np.mean(list(by_gap.values())))
        self.history.append((self.num_timesteps, success, by_gap))
        if self.verbose:
            print(f"    {self.num_timesteps:6d} steps {time.perf_counter() - self.start:7.1f} s  success {by_gap}", flush=True)
        if success >= self.target and self.solved_at is None:
            self.solved_at = self.num_timesteps
            self.solved_wall = time.perf_counter() - self.start - self.eval_seconds
        # Stop at the first success, or after ``confirm`` more checks
        return self.solved_at is None or self.num_timesteps < self.solved_at + self.confirm * self.check_every

    def stays_solved(self) -> bool:
        """:return: whether every check from the first success on reached the target."""
        return self.solved_at is not None and all(s >= self.target for n, s, _ in self.history if n >= self.solved_at)


def parse_overrides(pairs: list[str]) -> dict[str, Any]:
    out = {}
    for pair in pairs:
        key, _, value = pair.partition("=")
        try:
            out[key] = ast.literal_eval(value)
        except (ValueError, SyntaxError):
            try:
                out[key] = eval(value, NAMESPACE)
            except (NameError, SyntaxError):
                out[key] = value  # a plain string such as auto_0.1
    return out


def bench_learn(args: argparse.Namespace) -> None:
    th.set_num_threads(args.threads[0])
    kwargs = zoo_entry("Span-Easy-v0")
    kwargs.update(PRESETS[args.preset])
    kwargs.update(parse_overrides(args.set))
    print(
        f"\n== SACD on Span-Easy-v0 to >= {args.target} greedy success (gaps 1, 2; {args.episodes} episodes each), "
        f"checked every {args.check_every} steps, cap {args.cap} steps, {args.threads[0]} torch thread(s) =="
    )
    print(f"preset {args.preset!r} + overrides {parse_overrides(args.set)}:")
    print("  " + ", ".join(f"{k}={v!r}" for k, v in kwargs.items()))
    results = []
    for seed in args.seeds:
        start = time.perf_counter()
        cpu_start = time.process_time()
        model = quiet(SACD("MultiInputPolicy", "Span-Easy-v0", seed=seed, device="cpu", **kwargs))
        stop = GreedySuccessStop(
            gym.make("Span-Easy-v0"),
            (1, 2),
            args.episodes,
            args.check_every,
            args.target,
            confirm=args.confirm,
            verbose=int(args.verbose),
        )
        setup = time.perf_counter() - start
        model.learn(args.cap, callback=stop)
        wall = time.perf_counter() - start
        cpu = time.process_time() - cpu_start
        train_wall = wall - stop.eval_seconds if stop.solved_wall is None else setup + stop.solved_wall
        trace = " ".join(f"{steps / 1000:g}k:{success:.2f}" for steps, success, _ in stop.history)
        status = f"solved at {stop.solved_at} steps" if stop.solved_at else f"NOT solved within {args.cap} steps"
        if args.confirm and stop.solved_at:
            status += f", {'stayed' if stop.stays_solved() else 'did NOT stay'} solved for {args.confirm} more checks"
        print(
            f"  seed {seed}: {status}; wall {train_wall:6.1f} s training to it (checks excluded; "
            f"run: {wall:6.1f} s wall, {cpu:6.1f} s process CPU, {model._n_updates} grad steps)  [{trace}]",
            flush=True,
        )
        results.append((stop.solved_at, train_wall, train_wall + stop.eval_seconds))
    solved = [r for r in results if r[0] is not None]
    if solved:
        print(
            f"  solved {len(solved)}/{len(results)} seeds; median steps {np.median([r[0] for r in solved]):.0f}, "
            f"median wall {np.median([r[1] for r in solved]):.1f} s training ({np.median([r[2] for r in solved]):.1f} s "
            f"with checks), max wall {max(r[2] for r in solved):.1f} s"
        )
    else:
        print(f"  solved 0/{len(results)} seeds")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("part", nargs="?", choices=("grad", "extractors", "learn", "all"), default="all")
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2], help="torch threads (learn/extractors: first)")
    parser.add_argument("--batch-size", type=int, default=256, help="grad/extractors batch size")
    parser.add_argument("--fill", type=int, default=600, help="grad: transitions collected before timing")
    parser.add_argument("--min-seconds", type=float, default=3.0, help="grad/extractors: time each figure this long")
    parser.add_argument("--preset", choices=sorted(PRESETS), default="zoo", help="learn: overrides of the zoo entry")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="learn: override one SACD argument")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--cap", type=int, default=40_000)
    parser.add_argument("--check-every", type=int, default=2000)
    parser.add_argument("--episodes", type=int, default=10, help="learn: greedy episodes per gap in a check")
    parser.add_argument("--target", type=float, default=0.9)
    parser.add_argument("--verbose", action="store_true", help="learn: print every check")
    parser.add_argument("--confirm", type=int, default=0, help="learn: after success, this many more checks (stays solved?)")
    args = parser.parse_args()
    print(f"torch {th.__version__}, {th.get_num_threads()} default threads; timings are wall-clock on a shared machine")
    if args.part in ("grad", "all"):
        bench_grad(args)
    if args.part in ("extractors", "all"):
        bench_extractors(args)
    if args.part in ("learn", "all"):
        bench_learn(args)
        if args.part == "all" and args.preset == "zoo":
            args.preset = "fast"
            bench_learn(args)


if __name__ == "__main__":
    main()
