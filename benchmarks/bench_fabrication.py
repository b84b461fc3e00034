"""Benchmark of the fabrication cell: seconds per placed block, planner time OMPL vs ours.

Run: ``python benchmarks/bench_fabrication.py [--quick]``. Prints figures; asserts nothing.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from sb3_span.envs.fabrication import path_planner
from sb3_span.envs.fabrication.cell import connect
from sb3_span.envs.fabrication.collision import CollisionChecker
from sb3_span.envs.fabrication.fabricator import Fabricator
from sb3_span.envs.fabrication.robot import joint_limits, load_gofa, write_urdf
from sb3_span.envs.fabrication.settings import FabricationSettings

DATA = Path(__file__).resolve().parents[1] / "envs" / "fabrication" / "data"


def wall_queries(backends: list[str], seeds: int) -> None:
    """One GoFa swinging its arm from one side of a wall to the other (the straight path collides)."""
    c = connect()
    tmp = tempfile.TemporaryDirectory()
    robot = load_gofa(c, write_urdf(tmp.name), (0, 0, 0), 0.0)
    col = c.createCollisionShape(c.GEOM_BOX, halfExtents=(0.25, 0.02, 0.35))
    wall = c.createMultiBody(0, col, basePosition=(0.65, 0, 0.35))
    start, goal = np.array([-1.0, 0.5, 0.3, 0, 0.6, 0]), np.array([1.0, 0.5, 0.3, 0, 0.6, 0])
    print(f"wall query ({seeds} seeds): backend, median / mean planning s, mean validity checks, mean waypoints")
    for backend in backends:
        times, checks, points = [], [], []
        for seed in range(seeds):
            chk = CollisionChecker(c, robot, [wall])
            t = time.perf_counter()
            res = path_planner.plan_path(start, goal, chk.is_valid, *joint_limits(), backend=backend, seed=seed)
            times.append(time.perf_counter() - t)
            checks.append(chk.n_checks)
            points.append(res.n_waypoints)
        print(
            f"  {backend:5s} {statistics.median(times):.3f} / {statistics.mean(times):.3f} s, "
            f"{statistics.mean(checks):.0f} checks, {statistics.mean(points):.0f} waypoints"
        )
    c.disconnect()
    tmp.cleanup()


def full_runs(backends: list[str], quick: bool) -> None:
    """Whole structures with the hold protocol (default settings unless --quick)."""
    settings = dict(settle_s=0.3, hold_s=0.2, final_s=1.0, joint_speed=4.0) if quick else {}
    print("full runs: structure, backend, s per placed block, planning s, simulated s, final stood")
    for name in ("example_arch.json", "example_column.json", "arch_gap5.json"):
        for backend in backends:
            rep = Fabricator(DATA / name, settings=FabricationSettings(planner=backend, **settings), lp_check=None).run()
            print(
                f"  {name:20s} {backend:5s} {rep['seconds_per_block']:.2f} s/block, "
                f"planning {rep['planner']['planning_s']:.2f} s in {rep['planner']['plans']} plans, "
                f"simulated {rep['simulated_s']:.1f} s, stood={rep['final_stood']}"
            )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="short settle times and fast joints")
    parser.add_argument("--seeds", type=int, default=10)
    args = parser.parse_args()
    backends = ["ompl", "rrt"] if path_planner.ompl_available() else ["rrt"]
    wall_queries(backends, args.seeds)
    full_runs(backends, args.quick)


if __name__ == "__main__":
    main()
