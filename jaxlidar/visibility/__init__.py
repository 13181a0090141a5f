"""Exact, jittable visibility of a LiDAR pose on an obstacle grid (the paper's Eq. 1).

Semantics (see README, "Exact semantics"): pose (r, c, d) with heading theta_d = d * 360 / n_dirs
degrees; the bearing of target (r', c') is atan2(r' - r, c' - c). A **free** target is visible iff it
is the sensor's own cell (unless min_range > 0), or (a) |wrap(bearing - theta_d)| <= fov / 2 (+1e-9
rad), (b) the squared distance is <= max_range**2 (cells; None = unlimited) and >= min_range**2,
and (c) the closed segment between the two cell centres meets the interior of no obstacle cell (grazing an edge or a
corner does not block).
Obstacle cells are never visible; a pose on an obstacle sees nothing.

Entry points (the modules below hold the rest):

* :func:`visible_mask` - one pose, on the fly (vmap over poses and grids).
* :func:`visibility_rows` - the table rows of chosen positions (every heading), in bounded memory.
* :func:`visibility_table` - every pose of one map, bit-packed. Layout: ``table[pose_index(r, c, d)]``
  with ``pose_index = (r * W + c) * n_dirs + d``, row of ``ceil(H * W / 32)`` uint32 words where cell
  ``k = r' * W + c'`` is bit ``k % 32`` of word ``k // 32``. About 39 MB for 60 x 60 x 24.

Both rest on host-precomputed geometry from :mod:`jaxlidar.visibility.geometry` (per-offset blocking lists and
per-offset heading masks), so the only map-dependent work is ANDing free-cell masks.

* :mod:`~jaxlidar.visibility.sensor`: the sensor model (:class:`SensorConfig`).
* :mod:`~jaxlidar.visibility.poses`: the pose codec (pose <-> table row) and pose checks.
* :mod:`~jaxlidar.visibility.rays`: ray casting in JAX, one pose at a time or every offset at once.
* :mod:`~jaxlidar.visibility.table`: the dense table and the rows of chosen positions.
* :mod:`~jaxlidar.visibility.line_of_sight`: the exact angular sweep of many sources (Numba).
* :mod:`~jaxlidar.visibility.los_sets`: line of sight as runs of cells per position, past the table.
* :mod:`~jaxlidar.visibility.los_runs`: the env's visible sets read from those runs each step.
* :mod:`~jaxlidar.visibility.geometry`: host-side, map-independent geometry (blocking cells, heading masks).
* :mod:`~jaxlidar.visibility.bits`: bit packing and popcounts.
* :mod:`~jaxlidar.visibility.memory`: byte estimates and the memory budget every builder checks.
"""

from jaxlidar.visibility.memory import (
    check_table_memory,
    memory_budget,
    memory_budget_bytes,
    table_build_bytes,
    table_bytes,
    table_rows_per_chunk,
)
from jaxlidar.visibility.poses import check_pose, pose_index, pose_masks, pose_of, table_n_dirs
from jaxlidar.visibility.rays import ray_cast_mask, visible_mask
from jaxlidar.visibility.sensor import SensorConfig, check_sensor
from jaxlidar.visibility.table import check_table_sees_free_cells_only, visibility_rows, visibility_table

__all__ = [
    "SensorConfig",
    "check_pose",
    "check_sensor",
    "check_table_memory",
    "check_table_sees_free_cells_only",
    "memory_budget",
    "memory_budget_bytes",
    "pose_index",
    "pose_masks",
    "pose_of",
    "ray_cast_mask",
    "table_build_bytes",
    "table_bytes",
    "table_n_dirs",
    "table_rows_per_chunk",
    "visibility_rows",
    "visibility_table",
    "visible_mask",
]
