"""Sphinx extension: the planner-results tables and pictures of ``docs/planner_results.md``, from the committed plans.

For each env folder of ``docs/planner_results/`` that the page shows it writes ``_generated/planner_<env>.md``
from that folder's ``plans.json`` (written by ``sb3-span-plan --out``): the per-gap table, the totals, and every
gap's picture with its block count and margin, so that no figure on the page is typed by hand.
"""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

from sb3_span.envs.planner_cli import fmt_margin, status

#: the env folders the page shows, in its order
ENVS = ("Span-v0", "SpanHourglass-v0", "SpanHourglass-Wide-v0")
HEAD = (
    "gap",
    "min blocks",
    "proven",
    "no design below",
    "margin λ*",
    "min step margin",
    "before the last step",
    "designs compared",
    "nodes",
    "LP calls",
    "first design s",
    "wall s",
    "CPU s",
)


def planner_page_fragment(srcdir: Path, env_id: str) -> str:
    """Markdown: the table of one env's committed plans, its totals and the pictures of its designs."""
    plans = json.loads((srcdir / "planner_results" / env_id / "plans.json").read_text())["plans"]
    lines = ["| " + " | ".join(HEAD) + " |", "|" + "---|" * len(HEAD)]
    for p in plans:
        found = p["found"]
        before = min(p["step_margins"][:-1], default=None) if found and p.get("step_margins") else None
        lines.append(
            "| "
            + " | ".join(
                [
                    str(p["gap"]),
                    str(p["n_blocks"]) if found else "-",
                    status(SimpleNamespace(**p)),
                    str(p["lower_bound"]),
                    fmt_margin(p["margin"]),
                    fmt_margin(p["min_step_margin"]),
                    fmt_margin(before),
                    str(p["candidates"]),
                    str(p["nodes"]),
                    str(p["lp_calls"]),
                    f"{p['first_design_s']:.1f}" if p.get("first_design_s") is not None else "-",
                    f"{p['wall_s']:.1f}",
                    f"{p['cpu_s']:.1f}",
                ]
            )
            + " |"
        )
    wall, cpu = sum(p["wall_s"] for p in plans), sum(p["cpu_s"] for p in plans)
    lines += ["", f"In all: {wall:.0f} s wall, {cpu:.0f} s CPU.", ""]
    for p in plans:
        if p["found"]:
            lines += [
                f"**Gap {p['gap']}**: {p['n_blocks']} blocks, λ* = {fmt_margin(p['margin'])}",
                "",
                f"![{env_id} gap {p['gap']}: {p['n_blocks']} blocks](planner_results/{env_id}/gap{p['gap']:02d}.png)",
                "",
            ]
    return "\n".join(lines)


def generate(srcdir: str | Path) -> None:
    from span_envref import write_fragment  # this folder's extension (docs/conf.py puts _ext on sys.path)

    for env_id in ENVS:
        write_fragment(
            srcdir, f"planner_{env_id}.md", planner_page_fragment(Path(srcdir), env_id), "docs/_ext/span_planner_tables.py"
        )


def _on_builder_inited(app) -> None:
    generate(app.srcdir)


def setup(app):
    app.connect("builder-inited", _on_builder_inited)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
