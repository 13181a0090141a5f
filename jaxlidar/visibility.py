"""Exact, jittable visibility of a LiDAR pose on an obstacle grid (the paper's Eq. 1).

Semantics (see README, "Exact semantics"): pose (r, c, d) with heading theta_d = d * 360 / n_dirs
degrees; the bearing of target (r', c') is atan2(r' - r, c' - c). A **free** target is visible iff it
is the sensor's own cell (unless min_range > 0), or (a) |wrap(bearing - theta_d)| <= fov / 2 (+1e-9
rad), (b) the squared distance is <= max_range**2 (cells; None = unlimited) and >= min_range**2, and (c) the closed segment between the two
cell centres meets the interior of no obstacle cell (grazing an edge or a corner does not block).
Obstacle cells are never visible; a pose on an obstacle sees nothing.

Entry points:

* :func:`visible_mask` - one pose, on the fly (vmap over poses and grids).
* :func:`visibility_rows` - the table rows of chosen positions (every heading), in bounded memory.
* :func:`visibility_table` - every pose of one map, bit-packed. Layout: ``table[pose_index(r, c, d)]``
  with ``pose_index = (r * W + c) * n_dirs + d``, row of ``ceil(H * W / 32)`` uint32 words where cell
  ``k = r' * W + c'`` is bit ``k % 32`` of word ``k // 32``. About 39 MB for 60 x 60 x 24.

Both rest on host-precomputed geometry from :mod:`jaxlidar._geometry` (per-offset blocking lists and
per-offset heading masks), so the only map-dependent work is ANDing free-cell masks.
"""

from __future__ import annotations

import contextlib
import contextvars
import dataclasses
import functools
import os

import jax
import jax.numpy as jnp
import numpy as np

from jaxlidar import _geometry
from jaxlidar.bits import n_words, np_unpack_bits, pack_bits, unpack_bits
from jaxlidar.validation import check_grid, check_int, check_real


@dataclasses.dataclass(frozen=True)
class SensorConfig:
    """Static sensor model (hashable: it is baked into tables and compiled code).

    n_dirs: number of discrete headings (paper: 24, i.e. 15 degrees apart), >= 1.
    fov_deg: field of view in degrees, in (0, 360] (paper: 70.4).
    max_range: range limit in cells, > 0, or None for unlimited (paper room: 3 m = 60 cells, so the
        limit never binds; the default is unlimited).
    min_range: blind zone in cells, >= 0 (and < max_range): a cell whose centre is closer than
        this to the sensor's is not seen, the sensor's own cell included (distance 0) whenever
        min_range > 0. The default 0 is the paper's sensor, which sees its own cell.
    beam_step_deg: None (default) for the exact per-cell line of sight of Eq. 1; a number for the
        beam model: beams every beam_step_deg degrees (it must divide 360 / n_dirs, so that every
        heading's fan is centred on a beam), each seeing the cells it enters until its first
        obstacle (see :func:`jaxlidar._geometry.beam_cells`), within the same range limits.
    """

    n_dirs: int = 24
    fov_deg: float = 70.4
    max_range: float | None = None
    min_range: float = 0.0
    beam_step_deg: float | None = None

    def __post_init__(self):
        check_int(self.n_dirs, "n_dirs", 1)
        object.__setattr__(self, "fov_deg", check_real(self.fov_deg, "fov_deg", 0.0, 360.0, low_open=True))
        if self.max_range is not None:
            object.__setattr__(
                self, "max_range", check_real(self.max_range, "max_range", 0.0, float("inf"), low_open=True, high_open=True)
            )
        object.__setattr__(self, "min_range", check_real(self.min_range, "min_range", 0.0, float("inf"), high_open=True))
        if self.max_range is not None and self.min_range >= self.max_range:
            raise ValueError(f"min_range must be < max_range, got min_range {self.min_range} >= max_range {self.max_range}")
        if self.beam_step_deg is not None:
            step = check_real(self.beam_step_deg, "beam_step_deg", 0.0, 360.0 / self.n_dirs, low_open=True)
            per_heading = 360.0 / self.n_dirs / step
            # the count first: a step of 1e-300 degrees makes per_heading infinite, which round() refuses
            if per_heading * self.n_dirs > 36_000.5 or abs(per_heading - round(per_heading)) > 1e-9 * per_heading:
                raise ValueError(f"beam_step_deg must divide the heading step 360 / n_dirs = {360.0 / self.n_dirs:g} degrees "
                                 f"into at most {36_000 // self.n_dirs} beams (e.g. 1, 0.5 or 0.25), got {self.beam_step_deg}")
            object.__setattr__(self, "beam_step_deg", step)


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
        raise ValueError(f"table must have shape (H * W * n_dirs, {n_words(h * w)}) = (a multiple of {h * w}, "
                         f"{n_words(h * w)}) for a {h}x{w} grid, got {np.shape(table)}")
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


def _heading_masks(shape, cfg: SensorConfig) -> np.ndarray:
    return _geometry.heading_masks(shape[0], shape[1], cfg.n_dirs, cfg.fov_deg, cfg.max_range, cfg.min_range)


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
    for j, (what, hi) in enumerate((("row", None if height is None else height - 1),
                                    ("column", None if width is None else width - 1), ("heading", n_dirs - 1))):
        v = p[..., j]
        if v.min() < 0 or (hi is not None and v.max() > hi):
            raise ValueError(f"{name} {what}s must be in [0, {'H - 1' if hi is None else hi}], "
                             f"got {v.tolist() if v.size <= 8 else f'values from {v.min()} to {v.max()}'}")


def check_sensor(cfg) -> None:
    if not isinstance(cfg, SensorConfig):
        raise ValueError(f"sensor config must be a SensorConfig, got {type(cfg).__name__}")


def visible_mask(grid: jax.Array, pose: jax.Array, cfg: SensorConfig = SensorConfig()) -> jax.Array:
    """bool[H, W]: cells visible from one pose, computed on the fly.

    grid: bool[H, W], True = obstacle. pose: int[3] = (r, c, d). Pure and jittable (validation runs
    only on concrete inputs); vmap over poses and/or grids of one shape.
    """
    check_sensor(cfg)
    if not isinstance(grid, jax.core.Tracer):
        check_grid(grid)
    check_pose(pose, cfg.n_dirs, *jnp.shape(grid))
    return ray_cast_mask(jnp.asarray(grid, bool), jnp.asarray(pose, jnp.int32), cfg)


def _gather_los(free: jax.Array, pose: jax.Array, lists: jax.Array) -> jax.Array:
    h, w = free.shape
    n_dc = 2 * w - 1
    r, c = pose[0], pose[1]
    rr = jnp.arange(h)[:, None]
    cc = jnp.arange(w)[None, :]
    off = (rr - r + h - 1) * n_dc + (cc - c + w - 1)  # (H, W)
    shift = lists[off]  # (H, W, L)
    br = shift // n_dc - (h - 1)
    bc = shift % n_dc - (w - 1)
    sentinel = shift == (2 * h - 1) * n_dc
    cell_free = free[jnp.clip(r + br, 0, h - 1), jnp.clip(c + bc, 0, w - 1)]
    return jnp.all(cell_free | sentinel, axis=-1)


@functools.lru_cache(maxsize=16)
def _dense_lists(shape) -> np.ndarray:
    """int32[n_offsets, L]: every offset's blocking shift list, padded with the sentinel."""
    n_off, buckets = _geometry.offset_geometry(*shape)
    width = max(ids.shape[1] for _, ids in buckets)
    sentinel = (2 * shape[0] - 1) * (2 * shape[1] - 1)
    out = np.full((n_off, width), sentinel, np.int32)
    for off_ids, ids in buckets:
        out[off_ids, : ids.shape[1]] = ids
    return out


@functools.partial(jax.jit, static_argnums=2)
def ray_cast_mask(grid: jax.Array, pose: jax.Array, cfg: SensorConfig) -> jax.Array:
    """:func:`visible_mask` without the host-side checks, for callers already inside jit/vmap."""
    shape = grid.shape
    h, w = shape
    if cfg.beam_step_deg is not None:
        return unpack_bits(_beam_rows(grid, pose[None, :2], cfg)[0, pose[2]], h * w).reshape(h, w)
    free = ~grid
    los = _gather_los(free, pose, jnp.asarray(_dense_lists(shape)))
    hm = jnp.asarray(_heading_masks(shape, cfg))  # (n_dw, 2H-1, 2W-1)
    r, c, d = pose[0], pose[1], pose[2]
    heads = jax.lax.dynamic_slice(hm, (d // 32, h - 1 - r, w - 1 - c), (1, h, w))[0]
    admits = ((heads >> (d % 32).astype(jnp.uint32)) & 1).astype(bool)
    return los & admits & free & free[r, c]


def _shifted_free_rows(free: jax.Array) -> jax.Array:
    """uint32[(2H-1)(2W-1) + 1, H, ceil(W/32)]: S[s][r] = packed free[r + br, c + bc] over c.

    Shift s = (br + H - 1) * (2W - 1) + (bc + W - 1); cells outside the grid count as free. The last
    entry is the always-free sentinel used to pad blocking lists.
    """
    h, w = free.shape
    pad = jnp.pad(free, ((h - 1, h - 1), (w - 1, w - 1)), constant_values=True)  # (3H-2, 3W-2)
    cols = jnp.arange(2 * w - 1)[:, None] + jnp.arange(w)[None, :]  # (2W-1, W)
    rowpacked = pack_bits(pad[:, cols])  # (3H-2, 2W-1, WW): column shift ci, padded row R
    rows = jnp.arange(2 * h - 1)[:, None] + jnp.arange(h)[None, :]  # (2H-1, H)
    shifted = rowpacked[rows]  # (2H-1, H, 2W-1, WW)
    shifted = jnp.transpose(shifted, (0, 2, 1, 3)).reshape((2 * h - 1) * (2 * w - 1), h, -1)
    ones = jnp.full((1,) + shifted.shape[1:], 0xFFFFFFFF, jnp.uint32)
    return jnp.concatenate([shifted, ones], axis=0)


def _los_by_offset(free: jax.Array) -> jax.Array:
    """uint32[(2H-1)(2W-1), H, ceil(W/32)]: row ``off`` is the line of sight (r, c) -> (r + dr, c + dc)
    of every source (r, c), bit-packed over c, for offset ``off = (dr + H - 1) (2W - 1) + dc + W - 1``.

    Only entries whose target lies in the grid are meaningful. For each offset the segment's
    intermediate cells are a fixed list, so the test for all source positions at once is an AND of
    shifted, bit-packed free masks, taken one list entry at a time (memory: one bucket of offsets'
    rows, not the bucket times its list length).
    """
    n_off, buckets = _geometry.offset_geometry(*free.shape)
    shifted = _shifted_free_rows(free)
    out = jnp.zeros((n_off,) + shifted.shape[1:], jnp.uint32)
    for off_ids, ids in buckets:
        ids = jnp.asarray(ids)
        anded = jax.lax.fori_loop(0, ids.shape[1], lambda j, acc, ids=ids: acc & shifted[ids[:, j]],
                                  jnp.full((ids.shape[0],) + shifted.shape[1:], 0xFFFFFFFF, jnp.uint32))
        out = out.at[jnp.asarray(off_ids)].set(anded)
    return out


def visibility_table(grid: jax.Array, cfg: SensorConfig = SensorConfig()) -> jax.Array:
    """uint32[H * W * n_dirs, ceil(H * W / 32)]: bit-packed visible sets of every pose of one map.

    Row ``pose_index((r, c, d))`` holds the visible set of that pose (see the module docstring for
    the layout). The one table builder: it checks a concrete grid, then runs one compiled program
    per grid shape and sensor (traced grids, e.g. under ``vmap``, skip the check).
    """
    check_sensor(cfg)
    if not isinstance(grid, jax.core.Tracer):
        check_table_memory(check_grid(grid).shape, cfg)
    return _table(jnp.asarray(grid, bool), cfg, table_rows_per_chunk(jnp.shape(grid), cfg))


def visibility_rows(grid, cfg: SensorConfig, positions, chunk: int = 64) -> np.ndarray:
    """uint32[n * n_dirs, ceil(H * W / 32)] (NumPy): the table rows of every heading of the cells
    ``positions`` int[n, 2] = (r, c), position-major (row ``i * n_dirs + d`` is pose (r_i, c_i, d)),
    bit for bit the rows :func:`visibility_table` holds for them, in memory that grows with the
    rows asked for, not with (H W)^2. Line of sight is cast once per position and shared by its
    headings. The exact line of sight is the angular sweep of :mod:`jaxlidar.line_of_sight`
    (O(cells within reach) a position: 0.2 ms a position in a 128 x 128 room, 0.6 ms at 256 x 256,
    against 19 ms for the table's offset-parallel casting one chunk of positions at a time; see
    ``python -m experiments.bench_visibility``). The beam model casts its beams in JAX, ``chunk``
    positions at a time, or, asked for an eighth of the cells or more, builds the whole table
    where that fits the memory budget (:func:`table_build_bytes`) and takes the rows from it."""
    check_sensor(cfg)
    grid = check_grid(grid)
    check_int(chunk, "chunk", 1)
    positions = np.asarray(positions)
    if positions.ndim != 2 or positions.shape[1] != 2:
        raise ValueError(f"positions must be int[n, 2] = (row, column), got shape {positions.shape}")
    if len(positions):
        check_pose(np.concatenate([positions, np.zeros((len(positions), 1), positions.dtype)], axis=1), cfg.n_dirs, *grid.shape,
                   name="positions")
    words = n_words(grid.size)
    if not len(positions):
        return np.zeros((0, words), np.uint32)
    if cfg.beam_step_deg is None:  # exact line of sight: the angular sweep, O(cells in reach) a position
        from jaxlidar import line_of_sight

        return line_of_sight.visibility_rows(grid, cfg, positions)
    if 8 * len(positions) >= grid.size and table_build_bytes(grid.shape, cfg) <= memory_budget_bytes():
        table = np.asarray(visibility_table(grid, cfg))
        cells = positions[:, 0].astype(np.int64) * grid.shape[1] + positions[:, 1].astype(np.int64)
        return table.reshape(grid.size, cfg.n_dirs, words)[cells].reshape(len(positions) * cfg.n_dirs, words)
    chunk = max(1, min(chunk, 2**26 // (cfg.n_dirs * grid.size)))  # a chunk's bits stay under 64 M
    pad = -len(positions) % chunk  # whole chunks: one compiled program per (shape, sensor, chunk)
    padded = np.concatenate([positions, np.repeat(positions[:1], pad, axis=0)]).astype(np.int32).reshape(-1, chunk, 2)
    g = jnp.asarray(grid)
    out = np.concatenate([np.asarray(_beam_position_rows(g, jnp.asarray(p), cfg)) for p in padded])
    return out[: len(positions)].reshape(len(positions) * cfg.n_dirs, words)


def _beam_rows(grid: jax.Array, positions: jax.Array, cfg: SensorConfig) -> jax.Array:
    """uint32[n, n_dirs, words]: the beam model's visible sets of every heading at ``positions``
    int32[n, 2]. Each beam walks its host-computed cell list (:func:`_geometry.beam_offsets`) and
    sees the cells before the first obstacle or the grid's edge, within the range limits; a
    heading's set is the OR of its fan of beams (a sparse table of ORs over the beam circle)."""
    h, w = grid.shape
    words = n_words(h * w)
    n_beams, n_w, per_heading = _geometry.beam_grid(cfg.n_dirs, cfg.fov_deg, cfg.beam_step_deg)
    offsets, valid = _geometry.beam_offsets(h, w, n_beams)
    d2 = offsets[..., 0].astype(np.int64) ** 2 + offsets[..., 1].astype(np.int64) ** 2
    in_range = valid & _geometry.range_admits(d2, cfg.max_range, cfg.min_range)
    off, val, in_range = jnp.asarray(offsets), jnp.asarray(valid), jnp.asarray(in_range)
    free = (~grid).reshape(-1)
    level = max(0, n_w.bit_length() - 1)  # 2**level <= n_w
    lo = (np.arange(cfg.n_dirs) * per_heading - n_w // 2) % n_beams  # each fan's first beam
    own_seen = cfg.min_range == 0.0
    beam_ids = jnp.arange(n_beams)[:, None]

    def one(rc):
        r, c = rc[0], rc[1]
        rr, cc = r + off[..., 0], c + off[..., 1]
        cell = jnp.clip(rr, 0, h - 1) * w + jnp.clip(cc, 0, w - 1)
        open_ = val & (rr >= 0) & (rr < h) & (cc >= 0) & (cc < w) & free[cell]
        unblocked = jnp.cumprod(open_.astype(jnp.int32), axis=1).astype(bool)  # every cell so far entered is free
        seen = unblocked & in_range & free[r * w + c]
        bit = jnp.where(seen, jnp.left_shift(jnp.uint32(1), (cell % 32).astype(jnp.uint32)), jnp.uint32(0))
        beams = jnp.zeros((n_beams, words), jnp.uint32).at[beam_ids, cell // 32].add(bit)  # a beam enters a cell once
        table = jnp.concatenate([beams, beams])  # the circle unrolled twice: every fan is contiguous
        for k in range(level):
            table = table[: table.shape[0] - 2**k] | table[2**k:]
        fans = table[lo] | table[lo + n_w - 2**level]
        own = jnp.zeros((words,), jnp.uint32).at[(r * w + c) // 32].set(
            jnp.left_shift(jnp.uint32(1), ((r * w + c) % 32).astype(jnp.uint32)))
        return fans | jnp.where(own_seen & free[r * w + c], own, jnp.uint32(0))[None]

    return jax.vmap(one)(positions)


_beam_position_rows = jax.jit(_beam_rows, static_argnums=2)


def _beam_table(grid: jax.Array, cfg: SensorConfig, chunk: int = 16) -> jax.Array:
    """The beam model's table (the layout of :func:`visibility_table`), ``chunk`` positions at a time."""
    h, w = grid.shape
    n = h * w
    pad = -n % chunk
    cells = jnp.arange(n + pad) % n
    positions = jnp.stack([cells // w, cells % w], axis=-1).reshape(-1, chunk, 2)
    rows = jax.lax.map(lambda p: _beam_rows(grid, p, cfg), positions)  # (n_chunks, chunk, n_dirs, words)
    return rows.reshape(-1, cfg.n_dirs, rows.shape[-1])[:n].reshape(n * cfg.n_dirs, -1)


def check_table_sees_free_cells_only(table, grid) -> None:
    """ValueError if any row of a concrete table sees an obstacle cell of ``grid`` or a padding bit
    past its last cell: no visibility table of this grid does (one of another map would)."""
    grid = np.asarray(grid)
    n_cells = grid.size
    seen = np.bitwise_or.reduce(np.asarray(table), axis=0)
    outside = np.ones(seen.shape[0] * 32, bool)
    outside[:n_cells] = grid.reshape(-1)
    bad = np_unpack_bits(seen[None], outside.size)[0] & outside
    if bad.any():
        raise ValueError(f"table rows see {int(bad[:n_cells].sum())} obstacle cell(s) and {int(bad[n_cells:].sum())} "
                         f"padding bit(s); a visibility table of this grid sees neither (was it built for another map?)")


def table_bytes(shape: tuple[int, int], n_dirs: int) -> int:
    """Bytes of the visibility table of a map of ``shape``: a bit row per pose."""
    return shape[0] * shape[1] * n_dirs * n_words(shape[0] * shape[1]) * 4


TABLE_CHUNK_BYTES = 2**29  # the builder's working set per chunk of source rows (one chunk at 60 x 60)


def _chunk_bytes_per_row(shape, cfg: SensorConfig) -> int:
    """Working bytes of one source row of the table build: per (source, target) pair the line-of-
    sight word, the heading-mask words and a bool per heading (an upper estimate: XLA fuses most)."""
    h, w = shape
    n_dw = -(-cfg.n_dirs // 32)
    return w * h * w * (cfg.n_dirs + 4 * n_dw + 8)


def table_rows_per_chunk(shape, cfg: SensorConfig) -> int:
    """Source rows per step of the table build: the largest divisor of H whose working set stays
    within :data:`TABLE_CHUNK_BYTES` (at least 1). Any value gives the same table (tested)."""
    per_row = _chunk_bytes_per_row(shape, cfg)
    return max(r for r in range(1, shape[0] + 1) if shape[0] % r == 0 and (r == 1 or r * per_row <= TABLE_CHUNK_BYTES))


def table_build_bytes(shape: tuple[int, int], cfg: SensorConfig) -> int:
    """An upper estimate of the memory :func:`visibility_table` needs for one map: twice the table,
    the packed line of sight by offset and its shifted free masks, and one chunk's working set.
    Measured (the peak RSS a fresh process gained over the build): 0.60 GB at 96 x 96 (table
    0.24 GB), 1.52 GB at 128 x 128 (0.81 GB), 3.42 GB at 160 x 160 (1.97 GB); the estimate is
    above each (1.10, 2.18 and 4.88 GB)."""
    h, w = shape
    los = (2 * h - 1) * (2 * w - 1) * h * n_words(w) * 4
    return 2 * table_bytes(shape, cfg.n_dirs) + 2 * los + table_rows_per_chunk(shape, cfg) * _chunk_bytes_per_row(shape, cfg)


_BUDGET = contextvars.ContextVar("jaxlidar_memory_budget", default=None)


@contextlib.contextmanager
def memory_budget(n_bytes: int):
    """Within the ``with`` block, :func:`memory_budget_bytes` is ``n_bytes`` (a whole number >= 1),
    whatever the environment says: a command's ``--memory-budget-mb``."""
    token = _BUDGET.set(check_int(n_bytes, "memory budget (bytes)", 1))
    try:
        yield
    finally:
        _BUDGET.reset(token)


def memory_budget_bytes() -> int:
    """The memory a table build may take: the :func:`memory_budget` in force, else
    ``JAXLIDAR_MEMORY_BUDGET_MB`` if set, else 9/10 of the default device's memory where it
    reports a limit (GPUs), else 3/4 of the host's physical memory (CPU devices live there)."""
    if _BUDGET.get() is not None:
        return _BUDGET.get()
    env = os.environ.get("JAXLIDAR_MEMORY_BUDGET_MB")
    if env is not None:
        try:
            return check_int(int(env), "JAXLIDAR_MEMORY_BUDGET_MB", 1) * 2**20
        except ValueError:
            raise ValueError(f"JAXLIDAR_MEMORY_BUDGET_MB must be a whole number of MiB >= 1, got {env!r}") from None
    stats = jax.local_devices()[0].memory_stats() or {}  # this process's: another's (multi-process) has no stats here
    if stats.get("bytes_limit"):
        return int(0.9 * stats["bytes_limit"])
    return int(0.75 * os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))


def check_table_memory(shape: tuple[int, int], cfg: SensorConfig) -> None:
    """ValueError before the build if the table of a map of ``shape`` would not fit the budget."""
    need, budget = table_build_bytes(shape, cfg), memory_budget_bytes()
    if need > budget:
        side = int((8 * budget / cfg.n_dirs) ** 0.25) + 1  # the table alone is (side^2)^2 n_dirs / 8 bytes
        while side > 1 and table_build_bytes((side, side), cfg) > budget:  # the largest square map that fits
            side -= 1
        raise ValueError(f"the visibility table of a {shape[0]} x {shape[1]} map needs about {need / 2**30:,.1f} GiB to build, "
                         f"over the memory budget of {budget / 2**30:,.1f} GiB (JAXLIDAR_MEMORY_BUDGET_MB); maps up to about "
                         f"{side} x {side} cells fit, or read each sensor's line of sight from runs of cells "
                         f"(EnvConfig(use_table=False, los_runs=True))")


@functools.partial(jax.jit, static_argnums=(1, 2))
def _table(grid: jax.Array, cfg: SensorConfig, rows_per_chunk: int) -> jax.Array:
    """The table, ``rows_per_chunk`` source rows (a divisor of H) at a time: memory grows with the
    chunk and the table, not with the (H W)^2 n_dirs bits of the whole build at once."""
    h, w = grid.shape
    if cfg.beam_step_deg is not None:
        return _beam_table(grid, cfg)
    free = ~grid
    los = _los_by_offset(free)  # ((2H-1)(2W-1), H, ceil(W/32)), packed over the source column
    hm = jnp.asarray(_heading_masks(grid.shape, cfg))  # (n_dw, 2H-1, 2W-1)
    d = np.arange(cfg.n_dirs)
    c = jnp.arange(w)[None, :, None, None]
    r2 = jnp.arange(h)[None, None, :, None]
    c2 = jnp.arange(w)[None, None, None, :]

    def rows_from(r0):  # (R W, n_dirs, words): the rows of sources r0 .. r0 + R - 1, every column
        r = r0 + jnp.arange(rows_per_chunk)[:, None, None, None]
        odr, odc = r2 - r + h - 1, c2 - c + w - 1  # (R, W, H, W)
        word = los[odr * (2 * w - 1) + odc, r, c // 32]
        seen = ((word >> (c % 32).astype(jnp.uint32)) & 1).astype(bool) & free[None, None] & free[r, c]
        heads = jnp.where(seen[None], hm[:, odr, odc], jnp.uint32(0)).reshape(hm.shape[0], rows_per_chunk * w, h * w)
        bits = (heads[d // 32] >> jnp.asarray(d % 32, jnp.uint32)[:, None, None]) & jnp.uint32(1)  # (n_dirs, R W, H W)
        return jnp.transpose(pack_bits(bits.astype(bool)), (1, 0, 2))

    rows = jax.lax.map(rows_from, jnp.arange(0, h, rows_per_chunk))  # (H / R, R W, n_dirs, words)
    return rows.reshape(h * w * cfg.n_dirs, n_words(h * w))
