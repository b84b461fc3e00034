"""Wall time of a tiny experiment grid (exp1 sacd, two seeds) through ``--ray`` with one and with two CPUs.

Starts a real Ray head on 127.0.0.1 each time (its own token and temp folder), runs
``sb3-span-experiment exp1 --setups sacd --seeds 0 1 -n STEPS --train-only --ray ADDRESS`` into a fresh log
folder and prints both wall times and their ratio (the speed-up of the second worker). Run it on an otherwise
idle machine: the two tasks compete with anything else for the cores.

    python benchmarks/bench_cluster.py [--steps 3000]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def grid_wall(cpus: int, steps: int) -> float:
    from sb3_span.zoo.experiments.cluster import local_head

    with local_head(cpus) as (address, env), tempfile.TemporaryDirectory() as logs:
        t0 = time.perf_counter()
        subprocess.run(
            [
                sys.executable,
                "-m",
                "sb3_span.zoo.experiments",
                "exp1",
                "--setups",
                "sacd",
                "--seeds",
                "0",
                "1",
                "-n",
                str(steps),
                "--save-freq",
                str(steps),
                "-f",
                logs,
                "--train-only",
                "--ray",
                address,
            ],
            cwd=ROOT,
            env=env,
            check=True,
            capture_output=True,
            timeout=3600,
        )
        return time.perf_counter() - t0


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=3000, help="training steps per seed (default 3000)")
    args = p.parse_args()
    one = grid_wall(1, args.steps)
    two = grid_wall(2, args.steps)
    print(f"tiny grid (exp1 sacd, seeds 0 1, {args.steps} steps each) through --ray on {os.cpu_count()} cores:")
    print(f"  1 Ray CPU (tasks one after the other): {one:.1f} s")
    print(f"  2 Ray CPUs (tasks side by side):        {two:.1f} s")
    print(f"  speed-up: {one / two:.2f}x")


if __name__ == "__main__":
    main()
