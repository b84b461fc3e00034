"""
4. Two decentralised arms
=========================

In the paper's decentralised setup each arm is its own agent and both act **at the same time**
(:doc:`/envs/parallel`). Here a scripted pair bridges a gap of 2 by placing two blocks simultaneously and then
closing the bridge, and a pair of random agents, which only respect the action masks, shows the failure that
only this setup has: a **collision**, both arms placing a block on the same cells.
"""

import os
from collections import Counter

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Polygon

from sb3_span.envs import lattice, span_parallel_v0
from sb3_span.envs.render import ARM_COLOURS, GROUND_COLOUR

FAST = os.environ.get("SB3_SPAN_DOCS_FAST") == "1"

# 6 rows instead of the default 10 keep the pictures compact; nothing here builds higher
env = span_parallel_v0.parallel_env(render_mode="rgb_array", n_rows=6)
observations, infos = env.reset(seed=0, options={"gap": 2})
print("agents:", env.agents)
print("action space:", env.action_space("arm_0"), "- action", env.keep_holding, "is 'keep holding'")

# %%
# Writing actions
# ---------------
# An agent's action is the centralised placement encoding without the arm axis: ``(slot, block_type, k, i_sup,
# i_new)`` means "put side ``i_new`` of orientation ``k`` of a new block against side ``i_sup`` of orientation
# ``(k + 3) % 6`` of the piece in ``slot``" (slot 0 = left base, 1 = right base, 2 + j = the j-th block).
# ``env.task.placement`` tells where a legal action puts its block.

task = env.task


def placement(slot, k, i_sup, i_new=0, block_type=0):
    return int(np.ravel_multi_index((slot, block_type, k, i_sup, i_new), task.sub_shape))


# a hexagon's bottom side (k0) on the top sides (k3) of the bases: side 0 of the left base, side 5 of the right
left, right = placement(slot=0, k=0, i_sup=0), placement(slot=1, k=0, i_sup=5)
print("arm 0 ->", task.placement(left), " arm 1 ->", task.placement(right), "  (block type, offset)")

# %%
# A scripted pair
# ---------------
# Step 1: both arms place at once, one hexagon on each base. Nobody held anything, so nothing is released.
# Step 2: arm 0 lets go of its block and places the keystone on the upper-right side (k1) of its first block,
# touching the right arm's block; arm 1 keeps holding. The release is checked with arm 1 still holding, and the
# bridge then stands with both arms released: success.

frames, titles = [env.render()], ["reset: gap 2"]
observations, rewards, terminations, truncations, infos = env.step({"arm_0": left, "arm_1": right})
print("step 1 rewards:", rewards, infos["arm_0"]["termination"])
frames.append(env.render())
titles.append("step 1: both arms place")

keystone = placement(slot=2, k=4, i_sup=0)  # side k4 of the new block against side k1 of block 0
print("keystone ->", task.placement(keystone))
observations, rewards, terminations, truncations, infos = env.step({"arm_0": keystone, "arm_1": env.keep_holding})
print("step 2 rewards:", rewards, infos["arm_0"])
frames.append(env.render())
titles.append("step 2: arm 0 closes, arm 1 keeps holding")

fig, axes = plt.subplots(1, 3, figsize=(12, 2.2))
for ax, frame, title in zip(axes, frames, titles, strict=True):
    ax.imshow(frame)
    ax.set_title(title, fontsize=9)
    ax.axis("off")
fig.tight_layout()

# %%
# Both agents receive the same team reward. Step 1: two placements at -0.2, one contact side each (+0.05), and
# the two sides came closer (+0.4). Step 2 adds the success bonus and charges arm 1 ``keep_holding`` (-0.1).
# After the episode ``env.agents`` is empty.
print("agents left:", env.agents)

# %%
# Two random agents
# -----------------
# Each agent now samples uniformly among its legal actions (placements and keep holding). Both see the same
# mask, so nothing stops them from choosing overlapping placements, and they often do.

rng = np.random.default_rng(0)
n_episodes = 30 if FAST else 100
outcomes = Counter()
collision = None
for episode in range(n_episodes):
    observations, infos = env.reset(seed=episode)
    while env.agents:
        actions = {agent: int(rng.choice(np.flatnonzero(observations[agent]["action_mask"]))) for agent in env.agents}
        observations, rewards, terminations, truncations, infos = env.step(actions)
    termination = infos["arm_0"]["termination"]
    outcomes[termination] += 1
    if termination == "collision" and collision is None:
        # keep the pieces (the env reuses its assembly for the next episode of the same gap)
        # nothing was placed: ask now where the two actions would have put their blocks, and keep the pieces
        # (the env reuses its assembly for the next episode with the same gap)
        wanted = {agent: task.placement(action) for agent, action in actions.items()}
        collision = (episode, infos["arm_0"]["gap"], dict(actions), list(env.task.asm.structure.pieces))
print(f"{n_episodes} random episodes:", dict(outcomes))

plt.figure(figsize=(5, 2.6))
names = sorted(outcomes)
plt.bar(names, [outcomes[n] for n in names], color="#4e79a7")
plt.ylabel("episodes")
plt.title(f"how {n_episodes} random masked episodes end", fontsize=10)
plt.tight_layout()

# %%
# The first collision
# -------------------
# A collision ends the episode before either block is placed, so the environment's frame shows the structure
# *before* the step. We draw the blocks the two arms wanted to place on top of it (dashed outlines): they share
# cells (random agents often pick the very same placement, as here).

episode, gap, actions, pieces = collision
print(f"episode {episode} (gap {gap}): arm_0 chose {actions['arm_0']}, arm_1 chose {actions['arm_1']}")
fig, ax = plt.subplots(figsize=(8, 3.2))
for piece in pieces:
    if piece.is_ground:  # a base's triangles touch at vertices only: draw them one by one
        for cell in piece.cells:
            tri = lattice.to_real(np.array(lattice.cell_vertices(*map(int, cell)), dtype=float))
            ax.add_patch(Polygon(tri, fc=GROUND_COLOUR, ec="k", lw=0.6))
    else:
        ax.add_patch(Polygon(piece.boundary_real(), fc=ARM_COLOURS[piece.arm], ec="k", lw=0.8))
        centre = piece.centroid()
        ax.text(centre[0], centre[1], str(piece.order), ha="center", va="center", fontsize=8)
for arm, agent in enumerate(("arm_0", "arm_1")):
    block_type, offset = wanted[agent]
    outline = np.array(task.shapes[block_type].boundary(), dtype=float) + np.array(offset, dtype=float)
    ax.add_patch(
        Polygon(
            lattice.to_real(outline),
            fill=False,
            ec=ARM_COLOURS[arm],
            lw=3 - arm,
            ls="--",
            label=f"{agent} wants offset {offset}",
        )
    )
ax.autoscale_view()
ax.set_aspect("equal")
ax.axis("off")
ax.legend(loc="upper left", fontsize=8)
ax.set_title("collision: both arms choose overlapping placements", fontsize=10)
fig.tight_layout()

# %%
# In the paper, decentralised agents trained with SAC learned to avoid collisions (each specialised in places
# the other did not use) and solved the easy gaps, but did not learn to coordinate the hand-over that wider gaps
# need; see :doc:`/reproducing`.
