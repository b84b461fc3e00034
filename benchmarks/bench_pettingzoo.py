"""PettingZoo's own speed figure for the decentralised env: ``pettingzoo.test.performance_benchmark``.

It plays random legal moves of the AEC version (``span_parallel_v0.env()``, through ``parallel_to_aec``) for
about five seconds and prints turns per second (one turn: one agent's action) and cycles per second (one turn
of every agent), first under experiment 1's rules (the env's defaults), then under experiment 2's.
Usage: python benchmarks/bench_pettingzoo.py
"""

from __future__ import annotations

from pettingzoo.test import performance_benchmark

from sb3_span.envs import span_parallel_v0
from sb3_span.envs.registration import EXPERIMENT_2


def main() -> None:
    for name, kwargs in (("experiment 1 rules (defaults)", {}), ("experiment 2 rules (SpanHourglass-v0's)", EXPERIMENT_2)):
        print(f"== span_parallel_v0, {name} ==", flush=True)
        performance_benchmark(span_parallel_v0.env(**kwargs))


if __name__ == "__main__":
    main()
