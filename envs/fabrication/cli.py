"""``sb3-span-fabricate STRUCTURE.json [--report out.json] [--gif out.gif] [--seed S] [--repeats K]``.

``--seed`` seeds every random choice (IK restarts, the path planner, OMPL included): the same seed gives the
same report. ``--repeats K`` builds seeds S..S+K-1, each in a fresh process, and reports how often it stood.

Exit status: 0 when the sequence was executed (whatever the physics verdict),
1 when the robots could not finish it (no IK or no collision-free path),
2 for bad input (the message names the bad value and what is allowed).
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
from collections.abc import Sequence
from typing import Any

from sb3_span.envs.cli_errors import check_output_dir, check_output_file, error_boundary
from sb3_span.envs.fabrication.cell import CellConfig
from sb3_span.envs.fabrication.design import load_design
from sb3_span.envs.fabrication.fabricator import fabricate
from sb3_span.envs.fabrication.repeats import repeat_builds
from sb3_span.envs.fabrication.report import write_json
from sb3_span.envs.fabrication.settings import FabricationSettings
from sb3_span.envs.progress import counter

PROG = "sb3-span-fabricate"


def build_parser() -> argparse.ArgumentParser:
    """The command-line parser."""
    p = argparse.ArgumentParser(
        prog=PROG,
        description="Build a designed structure with two simulated GoFa arms in pybullet and report whether it stands.",
    )
    p.add_argument("structure", help="structure JSON written by the simulator")
    p.add_argument("--report", help="write the JSON report here")
    p.add_argument("--gif", help="write an animated GIF of the run here (tiny renderer)")
    p.add_argument("--frames", help="write PNG frames into this directory")
    p.add_argument("--scale", type=float, default=0.05, help="lattice edge length in metres (default 0.05)")
    p.add_argument("--depth", type=float, default=0.05, help="prism depth in metres (default 0.05)")
    p.add_argument("--density", type=float, default=600.0, help="block density in kg/m^3 (default 600)")
    p.add_argument(
        "--arm-y",
        type=float,
        default=0.55,
        help="each arm base's distance from the build plane in metres (default 0.55; for deeper prisms set it "
        "back by half the extra depth, e.g. 0.575 with --depth 0.1)",
    )
    p.add_argument("--planner", default="auto", help="auto (OMPL if installed), ompl or rrt (default auto)")
    p.add_argument(
        "--plan-checks",
        type=int,
        default=30_000,
        help="collision checks per path-planning attempt: the planners' budget, so a seed gives the same "
        "build on any machine load (default 30000)",
    )
    p.add_argument("--settle", type=float, default=1.0, help="simulated seconds after each release (default 1)")
    p.add_argument("--hold", type=float, default=0.5, help="simulated seconds after each placement (default 0.5)")
    p.add_argument("--final", type=float, default=3.0, help="simulated seconds after the final release (default 3)")
    p.add_argument("--speed", type=float, default=1.0, help="joint speed in rad/s for executed moves (default 1)")
    p.add_argument("--size", default="160x120", help="frame size WIDTHxHEIGHT (default 160x120)")
    p.add_argument("--frame-every", type=int, default=25, help="frame every n path states (default 25)")
    p.add_argument("--seed", type=int, default=0, help="seed of IK restarts and planners, OMPL included (default 0)")
    p.add_argument(
        "--repeats",
        type=int,
        default=1,
        help="build seeds SEED..SEED+K-1, each in a fresh process, and report the standing rate (default 1)",
    )
    p.add_argument(
        "--planar",
        action="store_true",
        help="2-D agreement mode: placed blocks move in the build plane only, as the 2-D LP assumes "
        "(default: free 3-D motion, which may twist out of the plane)",
    )
    p.add_argument(
        "--holds",
        default="press",
        help="press (before one arm lets go, the other applies the "
        "LP's hold force) or rigid (stiff position holds throughout) (default press)",
    )
    return p


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise ValueError(f"--size {text!r} is not allowed: use WIDTHxHEIGHT, e.g. 160x120") from None
    if not (8 <= w <= 1024 and 8 <= h <= 1024):
        raise ValueError(f"--size {text!r} is not allowed: width and height must be 8 to 1024 pixels")
    return w, h


def _run(args: argparse.Namespace) -> int:
    cfg = CellConfig(scale=args.scale, depth=args.depth, density=args.density, arm_y=args.arm_y)
    structure = load_design(args.structure)
    size = _size(args.size)
    if args.seed < 0:
        raise ValueError(f"--seed {args.seed} is not allowed; allowed: an integer >= 0")
    if args.repeats < 1:
        raise ValueError(f"--repeats {args.repeats} is not allowed; allowed: an integer >= 1")
    if args.repeats > 1 and (args.gif is not None or args.frames is not None):
        raise ValueError("--gif and --frames draw one build: not with --repeats above 1 (draw one seed with --seed)")
    # outputs are checked before minutes of simulation, not when they are written
    if args.report is not None:
        check_output_file("--report", args.report)
    if args.gif is not None:
        check_output_file("--gif", args.gif, (".gif",))
    if args.frames is not None:
        check_output_dir("--frames", args.frames)
    if args.frame_every < 0:
        raise ValueError(f"--frame-every {args.frame_every} is not allowed: 0 (frames at checkpoints only) or more")

    settings = FabricationSettings(
        settle_s=args.settle,
        hold_s=args.hold,
        final_s=args.final,
        joint_speed=args.speed,
        planner=args.planner,
        plan_checks=args.plan_checks,
        seed=args.seed,
        frame_every=args.frame_every,
        image_size=size,
        hold=args.holds,
        planar=args.planar,
    )
    if importlib.util.find_spec("pybullet") is None:
        raise ValueError("pybullet is not installed: pip install 'sb3-span[fabrication]'")
    if args.repeats > 1:
        return _repeat(args, cfg, settings)
    rep = fabricate(
        structure,
        cell_config=cfg,
        settings=settings,
        report=args.report,
        gif=args.gif,
        frames_dir=args.frames,
        progress=counter(f"{PROG}: block", "block"),
    )
    print(_summary_line(rep))
    if rep["error"]:
        print(f"{PROG}: {rep['error']}", file=sys.stderr)
    return 1 if any("error" in st for st in rep["steps"]) else 0


def _summary_line(rep: dict[str, Any]) -> str:
    lp = {True: "stable", False: "unstable", None: "n/a"}[rep["lp_stable"]]
    return (
        f"{rep['n_placed']}/{rep['n_blocks']} blocks placed; final structure "
        f"{'stood' if rep['final_stood'] else 'did not stand'} "
        f"(max displacement {rep['final']['max_displacement_m'] * 1000:.2f} mm; in the build plane "
        f"{'stood' if rep['final_stood_in_plane'] else 'fell'}, out of it "
        f"{rep['final']['max_out_of_plane_rotation_rad']:.3f} rad); LP: {lp}; "
        f"{rep['seconds_per_block']:.2f} s per block; holds: {rep['holds']['mode']}"
    )


def _repeat(args: argparse.Namespace, cfg: Any, settings: Any) -> int:
    seeds = list(range(args.seed, args.seed + args.repeats))
    out = repeat_builds(
        args.structure,
        seeds,
        cfg,
        settings,
        on_build=lambda seed, rep: print(f"seed {seed}: {_summary_line(rep)}", flush=True),
    )
    print(
        f"stood in {sum(out['stood'])} of {len(seeds)} builds (seeds {seeds[0]}-{seeds[-1]}): standing rate "
        f"{out['standing_rate']:.2f}"
    )
    if args.report is not None:
        write_json(out, args.report)
    return 1 if not all(out["completed"]) else 0


@error_boundary(PROG)
def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        return _run(args)
    except ValueError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # an output path that cannot be written
        print(f"{PROG}: error: cannot write output: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
