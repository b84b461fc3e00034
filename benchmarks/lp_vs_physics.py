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

Two-arm build mode (``--builds FILE``, issue #28 item 4; see ``build_agreement.py``): the planner's designs of
both envs, every design a shipped agent bridges and random ones, each built by the two GoFa arms with seeds 0-2
(``--seeds``), each build in a fresh process; one JSON line per build, resumable; ``--markdown`` writes the
docs table of the agreement from the file::

    python benchmarks/lp_vs_physics.py --builds builds.jsonl --designs planner agents random --planar --jobs 2
    python benchmarks/lp_vs_physics.py --builds builds.jsonl --designs planner --depth 0.1 --keep-reach
    python benchmarks/lp_vs_physics.py --builds builds.jsonl --markdown docs/lp_vs_physics/builds.md

``--depth`` and ``--keep-reach`` build in a cell with deeper prisms and the arms set back (each cell its own
table); lines record the exact LP verdict, every contact side whole, beside the LP's.
"""

from __future__ import annotations

import argparse
import json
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

FAST = dict(settle_s=0.3, hold_s=0.2, final_s=1.0, joint_speed=4.0, planner="rrt")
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


def random_task() -> SpanTask:
    """The small task of the random designs: a 7 x 4 grid, all four block types, gaps 1-3, 6 placements."""
    return SpanTask(
        n_cols=7,
        n_rows=4,
        block_types=("hexagon", "hourglass-0", "hourglass-60", "hourglass-120"),
        gap_range=(1, 3),
        max_steps=6,
    )


def lp_stable(structure: dict[str, Any], kernel: float | None = None) -> bool | None:
    """The LP verdict of the released structure, with its own safety kernel or ``kernel`` (0: the exact
    rigid-block verdict, every contact side whole, as pybullet's contacts are)."""
    data = released(structure)
    if kernel is not None:
        data = {**data, "kernel": kernel}
    return check_structure(data)["stable"]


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


def _check_args(ap: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Refuse bad values by name (argparse's error: one line and exit 2)."""
    if args.builds is None and (args.designs or args.markdown):
        ap.error("--designs and --markdown need --builds FILE")
    if args.jobs < 1 or any(s < 0 for s in args.seeds) or (args.limit is not None and args.limit < 1):
        ap.error(f"--jobs {args.jobs}, --seeds {args.seeds}, --limit {args.limit}: allowed: >= 1, >= 0, >= 1")
    import build_agreement as ba

    try:
        ba.check_cell(depth=args.depth)
    except ValueError as exc:
        ap.error(f"--depth: {exc}")
    if (args.depth is not None or args.keep_reach) and not args.designs:
        ap.error("--depth and --keep-reach choose the cell of new builds: they need --designs")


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
    builds = ap.add_argument_group("two-arm build mode (build_agreement.py)")
    builds.add_argument("--builds", type=Path, help="JSON-lines file of the builds (appended; resumable)")
    builds.add_argument("--designs", nargs="+", default=[], help="planner, agents and/or random: build these")
    builds.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="build seeds (default 0 1 2)")
    builds.add_argument("--planar", action="store_true", help="the 2-D agreement mode (default: free 3-D builds)")
    builds.add_argument("--depth", type=float, help="prism depth in m (default: the cell's, 0.05)")
    builds.add_argument(
        "--keep-reach", action="store_true", help="arms moved back by half the extra depth (build_agreement.py)"
    )
    builds.add_argument("--fast", action="store_true", help="short settle/hold times and fast joints (a smoke run)")
    builds.add_argument("--jobs", type=int, default=1, help="builds at a time, each in its own process (default 1)")
    builds.add_argument("--limit", type=int, help="only the first N designs (a smoke run)")
    builds.add_argument("--markdown", type=Path, help="write the agreement table of --builds here")
    ap.add_argument("--json", type=Path, help="write the figures of the settle/robot run here (the docs read them)")
    args = ap.parse_args(argv)
    _check_args(ap, args)
    from sb3_span.envs.planner import plan

    if args.builds is not None:
        return _builds(args)
    rng = np.random.default_rng(args.seed)
    task = random_task()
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
    if args.json is not None:
        args.json.write_text(json.dumps(_figures(rows, conf, time.perf_counter() - t0), indent=1) + "\n")
        print(f"wrote {args.json}")
    for r in rows:
        if r["lp"] != r["stood"]:
            p = save_picture(
                r["s"],
                args.pictures / f"{r['name']}.png",
                f"{r['name']}: LP {'stable' if r['lp'] else 'unstable'}, physics {'stood' if r['stood'] else 'fell'}",
            )
            print(f"disagreement picture: {p}")
    return {"rows": rows, "confusion": conf}


def _figures(rows: list[dict[str, Any]], conf: dict[tuple[bool, bool], int], seconds: float) -> dict[str, Any]:
    """The run's figures as the docs read them: counts, the confusion table and every design's verdicts."""
    return {
        "designs": len(rows),
        "settle": sum(r["path"] == "settle" for r in rows),
        "robot": sum(r["path"] == "robot" for r in rows),
        "seconds": round(seconds),
        "agree": sum(r["lp"] == r["stood"] for r in rows),
        "lp_stable": conf[True, True] + conf[True, False],
        "lp_stable_stood": conf[True, True],
        "lp_unstable": conf[False, True] + conf[False, False],
        "lp_unstable_fell": conf[False, False],
        "lp_unstable_stood": conf[False, True],
        "disagreements": [
            {
                "name": r["name"],
                "blocks": r["n"],
                "lp_stable": r["lp"],
                "stood": r["stood"],
                "lp_stable_without_kernel": lp_stable(r["s"], kernel=0.0),
            }
            for r in rows
            if r["lp"] != r["stood"]
        ],
        "rows": [
            {
                "name": r["name"],
                "path": r["path"],
                "blocks": r["n"],
                "lp_stable": r["lp"],
                "stood": r["stood"],
                "max_displacement_mm": round(1e3 * r["res"]["max_displacement_m"], 3),
            }
            for r in rows
        ],
    }


def _builds(args: argparse.Namespace) -> dict[str, Any]:
    import build_agreement as ba  # this folder's module (benchmarks/ is on sys.path when run as a script)

    if args.designs:
        try:
            todo = ba.designs(args.designs, args.n, args.seed)
        except ValueError as exc:
            raise SystemExit(f"lp_vs_physics.py: error: {exc}") from None
        settings = {**(FAST if args.fast else {"planner": "rrt"}), "planar": args.planar}
        depth = ba.DEFAULT_DEPTH if args.depth is None else args.depth
        settings["cell"] = {"depth": depth, "arm_y": ba.reach_arm_y(depth) if args.keep_reach else ba.DEFAULT_ARM_Y}
        ba.run_builds(args.builds, todo[: args.limit], args.seeds, settings, args.jobs)
    try:
        rows = ba.fill_exact_verdicts(ba.read_builds(args.builds), args.n, args.seed)
        for mode in ba.modes(rows):
            print(f"{mode.label()}: {ba.agreement(ba.per_design(rows, mode))}")
        if args.markdown is not None:
            args.markdown.parent.mkdir(parents=True, exist_ok=True)
            args.markdown.write_text(ba.markdown(rows, _miss_pictures(rows, args)))
            print(f"wrote {args.markdown}")
    except ValueError as exc:
        raise SystemExit(f"lp_vs_physics.py: error: {exc}") from None
    return {"rows": rows}


def _link(picture: Path, table: Path) -> str:
    """A picture's link in a table: under docs/, from the docs root (Sphinx's "/" paths: the table is included
    by a page elsewhere), else from the table's folder."""
    import build_agreement as ba

    try:
        return "/" + picture.resolve().relative_to(ba.DOCS.resolve()).as_posix()
    except ValueError:
        return picture.resolve().relative_to(table.parent.resolve()).as_posix()


def _miss_pictures(rows: list[dict[str, Any]], args: argparse.Namespace) -> dict[str, str]:
    """Render every design some mode misses (an LP-stable one that fell on a seed, an LP-unstable one that stood)
    or the arms could not build on some seed to ``builds/`` beside the table, with the LP's mechanism where it has
    one; design -> its link (see :func:`_link`). Random designs are made again as
    :func:`build_agreement.random_structures` checks them."""
    import build_agreement as ba

    found = [ba.agreement(ba.per_design(rows, mode)) for mode in ba.modes(rows)]
    misses = {name for a in found for name in a["misses"] + a["not_built"] + a["partly_built"]}
    if not misses:
        return {}
    source = {r["design"]: r["source"] for r in rows}
    random = {name for name in misses if source[name] == "random"}
    structures = ba.random_structures(rows, random, args.n, args.seed) if random else {}
    others = sorted({source[name] for name in misses - random})
    structures |= {name: st for name, _, st in ba.designs(others, args.n, args.seed) if name in misses} if others else {}
    folder = args.markdown.parent / "builds"
    links = {}
    for name, structure in sorted(structures.items()):
        if name in misses:
            lp = "stable" if lp_stable(structure) else "unstable"
            path = save_picture(structure, folder / ba.picture_name(name), f"{name}: LP {lp}")
            links[name] = _link(path, args.markdown)
    return links


if __name__ == "__main__":
    main()
