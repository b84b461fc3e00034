"""The observation grid: a structure as ``(C, n_rows, n_cols)`` uint8 channels over the triangular lattice.

Every feature of :data:`FEATURES` is two channels: ``2f`` on up triangles (o = 0) and ``2f + 1`` on down
triangles (o = 1), so cell ``(x, y, o)`` of feature ``f`` is entry ``[2f + o, y, x]`` (:func:`channel`). The
feature indices have names (:data:`OCCUPIED`, :data:`SIDES`, ...), the one place their numbers are written.
"""

from __future__ import annotations

import numpy as np

from sb3_span.envs.assembly import N_ARMS
from sb3_span.envs.structure import Piece, Structure

#: Observation features; each is two channels (up triangles, down triangles): channel 2f / 2f + 1.
FEATURES = (
    "occupied",
    "side_0",
    "side_1",
    "side_2",
    "last_block",
    "ground",
    "held_arm_0",
    "held_arm_1",
    "turn",
    "left_region",
    "right_region",
)
#: Names of the observation channels, in order ("<feature>_up", "<feature>_down").
CHANNELS = tuple(f"{f}_{o}" for f in FEATURES for o in ("up", "down"))

OCCUPIED = FEATURES.index("occupied")  #: the cell belongs to a base or a block
SIDES = tuple(FEATURES.index(f"side_{d}") for d in range(3))  #: per side d: side d of the cell is an outer side of its piece
LAST_BLOCK = FEATURES.index("last_block")  #: the cell belongs to the last placed block
GROUND = FEATURES.index("ground")  #: the cell belongs to a base
HELD = tuple(FEATURES.index(f"held_arm_{arm}") for arm in range(N_ARMS))  #: per arm: the block that arm holds
TURN = FEATURES.index("turn")  #: constant plane: the acting arm (decentralised env: the observing arm)
LEFT_REGION = FEATURES.index("left_region")  #: the cell is linked to the left base by side contacts
RIGHT_REGION = FEATURES.index("right_region")  #: the cell is linked to the right base by side contacts


def channel(feature: int, o: int) -> int:
    """Channel of ``feature`` on up (``o = 0``) or down (``o = 1``) triangles."""
    return 2 * feature + o


class ObservationGrid:
    """Builds the observation of a structure; the static features of its pieces (occupied, outer sides,
    ground) are stamped once per piece, since pieces never move.

    :param n_rows: grid rows
    :param n_cols: grid columns
    """

    def __init__(self, n_rows: int, n_cols: int) -> None:
        self.n_rows, self.n_cols = n_rows, n_cols
        #: the stamped features, (features, o, y, x)
        self.static = np.zeros((len(FEATURES), 2, n_rows, n_cols), dtype=np.uint8)
        #: how many pieces (in order) :attr:`static` holds
        self.n_stamped = 0

    def clear(self) -> None:
        """Forget every stamped piece (a fresh structure, or pieces removed)."""
        self.static[:] = 0
        self.n_stamped = 0

    def restore(self, static: np.ndarray, n_stamped: int) -> None:
        """Take a copy of stamps made earlier (``static`` of the first ``n_stamped`` pieces)."""
        self.static, self.n_stamped = static.copy(), n_stamped

    def forget_removed(self, n_pieces: int) -> None:
        """The structure now has ``n_pieces`` pieces: drop the stamps if some of the stamped ones are gone."""
        if self.n_stamped > n_pieces:
            self.clear()

    def observe(self, structure: Structure, held: dict[int, int], last_piece: int, turn_arm: int) -> np.ndarray:
        """Grid channels (C, n_rows, n_cols) uint8, channel order :data:`CHANNELS`.

        :param structure: the pieces (0 and 1 the bases)
        :param held: arm -> the piece it holds
        :param last_piece: the last placed piece (a base before the first placement: no last block then)
        :param turn_arm: the value of the :data:`TURN` plane
        """
        while self.n_stamped < len(structure.pieces):
            self._stamp(structure.pieces[self.n_stamped])
            self.n_stamped += 1
        obs = self.static.copy()
        comp = structure.components()
        for idx, piece in enumerate(structure.pieces):
            ix = piece.cell_index()
            if comp[idx] == comp[0]:
                obs[LEFT_REGION][ix] = 1
            if comp[idx] == comp[1]:
                obs[RIGHT_REGION][ix] = 1
        if last_piece >= 2:
            obs[LAST_BLOCK][structure.pieces[last_piece].cell_index()] = 1
        for arm, piece_idx in held.items():
            obs[HELD[arm]][structure.pieces[piece_idx].cell_index()] = 1
        obs[TURN] = turn_arm
        return obs.reshape(len(CHANNELS), self.n_rows, self.n_cols)

    def _stamp(self, piece: Piece) -> None:
        o, y, x = piece.cell_index()
        self.static[OCCUPIED, o, y, x] = 1
        flags = piece.shape.outer_flags
        for d, feature in enumerate(SIDES):
            self.static[feature, o, y, x] = flags[:, d]
        if piece.is_ground:
            self.static[GROUND, o, y, x] = 1
