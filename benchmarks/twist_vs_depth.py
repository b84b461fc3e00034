"""How deep must a prism be for the out-of-plane twist not to occur? (issue #28 item 3, the honest 3-D mode)

Free 3-D builds (no planar constraint) of one design with the blocks' prism depth varied, seeds 0-2 each in a
fresh process (:func:`~sb3_span.envs.fabrication.repeats.repeat_builds`), the block density kept, so a deeper
block is heavier and its faces wider. Per depth: how many builds stood, stood in the plane, and kept out of
plane, and the largest out-of-plane rotation. One JSON line per (depth, seed) is appended to ``--out`` as it
finishes (a stopped run goes on); ``--markdown`` writes the table from it.

Run::

    python benchmarks/twist_vs_depth.py docs/experiments/exp2/fabrication_sacd_material_heavy/gap14.json \\
        --depths 0.05 0.1 0.2 --out twist.jsonl --markdown docs/lp_vs_physics/twist_vs_depth.md

Not a test: prints its figures.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from build_agreement import read_builds as read  # the JSON-lines reader of the build benchmark


def run(structure: str, depths: list[float], seeds: list[int], out: Path) -> None:
    """Build ``structure`` at every depth and seed not yet in ``out``."""
    from sb3_span.envs.fabrication.cell import CellConfig
    from sb3_span.envs.fabrication.repeats import repeat_builds
    from sb3_span.envs.fabrication.settings import FabricationSettings

    done = {(r["depth_m"], r["seed"]) for r in read(out)}
    for depth in depths:
        todo = [s for s in seeds if (depth, s) not in done]
        if not todo:
            continue

        def write(seed: int, rep: dict[str, Any], depth: float = depth) -> None:
            final = rep["final"] or {}
            line = {
                "depth_m": depth,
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

        repeat_builds(structure, todo, CellConfig(depth=depth), FabricationSettings(planner="rrt"), on_build=write)


def markdown(rows: list[dict[str, Any]], structure: str) -> str:
    """Per depth: builds, completed, stood, stood in-plane, no twist, the largest out-of-plane rotation."""
    lines = [
        f"Free 3-D builds of `{structure}` (RRT, seeds as listed), by prism depth:",
        "",
        "| depth m | seeds | completed | stood | stood in-plane | no twist out of plane | max out-of-plane rotation rad "
        "| errors |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for depth in sorted({r["depth_m"] for r in rows}):
        runs = sorted((r for r in rows if r["depth_m"] == depth), key=lambda r: r["seed"])
        n = len(runs)
        twist = [r["max_out_of_plane_rotation_rad"] for r in runs if r["max_out_of_plane_rotation_rad"] is not None]
        errors = "; ".join(sorted({r["error"] for r in runs if r["error"]}))
        lines.append(
            f"| {depth:g} | {', '.join(str(r['seed']) for r in runs)} | {sum(r['completed'] for r in runs)}/{n} | "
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
    args = p.parse_args(argv)
    if any(not 0 < d <= 1 for d in args.depths) or any(s < 0 for s in args.seeds):
        p.error(f"--depths {args.depths} / --seeds {args.seeds}: allowed: depths in (0, 1] m, seeds >= 0")
    if not Path(args.structure).is_file():
        p.error(f"structure {args.structure!r} is not a file")
    run(args.structure, args.depths, args.seeds, args.out)
    if args.markdown is not None:
        args.markdown.write_text(markdown(read(args.out), args.structure))
        print(f"wrote {args.markdown}")


if __name__ == "__main__":
    main()
