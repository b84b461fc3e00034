"""The fabrication cell: two GoFa arms either side of a vertical build plane on a table.

Two pybullet clients hold the same scene: ``sim`` is stepped (dt 1/1000 s, 100
solver iterations, the settings that keep resting stacks from creeping) and
``plan`` is kinematic and never stepped, for IK and collision queries. World
frame: table top at z = 0, build plane y = 0 (lattice x → world x, lattice y →
world z, prisms extruded along y), arm 0 at y < 0 facing +y, arm 1 at y > 0
facing −y, a pick station on the table beside each arm.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import shutil
import sys
import tempfile
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sb3_span.envs.fabrication.design import Design, check_scale
from sb3_span.envs.fabrication.ik import set_joints
from sb3_span.envs.fabrication.prisms import SPINNING_PER_EDGE, PlaneMap, block_friction, create_prism, prism_spec
from sb3_span.envs.fabrication.robot import ARM_JOINTS, load_gofa, write_urdf
from sb3_span.envs.fabrication.suction import quat_product, rotation_vector

#: colours of blocks by the arm that places them, ground grey
_ARM_RGBA = ((0.95, 0.55, 0.15, 1.0), (0.2, 0.5, 0.9, 1.0))
_GROUND_RGBA = (0.55, 0.55, 0.55, 1.0)
#: a folded arm pose clear of the build plane (J2 leaning back, elbow and wrist bent)
HOME_Q = (0.0, -0.35, 0.9, 0.0, 1.0, 0.0)


#: the arm bases' distances from the build plane a cell may have (m)
ARM_Y_RANGE = (0.3, 1.5)


@dataclass(frozen=True)
class CellConfig:
    """Cell geometry and block material.

    :param scale: lattice edge length in metres (hexagon side; 0.05 m gives 0.2 kg blocks)
    :param depth: prism depth along world y in metres
    :param density: effective block density in kg/m³ (3D-printed PLA with partial infill)
    :param arm_y: distance of each arm base from the build plane (m, in :data:`ARM_Y_RANGE`); each arm grips the
        face of a block on its side, so for deeper prisms set it back by half the extra depth (0.575 for 0.1 m:
        the arms then grip the faces at the distance they grip 5 cm faces)
    :param plane_z: height of the lattice line y = 0 above the table (m)
    :param pick_x: |x| of the pick stations (m); arm 0's at −x, arm 1's at +x
    :param pick_y: |y| of the pick stations (m)
    """

    scale: float = 0.05
    depth: float = 0.05
    density: float = 600.0
    arm_y: float = 0.55
    plane_z: float = 0.30
    pick_x: float = 0.40
    pick_y: float = 0.45

    def __post_init__(self) -> None:
        for name in ("scale", "depth"):
            check_scale(getattr(self, name), name)
        check_scale(self.density, "density", "density in kg/m^3")
        lo, hi = ARM_Y_RANGE
        if not (isinstance(self.arm_y, (int, float)) and not isinstance(self.arm_y, bool) and lo <= self.arm_y <= hi):
            raise ValueError(
                f"arm_y = {self.arm_y!r} is not allowed: it must be in [{lo}, {hi}] m (each arm base's distance from "
                "the build plane; the GoFa reaches 0.95 m)"
            )


@contextlib.contextmanager
def _quiet_fds(fds: tuple[int, ...] = (1, 2)):
    """pybullet's C code prints banners ("build time", "argv[0]=") on stdout and stderr: silence them."""
    try:
        saved = [os.dup(fd) for fd in fds]
    except OSError:
        yield
        return
    sys.stdout.flush()
    sys.stderr.flush()
    with open(os.devnull, "w") as null:
        for fd in fds:
            os.dup2(null.fileno(), fd)
        try:
            yield
        finally:
            for fd, old in zip(fds, saved, strict=True):
                os.dup2(old, fd)
                os.close(old)


def connect() -> Any:
    """A headless pybullet client (``BulletClient`` in DIRECT mode)."""
    with _quiet_fds():
        import pybullet
        from pybullet_utils.bullet_client import BulletClient

        return BulletClient(connection_mode=pybullet.DIRECT)


def arm_base(index: int, cfg: CellConfig) -> tuple[tuple[float, float, float], float]:
    """Base position and yaw of arm ``index``: both face the build plane."""
    sign = -1.0 if index == 0 else 1.0
    return (0.0, sign * cfg.arm_y, 0.0), -sign * math.pi / 2


def pick_station(index: int, cfg: CellConfig) -> tuple[float, float]:
    """World (x, y) of arm ``index``'s pick station on the table."""
    sign = -1.0 if index == 0 else 1.0
    return sign * cfg.pick_x, sign * cfg.pick_y


class Cell:
    """Both clients with table, arms, ground bases and pedestals for one structure.

    :param structure: parsed structure (lattice units)
    :param cfg: geometry and material
    :param mu: block-block friction the LP assumes (each body gets √μ)
    """

    def __init__(self, structure: Design, cfg: CellConfig, dt: float = 1e-3, solver_iterations: int = 100) -> None:
        self.cfg, self.structure = cfg, structure
        self.mu, self.friction = structure.mu, block_friction(structure.mu)
        self.spinning = SPINNING_PER_EDGE * cfg.scale
        self.tmp = Path(tempfile.mkdtemp(prefix="sb3_span_fab_"))
        self.urdf = write_urdf(self.tmp)
        self.plane = self._plane_map(structure, cfg)
        self.specs = [prism_spec(b.vertices, self.plane, cfg.density) for b in structure.blocks]
        self.sim, self.plan = connect(), connect()
        self.sim.setGravity(0, 0, -9.81)
        self.sim.setPhysicsEngineParameter(fixedTimeStep=dt, numSolverIterations=solver_iterations)
        self.dt = dt
        self.robots: dict[str, list[int]] = {}
        self.static: dict[str, list[int]] = {}
        for name, client in (("sim", self.sim), ("plan", self.plan)):
            self.static[name] = self._build_static(client)
            self.robots[name] = [load_gofa(client, self.urdf, *arm_base(i, cfg)) for i in range(2)]
            for r in self.robots[name]:
                set_joints(client, r, HOME_Q)
        for r in self.robots["sim"]:
            self.hold_joints(r, HOME_Q)
        self.blocks: dict[str, dict[int, int]] = {"sim": {}, "plan": {}}
        #: called before every physics step (the force-controlled holds apply their wrench here)
        self.before_step: list[Callable[[], None]] = []

    @staticmethod
    def _plane_map(structure: Design, cfg: CellConfig) -> PlaneMap:
        xs = np.concatenate([b.vertices[:, 0] for b in structure.ground + structure.blocks])
        return PlaneMap(cfg.scale, cfg.depth, 0.5 * (xs.min() + xs.max()), cfg.plane_z)

    def _build_static(self, client: Any) -> list[int]:
        """Table, ground pieces and a pedestal under each ground piece."""
        half = (1.0, 1.0, 0.025)
        col = client.createCollisionShape(client.GEOM_BOX, halfExtents=half)
        vis = client.createVisualShape(client.GEOM_BOX, halfExtents=half, rgbaColor=(0.75, 0.68, 0.55, 1))
        table = client.createMultiBody(0, col, vis, basePosition=(0, 0, -half[2]))
        client.changeDynamics(
            table, -1, lateralFriction=self.friction, restitution=0.0, frictionAnchor=1, spinningFriction=self.spinning
        )
        bodies = [table]
        for g in self.structure.ground:
            spec = prism_spec(g.vertices, self.plane, self.cfg.density, static=True)
            bodies.append(
                create_prism(
                    client, spec, friction=self.friction, rgba=_GROUND_RGBA, mesh_dir=self.tmp, spinning_friction=self.spinning
                )
            )
            bodies.append(self._pedestal(client, np.array([self.plane.point(v) for v in g.vertices])))
        return bodies

    def _pedestal(self, client: Any, outline: np.ndarray) -> int:
        """A box from the table up to the lowest point of a ground piece (world x-z outline)."""
        bottom = float(outline[:, 1].min())
        low = outline[outline[:, 1] < bottom + 1e-3, 0]
        width = max(float(low.max() - low.min()), 0.02)
        half = (width / 2, self.cfg.depth / 2 - 0.002, max(bottom, 2e-3) / 2)
        col = client.createCollisionShape(client.GEOM_BOX, halfExtents=half)
        vis = client.createVisualShape(client.GEOM_BOX, halfExtents=half, rgbaColor=(0.4, 0.4, 0.42, 1))
        return client.createMultiBody(0, col, vis, basePosition=(float(low.mean()), 0, half[2]))

    def spawn_block(self, order: int, position: tuple, orientation: tuple) -> int:
        """Create block ``order`` in both clients at the given pose; returns the sim body id."""
        spec = self.specs[order]
        arm = self.structure.blocks[order].arm or 0
        for name, client in (("sim", self.sim), ("plan", self.plan)):
            s = spec if name == "sim" else dataclasses.replace(spec, mass=0.0)
            self.blocks[name][order] = create_prism(
                client,
                s,
                friction=self.friction,
                rgba=_ARM_RGBA[arm],
                mesh_dir=self.tmp,
                position=position,
                orientation=orientation,
                spinning_friction=self.spinning,
            )
        return self.blocks["sim"][order]

    def hold_joints(self, robot: int, q: tuple | np.ndarray) -> None:
        """Position-control the sim arm at ``q`` (strong motors keep it from sagging between resets)."""
        self.sim.setJointMotorControlArray(
            robot, list(ARM_JOINTS), self.sim.POSITION_CONTROL, targetPositions=list(map(float, q)), forces=[2000.0] * 6
        )

    def sync_plan(self) -> None:
        """Copy arm joints and block poses from the stepped client into the planning client."""
        for rs, rp in zip(self.robots["sim"], self.robots["plan"], strict=True):
            set_joints(self.plan, rp, [self.sim.getJointState(rs, j)[0] for j in ARM_JOINTS])
        for order, body in self.blocks["sim"].items():
            pos, orn = self.sim.getBasePositionAndOrientation(body)
            self.plan.resetBasePositionAndOrientation(self.blocks["plan"][order], pos, orn)

    def keep_in_plane(self, orders: Iterable[int]) -> None:
        """Hold the blocks ``orders`` in the build plane: their depth (world y) at the design's, their orientation
        turned about y only, their velocity along y and turning about x and z removed. The 2-D agreement mode of
        fabrication runs it before each physics step on the placed blocks: a planar joint, as the 2-D LP
        assumes (velocities alone are not enough: each step's contact impulses would creep out of the plane)."""
        sim, bodies, specs = self.sim, self.blocks["sim"], self.specs
        # bound once: the client's attribute lookup makes a new partial each time, at every step of every block
        get_pose, set_pose = sim.getBasePositionAndOrientation, sim.resetBasePositionAndOrientation
        get_velocity, set_velocity = sim.getBaseVelocity, sim.resetBaseVelocity
        for order in orders:
            body, spec = bodies[order], specs[order]
            pos, orn = get_pose(body)
            turn_y = rotation_vector(spec.orientation, orn)[1]  # the design's pose -> now, about world y
            in_plane = quat_product((0.0, math.sin(turn_y / 2), 0.0, math.cos(turn_y / 2)), spec.orientation)
            set_pose(body, (pos[0], spec.position[1], pos[2]), in_plane)
            (vx, _, vz), (_, wy, _) = get_velocity(body)
            set_velocity(body, (vx, 0.0, vz), (0.0, wy, 0.0))

    def step_once(self) -> None:
        """One physics step, after the :attr:`before_step` hooks (external forces last one step only)."""
        for hook in self.before_step:
            hook()
        self.sim.stepSimulation()

    def step(self, seconds: float) -> None:
        """Advance the physics by ``seconds`` of simulated time."""
        for _ in range(max(0, int(round(seconds / self.dt)))):  # noqa: RUF046
            self.step_once()

    def render(self, width: int = 160, height: int = 120) -> np.ndarray:
        """An RGB frame from the headless tiny renderer, looking at the build plane from the front."""
        c = self.sim
        view = c.computeViewMatrix(
            cameraEyePosition=(1.45, -1.0, 0.85), cameraTargetPosition=(0, 0, 0.3), cameraUpVector=(0, 0, 1)
        )
        proj = c.computeProjectionMatrixFOV(fov=40, aspect=width / height, nearVal=0.05, farVal=5.0)
        img = c.getCameraImage(width, height, view, proj, renderer=c.ER_TINY_RENDERER)
        return np.reshape(np.asarray(img[2], dtype=np.uint8), (height, width, 4))[:, :, :3]

    def close(self) -> None:
        """Disconnect both clients and delete the temporary URDF and meshes."""
        for client in (self.sim, self.plan):
            with contextlib.suppress(Exception):
                client.disconnect()
        shutil.rmtree(self.tmp, ignore_errors=True)

    def __enter__(self) -> Cell:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
