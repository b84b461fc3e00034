"""Exact planner speed: time to the first minimum-block design and to the proof, per gap.

Default (about a minute on 2 busy cores): ``Span-v0`` gaps 1-7 and ``SpanHourglass-v0`` gaps 1-14, 60 s per gap.
Usage::

    python benchmarks/bench_planner.py                                   # the default set
    python benchmarks/bench_planner.py --env SpanHourglass-v0 --gaps 13-19 --time-limit 180
    python benchmarks/bench_planner.py --env Span-v0 --gaps 5 --profile  # where the time goes (cProfile)

Columns: minimum blocks, proven, the proven lower bound, nodes expanded, LP solves, wall seconds to the first
minimum-block design and in all (proof and margin tie-break included), CPU seconds, and the rates. On a shared
machine wall time exceeds CPU time by the time spent waiting for a core.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import time

import sb3_span  # noqa: F401
from sb3_span.envs.planner import Planner, make_task
from sb3_span.envs.planner_cli import _gaps

DEFAULT = {"Span-v0": list(range(1, 8)), "SpanHourglass-v0": list(range(1, 15))}


def bench(env_id: str, gaps: list[int], time_limit: float) -> list[dict]:
    planner = Planner(make_task(env_id), time_limit=time_limit)
    rows = []
    for gap in gaps:
        r = planner.plan(gap)
        rows.append(
            {
                "env": env_id,
                "gap": gap,
                "blocks": r.n_blocks if r.found else "-",
                "proven": "yes" if r.proven else f"no ({r.stop_reason})",
                "lower bound": r.lower_bound,
                "nodes": r.nodes,
                "LPs": r.lp_calls,
                "first s": "-" if r.first_design_s is None else f"{r.first_design_s:.2f}",
                "total s": f"{r.wall_s:.2f}",
                "CPU s": f"{r.cpu_s:.2f}",
                "nodes/s": f"{r.nodes / max(r.wall_s, 1e-9):.0f}",
                "LPs/s": f"{r.lp_calls / max(r.wall_s, 1e-9):.0f}",
            }
        )
        print("  ".join(f"{k}={v}" for k, v in rows[-1].items()), flush=True)
    return rows


def print_table(rows: list[dict]) -> None:
    keys = list(rows[0])
    width = {k: max(len(k), *(len(str(r[k])) for r in rows)) for k in keys}
    print("  ".join(k.rjust(width[k]) for k in keys))
    for r in rows:
        print("  ".join(str(r[k]).rjust(width[k]) for k in keys))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", help="one env id (default: Span-v0 and SpanHourglass-v0)")
    parser.add_argument("--gaps", type=_gaps, nargs="+", help="gaps or ranges lo-hi (default: see the docstring)")
    parser.add_argument("--time-limit", type=float, default=60.0, help="seconds per gap (default 60)")
    parser.add_argument("--profile", action="store_true", help="print the top functions by own time")
    args = parser.parse_args()
    if args.gaps and not args.env:
        parser.error("--gaps needs --env")
    plan = (
        {args.env: [g for grp in args.gaps for g in grp] if args.gaps else DEFAULT.get(args.env, [1, 2, 3])}
        if args.env
        else DEFAULT
    )
    prof = cProfile.Profile() if args.profile else None
    t0 = time.perf_counter()
    if prof:
        prof.enable()
    rows = [row for env_id, gaps in plan.items() for row in bench(env_id, gaps, args.time_limit)]
    if prof:
        prof.disable()
    print()
    print_table(rows)
    print(f"\n{len(rows)} gaps in {time.perf_counter() - t0:.1f} s")
    if prof:
        buf = io.StringIO()
        pstats.Stats(prof, stream=buf).sort_stats("tottime").print_stats(15)
        print("\n".join(line for line in buf.getvalue().splitlines() if line.strip()[:1].isdigit() or "ncalls" in line))


if __name__ == "__main__":
    main()
