"""The exact planner's admissible bound: the lattice relaxation of one gap.

Every placement that fits the empty grid (grounds only) is a node of a graph, and two placements are joined
when they share a side without overlapping. Linking the two sides needs at least as many more blocks as the
shortest path in that graph between the placements that touch one side and those that touch the other (a path
ignores stability and the blocks already there, so it never overestimates). :class:`~sb3_span.envs.planner.Planner`
reads its bounds off :meth:`LatticeRelaxation.bfs`.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse

from sb3_span.envs import lattice as lt
from sb3_span.envs.task import SpanTask

#: path length of a placement no source reaches within the depth searched
UNREACHABLE = np.iinfo(np.int32).max // 2


class LatticeRelaxation:
    """The lattice relaxation of one gap: placements on the empty grid, side-sharing adjacency, BFS."""

    def __init__(self, task: SpanTask) -> None:
        self.shift = 8  # offsets of on-grid placements lie in [-shift, n + shift)
        self._enumerate_placements(task)
        # height of each placement's centroid (child ordering: lowest first)
        cy = np.array([shape.centroid()[1] for shape in task.shapes])
        self.height = cy[self.types] + lt.to_real(self.offsets.astype(float))[:, 1] if self.n else np.zeros(0)
        self.adj = self._side_adjacency(task)
        self.touch_base = self._base_contacts(task)

    def _enumerate_placements(self, task: SpanTask) -> None:
        """Every placement of every block type on the empty grid (off the grounds): ids, types, offsets."""
        s = task.assembly.structure
        nc, nr = s.n_cols, s.n_rows
        self.pid = np.full((len(task.shapes), nc + 2 * self.shift, nr + 2 * self.shift), -1, dtype=np.int64)
        types: list[int] = []
        offs: list[tuple[int, int]] = []
        for t, shape in enumerate(task.shapes):
            c = shape.cell_array
            ox: np.ndarray
            oy: np.ndarray
            ox, oy = np.meshgrid(
                np.arange(-c[:, 0].min(), nc - c[:, 0].max()), np.arange(-c[:, 1].min(), nr - c[:, 1].max()), indexing="ij"
            )
            ox, oy = ox.ravel(), oy.ravel()
            cells = c[None] + np.stack([ox, oy, np.zeros_like(ox)], -1)[:, None]
            free = (s.occ[cells[..., 0], cells[..., 1], cells[..., 2]] < 0).all(-1)  # off the grounds
            for x, y in zip(ox[free], oy[free], strict=True):
                self.pid[t, x + self.shift, y + self.shift] = len(types)
                types.append(t)
                offs.append((int(x), int(y)))
        self.n = len(types)
        self.types = np.array(types, dtype=np.int64)
        self.offsets = np.array(offs, dtype=np.int64).reshape(-1, 2)

    def _side_adjacency(self, task: SpanTask) -> sparse.csr_matrix:
        """0/1 matrix of the placement pairs that share a side without overlapping: relative offsets per type
        pair, then every placement."""
        rows, cols = [], []
        for t1, s1 in enumerate(task.shapes):
            own = {tuple(c) for c in s1.cell_array.tolist()}
            nb = s1.outer_sides[0]
            src = np.flatnonzero(self.types == t1)
            for t2, s2 in enumerate(task.shapes):
                deltas = set()
                for nx, ny, no in nb.tolist():
                    for cx, cy2, co in s2.cells:
                        if co != no:
                            continue
                        d = (nx - cx, ny - cy2)
                        if not any((x + d[0], y + d[1], o) in own for x, y, o in s2.cells):
                            deltas.add(d)
                for dx, dy in sorted(deltas):
                    q = self.lookup(np.full(len(src), t2), self.offsets[src] + np.array([dx, dy]))
                    ok = q >= 0
                    rows.append(src[ok])
                    cols.append(q[ok])
        r = np.concatenate(rows) if rows else np.zeros(0, np.int64)
        c = np.concatenate(cols) if cols else np.zeros(0, np.int64)
        adj = sparse.csr_matrix((np.ones(len(r), np.int8), (r, c)), shape=(self.n, self.n))
        adj.sum_duplicates()
        adj.data[:] = 1
        return adj

    def _base_contacts(self, task: SpanTask) -> np.ndarray:
        """(2, n) bool: the placements that share a side with the left (row 0) and the right (row 1) base."""
        s = task.assembly.structure
        nc, nr = s.n_cols, s.n_rows
        touch = np.zeros((2, self.n), dtype=bool)
        for t, shape in enumerate(task.shapes):
            idx = np.flatnonzero(self.types == t)
            if not len(idx):
                continue
            nbc = (
                shape.outer_sides[0][None] + np.concatenate([self.offsets[idx], np.zeros((len(idx), 1), np.int64)], 1)[:, None]
            )
            inside = (nbc[..., 0] >= 0) & (nbc[..., 0] < nc) & (nbc[..., 1] >= 0) & (nbc[..., 1] < nr)
            other = np.full(inside.shape, -1, dtype=np.int64)
            other[inside] = s.occ[nbc[..., 0][inside], nbc[..., 1][inside], nbc[..., 2][inside]]
            for b in range(2):
                touch[b, idx] = (other == b).any(-1)
        return touch

    def lookup(self, types: np.ndarray, offsets: np.ndarray) -> np.ndarray:
        """Placement ids of ``(type, offset)`` pairs (-1 where the placement is not on the empty grid)."""
        x, y = offsets[:, 0] + self.shift, offsets[:, 1] + self.shift
        ok = (x >= 0) & (x < self.pid.shape[1]) & (y >= 0) & (y < self.pid.shape[2])
        out = np.full(len(types), -1, dtype=np.int64)
        out[ok] = self.pid[types[ok], x[ok], y[ok]]
        return out

    def neighbours(self, pids: list[int]) -> np.ndarray:
        """Boolean mask of the placements sharing a side with any of ``pids``."""
        mask = np.zeros(self.n, dtype=bool)
        if len(pids):
            mask[self.adj[list(pids)].indices] = True
        return mask

    def bfs(self, sources: np.ndarray, max_depth: int) -> np.ndarray:
        """Path length from the nearest source (0 on sources), up to ``max_depth`` (beyond: unreachable)."""
        dist = np.full(self.n, UNREACHABLE, dtype=np.int64)
        frontier = sources.copy()
        dist[frontier] = 0
        seen = frontier.copy()
        for d in range(1, max_depth + 1):
            if not frontier.any():
                break
            nxt = np.zeros(self.n, dtype=bool)
            nxt[self.adj[np.flatnonzero(frontier)].indices] = True
            nxt &= ~seen
            dist[nxt] = d
            seen |= nxt
            frontier = nxt
        return dist
