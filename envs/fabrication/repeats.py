"""Seeded, repeated builds of one design: each seed in a fresh process, and the standing rate over them.

A physics verdict is a rate, not one run. A build is reproducible by its seed only as the first build of
its process (OMPL seeds its generator once per process; pybullet starts clean), so every seed is built in a
process of its own (``spawn``), one at a time: the same seed always gives the same report.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from sb3_span.envs.fabrication.cell import CellConfig
from sb3_span.envs.fabrication.fabricator import fabricate
from sb3_span.envs.fabrication.settings import FabricationSettings


def _build_one(args: tuple[Any, CellConfig, FabricationSettings]) -> dict[str, Any]:
    structure, cfg, settings = args
    return fabricate(structure, cell_config=cfg, settings=settings)


def repeat_builds(
    structure: Mapping[str, Any] | str | Path,
    seeds: Sequence[int],
    cell_config: CellConfig | None = None,
    settings: FabricationSettings | None = None,
    on_build: Callable[[int, dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Build ``structure`` once per seed, each in a fresh process; :return: the summary with every report.

    ``{"seeds", "stood" (per seed), "completed" (per seed), "standing_rate" (stood / builds), "lp_stable",
    "runs" (the reports)}``. ``on_build(seed, report)`` is called after each build (progress).
    """
    if not seeds or any(isinstance(s, bool) or not isinstance(s, int) or s < 0 for s in seeds):
        raise ValueError(f"seeds {list(seeds)!r} are not allowed; allowed: one or more integers >= 0")
    if isinstance(structure, (str, Path)):
        structure = str(structure)
    cfg, base = cell_config or CellConfig(), settings or FabricationSettings()
    runs = []
    context = multiprocessing.get_context("spawn")
    for seed in seeds:
        with context.Pool(processes=1, maxtasksperchild=1) as pool:  # a fresh process per build
            report = pool.apply(_build_one, ((structure, cfg, replace(base, seed=int(seed))),))
        runs.append(report)
        if on_build is not None:
            on_build(int(seed), report)
    stood = [bool(r["final_stood"]) for r in runs]
    return {
        "seeds": [int(s) for s in seeds],
        "stood": stood,
        "completed": [bool(r["completed"]) for r in runs],
        "standing_rate": sum(stood) / len(stood),
        "lp_stable": runs[0]["lp_stable"],
        "runs": runs,
    }
