"""The pose codec: a pose (row, column, heading) <-> its row of a visibility table, and the
checks of poses and tables against a grid."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from jaxlidar.validation import check_int
from jaxlidar.visibility.bits import n_words, np_unpack_bits


def pose_index(pose, width: int, n_dirs: int, *, height: int):
    """Table row(s) of pose(s) int[..., 3] = (r, c, d): ``(r * width + c) * n_dirs + d``. The one
    pose codec, with :func:`pose_of` its inverse. A NumPy array (host code) gives int64 NumPy;
    anything else (JAX arrays, traced or not, lists) gives int32 JAX. Concrete poses are checked
    against the grid's ``height`` and ``width`` and ``n_dirs`` (:func:`check_pose`): an out-of-range
    pose would encode another pose's row (or one past the table). Traced ones cannot be."""
    check_int(height, "height", 1)
    check_int(width, "width", 1)
    check_int(n_dirs, "n_dirs", 1)
    check_pose(pose, n_dirs, height, width)
    if isinstance(pose, np.ndarray):
        pose = pose.astype(np.int64)
    else:
        pose = jnp.asarray(pose, jnp.int32)
    return (pose[..., 0] * width + pose[..., 1]) * n_dirs + pose[..., 2]


def pose_of(index, width: int, n_dirs: int, *, height: int):
    """int32[..., 3] (r, c, d) of table row(s) ``index`` (inverse of :func:`pose_index`). NumPy
    in, NumPy out (host code); a JAX array, traced or not, gives a JAX array. Concrete indices
    must be integers in [0, height * width * n_dirs)."""
    check_int(height, "height", 1)
    check_int(width, "width", 1)
    check_int(n_dirs, "n_dirs", 1)
    xp = jnp if isinstance(index, jax.Array) else np
    if not isinstance(index, jax.core.Tracer):
        i = np.asarray(index)
        if i.dtype == np.bool_ or not np.issubdtype(i.dtype, np.integer):
            raise ValueError(f"index must be integers (table rows), got dtype {i.dtype}")
        n_rows = height * width * n_dirs
        if i.size and (i.min() < 0 or i.max() >= n_rows):
            raise ValueError(f"index must be in [0, {n_rows - 1}], got values from {i.min()} to {i.max()}")
    index = index.astype(jnp.int32) if xp is jnp else np.asarray(index, np.int64)
    cell, d = index // n_dirs, index % n_dirs
    return xp.stack([cell // width, cell % width, d], axis=-1).astype(xp.int32)


def table_n_dirs(table, shape: tuple[int, int]) -> int:
    """The number of headings of a table built for a grid of ``shape`` (rows = H * W * n_dirs),
    checking that its shape fits: ValueError otherwise."""
    h, w = shape
    rows, words = (tuple(np.shape(table)) + (0, 0))[:2] if np.ndim(table) == 2 else (-1, -1)
    if rows < h * w or rows % (h * w) or words != n_words(h * w):
        raise ValueError(
            f"table must have shape (H * W * n_dirs, {n_words(h * w)}) = (a multiple of {h * w}, "
            f"{n_words(h * w)}) for a {h}x{w} grid, got {np.shape(table)}"
        )
    return rows // (h * w)


def pose_masks(table, poses, shape: tuple[int, int]) -> np.ndarray:
    """bool[K, H, W] (host): the visible sets of poses int[K, 3] looked up in ``table``."""
    n_dirs = table_n_dirs(table, shape)
    poses = np.asarray(poses)
    h, w = shape
    if poses.ndim != 2:
        raise ValueError(f"poses must be int[K, 3], got shape {poses.shape}")
    rows = pose_index(poses, w, n_dirs, height=h)
    return np_unpack_bits(np.asarray(table[rows]), h * w).reshape(-1, h, w)  # only the K rows leave the device


def check_pose(pose, n_dirs: int, height: int | None = None, width: int | None = None, name: str = "pose") -> None:
    """pose int[..., 3] = (row, column, heading): the shape always; when concrete (not traced),
    integers with rows in [0, height), columns in [0, width), headings in [0, n_dirs) (rows and
    columns only >= 0 where the bound is None). ValueError naming ``name`` otherwise."""
    if np.shape(pose)[-1:] != (3,):
        raise ValueError(f"{name} must have shape (..., 3) = (row, column, heading), got {np.shape(pose)}")
    if isinstance(pose, jax.core.Tracer):
        return
    p = np.asarray(pose)
    if p.dtype == np.bool_ or not np.issubdtype(p.dtype, np.integer):
        raise ValueError(f"{name} must be integers (row, column, heading), got dtype {p.dtype}")
    if not p.size:
        return
    for j, (what, hi) in enumerate(
        (
            ("row", None if height is None else height - 1),
            ("column", None if width is None else width - 1),
            ("heading", n_dirs - 1),
        )
    ):
        v = p[..., j]
        if v.min() < 0 or (hi is not None and v.max() > hi):
            raise ValueError(
                f"{name} {what}s must be in [0, {'H - 1' if hi is None else hi}], "
                f"got {v.tolist() if v.size <= 8 else f'values from {v.min()} to {v.max()}'}"
            )
