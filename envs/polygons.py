"""General polygon structures: validation, contacts from geometry, and the JSON entry point.

JSON form (one structure; a file may also hold a list of them)::

    {"mu": 0.7, "kernel": 0.2, "robot_force": 1000, "robot_torque": 0,
     "blocks": [{"vertices": [[x, y], ...], "support": "ground" | "free" | "held"}, ...]}

Optional per block: ``"mass"`` (default: area in lattice-triangle units, so a hexagon weighs 6, as on the
lattice) and the lattice keys ``"type"``, ``"order"``, ``"arm"``. Contacts are collinear, opposite,
overlapping edges of two polygons; the kernel applies to each overlap segment.

Optional external point loads, in the same units as the masses (one lattice triangle's weight)::

    "loads": [{"block": i, "point": [x, y], "force": [fx, fy]}, ...]

``block`` indexes ``blocks`` (a free or held block, not a ground), ``point`` lies inside or on that block; a
person of two triangles' weight standing at ``x`` on top of a block at height ``y`` is ``"force": [0, -2]``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from shapely import STRtree
from shapely.geometry import Point
from shapely.geometry import Polygon as Shape

from sb3_span.envs.stability import StabilityModel, Verdict, validate_params

SUPPORTS = ("ground", "free", "held")
TRIANGLE_AREA = math.sqrt(3.0) / 4.0
DEFAULTS = {"mu": 0.7, "kernel": 0.2, "robot_force": 1000.0, "robot_torque": 0.0}
_TOL = 1e-7
#: largest coordinate magnitude accepted (lattice units; a 100-column grid spans 100): beyond it the LP's
#: moments overflow and HiGHS answers a status that is not a verdict
MAX_COORD = 1e6
#: most blocks (grounds included) and vertices per block a structure may have: an env export has at most
#: 2 x 100 ground triangles and max_steps <= 500 blocks; the contact search works in chunks of edges, so its
#: memory stays linear in the number of edges (about 40 MB and 8 s at the limit)
MAX_BLOCKS = 2000
MAX_VERTICES = 64
#: keys a block may have: its polygon and support, the mass, and the lattice keys of an env export
BLOCK_KEYS = ("vertices", "support", "mass", "type", "order", "arm")


@dataclass(frozen=True)
class PointLoad:
    """An external force ``force`` at ``point`` of block ``block`` (an index into the structure's blocks)."""

    block: int
    point: tuple[float, float]
    force: tuple[float, float]


@dataclass
class Polygon:
    vertices: np.ndarray  # (n, 2), counter-clockwise
    support: str
    mass: float

    @property
    def centroid(self) -> np.ndarray:
        return polygon_centroid(self.vertices)


def signed_area(v: np.ndarray) -> float:
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def polygon_centroid(v: np.ndarray) -> np.ndarray:
    x, y = v[:, 0], v[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    a = cross.sum() / 2.0
    return np.array([((x + xn) * cross).sum(), ((y + yn) * cross).sum()]) / (6.0 * a)


def segments_cross(p, q, r, s, touching: bool = True) -> bool:
    """Whether closed segments pq and rs meet: where they cross (a proper intersection) and, with ``touching``,
    also where an end of one lies on the other (the structure checks here); without it, only a proper crossing
    counts (the fabrication cell's diagonal test, where chords share corners)."""

    def orient(a, b, c):
        v = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        return 0 if abs(v) < 1e-12 else (1 if v > 0 else -1)

    def on_seg(a, b, c):
        return (
            min(a[0], b[0]) - 1e-12 <= c[0] <= max(a[0], b[0]) + 1e-12
            and min(a[1], b[1]) - 1e-12 <= c[1] <= max(a[1], b[1]) + 1e-12
        )

    o1, o2, o3, o4 = orient(p, q, r), orient(p, q, s), orient(r, s, p), orient(r, s, q)
    if o1 != o2 and o3 != o4 and (touching or 0 not in (o1, o2, o3, o4)):
        return True
    if not touching:
        return False
    return (
        (o1 == 0 and on_seg(p, q, r))
        or (o2 == 0 and on_seg(p, q, s))
        or (o3 == 0 and on_seg(r, s, p))
        or (o4 == 0 and on_seg(r, s, q))
    )


def parse_polygon(raw: Any, where: str) -> np.ndarray:
    """Validate a vertex list and return it as a counter-clockwise (n, 2) array."""
    try:
        v = np.array(raw, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{where}: vertices must be a list of [x, y] number pairs, got {raw!r}") from None
    if v.ndim != 2 or v.shape[1] != 2:
        raise ValueError(f"{where}: vertices must be a list of [x, y] number pairs, got {raw!r}")
    if len(v) < 3:
        raise ValueError(f"{where}: a polygon needs at least 3 vertices, got {len(v)}")
    if not np.isfinite(v).all():
        raise ValueError(f"{where}: vertices must be finite numbers, got {raw!r}")
    if np.abs(v).max() > MAX_COORD:
        raise ValueError(f"{where}: a vertex coordinate is {np.abs(v).max():g}; allowed: |x|, |y| <= {MAX_COORD:g}")
    n = len(v)
    if (np.linalg.norm(v - np.roll(v, -1, axis=0), axis=1) < 1e-12).any():
        raise ValueError(f"{where}: repeated consecutive vertex (zero-length edge)")
    for i in range(n):
        for j in range(i + 1, n):
            if j == i + 1 or (i == 0 and j == n - 1):
                continue
            if segments_cross(v[i], v[(i + 1) % n], v[j], v[(j + 1) % n]):
                raise ValueError(f"{where}: polygon is self-intersecting (edges {i} and {j} meet)")
    if abs(signed_area(v)) < 1e-12:
        raise ValueError(f"{where}: polygon has zero area")
    return v if signed_area(v) > 0 else v[::-1].copy()


def parse_structure(data: Any) -> tuple[dict[str, float], list[Polygon]]:
    """Validate one structure in JSON form; returns the LP parameters and the polygons (loads:
    :func:`parse_loads`)."""
    if not isinstance(data, dict):
        raise ValueError(f"a structure must be a JSON object with a 'blocks' list, got {type(data).__name__}")
    unknown = set(data) - set(DEFAULTS) - {"blocks", "grid", "gap", "layout", "loads"}
    if unknown:
        raise ValueError(
            f"unknown structure keys {sorted(unknown)}; "
            f"allowed: {[*sorted(DEFAULTS), 'blocks', 'gap', 'grid', 'layout', 'loads']}"
        )
    params = {k: data.get(k, v) for k, v in DEFAULTS.items()}
    validate_params(**params)
    blocks = data.get("blocks")
    if not isinstance(blocks, list) or not blocks:
        raise ValueError(f"'blocks' must be a non-empty list, got {_short(blocks)}")
    if len(blocks) > MAX_BLOCKS:
        raise ValueError(f"the structure has {len(blocks)} blocks; allowed: at most {MAX_BLOCKS}")
    polys = []
    for i, b in enumerate(blocks):
        if not isinstance(b, dict) or "vertices" not in b:
            raise ValueError(f"block {i}: must be an object with 'vertices' and 'support', got {_short(b)}")
        unknown_keys = sorted(set(b) - set(BLOCK_KEYS))
        if unknown_keys:
            raise ValueError(f"block {i}: unknown keys {unknown_keys}; allowed: {list(BLOCK_KEYS)}")
        if isinstance(b["vertices"], list) and len(b["vertices"]) > MAX_VERTICES:
            raise ValueError(f"block {i}: {len(b['vertices'])} vertices; allowed: at most {MAX_VERTICES}")
        support = b.get("support", "free")
        if support not in SUPPORTS:
            raise ValueError(f"block {i}: support {support!r} is not allowed; allowed: {', '.join(SUPPORTS)}")
        v = parse_polygon(b["vertices"], f"block {i}")
        mass = b.get("mass", abs(signed_area(v)) / TRIANGLE_AREA)
        if isinstance(mass, bool) or not isinstance(mass, (int, float)) or not math.isfinite(mass) or mass <= 0:
            raise ValueError(f"block {i}: mass {mass!r} must be a finite number > 0")
        polys.append(Polygon(v, support, float(mass)))
    check_no_overlap([p.vertices for p in polys])
    return {k: float(v) for k, v in params.items()}, polys


LOAD_KEYS = ("block", "point", "force")


def parse_loads(data: dict[str, Any], polys: list[Polygon]) -> list[PointLoad]:
    """Validate a structure's optional ``"loads"`` list against its (parsed) blocks."""
    raw = data.get("loads", [])
    if not isinstance(raw, list):
        raise ValueError(f"'loads' must be a list of {{'block': i, 'point': [x, y], 'force': [fx, fy]}}, got {raw!r}")
    out = []
    for k, load in enumerate(raw):
        where = f"load {k}"
        if not isinstance(load, dict) or set(load) != set(LOAD_KEYS):
            keys = sorted(load) if isinstance(load, dict) else type(load).__name__
            raise ValueError(f"{where}: must be an object with exactly the keys {list(LOAD_KEYS)}, got {keys}")
        i = load["block"]
        if isinstance(i, bool) or not isinstance(i, int) or not 0 <= i < len(polys):
            raise ValueError(f"{where}: block {i!r} is not allowed; allowed: a block index 0..{len(polys) - 1}")
        if polys[i].support == "ground":
            raise ValueError(f"{where}: block {i} is a ground; loads go on free or held blocks")
        point, force = (_number_pair(load[key], f"{where}: {key}") for key in ("point", "force"))
        if not _covers(polys[i].vertices, point):
            raise ValueError(f"{where}: point {list(point)} is not inside or on block {i}")
        out.append(PointLoad(i, point, force))
    return out


def _number_pair(raw: Any, where: str) -> tuple[float, float]:
    ok = (
        isinstance(raw, list)
        and len(raw) == 2
        and all(
            not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v) and abs(v) <= MAX_COORD for v in raw
        )
    )
    if not ok:
        raise ValueError(f"{where} must be a pair of finite numbers [a, b] with |a|, |b| <= {MAX_COORD:g}, got {raw!r}")
    return float(raw[0]), float(raw[1])


def _covers(vertices: np.ndarray, point: tuple[float, float]) -> bool:
    return bool(Shape(vertices).buffer(1e-9).covers(Point(point)))


def _short(value: Any, limit: int = 80) -> str:
    """``repr`` cut to ``limit`` characters, for messages about values of any size."""
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + "..."


def check_no_overlap(vertices: list[np.ndarray]) -> None:
    """Refuse blocks (their corner arrays, numbered as given) whose interiors overlap; touching along edges is a
    contact and allowed."""
    shapes = [Shape(v) for v in vertices]
    tree = STRtree(shapes)
    for i, j in zip(*tree.query(shapes, predicate="intersects"), strict=True):
        if i < j:
            area = shapes[i].intersection(shapes[j]).area
            if area > 1e-9 * min(shapes[i].area, shapes[j].area):
                raise ValueError(f"blocks {i} and {j} overlap (shared area {area:.3g}); blocks may touch, not overlap")


def polygon_contacts(polys: list[Polygon]) -> list[tuple[int, int, np.ndarray, np.ndarray, np.ndarray]]:
    """Contacts ``(i, j, p0, p1, normal i->j)`` for i < j: collinear opposite edges that overlap."""
    starts, ends, owner = [], [], []
    for i, p in enumerate(polys):
        starts.append(p.vertices)
        ends.append(np.roll(p.vertices, -1, axis=0))
        owner.append(np.full(len(p.vertices), i))
    s, e, own = np.concatenate(starts), np.concatenate(ends), np.concatenate(owner)
    d = e - s
    length = np.linalg.norm(d, axis=1)
    u = d / length[:, None]
    scale = max(1.0, float(np.abs(s).max()))
    out = []
    for lo in range(0, len(s), _CHUNK):  # rows in chunks: memory linear in the number of edges
        rows = slice(lo, min(lo + _CHUNK, len(s)))
        for a, b, ts, te in _collinear_opposite(s, e, u, own, rows, scale):
            lo_t, hi_t = max(0.0, min(ts, te)), min(length[a], max(ts, te))
            if hi_t - lo_t > _TOL * scale:
                p0, p1 = s[a] + lo_t * u[a], s[a] + hi_t * u[a]
                normal = np.array([u[a, 1], -u[a, 0]])  # outward normal of a CCW polygon's edge
                out.append((int(own[a]), int(own[b]), p0, p1, normal))
    return out


_CHUNK = 64  # edges per chunk: (64 x edges) arrays, about 1 MB per 1,000 edges


def _collinear_opposite(s: np.ndarray, e: np.ndarray, u: np.ndarray, own: np.ndarray, rows: slice, scale: float):
    """Pairs (a, b) of edges, a in ``rows``, that lie on one line in opposite directions with own[a] < own[b],
    and the positions of b's end points along a."""
    opposite = (u[rows] @ u.T) < -1 + 1e-9
    # distance of the other edge's end points from this edge's line
    rel_s = s[None, :, :] - s[rows, None, :]
    rel_e = e[None, :, :] - s[rows, None, :]
    ur = u[rows]
    cross_s = ur[:, None, 0] * rel_s[..., 1] - ur[:, None, 1] * rel_s[..., 0]
    cross_e = ur[:, None, 0] * rel_e[..., 1] - ur[:, None, 1] * rel_e[..., 0]
    collinear = (np.abs(cross_s) < _TOL * scale) & (np.abs(cross_e) < _TOL * scale)
    earlier = own[rows, None] < own[None, :]
    for i, b in zip(*np.nonzero(opposite & collinear & earlier), strict=True):
        a = rows.start + int(i)
        yield a, int(b), float(rel_s[i, b] @ u[a]), float(rel_e[i, b] @ u[a])


def build_model(
    params: dict[str, float], polys: list[Polygon], loads: Sequence[PointLoad] = ()
) -> tuple[StabilityModel, list[int]]:
    """A :class:`~sb3_span.envs.stability.StabilityModel` of the polygons with holds and loads applied, and the model
    index of each polygon.

    Grounds enter the model first, so every contact has a free block as its newer piece whatever the
    order of the JSON list.
    """
    order = [i for i, p in enumerate(polys) if p.support == "ground"] + [
        i for i, p in enumerate(polys) if p.support != "ground"
    ]
    rank = {j: r for r, j in enumerate(order)}
    by_newer: dict[int, list] = {}
    for i, j, p0, p1, n in polygon_contacts(polys):
        if polys[i].support == "ground" and polys[j].support == "ground":
            continue
        if rank[i] > rank[j]:
            i, j, n = j, i, -n
        by_newer.setdefault(rank[j], []).append((rank[i], p0, p1, n))
    model = StabilityModel(**params)
    for r, j in enumerate(order):
        p = polys[j]
        if p.support == "ground":
            model.add_support()
        else:
            model.add_block(p.mass, p.centroid, by_newer.get(r, []))
            if p.support == "held":
                model.hold(r)
    for load in loads:
        model.add_load(rank[load.block], load.point, load.force)
    return model, [rank[j] for j in range(len(polys))]


def check_structure(data: Any, margin: bool = False) -> dict[str, Any]:
    """Check one JSON-form structure (under its loads, if any). Returns ``{"stable": bool|None, "status": str}``;
    with ``margin`` also ``"margin"`` (the horizontal body-load factor, loads applied) and, with loads,
    ``"load_margin"``: the largest factor on the loads before collapse, None when no finite factor exists (the
    loads cannot make it fall, or, with ``"stable_without_loads": false``, it falls under its self-weight alone)."""
    params, polys = parse_structure(data)
    loads = parse_loads(data, polys)
    model, rank = build_model(params, polys, loads)
    verdict: Verdict = model.check()
    out: dict[str, Any] = {"stable": verdict.stable, "status": verdict.status}
    if margin and verdict.stable:
        m = model.margin()
        out["margin"] = None if m is None or math.isinf(m) else round(m, 6)
    if margin and loads:
        lam = model.load_margin()
        out["load_margin"] = None if lam is None or math.isinf(lam) else round(lam, 6)
        if lam is None:
            out["stable_without_loads"] = False
    if verdict.stable is False:
        moving = model.mechanism()
        out["moving_blocks"] = [j for j in range(len(polys)) if rank[j] in moving]
    return out
