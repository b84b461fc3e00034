"""Sphinx extension: the loaded-planner table of ``docs/live_loads.md``, generated from the committed plans.

Reads ``docs/planner_results/SpanHourglass-v0/plans.json`` (no load) and ``docs/planner_results/live_load/F<F>/
plans.json`` (written by ``sb3-span-plan --live-load F``) and writes ``_generated/live_load_plans.md``: per gap,
the fewest blocks, the margin and the planner's seconds for each load, so no figure on the page is typed by hand.
"""

from __future__ import annotations

import json
from pathlib import Path


def _plans(path: Path) -> dict[int, dict]:
    return {int(p["gap"]): p for p in json.loads(path.read_text())["plans"]}


def _cell(p: dict | None) -> str:
    if p is None:
        return "-"
    if not p["found"]:
        return f"none ({p['stop_reason']})"
    proven = "" if p["proven"] else " (not proven)"
    return f"{p['n_blocks']}{proven} / {p['margin']:.3f} / {p['wall_s']:.1f}"


def live_load_table(srcdir: Path) -> str:
    results = srcdir / "planner_results"
    loads = {0.0: _plans(results / "SpanHourglass-v0" / "plans.json")}
    for folder in sorted((results / "live_load").glob("F*"), key=lambda p: float(p.name[1:])):
        loads[float(folder.name[1:])] = _plans(folder / "plans.json")
    gaps = sorted(set().union(*(set(v) for v in loads.values() if v is not loads[0.0])))
    head = ["gap", *(f"F = {f:g}" for f in loads)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for gap in gaps:
        lines.append("| " + " | ".join([str(gap), *(_cell(plans.get(gap)) for plans in loads.values())]) + " |")
    counts = {
        f: sum(1 for g in gaps if g in plans and plans[g]["found"] and plans[g]["n_blocks"] > loads[0.0][g]["n_blocks"])
        for f, plans in loads.items()
        if f
    }
    lines += [
        "",
        "Each cell: fewest blocks / margin λ* of the chosen design (self-weight) / planner wall seconds. "
        "Gaps whose minimum grows under the load: "
        + ", ".join(f"F = {f:g}: {n} of {len(gaps)}" for f, n in counts.items())
        + ".",
    ]
    return "\n".join(lines) + "\n"


def generate(srcdir: str | Path) -> None:
    from span_envref import write_fragment  # this folder's extension (docs/conf.py puts _ext on sys.path)

    write_fragment(srcdir, "live_load_plans.md", live_load_table(Path(srcdir)), "docs/_ext/span_live_load.py")


def _on_builder_inited(app) -> None:
    generate(app.srcdir)


def setup(app):
    app.connect("builder-inited", _on_builder_inited)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
