"""Measurements, the LP cross-check, the report's notes and the output files of a fabrication run.

Displacement and rotation of every placed block are measured against its
designed pose. A state *stood* when no block moved more than the design's
displacement limit (:meth:`FabricationSettings.displacement_limit`: 3 mm, or
1/125 of the design's length when that is more) or turned more than
``rotation_tol`` (default 0.02 rad): above the engine's creep at dt 1/1000 s and
100 iterations (0.2-0.5 mm in 40 s) and the sag of a long arch closing the
0.2 mm settling clearance of each joint, far below what a falling block travels.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import imageio.v2 as imageio
import numpy as np

from sb3_span.envs.fabrication.design import Design
from sb3_span.envs.fabrication.ik import orientation_error
from sb3_span.envs.fabrication.suction import rotation_error
from sb3_span.envs.polygons import check_structure

LPCheck = Callable[[Mapping[str, Any]], Any]


def measure(
    sim: Any, bodies: Mapping[int, int], targets: Mapping[int, tuple], displacement_tol: float, rotation_tol: float
) -> dict[str, Any]:
    """Per-block displacement (m) and rotation (rad) from the designed poses, and the verdict.

    The verdict ``stood`` uses the whole rotation and displacement. Both are also split into their in-plane
    part (rotation about the prism axis, world y, and displacement in the x-z build plane: what the 2-D design
    and the LP describe) and their out-of-plane part (tilting or spinning about an axis in the build plane,
    sliding along y), with a verdict each: ``stood_in_plane`` is the LP's question, ``out_of_plane_ok`` the
    third dimension the LP has no variable for (a build can stand in-plane and twist out of it).
    """
    disp, rot, in_plane, out_plane, disp_in, disp_out = [], [], [], [], [], []
    for order in sorted(bodies):
        pos, orn = sim.getBasePositionAndOrientation(bodies[order])
        tpos, torn = targets[order]
        delta = np.subtract(pos, tpos)
        disp.append(float(np.linalg.norm(delta)))
        disp_in.append(float(np.hypot(delta[0], delta[2])))
        disp_out.append(abs(float(delta[1])))
        rot.append(orientation_error(orn, torn))
        vec = rotation_error(torn, orn)
        in_plane.append(abs(float(vec[1])))
        out_plane.append(float(np.hypot(vec[0], vec[2])))
    max_d, max_r = max(disp, default=0.0), max(rot, default=0.0)
    max_in_r, max_out_r = max(in_plane, default=0.0), max(out_plane, default=0.0)
    max_in_d, max_out_d = max(disp_in, default=0.0), max(disp_out, default=0.0)
    return {
        "orders": sorted(bodies),
        "displacement_m": [round(d, 6) for d in disp],
        "rotation_rad": [round(r, 6) for r in rot],
        "max_displacement_m": round(max_d, 6),
        "max_rotation_rad": round(max_r, 6),
        "max_in_plane_rotation_rad": round(max_in_r, 6),
        "max_out_of_plane_rotation_rad": round(max_out_r, 6),
        "max_in_plane_displacement_m": round(max_in_d, 6),
        "max_out_of_plane_displacement_m": round(max_out_d, 6),
        "stood": bool(max_d <= displacement_tol and max_r <= rotation_tol),
        "stood_in_plane": bool(max_in_d <= displacement_tol and max_in_r <= rotation_tol),
        "out_of_plane_ok": bool(max_out_d <= displacement_tol and max_out_r <= rotation_tol),
    }


def default_lp_check() -> LPCheck:
    """The simulator's stability LP on the structure JSON (:func:`sb3_span.envs.polygons.check_structure`)."""
    return check_structure


def lp_verdict(structure: Mapping[str, Any], lp_check: LPCheck | None) -> tuple[bool | None, str | None]:
    """(stable, error): the LP's boolean verdict, or None with the reason when unavailable."""
    if lp_check is None:
        return None, "no LP check was requested"
    try:
        result = lp_check(dict(structure))
    except Exception as exc:  # the LP is a cross-check: its failure must not lose the physics report
        return None, f"LP check raised {type(exc).__name__}: {exc}"
    stable = result.get("stable") if isinstance(result, Mapping) else getattr(result, "stable", result)
    if isinstance(stable, (bool, np.bool_)):
        return bool(stable), None
    return None, f"LP check returned no boolean 'stable' (got {stable!r})"


def report_notes(steps: list[dict[str, Any]], design: Design, reproducible: bool) -> list[str]:
    """The report's ``notes``: plain-language remarks on how the physics relates to the LP (holds, held marks)."""
    notes = []
    if not reproducible:
        notes.append(
            "OMPL seeds its generator once per process, and an earlier build of this process used it: "
            "this build's paths do not follow its seed alone (build each seed in its own process, as "
            "sb3-span-fabricate and repeat_builds do, or use planner='rrt')"
        )
    held = [b.order for b in design.blocks if b.support == "held"]
    if held:
        notes.append(
            f"the JSON marks blocks {held} as held; both arms let go at the end, so lp_stable is the "
            "LP verdict of the released structure"
        )
    if any((st.get("press") or {}).get("applied") for st in steps):
        notes.append(
            "hold='press': before each release the other arm took up the LP's hold, a force at its "
            "block's centroid, as the LP models holds. A stiff position hold (hold='rigid') pushes "
            "only on a block that moves into it, so a state that relies on the holding arm's push "
            "falls with it (docs/fabrication.md, 'Why the holding arm presses')"
        )
    for st in steps:
        p = st.get("press")
        if not p or "force_N" not in p:
            continue
        f = p["force_N"]
        hold = (
            f"F = ({f[0]:+.2f}, {f[2]:+.2f}) N (x, z; block weight {p['block_weight_N']:.2f} N), the "
            f"smallest hold the LP needs for the state after the release (at mu = {p['lp_mu']})"
        )
        head = f"step {st['step']}: before arm {st['arm']} let go of block {st['released']}, "
        if p["applied"]:
            what = head + f"arm {p['arm']} took up the LP's hold on block {p['order']}: {hold}"
            if not st.get("stood"):
                what += (
                    "; the step did not stand although the arm applied the LP's hold: a disagreement "
                    "between the physics and the LP"
                )
        else:
            what = (
                head + f"the LP needs a hold on block {p['order']} from arm {p['arm']} of {hold}; with "
                "hold='rigid' the arm holds a position instead"
            )
            if not st.get("stood"):
                what += (
                    "; the step did not stand although the LP says this state stands. A position hold "
                    "pushes only on a block that moves into it, and this state needs the push: the "
                    "difference is the hold model, not the LP (use hold='press')"
                )
        notes.append(what)
    return notes


def write_json(report: Mapping[str, Any], path: str | Path) -> Path:
    """Write the report as indented JSON."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=2) + "\n")
    return out


def write_gif(frames: Sequence[np.ndarray], path: str | Path, fps: float = 8.0) -> Path:
    """Save frames as an animated GIF (imageio)."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    imageio.mimsave(out, [np.asarray(f, dtype=np.uint8) for f in frames], duration=1.0 / fps, loop=0)
    return out


def write_pngs(frames: Sequence[np.ndarray], directory: str | Path) -> list[Path]:
    """Save frames as ``frame_0000.png`` ... in ``directory``."""
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for i, f in enumerate(frames):
        paths.append(out / f"frame_{i:04d}.png")
        imageio.imwrite(paths[-1], np.asarray(f, dtype=np.uint8))
    return paths
