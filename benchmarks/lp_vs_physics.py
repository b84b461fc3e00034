"""LP verdict vs pybullet: does the final, released structure stand in the physics when the LP says so?

Run: ``python benchmarks/lp_vs_physics.py [--n 50] [--seed 0] [--planned robot|settle|none] [--pictures DIR]``.

Designs: ``--n`` random legal build sequences from :class:`~sb3_span.envs.task.SpanTask` on a 7 x 4 grid
(all four block types, gaps 1-3, 1-4 placements, arms alternating; a sequence ends early when the env
reports a collapse or a success), plus the exact planner's designs ``plan("Span-v0", 1..3)`` and
``plan("SpanHourglass-v0", 1..3)``. For each design the LP verdict of the final structure with every block
free (:func:`sb3_span.envs.polygons.check_structure`) is compared with pybullet's "the final structure
stood" (no block moved more than 3 mm or turned more than 0.02 rad).

Physics paths (printed per design):

* ``settle`` (random sequences; ``--planned settle`` for the planned ones too): the fabrication cell
  without the arms doing anything. Every block is spawned at its designed pose, all free, and the physics
  runs ``--final`` simulated seconds (:func:`settle_alone`). This is the physics-only path of the package
  (``Cell`` + ``spawn_block`` + ``measure``, as in ``tests/test_fabrication.py``); it is about 10x faster
  than a robot run.
* ``robot`` (planned designs, default): the full two-arm fabrication
  (:class:`~sb3_span.envs.fabrication.fabricator.Fabricator`, hold protocol ``press``, short settings),
  judged after both arms let go.

Prints the figures; asserts nothing. Disagreements are rendered to ``--pictures`` as PNGs.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np

from sb3_span.envs.assembly import Assembly
from sb3_span.envs.fabrication.cell import Cell, CellConfig
from sb3_span.envs.fabrication.design import parse_design
from sb3_span.envs.fabrication.fabricator import Fabricator
from sb3_span.envs.fabrication.holds import released
from sb3_span.envs.fabrication.report import measure
from sb3_span.envs.fabrication.settings import FabricationSettings
from sb3_span.envs.polygons import check_structure
from sb3_span.envs.task import SpanTask

FAST = dict(settle_s=0.3, hold_s=0.2, final_s=1.0, joint_speed=4.0, plan_time=5.0, planner="rrt")
PLANNED = (
    ("Span-v0", 1),
    ("Span-v0", 2),
    ("Span-v0", 3),
    ("SpanHourglass-v0", 1),
    ("SpanHourglass-v0", 2),
    ("SpanHourglass-v0", 3),
)


def settle_alone(
    structure: dict[str, Any], final_s: float = 1.0, displacement_tol: float = 3e-3, rotation_tol: float = 0.02
) -> dict[str, Any]:
    """Physics only: all blocks spawned at their designed poses, free, then ``final_s`` s of physics."""
    st = parse_design(released(structure))
    with Cell(st, CellConfig()) as cell:
        for order, spec in enumerate(cell.specs):
            cell.spawn_block(order, spec.position, spec.orientation)
        targets = {o: (cell.specs[o].position, cell.specs[o].orientation) for o in cell.blocks["sim"]}
        cell.step(final_s)
        return measure(cell.sim, cell.blocks["sim"], targets, displacement_tol, rotation_tol)


def random_sequence(rng: np.random.Generator, task: SpanTask) -> dict[str, Any] | None:
    """One random legal build sequence; returns the export of its final structure (None: no block placed)."""
    gap = int(rng.integers(task.gap_range[0], task.gap_range[1] + 1))
    task.reset(gap)
    for _ in range(int(rng.integers(1, 5))):
        legal = np.flatnonzero(task.placement_mask())
        if legal.size == 0:
            break
        out = task.apply({task.acting_arm: int(rng.choice(legal))})
        if out.terminated:
            break
    if len(task.asm.structure.pieces) <= 2:
        return None
    return task.asm.export()


def lp_stable(structure: dict[str, Any]) -> bool | None:
    return check_structure(released(structure))["stable"]


def robot_run(structure: dict[str, Any], final_s: float) -> dict[str, Any]:
    rep = Fabricator(structure, settings=FabricationSettings(**{**FAST, "final_s": final_s}), lp_check=None).run()
    return {
        "stood": bool(rep["final_stood"]),
        "completed": rep["completed"],
        "error": rep["error"],
        "max_displacement_m": rep["final"]["max_displacement_m"],
    }


def save_picture(structure: dict[str, Any], path: Path, title: str) -> Path:
    from sb3_span.envs.render import render_assembly, save_png

    return save_png(render_assembly(Assembly.from_export(released(structure)), mechanism=True, title=title), path)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=50, help="random build sequences (default 50)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--planned",
        choices=("robot", "settle", "none"),
        default="robot",
        help="physics path of the planner's designs (default: full two-arm run)",
    )
    ap.add_argument("--final", type=float, default=1.0, help="simulated seconds after the release (default 1)")
    ap.add_argument("--pictures", type=Path, default=Path("docs/lp_vs_physics"))
    args = ap.parse_args(argv)
    from sb3_span.envs.planner import plan

    rng = np.random.default_rng(args.seed)
    task = SpanTask(
        n_cols=7,
        n_rows=4,
        block_types=("hexagon", "hourglass-0", "hourglass-60", "hourglass-120"),
        gap_range=(1, 3),
        max_steps=6,
    )
    designs: list[tuple[str, str, dict[str, Any]]] = []
    while len(designs) < args.n:
        s = random_sequence(rng, task)
        if s is not None:
            designs.append((f"random-{len(designs):02d}", "settle", s))
    if args.planned != "none":
        for env_id, gap in PLANNED:
            designs.append((f"{env_id}-gap{gap}", args.planned, plan(env_id, gap).structure))
    rows = []
    t0 = time.perf_counter()
    print(f"{'design':24s} {'path':6s} {'blocks':>6s} {'LP':>8s} {'physics':>8s} {'max disp mm':>11s}  agree")
    for name, path, s in designs:
        lp = lp_stable(s)
        if path == "robot":
            res = robot_run(s, args.final)
        else:
            res = settle_alone(s, args.final)
        stood = bool(res["stood"])
        n_blocks = sum(1 for b in s["blocks"] if b.get("support") != "ground")
        rows.append(dict(name=name, path=path, lp=lp, stood=stood, n=n_blocks, s=s, res=res))
        print(
            f"{name:24s} {path:6s} {n_blocks:6d} {'stable' if lp else 'unstable':>8s} "
            f"{'stood' if stood else 'fell':>8s} {1e3 * res['max_displacement_m']:11.2f}  "
            f"{'yes' if lp == stood else 'NO'}" + (f"  ({res['error']})" if res.get("error") else "")
        )
    conf = {
        (lp, st): sum(1 for r in rows if r["lp"] == lp and r["stood"] == st) for lp in (True, False) for st in (True, False)
    }
    agree = sum(1 for r in rows if r["lp"] == r["stood"])
    n_stable = conf[True, True] + conf[True, False]
    n_unstable = conf[False, True] + conf[False, False]
    print(
        f"\n{len(rows)} designs ({sum(r['path'] == 'settle' for r in rows)} settle, "
        f"{sum(r['path'] == 'robot' for r in rows)} robot), {time.perf_counter() - t0:.0f} s"
    )
    print(f"agreement overall: {agree}/{len(rows)} = {agree / len(rows):.1%}")
    if n_stable:
        print(f"agreement on LP-stable: {conf[True, True]}/{n_stable} = {conf[True, True] / n_stable:.1%}")
    if n_unstable:
        print(f"agreement on LP-unstable: {conf[False, False]}/{n_unstable} = {conf[False, False] / n_unstable:.1%}")
    print("confusion (LP rows, physics columns):")
    print(f"  LP stable:   stood {conf[True, True]:3d}   fell {conf[True, False]:3d}")
    print(f"  LP unstable: stood {conf[False, True]:3d}   fell {conf[False, False]:3d}")
    for r in rows:
        if r["lp"] != r["stood"]:
            p = save_picture(
                r["s"],
                args.pictures / f"{r['name']}.png",
                f"{r['name']}: LP {'stable' if r['lp'] else 'unstable'}, physics {'stood' if r['stood'] else 'fell'}",
            )
            print(f"disagreement picture: {p}")
    return {"rows": rows, "confusion": conf}


if __name__ == "__main__":
    main()
