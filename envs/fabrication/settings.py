"""The settings of a fabrication run: timing, thresholds, the hold protocol and the path planner, each
checked when the settings are made."""

from __future__ import annotations

from dataclasses import dataclass

from sb3_span.envs.fabrication.holds import FRICTION_RESERVE
from sb3_span.envs.fabrication.path_planner import resolve_backend

#: ``FabricationSettings.hold``: ``"press"`` (the LP's hold, force-controlled) or ``"rigid"`` (a position hold)
HOLD_MODES = ("press", "rigid")


@dataclass(frozen=True)
class FabricationSettings:
    """Timing, thresholds and planner of a run.

    :param settle_s: simulated seconds after each release before measuring
    :param hold_s: simulated seconds after each placement (block held) before measuring
    :param final_s: simulated seconds after both arms released at the end
    :param dt: physics time step in s (1/1000: resting stacks creep 0.2-0.5 mm in 40 s, not centimetres)
    :param solver_iterations: constraint solver iterations per step
    :param joint_speed: rad/s used to time executed moves (GoFa axes 1-2 reach 2.18 rad/s)
    :param approach: straight approach and retreat distance along the tool axis (m)
    :param plan_checks: collision checks per RRT-Connect attempt (3 attempts per transit): the planners' budget,
        so that a seed gives the same paths, and the same report, however loaded the machine is (about 4-10 s
        of this machine's planning; a free transit needs 1,000-4,000)
    :param plan_time: seconds per attempt, a safety stop only: a search that reaches it before ``plan_checks``
        depends on the machine's speed
    :param seed: seed of IK restarts, our RRT and OMPL (whose process-wide generator is seeded by the first
        build of a process: see :func:`~sb3_span.envs.fabrication.path_planner.seed_ompl`)
    :param displacement_tol: metres a block may move and the state still counts as standing, for a short
        design; a long one may move :meth:`displacement_limit` (this, or its length times ``sag_per_length``)
    :param sag_per_length: metres of displacement allowed per metre of the design's length: an arch of many
        blocks sags by closing the 0.2 mm clearance of each of its joints, and the sag grows with its length
        (issue #28: LP-stable arches of 12-14 blocks, 0.6-0.75 m, settled 2.6-5.0 mm and then stood still),
        while a falling block travels centimetres; 1/125 allows 5.6 mm at 0.7 m. 0: the fixed limit alone
    :param rotation_tol: radians a block may turn and the state still counts as standing
    :param planner: ``"auto"`` (OMPL if installed), ``"ompl"`` or ``"rrt"`` (ours)
    :param stop_on_failure: stop at the first step that does not stand (the env ends the episode there)
    :param frame_every: capture a frame every n executed path states (0: only at checkpoints)
    :param image_size: (width, height) of rendered frames
    :param hold: ``"press"``: before an arm lets go, the other arm applies the LP's hold for the state after
        the release (a force-controlled hold); ``"rigid"``: every hold stays a stiff position hold
    :param press_stiffness: spring (N/m) of a pressing hold about its starting pose; soft, like a bellows cup
    :param press_s: simulated seconds of pressing before the other arm lets go
    :param friction_reserve: μ is reduced by this fraction when the press force is chosen
    :param planar: the 2-D agreement mode: every placed block moves in the build plane only, a planar joint
        as the 2-D LP assumes (before each physics step its depth and out-of-plane tilt are put back to the
        design's and its velocity out of the plane is removed: :meth:`Cell.keep_in_plane`); False (the 3-D
        mode): blocks move freely, and a build may also twist out of the plane
    """

    settle_s: float = 1.0
    hold_s: float = 0.5
    final_s: float = 3.0
    dt: float = 1e-3
    solver_iterations: int = 100
    joint_speed: float = 1.0
    approach: float = 0.08
    planner: str = "auto"
    plan_checks: int = 30_000
    plan_time: float = 60.0
    seed: int = 0
    displacement_tol: float = 3e-3
    sag_per_length: float = 1 / 125
    rotation_tol: float = 0.02
    stop_on_failure: bool = True
    frame_every: int = 0
    image_size: tuple[int, int] = (160, 120)
    hold: str = "press"
    press_stiffness: float = 300.0
    press_s: float = 0.2
    friction_reserve: float = FRICTION_RESERVE
    planar: bool = False

    def __post_init__(self) -> None:
        for name in ("dt", "joint_speed", "approach", "plan_time", "displacement_tol", "rotation_tol"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} = {getattr(self, name)!r} is not allowed: it must be > 0")
        if not (isinstance(self.sag_per_length, (int, float)) and 0 <= self.sag_per_length < 0.1):
            raise ValueError(f"sag_per_length = {self.sag_per_length!r} is not allowed: it must be in [0, 0.1)")
        if isinstance(self.plan_checks, bool) or not isinstance(self.plan_checks, int) or self.plan_checks < 1:
            raise ValueError(f"plan_checks = {self.plan_checks!r} is not allowed: it must be an integer >= 1")
        for name in ("settle_s", "hold_s", "final_s", "press_s", "press_stiffness"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} = {getattr(self, name)!r} is not allowed: it must be >= 0")
        if not 0 <= self.friction_reserve < 1:
            raise ValueError(f"friction_reserve = {self.friction_reserve!r} is not allowed: it must be in [0, 1)")
        if self.hold not in HOLD_MODES:
            raise ValueError(f"hold = {self.hold!r} is not allowed; use one of {list(HOLD_MODES)}")
        if not isinstance(self.planar, bool):
            raise ValueError(f"planar = {self.planar!r} is not allowed: it must be True or False")
        resolve_backend(self.planner)

    def displacement_limit(self, length_m: float) -> float:
        """Metres a block of a design ``length_m`` long may move and still stand: ``displacement_tol``, or
        ``sag_per_length`` times the length when that is more."""
        return max(self.displacement_tol, self.sag_per_length * float(length_m))
