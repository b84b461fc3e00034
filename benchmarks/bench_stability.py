"""Stability-check speed: scipy linprog rebuild vs incremental HiGHS vs bare HiGHS solve.

Hexagon structures are grown block by block on a 30x20 grid (random legal placements against any piece;
a placement that makes the structure unstable is undone, as a rejection sampler). For every attempted
placement the same LP is checked three ways, and the verdicts must agree:

  (a) rebuild: assemble the LP from the structure's contacts and solve with scipy.optimize.linprog(method="highs")
  (b) incremental: add the block's rows and columns to the live HiGHS model and re-solve from the warm basis
  (c) bare HiGHS: a fresh highspy model of the same LP (passModel), timing run() only

Prints the median milliseconds per check around 10, 20 and 40 blocks and the speed-up of (b) over (a).
Usage: python benchmarks/bench_stability.py [--seeds 4]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.optimize import linprog
from scipy.sparse import csc_matrix

from sb3_span.envs.stability import _generators, new_highs
from sb3_span.envs.task import SpanTask

SIZES = (10, 20, 40)


def linprog_check(asm) -> bool:
    """Fresh LP per check, assembled with vectorised numpy from the structure's contacts, solved by linprog."""
    s, m = asm.structure, asm.model
    free = [i for i, p in enumerate(s.pieces) if not p.is_ground]
    row = {piece: 3 * r for r, piece in enumerate(free)}
    ct = s.contacts
    p0, p1, n = (np.array([getattr(c, f) for c in ct], float) for f in ("p0", "p1", "normal"))
    pts, frc = _generators(p0, p1, n, m.mu, m.kernel)  # 4 columns per contact
    newer = np.repeat([c.b for c in ct], 4)
    older = np.repeat([c.a for c in ct], 4)
    cent = np.array([s.pieces[i].centroid() if i in row else (0.0, 0.0) for i in range(len(s.pieces))])
    cols = np.arange(len(pts))
    rows_l, cols_l, vals_l = [], [], []
    for who, sign in ((newer, 1.0), (older, -1.0)):
        is_free = np.array([w in row for w in who])
        r0 = np.array([row.get(w, 0) for w in who])[is_free]
        r = pts[is_free] - cent[who[is_free]]
        f = frc[is_free]
        moment = r[:, 0] * f[:, 1] - r[:, 1] * f[:, 0]
        for k, v in enumerate((f[:, 0], f[:, 1], moment)):
            rows_l.append(r0 + k)
            cols_l.append(cols[is_free])
            vals_l.append(sign * v)
    n_rows, n_cols = 3 * len(free), len(pts)
    a = csc_matrix((np.concatenate(vals_l), (np.concatenate(rows_l), np.concatenate(cols_l))), shape=(n_rows, n_cols))
    b = np.zeros(n_rows)
    b[1::3] = [s.pieces[i].weight for i in free]
    res = linprog(np.zeros(n_cols), A_eq=a, b_eq=b, bounds=(0, None), method="highs")
    return res.status == 0


def bare_highs_check(lp) -> tuple[bool, float]:
    h = new_highs()
    h.passModel(lp)
    t = time.perf_counter()
    h.run()
    dt = time.perf_counter() - t
    return h.getModelStatus().name == "kOptimal", dt


def grow(seed: int, target: int, rec: dict[str, list]) -> None:
    rng = np.random.default_rng(seed)
    task = SpanTask(n_cols=30, n_rows=20, support="any", gap_range=(3, 3), max_steps=target + 5)
    task.reset(3)
    asm = task.asm
    attempts = 0
    while asm.structure.n_blocks < target and attempts < 20 * target:
        attempts += 1
        legal = np.flatnonzero(task.placement_mask())
        t, off = task.placement(int(rng.choice(legal)))
        t0 = time.perf_counter()
        idx = asm.structure.place(task.shapes[t], off, arm=0)  # lattice bookkeeping: contacts from adjacency
        piece = asm.structure.pieces[idx]
        contacts = [(c.a, c.p0, c.p1, c.normal) for c in asm.structure.contacts_of(idx)]
        t1 = time.perf_counter()
        asm.model.add_block(piece.weight, piece.centroid(), contacts)  # (b): rows and columns into the live model
        stable = asm.check().stable  # ... and the warm-started solve
        tb = time.perf_counter() - t1
        rec["lattice"].append(t1 - t0)
        t0 = time.perf_counter()
        sa = linprog_check(asm)
        ta = time.perf_counter() - t0
        sc, tc = bare_highs_check(asm.model._h.getLp())
        if not (sa == sc == stable):
            raise AssertionError(
                f"verdicts differ at {asm.structure.n_blocks} blocks: linprog {sa}, highs {sc}, incremental {stable}"
            )
        rec["n"].append(asm.structure.n_blocks)
        rec["a"].append(ta)
        rec["b"].append(tb)
        rec["c"].append(tc)
        rec["stable"].append(stable)
        if stable:
            task._targets.append(task._piece_targets(idx))
        else:
            asm.remove_last()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=4)
    args = parser.parse_args()
    rec: dict[str, list] = {"n": [], "a": [], "b": [], "c": [], "lattice": [], "stable": []}
    for seed in range(args.seeds):
        grow(seed, max(SIZES) + 2, rec)
    n = np.array(rec["n"])
    print(
        f"{'blocks':>8} {'checks':>7} {'stable':>7} {'(a) linprog rebuild':>20} {'(b) incremental':>16} "
        f"{'(c) bare HiGHS':>15} {'(a)/(b)':>8} {'lattice placement':>18}"
    )
    for size in SIZES:
        sel = np.abs(n - size) <= 2
        a, b, c, lat = (1e3 * np.median(np.array(rec[k])[sel]) for k in ("a", "b", "c", "lattice"))
        share = np.mean(np.array(rec["stable"])[sel])
        print(
            f"{size:>8} {sel.sum():>7} {share:>7.2f} {a:>17.3f} ms {b:>13.3f} ms {c:>12.3f} ms {a / b:>7.1f}x {lat:>15.3f} ms"
        )
    print(
        "(b) = adding the block's rows/columns to the live HiGHS model + warm-started run; the lattice "
        "placement (contacts from adjacency) is listed apart and is the same for every path."
    )


if __name__ == "__main__":
    main()
