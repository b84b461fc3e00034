"""Prism bodies for blocks and ground pieces in pybullet.

A lattice polygon of edge length 1 becomes a prism of edge ``scale`` metres,
extruded by ``depth`` metres along world y (the build plane is x-z). Convex
polygons are one ``GEOM_MESH`` hull; non-convex ones (the hourglass) an OBJ
compound with one convex hull per part, written to a temporary directory
(pybullet 3.2.7 cannot build vertex compounds). Bullet adds a collision margin
around every hull, so the hulls are inset by that margin plus half a small
clearance: the collision surface then matches the designed polygon and
neighbours that share an edge are ``clearance`` apart instead of overlapping.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sb3_span.envs.fabrication.geometry import centroid, convex_parts, inset_convex, second_moments, signed_area, triangulate

#: Bullet's default collision margin of a convex hull (measured: a hexagon rests 0.98 mm above a plane)
HULL_MARGIN = 0.001
#: gap left between designed neighbours so that placing never starts in penetration (a kick)
CLEARANCE = 2e-4
#: spinning (torsional) friction per body, as a fraction of the lattice edge length (see create_prism)
SPINNING_PER_EDGE = 0.1


@dataclass(frozen=True)
class PrismSpec:
    """Geometry and mass of one prism in metres, in its principal (body) frame.

    The body frame sits at the centroid with its axes on the principal axes of
    inertia, because pybullet reports and resets a base by its inertial frame:
    keeping the two equal makes a block's pose unambiguous.

    :param outline: designed polygon (n, 2) in the body x-z plane
    :param parts: convex parts of the outline, same frame
    :param center: world (x, z) of the centroid at the designed pose
    :param angle: designed rotation (rad) about world y of the body frame
    :param mass: kg (0 for static ground pieces)
    :param inertia_diag: principal moments in kg·m²
    """

    outline: np.ndarray
    parts: tuple[np.ndarray, ...]
    center: np.ndarray
    angle: float
    depth: float
    mass: float
    inertia_diag: tuple[float, float, float]

    @property
    def position(self) -> tuple[float, float, float]:
        """Designed world position of the body frame."""
        return float(self.center[0]), 0.0, float(self.center[1])

    @property
    def orientation(self) -> tuple[float, float, float, float]:
        """Designed world orientation (quaternion x, y, z, w): a rotation about world y."""
        return 0.0, math.sin(self.angle / 2), 0.0, math.cos(self.angle / 2)


def _principal(ixx: float, izz: float, ixz: float) -> tuple[float, float, float]:
    """(angle, I1, I2): rotation about y that diagonalises the in-plane inertia block."""
    if abs(ixz) <= 1e-12 * max(ixx, izz, 1e-30):
        return 0.0, ixx, izz  # symmetric shapes stay axis aligned
    vals, vecs = np.linalg.eigh(np.array([[ixx, ixz], [ixz, izz]]))
    ex, ez = vecs[:, 0]
    angle = math.atan2(-ez, ex)
    # an eigenvector's sign is arbitrary: keep the smallest rotation
    angle = (angle + math.pi / 2) % math.pi - math.pi / 2
    return angle, float(vals[0]), float(vals[1])


def prism_spec(poly: np.ndarray, to_world: PlaneMap, density: float, static: bool = False) -> PrismSpec:
    """Scale a cleaned lattice polygon into the build plane and compute its mass properties."""
    world = np.array([to_world.point(p) for p in poly])
    c = centroid(world)
    centred = world - c
    area = signed_area(centred)
    d = to_world.depth
    mass = density * area * d
    sxx, szz, sxz = second_moments(centred)  # ∫x², ∫z², ∫xz over the centred outline
    rho_d = density * d
    angle, i1, i2 = _principal(rho_d * szz + mass * d * d / 12.0, rho_d * sxx + mass * d * d / 12.0, -rho_d * sxz)
    iyy = rho_d * (sxx + szz)
    ca, sa = math.cos(angle), math.sin(angle)
    rot = np.array([[ca, sa], [-sa, ca]])  # body (x, z) -> world (x, z); row vectors: body = world @ rot
    parts = tuple((np.array([to_world.point(q) for q in part]) - c) @ rot for part in convex_parts(poly))
    if static:
        return PrismSpec(centred @ rot, parts, c, angle, d, 0.0, (0.0, 0.0, 0.0))
    return PrismSpec(centred @ rot, parts, c, angle, d, mass, (i1, iyy, i2))


@dataclass(frozen=True)
class PlaneMap:
    """Lattice plane → world: x → scale·(x − x0), y → z0 + scale·y, prisms centred on y = 0."""

    scale: float
    depth: float
    x0: float
    z0: float

    def point(self, p: np.ndarray) -> np.ndarray:
        """World (x, z) of a lattice point."""
        return np.array([self.scale * (p[0] - self.x0), self.z0 + self.scale * p[1]])


def _prism_vertices(poly: np.ndarray, half_depth: float) -> list[list[float]]:
    return [[x, s * half_depth, z] for s in (-1.0, 1.0) for x, z in poly]


def _collision_polys(spec: PrismSpec, margin: float) -> list[np.ndarray]:
    return [inset_convex(part, margin + CLEARANCE / 2) for part in spec.parts]


def _write_obj(parts: list[np.ndarray], half_depth: float, directory: Path) -> Path:
    """One ``o`` object per convex part: pybullet makes a compound of their hulls."""
    lines, base = [], 1
    for k, part in enumerate(parts):
        lines.append(f"o part{k}")
        verts = _prism_vertices(part, half_depth)
        lines += [f"v {x:.9f} {y:.9f} {z:.9f}" for x, y, z in verts]
        n = len(part)
        # faces are only needed for the parser; pybullet builds a hull of the vertices
        lines.append("f " + " ".join(str(base + i) for i in range(n)))
        lines.append("f " + " ".join(str(base + n + i) for i in reversed(range(n))))
        base += 2 * n
    text = "\n".join(lines) + "\n"
    path = directory / f"prism_{hashlib.sha1(text.encode()).hexdigest()[:16]}.obj"
    if not path.exists():
        path.write_text(text)
    return path


def _visual_mesh(poly: np.ndarray, half_depth: float) -> tuple[list[list[float]], list[int]]:
    """Closed, outward-facing triangle mesh of the designed prism (rendering only)."""
    n = len(poly)
    verts = _prism_vertices(poly, half_depth)
    index = {tuple(np.round(p, 12)): i for i, p in enumerate(poly)}
    idx: list[int] = []
    for tri in triangulate(poly):
        a, b, c = (index[tuple(np.round(p, 12))] for p in tri)
        idx += [a, b, c, n + a, n + c, n + b]  # the ±y caps with opposite winding
    for i in range(n):
        j = (i + 1) % n
        idx += [i, j, n + j, i, n + j, n + i]
    return verts, _orient_outward(verts, idx)


def _orient_outward(verts: list[list[float]], idx: list[int]) -> list[int]:
    v = np.array(verts)
    mid = v.mean(axis=0)
    out: list[int] = []
    for k in range(0, len(idx), 3):
        a, b, c = idx[k : k + 3]
        normal = np.cross(v[b] - v[a], v[c] - v[a])
        face = (v[a] + v[b] + v[c]) / 3 - mid
        out += [a, b, c] if np.dot(normal, face) >= 0 else [a, c, b]
    return out


def create_prism(
    client: Any,
    spec: PrismSpec,
    *,
    friction: float,
    rgba: tuple[float, ...],
    mesh_dir: Path,
    position: tuple[float, float, float] | None = None,
    orientation: tuple[float, float, float, float] | None = None,
    spinning_friction: float = 0.0,
) -> int:
    """Create the prism in ``client`` at its designed pose (or ``position``) and return the body id.

    :param spinning_friction: Bullet's torsional friction (m: torque limit per newton of normal force); the
        cell gives every prism :data:`SPINNING_PER_EDGE` × scale
    """
    half = spec.depth / 2 - HULL_MARGIN
    polys = _collision_polys(spec, HULL_MARGIN)
    if len(polys) == 1:
        col = client.createCollisionShape(client.GEOM_MESH, vertices=_prism_vertices(polys[0], half))
    else:
        col = client.createCollisionShape(client.GEOM_MESH, fileName=str(_write_obj(polys, half, mesh_dir)))
    verts, idx = _visual_mesh(spec.outline, spec.depth / 2)
    vis = client.createVisualShape(client.GEOM_MESH, vertices=verts, indices=idx, rgbaColor=list(rgba))
    pos = spec.position if position is None else position
    orn = spec.orientation if orientation is None else orientation
    body = client.createMultiBody(spec.mass, col, vis, basePosition=pos, baseOrientation=orn)
    # Friction anchors keep sticking contacts from drifting. Without them a hexagon clamped by friction
    # between two parallel faces (the arch's voussoirs) spins about the face normal by about 1 mrad/s.
    # Bullet's four contact points also give a face contact too little torsional friction when its in-plane
    # friction is nearly used up; spinning friction adds it (docs/fabrication.md, "Friction").
    kwargs: dict[str, Any] = dict(
        lateralFriction=friction, spinningFriction=spinning_friction, rollingFriction=0.0, restitution=0.0, frictionAnchor=1
    )
    if spec.mass > 0:
        # the convex-hull inertia is 30-60 % too high: set the analytic one
        kwargs.update(localInertiaDiagonal=list(spec.inertia_diag), activationState=client.ACTIVATION_STATE_DISABLE_SLEEPING)
    client.changeDynamics(body, -1, **kwargs)
    return body


def block_friction(mu: float) -> float:
    """Per-body lateral friction: Bullet multiplies the two bodies' coefficients, so use √μ."""
    return math.sqrt(mu)
