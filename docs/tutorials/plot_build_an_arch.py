"""
1. Build an arch by hand
========================

Two arms build a five-hexagon arch over a gap of 3 triangles, with no scaffold: while the arch is open, each
arm holds the block it placed last and lets go only when it places its next one. We use the construction layer
directly, :class:`sb3_span.envs.assembly.Assembly` (the environments play the same moves through relative
actions), check every release with the stability LP, draw the contact forces of the finished arch, show what
happens when the wrong arm lets go (Figure 3 of the paper), and read the stability margin.
"""

import os

import matplotlib.pyplot as plt
import numpy as np

from sb3_span.envs.assembly import Assembly
from sb3_span.envs.polygons import check_structure
from sb3_span.envs.render import render_assembly

FAST = os.environ.get("SB3_SPAN_DOCS_FAST") == "1"


def show(images, titles, ncols=3):
    """Lay out RGB images in a grid of subplots."""
    nrows = int(np.ceil(len(images) / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.2 * ncols, 2.4 * nrows), squeeze=False)
    for ax in axes.flat:
        ax.axis("off")
    for ax, img, title in zip(axes.flat, images, titles, strict=False):
        ax.imshow(img)
        ax.set_title(title, fontsize=9)
    fig.tight_layout()


# %%
# The ground
# ----------
# A grid of 15 columns with the ``centred`` layout: for gap 3 the left base has ceil(12 / 2) = 6 down
# triangles from x = 0 and the right base 6 from x = 9. Piece 0 is the left base, piece 1 the right base.

asm = Assembly(n_cols=15, n_rows=6, gap=3, layout="centred")
for i, piece in enumerate(asm.structure.pieces):
    print(f"piece {i}: {piece.shape.name} at offset {piece.offset}")

# %%
# Where the hexagons go
# ---------------------
# A hexagon's six triangles surround the lattice vertex at its offset ``(a, b)``, so its centre is at real
# ``x = a + b / 2`` on row ``b`` (height ``b * sqrt(3) / 2``). The arch has its centres at x = 4.5 (row 1),
# 6 (row 2), 7.5 (row 3), 9 (row 2) and 10.5 (row 1): offsets (4, 1), (5, 2), (6, 3), (8, 2), (10, 1). The
# arms alternate, 0, 1, 0, 1, 0.

ARCH = [((4, 1), 0), ((5, 2), 1), ((6, 3), 0), ((8, 2), 1), ((10, 1), 0)]
for offset, _ in ARCH:
    a, b = offset
    print(f"offset {offset}: centre x = {a + b / 2}, row {b}")

# %%
# Building it
# -----------
# Every placement follows the arms' protocol: the arm first **releases** the block it holds, the LP checks that
# the structure still stands with only the other arm holding, and then the arm places the new block and holds
# it. :meth:`~sb3_span.envs.assembly.Assembly.place` holds by default.

frames, titles = [render_assembly(asm, dpi=60)], ["the two bases"]
for step, (offset, arm) in enumerate(ARCH):
    released = asm.release(arm)
    verdict = asm.check()
    piece = asm.place("hexagon", offset, arm)
    print(
        f"step {step}: arm {arm} released {released}: {verdict.status}; placed piece {piece} at {offset}, "
        f"centre {np.round(asm.structure.pieces[piece].centroid(), 3)}"
    )
    assert verdict.stable
    frames.append(render_assembly(asm, dpi=60))
    titles.append(f"step {step}: arm {arm} places block {step}")
show(frames, titles)

# %%
# Held blocks are drawn hatched, and each block shows its placement order. The last block touches the right
# base along an edge, so a chain of side contacts now links the two bases, and the free distance between the
# two sides is 0. The arch is complete if it stands with **both** arms released:

print("linked:", asm.linked(), " free distance:", asm.free_distance())
print("holds:", asm.held)
for arm in (0, 1):
    asm.release(arm)
print("freestanding:", asm.check().status)

# %%
# The contact forces
# ------------------
# A stable verdict comes with one equilibrium: compressive contact forces inside the friction cones (arrows, at
# the kernel-shrunk end points of every contact side) that carry the weight of every block down to the bases.

plt.figure(figsize=(8, 3.4))
plt.imshow(render_assembly(asm, forces=True, title="the freestanding arch: contact forces"))
plt.axis("off")

# %%
# Releasing the wrong arm: Figure 3 of the paper
# ----------------------------------------------
# Go back to the half-built arch after step 2: arm 0 holds the crown (block 2), arm 1 holds block 1 below it.
# Next it is arm 1's turn: it must let go of block 1 before placing block 3. That works, because arm 0, holding
# the crown, applies an oblique force that keeps both blocks in place. If arm 0 let go instead, the crown would
# rest on a single slanted face, and no contact forces can carry it: the structure collapses.


def half_arch():
    half = Assembly(n_cols=15, n_rows=6, gap=3, layout="centred")
    for offset, arm in ARCH[:3]:
        half.release(arm)
        half.place("hexagon", offset, arm)
    return half


right = half_arch()
right.release(1)
print("arm 1 lets go:", right.check().status)
for piece, (fx, fy, m) in right.model.hold_forces().items():
    print(f"  arm 0 on block {piece - 2}: F = ({fx:.2f}, {fy:.2f}), torque {m + 0.0:.1f} (block weight 6)")

wrong = half_arch()
wrong.release(0)
print("arm 0 lets go:", wrong.check().status)

# %%
# For the infeasible LP, HiGHS returns a Farkas certificate, which reads as a **collapse mechanism**: a virtual
# velocity (v_x, v_y, omega) of every block under which gravity does work and no contact can resist. Here the
# crown drops and turns off block 1; block 1, still held but by an arm that applies no torque, rotates about
# its centre; block 0 is pushed aside. The red arrows are the centroid velocities (a certificate is one such
# motion, scaled so that its largest component is 1).

for piece, (vx, vy, omega) in wrong.model.mechanism().items():
    print(f"block {piece - 2}: v = ({vx:+.2f}, {vy:+.2f}), omega = {omega:+.2f}")

show(
    [render_assembly(right, forces=True, dpi=70), render_assembly(wrong, mechanism=True, dpi=70)],
    ["arm 1 releases: stable (forces)", "arm 0 releases: unstable (collapse mechanism)"],
    ncols=2,
)

# %%
# The stand-alone checker agrees
# ------------------------------
# :meth:`~sb3_span.envs.assembly.Assembly.export` writes the structure in the JSON form of
# ``python -m sb3_span.envs.stability check``, which finds the contacts again from the polygons' geometry.
# Its ``moving_blocks`` are indices into the JSON block list, where the 12 ground triangles come first.

print("finished arch:", check_structure(asm.export(), margin=True))
print("right release:", check_structure(right.export()))
print("wrong release:", check_structure(wrong.export()))

# %%
# The margin
# ----------
# "Stable" is a yes/no answer; the load-factor margin ``lambda*`` says by how much. It is the largest horizontal
# body load, as a fraction of each block's weight, that the structure carries in both directions: the arch
# stands with gravity tilted by up to ``arctan(lambda*)``.

lam = asm.model.margin()
print(f"lambda* = {lam:.3f}: gravity may tilt by up to {np.degrees(np.arctan(lam)):.1f} degrees")

# %%
# The margin shrinks with friction: the arch slides at its feet when ``mu`` is too small. A bisection on the
# friction coefficient finds where it stops standing at all (every LP here is a fresh build of the arch).


def freestanding_arch(mu):
    arch = Assembly(n_cols=15, n_rows=6, gap=3, layout="centred", mu=mu)
    for offset, arm in ARCH:
        arch.place("hexagon", offset, arm, hold=False)
    return arch


lo, hi = 0.0, 0.7
for _ in range(8 if FAST else 14):
    mid = (lo + hi) / 2
    lo, hi = (lo, mid) if freestanding_arch(mid).check().stable else (mid, hi)
print(f"the freestanding arch needs mu >= {hi:.3f}")

mus = np.linspace(hi, 1.0, 5 if FAST else 12)
margins = [freestanding_arch(float(mu)).model.margin() or 0.0 for mu in mus]
plt.figure(figsize=(5, 3))
plt.plot(mus, margins, "o-")
plt.xlabel("friction coefficient mu")
plt.ylabel("margin lambda*")
plt.grid(alpha=0.3)
plt.title("five-hexagon arch, kernel 0.2")
plt.tight_layout()
