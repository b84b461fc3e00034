"""Features extractors for the triangular-lattice observation ``{"observation": (C, Y, X), "action_mask": (N,)}``.

The grid is an isometric triangular lattice in axial coordinates: cell (x, y, o), o = 0 an up triangle and
o = 1 a down triangle. Channel ``2f`` holds feature f on up triangles, channel ``2f + 1`` on down triangles.
Both extractors read only the ``"observation"`` key (the mask reaches the policy separately), or a plain
``Box`` observation of that shape, and plug into SACD, MaskableA2C and MaskablePPO through
``policy_kwargs=dict(features_extractor_class=..., features_extractor_kwargs=...)``.
"""

from __future__ import annotations

from typing import ClassVar

import gymnasium as gym
import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from sb3_span.envs.constants import OBS_KEY  # the grid's key in the Dict observation, defined with the envs
from sb3_span.envs.observation import FEATURES, GROUND, LAST_BLOCK, LEFT_REGION, OCCUPIED, RIGHT_REGION, channel


def grid_space(observation_space: gym.Space) -> spaces.Box:
    """
    :param observation_space: the Dict observation (with an ``"observation"`` key) or the grid Box itself
    :return: the ``(C, Y, X)`` grid space
    """
    if isinstance(observation_space, spaces.Dict):
        if OBS_KEY not in observation_space.spaces:
            keys = sorted(observation_space.spaces)
            raise ValueError(f"Dict observation needs an {OBS_KEY!r} key holding the (C, Y, X) grid, got keys {keys}")
        observation_space = observation_space.spaces[OBS_KEY]
    if not isinstance(observation_space, spaces.Box) or len(observation_space.shape) != 3:
        raise ValueError(f"the lattice grid must be a Box of shape (C, Y, X), got {observation_space}")
    return observation_space


def _grid(observations: th.Tensor | dict[str, th.Tensor]) -> th.Tensor:
    # Mask key ignored on purpose: masking happens on the logits, not in the features
    return observations[OBS_KEY] if isinstance(observations, dict) else observations


class TriangleGridCNN(BaseFeaturesExtractor):
    """
    The paper's CNN encoder: the up/down channel pairs stacked as ordinary image channels over the sheared
    axial grid, a 3x3 conv stack (ReLU), optional BatchNorm, then one fully connected ReLU layer. The paper's
    further fully connected layers (3 x 128 in its large config) map to the policy's ``net_arch``.

    A convolution on the sheared grid is translation-equivariant along the lattice axes, so a structure
    shifted by whole cells gives shifted feature maps; the fully connected layer keeps where things are (the
    gap position matters). Paper defaults: 64 channels, 1 + 6 convs, stride 1, no padding.

    :param observation_space: the Dict observation (``"observation"`` key) or the grid Box (C, Y, X)
    :param features_dim: size of the output (fully connected) layer
    :param n_channels: channels of every conv layer
    :param n_conv_layers: number of conv layers (the paper: 1 + L)
    :param kernel_size: conv kernel size
    :param stride: stride of the conv layers after the first (the paper's s)
    :param first_stride: stride of the first conv layer (1 as the paper; 2 computes it at a quarter of the
        positions, which is most of the extractor's cost on a 20x30 grid, see benchmarks/bench_train.py)
    :param padding: zero padding of every conv layer (the paper: 0)
    :param batch_norm: BatchNorm2d on the conv output (the paper's ``SAC_batch_norm``)
    """

    def __init__(
        self,
        observation_space: gym.Space,
        features_dim: int = 128,
        n_channels: int = 64,
        n_conv_layers: int = 3,
        kernel_size: int = 3,
        stride: int = 1,
        padding: int = 0,
        batch_norm: bool = False,
        first_stride: int = 1,
    ):
        grid = grid_space(observation_space)
        if n_conv_layers < 1:
            raise ValueError(f"n_conv_layers must be >= 1, got {n_conv_layers}")
        for name, value in (("stride", stride), ("first_stride", first_stride)):
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        super().__init__(observation_space, features_dim)
        n_in, height, width = grid.shape
        layers: list[nn.Module] = []
        for idx in range(n_conv_layers):
            layer_stride = first_stride if idx == 0 else stride
            layers += [nn.Conv2d(n_in if idx == 0 else n_channels, n_channels, kernel_size, layer_stride, padding), nn.ReLU()]
            height = (height + 2 * padding - kernel_size) // layer_stride + 1
            width = (width + 2 * padding - kernel_size) // layer_stride + 1
            if height < 1 or width < 1:
                raise ValueError(
                    f"grid {grid.shape[1]}x{grid.shape[2]} (Y x X) is too small for {n_conv_layers} conv layers "
                    f"(kernel {kernel_size}, strides {first_stride}/{stride}, padding {padding}): use fewer layers or padding"
                )
        if batch_norm:
            layers.append(nn.BatchNorm2d(n_channels))
        self.cnn = nn.Sequential(*layers)
        #: size of the flattened conv output
        self.n_flatten = n_channels * height * width
        self.linear: nn.Module = nn.Sequential(nn.Flatten(), nn.Linear(self.n_flatten, features_dim), nn.ReLU())

    def feature_maps(self, observations: th.Tensor | dict[str, th.Tensor]) -> th.Tensor:
        """:return: the conv feature maps, shape ``(batch, n_channels, Y', X')``."""
        return self.cnn(_grid(observations).float())

    def forward(self, observations: th.Tensor | dict[str, th.Tensor]) -> th.Tensor:
        return self.linear(self.feature_maps(observations))


def feature_channels(feature: int) -> tuple[int, int]:
    """:return: the (up, down) channel pair of an observation feature (an index into
    :data:`~sb3_span.envs.observation.FEATURES`, e.g. :data:`~sb3_span.envs.observation.GROUND`)."""
    return channel(feature, 0), channel(feature, 1)


#: The region a build under the ``last`` rule starts from, and the one it must reach, per ``start`` kwarg.
_REGIONS = {"right": (RIGHT_REGION, LEFT_REGION), "left": (LEFT_REGION, RIGHT_REGION)}
#: The lattice's real coordinates per axial cell (x, y): centre x = x + y / 2 + 1/2, centre y = y * sqrt(3) / 2.
_ROW_HEIGHT = float(np.sqrt(3.0) / 2.0)


class SupportCropCNN(BaseFeaturesExtractor):
    """
    A size-agnostic extractor for the ``last`` support rule (experiment 2): a window of the grid centred on the
    support block, a small CNN over it, and a few global features relative to the support, so that the same
    weights run on a grid of any size and a structure translated across the grid gives the same features.

    The action space is already local: every placement is a side of the *support* (the last block placed, or
    the start base before the first block) against a side of the new block. The window is ``crop`` =
    (rows, columns) of the sheared axial grid centred on the support's lowest-leftmost cell (the last-block
    channels, or the start base: ground cells of the start region), with one extra channel that is 1 on the
    grid and 0 beyond its edge (the edge limits placements). The global features are the real-plane vectors
    (dx, dy) and distances from that cell to the nearest cell of the far region (what the span must reach) and
    to the nearest ground cell, whether the support is a block, and the number of blocks placed, each divided
    by ``scale``. Every one of them is a difference of positions, so none depends on where the scene lies.

    :param observation_space: the Dict observation (``"observation"`` key) or the grid Box (C, Y, X)
    :param features_dim: size of the output (fully connected) layer
    :param crop: (rows, columns) of the window
    :param n_channels: channels of every conv layer
    :param n_conv_layers: number of conv layers
    :param kernel_size: conv kernel size
    :param first_stride: stride of the first conv layer
    :param stride: stride of the conv layers after the first
    :param padding: zero padding of every conv layer
    :param start: the env's ``start`` kwarg: the side whose base supports the first block
    :param scale: divisor of the global distances (triangle widths), so that they stay of order one
    """

    feature_index: th.Tensor  # buffers registered in __init__
    row_offsets: th.Tensor
    col_offsets: th.Tensor
    target_index: th.Tensor

    def __init__(
        self,
        observation_space: gym.Space,
        features_dim: int = 128,
        crop: tuple[int, int] | list[int] = (16, 24),
        n_channels: int = 16,
        n_conv_layers: int = 2,
        kernel_size: int = 3,
        first_stride: int = 2,
        stride: int = 1,
        padding: int = 1,
        start: str = "right",
        scale: float = 16.0,
    ):
        grid = grid_space(observation_space)
        if grid.shape[0] != len(FEATURES) * 2:
            raise ValueError(f"the grid needs the env's {len(FEATURES) * 2} channels (FEATURES up/down), got {grid.shape[0]}")
        if start not in _REGIONS:
            raise ValueError(f"start must be one of {sorted(_REGIONS)} (the env's start kwarg), got {start!r}")
        crop_ok = isinstance(crop, (tuple, list)) and len(crop) == 2
        if not crop_ok or not all(isinstance(v, int) and not isinstance(v, bool) and v >= 4 for v in crop):
            raise ValueError(f"crop must be (rows, columns), two integers >= 4, got {crop!r}")
        if not (isinstance(scale, (int, float)) and np.isfinite(scale) and scale > 0):
            raise ValueError(f"scale must be a finite number > 0, got {scale!r}")
        super().__init__(observation_space, features_dim)
        self.crop = (int(crop[0]), int(crop[1]))
        self.scale = float(scale)
        self._view_settings = (self.crop, self.scale, start)  # what the support views depend on
        start_region, far_region = _REGIONS[start]
        # the channel pairs of the features read, in this order: support, ground, occupied, start and far region
        channels = [c for f in (LAST_BLOCK, GROUND, OCCUPIED, start_region, far_region) for c in feature_channels(f)]
        self.register_buffer("feature_index", th.as_tensor(channels), persistent=False)
        self._coordinates: dict[tuple, th.Tensor] = {}
        # the window's row and column offsets from its centre; the masks' far-region and ground channels
        self.register_buffer("row_offsets", th.arange(self.crop[0]) - self.crop[0] // 2, persistent=False)
        self.register_buffer("col_offsets", th.arange(self.crop[1]) - self.crop[1] // 2, persistent=False)
        self.register_buffer("target_index", th.as_tensor([4, 1]), persistent=False)
        window = spaces.Box(0.0, 1.0, (grid.shape[0] + 1, *self.crop), dtype=np.float32)
        # The window's CNN is the paper's encoder over the window (its checks name the bad conv settings)
        self.window_cnn = TriangleGridCNN(
            window,
            features_dim=features_dim,
            n_channels=n_channels,
            n_conv_layers=n_conv_layers,
            kernel_size=kernel_size,
            stride=stride,
            padding=padding,
            first_stride=first_stride,
        )
        self.window_cnn.linear = nn.Flatten()  # the output layer below sees the window and the global features
        self.output = nn.Sequential(nn.Linear(self.window_cnn.n_flatten + self.n_global, features_dim), nn.ReLU())

    #: Global features: far (dx, dy, distance), ground (dx, dy, distance), support is a block, blocks placed.
    n_global = 8
    #: The weights do not depend on the grid's size (see :func:`~sb3_span.common.evaluation.load_for_env`).
    size_agnostic = True

    def feature_masks(self, grid: th.Tensor) -> th.Tensor:
        """:return: per observation the cells (either orientation) of the support, ground, occupied, start-region
        and far-region features, (B, 5, Y, X) bool."""
        batch, _, n_y, n_x = grid.shape
        return grid.index_select(1, self.feature_index).view(batch, 5, 2, n_y, n_x).amax(dim=2) > 0

    def anchor(self, grid: th.Tensor, masks: th.Tensor | None = None) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        """:return: per observation the support's lowest row and leftmost column, and whether it is a block."""
        masks = self.feature_masks(grid) if masks is None else masks
        support = masks[:, 0]
        is_block = support.flatten(1).any(dim=1)
        cells = th.where(is_block[:, None, None], support, masks[:, 1] & masks[:, 3])  # else the start base
        # argmax gives the first True (0 when there is none, e.g. SB3's all-zero probe observations)
        row = cells.any(dim=2).to(th.uint8).argmax(dim=1)
        col = cells.any(dim=1).to(th.uint8).argmax(dim=1)
        return row, col, is_block

    def window(self, grid: th.Tensor, row: th.Tensor, col: th.Tensor) -> th.Tensor:
        """:return: the ``crop`` window of the grid (plus an on-grid channel) centred on (row, col), (B, C + 1, h, w)."""
        h, w = self.crop
        batch, n_c, n_y, n_x = grid.shape
        rows = row[:, None] + self.row_offsets  # (B, h)
        cols = col[:, None] + self.col_offsets  # (B, w)
        # one gather of the window's cells from the flat grid (clamped indices, zeroed beyond the edge): no padded
        # copy of the grid, and few tensor ops (acting passes one observation at a time)
        rows_in, cols_in = rows.clamp(0, n_y - 1), cols.clamp(0, n_x - 1)
        mask = ((rows == rows_in)[:, None, :, None] & (cols == cols_in)[:, None, None, :]).to(grid.dtype)  # (B, 1, h, w)
        flat = (rows_in[:, :, None] * n_x + cols_in[:, None, :]).view(batch, 1, h * w).expand(batch, n_c, h * w)
        cells = grid.flatten(2).gather(2, flat).view(batch, n_c, h, w)
        return th.cat([cells * mask, mask], dim=1)

    def _centres(self, n_y: int, n_x: int, device: th.device) -> th.Tensor:
        # real-plane centres (x, y) of the cells, (Y * X, 2) in row-major order, per grid size
        key = (n_y, n_x, str(device))
        if key not in self._coordinates:
            y = th.arange(n_y, device=device, dtype=th.float32)[:, None].expand(n_y, n_x)
            x = th.arange(n_x, device=device, dtype=th.float32)[None, :].expand(n_y, n_x)
            self._coordinates[key] = th.stack([(x + y / 2 + 0.5).reshape(-1), (y * _ROW_HEIGHT).reshape(-1)], dim=1)
        return self._coordinates[key]

    def global_features(
        self, grid: th.Tensor, row: th.Tensor, col: th.Tensor, is_block: th.Tensor, masks: th.Tensor | None = None
    ) -> th.Tensor:
        """:return: the ``n_global`` features relative to the support, divided by ``scale``, (B, n_global): the
        real-plane (dx, dy, distance) to the nearest far-region cell and to the nearest ground cell (zeros if
        there is none), whether the support is a block (times ``scale``) and the blocks placed."""
        masks = self.feature_masks(grid) if masks is None else masks
        centres = self._centres(grid.shape[2], grid.shape[3], grid.device)
        rows = row.float()
        anchor = th.stack([col.float() + rows / 2 + 0.5, rows * _ROW_HEIGHT], dim=1)  # (B, 2)
        offsets = centres[None] - anchor[:, None]  # (B, Y * X, 2): every cell's (dx, dy) from the support
        targets = masks.index_select(1, self.target_index).flatten(2)  # far region, ground: (B, 2, Y * X)
        d2 = offsets.square().sum(dim=2)[:, None, :]
        nearest = d2.masked_fill(~targets, float("inf")).argmin(dim=2)  # (B, 2)
        # (dx, dy) to the nearest cell of each, zeros if there is none
        vectors = offsets.gather(1, nearest[:, :, None].expand(-1, -1, 2)) * targets.any(dim=2)[:, :, None]
        distances = th.hypot(vectors[:, :, 0], vectors[:, :, 1])[:, :, None]
        blocks = (masks[:, 2] & ~masks[:, 1]).flatten(1).sum(dim=1, keepdim=True).float() / 6  # about a block's cells
        columns = th.cat([vectors, distances], dim=2).flatten(1)  # far (dx, dy, d), ground (dx, dy, d)
        return th.cat([columns, is_block.float()[:, None] * self.scale, blocks], dim=1) / self.scale

    #: The support-relative views of the last batches, shared by every instance: (grid, the extractor's
    #: settings, window, global features). A SACD update runs its three extractors (actor, critic, target critic)
    #: four times on two batches, each time on a new float copy of the same observations; the views do not
    #: depend on the weights, so each batch's are computed once. A batch is recognised by its content (an exact
    #: comparison, much cheaper than the views).
    _recent_views: ClassVar[list[tuple[th.Tensor, tuple, th.Tensor, th.Tensor]]] = []
    _RECENT = 4

    def support_views(self, grid: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """:return: the window around the support and the global features of ``grid`` (see :meth:`window`,
        :meth:`global_features`), memoised for the last few batches."""
        settings = (*self._view_settings, grid.device)
        batch = grid.shape[0] > 1 and not grid.requires_grad  # acting sees each observation once: not cached
        if batch:
            for cached, cached_settings, window, features in self._recent_views:
                if cached_settings == settings and cached.shape == grid.shape and th.equal(cached, grid):
                    return window, features
        masks = self.feature_masks(grid)
        row, col, is_block = self.anchor(grid, masks)
        window, features = self.window(grid, row, col), self.global_features(grid, row, col, is_block, masks)
        if batch:
            recent = SupportCropCNN._recent_views
            recent.append((grid, settings, window, features))
            del recent[: -self._RECENT]
        return window, features

    def forward(self, observations: th.Tensor | dict[str, th.Tensor]) -> th.Tensor:
        window, features = self.support_views(_grid(observations).float())
        return self.output(th.cat([self.window_cnn(window), features], dim=1))


def node_index(x: int, y: int, o: int, n_x: int, n_y: int) -> int:
    """:return: index of cell (x, y, o) in the graph: all up triangles row by row, then all down triangles."""
    return o * n_x * n_y + y * n_x + x


def triangle_lattice_edges(n_x: int, n_y: int) -> np.ndarray:
    """
    Undirected edges of the lattice-cell graph, each once, as node-index pairs (up cell, down cell).

    Up (x, y) touches down (x, y) (shared horizontal edge), down (x, y + 1) (its right side) and
    down (x - 1, y + 1) (its left side); neighbours off the grid are skipped.

    :param n_x: grid columns X
    :param n_y: grid rows Y
    :return: int64 array of shape ``(n_edges, 2)``
    """
    edges = []
    for y in range(n_y):
        for x in range(n_x):
            up = node_index(x, y, 0, n_x, n_y)
            for dx, dy in ((0, 0), (0, 1), (-1, 1)):
                if 0 <= x + dx < n_x and y + dy < n_y:
                    edges.append((up, node_index(x + dx, y + dy, 1, n_x, n_y)))
    return np.asarray(edges, dtype=np.int64).reshape(-1, 2)


class ResGatedGraphLayer(nn.Module):
    """
    Residual gated graph convolution (Bresson & Laurent 2017, https://arxiv.org/abs/1711.07553):
    h_i <- h_i + ReLU(U h_i + sum_j eta_ij * V h_j), eta_ij = sigmoid(A h_i + B h_j), over the neighbours j.

    :param hidden_dim: node feature size (in and out, for the residual)
    """

    def __init__(self, hidden_dim: int):
        super().__init__()
        self.self_lin = nn.Linear(hidden_dim, hidden_dim)  # U
        self.msg_lin = nn.Linear(hidden_dim, hidden_dim)  # V
        self.gate_dst = nn.Linear(hidden_dim, hidden_dim)  # A
        self.gate_src = nn.Linear(hidden_dim, hidden_dim, bias=False)  # B (A's bias suffices)

    def forward(self, h: th.Tensor, src: th.Tensor, dst: th.Tensor) -> th.Tensor:
        # index_select is much faster than advanced indexing h[:, idx] on CPU
        gate = th.sigmoid(self.gate_dst(h).index_select(1, dst) + self.gate_src(h).index_select(1, src))
        messages = gate * self.msg_lin(h).index_select(1, src)
        aggregated = th.zeros_like(h).index_add_(1, dst, messages)
        return h + th.relu(self.self_lin(h) + aggregated)


class TriangleGraphExtractor(BaseFeaturesExtractor):
    """
    Graph features over the lattice cells: every cell (x, y, o) is a node, edges follow lattice adjacency
    (:func:`triangle_lattice_edges`, both directions for message passing), and a stack of residual gated graph
    convolutions (Bresson & Laurent 2017, the ``ResGatedGraphConv`` of the paper's GNN) is followed by a readout.

    Node features: the C/2 channel values of the cell's orientation, a one-hot of o and optionally the
    normalised (x, y). Plain torch rather than torch-geometric: torch-geometric is not installed and would add
    a compiled dependency, and the lattice graph is fixed, so its edge list is built once and message passing
    is two gathers and an ``index_add_`` over the batch.

    Readout ``"flatten"`` concatenates the node embeddings in lattice order (keeps positions; the action
    layout is positional) before one ReLU layer; ``"mean_max"`` pools them (size-independent, loses positions).

    :param observation_space: the Dict observation (``"observation"`` key) or the grid Box (C, Y, X), C even
    :param features_dim: size of the output layer
    :param hidden_dim: node embedding size
    :param n_layers: number of gated graph convolution layers
    :param coordinates: append normalised (x, y) to the node features
    :param readout: ``"flatten"`` or ``"mean_max"``
    """

    # buffers registered in __init__
    src: th.Tensor
    dst: th.Tensor
    static_features: th.Tensor

    def __init__(
        self,
        observation_space: gym.Space,
        features_dim: int = 128,
        hidden_dim: int = 32,
        n_layers: int = 3,
        coordinates: bool = True,
        readout: str = "flatten",
    ):
        grid = grid_space(observation_space)
        n_channels, n_y, n_x = grid.shape
        if n_channels % 2 != 0:
            raise ValueError(f"the grid needs up/down channel pairs (an even C), got C = {n_channels}")
        if readout not in ("flatten", "mean_max"):
            raise ValueError(f"readout must be 'flatten' or 'mean_max', got {readout!r}")
        if n_layers < 1:
            raise ValueError(f"n_layers must be >= 1, got {n_layers}")
        super().__init__(observation_space, features_dim)
        self.n_x, self.n_y, self.readout = n_x, n_y, readout
        self.n_nodes = 2 * n_x * n_y
        edges = th.as_tensor(triangle_lattice_edges(n_x, n_y))
        # Messages flow both ways along every undirected edge
        self.register_buffer("src", th.cat([edges[:, 0], edges[:, 1]]), persistent=False)
        self.register_buffer("dst", th.cat([edges[:, 1], edges[:, 0]]), persistent=False)
        self.register_buffer("static_features", self._static_features(coordinates), persistent=False)
        in_dim = n_channels // 2 + self.static_features.shape[1]
        self.input = nn.Linear(in_dim, hidden_dim)
        self.layers = nn.ModuleList(ResGatedGraphLayer(hidden_dim) for _ in range(n_layers))
        readout_dim = self.n_nodes * hidden_dim if readout == "flatten" else 2 * hidden_dim
        self.output = nn.Sequential(nn.Linear(readout_dim, features_dim), nn.ReLU())

    def _static_features(self, coordinates: bool) -> th.Tensor:
        # One-hot orientation (and normalised x, y), in node order: up cells row by row, then down cells
        o, y, x = th.meshgrid(th.arange(2), th.arange(self.n_y), th.arange(self.n_x), indexing="ij")
        columns = [(o == 0).float(), (o == 1).float()]
        if coordinates:
            columns += [x.float() / max(self.n_x - 1, 1), y.float() / max(self.n_y - 1, 1)]
        return th.stack([c.reshape(-1) for c in columns], dim=1)

    def node_features(self, observations: th.Tensor | dict[str, th.Tensor]) -> th.Tensor:
        """:return: node features of shape ``(batch, 2 * X * Y, C / 2 + static)``."""
        grid = _grid(observations).float()
        batch, n_channels = grid.shape[:2]
        # (B, C, Y, X) -> (B, 2, C/2, Y*X): orientation o holds channels o, o + 2, ...
        per_orientation = grid.reshape(batch, n_channels // 2, 2, self.n_y * self.n_x).transpose(1, 2)
        values = per_orientation.permute(0, 1, 3, 2).reshape(batch, self.n_nodes, n_channels // 2)
        return th.cat([values, self.static_features.expand(batch, -1, -1)], dim=2)

    def node_embeddings(self, observations: th.Tensor | dict[str, th.Tensor]) -> th.Tensor:
        """:return: node embeddings after the graph layers, shape ``(batch, 2 * X * Y, hidden_dim)``."""
        h = th.relu(self.input(self.node_features(observations)))
        for layer in self.layers:
            h = layer(h, self.src, self.dst)
        return h

    def forward(self, observations: th.Tensor | dict[str, th.Tensor]) -> th.Tensor:
        h = self.node_embeddings(observations)
        pooled = h.flatten(1) if self.readout == "flatten" else th.cat([h.mean(dim=1), h.amax(dim=1)], dim=1)
        return self.output(pooled)


#: The extractors by class name: the names that hyperparameter strings (zoo YAML, ``--marl``) may use.
EXTRACTORS: dict[str, type[BaseFeaturesExtractor]] = {
    cls.__name__: cls for cls in (TriangleGridCNN, TriangleGraphExtractor, SupportCropCNN)
}

__all__ = [
    "EXTRACTORS",
    "OBS_KEY",
    "SupportCropCNN",
    "TriangleGraphExtractor",
    "TriangleGridCNN",
    "feature_channels",
    "node_index",
    "triangle_lattice_edges",
]
