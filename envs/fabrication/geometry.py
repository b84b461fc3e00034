"""Planar polygon helpers for the fabrication cell (numpy only, no pybullet).

Blocks arrive as counter-clockwise lattice polygons that may list collinear
midpoints. Bullet wants convex pieces, so this module cleans a polygon, splits
it into as few convex parts as it can (exact search for small polygons,
Hertel-Mehlhorn merging otherwise), insets parts for the collision margin and
gives the area moments needed for an explicit inertia tensor.
"""

from __future__ import annotations

from functools import cache

import numpy as np

_EPS = 1e-9
#: above this many corners the exact convex split is too slow; merge triangles instead
_EXACT_LIMIT = 14


# The simulator's shoelace area and area centroid (one implementation for the LP and the physics).
from sb3_span.envs.polygons import polygon_centroid as centroid  # noqa: E402, F401  (re-exported for prisms.py)
from sb3_span.envs.polygons import segments_cross, signed_area  # noqa: E402


def second_moments(poly: np.ndarray) -> tuple[float, float, float]:
    """Area moments (∫x² dA, ∫y² dA, ∫xy dA) about the origin of a CCW polygon."""
    x, y = poly[:, 0], poly[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    ixx = float(((x * x + x * xn + xn * xn) * cross).sum() / 12.0)
    iyy = float(((y * y + y * yn + yn * yn) * cross).sum() / 12.0)
    ixy = float(((x * yn + 2 * x * y + 2 * xn * yn + xn * y) * cross).sum() / 24.0)
    return ixx, iyy, ixy


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def clean_polygon(points: np.ndarray, tol: float = 1e-7) -> np.ndarray:
    """Drop repeated and collinear vertices and return the polygon counter-clockwise.

    :raises ValueError: when fewer than 3 corners or no area remain.
    """
    pts = np.asarray(points, dtype=float)
    keep = [p for i, p in enumerate(pts) if np.linalg.norm(p - pts[i - 1]) > tol]
    changed = True
    while changed and len(keep) >= 3:
        changed = False
        for i in range(len(keep)):
            a, b, c = keep[i - 1], keep[i], keep[(i + 1) % len(keep)]
            if abs(_cross(a, b, c)) <= tol * max(1.0, float(np.linalg.norm(c - a))):
                del keep[i]
                changed = True
                break
    if len(keep) < 3:
        raise ValueError("polygon is degenerate: fewer than 3 non-collinear vertices")
    poly = np.array(keep)
    area = signed_area(poly)
    if abs(area) < tol:
        raise ValueError("polygon is degenerate: zero area")
    return poly if area > 0 else poly[::-1].copy()


def is_convex(poly: np.ndarray) -> bool:
    """True when every corner of the CCW polygon turns left."""
    n = len(poly)
    return all(_cross(poly[i - 1], poly[i], poly[(i + 1) % n]) > -_EPS for i in range(n))


def _is_diagonal(poly: np.ndarray, i: int, j: int) -> bool:
    """Whether the segment between corners i and j lies inside the polygon."""
    n = len(poly)
    if (j - i) % n in (0, 1, n - 1):
        return False
    a, b = poly[i], poly[j]
    for k in range(n):
        e1, e2 = poly[k], poly[(k + 1) % n]
        if k in (i, j) or (k + 1) % n in (i, j):
            continue
        if segments_cross(a, b, e1, e2, touching=False):
            return False
    # inside test at the midpoint (winding number) rules out exterior chords
    mid = 0.5 * (a + b)
    return _point_in_polygon(mid, poly)


def _point_in_polygon(p: np.ndarray, poly: np.ndarray) -> bool:
    inside = False
    n = len(poly)
    for k in range(n):
        a, b = poly[k], poly[(k + 1) % n]
        if (a[1] > p[1]) != (b[1] > p[1]):
            x = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1])
            if x > p[0]:
                inside = not inside
    return inside


def _split(poly: np.ndarray, i: int, j: int) -> tuple[np.ndarray, np.ndarray]:
    n = len(poly)
    first = [poly[(i + k) % n] for k in range((j - i) % n + 1)]
    second = [poly[(j + k) % n] for k in range((i - j) % n + 1)]
    return np.array(first), np.array(second)


def _exact_parts(poly: np.ndarray) -> list[np.ndarray]:
    """Fewest convex parts using diagonals from reflex corners (small polygons only)."""

    @cache
    def best(key: tuple[tuple[float, float], ...]) -> tuple[tuple[tuple[float, float], ...], ...]:
        p = np.array(key)
        if is_convex(p):
            return (key,)
        n = len(p)
        result: tuple | None = None
        for i in range(n):
            if _cross(p[i - 1], p[i], p[(i + 1) % n]) > -_EPS:
                continue  # splitting at a convex corner never helps
            for j in range(n):
                if not _is_diagonal(p, i, j):
                    continue
                a, b = _split(p, i, j)
                cand = best(_key(clean_polygon(a))) + best(_key(clean_polygon(b)))
                if result is None or len(cand) < len(result):
                    result = cand
        if result is None:
            raise ValueError("polygon is not simple: no interior diagonal found")
        return result

    return [np.array(k) for k in best(_key(poly))]


def _key(poly: np.ndarray) -> tuple[tuple[float, float], ...]:
    return tuple((round(float(x), 12), round(float(y), 12)) for x, y in poly)


def triangulate(poly: np.ndarray) -> list[np.ndarray]:
    """Ear-clipping triangulation of a simple CCW polygon."""
    idx = list(range(len(poly)))
    tris: list[np.ndarray] = []
    while len(idx) > 3:
        for k in range(len(idx)):
            a, b, c = idx[k - 1], idx[k], idx[(k + 1) % len(idx)]
            if _cross(poly[a], poly[b], poly[c]) <= _EPS:
                continue
            tri = poly[[a, b, c]]
            if any(_point_in_polygon(poly[m], tri) for m in idx if m not in (a, b, c)):
                continue
            tris.append(tri)
            del idx[k]
            break
        else:
            raise ValueError("polygon is not simple: ear clipping failed")
    tris.append(poly[idx])
    return tris


def _merge_triangles(poly: np.ndarray) -> list[np.ndarray]:
    """Hertel-Mehlhorn: glue neighbouring convex parts while the union stays convex."""
    parts = [list(map(tuple, t)) for t in triangulate(poly)]
    merged = True
    while merged:
        merged = False
        for a in range(len(parts)):
            for b in range(a + 1, len(parts)):
                union = _glue(parts[a], parts[b])
                if union is not None and is_convex(np.array(union)):
                    parts[a] = union
                    del parts[b]
                    merged = True
                    break
            if merged:
                break
    return [clean_polygon(np.array(p)) for p in parts]


def _glue(pa: list[tuple], pb: list[tuple]) -> list[tuple] | None:
    """Union of two CCW polygons sharing one edge (a→b in pa, b→a in pb), else None."""
    na, nb = len(pa), len(pb)
    for i in range(na):
        u, v = pa[i], pa[(i + 1) % na]
        for j in range(nb):
            if pb[j] == v and pb[(j + 1) % nb] == u:
                rest_a = [pa[(i + 1 + k) % na] for k in range(na)]  # starts at v, ends at u
                rest_b = [pb[(j + 2 + k) % nb] for k in range(nb - 2)]  # between u and v
                return rest_a + rest_b
    return None


def convex_parts(poly: np.ndarray) -> list[np.ndarray]:
    """Split a cleaned CCW polygon into convex CCW parts (one part if already convex)."""
    if is_convex(poly):
        return [poly]
    if len(poly) <= _EXACT_LIMIT:
        return _exact_parts(poly)
    return _merge_triangles(poly)


def inset_convex(poly: np.ndarray, delta: float) -> np.ndarray:
    """Move every edge of a convex CCW polygon inwards by ``delta``."""
    n = len(poly)
    out = []
    for i in range(n):
        p0, p1, p2 = poly[i - 1], poly[i], poly[(i + 1) % n]
        n1 = _inward_normal(p0, p1)
        n2 = _inward_normal(p1, p2)
        # intersection of the two shifted lines through corner p1
        d1, d2 = p1 - p0, p2 - p1
        a = np.array([d1, -d2]).T
        rhs = (p1 + n2 * delta) - (p0 + n1 * delta)
        t = np.linalg.solve(a, rhs)[0]
        out.append(p0 + n1 * delta + t * d1)
    res = np.array(out)
    if signed_area(res) <= 0:
        raise ValueError(f"inset {delta} is too large for a polygon part")
    return res


def _inward_normal(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    d = (b - a) / np.linalg.norm(b - a)
    return np.array([-d[1], d[0]])  # left of a CCW edge points inside
