"""Our own URDF of the ABB GoFa CRB 15000-5/0.95 with a suction tool.

Kinematics (joint origins, axes, limits, speeds) are the published numbers of
the ros-industrial ``abb_crb15000_support`` macro ``crb15000_5_95_macro.xacro``
(Apache-2.0), cross-checked against the modified-DH table of the CRB 15000; they
are facts, typed in here, and no file or mesh was copied. Link shapes are
primitives and link masses are guesses (about 27 kg in total, the datasheet's
robot weight): ABB publishes neither. The suction tool is ours.

Zero pose: upper arm vertical, forearm along +x, flange normal +x, so the TCP
sits at (0.571 + TOOL_LENGTH, 0, 0.899) in the base frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

#: joint name, parent, child, origin xyz (m), axis, lower, upper (deg), speed (deg/s)
JOINTS: tuple[tuple[str, str, str, tuple[float, float, float], str, float, float, float], ...] = (
    ("joint_1", "base_link", "link_1", (0.0, 0.0, 0.265), "0 0 1", -180.0, 180.0, 125.0),
    ("joint_2", "link_1", "link_2", (0.0, 0.0, 0.0), "0 1 0", -180.0, 180.0, 125.0),
    ("joint_3", "link_2", "link_3", (0.0, 0.0, 0.444), "0 1 0", -225.0, 85.0, 140.0),
    ("joint_4", "link_3", "link_4", (0.0, 0.0, 0.110), "1 0 0", -180.0, 180.0, 200.0),
    ("joint_5", "link_4", "link_5", (0.470, 0.0, 0.0), "0 1 0", -180.0, 180.0, 200.0),
    ("joint_6", "link_5", "link_6", (0.101, 0.0, 0.080), "1 0 0", -180.0, 180.0, 200.0),
)
#: flange at the axis-6 origin; tool0 z out of the flange (ROS-Industrial convention)
TOOL0_RPY = (0.0, math.pi / 2, 0.0)
#: suction tool: 0.04 m adapter + 0.09 m shaft + 0.02 m bellows cup (our design)
TOOL_LENGTH = 0.15
TOOL_RADIUS = 0.016
CUP_RADIUS = 0.02  # fits inside the 0.025 m half-waist of an hourglass at scale 0.05
PAYLOAD_KG = 5.0  # CRB 15000-5/0.95: 5 kg payload, 0.95 m reach
EFFORT_NM = 150.0  # a guess; motors are position controlled, so it only caps the holding torque

#: pybullet link indices (= joint indices) of the generated URDF
ARM_JOINTS = (0, 1, 2, 3, 4, 5)
FLANGE_LINK, TOOL0_LINK, SUCTION_LINK, TCP_LINK = 6, 7, 8, 9


@dataclass(frozen=True)
class Prim:
    """A primitive shape in a link frame: a cylinder (radius, length) or a box (size)."""

    kind: str
    size: tuple[float, ...]
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)


_ALONG_Y = (math.pi / 2, 0.0, 0.0)  # cylinder axis z -> y
_ALONG_X = (0.0, math.pi / 2, 0.0)  # cylinder axis z -> x
#: primitive sizes are guesses from product photos, not ABB data
LINKS: dict[str, tuple[float, tuple[Prim, ...]]] = {
    "base_link": (7.0, (Prim("cylinder", (0.09, 0.265), (0.0, 0.0, 0.1325)),)),
    "link_1": (4.0, (Prim("cylinder", (0.075, 0.17), (0.0, 0.0, 0.0), _ALONG_Y),)),
    "link_2": (6.0, (Prim("cylinder", (0.06, 0.30), (0.0, 0.0, 0.222)),)),
    "link_3": (
        3.0,
        (Prim("cylinder", (0.065, 0.15), (0.0, 0.0, 0.0), _ALONG_Y), Prim("box", (0.09, 0.09, 0.06), (0.0, 0.0, 0.075))),
    ),
    "link_4": (3.0, (Prim("cylinder", (0.05, 0.32), (0.235, 0.0, 0.0), _ALONG_X),)),
    "link_5": (
        2.5,
        (
            Prim("cylinder", (0.05, 0.11), (0.0, 0.0, 0.0), _ALONG_Y),
            Prim("cylinder", (0.045, 0.06), (0.03, 0.0, 0.08), _ALONG_X),
        ),
    ),
    "link_6": (1.0, (Prim("cylinder", (0.04, 0.04), (-0.02, 0.0, 0.0), _ALONG_X),)),
    "suction_tool": (
        0.4,
        (
            Prim("cylinder", (0.03, 0.04), (0.0, 0.0, 0.02)),
            Prim("cylinder", (TOOL_RADIUS, 0.09), (0.0, 0.0, 0.085)),
            # the cup stops 1 mm short of the TCP so it never presses into a held block
            Prim("cylinder", (CUP_RADIUS, 0.019), (0.0, 0.0, 0.1395)),
        ),
    ),
}


def _inertia(mass: float, prim: Prim) -> tuple[float, float, float]:
    """Diagonal inertia of a solid primitive in its own frame."""
    if prim.kind == "cylinder":
        r, h = prim.size
        side = mass * (3 * r * r + h * h) / 12.0
        return side, side, 0.5 * mass * r * r
    x, y, z = prim.size
    return mass * (y * y + z * z) / 12, mass * (x * x + z * z) / 12, mass * (x * x + y * y) / 12


def _geometry(prim: Prim) -> str:
    if prim.kind == "cylinder":
        return f'<cylinder radius="{prim.size[0]}" length="{prim.size[1]}"/>'
    return '<box size="{} {} {}"/>'.format(*prim.size)


def _fmt(v: tuple[float, ...]) -> str:
    return " ".join(f"{x:.6g}" for x in v)


def _link_xml(name: str, mass: float, prims: tuple[Prim, ...], rgba: str) -> str:
    # inertial of the first (largest) primitive: close enough under position control
    main = prims[0]
    ixx, iyy, izz = _inertia(mass, main)
    parts = [
        f'  <link name="{name}">',
        f'    <inertial><origin xyz="{_fmt(main.xyz)}" rpy="{_fmt(main.rpy)}"/><mass value="{mass}"/>'
        f'<inertia ixx="{ixx:.6g}" ixy="0" ixz="0" iyy="{iyy:.6g}" iyz="0" izz="{izz:.6g}"/></inertial>',
    ]
    for prim in prims:
        origin = f'<origin xyz="{_fmt(prim.xyz)}" rpy="{_fmt(prim.rpy)}"/>'
        parts.append(
            f"    <visual>{origin}<geometry>{_geometry(prim)}</geometry>"
            f'<material name="{name}_mat"><color rgba="{rgba}"/></material></visual>'
        )
        parts.append(f"    <collision>{origin}<geometry>{_geometry(prim)}</geometry></collision>")
    parts.append("  </link>")
    return "\n".join(parts)


def _frame_link(name: str) -> str:
    # a tiny inertial: without one pybullet silently gives the link 1 kg
    return (
        f'  <link name="{name}"><inertial><mass value="1e-4"/>'
        '<inertia ixx="1e-8" ixy="0" ixz="0" iyy="1e-8" iyz="0" izz="1e-8"/></inertial></link>'
    )


def _fixed(name: str, parent: str, child: str, xyz: tuple[float, ...], rpy: tuple[float, ...]) -> str:
    return (
        f'  <joint name="{name}" type="fixed"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{_fmt(xyz)}" rpy="{_fmt(rpy)}"/></joint>'
    )


def gofa_urdf() -> str:
    """The URDF text of the GoFa CRB 15000-5/0.95 with our suction tool and a ``tcp`` link."""
    grey, white = "0.55 0.57 0.6 1", "0.93 0.93 0.93 1"
    out = [
        '<?xml version="1.0"?>',
        "<!-- GoFa CRB 15000-5/0.95, generated by sb3_span.envs.fabrication.robot. Joint frames, axes and",
        "     limits: ros-industrial abb_crb15000_support (Apache-2.0), typed in from the published numbers;",
        "     primitive shapes, masses and the suction tool are our own guesses. -->",
        '<robot name="gofa_crb15000_5_95">',
    ]
    for i, (name, (mass, prims)) in enumerate(LINKS.items()):
        if name != "suction_tool":
            out.append(_link_xml(name, mass, prims, grey if i % 2 else white))
    for name, parent, child, xyz, axis, lo, hi, vel in JOINTS:
        out.append(
            f'  <joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{_fmt(xyz)}" rpy="0 0 0"/><axis xyz="{axis}"/>'
            f'<limit lower="{math.radians(lo):.6f}" upper="{math.radians(hi):.6f}" '
            f'effort="{EFFORT_NM}" velocity="{math.radians(vel):.4f}"/></joint>'
        )
    mass, prims = LINKS["suction_tool"]
    out += [
        _frame_link("flange"),
        _fixed("link_6-flange", "link_6", "flange", (0, 0, 0), (0, 0, 0)),
        _frame_link("tool0"),
        _fixed("flange-tool0", "flange", "tool0", (0, 0, 0), TOOL0_RPY),
        _link_xml("suction_tool", mass, prims, "0.2 0.2 0.22 1"),
        _fixed("tool0-suction_tool", "tool0", "suction_tool", (0, 0, 0), (0, 0, 0)),
        _frame_link("tcp"),
        _fixed("suction_tool-tcp", "suction_tool", "tcp", (0, 0, TOOL_LENGTH), (0, 0, 0)),
        "</robot>",
        "",
    ]
    return "\n".join(out)


def joint_limits() -> tuple[list[float], list[float]]:
    """Lower and upper limits of the six arm joints in radians."""
    return [math.radians(j[5]) for j in JOINTS], [math.radians(j[6]) for j in JOINTS]


def zero_pose_tcp() -> tuple[float, float, float]:
    """TCP position at the zero pose from the published joint offsets (base frame)."""
    x = sum(j[3][0] for j in JOINTS) + TOOL_LENGTH
    z = sum(j[3][2] for j in JOINTS)
    return x, 0.0, z


def shipped_urdf_path() -> Path:
    """The copy of :func:`gofa_urdf` shipped under ``data/`` (tests keep it in sync)."""
    return Path(__file__).parent / "data" / "gofa_crb15000_5_95.urdf"


def write_urdf(directory: str | Path) -> Path:
    """Write the URDF into ``directory`` and return its path."""
    path = Path(directory) / "gofa_crb15000_5_95.urdf"
    path.write_text(gofa_urdf())
    return path


def load_gofa(client: Any, urdf_path: str | Path, position: tuple[float, float, float], yaw: float) -> int:
    """Load a fixed-base GoFa into a pybullet client (``BulletClient``) and return its body id."""
    orn = client.getQuaternionFromEuler((0.0, 0.0, yaw))
    body = client.loadURDF(str(urdf_path), position, orn, useFixedBase=True)
    for j in range(client.getNumJoints(body)):
        client.changeDynamics(body, j, linearDamping=0.0, angularDamping=0.0)
    return body
