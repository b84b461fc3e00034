"""``sb3-span-plan``: fewest-block designs per gap, as a table, JSON structures and pictures.

Usage::

    sb3-span-plan --env SpanHourglass-v0 --gaps 1-19 --time-limit 60 --out docs/planner_results/SpanHourglass-v0

prints one JSON line per gap and, with ``--out``, writes ``table.md`` (rewritten after every gap),
``plans.json`` (every result with its action sequence), and for every design found ``gapNN.json`` (the
final structure in the checker's JSON form: the input of ``sb3-span-check`` and ``sb3-span-fabricate``) and
``gapNN.png``. ``--minari ID`` also stores the designs found as the Minari dataset ``ID`` (one episode per gap;
see :mod:`sb3_span.envs.plan_dataset`), e.g. ``--minari sb3span/SpanHourglass-v0/plans-v0``. Bad input (unknown
env id, a gap the grid cannot hold, a limit < 1, a taken dataset id) exits with status 2 and one
``sb3-span-plan: error: ...`` line, before any search.
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
from pathlib import Path

import numpy as np

from sb3_span.envs.assembly import Assembly, max_gap
from sb3_span.envs.cli_errors import check_output_dir, error_boundary
from sb3_span.envs.plan_dataset import check_dataset_id, write_plan_dataset
from sb3_span.envs.planner import Planner, make_task
from sb3_span.envs.progress import counter
from sb3_span.envs.render import render_assembly, save_png

#: the largest --dpi (a 19-gap picture at 1000 dpi is already ~100 MB of pixels)
MAX_DPI = 1000


def _gaps(text: str) -> list[int]:
    """``"5"`` -> [5]; ``"3-7"`` -> [3, 4, 5, 6, 7]."""
    try:
        if "-" in text.strip("-"):
            lo, hi = (int(v) for v in text.split("-"))
            if lo > hi:
                raise ValueError
            return list(range(lo, hi + 1))
        return [int(text)]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a gap or a range lo-hi of gaps") from None


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sb3-span-plan", description=__doc__.splitlines()[0])
    p.add_argument("--env", default="Span-v0", help="registered env id whose rules apply (default Span-v0)")
    p.add_argument("--gaps", type=_gaps, nargs="+", required=True, help="gaps to solve: numbers or ranges such as 1-19")
    p.add_argument("--max-blocks", type=int, help="block limit (default and cap: the env's max_steps)")
    p.add_argument("--time-limit", type=float, default=60.0, help="seconds per gap (default 60)")
    p.add_argument("--node-limit", type=int, default=2_000_000, help="search states per gap (default 2000000)")
    p.add_argument("--max-solutions", type=int, default=20, help="minimum-block designs compared for the margin (default 20)")
    p.add_argument("--out", type=Path, help="folder for table.md, plans.json, gapNN.json and gapNN.png")
    p.add_argument("--dpi", type=int, default=60, help="resolution of the pictures (default 60)")
    p.add_argument(
        "--live-load",
        type=float,
        metavar="F",
        help="designs must also carry a vertical point load F (triangle weights) at every top point between "
        "the bases, one at a time (the env kwarg live_load=dict(force=F))",
    )
    p.add_argument(
        "--minari",
        metavar="ID",
        help="also store the designs as the Minari dataset ID, e.g. sb3span/SpanHourglass-v0/plans-v0 (in "
        "$MINARI_DATASETS_PATH or ~/.minari/datasets; needs the data extra)",
    )
    return p


@error_boundary("sb3-span-plan")
def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser().parse_args(argv)
    gaps = [g for group in args.gaps for g in group]

    try:
        task = make_task(args.env, **task_kwargs(args))
        bad = [g for g in gaps if not 1 <= g <= max_gap(task.n_cols)]
        if bad:
            raise ValueError(
                f"gap {bad[0]} does not fit {args.env}'s grid of {task.n_cols} columns; allowed: 1..{max_gap(task.n_cols)}"
            )
        if args.max_blocks is not None and args.max_blocks < 1:
            raise ValueError(f"--max-blocks {args.max_blocks} must be >= 1")
        if not 10 <= args.dpi <= MAX_DPI:
            raise ValueError(f"--dpi {args.dpi} is not allowed; allowed: 10..{MAX_DPI}")
        if args.out is not None:
            check_output_dir("--out", args.out)
        if args.minari is not None:
            _check_minari(args.minari)
        planner = Planner(task, time_limit=args.time_limit, node_limit=args.node_limit, max_solutions=args.max_solutions)
    except ValueError as exc:
        print(f"sb3-span-plan: error: {exc}", file=sys.stderr)
        return 2
    command = "sb3-span-plan " + " ".join(shlex.quote(a) for a in argv)
    rows = []
    for gap in gaps:
        bar = counter(f"sb3-span-plan: gap {gap}", "node")
        planner.on_nodes = bar
        r = planner.plan(gap, args.max_blocks)
        if bar is not None:
            bar(r.nodes, r.nodes)
        rows.append(r)
        print(json.dumps(r.summary()), flush=True)
        if args.out:
            args.out.mkdir(parents=True, exist_ok=True)
            if r.found:
                (args.out / f"gap{gap:02d}.json").write_text(json.dumps(r.structure, indent=1) + "\n")
                _picture(r, args.env, args.out / f"gap{gap:02d}.png", args.dpi)
            (args.out / "table.md").write_text(table(rows, args.env, command, pictures=True))
            plans = [{**r.summary(), "optimal": r.optimal, "actions": r.actions, "step_margins": r.step_margins} for r in rows]
            (args.out / "plans.json").write_text(
                json.dumps({"env": args.env, "command": command, "plans": plans}, indent=1, default=_json_float) + "\n"
            )
    if args.minari is not None:
        found = {r.gap: r.actions for r in rows if r.found}
        if not found:
            raise ValueError(f"--minari {args.minari}: the planner found no design, so there is no dataset to write")
        dataset = write_plan_dataset(args.minari, args.env, found, task_kwargs(args), code=command)
        print(
            f"Minari dataset {args.minari}: {dataset.total_episodes} episodes (gaps "
            f"{', '.join(map(str, found))}), {dataset.total_steps} steps",
            flush=True,
        )
    return 0


def task_kwargs(args: argparse.Namespace) -> dict:
    """The env kwargs the designs were planned under (beyond the id's own)."""
    return {} if args.live_load is None else {"live_load": {"force": args.live_load}}


def _check_minari(dataset_id: str) -> None:
    """Refuse a bad or taken dataset id, or a missing Minari, before any search."""
    try:
        import minari  # noqa: F401
    except ImportError:
        raise ValueError("--minari needs Minari: pip install 'sb3-span[data]'") from None
    check_dataset_id(dataset_id, new=True)


def _json_float(v):  # pragma: no cover - json calls it for numpy scalars only
    return float(v)


def fmt_margin(v: float | None) -> str:
    if v is None:
        return ""
    return "inf" if math.isinf(v) else f"{v:.3f}"


def status(r) -> str:
    """Human-readable proof status of a :class:`~sb3_span.envs.plan_result.PlanResult`."""
    if r.proven:
        return "yes" if r.found else f"none with <= {r.lower_bound - 1}"
    if r.found:
        return f"minimum; tie-break cut ({r.stop_reason})"
    return f"no ({r.stop_reason}); >= {r.lower_bound}"


def table(rows, env_id: str, command: str, pictures: bool = False) -> str:
    """Markdown table of planner results (the ``table.md`` that ``--out`` writes)."""
    lines = [
        "---",
        "orphan: true",
        "---",
        "",
        f"# Fewest-block designs: `{env_id}`",
        "",
        "Written by:",
        "",
        "```console",
        f"$ {command}",
        "```",
        "",
        "| gap | min blocks | proven | no design below | margin λ* | min step margin "
        "| nodes | LP calls | wall s | CPU s |" + (" design |" if pictures else ""),
        "|---|---|---|---|---|---|---|---|---|---|" + ("---|" if pictures else ""),
    ]
    for r in rows:
        pic = f" ![gap {r.gap}](gap{r.gap:02d}.png) |" if pictures and r.found else (" |" if pictures else "")
        lines.append(
            f"| {r.gap} | {r.n_blocks if r.found else '-'} | {status(r)} | {r.lower_bound} "
            f"| {fmt_margin(r.margin)} | {fmt_margin(r.min_step_margin)} | {r.nodes} | {r.lp_calls} "
            f"| {r.wall_s:.1f} | {r.cpu_s:.1f} |{pic}"
        )
    return "\n".join(lines) + "\n"


def _picture(r, env_id: str, path: Path, dpi: int) -> None:
    title = f"{env_id} gap {r.gap}: {r.n_blocks} blocks, margin {fmt_margin(r.margin)}"
    save_png(crop(render_assembly(Assembly.from_export(r.structure), title=title, dpi=dpi)), path)


def crop(rgb: np.ndarray, margin: int = 8) -> np.ndarray:
    """Cut the empty grid around a picture: the bounding box of the dark pixels, and the widest empty band
    of rows (between the title and the structure on a tall grid)."""
    ink = np.any(rgb < 200, axis=2)  # grid lines are light; blocks, grounds and text are dark
    rows, cols = np.flatnonzero(ink.any(axis=1)), np.flatnonzero(ink.any(axis=0))
    if not len(rows):
        return rgb
    out = rgb[max(rows[0] - margin, 0) : rows[-1] + margin + 1, max(cols[0] - margin, 0) : cols[-1] + margin + 1]
    rows = rows - max(rows[0] - margin, 0)
    gaps = np.diff(rows)
    j = int(np.argmax(gaps)) if len(gaps) else 0
    if len(gaps) and gaps[j] > 4 * margin:
        out = np.concatenate([out[: rows[j] + 2 * margin], out[rows[j + 1] - 2 * margin :]])
    return np.ascontiguousarray(out)


if __name__ == "__main__":
    raise SystemExit(main())
