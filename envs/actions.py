"""The action encoding: action numbers <-> relative placements, and the tables that resolve them on a grid.

One arm's sub-action is ``np.ravel_multi_index((slot, block_type, k, i_sup, i_new), sub_shape)`` (axes
:data:`SUB_AXES`): put side ``i_new`` of orientation ``k`` of a new ``block_type`` against side ``i_sup`` of
orientation ``(k + 3) % 6`` of the support in ``slot``. With ``support="any"`` slot 0 is the left base, slot 1
the right base and slot ``2 + j`` the block placed j-th; with ``support="last"`` there is one slot: the last
placed block (before the first placement: the start base). The centralised action adds the arm in front:
``arm * n_sub + sub``, i.e. ``np.ravel_multi_index((arm, slot, ...), action_shape)``.

The encoding is relative: where a sub-action puts the new block depends on where its support lies.
:meth:`ActionEncoding.support_targets` gives, for a placed piece, the cell each new side must land on, and
:meth:`ActionEncoding.offset` the new block's offset from that cell. Whether the block fits is the rules'
business (:class:`~sb3_span.envs.task.SpanTask`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from sb3_span.envs import lattice as lt
from sb3_span.envs import task_args as ta
from sb3_span.envs.assembly import N_ARMS, base_widths
from sb3_span.envs.blocks import BlockShape
from sb3_span.envs.structure import PAD, Piece

#: Axes of one arm's sub-action, in the order of :attr:`ActionEncoding.sub_shape`.
SUB_AXES = ("slot", "block_type", "k", "i_sup", "i_new")


class ActionEncoding:
    """The placement encoding of one task (see the module docstring).

    :param shapes: the block types' shapes, in action order
    :param support: ``"any"`` (every placed piece is a support slot) or ``"last"`` (the last placed piece)
    :param layout: the ground layout (sizes the support-side axis by the widest base)
    :param start: the base building starts from (``"left"`` or ``"right"``; ``support="last"`` only)
    :param n_cols: grid columns
    :param gap_range: the gaps the task plays, ``(lo, hi)``
    :param max_steps: placements per episode (``support="any"``: ``2 + max_steps`` slots)
    :raises ValueError: when the action space would exceed :data:`~sb3_span.envs.task_args.MAX_ACTIONS`
    """

    def __init__(
        self,
        shapes: Sequence[BlockShape],
        support: str,
        layout: str,
        start: str,
        n_cols: int,
        gap_range: tuple[int, int],
        max_steps: int,
    ) -> None:
        self.shapes = list(shapes)
        gaps = range(gap_range[0], gap_range[1] + 1)
        max_sides = max(max(s.side_counts()) for s in self.shapes)
        #: support slots: the bases and every block (``support="any"``), or the last block
        self.n_slots = 2 + max_steps if support == "any" else 1
        if support == "any":
            widest = max(w for g in gaps for _, w in base_widths(layout, n_cols, g))
        else:
            widest = max(base_widths(layout, n_cols, g)[start == "right"][1] for g in gaps)
        #: (n_slots, block types, 6, support sides, new sides)
        self.sub_shape = (self.n_slots, len(self.shapes), 6, max(widest, max_sides), max_sides)
        self.n_sub = int(np.prod(self.sub_shape))  #: sub-actions of one arm
        ta.check_action_count(self.n_actions, self.sub_shape)  # before the tables below are allocated
        #: (t, k, i_new) -> the side's cell (x, y) relative to the block; 0 where the side is absent
        self.side_cell = np.zeros((len(self.shapes), 6, max_sides, 2), dtype=np.int64)
        #: (t, k, i_new) -> whether block type t has that side
        self.side_ok = np.zeros((len(self.shapes), 6, max_sides), dtype=bool)
        for t, shape in enumerate(self.shapes):
            for k in range(6):
                for i, side in enumerate(shape.sides_by_k[k]):
                    self.side_cell[t, k, i] = side.cell[:2]
                    self.side_ok[t, k, i] = True
        #: the cells (x, y, o) of every type in one array (T, n, 3); shorter shapes repeat their first cell
        n_max = max(len(s.cells) for s in self.shapes)
        self.type_cells = np.stack(
            [np.concatenate([s.cell_array, np.repeat(s.cell_array[:1], n_max - len(s.cells), 0)]) for s in self.shapes]
        )
        self._target_templates: dict[str, np.ndarray] = {}

    @property
    def n_actions(self) -> int:
        """Size of the centralised action space (arm axis included)."""
        return N_ARMS * self.n_sub

    @property
    def action_shape(self) -> tuple[int, ...]:
        """``(N_ARMS, *sub_shape)``: the axes of a centralised action."""
        return (N_ARMS, *self.sub_shape)

    def decode(self, sub: int) -> tuple[int, int, int, int, int]:
        """``(slot, block_type, k, i_sup, i_new)`` of sub-action ``sub``."""
        return tuple(int(v) for v in np.unravel_index(sub, self.sub_shape))  # type: ignore[return-value]

    def encode(self, slot: int, block_type: int, k: int, i_sup: int, i_new: int) -> int:
        """The sub-action of a placement (inverse of :meth:`decode`)."""
        return int(np.ravel_multi_index((slot, block_type, k, i_sup, i_new), self.sub_shape))

    def split(self, action: int) -> tuple[int, int]:
        """``(arm, sub)`` of a centralised action."""
        arm, sub = divmod(int(action), self.n_sub)
        return arm, sub

    def join(self, arm: int, sub: int) -> int:
        """The centralised action of ``arm`` placing ``sub`` (inverse of :meth:`split`)."""
        return arm * self.n_sub + sub

    def describe(self, action: int) -> str:
        """The placement a centralised action asks for, in words."""
        arm, sub = self.split(action)
        slot, t, k, i_sup, i_new = self.decode(sub)
        return (
            f"arm {arm} puts side {i_new} of orientation k{k} of a {self.shapes[t].name} against side "
            f"{i_sup} of orientation k{(k + 3) % 6} of support slot {slot}"
        )

    def slot_piece(self, slot: int, support: str, last_piece: int, n_pieces: int) -> int | None:
        """Piece index support ``slot`` refers to (None if empty), given the last placed piece and the count."""
        if support == "last":
            return last_piece if slot == 0 else None
        # slots and piece indices coincide: 0 and 1 are the bases, 2 + j is the block placed j-th
        return slot if slot < n_pieces else None

    def support_targets(self, piece: Piece) -> np.ndarray:
        """(6, support sides, 3): the cell a new block's side of orientation k must land on, per support side
        of ``piece``; absent sides hold the sentinel ``-PAD`` (indexed by the NEW block's side orientation k)."""
        template = self._target_templates.get(piece.shape.name)
        if template is None:
            # absent sides get the sentinel cell (-PAD, -PAD): candidates built on it stay inside the padded
            # occupancy array and are rejected by the x == -PAD test as well
            template = np.full((6, self.sub_shape[3], 3), -PAD, dtype=np.int64)
            for k_sup in range(6):
                # only the first max_sup sides are addressable (the long base in "last" mode is never a support)
                for i, side in enumerate(piece.shape.sides_by_k[k_sup][: self.sub_shape[3]]):
                    template[(k_sup + 3) % 6, i] = lt.neighbour(*side.cell, side.d)
            self._target_templates[piece.shape.name] = template
        out = template.copy()
        valid = out[..., 0] != -PAD
        out[valid, 0] += piece.offset[0]
        out[valid, 1] += piece.offset[1]
        return out

    def offset(self, t: int, k: int, i_new: int, target: np.ndarray) -> tuple[int, int]:
        """Offset of a new block of type ``t`` whose side ``(k, i_new)`` lands on cell ``target``."""
        return int(target[0] - self.side_cell[t, k, i_new, 0]), int(target[1] - self.side_cell[t, k, i_new, 1])
