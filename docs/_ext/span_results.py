"""Sphinx extension: result figures in running text, rendered from the committed results files at build time.

Two roles, so that no page types a measured figure by hand:

* ``{result}`REPORT SETUP FIELD [STAT]``: a figure of an experiment report, ``docs/experiments/REPORT/
  results.json`` (written by ``sb3-span-experiment``; REPORT is e.g. ``exp2`` or ``exp2/aids``). FIELD is a
  category (``extreme``), ``gapN`` (greedy success on gap N), ``blocks_ratio_CATEGORY`` (the material table's
  mean of blocks / the planner's minimum over the bridged gaps), ``forced_CATEGORY`` (Figure 14: success with the
  first action forced to another legal placement), ``search_CATEGORY`` (policy-guided search's success rate over
  the category's searched gaps), ``bridged`` (gaps with greedy success > 0),
  ``widest`` (the widest of those), ``steps``, ``wall_min`` (training wall minutes) or ``seeds`` (how many).
  STAT is ``min``, ``median``, ``max`` or ``mean`` over the setup's seeds, or ``seedK`` for one seed; without it,
  ``min / median / max`` (one value for a single seed).
* ``{json}`FILE KEY [FORMAT]``: one value of a JSON file under ``docs/`` (KEY is a dotted path; list
  indices are numbers; ``len`` counts a list, ``count:FIELD`` the items of a list whose FIELD is true),
  formatted with the Python format spec FORMAT.

A figure that the files do not hold (a setup, gap, key that is not there) is a build warning, so ``make docs``
(``-W``) fails. The README cannot run roles: its results paragraph is written between
``<!-- results: begin -->`` and ``<!-- results: end -->`` by ``python docs/_ext/span_results.py --readme``
from the same files, and the build fails while the committed README differs from what that would write.
"""

from __future__ import annotations

import json
import math
import statistics
import sys
import textwrap
from pathlib import Path
from typing import Any

DOCS = Path(__file__).resolve().parents[1]
README = DOCS.parent / "README.md"
BEGIN, END = "<!-- results: begin -->", "<!-- results: end -->"
STATS = {"min": min, "median": statistics.median, "max": max, "mean": statistics.fmean}


class ResultError(ValueError):
    """A figure the results files do not hold."""


def _rows(report: str, setup: str) -> list[dict[str, Any]]:
    path = DOCS / "experiments" / report / "results.json"
    if not path.exists():
        raise ResultError(f"no report {report!r}: {path.relative_to(DOCS)} does not exist")
    every = json.loads(path.read_text())
    rows = [r for r in every if r["setup"] == setup]
    if not rows:
        setups = sorted({r["setup"] for r in every})
        raise ResultError(f"report {report!r} has no setup {setup!r}; it has {', '.join(setups)}")
    return rows


def _field(row: dict[str, Any], field: str, report: str) -> tuple[float, str]:
    """(value, format spec) of one seed's FIELD (``report`` names the experiment: its first path part)."""
    if field in row["per_category"]:
        return float(row["per_category"][field]), ".2f"
    if field.startswith("gap") and field[3:].isdigit():
        if field[3:] not in row["per_gap"]:
            raise ResultError(f"gap {field[3:]} is not in the report")
        return float(row["per_gap"][field[3:]]), ".2f"
    if field.startswith("forced_"):  # the Figure-14 test: success with the first action forced elsewhere
        forced = row.get("forced_first_action") or {}
        if field[len("forced_") :] not in forced:
            raise ResultError(f"{field}: the report has no forced-first-action figure of {field[len('forced_') :]!r}")
        return float(forced[field[len("forced_") :]][0]), ".2f"
    if field.startswith("search_"):  # policy-guided search: its success rate over a category's searched gaps
        searched = row.get("search_per_category") or {}
        if field[len("search_") :] not in searched:
            raise ResultError(f"{field}: the report has no search figure of {field[len('search_') :]!r}")
        return float(searched[field[len("search_") :]]), ".2f"
    if field.startswith("blocks_ratio_"):  # the material table's figure: mean blocks / planner minimum, bridged gaps
        return _blocks_ratio(row, field[len("blocks_ratio_") :], report.split("/")[0]), ".2f"
    bridged = [int(g) for g, v in row["per_gap"].items() if float(v) > 0]
    values = {
        "bridged": (len(bridged), "d"),
        "widest": (max(bridged, default=0), "d"),
        "steps": (row["steps"], ","),
        "wall_min": (row["wall_s"] / 60, ".0f"),
    }
    if field not in values:
        raise ResultError(
            f"unknown field {field!r}; allowed: a category ({', '.join(row['per_category'])}), gapN, "
            f"{', '.join(values)}, seeds"
        )
    return values[field]


def _blocks_ratio(row: dict[str, Any], category: str, exp_name: str) -> float:
    from sb3_span.zoo.experiments import EXPERIMENTS, planner_minimum
    from sb3_span.zoo.experiments.material import excess_by_category

    exp = EXPERIMENTS[exp_name]
    if category not in exp.categories:
        raise ResultError(f"blocks_ratio_{category}: no category {category!r}; allowed: {', '.join(exp.categories)}")
    minimum = planner_minimum(exp.env_id, exp.env_kwargs)
    designs = {int(g): d for g, d in row["designs"].items()}
    return excess_by_category(designs, minimum, exp.categories)[category][0]


def result(text: str) -> str:
    """The figure that ``{result}`text``` shows."""
    parts = text.split()
    if len(parts) not in (3, 4):
        raise ResultError(f"{text!r}: expected REPORT SETUP FIELD [STAT]")
    report, setup, field, *stat = parts
    rows = _rows(report, setup)
    if field == "seeds":
        return str(len(rows))
    values = [_field(r, field, report) for r in rows]
    spec = values[0][1]
    # a seed without a figure (blocks_ratio of a category it bridges no gap of: NaN) is left out, as the material
    # table leaves it out; no seed with one is '-'
    numbers = [v for v, _ in values if not math.isnan(v)]
    if not numbers:
        return "-"
    if not stat:
        if len(numbers) == 1:
            return format(_cast(numbers[0], spec), spec)
        return " / ".join(format(_cast(STATS[s](numbers), spec), spec) for s in ("min", "median", "max"))
    (name,) = stat
    if name.startswith("seed") and name[4:].isdigit():
        seeds = {r["seed"]: v for r, (v, _) in zip(rows, values, strict=True)}
        if int(name[4:]) not in seeds:
            raise ResultError(f"setup {setup!r} of {report!r} has no seed {name[4:]}; it has {sorted(seeds)}")
        value = seeds[int(name[4:])]
        return "-" if math.isnan(value) else format(_cast(value, spec), spec)
    if name not in STATS:
        raise ResultError(f"unknown statistic {name!r}; allowed: {', '.join(STATS)}, seedK")
    return format(_cast(STATS[name](numbers), spec), spec)


def _cast(v: float, spec: str) -> Any:
    return round(v) if spec in ("d", ",") else float(v)


def json_value(text: str) -> str:
    """The value that ``{json}`text``` shows."""
    parts = text.split()
    if len(parts) not in (2, 3):
        raise ResultError(f"{text!r}: expected FILE KEY [FORMAT]")
    file, key, *spec = parts
    path = DOCS / file
    if not path.exists():
        raise ResultError(f"{file} does not exist under docs/")
    value: Any = json.loads(path.read_text())
    for part in key.split("."):
        if part == "len":
            value = len(value)
        elif part.startswith("count:") and isinstance(value, list):  # items whose field is true
            value = sum(1 for item in value if isinstance(item, dict) and item.get(part[len("count:") :]))
        elif isinstance(value, list) and part.lstrip("-").isdigit() and -len(value) <= int(part) < len(value):
            value = value[int(part)]
        elif isinstance(value, dict) and part in value:
            value = value[part]
        else:
            raise ResultError(f"{file} has no {key!r} (no {part!r} at that level)")
    return format(value, spec[0]) if spec else str(value)


# ------------------------------------------------------------------------------------------------ README
def readme_results() -> str:
    """The README's results paragraph, every figure read from the reports."""
    r = result
    return textwrap.fill(
        f"On experiment 2 the minimum over {r('exp2 sacd_explore seeds')} seeds of `sacd_explore` is "
        f"{r('exp2 sacd_explore easy min')} / {r('exp2 sacd_explore intermediate min')} / "
        f"{r('exp2 sacd_explore hard min')} / {r('exp2 sacd_explore extreme min')} greedy success on easy / "
        f"intermediate / hard / extreme, and its weakest seed bridges {r('exp2 sacd_explore bridged min')} of the "
        f"19 gaps (the widest, gap {r('exp2 sacd_explore widest min')}); `sacd_demos_1_10` scores "
        f"{r('exp2 sacd_demos_1_10 extreme max')} on extreme at best over its {r('exp2 sacd_demos_1_10 seeds')} "
        f"seeds. On experiment 1 (gaps 1-5), centralised SACD at the paper's budget has greedy easy / hard "
        f"{r('exp1 sacd easy min')} / {r('exp1 sacd hard min')} at the minimum over its "
        f"{r('exp1 sacd seeds')} seeds, and one distilled decentralised policy for both arms "
        f"{r('exp1 distilled easy min')} / {r('exp1 distilled hard min')}.",
        width=115,
    )


def check_readme(readme: Path = README) -> str | None:
    """None when the README's results block is what :func:`readme_results` writes, else what is wrong."""
    text = readme.read_text()
    if BEGIN not in text or END not in text:
        return f"{readme.name} has no {BEGIN} ... {END} block"
    block = text.split(BEGIN, 1)[1].split(END, 1)[0].strip()
    if block != readme_results():
        return (
            f"{readme.name}'s results block differs from the reports; rewrite it with "
            "python docs/_ext/span_results.py --readme"
        )
    return None


def write_readme(readme: Path = README) -> None:
    head, rest = readme.read_text().split(BEGIN, 1)
    tail = rest.split(END, 1)[1]
    readme.write_text(f"{head}{BEGIN}\n{readme_results()}\n{END}{tail}")


# ------------------------------------------------------------------------------------------------ Sphinx
def _role(render):
    def role(name, rawtext, text, lineno, inliner, options=None, content=None):
        from docutils import nodes

        try:
            return [nodes.Text(render(text))], []
        except (KeyError, TypeError, ValueError) as exc:  # ResultError is a ValueError
            msg = inliner.reporter.warning(f"{{{name}}}`{text}`: {exc}", line=lineno)
            return [inliner.problematic(rawtext, rawtext, msg)], [msg]

    return role


def _on_builder_inited(app) -> None:
    from sphinx.util import logging

    problem = check_readme()
    if problem:
        logging.getLogger(__name__).warning(problem)


def setup(app):
    app.add_role("result", _role(result))
    app.add_role("json", _role(json_value))
    app.connect("builder-inited", _on_builder_inited)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}


if __name__ == "__main__":
    if sys.argv[1:] != ["--readme"]:
        raise SystemExit("usage: python docs/_ext/span_results.py --readme")
    write_readme()
    print(f"rewrote the results block of {README}")
