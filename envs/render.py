"""Matplotlib pictures of an assembly: grid, grounds, blocks by arm, order, forces, collapse mechanism."""

from __future__ import annotations

import json
from pathlib import Path

import imageio.v3 as iio
import numpy as np

from sb3_span.envs import lattice as lt
from sb3_span.envs.assembly import Assembly

ARM_COLOURS = ("#f28e2b", "#edc948")  # arm 0 orange, arm 1 yellow (the paper's Figure 3 colours)
GROUND_COLOUR = "#7f7f7f"


def render_assembly(
    assembly, forces: bool = False, mechanism: bool = False, title: str | None = None, dpi: int = 80
) -> np.ndarray:
    """RGB array (H, W, 3) of an :class:`~sb3_span.envs.assembly.Assembly`.

    :param forces: draw the contact forces of a feasible solution as arrows (scaled to the largest)
    :param mechanism: if the structure is unstable, draw the collapse mechanism (moving blocks' velocity) in red
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure
    from matplotlib.patches import Polygon as MplPolygon

    s = assembly.structure
    width, height = s.n_cols + s.n_rows / 2 + 1, s.n_rows * lt.SQRT3 / 2 + 1
    fig = Figure(figsize=(min(12, width * 0.45), min(8, height * 0.45) + 0.4), dpi=dpi)
    ax = fig.add_axes((0.01, 0.01, 0.98, 0.9 if title else 0.98))
    _draw_grid(ax, s.n_cols, s.n_rows)
    held = {piece: arm for arm, piece in assembly.held.items()}
    for idx, piece in enumerate(s.pieces):
        if piece.is_ground:
            for cell in piece.cells:
                tri = lt.to_real(np.array(lt.cell_vertices(*map(int, cell)), dtype=float))
                ax.add_patch(MplPolygon(tri, closed=True, fc=GROUND_COLOUR, ec="k", lw=0.6))
            continue
        ax.add_patch(
            MplPolygon(
                piece.boundary_real(),
                closed=True,
                fc=ARM_COLOURS[piece.arm % 2],
                ec="k",
                lw=2.5 if idx in held else 0.8,
                hatch="//" if idx in held else None,
            )
        )
        c = piece.centroid()
        ax.text(c[0], c[1], str(piece.order), ha="center", va="center", fontsize=8)
    if forces:
        _draw_forces(ax, assembly)
    if mechanism:
        _draw_mechanism(ax, assembly)
    ax.set_xlim(-0.5, s.n_cols + s.n_rows / 2 + 0.5)
    ax.set_ylim(-lt.SQRT3 / 2 - 0.2, s.n_rows * lt.SQRT3 / 2 + 0.2)
    ax.set_aspect("equal")
    ax.axis("off")
    if title:
        fig.suptitle(title, fontsize=10)
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def _draw_grid(ax, n_cols: int, n_rows: int) -> None:
    from matplotlib.collections import LineCollection

    segs = []
    for y in range(n_rows + 1):
        segs.append(lt.to_real(np.array([[0, y], [n_cols, y]], dtype=float)))
    for x in range(n_cols + 1):
        segs.append(lt.to_real(np.array([[x, 0], [x, n_rows]], dtype=float)))
        segs.append(lt.to_real(np.array([[x, 0], [max(0, x - n_rows), min(n_rows, x)]], dtype=float)))
    ax.add_collection(LineCollection(segs, colors="#dddddd", linewidths=0.4, zorder=0))


def _draw_forces(ax, assembly) -> None:
    if assembly.check().stable is not True:
        return
    f = assembly.model.contact_forces()
    if not f:
        return
    scale = 0.8 / max(np.linalg.norm(v) for *_, v in f)
    for _, _, p, v in f:
        ax.arrow(p[0], p[1], v[0] * scale, v[1] * scale, width=0.02, head_width=0.08, color="#1f77b4", zorder=5)


def _draw_mechanism(ax, assembly) -> None:
    for idx, (vx, vy, _) in assembly.model.mechanism().items():
        c = assembly.structure.pieces[idx].centroid()
        ax.arrow(c[0], c[1], 0.8 * vx, 0.8 * vy, width=0.05, head_width=0.2, color="red", zorder=6)


def save_png(rgb: np.ndarray, path: str | Path) -> Path:
    """Write an RGB array as PNG."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    iio.imwrite(path, rgb)
    return path


def save_episode(stem: str | Path, structure: dict, frames: list[np.ndarray] | None, title: str) -> None:
    """An episode's files: its final structure as ``<stem>.json`` (the stability CLI's form) and, with
    ``frames``, a picture of it (``<stem>.png``) and a GIF of every step (``<stem>.gif``)."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    stem.with_suffix(".json").write_text(json.dumps(structure, indent=1))
    if frames:
        save_gif(frames, stem.with_suffix(".gif"))
        save_png(render_assembly(Assembly.from_export(structure), title=title), stem.with_suffix(".png"))


def save_gif(frames: list[np.ndarray], path: str | Path, fps: float = 2.0) -> Path:
    """Write frames (padded to a common size) as a looping GIF."""
    if not frames:
        raise ValueError("save_gif needs at least one frame")
    h = max(f.shape[0] for f in frames)
    w = max(f.shape[1] for f in frames)
    padded = [np.pad(f, ((0, h - f.shape[0]), (0, w - f.shape[1]), (0, 0)), constant_values=255) for f in frames]
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    iio.imwrite(path, np.stack(padded), duration=1000.0 / fps, loop=0)
    return path
