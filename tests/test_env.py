"""The centralised Gymnasium environment."""

import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import InvalidAction

import sb3_span  # noqa: F401
from sb3_span.envs import ENV_IDS
from sb3_span.envs.blocks import block_shape

HEX_ROW1 = lambda cx: (int(round(cx - 0.5)), 1)  # noqa: E731, RUF046  hexagon offset with its centre at real x = cx, row 1


def hexagon_offset(cx: float, row: int) -> tuple[int, int]:
    return int(round(cx - row / 2)), row  # noqa: RUF046


def find_action(env, block_type: str, offset: tuple[int, int]) -> int:
    """The first legal action that places ``block_type`` at ``offset`` (the hand-scripted policy's lookup)."""
    task = env.unwrapped.task
    t = task.block_types.index(block_type)
    for a in np.flatnonzero(env.unwrapped.action_masks()):
        if task.placement(int(a) % task.n_sub) == (t, offset):
            return int(a)
    raise AssertionError(f"no legal action places {block_type} at {offset}")


HEXAGONS = ("hexagon",)
HOURGLASSES = ("hexagon", "hourglass-0", "hourglass-60", "hourglass-120")
#: Every registered id's block list, action count and grid shape, written out: a block type added to
#: sb3_span.envs.blocks.BLOCK_TYPES (or any other change) must not change an existing id's spaces, on which every
#: shipped agent of that id depends. A new id is a new row.
PINNED = {
    "Span-v0": (HEXAGONS, 1848, (22, 10, 15)),
    "Span-Easy-v0": (HEXAGONS, 1848, (22, 10, 15)),
    "Span-Hard-v0": (HEXAGONS, 1584, (22, 10, 15)),
    "SpanHourglass-v0": (HOURGLASSES, 192, (22, 20, 30)),
    "SpanHourglass-Easy-v0": (HOURGLASSES, 192, (22, 20, 30)),
    "SpanHourglass-Intermediate-v0": (HOURGLASSES, 192, (22, 20, 30)),
    "SpanHourglass-Hard-v0": (HOURGLASSES, 192, (22, 20, 30)),
    "SpanHourglass-Extreme-v0": (HOURGLASSES, 192, (22, 20, 30)),
    "SpanHourglass-Wide-v0": (HOURGLASSES, 192, (22, 32, 40)),
}


def test_every_registered_id_pins_its_block_list_and_spaces():
    assert set(PINNED) == set(ENV_IDS)
    for env_id, (blocks, n_actions, grid) in PINNED.items():
        assert tuple(gym.spec(env_id).kwargs["block_types"]) == blocks, env_id  # named in the id's kwargs
        env = gym.make(env_id)
        assert env.unwrapped.task.block_types == blocks, env_id
        assert (env.action_space.n, env.observation_space["observation"].shape) == (n_actions, grid), env_id
        env.close()


@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_env_checkers_accept_every_id(env_id):
    from gymnasium.utils.env_checker import check_env as gym_check
    from stable_baselines3.common.env_checker import check_env as sb3_check

    env = gym.make(env_id)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        gym_check(env.unwrapped, skip_render_check=True)
        sb3_check(gym.make(env_id).unwrapped, warn=True)
    # SB3's checker takes every 3-D Box for an image: the (C, rows, cols) uint8 0/1 grid gets its three image
    # warnings (bounds not [0, 255], smaller than 36x36, a channel axis it guesses to be last). The grid is not
    # an image: TriangleGridCNN reads it unnormalised. Exactly those are expected; anything else fails.
    pinned = (
        "upper and lower bounds are not in [0, 255]",
        "minimal resolution for an image is 36x36",
        "Treating image space as channels-last",
    )
    messages = [str(w.message) for w in caught]
    unexpected = [m for m in messages if not any(p in m for p in pinned)]
    assert not unexpected, unexpected
    assert all(any(p in m for m in messages) for p in pinned[:2])


def rollout(env, seed, n_steps=60):
    rng = np.random.default_rng(seed)
    obs, info = env.reset(seed=seed)
    trace = [info["gap"]]
    for _ in range(n_steps):
        a = int(rng.choice(np.flatnonzero(obs["action_mask"])))
        obs, r, term, trunc, info = env.step(a)
        trace.append((a, r, term, trunc, info["termination"], obs["observation"].sum()))
        if term or trunc:
            obs, info = env.reset()
            trace.append(info["gap"])
    return trace


@pytest.mark.parametrize("env_id", ["Span-v0", "SpanHourglass-v0"])
def test_same_seed_same_episodes(env_id):
    assert rollout(gym.make(env_id), 3) == rollout(gym.make(env_id), 3)
    assert rollout(gym.make(env_id), 3) != rollout(gym.make(env_id), 4)


def test_gap_is_drawn_from_the_range_and_options_fix_it():
    env = gym.make("SpanHourglass-Hard-v0")
    gaps = {env.reset(seed=s)[1]["gap"] for s in range(40)}
    assert gaps == {8, 9, 10}
    _, info = env.reset(options={"gap": 3})
    assert info["gap"] == 3 and info["category"] == "easy"
    with pytest.raises(ValueError, match=r"options\['gap'\]=29.*1\.\.28"):
        env.reset(options={"gap": 29})
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(options={"width": 3})


# ---------------------------------------------------------------- mask completeness
def legal_by_brute_force(env, action: int) -> bool:
    """Independent legality: decode, place with Structure.relative_offset / fits, check the support touches."""
    u = env.unwrapped
    task = u.task
    arm, slot, t, k, i_sup, i_new = np.unravel_index(action, u.action_shape)
    if arm != task.acting_arm:
        return False
    s = task.asm.structure
    if task.support == "last":
        support = task.last_piece if slot == 0 else None
    else:
        support = slot if slot < len(s.pieces) else None
    if support is None:
        return False
    shape = block_shape(task.block_types[t])
    off = s.relative_offset(int(support), int(k), int(i_sup), shape, int(i_new))
    if off is None or not s.fits(shape, off):
        return False
    idx = s.place(shape, off, arm)
    touches = int(support) in s.touching(idx)
    s.remove_last()
    return touches


def check_mask(env):
    mask = env.unwrapped.action_masks()
    assert np.array_equal(mask, env.unwrapped._obs()["action_mask"].astype(bool))
    for a in range(env.action_space.n):
        assert bool(mask[a]) == legal_by_brute_force(env, a), env.unwrapped.describe_action(a)


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(n_cols=6, n_rows=4, gap_range=(1, 2), max_steps=4),
        dict(
            n_cols=7,
            n_rows=5,
            block_types=("hexagon", "hourglass-0", "hourglass-60", "hourglass-120"),
            support="last",
            layout="long_left",
            gap_range=(1, 3),
            max_steps=5,
        ),
    ],
)
def test_mask_is_complete_exhaustively_on_small_grids(kwargs):
    from sb3_span.envs.span_env import SpanningEnv

    env = SpanningEnv(**kwargs)
    for seed in range(6):
        _obs, _ = env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        while True:
            check_mask(env)
            legal = np.flatnonzero(env.action_masks())
            _obs, _, term, trunc, _ = env.step(int(rng.choice(legal)))
            if term or trunc:
                break


@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_mask_is_complete_on_random_states(env_id):
    env = gym.make(env_id)
    rng = np.random.default_rng(1)
    obs, _ = env.reset(seed=1)
    checked = 0
    while checked < 4:
        if rng.random() < 0.5:
            check_mask(env)
            checked += 1
        obs, _, term, trunc, _ = env.step(int(rng.choice(np.flatnonzero(obs["action_mask"]))))
        if term or trunc:
            obs, _ = env.reset()


# ---------------------------------------------------------------- scripted episodes and rewards
ARCH = [(4.5, 1), (6, 2), (7.5, 3), (9, 2), (10.5, 1)]  # hexagon centres of a 5-block arch over gap 3


def test_two_arms_cross_a_gap_of_3_by_alternating_holds():
    env = gym.make("Span-Hard-v0", invalid_action="raise", compute_margin="always")
    _obs, info = env.reset(seed=0, options={"gap": 3})
    rewards, infos = [], []
    for cx, row in ARCH:
        _obs, r, term, trunc, info = env.step(find_action(env, "hexagon", hexagon_offset(cx, row)))
        rewards.append(r)
        infos.append(info)
    assert term and not trunc and info["is_success"] and info["termination"] == "success"
    assert info["n_blocks"] == 5 and info["margin"] == pytest.approx(0.3804, abs=1e-3)
    # each step: -0.2 per placement, +0.05 per contact side, +0.4 when the free distance shrinks
    contacts = [1, 1, 1, 1, 2]  # the last block touches the base and block 3
    closer = [False, True, True, True, True]  # the first hexagon reaches no nearer than the base edge (distance 3)
    expected = [-0.2 + 0.05 * c + 0.4 * k for c, k in zip(contacts, closer, strict=True)]
    expected[-1] += 5.0
    assert rewards == pytest.approx(expected)
    assert [i["acting_arm"] for i in infos] == [1, 0, 1, 0, 1]
    blocks = [b for b in env.unwrapped.export_structure()["blocks"] if b["support"] != "ground"]
    assert [b["support"] for b in blocks] == ["free"] * 5  # both arms released at the end
    assert [b["arm"] for b in blocks] == [0, 1, 0, 1, 0]


def test_material_aware_weights_pay_per_width_closed_and_charge_blocks_at_success():
    """closer_per_width telescopes to 0.4 x gap whatever the steps; success_per_block costs 0.15 per block."""
    weights = dict(closer=0.0, closer_per_width=0.4, success_per_block=-0.15)
    env = gym.make("Span-Hard-v0", invalid_action="raise", rewards=weights)
    env.reset(seed=0, options={"gap": 3})
    rewards = [env.step(find_action(env, "hexagon", hexagon_offset(cx, row)))[1] for cx, row in ARCH]
    contacts = [1, 1, 1, 1, 2]
    assert sum(rewards) == pytest.approx(5 * -0.2 + 0.05 * sum(contacts) + 0.4 * 3 + 5.0 - 0.15 * 5)
    step_only = [-0.2 + 0.05 * c for c in contacts]
    assert rewards[0] == pytest.approx(step_only[0])  # the first block does not shrink the gap: nothing for it
    assert all(r > s for r, s in zip(rewards[1:4], step_only[1:4], strict=True))  # each later block closes some width
    # the last block closes the rest and links the bases: its closing share plus the reduced success bonus
    closed_last = (rewards[-1] - step_only[-1] - (5.0 - 0.15 * 5)) / 0.4
    assert 0 < closed_last < 3
    # the defaults are the paper's: neither weight changes a default episode
    assert gym.make("Span-v0").unwrapped.task.rewards.closer_per_width == 0.0
    assert gym.make("Span-v0").unwrapped.task.rewards.success_per_block == 0.0


def test_the_arch_fails_if_the_wrong_arm_lets_go():
    """Figure 3, bottom row: without the other arm's hold the half arch cannot stand: collapse, -2."""
    env = gym.make("Span-Hard-v0", invalid_action="raise")
    env.reset(seed=0, options={"gap": 3})
    env.step(find_action(env, "hexagon", hexagon_offset(4.5, 1)))  # arm 0
    env.step(find_action(env, "hexagon", hexagon_offset(6, 2)))  # arm 1 holds a block on a slanted face
    env.step(find_action(env, "hexagon", hexagon_offset(1.5, 1)))  # arm 0 places elsewhere, not supporting it
    # arm 1 must now release the slanted block: H3, it tips
    _obs, r, term, _trunc, info = env.step(find_action(env, "hexagon", hexagon_offset(3.0, 2)))
    assert term and r == -2.0 and info["termination"] == "collapse" and not info["is_success"]


def test_truncation_is_not_failure():
    env = gym.make("Span-v0", max_steps=2)
    _obs, _ = env.reset(seed=0, options={"gap": 7})
    for cx in (1.5, 13.5):  # far ends of the bases: the free distance does not shrink
        _obs, r, term, trunc, info = env.step(find_action(env, "hexagon", HEX_ROW1(cx)))
    assert trunc and not term and info["termination"] == "truncated" and not info["is_success"]
    assert r == pytest.approx(-0.2 + 0.05)  # a normal step reward, no failure penalty


def test_invalid_actions():
    env = gym.make("Span-v0", invalid_action="raise")
    obs, _ = env.reset(seed=0)
    n = env.action_space.n
    for bad in (-1, n, 2.5, "3", None):
        with pytest.raises(InvalidAction, match="outside the action space"):
            env.step(bad)
    masked = int(np.flatnonzero(obs["action_mask"] == 0)[0])
    with pytest.raises(InvalidAction, match=f"action {masked} is masked"):
        env.step(masked)
    env = gym.make("Span-v0")  # default: penalize
    obs, _ = env.reset(seed=0)
    obs, r, term, _trunc, info = env.step(masked)
    assert term and r == -2.0 and info["termination"] == "invalid"


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(colour="red"), "unknown keyword arguments.*colour"),
        (dict(gap_range=(1, 14)), r"gap_range=\(1, 14\) does not fit.*<= 13"),
        (dict(gap_range=(3, 2)), "gap_range"),
        (dict(rewards={"success": float("inf")}), "success=inf must be a finite number"),
        (dict(rewards={"bonus": 1.0}), "unknown reward weights"),
        (dict(invalid_action="ignore"), "invalid_action='ignore'"),
        (dict(render_mode="ansi"), "render_mode='ansi'"),
        (dict(compute_margin=True), "compute_margin=True"),
        (dict(support="nearest"), "support='nearest'"),
        (dict(block_types=("hexagon", "cube")), "'cube' is not a block type"),
        (dict(max_steps=0), "max_steps=0"),
        (dict(mu=-0.2), "mu=-0.2"),
        (dict(categories={"easy": (3, 1)}), "lo <= hi"),
    ],
)
def test_bad_kwargs(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make("Span-v0", **kwargs)


def test_render_and_export():
    env = gym.make("SpanHourglass-v0", render_mode="rgb_array")
    obs, _ = env.reset(seed=0)
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
    obs, *_ = env.step(int(np.flatnonzero(obs["action_mask"])[0]))
    data = env.unwrapped.export_structure()
    held = [b for b in data["blocks"] if b["support"] == "held"]
    assert len(held) == 1 and held[0]["arm"] == 0 and held[0]["order"] == 0


def test_observation_channels():
    env = gym.make("Span-v0")
    obs, _ = env.reset(seed=0, options={"gap": 3})
    names = env.unwrapped.observation_channels
    grid = obs["observation"]
    assert grid.shape == (len(names), 10, 15) and grid.dtype == np.uint8
    ch = {n: grid[i] for i, n in enumerate(names)}
    assert ch["ground_down"][0].sum() == 12 and ch["ground_up"].sum() == 0  # two 6-triangle bases on row 0
    assert ch["turn_up"].max() == 0  # arm 0 to move
    obs, *_ = env.step(find_action(env, "hexagon", HEX_ROW1(4.5)))
    grid = obs["observation"]
    ch = {n: grid[i] for i, n in enumerate(names)}
    assert ch["held_arm_0_up"].sum() + ch["held_arm_0_down"].sum() == 6
    assert ch["last_block_up"].sum() == 3 and ch["turn_up"].min() == 1
    assert (ch["left_region_up"] >= ch["held_arm_0_up"]).all()  # the block joined the left base's region


def test_mask_unstable_removes_placements_the_other_arm_cannot_release_from():
    env = gym.make("Span-Hard-v0", mask_unstable=True, invalid_action="raise")
    env.reset(seed=0, options={"gap": 3})
    env.step(find_action(env, "hexagon", hexagon_offset(4.5, 1)))
    env.step(find_action(env, "hexagon", hexagon_offset(6, 2)))
    task = env.unwrapped.task
    t = 0
    placements = {task.placement(int(a) % task.n_sub) for a in np.flatnonzero(env.unwrapped.action_masks())}
    assert (t, hexagon_offset(7.5, 3)) in placements  # continues the arch: holds block 1 in place
    assert (t, hexagon_offset(1.5, 1)) not in placements  # leaves block 1 on its slanted face


def test_maskable_ppo_runs_unchanged():
    from sb3_contrib import MaskablePPO

    env = gym.make("SpanHourglass-v0")
    model = MaskablePPO("MultiInputPolicy", env, n_steps=64, batch_size=32, n_epochs=1, seed=0)
    model.learn(128)
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, action_masks=env.unwrapped.action_masks(), deterministic=True)
    assert obs["action_mask"][int(action)] == 1


def test_truncated_step_keeps_the_real_mask():
    # Off-policy learners bootstrap from a truncated transition's next state: its mask must be the legal one
    env = gym.make("Span-v0", max_steps=2)
    env.reset(seed=0, options={"gap": 7})
    for cx in (1.5, 13.5):
        obs, _, term, trunc, _ = env.step(find_action(env, "hexagon", HEX_ROW1(cx)))
    assert trunc and not term
    expected = env.unwrapped.task.placement_mask()
    n_sub = env.unwrapped.task.n_sub
    arm = env.unwrapped.task.acting_arm
    assert expected.any()
    np.testing.assert_array_equal(obs["action_mask"][arm * n_sub : (arm + 1) * n_sub], expected.astype(np.int8))
    assert not obs["action_mask"][(1 - arm) * n_sub : (2 - arm) * n_sub].any()
    np.testing.assert_array_equal(env.unwrapped.action_masks(), obs["action_mask"].astype(bool))


def test_the_wide_task_holds_gaps_1_to_30_and_the_planners_designs_of_1_to_19_succeed_there():
    from sb3_span.common.demonstrations import demonstration_transitions, plan_actions

    wide, exp2 = gym.make("SpanHourglass-Wide-v0"), gym.make("SpanHourglass-v0")
    task = wide.unwrapped.task
    assert task.gap_range == (1, 30) and task.category(25) == "beyond" and task.category(12) == "extreme"
    assert wide.action_space == exp2.action_space  # actions are relative to a support: the grid size does not matter
    for gap in (1, 30):
        _, info = wide.reset(options={"gap": gap})
        assert info["gap"] == gap
    plans = Path(__file__).resolve().parents[1] / "docs" / "planner_results" / "SpanHourglass-v0" / "plans.json"
    actions = plan_actions("SpanHourglass-v0", list(range(1, 20)), plans=plans)
    assert sorted(actions) == list(range(1, 20))
    # replayed in the wide env they are legal and each ends in success there (demonstration_transitions checks)
    steps = demonstration_transitions("SpanHourglass-Wide-v0", actions)
    assert sum(t["info"].get("termination") == "success" for t in steps) == 19


def test_gymnasium_vector_env_masks_around_its_next_step_autoreset():
    """``gymnasium.make_vec`` (Gymnasium's NEXT_STEP autoreset): the step that ends an episode returns its
    terminal observation, whose mask is empty; the next step's action for that sub-env is ignored (whatever it
    is) and returns the reset observation, reward 0, with the new episode's mask. (SB3's VecEnvs reset inside
    the ending step instead and put the terminal observation in ``info["terminal_observation"]``.)"""
    envs = gym.make_vec("Span-Easy-v0", num_envs=2, vectorization_mode="sync")
    obs, _ = envs.reset(seed=0)
    rng = np.random.default_rng(0)
    ended = np.zeros(2, bool)
    resets = 0
    for _ in range(60):
        masks = obs["action_mask"].astype(bool)
        # an empty mask marks a sub-env that just ended: any action will do (0 is masked there, and ignored)
        actions = np.array([rng.choice(np.flatnonzero(m)) if m.any() else 0 for m in masks])
        assert (masks.any(axis=1) | ended).all()
        obs, reward, terminated, truncated, _ = envs.step(actions)
        for i in np.flatnonzero(ended):  # the step after an end was the reset
            assert reward[i] == 0.0 and not terminated[i] and not truncated[i] and obs["action_mask"][i].any()
            resets += 1
        assert not obs["action_mask"][terminated].any()  # a terminal observation offers no action
        ended = terminated | truncated
    assert resets >= 3
    envs.close()
