"""Robotic fabrication in pybullet: two ABB GoFa CRB 15000 arms pick, place and hold a designed structure.

The cell builds a structure JSON (the simulator's export) block by block with
the env's hold protocol, runs the physics between steps and reports per-step
displacements, whether the structure stood, and the LP's verdict for
comparison. pybullet (and the optional ompl) are imported only when a cell is
built, so importing this package is cheap. Its module names say their job, apart from the simulator's
(``design`` is the structure JSON read as a build spec, ``path_planner`` plans joint paths, ``prisms`` builds
pybullet bodies, ``fabricator`` runs a build). Entry points: :func:`fabricate`,
:class:`Fabricator`, the CLI ``sb3-span-fabricate`` (``python -m
sb3_span.envs.fabrication``). See ``docs/fabrication.md``.
"""

from __future__ import annotations

import importlib
from typing import Any

_LAZY = {
    "fabricate": "fabricator",
    "Fabricator": "fabricator",
    "FabricationSettings": "settings",
    "Cell": "cell",
    "CellConfig": "cell",
    "gofa_urdf": "robot",
    "write_urdf": "robot",
    "IKSolver": "ik",
    "CollisionChecker": "collision",
    "RRTConnect": "path_planner",
    "plan_path": "path_planner",
    "JointPath": "path_planner",
    "PlanningError": "path_planner",
    "Suction": "suction",
    "lp_hold_force": "holds",
    "HoldForce": "holds",
    "load_design": "design",
    "parse_design": "design",
    "Design": "design",
    "repeat_builds": "repeats",
    "seed_ompl": "path_planner",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
