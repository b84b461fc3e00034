"""Features extractors for the triangular-lattice observation: shapes, lattice graph, equivariance, use in algorithms."""

import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from hypothesis import given, settings
from hypothesis import strategies as st
from sb3_contrib import MaskablePPO
from toy_envs import MaskedCorridorEnv

from sb3_span import SACD, MaskableA2C
from sb3_span.common.extractors import (
    OBS_KEY,
    TriangleGraphExtractor,
    TriangleGridCNN,
    node_index,
    triangle_lattice_edges,
)

th.set_num_threads(1)  # tiny networks: threads cost more than they save on 2 cores


def lattice_space(n_channels: int = 4, n_y: int = 3, n_x: int = 4, n_actions: int = 5) -> spaces.Dict:
    return spaces.Dict(
        {
            "observation": spaces.Box(0, 1, (n_channels, n_y, n_x), np.uint8),
            "action_mask": spaces.Box(0, 1, (n_actions,), np.int8),
        }
    )


def random_obs(space: spaces.Dict, batch: int, seed: int = 0) -> dict[str, th.Tensor]:
    rng = np.random.default_rng(seed)
    grid = rng.integers(0, 2, (batch, *space["observation"].shape))
    mask = rng.integers(0, 2, (batch, *space["action_mask"].shape))
    return {"observation": th.as_tensor(grid, dtype=th.float32), "action_mask": th.as_tensor(mask, dtype=th.float32)}


def neighbours_by_side(x: int, y: int, o: int) -> list[tuple[int, int, int]]:
    """Side neighbours (x, y, o, d) -> (x, y, 1 - o), (x, y + 1 - 2o, 1 - o), (x - 1 + 2o, y + 1 - 2o, 1 - o)."""
    return [(x, y, 1 - o), (x, y + 1 - 2 * o, 1 - o), (x - 1 + 2 * o, y + 1 - 2 * o, 1 - o)]


def test_edge_list_matches_adjacency_on_3x2_grid():
    n_x, n_y = 3, 2
    edges = {tuple(e) for e in triangle_lattice_edges(n_x, n_y).tolist()}
    up, down = (lambda x, y: node_index(x, y, 0, n_x, n_y)), (lambda x, y: node_index(x, y, 1, n_x, n_y))
    expected = {
        (up(0, 0), down(0, 0)), (up(0, 0), down(0, 1)),
        (up(1, 0), down(1, 0)), (up(1, 0), down(1, 1)), (up(1, 0), down(0, 1)),
        (up(2, 0), down(2, 0)), (up(2, 0), down(2, 1)), (up(2, 0), down(1, 1)),
        (up(0, 1), down(0, 1)), (up(1, 1), down(1, 1)), (up(2, 1), down(2, 1)),
    }  # fmt: skip
    assert len(triangle_lattice_edges(n_x, n_y)) == 11  # each undirected edge once
    assert edges == expected


@settings(max_examples=40, deadline=None)
@given(n_x=st.integers(1, 9), n_y=st.integers(1, 9))
def test_edge_list_equals_side_neighbour_rule(n_x, n_y):
    # Independent derivation from the side-neighbour rule of both orientations (original code §3)
    expected = set()
    for o in (0, 1):
        for y in range(n_y):
            for x in range(n_x):
                for nx, ny, no in neighbours_by_side(x, y, o):
                    if 0 <= nx < n_x and 0 <= ny < n_y:
                        pair = sorted([node_index(x, y, o, n_x, n_y), node_index(nx, ny, no, n_x, n_y)])
                        expected.add(tuple(pair))
    edges = triangle_lattice_edges(n_x, n_y)
    assert {tuple(e) for e in edges.tolist()} == expected
    assert len(edges) == len(expected)


def test_graph_node_features_follow_channel_pairs():
    space = lattice_space(n_channels=6, n_y=2, n_x=3)
    extractor = TriangleGraphExtractor(space, coordinates=True)
    obs = random_obs(space, batch=2)
    feats = extractor.node_features(obs)
    assert feats.shape == (2, 12, 3 + 4)
    grid = obs["observation"]
    for x in range(3):
        for y in range(2):
            for o in (0, 1):
                node = feats[1, node_index(x, y, o, 3, 2)]
                assert th.equal(node[:3], grid[1, o::2, y, x])  # feature f sits in channel 2f + o
                assert node[3:5].tolist() == [1.0 - o, float(o)]
                assert node[5:].tolist() == pytest.approx([x / 2, y / 1])


def test_graph_layer_is_local():
    # One gated graph convolution: a node's input change reaches only the node and its lattice neighbours
    space = lattice_space(n_channels=2, n_y=3, n_x=4)
    extractor = TriangleGraphExtractor(space, n_layers=1)
    obs = random_obs(space, batch=1)
    changed = {key: value.clone() for key, value in obs.items()}
    x, y, o = 1, 1, 0
    changed["observation"][0, o, y, x] = 1.0 - changed["observation"][0, o, y, x]
    with th.no_grad():
        diff = (extractor.node_embeddings(obs) - extractor.node_embeddings(changed)).abs().sum(dim=2)[0]
    node = node_index(x, y, o, 4, 3)
    edges = triangle_lattice_edges(4, 3)
    neighbours = set(edges[edges[:, 0] == node, 1]) | set(edges[edges[:, 1] == node, 0]) | {node}
    touched = set(th.nonzero(diff > 1e-7).flatten().tolist())
    assert touched <= neighbours and node in touched


@pytest.mark.parametrize(
    "extractor_class, kwargs",
    [
        (TriangleGridCNN, dict(features_dim=48, padding=1)),
        (TriangleGridCNN, dict(features_dim=16, n_conv_layers=1, batch_norm=True)),
        (TriangleGraphExtractor, dict(features_dim=40)),
        (TriangleGraphExtractor, dict(features_dim=24, readout="mean_max", coordinates=False)),
    ],
)
def test_features_dim_and_mask_ignored(extractor_class, kwargs):
    space = lattice_space()
    extractor = extractor_class(space, **kwargs).eval()
    obs = random_obs(space, batch=3)
    other_mask = dict(obs, action_mask=1.0 - obs["action_mask"])
    with th.no_grad():
        out = extractor(obs)
        assert out.shape == (3, kwargs["features_dim"]) == (3, extractor.features_dim)
        assert th.equal(out, extractor(other_mask))
        assert th.equal(out, extractor(obs["observation"]))  # a plain Box grid works too


def test_cnn_is_translation_equivariant_and_keeps_position():
    space = spaces.Box(0, 1, (2, 8, 8), np.uint8)
    cnn = TriangleGridCNN(space, n_channels=8, n_conv_layers=2)
    grid = th.zeros((1, 2, 8, 8))
    grid[0, 0, 4, 3] = grid[0, 1, 4, 4] = 1.0  # an up and a down triangle
    shifted_x = th.roll(grid, 1, dims=3)
    shifted_y = th.roll(grid, 1, dims=2)
    with th.no_grad():
        maps = cnn.feature_maps(grid)
        assert maps.shape == (1, 8, 4, 4)  # no padding: 8 - 2 - 2
        assert th.allclose(cnn.feature_maps(shifted_x)[..., 1:], maps[..., :-1])
        assert th.allclose(cnn.feature_maps(shifted_y)[..., 1:, :], maps[..., :-1, :])
        assert not th.allclose(cnn(grid), cnn(shifted_x))  # the fully connected layer sees where


def test_bad_observations_raise():
    with pytest.raises(ValueError, match=r"'observation' key.*got keys \['action_mask', 'grid'\]"):
        TriangleGridCNN(spaces.Dict({"grid": spaces.Box(0, 1, (2, 3, 3)), "action_mask": spaces.Box(0, 1, (3,))}))
    with pytest.raises(ValueError, match="Box of shape \\(C, Y, X\\)"):
        TriangleGraphExtractor(spaces.Box(0, 1, (5,)))
    with pytest.raises(ValueError, match=r"even C.*C = 3"):
        TriangleGraphExtractor(lattice_space(n_channels=3))
    with pytest.raises(ValueError, match="too small for 3 conv layers"):
        TriangleGridCNN(lattice_space(n_y=3, n_x=4))
    with pytest.raises(ValueError, match="readout must be 'flatten' or 'mean_max', got 'sum'"):
        TriangleGraphExtractor(lattice_space(), readout="sum")
    for bad in (0, 1.5, True, "2"):
        with pytest.raises(ValueError, match=f"first_stride must be an integer >= 1, got {bad!r}"):
            TriangleGridCNN(lattice_space(), first_stride=bad)
    with pytest.raises(ValueError, match="stride must be an integer >= 1, got 0"):
        TriangleGridCNN(lattice_space(), stride=0)


def test_first_stride_subsamples_the_first_convolution():
    space = spaces.Box(0, 1, (22, 20, 30), np.uint8)  # the SpanHourglass-v0 grid
    cnn = TriangleGridCNN(space, n_channels=4, n_conv_layers=2, padding=1, first_stride=2, stride=1)
    x = th.rand(3, 22, 20, 30)
    assert cnn.feature_maps(x).shape == (3, 4, 10, 15)  # ceil(20 / 2) x ceil(30 / 2), kept by the second conv
    # the first layer is the plain convolution read at every second row and column
    first = cnn.cnn[0]
    dense = th.nn.functional.conv2d(x, first.weight, first.bias, stride=1, padding=1)
    th.testing.assert_close(first(x), dense[:, :, ::2, ::2])


EXTRACTORS = [
    (TriangleGridCNN, dict(features_dim=32, n_channels=16, padding=1)),
    (TriangleGraphExtractor, dict(features_dim=32, hidden_dim=16, n_layers=2)),
]
ALGOS = [
    (SACD, dict(learning_starts=100, batch_size=32, buffer_size=1000, policy_kwargs=dict(net_arch=[64]))),
    (MaskableA2C, dict(n_steps=5)),
    (MaskablePPO, dict(n_steps=64, batch_size=32, n_epochs=2)),
]


@pytest.mark.parametrize("extractor_class, extractor_kwargs", EXTRACTORS, ids=["cnn", "graph"])
@pytest.mark.parametrize("algo, algo_kwargs", ALGOS, ids=["sacd", "a2c_mask", "ppo_mask"])
def test_extractor_inside_algorithm(extractor_class, extractor_kwargs, algo, algo_kwargs):
    env = MaskedCorridorEnv()
    algo_kwargs = dict(algo_kwargs)
    policy_kwargs = dict(algo_kwargs.pop("policy_kwargs", {}), features_extractor_class=extractor_class)
    policy_kwargs["features_extractor_kwargs"] = extractor_kwargs
    model = algo("MultiInputPolicy", env, policy_kwargs=policy_kwargs, seed=0, device="cpu", **algo_kwargs)
    model.learn(300 if algo is not SACD else 200)
    owner = model.actor if algo is SACD else model.policy  # SACD's extractors sit in its actor and critics
    assert isinstance(owner.features_extractor, extractor_class)
    assert env.n_invalid == 0
    obs, _ = env.reset(seed=1)
    action, _ = model.predict(obs, deterministic=True, action_masks=env.action_masks())
    assert env.action_masks()[int(action)]


def test_save_load_with_graph_extractor(tmp_path):
    # The lattice edge list is a non-persistent buffer: rebuilt from the space, not stored in the zip
    env = MaskedCorridorEnv()
    policy_kwargs = dict(net_arch=[32], features_extractor_class=TriangleGraphExtractor)
    policy_kwargs["features_extractor_kwargs"] = dict(hidden_dim=8)
    model = SACD("MultiInputPolicy", env, policy_kwargs=policy_kwargs, seed=0, device="cpu")
    model.save(tmp_path / "graph.zip")
    loaded = SACD.load(tmp_path / "graph.zip", env=env, device="cpu")
    obs = {"observation": np.stack([env.grid_for(p) for p in range(6)]), "action_mask": np.ones((6, 3), dtype=np.int8)}
    assert np.array_equal(model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0])


# ---------------------------------------------------------------------------------------------- SupportCropCNN
def _planner_states(env_id: str, gaps: list[int]) -> th.Tensor:
    """The observation grids along the planner's designs of ``gaps`` (experiment 2), replayed in ``env_id``."""
    from pathlib import Path

    from sb3_span.common.demonstrations import demonstration_transitions, plan_actions

    plans = Path(__file__).resolve().parents[1] / "docs" / "planner_results" / "SpanHourglass-v0" / "plans.json"
    steps = demonstration_transitions(env_id, plan_actions("SpanHourglass-v0", gaps, plans=plans))
    return th.as_tensor(np.stack([t["obs"]["observation"] for t in steps]))


def _crop_pair(seed: int = 0):
    import gymnasium as gym

    import sb3_span  # noqa: F401  (registers the ids)
    from sb3_span.common.extractors import SupportCropCNN

    th.manual_seed(seed)
    small = SupportCropCNN(gym.make("SpanHourglass-v0").observation_space)
    wide = SupportCropCNN(gym.make("SpanHourglass-Wide-v0").observation_space)
    wide.load_state_dict(small.state_dict())  # the weights do not depend on the grid's size
    return small, wide


def test_support_crop_gives_the_same_features_for_a_structure_translated_to_a_wider_grid():
    """The right base sits at the grid's last column, so a design of SpanHourglass-v0 (30 x 20) replayed on
    SpanHourglass-Wide-v0 (40 x 32) is the same structure 10 columns further right: same features, state by
    state, from the same weights; different states give different features."""
    small, wide = _crop_pair()
    a, b = _planner_states("SpanHourglass-v0", [5, 12]), _planner_states("SpanHourglass-Wide-v0", [5, 12])
    assert a.shape[2:] == (20, 30) and b.shape[2:] == (32, 40) and len(a) == len(b) == 15
    with th.no_grad():
        fa, fb = small(a), wide(b)
    th.testing.assert_close(fa, fb, rtol=0, atol=1e-6)
    assert (fa[1:] - fa[:-1]).abs().amax(dim=1).min() > 0  # consecutive states differ


def test_support_crop_is_invariant_to_a_shift_inside_a_larger_canvas():
    """The scene drawn into a 100-column canvas at two column offsets (the window reaches no canvas edge):
    identical features; the anchor moves with the scene."""
    import gymnasium as gym
    from gymnasium import spaces as gspaces

    from sb3_span.common.extractors import SupportCropCNN

    grids = _planner_states("SpanHourglass-v0", [7])
    canvas_space = gspaces.Box(0, 1, (grids.shape[1], 20, 100), dtype=np.uint8)
    th.manual_seed(1)
    ext = SupportCropCNN(canvas_space)
    shifted = []
    for dx in (20, 45):
        canvas = th.zeros((len(grids), grids.shape[1], 20, 100), dtype=grids.dtype)
        canvas[..., dx : dx + 30] = grids
        shifted.append(canvas)
    with th.no_grad():
        th.testing.assert_close(ext(shifted[0]), ext(shifted[1]), rtol=0, atol=1e-6)
        rows0, cols0, _ = ext.anchor(shifted[0].float())
        rows1, cols1, _ = ext.anchor(shifted[1].float())
    assert th.equal(rows0, rows1) and th.equal(cols1 - cols0, th.full_like(cols0, 25))
    assert gym.make("SpanHourglass-v0").observation_space[OBS_KEY].shape == grids.shape[1:]


def test_support_crop_anchor_and_global_features_known_answers():
    """Bare grounds of gap 5 (SpanHourglass-v0): the support is the start base, the single triangle (0, 29), not a
    block; the far region's nearest cell is the left base's edge cell (0, 23), 6 triangle widths to the left in
    the real plane, and the nearest ground is the base itself (distance 0)."""
    small, _ = _crop_pair()
    grids = _planner_states("SpanHourglass-v0", [5]).float()
    rows, cols, is_block = small.anchor(grids)
    assert (rows[0].item(), cols[0].item(), bool(is_block[0])) == (0, 29, False)
    assert bool(is_block[1:].all())  # after the first placement the support is the last block
    g = small.global_features(grids, rows, cols, is_block)[0] * small.scale
    th.testing.assert_close(g, th.tensor([-6.0, 0.0, 6.0, 0.0, 0.0, 0.0, 0.0, 0.0]), rtol=0, atol=1e-5)
    window = small.window(grids, rows, cols)
    assert window.shape == (len(grids), grids.shape[1] + 1, 16, 24)
    # the window is centred on the anchor: its centre cell is the anchor's cell, the on-grid channel ends at the
    # grid's right edge (column 29 + 1) and its lower bound (row -1)
    on_grid = window[0, -1]
    assert on_grid[8, 12] == 1 and on_grid[8, 13] == 0 and on_grid[7, 12] == 0


def test_support_views_of_a_batch_are_computed_once_and_only_for_the_same_content():
    """The update runs three extractors four times on two batches (each a new float copy): a copy with the same
    content gets the stored views (the same tensors), equal to a fresh computation; a batch that differs in one
    cell, or an extractor with another crop, computes its own."""
    small, _ = _crop_pair()
    grids = _planner_states("SpanHourglass-v0", [5, 12]).float()
    masks = small.feature_masks(grids)
    rows, cols, is_block = small.anchor(grids, masks)
    fresh = small.window(grids, rows, cols), small.global_features(grids, rows, cols, is_block, masks)
    first = small.support_views(grids)
    again = small.support_views(grids.clone())
    assert again[0] is first[0] and again[1] is first[1]
    assert th.equal(first[0], fresh[0]) and th.equal(first[1], fresh[1])
    changed = grids.clone()
    changed[3, :, 0, 0] = 1 - changed[3, :, 0, 0]
    other = small.support_views(changed)
    assert other[0] is not first[0] and not th.equal(other[0], first[0])
    import gymnasium as gym

    from sb3_span.common.extractors import SupportCropCNN

    narrow = SupportCropCNN(gym.make("SpanHourglass-v0").observation_space, crop=(8, 12))
    assert narrow.support_views(grids.clone())[0].shape[2:] == (8, 12)


def test_a_size_agnostic_agent_loads_for_another_grid_and_a_fixed_size_one_is_refused(tmp_path):
    """``load_for_env``: a SupportCropCNN agent saved on SpanHourglass-v0 acts on SpanHourglass-Wide-v0 with the
    same logits for the translated structure; a TriangleGridCNN agent gets an error naming its extractor."""
    import gymnasium as gym

    from sb3_span.common.evaluation import load_for_env
    from sb3_span.common.extractors import SupportCropCNN, TriangleGridCNN

    small_env, wide_env = gym.make("SpanHourglass-v0"), gym.make("SpanHourglass-Wide-v0")
    kwargs = dict(net_arch=[16], features_extractor_kwargs=dict(features_dim=16))
    SACD(
        "MultiInputPolicy",
        small_env,
        buffer_size=100,
        seed=0,
        policy_kwargs=dict(features_extractor_class=SupportCropCNN, **kwargs),
    ).save(tmp_path / "crop")
    model = load_for_env(SACD, tmp_path / "crop.zip", wide_env)
    assert model.observation_space == wide_env.observation_space
    small = SACD.load(tmp_path / "crop.zip")
    a, b = _planner_states("SpanHourglass-v0", [6]), _planner_states("SpanHourglass-Wide-v0", [6])
    valid = th.ones((len(a), small_env.action_space.n), dtype=th.bool)
    with th.no_grad():
        la = small.policy.actor.action_log_probs({OBS_KEY: a.float(), "action_mask": valid.float()}, valid)
        lb = model.policy.actor.action_log_probs({OBS_KEY: b.float(), "action_mask": valid.float()}, valid)
    th.testing.assert_close(la, lb, rtol=0, atol=1e-6)
    SACD(
        "MultiInputPolicy",
        small_env,
        buffer_size=100,
        seed=0,
        policy_kwargs=dict(features_extractor_class=TriangleGridCNN, **kwargs),
    ).save(tmp_path / "flat")
    with pytest.raises(ValueError, match="its extractor TriangleGridCNN reads a grid of fixed size"):
        load_for_env(SACD, tmp_path / "flat.zip", wide_env)


@pytest.mark.parametrize(
    "kwargs,message",
    [
        (dict(crop=(3, 24)), "crop must be"),
        (dict(crop=16), "crop must be"),
        (dict(start="up"), "start must be one of"),
        (dict(scale=0.0), "scale must be"),
        (dict(n_conv_layers=0), "n_conv_layers must be"),
    ],
)
def test_support_crop_bad_kwargs_are_named(kwargs, message):
    import gymnasium as gym

    from sb3_span.common.extractors import SupportCropCNN

    with pytest.raises(ValueError, match=message):
        SupportCropCNN(gym.make("SpanHourglass-v0").observation_space, **kwargs)
    with pytest.raises(ValueError, match="the grid needs the env's 22 channels"):
        SupportCropCNN(lattice_space())
