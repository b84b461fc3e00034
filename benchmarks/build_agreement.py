"""The two-arm build mode of ``lp_vs_physics.py`` (issue #28 item 4): every listed design built by the GoFa cell
with seeds 0-2, each build in a fresh process, against the LP verdict of the design.

Designs (``--designs``, any of):

``planner``
    the exact planner's committed designs, ``docs/planner_results/Span-v0`` (gaps 1-7) and
    ``docs/planner_results/SpanHourglass-v0`` (gaps 1-19);
``agents``
    every design a shipped agent bridges in a committed report (``docs/experiments/**/results.json``: the greedy
    designs of each seed and, where the report has them, the search's), replayed in the report's env, each
    distinct structure once;
``random``
    ``--n`` random legal build sequences of ``lp_vs_physics.py`` (both verdicts).

Each (design, seed) is one line of the ``--builds`` JSON-lines file, appended as it finishes: a stopped run
goes on where it stopped (lines already there are not built again). ``--summary`` reads the file and prints the
agreement, and ``--markdown FILE`` writes the docs table from it: per design the LP verdict and, over its seeds,
how often it stood in the plane (the LP's question) and out of it. Target: at least 95 % of the LP-stable
designs stand in-plane on every seed, and the LP-unstable ones fall.

A build's *mode* is the 2-D agreement mode (``--planar``) or the free 3-D build, and the cell it was built in:
the prisms' depth (``--depth``) and the arm bases' distance from the build plane (``--keep-reach``: moved back
by half the extra depth, so that the arms grip a deeper block's faces at the distance they grip 5 cm faces).
Each mode has its own table.
"""

from __future__ import annotations

import json
import multiprocessing
import re
import time
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from sb3_span.envs.fabrication.cell import CellConfig

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PLANNER = (("Span-v0", range(1, 8)), ("SpanHourglass-v0", range(1, 20)))
SOURCES = ("planner", "agents", "random")
#: the cell the builds were made in when a line does not say: CellConfig's prism depth and arm distance
DEFAULT_DEPTH, DEFAULT_ARM_Y = CellConfig().depth, CellConfig().arm_y


class Mode(NamedTuple):
    """How a build was made: the 2-D agreement mode or the free 3-D build, in a cell of this depth and arm
    distance (m)."""

    planar: bool
    depth_m: float = DEFAULT_DEPTH
    arm_y_m: float = DEFAULT_ARM_Y

    def label(self) -> str:
        """The table's heading: the mode, and the cell where it is not the default one."""
        name = "2-D agreement mode (`--planar`)" if self.planar else "free 3-D build"
        if (self.depth_m, self.arm_y_m) == (DEFAULT_DEPTH, DEFAULT_ARM_Y):
            return name
        return f"{name}, prisms {self.depth_m:g} m deep, arm bases {self.arm_y_m:g} m from the build plane"


def mode_of(line: dict[str, Any]) -> Mode:
    """The mode of a results line (lines from before the cell was recorded: the default cell)."""
    return Mode(bool(line["planar"]), float(line.get("depth_m", DEFAULT_DEPTH)), float(line.get("arm_y_m", DEFAULT_ARM_Y)))


#: the prism depths (m) the build benchmarks take
DEPTH_RANGE = (0.0, 1.0)


def check_cell(depth: float | None = None, arm_y: float | None = None) -> None:
    """Refuse a prism depth outside (0, 1] m, or an arm distance the cell refuses (:class:`CellConfig`), by name."""
    if depth is not None and not DEPTH_RANGE[0] < depth <= DEPTH_RANGE[1]:
        raise ValueError(f"depth {depth} m is not allowed: allowed: a prism depth in (0, 1] m")
    if arm_y is not None:
        CellConfig(arm_y=arm_y)


def reach_arm_y(depth: float) -> float:
    """The arm bases' distance from the build plane at which they grip a ``depth`` m deep block's faces at the
    distance they grip the default prism's (``--keep-reach``)."""
    return round(DEFAULT_ARM_Y + (depth - DEFAULT_DEPTH) / 2, 6)


def planner_designs() -> Iterator[tuple[str, str, dict[str, Any]]]:
    """(name, source, structure) of every committed planner design of both envs."""
    for env_id, gaps in PLANNER:
        for gap in gaps:
            path = DOCS / "planner_results" / env_id / f"gap{gap:02d}.json"
            if path.exists():
                yield f"planner {env_id} gap {gap}", "planner", json.loads(path.read_text())


def _report_env(report: Path) -> tuple[str, dict[str, Any]]:
    from sb3_span.zoo.experiments import EXPERIMENTS

    name = report.relative_to(DOCS / "experiments").parts[0]
    exp = EXPERIMENTS[name]
    return exp.env_id, dict(exp.env_kwargs)


def agent_designs() -> Iterator[tuple[str, str, dict[str, Any]]]:
    """(name, source, structure) of every distinct design a shipped agent bridges in a committed report."""
    import gymnasium as gym

    import sb3_span  # noqa: F401  (registers the ids)
    from sb3_span.common.evaluation import replay_actions

    seen: set[str] = set()
    for report in sorted((DOCS / "experiments").rglob("results.json")):
        env_id, kwargs = _report_env(report)
        env = gym.make(env_id, **kwargs)
        label = report.parent.relative_to(DOCS / "experiments").as_posix()
        for row in json.loads(report.read_text()):
            for kind, designs in (("greedy", row.get("designs") or {}), ("search", row.get("search") or {})):
                for gap, design in sorted(designs.items(), key=lambda kv: int(kv[0])):
                    if not design.get("success"):
                        continue
                    structure = replay_actions(env, int(gap), design["actions"])["final_structure"]
                    key = json.dumps(structure, sort_keys=True)
                    if key in seen:
                        continue
                    seen.add(key)
                    yield f"{label} {row['setup']} seed {row['seed']} {kind} gap {gap}", "agents", structure
        env.close()


def random_designs(n: int, seed: int) -> Iterator[tuple[str, str, dict[str, Any]]]:
    """(name, source, structure) of ``n`` random legal build sequences (``lp_vs_physics.random_sequence``)."""
    from lp_vs_physics import random_sequence, random_task

    rng, task, made = np.random.default_rng(seed), random_task(), 0
    while made < n:
        structure = random_sequence(rng, task)
        if structure is not None:
            yield f"random {made:02d}", "random", structure
            made += 1


def designs(sources: list[str], n_random: int, seed: int) -> list[tuple[str, str, dict[str, Any]]]:
    """The designs of ``sources`` (see the module's docstring), in that order."""
    unknown = [s for s in sources if s not in SOURCES]
    if unknown:
        raise ValueError(f"--designs {unknown}: allowed: {', '.join(SOURCES)}")
    out: list[tuple[str, str, dict[str, Any]]] = []
    for source in sources:
        if source == "planner":
            out += list(planner_designs())
        elif source == "agents":
            out += list(agent_designs())
        else:
            out += list(random_designs(n_random, seed))
    return out


def _build(job: tuple[str, str, dict[str, Any], int, dict[str, Any]]) -> dict[str, Any]:
    """One build in this (fresh) process: the line of the results file."""
    from lp_vs_physics import lp_stable

    from sb3_span.envs.fabrication.fabricator import fabricate
    from sb3_span.envs.fabrication.settings import FabricationSettings

    name, source, structure, seed, settings = job
    settings = dict(settings)
    cell = CellConfig(**settings.pop("cell", {}))  # the cell's kwargs ride in the settings
    try:  # the exact verdict, before the build: a failed LP must not lose the build's line
        exact = lp_stable(structure, kernel=0.0)
    except (ValueError, RuntimeError):
        exact = None
    t0 = time.perf_counter()
    rep = fabricate(structure, cell_config=cell, settings=replace(FabricationSettings(**settings), seed=seed))
    final = rep["final"] or {}
    return {
        "design": name,
        "source": source,
        "seed": seed,
        "planar": settings.get("planar", False),
        "depth_m": cell.depth,
        "arm_y_m": cell.arm_y,
        "blocks": rep["n_blocks"],
        "placed": rep["n_placed"],
        "lp_stable": rep["lp_stable"],
        "lp_stable_without_kernel": exact,  # the exact verdict: contacts whole
        "completed": rep["completed"],
        "planning_failed": bool(rep["steps"]) and "error" in rep["steps"][-1],
        "stood": rep["final_stood"],
        "stood_in_plane": rep["final_stood_in_plane"],
        "out_of_plane_ok": rep["final_out_of_plane_ok"],
        "max_displacement_mm": round(1e3 * final.get("max_displacement_m", float("nan")), 3),
        "max_in_plane_rotation_rad": final.get("max_in_plane_rotation_rad"),
        "max_out_of_plane_rotation_rad": final.get("max_out_of_plane_rotation_rad"),
        "displacement_limit_mm": round(1e3 * rep["thresholds"]["displacement_m"], 3),
        "error": rep["error"],
        "wall_s": round(time.perf_counter() - t0, 1),
    }


def read_builds(path: Path) -> list[dict[str, Any]]:
    """The lines of a results file (none if it does not exist)."""
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def run_builds(
    path: Path, jobs_designs: list[tuple[str, str, dict[str, Any]]], seeds: list[int], settings: dict[str, Any], jobs: int
) -> None:
    """Build every (design, seed) not yet in ``path`` in this mode, ``jobs`` processes at a time, each build in a
    fresh one; ``settings``: FabricationSettings kwargs, and under ``"cell"`` CellConfig kwargs."""
    done = {(r["design"], r["seed"], mode_of(r)) for r in read_builds(path)}
    cell = settings.get("cell", {})
    mode = Mode(bool(settings.get("planar", False)), cell.get("depth", DEFAULT_DEPTH), cell.get("arm_y", DEFAULT_ARM_Y))
    todo = [(n, s, st, seed, settings) for n, s, st in jobs_designs for seed in seeds if (n, seed, mode) not in done]
    print(f"{len(todo)} builds to run ({len(done)} in {path} already), {jobs} at a time", flush=True)
    context = multiprocessing.get_context("spawn")
    with context.Pool(processes=jobs, maxtasksperchild=1) as pool, path.open("a") as out:
        for k, line in enumerate(pool.imap_unordered(_build, todo), 1):
            out.write(json.dumps(line) + "\n")
            out.flush()
            verdict = "stood in-plane" if line["stood_in_plane"] else "fell in-plane"
            print(f"[{k}/{len(todo)}] {line['design']} seed {line['seed']}: LP {line['lp_stable']}, {verdict}", flush=True)


def random_structures(rows: list[dict[str, Any]], names: set[str], n_random: int, seed: int) -> dict[str, dict[str, Any]]:
    """The random designs ``names`` made again from ``n_random`` and ``seed``, each checked against its lines'
    block count (another ``--seed`` or too small an ``--n`` would give other designs under the same names)."""
    blocks = {r["design"]: r["blocks"] for r in rows if r["design"] in names}
    out = {name: st for name, _, st in random_designs(n_random, seed) if name in names}
    for name in sorted(names):
        if name not in out:
            raise ValueError(f"{name!r} is not among --n {n_random} random designs: allowed: an --n past its number")
        n = sum(1 for b in out[name]["blocks"] if b.get("support") != "ground")
        if n != blocks[name]:
            raise ValueError(
                f"{name!r} of --seed {seed} has {n} blocks, its builds {blocks[name]}: use the --n and --seed of the builds"
            )
    return out


def fill_exact_verdicts(rows: list[dict[str, Any]], n_random: int, seed: int) -> list[dict[str, Any]]:
    """The lines, those of LP-unstable random designs written before builds recorded the exact verdict given it
    (:func:`random_structures`)."""
    from lp_vs_physics import lp_stable

    missing = {
        r["design"]
        for r in rows
        if r["source"] == "random" and r["lp_stable"] is False and "lp_stable_without_kernel" not in r
    }
    if not missing:
        return rows
    exact = {name: lp_stable(st, kernel=0.0) for name, st in random_structures(rows, missing, n_random, seed).items()}
    return [
        {**r, "lp_stable_without_kernel": exact[r["design"]]}
        if r["design"] in exact and "lp_stable_without_kernel" not in r
        else r
        for r in rows
    ]


def modes(rows: list[dict[str, Any]]) -> list[Mode]:
    """The modes of the lines, the 2-D agreement mode first, then by depth and arm distance."""
    return sorted({mode_of(r) for r in rows}, key=lambda m: (not m.planar, m.depth_m, m.arm_y_m))


def per_design(rows: list[dict[str, Any]], mode: Mode) -> list[dict[str, Any]]:
    """Per design of one mode: its LP verdict, seeds, and how many stood in-plane and out of plane."""
    by: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        if mode_of(r) == mode:
            by.setdefault(r["design"], []).append(r)
    out = []
    for name, runs in by.items():
        runs.sort(key=lambda r: r["seed"])
        built = [r for r in runs if not planning_failed(r)]
        out.append(
            {
                "design": name,
                "source": runs[0]["source"],
                "blocks": runs[0]["blocks"],
                "lp_stable": runs[0]["lp_stable"],
                "lp_stable_without_kernel": runs[0].get("lp_stable_without_kernel"),  # None: not recorded
                "seeds": [r["seed"] for r in runs],
                "in_plane": sum(bool(r["stood_in_plane"]) for r in runs),
                "out_of_plane": sum(bool(r["out_of_plane_ok"]) for r in runs),
                "stood": sum(bool(r["stood"]) for r in runs),
                "max_displacement_mm": max(r["max_displacement_mm"] for r in runs),
                "errors": sorted({r["error"] for r in runs if r["error"]}),
                "not_built": len(runs) - len(built),  # seeds the arms' planning failed on
                # over the seeds the cell built: how many stood in-plane / without a twist
                "in_plane_built": sum(bool(r["stood_in_plane"]) for r in built),
                "out_of_plane_built": sum(bool(r["out_of_plane_ok"]) for r in built),
            }
        )
    return out


def planning_failed(line: dict[str, Any]) -> bool:
    """Whether a build stopped because the arms' planning failed (no IK, no path, no reachable pose), not because
    a step did not stand: the cell could not build the design, which says nothing of the LP. Lines record it
    (``planning_failed``); older ones are told by their error, which names a step that did not stand otherwise."""
    if "planning_failed" in line:
        return bool(line["planning_failed"])
    return bool(line["error"]) and "did not stand" not in line["error"]


def agreement(designs_: list[dict[str, Any]]) -> dict[str, Any]:
    """Over the seeds the cell built: LP-stable designs that stood in-plane on every one, and LP-unstable ones
    that fell on every one. A design the arms' planning failed on for every seed (``not_built``) counts in neither;
    one it failed on for some seeds (``partly_built``) is judged on the others."""
    built = [d for d in designs_ if d["not_built"] < len(d["seeds"])]
    stable = [d for d in built if d["lp_stable"]]
    unstable = [d for d in built if d["lp_stable"] is False]
    ok_stable = [d for d in stable if d["in_plane_built"] == len(d["seeds"]) - d["not_built"]]
    ok_unstable = [d for d in unstable if d["in_plane_built"] == 0]
    stood_unstable = [d for d in unstable if d not in ok_unstable]
    return {
        "lp_stable": len(stable),
        "lp_stable_stood_in_plane_every_seed": len(ok_stable),
        # of those, the ones also without a twist out of the plane on every built seed
        "lp_stable_stood_out_of_plane_every_seed": sum(
            d["out_of_plane_built"] == len(d["seeds"]) - d["not_built"] for d in ok_stable
        ),
        "lp_unstable": len(unstable),
        "lp_unstable_fell_every_seed": len(ok_unstable),
        "rate_stable": len(ok_stable) / len(stable) if stable else float("nan"),
        "rate_unstable": len(ok_unstable) / len(unstable) if unstable else float("nan"),
        "misses": [d["design"] for d in stable if d not in ok_stable] + [d["design"] for d in stood_unstable],
        # of the LP-unstable designs that stood on a seed: stable with whole contacts (marginal), and not recorded
        "lp_unstable_stood_stable_without_kernel": sum(d.get("lp_stable_without_kernel") is True for d in stood_unstable),
        "lp_unstable_stood_exact_unknown": sum(d.get("lp_stable_without_kernel") is None for d in stood_unstable),
        "not_built": [d["design"] for d in designs_ if d not in built],
        "partly_built": [d["design"] for d in built if d["not_built"]],
    }


def _not_built(a: dict[str, Any]) -> str:
    n, part = len(a["not_built"]), len(a["partly_built"])
    if not n and not part:
        return "Every design was built on every seed."
    text = []
    if n:
        text.append(f"{n} design{'s were' if n > 1 else ' was'} built on no seed")
    if part:
        text.append(f"{part} on some seeds only (judged on those)")
    return (
        " and ".join(text) + ": the arms' planning failed (the errors column); the cell could not build them, which "
        "says nothing of the LP."
    )


def _marginal(a: dict[str, Any]) -> str:
    n_stood = a["lp_unstable"] - a["lp_unstable_fell_every_seed"]
    if not n_stood:
        return ""
    unknown = a["lp_unstable_stood_exact_unknown"]
    tail = f", {unknown} not recorded" if unknown else ""
    marginal = a["lp_unstable_stood_stable_without_kernel"]
    return f" (of the {n_stood} that stood, {marginal} stable with whole contacts, κ = 0{tail})"


def _picture_cell(design: str, pictures: dict[str, str]) -> str:
    return f"![{design}]({pictures[design]})" if design in pictures else ""


def _lp_cell(design: dict[str, Any]) -> str:
    # an LP-unstable design that the exact verdict (contacts whole, kernel 0) calls stable is a marginal one
    if design["lp_stable"]:
        return "stable"
    return "unstable (stable, κ = 0)" if design.get("lp_stable_without_kernel") else "unstable"


def picture_name(design: str) -> str:
    """The file name of a design's picture: its name with a dash for every run of other characters than letters,
    digits, ``_`` and ``.`` (agents' names hold slashes)."""
    return re.sub(r"[^A-Za-z0-9_.]+", "-", design) + ".png"


def markdown(rows: list[dict[str, Any]], pictures: dict[str, str] | None = None) -> str:
    """The docs' table per mode: the agreement, then every design with its standing counts over its seeds;
    ``pictures``: design -> the link of its picture (the misses' and the unbuilt ones'), in a last column."""
    pictures = pictures or {}
    lines: list[str] = []
    for mode in modes(rows):
        table = per_design(rows, mode)
        a = agreement(table)
        lines += [
            f"**{mode.label()}**: {a['lp_stable_stood_in_plane_every_seed']} of {a['lp_stable']} LP-stable designs stood "
            f"in-plane on every seed ({100 * a['rate_stable']:.1f} %), "
            f"{a['lp_stable_stood_out_of_plane_every_seed']} also out of the plane; "
            f"{a['lp_unstable_fell_every_seed']} of {a['lp_unstable']} LP-unstable designs fell on every seed"
            + _marginal(a)
            + ". "
            + _not_built(a),
            "",
            "| design | blocks | LP | seeds | stood in-plane | no twist out of plane | stood (both) | max displacement mm "
            "| errors | picture |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for d in table:
            n = len(d["seeds"])
            lines.append(
                f"| {d['design']} | {d['blocks']} | {_lp_cell(d)} | "
                f"{', '.join(map(str, d['seeds']))} | {d['in_plane']}/{n} | {d['out_of_plane']}/{n} | {d['stood']}/{n} | "
                f"{d['max_displacement_mm']:.2f} | {'; '.join(d['errors'])} | {_picture_cell(d['design'], pictures)} |"
            )
        lines.append("")
    if lines:
        lines += [
            "LP: the stability LP's verdict of the released design, with its safety kernel (κ = 0.2 of every contact "
            "side removed); *stable, κ = 0*: stable with every contact side whole, as pybullet's contacts are.",
            "",
        ]
    return "\n".join(lines)
