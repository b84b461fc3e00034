"""
6. A span that carries a person
===============================

The stability LP checks a structure under its own weight; a bridge must also carry the people who walk on it.
Here we take the exact planner's fewest-block design of gap 6 of ``SpanHourglass-v0``, check it with and without a
person standing on it (a vertical point load, in units of one lattice triangle's weight, like the block weights),
find where it fails and by how much it could be loaded, and then let the planner find the fewest blocks that carry
the person everywhere along the span (``live_load``, see :doc:`/live_loads`). The design and the numbers below
are computed when the docs are built.
"""

import gymnasium as gym
import matplotlib.pyplot as plt

import sb3_span  # noqa: F401  (registers the ids)
from sb3_span.envs.assembly import Assembly
from sb3_span.envs.live_load import top_positions
from sb3_span.envs.planner import plan
from sb3_span.envs.polygons import check_structure
from sb3_span.envs.render import render_assembly

PERSON = 1.0  # triangle weights

# %%
# The empty span
# --------------
# The planner's fewest-block design of gap 6, replayed in the env: it stands once both arms let go.

actions = plan("SpanHourglass-v0", 6, time_limit=60).actions
env = gym.make("SpanHourglass-v0")
env.reset(options={"gap": 6})
for a in actions:
    _, _, terminated, _, info = env.step(a)
design = info["final_structure"]
n_empty = info["n_blocks"]
print(info["termination"], "with", n_empty, "blocks;", check_structure(design))

# %%
# A person on it
# --------------
# The top of the span offers these standing points (the exposed upward sides between the bases). We put the
# person on each in turn: a load ``(0, -1)`` at that point of that block, in the structure's JSON
# (``"loads"``), and ask the checker, with ``--margin``'s load margin: how many times the load it carries.

asm = Assembly.from_export(design)
for piece, point in top_positions(asm):
    index = next(i for i, b in enumerate(design["blocks"]) if b.get("order") == piece - 2)
    loaded = {**design, "loads": [{"block": index, "point": list(point), "force": [0.0, -PERSON]}]}
    verdict = check_structure(loaded, margin=True)
    print(f"block {piece - 2} at x = {point[0]:5.2f}: stable {verdict['stable']!s:5}  load margin {verdict['load_margin']}")

# %%
# The env with the requirement
# ----------------------------
# ``live_load=dict(force=F)`` makes the env try every one of those load cases when a span would succeed: this
# design now ends as ``"overloaded"``, and ``info["overloaded_at"]`` names the first case that failed.

loaded_env = gym.make("SpanHourglass-v0", live_load={"force": PERSON})
loaded_env.reset(options={"gap": 6})
for a in actions:
    _, reward, _, _, info = loaded_env.step(a)
print(info["termination"], info["overloaded_at"], f"reward {reward:.2f}")

# %%
# A design that carries the person
# --------------------------------
# The planner takes the same keyword: it searches for the fewest blocks whose span carries the load at every
# top point.

carrying = plan("SpanHourglass-v0", 6, time_limit=60, live_load={"force": PERSON})
print(f"{carrying.n_blocks} blocks (proven: {carrying.optimal}) instead of {n_empty}")

fig, axes = plt.subplots(1, 2, figsize=(10, 3))
for ax, (title, structure) in zip(
    axes,
    [
        (f"empty span: {n_empty} blocks, falls under the person", design),
        (f"carries the person: {carrying.n_blocks} blocks", carrying.structure),
    ],
    strict=True,
):
    ax.imshow(render_assembly(Assembly.from_export(structure), title=title, dpi=60))
    ax.axis("off")
fig.tight_layout()
