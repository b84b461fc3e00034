"""``sb3-span-plan``: fewest-block designs per gap, as a table, JSON structures and pictures."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="sb3-span-plan", description=__doc__.splitlines()[0])
    p.add_argument("--env", default="Span-v0", help="registered env id whose rules apply")
    p.add_argument("--gaps", type=int, nargs="+", required=True, help="gaps to solve")
    p.add_argument("--max-blocks", type=int, help="block limit (default: the env's max_steps)")
    p.add_argument("--time-limit", type=float, default=60.0, help="seconds per gap")
    p.add_argument("--node-limit", type=int, default=2_000_000)
    p.add_argument("--out", type=Path, help="folder for gap<g>.json / gap<g>.png and table.md")
    args = p.parse_args(list(sys.argv[1:] if argv is None else argv))
    from sb3_span.envs.planner import plan

    rows = []
    for gap in args.gaps:
        try:
            r = plan(args.env, gap, max_blocks=args.max_blocks, time_limit=args.time_limit, node_limit=args.node_limit)
        except ValueError as exc:
            print(f"sb3-span-plan: error: {exc}", file=sys.stderr)
            return 2
        rows.append(r)
        print(json.dumps(r.summary()), flush=True)
        if args.out and r.found:
            from sb3_span.envs.assembly import Assembly
            from sb3_span.envs.render import render_assembly, save_png

            args.out.mkdir(parents=True, exist_ok=True)
            (args.out / f"gap{gap:02d}.json").write_text(json.dumps(r.structure, indent=1))
            save_png(render_assembly(Assembly.from_export(r.structure), title=f"{args.env} gap {gap}: {r.n_blocks} blocks"),
                     args.out / f"gap{gap:02d}.png")
    if args.out:
        lines = ["| gap | min blocks | proven | margin | nodes | LP calls | wall s |", "|---|---|---|---|---|---|---|"]
        for r in rows:
            margin = "" if r.margin is None else f"{r.margin:.3f}"
            lines.append(f"| {r.gap} | {r.n_blocks if r.found else '-'} | {'yes' if r.proven else 'no: ' + r.stop_reason} "
                         f"| {margin} | {r.nodes} | {r.lp_calls} | {r.wall_s:.1f} |")
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "table.md").write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
