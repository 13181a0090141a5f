"""``render(env, state, params) -> uint8[H_px, W_px, 3]``: the picture of Figures 1-2 as an RGB array.

The same drawing as :func:`draw_placement` (obstacles, covered and multiply covered
cells, sensors, FOV wedges, coverage and overlap in the title), on an off-screen Agg canvas, so it
works headless, in notebooks (``plt.imshow``) and behind the PettingZoo wrapper. Host-side, not jittable.
"""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Wedge

from jaxlidar.env.environment import LidarEnv
from jaxlidar.env.types import EnvParams, EnvState
from jaxlidar.validation import check_int
from jaxlidar.visibility import SensorConfig
from jaxlidar.visibility.bits import np_unpack_bits


def render(env: LidarEnv, state: EnvState, params: EnvParams, size_px: int = 400) -> np.ndarray:
    """uint8[size_px, size_px, 3] of one (unbatched) state on the map of ``params``."""
    check_int(size_px, "size_px", 64, 4096)
    cfg = env.config
    pose = np.asarray(state.pose)
    space = env.observation_space(params).spaces["pose"]
    if pose.shape != space.shape:
        raise ValueError(f"state.pose must have shape {space.shape} (one unbatched state), got {pose.shape}")
    if not space.contains(pose.astype(space.dtype)):
        raise ValueError(
            f"state.pose must lie on the grid, (r, c, d) in [0, {space.high.tolist()}], got {pose.tolist()}"
        )
    masks = np_unpack_bits(np.asarray(env.visible_masks(state.pose, params)), cfg.height * cfg.width)
    fig = Figure(figsize=(size_px / 100, size_px / 100), dpi=100)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0.02, 0.02, 0.96, 0.90))
    title = f"t={int(state.t)}  coverage {100 * float(state.coverage):.1f}%  overlap {100 * float(state.overlap):.1f}%"
    draw_placement(
        np.asarray(params.grid), pose, masks.reshape(-1, cfg.height, cfg.width), cfg.sensor, title=title, ax=ax
    )
    ax.title.set_fontsize(8)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def draw_placement(grid, poses, masks, sensor: SensorConfig = SensorConfig(), title=None, ax=None):
    """Draw obstacles, covered (light) and multiply covered (dark) free cells, sensors and FOV wedges.

    grid bool[H, W]; poses int[K, 3]; masks bool[K, H, W] (the visible sets, e.g. from
    :func:`jaxlidar.visibility.pose_masks`); sensor: the model whose headings and FOV are drawn
    (wedges reach ``sensor.max_range`` when it is set). Rows are drawn downwards, so headings turn
    clockwise on screen (the library's convention).
    """
    grid = np.asarray(grid, bool)
    masks = np.asarray(masks, bool)
    h, w = grid.shape
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 5))
    count = masks.sum(axis=0) * ~grid
    img = np.ones((h, w, 3))
    img[count == 1] = (0.70, 0.85, 1.00)
    img[count >= 2] = (0.30, 0.55, 0.95)
    img[grid] = (0.15, 0.15, 0.15)
    ax.imshow(img, origin="upper", extent=(-0.5, w - 0.5, h - 0.5, -0.5), interpolation="nearest")
    reach = math.hypot(h, w) if sensor.max_range is None else sensor.max_range
    fov_deg = sensor.fov_deg
    for i, (r, c, d) in enumerate(np.asarray(poses)):
        theta = d * 360.0 / sensor.n_dirs
        # matplotlib measures angles counter-clockwise with y up; our y (rows) points down.
        ax.add_patch(Wedge((c, r), reach, -theta - fov_deg / 2, -theta + fov_deg / 2, alpha=0.08, color="k"))
        ax.plot(c, r, marker="o", ms=7, mec="k", mfc="gold")
        ax.annotate(str(i + 1), (c, r), xytext=(4, 4), textcoords="offset points", fontsize=8)
    ax.set_xlim(-0.5, w - 0.5)
    ax.set_ylim(h - 0.5, -0.5)
    ax.set_xticks([])
    ax.set_yticks([])
    if title:
        ax.set_title(title)
    return ax
