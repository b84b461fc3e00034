"""How deep must a prism be for the out-of-plane twist not to occur? (issue #28 item 3, the honest 3-D mode)

Free 3-D builds (no planar constraint) of one design with the blocks' prism depth varied, seeds 0-2 each in a
fresh process (:func:`~sb3_span.envs.fabrication.repeats.repeat_builds`), the block density kept, so a deeper
block is heavier and its faces wider. Per depth: how many builds stood, stood in the plane, and kept out of
plane, and the largest out-of-plane rotation. One JSON line per (depth, arm distance, seed) is appended to ``--out``
as it finishes (a stopped run goes on); ``--markdown`` writes the table from it.

The cell was laid out for 5 cm prisms: each arm grips the block's face on its side, and a deeper block's face is
nearer the arm's base, too near for the arm to reach it level (0.2 m prisms: "no reachable pick/place pose").
``--keep-reach`` moves both arms back by half the extra depth, so that they grip every depth's faces at the
distance they grip 5 cm prisms' faces.

Run::

    python benchmarks/twist_vs_depth.py docs/experiments/exp2/fabrication_sacd_material_heavy/gap14.json \\
        --depths 0.05 0.1 0.2 --out twist.jsonl --markdown docs/lp_vs_physics/twist_vs_depth.md
    python benchmarks/twist_vs_depth.py ... --depths 0.1 0.15 0.2 --keep-reach --out twist.jsonl
    python benchmarks/twist_vs_depth.py ... --depths 0.05 --arm-y 0.575 --out twist.jsonl

Not a test: prints its figures.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from build_agreement import DEFAULT_ARM_Y, check_cell, mode_of, reach_arm_y
from build_agreement import read_builds as read  # the JSON-lines reader of the build benchmark


def arm_distance(line: dict[str, Any]) -> float:
    """The arms' distance from the build plane of a results line (lines written before it was recorded: the
    cell's default, as the build benchmark reads its lines)."""
    return mode_of({"planar": False, **line}).arm_y_m


def run(
    structure: str, depths: list[float], seeds: list[int], out: Path, keep_reach: bool = False, arm_y: float | None = None
) -> None:
    """Build ``structure`` at every depth and seed not yet in ``out``; ``keep_reach``: with the arms moved back
    by half the extra depth (see the module docstring); ``arm_y``: with the arm bases this far from the build
    plane at every depth instead (a control: the arm distance without the depth)."""
    from sb3_span.envs.fabrication.cell import CellConfig
    from sb3_span.envs.fabrication.repeats import repeat_builds
    from sb3_span.envs.fabrication.settings import FabricationSettings

    done = {(r["depth_m"], arm_distance(r), r["seed"]) for r in read(out)}
    for depth in depths:
        if arm_y is None:
            at = reach_arm_y(depth) if keep_reach else DEFAULT_ARM_Y
        else:
            at = arm_y
        todo = [s for s in seeds if (depth, at, s) not in done]
        if not todo:
            continue

        def write(seed: int, rep: dict[str, Any], depth: float = depth, arm_y: float = at) -> None:
            final = rep["final"] or {}
            line = {
                "depth_m": depth,
                "arm_y_m": arm_y,
                "seed": seed,
                "completed": rep["completed"],
                "placed": rep["n_placed"],
                "blocks": rep["n_blocks"],
                "stood": rep["final_stood"],
                "stood_in_plane": rep["final_stood_in_plane"],
                "out_of_plane_ok": rep["final_out_of_plane_ok"],
                "max_out_of_plane_rotation_rad": final.get("max_out_of_plane_rotation_rad"),
                "max_in_plane_rotation_rad": final.get("max_in_plane_rotation_rad"),
                "error": rep["error"],
            }
            with out.open("a") as f:
                f.write(json.dumps(line) + "\n")
            print(json.dumps(line), flush=True)

        cell = CellConfig(depth=depth, arm_y=at)
        repeat_builds(structure, todo, cell, FabricationSettings(planner="rrt"), on_build=write)


def markdown(rows: list[dict[str, Any]], structure: str) -> str:
    """Per depth and arm distance: builds, completed, stood, stood in-plane, no twist, the largest out-of-plane
    rotation."""
    lines = [
        f"Free 3-D builds of `{structure}` (RRT, seeds as listed), by prism depth and the arm bases' distance from "
        "the build plane:",
        "",
        "| depth m | arm bases m | seeds | completed | stood | stood in-plane | no twist out of plane "
        "| max out-of-plane rotation rad | errors |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for depth, arm_y in sorted({(r["depth_m"], arm_distance(r)) for r in rows}):
        runs = sorted((r for r in rows if (r["depth_m"], arm_distance(r)) == (depth, arm_y)), key=lambda r: r["seed"])
        n = len(runs)
        twist = [r["max_out_of_plane_rotation_rad"] for r in runs if r["max_out_of_plane_rotation_rad"] is not None]
        errors = "; ".join(sorted({r["error"] for r in runs if r["error"]}))
        lines.append(
            f"| {depth:g} | {arm_y:g} | {', '.join(str(r['seed']) for r in runs)} | {sum(r['completed'] for r in runs)}/{n} | "
            f"{sum(r['stood'] for r in runs)}/{n} | {sum(r['stood_in_plane'] for r in runs)}/{n} | "
            f"{sum(r['out_of_plane_ok'] for r in runs)}/{n} | {f'{max(twist):.4f}' if twist else '-'} | {errors} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("structure", help="structure JSON")
    p.add_argument("--depths", type=float, nargs="+", default=[0.05, 0.1, 0.2], help="prism depths in m")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--out", type=Path, required=True, help="JSON-lines results file (appended; resumable)")
    p.add_argument("--markdown", type=Path, help="write the table here")
    p.add_argument("--keep-reach", action="store_true", help="move the arms back by half the extra depth (see the docstring)")
    p.add_argument("--arm-y", type=float, help="the arm bases' distance from the build plane (m), at every depth")
    args = p.parse_args(argv)
    if args.arm_y is not None and args.keep_reach:
        p.error(f"--arm-y {args.arm_y} and --keep-reach: allowed: one of them")
    try:
        for depth in args.depths:
            check_cell(depth, args.arm_y)
    except ValueError as exc:
        p.error(f"--depths / --arm-y: {exc}")
    if any(s < 0 for s in args.seeds):
        p.error(f"--seeds {args.seeds}: allowed: seeds >= 0")
    if not Path(args.structure).is_file():
        p.error(f"structure {args.structure!r} is not a file")
    run(args.structure, args.depths, args.seeds, args.out, args.keep_reach, args.arm_y)
    if args.markdown is not None:
        args.markdown.write_text(markdown(read(args.out), args.structure))
        print(f"wrote {args.markdown}")


if __name__ == "__main__":
    main()
