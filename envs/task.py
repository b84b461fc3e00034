"""The construction game shared by the Gymnasium and PettingZoo environments.

One core holds the rules: ground layouts and gaps, complete action masks, releases and holds, the stability
checks, success and rewards. The environments only translate it into their APIs: :meth:`SpanTask.step`
decides every step (illegal action, collision, collapse, success, dead end, truncation, the keep-holding cost)
and returns its outcome. The placement encoding lives in :mod:`~sb3_span.envs.actions`
(:attr:`SpanTask.encoding`), the observation grid in :mod:`~sb3_span.envs.observation`.

Turn structure (``arms``, set by the env face, not a user keyword): ``"alternate"`` (the Gymnasium env: arms
take turns, arm 0 first; only the acting arm may place and it must) or ``"simultaneous"`` (the PettingZoo env:
each arm places or keeps holding, both at once).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict
from typing import Any

import numpy as np
from gymnasium.error import ResetNeeded

from sb3_span.envs import task_args as ta
from sb3_span.envs.actions import ActionEncoding
from sb3_span.envs.assembly import LAYOUTS, N_ARMS, Assembly
from sb3_span.envs.blocks import BLOCK_CELLS, block_shape
from sb3_span.envs.constants import COLLAPSE, COLLISION, DEAD_END, INVALID, OVERLOADED, SUCCESS, TRUNCATED
from sb3_span.envs.live_load import LiveLoad, first_failure
from sb3_span.envs.observation import ObservationGrid
from sb3_span.envs.rewards import Rewards, StepOutcome
from sb3_span.envs.structure import PAD, blocked_at

#: Turn structures of the game (:attr:`SpanTask.arms`): the env faces choose one.
ARM_MODES = ("alternate", "simultaneous")


class SpanTask:
    """Rules and state of one construction episode (the action encoding: :mod:`~sb3_span.envs.actions`)."""

    def __init__(
        self,
        n_cols: int = 15,
        n_rows: int = 10,
        block_types: tuple[str, ...] = ("hexagon",),
        support: str = "any",
        layout: str = "centred",
        start: str = "right",
        gap_range: tuple[int, int] = (1, 7),
        max_steps: int = 20,
        mu: float = 0.7,
        kernel: float = 0.2,
        robot_force: float = 1000.0,
        robot_torque: float = 0.0,
        rewards: Rewards | dict | None = None,
        categories: dict[str, tuple[int, int]] | None = None,
        mask_unstable: bool = False,
        live_load: dict[str, Any] | None = None,
        arms: str = "alternate",
    ) -> None:
        self.n_cols, self.n_rows = ta.check_int("n_cols", n_cols), ta.check_int("n_rows", n_rows)
        self.max_steps = ta.check_int("max_steps", max_steps)
        self.support = ta.check_choice("support", support, ("any", "last"))
        self.layout = ta.check_choice("layout", layout, LAYOUTS)
        self.start = ta.check_choice("start", start, ("left", "right"))
        self.block_types = ta.check_block_types(block_types, tuple(BLOCK_CELLS))
        self.shapes = [block_shape(t) for t in self.block_types]
        self.gap_range = ta.check_gap_range(gap_range, self.n_cols)
        self.lp_params = dict(mu=mu, kernel=kernel, robot_force=robot_force, robot_torque=robot_torque)
        Assembly(self.n_cols, self.n_rows, self.gap_range[0], layout, **self.lp_params)  # validates the LP numbers
        self.rewards = Rewards.from_kwargs(rewards)
        self.categories = ta.check_categories(categories, self.gap_range, self.n_cols)
        self.training_gaps: tuple[int, ...] | None = None
        self.mask_unstable = ta.check_flag("mask_unstable", mask_unstable)
        self.live_load = LiveLoad.from_kwarg(live_load)
        self.arms = ta.check_choice("arms", arms, ARM_MODES)
        #: the placement encoding of the action numbers
        self.encoding = ActionEncoding(
            self.shapes, self.support, self.layout, self.start, self.n_cols, self.gap_range, self.max_steps
        )
        self.grid = ObservationGrid(self.n_rows, self.n_cols)  #: builds the observations
        #: legal placements per arm now, (N_ARMS, n_sub) bool; kept by :meth:`reset` and :meth:`step`
        self.masks = np.zeros((N_ARMS, self.n_sub), dtype=bool)
        self.over = True  # no episode before the first reset
        self.asm: Assembly | None = None
        # per gap: its Assembly, the grounds' stamped channels, their support targets and the reset masks
        self._assemblies: dict[int, tuple[Assembly, np.ndarray, list[np.ndarray], np.ndarray]] = {}
        self.last_piece = 0
        self._distance = 0.0  # free gap now; set by reset

    @property
    def assembly(self) -> Assembly:
        """The episode's :class:`Assembly` (:attr:`asm`); raises ``ResetNeeded`` before the first :meth:`reset`."""
        if self.asm is None:
            raise ResetNeeded("the task has no episode yet; call reset() first")
        return self.asm

    @property
    def n_actions(self) -> int:
        """Size of the centralised action space (arm axis included)."""
        return self.encoding.n_actions

    @property
    def n_sub(self) -> int:
        """Sub-actions of one arm (:attr:`ActionEncoding.n_sub <sb3_span.envs.actions.ActionEncoding.n_sub>`)."""
        return self.encoding.n_sub

    @property
    def sub_shape(self) -> tuple[int, ...]:
        """Axes of one arm's sub-action (:data:`~sb3_span.envs.actions.SUB_AXES`)."""
        return self.encoding.sub_shape

    # ------------------------------------------------------------------ episode
    def reset(self, gap: int) -> None:
        # One Assembly per gap, rewound to its bare grounds, with its ground-only observation, support targets
        # and masks (the same at every reset): cheaper than rebuilding the LP, the grids and the masks every episode.
        self.gap = gap
        self.n_steps = 0
        self.last_piece = 1 if self.start == "right" else 0
        cached = self._assemblies.get(gap)
        if cached is None:
            self.asm = Assembly(self.n_cols, self.n_rows, gap, self.layout, **self.lp_params)
            self.grid.clear()
            self._targets = []
            for p in range(2):
                self._targets.append(self._piece_targets(p))
            self.observation(0)  # stamps the grounds into the grid
            self._update_masks()
            self._assemblies[gap] = (self.asm, self.grid.static.copy(), self._targets[:2], self.masks.copy())
        else:
            self.asm = cached[0]
            self.asm.rewind()
            self.grid.restore(cached[1], 2)
            self._targets = list(cached[2])
            self.masks[:] = cached[3]
        self._distance = self.asm.free_distance()
        self.over = False

    def set_training_gaps(self, gaps) -> None:
        """Restrict the gaps drawn at reset to ``gaps`` (a curriculum); ``None`` draws from the whole range again.

        Gaps given explicitly to :meth:`choose_gap` (``reset(options={"gap": g})``) are not affected.
        """
        self.training_gaps = ta.check_training_gaps(gaps, self.gap_range)

    def choose_gap(self, gap, rng: np.random.Generator) -> int:
        """The episode's gap: ``gap`` if given (validated against the grid), else drawn uniformly from the
        training gaps (:meth:`set_training_gaps`) or, without them, from the gap range."""
        if gap is None:
            if self.training_gaps is not None:
                return int(self.training_gaps[int(rng.integers(len(self.training_gaps)))])
            return int(rng.integers(self.gap_range[0], self.gap_range[1] + 1))
        return ta.check_gap(gap, self.n_cols)

    @property
    def distance(self) -> float:
        """The free gap now: the shortest distance (triangle widths) between the two sides' blocks and grounds."""
        return float(self._distance)

    def category(self, gap: int) -> str:
        return ta.category_of(self.categories, gap)

    def _piece_targets(self, p: int) -> np.ndarray:
        """(6, max_sup, 3): the cell a new block's side of orientation k must land on, per side of piece ``p``."""
        return self.encoding.support_targets(self.assembly.structure.pieces[p])

    def slot_piece(self, slot: int) -> int | None:
        """Piece index a support slot refers to now (None if empty)."""
        return self.encoding.slot_piece(slot, self.support, self.last_piece, len(self.assembly.structure.pieces))

    def placement(self, sub: int) -> tuple[int, tuple[int, int]] | None:
        """``(block_type index, offset)`` of a placement action, or None if it is not legal now."""
        enc = self.encoding
        slot, t, k, i_sup, i_new = enc.decode(sub)
        piece = self.slot_piece(slot)
        if piece is None or not enc.side_ok[t, k, i_new]:
            return None
        target = self._targets[piece][k, i_sup]
        if target[0] == -PAD:
            return None
        off = enc.offset(t, k, i_new, target)
        return (t, off) if self.assembly.structure.fits(self.shapes[t], off) else None

    def placement_mask(self, arm: int | None = None) -> np.ndarray:
        """Boolean mask (n_sub,) of legal placements: on the grid, no overlap, against the support side; with
        ``mask_unstable`` also a lookahead for ``arm`` (default: the acting arm), see :meth:`_stable_next_release`."""
        enc = self.encoding
        pieces = [self.slot_piece(slot) for slot in range(enc.n_slots)]
        live = [i for i, p in enumerate(pieces) if p is not None]
        mask = np.zeros(enc.sub_shape, dtype=bool)
        target = np.stack([self._targets[p] for p in pieces if p is not None])  # (P, 6, S, 3), in the order of live
        # offset of the new block for every (P, T, k, i_sup, i_new)
        off = target[:, None, :, :, None, :2] - enc.side_cell[None, :, :, None, :, :]
        ok = (target[:, None, :, :, None, 0] != -PAD) & enc.side_ok[None, :, :, None, :]
        cells = (
            enc.type_cells[None, :, None, None, None, :, :]
            + np.concatenate([off, np.zeros((*off.shape[:-1], 1), np.int64)], -1)[..., None, :]
        )
        free = ~blocked_at(self.assembly.structure.blocked, cells).any(-1)
        mask[live] = ok & free
        flat = mask.reshape(-1)
        if self.mask_unstable and flat.any():
            arm = self.acting_arm if arm is None else arm
            if not self._can_release(arm):
                flat[:] = False  # placing starts with letting go of the held block, and that collapses now
            else:
                flat &= self._stable_next_release(flat, arm)
        return flat

    def _can_release(self, arm: int) -> bool:
        """Whether the structure stands if ``arm`` lets go of its block now, the other arm still holding.

        Alternating arms never fail it (the last placement's lookahead guaranteed the acting arm's release);
        with simultaneous arms the arm that placed last may place again, and then it does decide."""
        asm = self.assembly
        held = asm.release(arm)
        if held is None:
            return True
        ok = asm.check().stable is True
        asm.hold(arm, held)
        return ok

    def _stable_next_release(self, mask: np.ndarray, arm: int) -> np.ndarray:
        """Keep the placements of ``arm`` after which the *other* arm can release its block (lookahead, one LP
        per candidate). With simultaneous arms each arm has its own mask row; a joint placement of both arms
        is not looked ahead (the step checks its joint release, as any release)."""
        other = 1 - arm
        keep = mask.copy()
        seen: dict[tuple[int, tuple[int, int]], bool] = {}
        for sub in np.flatnonzero(mask):
            legal = self.placement(int(sub))
            assert legal is not None  # sub is set in the placement mask
            t, off = legal
            if (t, off) not in seen:
                seen[(t, off)] = self._probe(arm, other, t, off)
            keep[sub] = seen[(t, off)]
        return keep

    def _probe(self, arm: int, other: int, t: int, off: tuple[int, int]) -> bool:
        asm = self.assembly
        prev = asm.release(arm)
        asm.place(self.shapes[t], off, arm)
        released = asm.release(other)
        ok = asm.check().stable is True or (asm.linked() and self._stands_released())
        if released is not None:
            asm.hold(other, released)
        asm.remove_last()
        if prev is not None:
            asm.hold(arm, prev)
        return ok

    def _stands_released(self) -> bool:
        asm = self.assembly
        held = dict(asm.held)
        for arm in held:
            asm.release(arm)
        ok = asm.check().stable is True
        for arm, piece in held.items():
            asm.hold(arm, piece)
        return ok

    @property
    def acting_arm(self) -> int:
        """The arm that places now in the centralised env (arms alternate, arm 0 first)."""
        return self.n_steps % N_ARMS

    @property
    def turn_arm(self) -> int:
        """The arm whose turn it is when the arms take turns, read off the state rather than the step count
        (so an arm can tell from its observation): the next one after the arm that holds the newest block;
        arm 0 when nobody holds it (before the first block). Equals :attr:`acting_arm` while arms alternate."""
        for arm, piece in self.assembly.held.items():
            if piece == self.last_piece:
                return (arm + 1) % N_ARMS
        return 0

    def may_place(self, arm: int) -> bool:
        """Whether ``arm`` may place now: always with simultaneous arms, on its turn when arms alternate."""
        return self.arms == "simultaneous" or arm == self.acting_arm

    def _update_masks(self) -> None:
        self.masks[:] = False
        if self.arms == "simultaneous" and not self.mask_unstable:
            self.masks[:] = self.placement_mask()  # the geometric rules do not depend on the arm
            return
        for arm in range(N_ARMS):
            if self.may_place(arm):
                self.masks[arm] = self.placement_mask(arm)

    def overlap(self, sub_a: int, sub_b: int) -> bool:
        """Whether two legal placements of this state share a lattice cell (a collision when both happen at once)."""
        cells = []
        for sub in (sub_a, sub_b):
            legal = self.placement(sub)
            assert legal is not None  # both passed the action mask
            t, off = legal
            cells.append({(x + off[0], y + off[1], o) for x, y, o in self.shapes[t].cell_array.tolist()})
        return bool(cells[0] & cells[1])

    # ------------------------------------------------------------------ transitions
    def step(self, actions: Mapping[int, int | None]) -> StepOutcome:
        """Play one step of the game and decide how it ends.

        :param actions: arm -> sub-action to place, or None to keep holding (simultaneous arms only; an arm
            left out keeps holding too). Alternating arms: exactly the acting arm places.
        :return: the outcome; ``termination`` says why an episode ended: ``"invalid"`` (a placement that is
            not legal now, or an alternating step that is not one placement of the acting arm: collapse
            reward), ``"collision"`` (two placements sharing a cell), ``"collapse"``, ``"success"``,
            ``"dead_end"`` (no arm may place anything next: the dead-end cost on top), ``"truncated"``
            (``max_steps`` steps; ``truncated`` set, ``terminated`` not). Arms that keep holding a block
            while others place cost ``rewards.keep_holding`` each.
        :raises ResetNeeded: after the episode ended or before the first :meth:`reset`
        """
        if self.over:
            raise ResetNeeded("step() called after the episode ended or before the first reset(); call reset() first")
        rw = self.rewards
        for arm, sub in actions.items():
            if arm not in range(N_ARMS) or not (
                sub is None or (isinstance(sub, (int, np.integer)) and not isinstance(sub, bool) and 0 <= sub < self.n_sub)
            ):
                raise ValueError(
                    f"actions {dict(actions)!r}: arm {arm!r} -> {sub!r} is not allowed; allowed: arms "
                    f"0..{N_ARMS - 1}, each a sub-action 0..{self.n_sub - 1} or None (keep holding)"
                )
        placements = {int(arm): int(sub) for arm, sub in actions.items() if sub is not None}
        turn_ok = self.arms == "simultaneous" or list(placements) == [self.acting_arm]
        if not turn_ok or not all(self.is_legal(arm, sub) for arm, sub in placements.items()):
            return self._end_early(rw.collapse, INVALID)
        if len(placements) == 2 and self.overlap(*placements.values()):
            return self._end_early(rw.collision, COLLISION)
        # only simultaneous arms choose to wait; an alternating arm that is not on turn holds at no cost
        n_holding = sum(1 for arm in self.assembly.held if arm not in placements) if self.arms == "simultaneous" else 0
        out = self.apply(placements)
        out.reward += rw.keep_holding * n_holding
        if not out.terminated:
            self._update_masks()
            if not self.masks.any():
                out.reward += rw.dead_end
                out.terminated, out.termination = True, DEAD_END
        out.truncated = not out.terminated and self.n_steps >= self.max_steps
        if out.truncated:
            out.termination = TRUNCATED
        if out.terminated:
            # Nothing can follow a terminal state. A truncated one keeps its real masks: off-policy learners
            # bootstrap from it, and an all-zero mask there would let them bootstrap over illegal actions.
            self.masks[:] = False
        self.over = out.terminated or out.truncated
        return out

    def is_legal(self, arm: int, sub: int) -> bool:
        """Whether ``arm`` may place sub-action ``sub`` now (what :meth:`step` would accept for it)."""
        return bool(self.masks[arm, sub])

    def _end_early(self, reward: float, termination: str) -> StepOutcome:
        """A step that ends the episode before anything is placed (illegal action, collision)."""
        self.n_steps += 1
        self.masks[:] = False
        self.over = True
        return StepOutcome(float(reward), True, termination, [])

    def apply(self, placements: dict[int, int]) -> StepOutcome:
        """The transition of one step, without the step's end rules (the planner's search move; an env calls
        :meth:`step`): every arm in ``placements`` releases, then places its (legal) sub-action and holds.

        The release is checked once for all releasing arms; a collapse ends the episode. Placements must be
        legal (see :meth:`placement`) and must not overlap each other (the caller checks collisions).
        """
        asm = self.assembly
        rw = self.rewards
        # Every placement is read against the state before the step: with simultaneous arms the second one's
        # support slot ("last" support: the last placed block) must not move to the first one's new block.
        resolved = {arm: self.placement(sub) for arm, sub in placements.items()}
        self.n_steps += 1
        out = StepOutcome(0.0, False, None, [], last_piece=self.last_piece, distance=self._distance)
        out.released = {arm: asm.release(arm) for arm in placements}
        # Only a release can make a standing structure fall (a newly held block carries itself).
        if any(p is not None for p in out.released.values()) and asm.check().stable is not True:
            out.reward, out.terminated, out.termination = rw.collapse, True, COLLAPSE
            return out
        for arm, legal in resolved.items():
            assert legal is not None  # the caller passes legal placements only (see above)
            t, off = legal
            idx = asm.place(self.shapes[t], off, arm)
            self._targets.append(self._piece_targets(idx))
            self.last_piece = idx
            out.placed.append(idx)
            out.reward += rw.placement + rw.contact_side * len(asm.structure.contacts_of(idx))
        distance = asm.free_distance()
        if distance < self._distance - 1e-5:
            out.reward += rw.closer + rw.closer_per_width * (self._distance - distance)
        self._distance = distance
        if asm.linked() and self._stands_released():
            out.released_at_success = dict(asm.held)
            for arm in list(asm.held):
                asm.release(arm)
            out.terminated = True
            out.overloaded_at = None if self.live_load is None else first_failure(asm, self.live_load)
            if out.overloaded_at is None:
                out.reward += rw.success + rw.success_per_block * asm.structure.n_blocks
                out.termination = SUCCESS
            else:
                out.reward += rw.overloaded
                out.termination = OVERLOADED
        return out

    def undo(self, out: StepOutcome) -> None:
        """Take back the step that returned ``out`` (the planner's backtracking)."""
        asm = self.assembly
        for arm, piece in out.released_at_success.items():
            asm.hold(arm, piece)
        for _ in out.placed:
            asm.remove_last()
            self._targets.pop()
        for arm, released in out.released.items():
            if released is not None:
                asm.hold(arm, released)
        self.n_steps -= 1
        self.last_piece, self._distance = out.last_piece, out.distance
        self.grid.forget_removed(len(asm.structure.pieces))

    def margin(self) -> float | None:
        return self.assembly.model.margin()

    # ------------------------------------------------------------------ observation
    def observation(self, turn_arm: int) -> np.ndarray:
        """Grid channels (C, n_rows, n_cols) uint8, channel order :data:`~sb3_span.envs.observation.CHANNELS`
        (see :class:`~sb3_span.envs.observation.ObservationGrid`); ``turn_arm`` fills the turn plane."""
        asm = self.assembly
        return self.grid.observe(asm.structure, asm.held, self.last_piece, turn_arm)

    def config(self) -> dict[str, Any]:
        return {
            "n_cols": self.n_cols,
            "n_rows": self.n_rows,
            "block_types": list(self.block_types),
            "support": self.support,
            "layout": self.layout,
            "start": self.start,
            "gap_range": list(self.gap_range),
            "max_steps": self.max_steps,
            **self.lp_params,
            "rewards": asdict(self.rewards),
            "categories": {k: list(v) for k, v in self.categories.items()},
            "mask_unstable": self.mask_unstable,
            "arms": self.arms,
            "live_load": None if self.live_load is None else asdict(self.live_load),
        }
