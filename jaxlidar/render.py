"""``render(env, state, params) -> uint8[H_px, W_px, 3]``: the picture of Figures 1-2 as an RGB array.

The same drawing as :func:`jaxlidar.plotting.placement` (obstacles, covered and multiply covered
cells, sensors, FOV wedges, coverage and overlap in the title), on an off-screen Agg canvas, so it
works headless, in notebooks (``plt.imshow``) and behind the PettingZoo wrapper. Host-side, not jittable.
"""

from __future__ import annotations

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from jaxlidar import plotting
from jaxlidar.bits import np_unpack_bits
from jaxlidar.env import EnvParams, EnvState, LidarEnv
from jaxlidar.validation import check_int


def render(env: LidarEnv, state: EnvState, params: EnvParams, size_px: int = 400) -> np.ndarray:
    """uint8[size_px, size_px, 3] of one (unbatched) state on the map of ``params``."""
    check_int(size_px, "size_px", 64, 4096)
    cfg = env.config
    pose = np.asarray(state.pose)
    space = env.observation_space(params).spaces["pose"]
    if pose.shape != space.shape:
        raise ValueError(f"state.pose must have shape {space.shape} (one unbatched state), got {pose.shape}")
    if not space.contains(pose.astype(space.dtype)):
        raise ValueError(f"state.pose must lie on the grid, (r, c, d) in [0, {space.high.tolist()}], got {pose.tolist()}")
    masks = np_unpack_bits(np.asarray(env.visible_masks(state.pose, params)), cfg.height * cfg.width)
    fig = Figure(figsize=(size_px / 100, size_px / 100), dpi=100)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0.02, 0.02, 0.96, 0.90))
    title = f"t={int(state.t)}  coverage {100 * float(state.coverage):.1f}%  overlap {100 * float(state.overlap):.1f}%"
    plotting.placement(np.asarray(params.grid), pose, masks.reshape(-1, cfg.height, cfg.width), cfg.sensor, title=title, ax=ax)
    ax.title.set_fontsize(8)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()
