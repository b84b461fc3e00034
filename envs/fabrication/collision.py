"""Collision queries for planning in a kinematic (never stepped) pybullet client.

``getClosestPoints`` works without stepping, but it ignores collision filters,
so this checker keeps its own allowed pairs: the robot base against the table
(it is bolted there), the suction tool against the block it holds or is about to
grasp, and near-contact (a fraction of a millimetre) between a held block and
the structure it is slid into. Link AABBs are compared first (a broad phase):
each narrow-phase query costs several microseconds of Python call overhead.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from itertools import pairwise
from typing import Any

import numpy as np

from sb3_span.envs.fabrication.ik import get_joints, set_joints, tcp_pose
from sb3_span.envs.fabrication.robot import SUCTION_LINK, joint_limits

#: links that touch a held block by design (wrist, flange, tool): not checked against it
_GRIP_LINKS = frozenset({4, 5, 6, 7, 8, 9})
#: pybullet link index -> rigid group along the chain (tool rigid with link_6)
_GROUP = {-1: 0, 0: 1, 1: 2, 2: 3, 3: 4, 4: 5, 5: 6, SUCTION_LINK: 6}
_LINKS = tuple(sorted(_GROUP))


Box = tuple[tuple[float, float, float], tuple[float, float, float]]


def _overlap(a: Box, b: Box, pad: float) -> bool:
    """Whether two AABBs (lo, hi) come within ``pad`` of each other (plain floats: numpy is slower here)."""
    (a0, a1), (b0, b1) = a, b
    return (
        a0[0] - pad <= b1[0]
        and b0[0] - pad <= a1[0]
        and a0[1] - pad <= b1[1]
        and b0[1] - pad <= a1[1]
        and a0[2] - pad <= b1[2]
        and b0[2] - pad <= a1[2]
    )


def _union(boxes: Iterable[Box]) -> Box:
    los, his = zip(*boxes, strict=True)
    return tuple(map(min, zip(*los, strict=True))), tuple(map(max, zip(*his, strict=True)))  # type: ignore[return-value]


class CollisionChecker:
    """State validity for one arm in the planning client.

    Obstacles must not move while a checker is in use (their boxes are cached).

    :param client: kinematic pybullet client
    :param robot: the planning arm's body id
    :param obstacles: static bodies (table, ground pieces, placed blocks, the other arm)
    :param safety: clearance (m) the arm must keep from obstacles
    :param block_tolerance: penetration (m) tolerated between a held block and obstacles
    :param self_pairs: link pairs checked for self collision (default: :func:`self_collision_pairs`)
    """

    def __init__(
        self,
        client: Any,
        robot: int,
        obstacles: Iterable[int],
        safety: float = 0.005,
        block_tolerance: float = 5e-4,
        self_pairs: list[tuple[int, int]] | None = None,
    ) -> None:
        self.client, self.robot = client, robot
        self.obstacles = list(obstacles)
        self.safety, self.block_tolerance = safety, block_tolerance
        self.attached: tuple[int, tuple] | None = None
        self.ignored: set[int] = set()
        self.n_checks = 0
        self.self_pairs = self_collision_pairs(client, robot) if self_pairs is None else self_pairs
        lo, hi = joint_limits()
        self.lower, self.upper = np.array(lo) - 1e-9, np.array(hi) + 1e-9
        self._cache: list[tuple[int, Box, list[Box]]] | None = None

    def attach(self, block: int, tcp_to_block: tuple) -> None:
        """Carry ``block`` at ``tcp_to_block`` (position, quaternion) relative to the TCP."""
        self.attached = (block, tcp_to_block)

    def detach(self) -> None:
        """Stop carrying a block."""
        self.attached = None

    def set_config(self, q: Sequence[float] | np.ndarray) -> None:
        """Put the arm (and any carried block) into configuration ``q``."""
        set_joints(self.client, self.robot, q)
        if self.attached is not None:
            block, rel = self.attached
            pos, orn = tcp_pose(self.client, self.robot)
            bpos, born = self.client.multiplyTransforms(pos, orn, rel[0], rel[1])
            self.client.resetBasePositionAndOrientation(block, bpos, born)

    def is_valid(self, q: Sequence[float] | np.ndarray) -> bool:
        """True when ``q`` is inside the limits and collision free (self, obstacles, carried block)."""
        self.n_checks += 1
        qa = np.asarray(q, float)
        if np.any(qa < self.lower) or np.any(qa > self.upper):
            return False
        self.set_config(qa)
        boxes = {link: self._box(self.robot, link) for link in _LINKS}
        return not (self._self_collision(boxes) or self._arm_collision(boxes) or self._block_collision())

    def _box(self, body: int, link: int = -1) -> Box:
        return self.client.getAABB(body, link)

    def _obstacle_boxes(self) -> list[tuple[int, Box, list[Box]]]:
        """(body, whole-body box, link boxes) of every obstacle, computed once."""
        if self._cache is None:
            self._cache = []
            for b in self.obstacles:
                links = [self._box(b, link) for link in range(-1, self.client.getNumJoints(b))]
                self._cache.append((b, _union(links), links))
        return self._cache

    def _self_collision(self, boxes: dict[int, Box]) -> bool:
        c, r = self.client, self.robot
        for a, b in self.self_pairs:
            if _overlap(boxes[a], boxes[b], 0.0) and c.getClosestPoints(r, r, 0.0, linkIndexA=a, linkIndexB=b):
                return True
        return False

    def _arm_collision(self, boxes: dict[int, Box]) -> bool:
        moving = [box for link, box in boxes.items() if link != -1]  # the base never moves
        whole = _union(moving)
        for body, body_box, link_boxes in self._obstacle_boxes():
            if body in self.ignored or not _overlap(whole, body_box, self.safety):
                continue
            if not any(_overlap(m, o, self.safety) for m in moving for o in link_boxes):
                continue
            for pt in self.client.getClosestPoints(self.robot, body, self.safety):
                if pt[3] != -1:  # the base's contact with the table is by design
                    return True
        return False

    def _block_collision(self) -> bool:
        if self.attached is None:
            return False
        block = self.attached[0]
        box = self._box(block)
        for body, body_box, link_boxes in self._obstacle_boxes():
            if body == block or body in self.ignored or not _overlap(box, body_box, 0.0):
                continue
            if not any(_overlap(box, o, 0.0) for o in link_boxes):
                continue
            if any(pt[8] < -self.block_tolerance for pt in self.client.getClosestPoints(block, body, 0.0)):
                return True
        for pt in self.client.getClosestPoints(block, self.robot, 0.0):
            if pt[4] not in _GRIP_LINKS and pt[8] < -self.block_tolerance:
                return True
        return False

    def check_path(self, path: Sequence[Sequence[float]], resolution: float = 0.01) -> bool:
        """Check every state of ``path`` densified to ``resolution`` rad (max-norm) per step."""
        return all(self.is_valid(q) for q in densify(path, resolution))


def self_collision_pairs(client: Any, robot: int) -> list[tuple[int, int]]:
    """Link pairs two or more joints apart that do not touch at the zero pose (checked for self collision)."""
    saved = get_joints(client, robot)
    set_joints(client, robot, np.zeros(6))
    pairs = []
    for i, a in enumerate(_LINKS):
        for b in _LINKS[i + 1 :]:
            if abs(_GROUP[a] - _GROUP[b]) >= 2 and not client.getClosestPoints(robot, robot, 0.0, linkIndexA=a, linkIndexB=b):
                pairs.append((a, b))
    set_joints(client, robot, saved)
    return pairs


def densify(path: Sequence[Sequence[float] | np.ndarray], resolution: float) -> list[np.ndarray]:
    """Linearly interpolate a joint path so no joint moves more than ``resolution`` per step."""
    pts = [np.asarray(q, float) for q in path]
    out = [pts[0]]
    for a, b in pairwise(pts):
        n = max(1, int(np.ceil(np.max(np.abs(b - a)) / resolution)))
        out += [a + (b - a) * (k / n) for k in range(1, n + 1)]
    return out
