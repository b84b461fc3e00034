"""
5. Fabricate a design in pybullet
=================================

A design is only useful if robots can build it. :mod:`sb3_span.envs.fabrication` builds a structure JSON (the
simulator's export, the format of ``sb3-span-check``) with two simulated ABB GoFa arms with suction cups:
each arm picks its blocks in the design's order, places them and holds them as the environment's protocol says,
the physics runs between the steps, and the report says whether every step and the finished structure stood,
next to the stability LP's verdict. Here we build a shipped arch, then a fewest-block design from the
:doc:`exact planner </planner>`, and finally a cantilever that must fall. See :doc:`/fabrication` for the cell,
the robot model and every report field.

In the fast docs build (``SB3_SPAN_DOCS_FAST=1``) the physics pauses are shortened (settle 0.3 s after a
release, hold 0.2 s, 1 s at the end, faster joints); otherwise the package defaults are used (1 s, 0.5 s, 3 s).
"""

import json
import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.patches import Polygon

import sb3_span.envs.fabrication as fabrication
from sb3_span.envs.fabrication import FabricationSettings, Fabricator
from sb3_span.envs.polygons import check_structure
from sb3_span.envs.render import ARM_COLOURS, GROUND_COLOUR

FAST = os.environ.get("SB3_SPAN_DOCS_FAST") == "1"

DATA = Path(fabrication.__file__).parent / "data"
# the 5-hexagon arch over gap 5 when the package ships it, else the small example arch
DESIGN = DATA / "arch_gap5.json" if (DATA / "arch_gap5.json").exists() else DATA / "example_arch.json"
design = json.loads(DESIGN.read_text())
print(f"{DESIGN.name}: {len(design['blocks'])} pieces, mu = {design['mu']}, kernel = {design.get('kernel')}")


def draw_design(ax, structure, title):
    """The structure JSON in the plane: ground pieces grey, blocks in their arm's colour with their order."""
    for block in structure["blocks"]:
        vertices = np.array(block["vertices"], dtype=float)
        if block["support"] == "ground":
            ax.add_patch(Polygon(vertices, fc=GROUND_COLOUR, ec="k", lw=0.6))
            continue
        held = block["support"] == "held"
        ax.add_patch(
            Polygon(vertices, fc=ARM_COLOURS[block["arm"]], ec="k", lw=2 if held else 0.8, hatch="//" if held else None)
        )
        centre = vertices.mean(axis=0)
        ax.text(*centre, str(block["order"]), ha="center", va="center", fontsize=9)
    ax.autoscale_view()
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title(title, fontsize=10)


verdict = check_structure(design)
fig, ax = plt.subplots(figsize=(5, 2.2))
draw_design(ax, design, f"{DESIGN.name}: the LP says {'stable' if verdict['stable'] else 'unstable'}")
fig.tight_layout()

# %%
# Building it
# -----------
# :class:`~sb3_span.envs.fabrication.Fabricator` runs the cell; ``record=True`` keeps RGB frames from
# pybullet's headless tiny renderer (one after every step, at the end, and one every ``frame_every`` executed
# path states). :func:`~sb3_span.envs.fabrication.fabricate` does the same and writes the report, a GIF and PNG
# frames to files (it is what ``sb3-span-fabricate`` calls). We use our own RRT-Connect (``planner="rrt"``),
# which is seeded, so the run repeats exactly; ``"auto"`` would take OMPL when it is installed.

pauses = dict(settle_s=0.3, hold_s=0.2, final_s=1.0, joint_speed=4.0) if FAST else {}
settings = FabricationSettings(planner="rrt", seed=0, frame_every=30, image_size=(320, 240), **pauses)
fab = Fabricator(design, settings=settings, record=True)
report = fab.run()
print(
    f"{report['n_placed']}/{report['n_blocks']} blocks placed, completed: {report['completed']}, "
    f"final structure stood: {report['final_stood']}, LP: {report['lp_stable']}, "
    f"agrees with the LP: {report['agrees_with_lp']}"
)
print("stopped early:", report["error"])
print("physics:", report["physics"])
print(
    f"{report['simulated_s']} s simulated in {report['wall_s']} s of wall time "
    f"({report['seconds_per_block']} s per block); {report['frames']} frames"
)


def show_frames(frames, n=6, title=""):
    """n frames spread evenly over the run, the last one included, three per row."""
    picks = np.unique(np.linspace(0, len(frames) - 1, n).round().astype(int))
    nrows = int(np.ceil(len(picks) / 3))
    fig, axes = plt.subplots(nrows, 3, figsize=(10, 2.9 * nrows), squeeze=False)
    for ax in axes.flat:
        ax.axis("off")
    for ax, i in zip(axes.flat, picks, strict=False):
        ax.imshow(frames[i])
        ax.set_title(f"frame {i} of {len(frames)}", fontsize=9)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()


show_frames(fab.frames, title=f"{DESIGN.name}: pick, carry, slide in, hold, release")

# %%
# Arm 0 stands on the left of these pictures and builds with the orange blocks, arm 1 on the right with the
# blue ones; each picks its blocks from its own station on the table. The grey pedestals carry the ground
# pieces of the design.

# %%
# The per-step table
# ------------------
# One row per placed block: the arm that placed it, the block it let go first (``released``), the largest
# displacement of any placed block from its designed pose after that release had settled and after the new
# block had been held for ``hold_s``, the force of each holding suction cup, and whether the step stood (no block
# moved more than 3 mm or turned more than 0.02 rad).


def step_table(report):
    rows = []
    for st in report["steps"]:
        after_release = st.get("after_release")
        after_hold = st.get("after_hold")
        forces = {arm: float(np.linalg.norm(w["force_N"])) for arm, w in (st.get("hold_wrench") or {}).items()}
        rows.append(
            {
                "step": st["step"],
                "type": st["type"],
                "arm": st["arm"],
                "released": "-" if st["released"] is None else st["released"],
                "after release: max disp. (mm)": "-"
                if after_release is None
                else round(1000 * after_release["max_displacement_m"], 3),
                "after hold: max disp. (mm)": "-" if after_hold is None else round(1000 * after_hold["max_displacement_m"], 3),
                "hold |F| (N)": ", ".join(f"arm {a}: {f:.2f}" for a, f in sorted(forces.items())),
                "stood": st["stood"],
                "wall (s)": st["wall_s"],
            }
        )
    return pd.DataFrame(rows).set_index("step")


step_table(report)

# %%
# After the last step both arms let go and the structure settles alone for ``final_s``: that is the ``final``
# measurement. A lone block held by its cup needs exactly its weight, 0.195 kg x 9.81 = 1.91 N. The notes
# explain the *press* holds: before an arm lets go, the other arm pushes its block with the force that the LP
# needs for the state after the release (see :doc:`/fabrication`). The verdicts depend on the physics settings:
# the ones printed above are those of this build (``report["physics"]``), shortened in the fast build.

print(
    "final: max displacement",
    round(1000 * report["final"]["max_displacement_m"], 3),
    "mm, max rotation",
    report["final"]["max_rotation_rad"],
    "rad, stood:",
    report["final_stood"],
)
for note in report["notes"]:
    print("note:", note)

# %%
# A design from the planner
# -------------------------
# The :doc:`exact planner </planner>` returns the fewest-block design for a gap, under the env's rules, as a
# structure JSON (``result.structure``): the same path an agent's design takes (``sb3-span-enjoy`` writes one per
# episode). Gap 2 of ``Span-v0`` needs three hexagons, placed by arms 0, 1, 0. The ``released`` column shows
# the protocol: when arm 0 comes back for its second block, it first lets go of its first one while arm 1 still
# holds the block it placed.

from sb3_span.envs.planner import plan  # noqa: E402

result = plan("Span-v0", 2, time_limit=30)
print(result.summary())
planned = result.structure
fab = Fabricator(planned, settings=settings, record=True)
report = fab.run()
print(
    f"{report['n_placed']}/{report['n_blocks']} blocks placed, final structure stood: {report['final_stood']}, "
    f"LP: {report['lp_stable']}, agrees: {report['agrees_with_lp']}, {report['seconds_per_block']} s per block"
)

fig, ax = plt.subplots(figsize=(6, 1.8))
draw_design(ax, planned, "the planner's design for gap 2 (numbers: placement order; colours: arms)")
fig.tight_layout()
show_frames(fab.frames, title="Span-v0, gap 2, the planner's design")
step_table(report)

# %%
# A design that must fall
# -----------------------
# A hexagon whose centre lies half an edge beyond the end of its only base. Held by its cup it stays put; once
# the arm lets go, it tips over. The LP says so too, and the report shows the two verdicts agree.

from sb3_span.envs.fabrication.design import down_triangle, hexagon  # noqa: E402  (lattice helpers)

# the base: two ground triangles with their tops from x = -2.5 to -0.5; the hexagon: centred at x = 0
cantilever = {
    "mu": 0.7,
    "blocks": [
        {"vertices": down_triangle(-2.5), "support": "ground"},
        {"vertices": down_triangle(-1.5), "support": "ground"},
        {"vertices": hexagon(0.0, np.sqrt(3) / 2), "support": "free", "type": "hexagon", "order": 0, "arm": 1},
    ],
}

fab = Fabricator(cantilever, settings=settings, record=True)
report = fab.run()
print(
    f"step stood while held: {report['steps'][0]['stood']}; after the release: max displacement "
    f"{report['final']['max_displacement_m']:.3f} m, stood: {report['final_stood']}; LP: {report['lp_stable']}; "
    f"agrees: {report['agrees_with_lp']}"
)

fig, ax = plt.subplots(figsize=(3, 1.8))
draw_design(ax, cantilever, "a cantilever")
fig.tight_layout()
show_frames(fab.frames, n=4, title="the cantilever: held, then released")

# %%
# From the command line the same runs are
# ``sb3-span-fabricate envs/fabrication/data/example_arch.json --report out.json --gif out.gif``, and any
# structure that ``sb3-span-enjoy`` wrote (``gap<GG>_ep<E>.json``) can be passed the same way.
