"""
The exact planner
=================

:func:`sb3_span.envs.planner.plan` searches the assembly sequences of an environment for the design with the
**fewest blocks**, under exactly the env's rules (alternating arms, every release checked, the success test),
and breaks ties by the largest stability margin. Here it plans gaps 1, 2 and 5 of ``Span-v0`` (each result
records its wall time). See :doc:`/planner` for how it works.
"""

import os

import gymnasium as gym
import matplotlib.pyplot as plt

import sb3_span  # noqa: F401  (registers the env ids)
from sb3_span.envs.assembly import Assembly
from sb3_span.envs.planner import plan
from sb3_span.envs.render import render_assembly

FAST = os.environ.get("SB3_SPAN_DOCS_FAST") == "1"


def trim(rgb):
    """Cut the empty rows above the structure (the grid has 10 rows; these designs use 4)."""
    ink = (rgb < 200).any(axis=(1, 2))  # the grid lines are light; blocks, bases and text are dark
    return rgb[max(int(ink.argmax()) - 10, 0) :]


GAPS = (1, 2) if FAST else (1, 2, 5)

results = {}
for gap in GAPS:
    results[gap] = plan("Span-v0", gap, time_limit=60)
    print(results[gap].summary())

# %%
# ``proven`` means that no design with fewer blocks exists; ``nodes`` and ``lp_calls`` count the search states
# and the stability LPs it solved. ``result.structure`` is the final structure in the checker's JSON form, and
# :meth:`~sb3_span.envs.assembly.Assembly.from_export` turns it back into an assembly to draw, here with its
# contact forces.

fig, axes = plt.subplots(len(GAPS), 1, figsize=(8, 2.9 * len(GAPS)), squeeze=False)
for ax, (gap, result) in zip(axes[:, 0], results.items(), strict=True):
    asm = Assembly.from_export(result.structure)
    ax.imshow(trim(render_assembly(asm, forces=True, dpi=70)))
    ax.set_title(f"gap {gap}: {result.n_blocks} blocks, margin {result.margin:.3f}", fontsize=10)
    ax.axis("off")
fig.tight_layout()

# %%
# Replaying a plan in the environment
# -----------------------------------
# ``result.actions`` are the centralised env's action numbers, so the plan is also a scripted policy. With
# ``invalid_action="raise"`` any disagreement between planner and env would raise.

gap = GAPS[-1]
env = gym.make("Span-v0", invalid_action="raise")
env.reset(seed=0, options={"gap": gap})
frames = []
for action in results[gap].actions:
    print(env.unwrapped.describe_action(action))
    obs, reward, terminated, truncated, info = env.step(action)
    frames.append(trim(render_assembly(env.unwrapped.task.asm, dpi=60)))  # env.render() adds a title
print(f"termination: {info['termination']}, reward of the last step {reward:+.2f}, margin {info['margin']:.3f}")

fig, axes = plt.subplots(1, len(frames), figsize=(2.8 * len(frames), 1.9))
for i, (ax, frame) in enumerate(zip(axes, frames, strict=True)):
    ax.imshow(frame)
    ax.set_title(f"step {i}", fontsize=9)
    ax.axis("off")
fig.tight_layout()
