"""The observation grid (envs/observation.py): named channels, a hand-built structure's grid cell by cell, and
fixed episodes whose observations must stay bit-identical (shipped agents replay on them)."""

import hashlib

import gymnasium as gym
import numpy as np
import pytest

import sb3_span  # noqa: F401
from sb3_span.envs import observation as ob
from sb3_span.envs.assembly import Assembly
from sb3_span.envs.observation import (
    CHANNELS,
    FEATURES,
    GROUND,
    HELD,
    LAST_BLOCK,
    LEFT_REGION,
    OCCUPIED,
    RIGHT_REGION,
    SIDES,
    TURN,
    ObservationGrid,
    channel,
)
from sb3_span.envs.planner import make_task
from sb3_span.envs.span_env import SpanningEnv
from sb3_span.envs.span_parallel import parallel_env


def test_channel_numbers():
    assert (OCCUPIED, SIDES, LAST_BLOCK, GROUND, HELD, TURN, LEFT_REGION, RIGHT_REGION) == (
        0,
        (1, 2, 3),
        4,
        5,
        (6, 7),
        8,
        9,
        10,
    )
    assert len(FEATURES) == 11 and len(CHANNELS) == 22
    assert channel(OCCUPIED, 0) == 0 and channel(TURN, 1) == 17 and channel(RIGHT_REGION, 1) == 21
    assert CHANNELS[channel(HELD[1], 0)] == "held_arm_1_up" and CHANNELS[channel(SIDES[2], 1)] == "side_2_down"
    assert SpanningEnv().observation_channels == CHANNELS


def cells(grid: np.ndarray, feature: int) -> set[tuple[int, int, int]]:
    """The cells (x, y, o) where ``feature`` is 1."""
    return {(int(x), int(y), o) for o in (0, 1) for y, x in np.argwhere(grid[channel(feature, o)])}


# Gap 3 on 15 columns: bases of 6 down triangles on row 0, x = 0..5 and x = 9..14
LEFT_BASE = {(x, 0, 1) for x in range(6)}
RIGHT_BASE = {(x, 0, 1) for x in range(9, 15)}
# The hexagon around vertex (0, 0) at offset (5, 1), and the one outer side d of each of its cells
HEXAGON = {(5, 1, 0): 1, (4, 1, 0): 2, (5, 0, 0): 0, (5, 1, 1): 2, (4, 1, 1): 1, (4, 2, 1): 0}


def expected_hexagon_on_left_base(turn: int) -> dict[int, set]:
    return {
        OCCUPIED: LEFT_BASE | RIGHT_BASE | set(HEXAGON),
        # a lone row of down triangles has all three sides outer
        **{side: LEFT_BASE | RIGHT_BASE | {c for c, d in HEXAGON.items() if d == i} for i, side in enumerate(SIDES)},
        LAST_BLOCK: set(HEXAGON),
        GROUND: LEFT_BASE | RIGHT_BASE,
        HELD[0]: set(HEXAGON),
        HELD[1]: set(),
        TURN: {(x, y, o) for x in range(15) for y in range(10) for o in (0, 1)} if turn else set(),
        LEFT_REGION: LEFT_BASE | set(HEXAGON),  # the hexagon's bottom side lies on the base's top
        RIGHT_REGION: RIGHT_BASE,
    }


def test_a_hand_built_structure_has_ones_in_exactly_the_expected_cells():
    asm = Assembly(15, 10, 3)
    idx = asm.place("hexagon", (5, 1), arm=0)
    grid = ObservationGrid(10, 15).observe(asm.structure, asm.held, last_piece=idx, turn_arm=1)
    assert grid.shape == (22, 10, 15) and grid.dtype == np.uint8
    for feature, want in expected_hexagon_on_left_base(turn=1).items():
        assert cells(grid, feature) == want, FEATURES[feature]


def test_the_env_observes_the_same_after_action_zero():
    env = SpanningEnv()
    obs, _ = env.reset(options={"gap": 3})
    before = {f: cells(obs["observation"], f) for f in range(len(FEATURES))}
    assert before[OCCUPIED] == before[GROUND] == before[SIDES[0]] == LEFT_BASE | RIGHT_BASE
    assert before[LAST_BLOCK] == before[HELD[0]] == before[TURN] == set()  # no last block before a placement
    obs, *_ = env.step(0)  # the hexagon at (5, 1), see test_actions
    for feature, want in expected_hexagon_on_left_base(turn=1).items():
        assert cells(obs["observation"], feature) == want, FEATURES[feature]


def test_the_parallel_env_fills_the_turn_plane_with_the_observing_arm():
    env = parallel_env()
    obs, _ = env.reset(options={"gap": 3})
    assert (obs["arm_0"]["observation"][[channel(TURN, 0), channel(TURN, 1)]] == 0).all()
    assert (obs["arm_1"]["observation"][[channel(TURN, 0), channel(TURN, 1)]] == 1).all()
    assert (env.state() == obs["arm_0"]["observation"]).all()


def test_stamps_are_forgotten_when_pieces_are_removed():
    asm = Assembly(15, 10, 3)
    grid = ObservationGrid(10, 15)
    bare = grid.observe(asm.structure, asm.held, 1, 0)
    asm.place("hexagon", (5, 1), arm=0)
    grid.observe(asm.structure, asm.held, 2, 0)
    assert grid.n_stamped == 3
    asm.remove_last()
    grid.forget_removed(len(asm.structure.pieces))
    assert grid.n_stamped == 0
    assert (grid.observe(asm.structure, asm.held, 1, 0) == bare).all()
    saved = grid.static.copy()
    other = ObservationGrid(10, 15)
    other.restore(saved, 2)
    saved[:] = 0  # restore keeps its own copy
    assert (other.observe(asm.structure, asm.held, 1, 0) == bare).all()


# ------------------------------------------------------------------ fixed episodes
# sha256 of seeded random masked episodes (observation grids, masks, decoded placements, rewards and ends),
# computed on the code before the encoding and the grid left envs/task.py (commit 6d6d96f): any change to an
# observation bit or to the action encoding shows here, and would break the shipped agents' replays.


def gym_episodes_hash(env_id: str, seed: int, n_episodes: int, **kwargs) -> str:
    env = gym.make(env_id, **kwargs)
    h = hashlib.sha256()
    rng = np.random.default_rng(seed)
    for ep in range(n_episodes):
        obs, info = env.reset(seed=seed + ep)
        done = False
        while True:
            h.update(obs["observation"].tobytes())
            h.update(obs["action_mask"].tobytes())
            h.update(str(obs["observation"].shape).encode())
            task = env.unwrapped.task
            legal = np.flatnonzero(obs["action_mask"])
            for a in legal[:: max(1, len(legal) // 16)]:
                h.update(repr(task.placement(int(a) % task.n_sub)).encode())
                h.update(env.unwrapped.describe_action(int(a)).encode())
            if done or len(legal) == 0:
                break
            a = int(rng.choice(legal))
            obs, r, term, trunc, info = env.step(a)
            h.update(repr((a, round(float(r), 9), term, trunc, info["termination"])).encode())
            done = term or trunc
    return h.hexdigest()


def parallel_episodes_hash(seed: int, n_episodes: int) -> str:
    env = parallel_env()
    h = hashlib.sha256()
    rng = np.random.default_rng(seed)
    for ep in range(n_episodes):
        obs, _ = env.reset(seed=seed + ep)
        while True:
            for a in sorted(obs):
                h.update(obs[a]["observation"].tobytes())
                h.update(obs[a]["action_mask"].tobytes())
            h.update(env.state().tobytes())
            if not env.agents:
                break
            acts = {a: int(rng.choice(np.flatnonzero(obs[a]["action_mask"]))) for a in env.agents}
            obs, rew, _, _, infos = env.step(acts)
            ends = sorted(infos[a]["termination"] or "" for a in infos)
            h.update(repr((sorted(acts.items()), sorted(rew.items()), ends)).encode())
    return h.hexdigest()


def undo_hash(seed: int) -> str:
    """The planner's apply / undo on the task: the observation and mask after every step and every undo."""
    task = make_task("SpanHourglass-v0")
    task.reset(5)
    rng = np.random.default_rng(seed)
    h = hashlib.sha256()
    outs = []
    for _ in range(6):
        arm = task.acting_arm
        legal = np.flatnonzero(task.placement_mask(arm))
        if not len(legal):
            break
        out = task.apply({arm: int(rng.choice(legal))})
        outs.append(out)
        h.update(task.observation(task.acting_arm).tobytes())
        if out.terminated:
            break
    for out in reversed(outs):
        task.undo(out)
        h.update(task.observation(task.acting_arm).tobytes())
        h.update(task.placement_mask(task.acting_arm).tobytes())
    return h.hexdigest()


@pytest.mark.parametrize(
    "name, digest",
    [
        ("Span-v0", "b89a3bb6087ca63e35572cd52a73570caa84ce04d0ce34a672c0b94dd2ea97f2"),
        ("SpanHourglass-v0", "19ed37471ef9dffa887c9a9bfc2060c7c16d92c05a0ea56872d6b1dd9ee31885"),
        ("Span-v0 mask_unstable", "a5703a80b813d18e4a3b7f9541157c681bd2d7af2f1f312d5ae1414018f19ad9"),
        ("SpanHourglass-Easy-v0 mask_unstable", "59980c6dd9d584c8be874ce92d984a06530261d3e309ac71a1057f78ad5d5aae"),
        ("span_parallel_v0", "ebb85650d3dcffbd3d7e2447d262eb899a2b0d1334745e306a7983ae00b8319d"),
        ("undo", "11fba6351cf56c5046129398deddc142510c02bc3c086cf8092847a2e7769523"),
    ],
)
def test_fixed_episodes_observe_as_before(name, digest):
    runs = {
        "Span-v0": lambda: gym_episodes_hash("Span-v0", 0, 3),
        "SpanHourglass-v0": lambda: gym_episodes_hash("SpanHourglass-v0", 1, 2),
        "Span-v0 mask_unstable": lambda: gym_episodes_hash("Span-v0", 0, 3, mask_unstable=True),
        "SpanHourglass-Easy-v0 mask_unstable": lambda: gym_episodes_hash("SpanHourglass-Easy-v0", 1, 2, mask_unstable=True),
        "span_parallel_v0": lambda: parallel_episodes_hash(2, 3),
        "undo": lambda: undo_hash(3),
    }
    assert runs[name]() == digest


def test_observation_module_names_every_feature():
    named = {ob.OCCUPIED, *ob.SIDES, ob.LAST_BLOCK, ob.GROUND, *ob.HELD, ob.TURN, ob.LEFT_REGION, ob.RIGHT_REGION}
    assert named == set(range(len(FEATURES)))
