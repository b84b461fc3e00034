"""Reading and validating a structure JSON (numpy only, no pybullet).

The simulator writes a structure as lattice polygons (edge length 1, y up) with
ground pieces first and placed blocks carrying their placement ``order`` and the
``arm`` that placed them. Every check here raises :class:`ValueError` with a
message that names the bad value and what is allowed; the CLI prints exactly
that message.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sb3_span.envs import lattice as lt
from sb3_span.envs.blocks import BLOCK_TYPES, block_shape
from sb3_span.envs.fabrication.geometry import clean_polygon
from sb3_span.envs.polygons import check_no_overlap, parse_polygon

SUPPORTS = ("ground", "free", "held")
ARMS = (0, 1)


@dataclass(frozen=True)
class BlockSpec:
    """One block of a structure in lattice units.

    :param vertices: cleaned counter-clockwise corners, shape (n, 2)
    :param raw_vertices: the vertices exactly as given (kept for the LP and the report)
    :param support: ``"ground"``, ``"free"`` or ``"held"``
    :param kind: block type, ``"ground"`` for ground pieces
    :param order: 0-based placement index (None for ground pieces)
    :param arm: the arm that places it (None for ground pieces)
    :param index: position in the JSON ``blocks`` list
    """

    vertices: np.ndarray
    raw_vertices: list[list[float]]
    support: str
    kind: str
    order: int | None
    arm: int | None
    index: int


@dataclass
class Design:
    """A parsed structure: ground pieces, blocks in placement order and LP parameters."""

    ground: list[BlockSpec]
    blocks: list[BlockSpec]
    mu: float
    raw: dict[str, Any] = field(repr=False)


def load_design(path: str | Path) -> Design:
    """Read and validate a structure JSON file.

    :raises ValueError: missing file, malformed JSON or an invalid structure.
    """
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"structure file {str(p)!r} is a folder; give a structure JSON file")
    if not p.is_file():
        raise ValueError(f"structure file {str(p)!r} does not exist (expected a structure JSON file)")
    try:
        data = json.loads(p.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"structure file {str(p)!r} is not valid JSON: {exc}") from None
    return parse_design(data)


def parse_design(data: Any) -> Design:
    """Validate a structure dict (the simulator's export) and return a :class:`Design`."""
    if hasattr(data, "to_dict") and not isinstance(data, Mapping):
        data = data.to_dict()  # an env episode object exporting the same format
    if not isinstance(data, Mapping):
        raise ValueError(f"structure must be a JSON object with a 'blocks' list, got {type(data).__name__}")
    blocks = data.get("blocks")
    if not isinstance(blocks, list) or not blocks:
        raise ValueError("structure needs a non-empty 'blocks' list")
    mu = _number(data.get("mu", 0.7), "mu")
    if mu <= 0:
        raise ValueError(f"mu = {mu} is not allowed: the friction coefficient must be > 0")
    specs = [_parse_block(b, i) for i, b in enumerate(blocks)]
    ground = [s for s in specs if s.support == "ground"]
    placed = sorted((s for s in specs if s.support != "ground"), key=_placement_order)
    if not ground:
        raise ValueError("structure has no block with support 'ground': at least one ground piece is needed")
    orders = [s.order for s in placed]
    if orders != list(range(len(placed))):
        raise ValueError(f"block orders {orders} are not allowed: they must be 0, 1, ..., n-1 without gaps")
    check_no_overlap([s.vertices for s in specs])  # the simulator's check: blocks touch, never overlap
    return Design(ground=ground, blocks=placed, mu=mu, raw=dict(data))


def _number(value: Any, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{name} = {value!r} is not allowed: expected a finite number")
    return float(value)


def _parse_block(block: Any, index: int) -> BlockSpec:
    where = f"blocks[{index}]"
    if not isinstance(block, Mapping):
        raise ValueError(f"{where} must be an object with 'vertices' and 'support', got {block!r}")
    support = block.get("support")
    if support not in SUPPORTS:
        raise ValueError(f"{where}: support {support!r} is not allowed; use one of {list(SUPPORTS)}")
    # the simulator's polygon checks (pairs of finite numbers, >= 3 corners, no self-intersection, size limit)
    poly = parse_polygon(block.get("vertices"), where)
    raw = [[float(x), float(y)] for x, y in block["vertices"]]
    try:
        poly = clean_polygon(poly)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    if support == "ground":
        return BlockSpec(poly, raw, support, "ground", None, None, index)
    kind = block.get("type")
    if kind not in BLOCK_TYPES:
        raise ValueError(f"{where}: block type {kind!r} is not allowed; use one of {list(BLOCK_TYPES)}")
    if not _has_shape_of(poly, kind):
        raise ValueError(
            f"{where}: its vertices are not a {kind} of the lattice (in that orientation, edge 1): the "
            "type does not match the vertices"
        )
    order, arm = block.get("order"), block.get("arm")
    if isinstance(order, bool) or not isinstance(order, int) or order < 0:
        raise ValueError(f"{where}: order {order!r} is not allowed; expected an integer >= 0")
    if arm not in ARMS or isinstance(arm, bool):
        raise ValueError(f"{where}: arm {arm!r} is not allowed; use 0 or 1")
    return BlockSpec(poly, raw, support, kind, order, int(arm), index)


def _has_shape_of(poly: np.ndarray, kind: str) -> bool:
    """Whether the cleaned polygon ``poly`` is the lattice block ``kind`` moved (not turned or scaled)."""
    shape = clean_polygon(lt.to_real(np.array(block_shape(kind).boundary(), dtype=float)))
    if len(shape) != len(poly):
        return False
    ours, theirs = poly - poly.mean(axis=0), shape - shape.mean(axis=0)
    return all(np.min(np.linalg.norm(theirs - v, axis=1)) < 1e-6 for v in ours)


def _placement_order(spec: BlockSpec) -> int:
    assert spec.order is not None  # _parse_block gives every non-ground block an integer order
    return spec.order


def check_scale(scale: float, name: str = "scale", unit: str = "length in metres") -> float:
    """Return ``scale`` as float, or raise when it is not a positive finite number (a ``unit``)."""
    value = _number(scale, name)
    if value <= 0:
        raise ValueError(f"{name} = {value} is not allowed: it must be a positive {unit}")
    return value


def hexagon(cx: float, cy: float) -> list[list[float]]:
    """Lattice hexagon of side 1 centred at (cx, cy), counter-clockwise."""
    return [[cx + math.cos(math.pi / 3 * k), cy + math.sin(math.pi / 3 * k)] for k in range(6)]


def down_triangle(x_left: float) -> list[list[float]]:
    """Ground triangle pointing down with its flat unit top on y = 0 from x_left to x_left + 1."""
    h = math.sqrt(3) / 2
    return [[x_left + 0.5, -h], [x_left + 1.0, 0.0], [x_left, 0.0]]
