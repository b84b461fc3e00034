"""The action encoding (envs/actions.py): known answers worked out by hand from the lattice conventions."""

import numpy as np
import pytest

from sb3_span.envs.actions import SUB_AXES, ActionEncoding
from sb3_span.envs.assembly import Assembly
from sb3_span.envs.blocks import block_shape
from sb3_span.envs.registration import ENV_IDS
from sb3_span.envs.span_env import SpanningEnv
from sb3_span.envs.structure import PAD, Piece
from sb3_span.envs.task import SpanTask


def encoding(env_id: str) -> ActionEncoding:
    return SpanTask(**ENV_IDS[env_id]).encoding


def test_shapes_of_the_registered_action_spaces():
    # Span-v0: 2 + 20 slots, hexagons only, 6 orientations, 7 support sides (the widest base: gap 1 on 15
    # columns leaves two 7-triangle bases), 1 side per orientation of a hexagon
    enc = encoding("Span-v0")
    assert SUB_AXES == ("slot", "block_type", "k", "i_sup", "i_new")
    assert enc.sub_shape == (22, 1, 6, 7, 1) and enc.n_slots == 22
    assert enc.n_sub == 22 * 6 * 7 == 924 and enc.n_actions == 1848 and enc.action_shape == (2, 22, 1, 6, 7, 1)
    # SpanHourglass-v0: one slot (the last block), 4 types, an hourglass has up to 2 sides per orientation
    # ([2, 1, 1, 2, 1, 1]) and the start base is one triangle
    hg = encoding("SpanHourglass-v0")
    assert hg.sub_shape == (1, 4, 6, 2, 2) and hg.n_sub == 96 and hg.n_actions == 192
    assert encoding("SpanHourglass-Wide-v0").sub_shape == hg.sub_shape  # the wide task keeps the action space


def test_decode_encode_split_join_known_values():
    enc = encoding("Span-v0")
    # strides of (22, 1, 6, 7, 1): 42, 42, 7, 1, 1 -> (2, 0, 3, 4, 0) is 2 * 42 + 3 * 7 + 4 = 109
    assert enc.encode(2, 0, 3, 4, 0) == 109
    assert enc.decode(109) == (2, 0, 3, 4, 0)
    assert enc.decode(0) == (0, 0, 0, 0, 0) and enc.decode(923) == (21, 0, 5, 6, 0)
    assert enc.join(1, 109) == 924 + 109 == 1033 and enc.split(1033) == (1, 109)
    assert enc.split(np.int64(5)) == (0, 5)
    assert enc.describe(1033) == (
        "arm 1 puts side 0 of orientation k3 of a hexagon against side 4 of orientation k0 of support slot 2"
    )
    hg = encoding("SpanHourglass-v0")
    # strides of (1, 4, 6, 2, 2): 96, 24, 4, 2, 1 -> (0, 2, 5, 1, 1) is 48 + 20 + 2 + 1 = 71
    assert hg.encode(0, 2, 5, 1, 1) == 71 and hg.decode(71) == (0, 2, 5, 1, 1)
    assert hg.describe(96 + 71) == (
        "arm 1 puts side 1 of orientation k5 of a hourglass-60 against side 1 of orientation k2 of support slot 0"
    )


@pytest.mark.parametrize("env_id", ["Span-v0", "SpanHourglass-v0"])
def test_decode_inverts_encode_for_every_sub_action(env_id):
    enc = encoding(env_id)
    for sub in range(0, enc.n_sub, 7):
        assert enc.encode(*enc.decode(sub)) == sub
    for action in (0, enc.n_sub - 1, enc.n_sub, enc.n_actions - 1):
        assert enc.join(*enc.split(action)) == action
    # the arm is the leading axis of the centralised action, as np.ravel_multi_index over action_shape
    arm, sub = 1, enc.n_sub - 3
    assert enc.join(arm, sub) == np.ravel_multi_index((arm, *enc.decode(sub)), enc.action_shape)


def test_hexagon_side_tables():
    # the hexagon around vertex (0, 0): its bottom side (k0) is side d = 0 of up cell (0, -1), its top side
    # (k3) side d = 0 of down cell (-1, 1)
    enc = encoding("Span-v0")
    assert enc.side_ok.shape == (1, 6, 1) and enc.side_ok.all()
    assert tuple(enc.side_cell[0, 0, 0]) == (0, -1)
    assert tuple(enc.side_cell[0, 3, 0]) == (-1, 1)
    assert enc.type_cells.shape == (1, 6, 3)


def test_hourglass_tables_mark_absent_sides():
    enc = encoding("SpanHourglass-v0")
    counts = [block_shape(name).side_counts() for name in ENV_IDS["SpanHourglass-v0"]["block_types"]]
    assert counts[1] == (2, 1, 1, 2, 1, 1)  # the vertical hourglass (hourglass-0)
    for t, per_k in enumerate(counts):
        for k, n in enumerate(per_k):
            assert list(enc.side_ok[t, k]) == [i < n for i in range(2)]
    # the hexagon (6 cells) repeats its first cell up to the hourglasses' 6: no padding needed
    assert enc.type_cells.shape == (4, 6, 3)


def test_support_targets_and_offset_stack_a_hexagon_on_a_hexagon():
    enc = encoding("Span-v0")
    piece = Piece(block_shape("hexagon"), (5, 1), False)
    targets = enc.support_targets(piece)
    assert targets.shape == (6, 7, 3)
    # the support's top side (k3, cell (-1, 1, 1) + offset, d = 0) is met by the up cell (4, 2, 0); a new
    # hexagon's bottom side (k0) lands on it
    assert tuple(targets[0, 0]) == (4, 2, 0)
    # its bottom-side cell is (0, -1): the new hexagon sits at (4, 3), i.e. straight above (axial (-1, 2) is
    # real (0, sqrt 3), one hexagon height)
    assert enc.offset(0, 0, 0, targets[0, 0]) == (4, 3)
    assert (targets[:, 1:] == -PAD).all()  # a hexagon has one side per orientation
    assert (targets[:, 0, 0] != -PAD).all()


def test_support_targets_of_a_base_count_its_top_sides_from_the_right():
    # the left base of gap 3 on 15 columns: down triangles x = 0..5 on row 0; the top sides (k3) are ordered
    # along the tangent of k3, which points to -x: side 0 is the rightmost triangle
    enc = encoding("Span-v0")
    asm = Assembly(15, 10, 3)
    targets = enc.support_targets(asm.structure.pieces[0])
    assert [tuple(targets[0, i]) for i in range(6)] == [(x, 0, 0) for x in (5, 4, 3, 2, 1, 0)]
    assert tuple(targets[0, 6]) == (-PAD, -PAD, -PAD)  # the 7th side slot is unused at this gap


def test_slot_piece():
    enc = encoding("Span-v0")
    assert enc.slot_piece(0, "any", 1, 3) == 0 and enc.slot_piece(2, "any", 1, 3) == 2
    assert enc.slot_piece(3, "any", 2, 3) is None  # the 2nd block is not placed yet
    assert enc.slot_piece(0, "last", 4, 5) == 4 and enc.slot_piece(1, "last", 4, 5) is None


def test_action_zero_puts_a_hexagon_on_the_left_base():
    # sub-action 0 = slot 0 (left base), hexagon, k0 (its bottom) against side 0 of k3 (the base's rightmost top
    # side, over cell (5, 0)): offset = (5, 0) - (0, -1) = (5, 1), the hexagon centred at real x = 5.5
    env = SpanningEnv()
    env.reset(options={"gap": 3})
    task = env.task
    assert task.placement(0) == (0, (5, 1))
    assert env.describe_action(0) == (
        "arm 0 puts side 0 of orientation k0 of a hexagon against side 0 of orientation k3 of support slot 0"
    )
    # side 1 of the base's top is one triangle to the left
    assert task.placement(task.encoding.encode(0, 0, 0, 1, 0)) == (0, (4, 1))
    # slot 2 (the first block) is empty before a placement
    assert task.placement(task.encoding.encode(2, 0, 0, 0, 0)) is None


def test_too_many_actions_are_refused_before_the_tables():
    with pytest.raises(ValueError, match="actions"):
        ActionEncoding([block_shape("hexagon")] * 4, "any", "centred", "right", 100, (1, 50), 500)
