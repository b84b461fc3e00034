"""The contact generators of the stability LP: application points and unit forces of one contact side.

Every contact side contributes its two end points, moved inward by ``kernel / 2`` of the side length; at each
point the force of the older piece on the newer one is ``a (n + mu t) + b (n - mu t)`` with ``a, b >= 0``
(generator form: compression only and Coulomb friction, exact in 2-D). These array forms serve figures,
tests and benchmarks; :class:`~sb3_span.envs.stability.StabilityModel` builds the same columns in plain floats.
"""

from __future__ import annotations

import numpy as np


def contact_generators(p0, p1, normal, mu: float, kernel: float) -> tuple[np.ndarray, np.ndarray]:
    """Application points (4, 2) and unit-generator force vectors (4, 2) of one contact segment.

    ``normal`` points from the supporting piece into the supported one; the segment's end points move
    inward by ``kernel / 2`` of its length (the paper code's safety kernel).
    """
    as_row = lambda v: np.asarray(v, float).reshape(1, 2)  # noqa: E731
    return _generators(as_row(p0), as_row(p1), as_row(normal), mu, kernel)


def _generators(p0: np.ndarray, p1: np.ndarray, n: np.ndarray, mu: float, kernel: float) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised :func:`contact_generators` over m segments: points and forces, each (4m, 2).

    Column order: segment, then end point, then generator (n + mu t, n - mu t).
    """
    m = len(p0)
    d = (0.5 * kernel) * (p1 - p0)
    points = np.empty((m, 2, 2, 2))
    points[:, 0] = (p0 + d)[:, None, :]
    points[:, 1] = (p1 - d)[:, None, :]
    t = np.empty_like(n)
    t[:, 0], t[:, 1] = -n[:, 1], n[:, 0]
    forces = np.empty((m, 2, 2, 2))
    forces[:, :, 0] = (n + mu * t)[:, None, :]
    forces[:, :, 1] = (n - mu * t)[:, None, :]
    return points.reshape(-1, 2), forces.reshape(-1, 2)
