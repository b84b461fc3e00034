"""Environment speed: steps/s with uniformly random masked actions, one process, through gymnasium.make.

Prints steps per wall-clock second and per CPU second of the process (the latter is what a core gives when
nothing else runs on it; the target for SpanHourglass-v0 is 2,000 random legal steps per core).

Also prints where the time goes (cProfile, top functions by own time) for SpanHourglass-v0.
Usage: python benchmarks/bench_env.py [--steps 5000]
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import time

import gymnasium as gym
import numpy as np

import sb3_span  # noqa: F401


def run(env_id: str, steps: int, seed: int = 0) -> tuple[float, float, dict[str, int]]:
    """:return: steps per wall-clock second, steps per CPU second of this process, episode ends by reason."""
    env = gym.make(env_id)
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    ends: dict[str, int] = {}
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(steps):
        obs, _, terminated, truncated, info = env.step(int(rng.choice(np.flatnonzero(obs["action_mask"]))))
        if terminated or truncated:
            ends[info["termination"]] = ends.get(info["termination"], 0) + 1
            obs, _ = env.reset()
    return steps / (time.perf_counter() - t0), steps / (time.process_time() - c0), ends


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000)
    args = parser.parse_args()
    for env_id in ("Span-v0", "SpanHourglass-v0"):
        rate, cpu_rate, ends = run(env_id, args.steps)
        n_eps = sum(ends.values())
        # per CPU second: what one core gives when nothing else competes for it (the wall rate falls with load)
        print(
            f"{env_id:>18}: {rate:7.0f} steps/s, {cpu_rate:7.0f} steps per CPU second  ({n_eps} episodes, "
            f"{args.steps / max(n_eps, 1):.1f} steps each; {ends})"
        )
    prof = cProfile.Profile()
    prof.enable()
    run("SpanHourglass-v0", args.steps // 2)
    prof.disable()
    buf = io.StringIO()
    pstats.Stats(prof, stream=buf).sort_stats("tottime").print_stats(8)
    print("profile of SpanHourglass-v0 (own time):")
    print("\n".join(line for line in buf.getvalue().splitlines() if line.strip()[:1].isdigit() or "ncalls" in line))


if __name__ == "__main__":
    main()
