"""Execute an assembly sequence in the cell with the env's hold protocol.

For each block, in placement order, the arm that placed it in the design
(1) releases the block it still holds, backs off and lets the physics settle
with only the other arm holding, (2) picks the new block at its pick station,
(3) carries it on a collision-free RRT-Connect path, (4) slides it into the
build plane along the prism axis, and (5) holds it while the physics runs.
At the end both arms release and the structure settles alone. The report
compares the physics verdict with the LP's.

Holds. An arm holds its block rigidly while it carries and places it. Before
one arm lets go, the other arm's hold becomes the LP's hold (``hold="press"``,
the default): the force that the stability LP needs from that arm for the
state after the release, applied through soft springs
(:meth:`Suction.press <sb3_span.envs.fabrication.suction.Suction.press>`).
Meanwhile the releasing arm lowers its block onto the structure (its hold
ramps to zero) instead of dropping it across the placing clearance.
The LP models a hold as a force it may choose, so some LP-stable states rely
on the holding arm pushing its block into the structure. A stiff position hold
does not push (``hold="rigid"``, the earlier behaviour; see
:mod:`sb3_span.envs.fabrication.holds` for the 5-hexagon arch that needs it).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from sb3_span.envs.fabrication.cell import Cell, CellConfig, pick_station
from sb3_span.envs.fabrication.design import Design, load_design, parse_design
from sb3_span.envs.fabrication.holds import lp_hold_force, partial_structure, released
from sb3_span.envs.fabrication.ik import tcp_pose
from sb3_span.envs.fabrication.motion import ArmMotion, Pose, pick_orientations, place_orientations
from sb3_span.envs.fabrication.path_planner import PlanningError, resolve_backend, seed_ompl
from sb3_span.envs.fabrication.report import (
    LPCheck,
    default_lp_check,
    lp_verdict,
    measure,
    report_notes,
    write_gif,
    write_json,
    write_pngs,
)
from sb3_span.envs.fabrication.settings import FabricationSettings
from sb3_span.envs.fabrication.suction import GRAVITY

_USE_DEFAULT: Any = object()


class Fabricator:
    """Runs one structure through the cell and builds the report.

    :param structure: parsed structure, a structure dict, or a path to a structure JSON
    :param cell_config: geometry and material (scale, depth, density, layout)
    :param lp_check: callable taking the structure dict and returning something with a boolean
        ``stable``; defaults to the simulator's LP (:func:`sb3_span.envs.polygons.check_structure`); None skips
    :param record: capture RGB frames from the tiny renderer
    """

    def __init__(
        self,
        structure: Design | Mapping[str, Any] | str | Path,
        cell_config: CellConfig | None = None,
        settings: FabricationSettings | None = None,
        lp_check: LPCheck | None = _USE_DEFAULT,
        record: bool = False,
        progress: Callable[[int, int], None] | None = None,
    ) -> None:
        if isinstance(structure, (str, Path)):
            structure = load_design(structure)
        elif not isinstance(structure, Design):
            structure = parse_design(structure)
        self.structure = structure
        self.cfg = cell_config or CellConfig()
        self.settings = settings or FabricationSettings()
        self.lp_check = default_lp_check() if lp_check is _USE_DEFAULT else lp_check
        self.record = record
        self.progress = progress  # called with (block i, of n) before each block is built
        self.frames: list[np.ndarray] = []
        self.reproducible = True

    def run(self) -> dict[str, Any]:
        """Build the structure and return the report dict (see ``docs/fabrication.md``)."""
        t0 = time.perf_counter()
        s = self.settings
        if resolve_backend(s.planner) == "ompl":
            # the first OMPL build of a process follows its seed; later ones continue OMPL's sequence
            self.reproducible = seed_ompl(s.seed)
        with Cell(self.structure, self.cfg, dt=s.dt, solver_iterations=s.solver_iterations) as cell:
            self.cell = cell
            self.targets = {k: (spec.position, spec.orientation) for k, spec in enumerate(cell.specs)}
            # the design's length (its blocks' horizontal extent, world x): what its displacement limit scales with
            xs = [float(spec.position[0]) for spec in cell.specs]
            self.length_m = max(xs) - min(xs) + 2 * self.cfg.scale if xs else 0.0  # plus a hexagon's width
            self.displacement_limit = s.displacement_limit(self.length_m)
            self.arms = [
                ArmMotion(cell, a, s.planner, s.plan_time, s.seed, s.joint_speed, self._on_state, s.plan_checks)
                for a in (0, 1)
            ]
            self.holding: dict[int, int | None] = {0: None, 1: None}
            self.placed: list[int] = []  # orders at their place, held or released (not on the table or carried)
            if s.planar:  # the 2-D agreement mode: every placed block moves in the build plane only
                cell.before_step.append(lambda: cell.keep_in_plane(self.placed))
            self._states = 0
            self._press_time = 0.0
            steps, error = self._build()
            final = self._final()
            report = self._report(steps, final, error, time.perf_counter() - t0)
        return report

    # -- protocol -------------------------------------------------------------------------------
    def _build(self) -> tuple[list[dict[str, Any]], str | None]:
        steps: list[dict[str, Any]] = []
        for order, block in enumerate(self.structure.blocks):
            if self.progress is not None:
                self.progress(order + 1, len(self.structure.blocks))
            t = time.perf_counter()
            rec: dict[str, Any] = {
                "step": order,
                "order": order,
                "block_index": block.index,
                "type": block.kind,
                "arm": block.arm,
                "support": block.support,
            }
            arm = block.arm
            assert arm is not None  # _parse_block gives every non-ground block an arm
            try:
                rec["released"] = self.holding[arm]
                rec["after_release"], rec["press"] = self._release(arm)
                self._pick_and_place(order, arm)
                self.cell.step(self.settings.hold_s)
                rec["after_hold"] = self._measure()
                rec["hold_wrench"] = self._wrenches()
            except PlanningError as exc:
                rec["error"] = str(exc)
            rec["stood"] = "error" not in rec and all(
                rec[k]["stood"] for k in ("after_release", "after_hold") if rec.get(k) is not None
            )
            rec["wall_s"] = round(time.perf_counter() - t, 3)
            steps.append(rec)
            self._capture()
            if "error" in rec:
                return steps, rec["error"]
            if not rec["stood"] and self.settings.stop_on_failure:
                return steps, f"step {order} did not stand; later steps were not executed"
        return steps, None

    def _release(self, arm: int) -> tuple[dict[str, Any] | None, dict[str, Any] | None]:
        """Release the arm's block, back the tool off and let the structure settle.

        :return: the measurement after settling, and the other arm's press (None if it holds nothing)
        """
        motion = self.arms[arm]
        order = self.holding[arm]
        if order is None:
            return None, None
        press = self._handover(arm)
        motion.suction.release()
        motion.carried = None
        self.holding[arm] = None
        pos, orn = tcp_pose(self.cell.plan, motion.plan_robot)
        retreat = self._offset(pos, orn, -self.settings.approach)
        motion.execute(motion.line(motion.q, retreat, motion.checker(0.001, ignore=[order])))
        motion.suction.restore_contacts()
        self.cell.step(self.settings.settle_s)
        return self._measure(), press

    def _handover(self, arm: int) -> dict[str, Any] | None:
        """Before ``arm`` lets go: the other arm takes up the LP's hold and ``arm`` unloads its block.

        With ``hold="press"`` both wrenches ramp over ``press_s``: ``arm`` lowers its block onto the
        structure (its hold goes to zero) instead of dropping it across the 0.2 mm placing clearance.
        With ``hold="rigid"`` the arm lets go at once.

        :return: the other arm's press record (None if it holds nothing)
        """
        rec = self._press(1 - arm)
        s, cup = self.settings, self.arms[arm].suction
        if s.hold == "press" and cup.holding:
            cup.press(np.zeros(3), np.zeros(3), s.press_stiffness, ramp_steps=self._ramp_steps())
            self.cell.step(s.press_s)
            self._press_time += s.press_s
        return rec

    def _ramp_steps(self) -> int:
        return int(round(self.settings.press_s / self.settings.dt))  # noqa: RUF046

    def _press(self, arm: int) -> dict[str, Any] | None:
        """Before the other arm lets go: the LP's hold on ``arm``'s block for the state after that release.

        With ``hold="press"`` the arm then ramps to it over ``press_s`` (force-controlled hold; a press
        already on is given the new force); :meth:`_handover` steps the physics. The record keeps the LP's
        verdict of that state and the force either way.
        """
        order = self.holding[arm]
        if order is None:
            return None
        s = self.settings
        rec: dict[str, Any] = {"arm": arm, "order": order, "applied": False}
        state = partial_structure(self.structure.raw, sorted(self.cell.blocks["sim"]), [order])
        weight_n = self.cell.specs[order].mass * GRAVITY
        limit_n = self.arms[arm].suction.max_force  # the cell's gripper bounds the LP's hold (issue #28)
        try:
            hf = lp_hold_force(state, order, s.friction_reserve, max_hold=limit_n / weight_n)
        except Exception as exc:  # the press is optional physics; the run goes on with a rigid hold
            rec.update(lp_stable=None, error=f"LP hold force unavailable ({type(exc).__name__}: {exc}); the hold stayed rigid")
            return rec
        rec["lp_stable"] = hf.stable
        if hf.beyond_limit:
            rec["error"] = (
                f"the state after the release stands in the LP only with a hold above the gripper's {limit_n:.1f} N; "
                "the hold stayed rigid"
            )
            return rec
        if not hf.stable:
            rec["error"] = "the LP says the state after the release does not stand; the hold stayed rigid"
            return rec
        force, torque = hf.world(weight_n, self.cfg.scale)
        assert hf.force_lp is not None and hf.mu is not None  # a stable HoldForce carries both (see lp_hold_force)
        rec.update(
            lp_hold=[round(v, 5) for v in hf.force_lp],
            lp_mu=round(hf.mu, 4),
            force_N=[round(float(v), 4) for v in force],
            torque_Nm=[round(float(v), 5) for v in torque],
            block_weight_N=round(weight_n, 4),
        )
        if s.hold == "press":
            self.arms[arm].suction.press(force, torque, s.press_stiffness, ramp_steps=self._ramp_steps())
            rec["applied"] = True
        return rec

    def _pick_and_place(self, order: int, arm: int) -> None:
        motion, spec, c = self.arms[arm], self.cell.specs[order], self.cell.plan
        rel_nominal, pick = self._choose_poses(order, arm)
        spawn = c.multiplyTransforms(pick[0], pick[1], rel_nominal[0], rel_nominal[1])
        body = self.cell.spawn_block(order, spawn[0], spawn[1])
        self.cell.step(0.05)  # let it settle on the table, then aim at its actual pose
        self.cell.sync_plan()
        bpos, born = self.cell.sim.getBasePositionAndOrientation(body)
        inv = c.invertTransform(*rel_nominal)
        grasp: tuple[Any, Any] = c.multiplyTransforms(bpos, born, inv[0], inv[1])  # (position, orientation)
        self._approach(motion, grasp, motion.checker(0.001, ignore=[order]))
        rel = motion.suction.grasp(body)
        motion.carried = order
        lift = self._offset(*grasp, -self.settings.approach)
        motion.execute(motion.line(motion.q, lift, motion.checker(0.001)))
        inv = c.invertTransform(*rel)
        goal = c.multiplyTransforms(spec.position, spec.orientation, inv[0], inv[1])
        self._approach(motion, goal, motion.checker(0.001))
        self.holding[arm] = order
        self.placed.append(order)

    def _approach(self, motion: ArmMotion, goal: Pose, line_chk: Any) -> None:
        """Transit to the start of a straight approach that ends at ``goal``, then run it."""
        down = motion.approach_path(goal, self.settings.approach, line_chk)
        motion.execute(motion.transit(down[0], motion.checker()))
        motion.execute(down)

    def _choose_poses(self, order: int, arm: int) -> tuple[Pose, Pose]:
        """Grasp (TCP → block) and pick pose whose place and pick approaches both have IK solutions."""
        motion, spec, c = self.arms[arm], self.cell.specs[order], self.cell.plan
        sign = -1.0 if arm == 0 else 1.0
        face = (spec.position[0], sign * self.cfg.depth / 2, spec.position[2])
        chk = motion.checker(0.001)
        px, py = pick_station(arm, self.cfg)
        for orn in place_orientations(arm):
            if not self._feasible(motion, (face, orn), chk):
                continue
            inv = c.invertTransform(face, orn)
            rel = c.multiplyTransforms(inv[0], inv[1], spec.position, spec.orientation)
            for porn in pick_orientations():
                pick = ((px, py, self.cfg.depth + 5e-4), porn)  # spawn 0.5 mm above the table
                if self._feasible(motion, pick, chk):
                    return rel, pick
        raise PlanningError(f"arm {arm}: no reachable pick/place pose pair for block {order}")

    def _feasible(self, motion: ArmMotion, goal: Pose, chk: Any) -> bool:
        """Whether a straight approach to ``goal`` can be solved now."""
        try:
            motion.approach_path(goal, self.settings.approach, chk)
        except PlanningError:
            return False
        return True

    def _offset(self, pos: Any, orn: Any, distance: float) -> Pose:
        """The pose moved by ``distance`` along its own z (tool) axis."""
        z = np.array(self.cell.plan.getMatrixFromQuaternion(orn)).reshape(3, 3)[:, 2]
        return tuple(np.asarray(pos) + distance * z), tuple(orn)

    def _final(self) -> dict[str, Any]:
        """Both arms release and back off; the structure settles alone."""
        self.final_press = None
        for arm in (0, 1):
            order = self.holding[arm]
            if order is None:
                continue
            motion = self.arms[arm]
            self.final_press = self._handover(arm) or self.final_press
            motion.suction.release()
            motion.carried = None
            self.holding[arm] = None
            pos, orn = tcp_pose(self.cell.plan, motion.plan_robot)
            try:
                retreat = motion.line(
                    motion.q, self._offset(pos, orn, -self.settings.approach), motion.checker(0.001, ignore=[order])
                )
                motion.execute(retreat)
            except PlanningError:
                pass  # the tool stays where it is; its contacts remain filtered
            else:
                motion.suction.restore_contacts()
        self.cell.step(self.settings.final_s)
        self._capture()
        return self._measure()

    # -- measuring ------------------------------------------------------------------------------
    def _measure(self) -> dict[str, Any]:
        s = self.settings
        return measure(self.cell.sim, self.cell.blocks["sim"], self.targets, self.displacement_limit, s.rotation_tol)

    def _wrenches(self) -> dict[str, Any]:
        out = {}
        for arm in (0, 1):
            w = self.arms[arm].suction.wrench()
            if w is not None:
                order = self.holding[arm]
                assert order is not None  # an arm whose suction holds a block holds that block's order
                out[str(arm)] = {
                    "order": order,
                    "mode": self.arms[arm].suction.mode,
                    "force_N": [round(f, 4) for f in w.force],
                    "torque_Nm": [round(m, 5) for m in w.torque],
                    "block_weight_N": round(self.cell.specs[order].mass * 9.81, 4),
                    "limit_N": round(self.arms[arm].suction.max_force, 3),
                }
        return out

    def _on_state(self) -> None:
        self._states += 1
        if self.record and self.settings.frame_every and self._states % self.settings.frame_every == 0:
            self._capture()

    def _capture(self) -> None:
        if self.record:
            self.frames.append(self.cell.render(*self.settings.image_size))

    def _report(self, steps: list[dict[str, Any]], final: dict[str, Any], error: str | None, wall: float) -> dict[str, Any]:
        s, cfg = self.settings, self.cfg
        completed = error is None and len(steps) == len(self.structure.blocks)
        final_stood = bool(completed and final["stood"])
        # the final measurement is taken after both arms let go: judge the released structure
        lp, lp_error = lp_verdict(released(self.structure.raw), self.lp_check)
        stats = [m.stats for m in self.arms]
        placed = sum(1 for st in steps if "error" not in st)
        return {
            "n_blocks": len(self.structure.blocks),
            "n_placed": placed,
            "completed": completed,
            "error": error,
            "steps": steps,
            "final": final,
            "final_stood": final_stood,
            # the LP's question (in the build plane) and the twist it cannot see, judged apart (issue #28)
            "final_stood_in_plane": bool(completed and final["stood_in_plane"]),
            "final_out_of_plane_ok": bool(completed and final["out_of_plane_ok"]),
            "lp_stable": lp,
            "lp_error": lp_error,
            "agrees_with_lp": None if lp is None or not completed else lp == final_stood,
            "final_press": self.final_press,
            "holds": {
                "mode": s.hold,
                "press_stiffness_N_m": s.press_stiffness,
                "press_s": s.press_s,
                "friction_reserve": s.friction_reserve,
            },
            "notes": report_notes(steps, self.structure, self.reproducible),
            "thresholds": {
                "displacement_m": round(self.displacement_limit, 6),
                "rotation_rad": s.rotation_tol,
                "design_length_m": round(self.length_m, 4),
                "base_displacement_m": s.displacement_tol,
                "sag_per_length": s.sag_per_length,
            },
            "planar": s.planar,
            "scale_m": cfg.scale,
            "depth_m": cfg.depth,
            "density_kg_m3": cfg.density,
            "block_mass_kg": [round(sp.mass, 5) for sp in self.cell.specs],
            "mu": self.structure.mu,
            "lp_parameters": {
                k: self.structure.raw[k] for k in ("mu", "kernel", "robot_force", "robot_torque") if k in self.structure.raw
            },
            "body_friction": round(self.cell.friction, 6),
            "suction_limit_N": round(self.arms[0].suction.max_force, 3),
            "physics": {
                "dt_s": s.dt,
                "solver_iterations": s.solver_iterations,
                "settle_s": s.settle_s,
                "hold_s": s.hold_s,
                "final_s": s.final_s,
                "joint_speed_rad_s": s.joint_speed,
            },
            "seed": s.seed,
            "reproducible": self.reproducible,
            "planner": {
                "backend": resolve_backend(s.planner),
                "plans": sum(st.plans for st in stats),
                "planning_s": round(sum(st.planner_s for st in stats), 4),
                "waypoints": sum(st.waypoints for st in stats),
            },
            "simulated_s": round(sum(st.sim_s for st in stats) + self._idle_s(steps), 3),
            "wall_s": round(wall, 3),
            "seconds_per_block": round(wall / max(placed, 1), 3),
            "frames": len(self.frames),
        }

    def _idle_s(self, steps: list[dict[str, Any]]) -> float:
        s = self.settings
        releases = sum(1 for st in steps if st.get("after_release") is not None)
        holds = sum(1 for st in steps if st.get("after_hold") is not None)
        return releases * s.settle_s + holds * s.hold_s + self._press_time + s.final_s


def fabricate(
    structure: Design | Mapping[str, Any] | str | Path,
    *,
    cell_config: CellConfig | None = None,
    settings: FabricationSettings | None = None,
    lp_check: LPCheck | None = _USE_DEFAULT,
    report: str | Path | None = None,
    gif: str | Path | None = None,
    frames_dir: str | Path | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Build ``structure`` in the cell; optionally write the JSON report, a GIF and PNG frames.

    :return: the report dict
    :raises ValueError: for an invalid structure, scale or setting (message names the value)
    """
    fab = Fabricator(
        structure, cell_config, settings, lp_check, record=gif is not None or frames_dir is not None, progress=progress
    )
    out = fab.run()
    if gif is not None and fab.frames:
        out["gif"] = str(write_gif(fab.frames, gif))
    if frames_dir is not None and fab.frames:
        out["frames_dir"] = str(Path(frames_dir))
        write_pngs(fab.frames, frames_dir)
    if report is not None:
        out["report"] = str(report)
        write_json(out, report)
    return out
