"""Ray casting in JAX: the visible set of one pose on the fly (:func:`visible_mask`), the line of
sight of every cell offset at once (the dense table's builder), and the beam model's rays."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from jaxlidar.validation import check_grid
from jaxlidar.visibility import geometry
from jaxlidar.visibility.bits import n_words, pack_bits, unpack_bits
from jaxlidar.visibility.poses import check_pose
from jaxlidar.visibility.sensor import SensorConfig, check_sensor


def heading_masks(shape, cfg: SensorConfig) -> np.ndarray:
    return geometry.heading_masks(shape[0], shape[1], cfg.n_dirs, cfg.fov_deg, cfg.max_range, cfg.min_range)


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
    n_off, buckets = geometry.offset_geometry(*shape)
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
        return unpack_bits(beam_rows(grid, pose[None, :2], cfg)[0, pose[2]], h * w).reshape(h, w)
    free = ~grid
    los = _gather_los(free, pose, jnp.asarray(_dense_lists(shape)))
    hm = jnp.asarray(heading_masks(shape, cfg))  # (n_dw, 2H-1, 2W-1)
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


def los_by_offset(free: jax.Array) -> jax.Array:
    """uint32[(2H-1)(2W-1), H, ceil(W/32)]: row ``off`` is the line of sight (r, c) -> (r + dr, c + dc)
    of every source (r, c), bit-packed over c, for offset ``off = (dr + H - 1) (2W - 1) + dc + W - 1``.

    Only entries whose target lies in the grid are meaningful. For each offset the segment's
    intermediate cells are a fixed list, so the test for all source positions at once is an AND of
    shifted, bit-packed free masks, taken one list entry at a time (memory: one bucket of offsets'
    rows, not the bucket times its list length).
    """
    n_off, buckets = geometry.offset_geometry(*free.shape)
    shifted = _shifted_free_rows(free)
    out = jnp.zeros((n_off,) + shifted.shape[1:], jnp.uint32)
    for off_ids, ids in buckets:
        ids = jnp.asarray(ids)
        anded = jax.lax.fori_loop(
            0,
            ids.shape[1],
            lambda j, acc, ids=ids: acc & shifted[ids[:, j]],
            jnp.full((ids.shape[0],) + shifted.shape[1:], 0xFFFFFFFF, jnp.uint32),
        )
        out = out.at[jnp.asarray(off_ids)].set(anded)
    return out


def beam_rows(grid: jax.Array, positions: jax.Array, cfg: SensorConfig) -> jax.Array:
    """uint32[n, n_dirs, words]: the beam model's visible sets of every heading at ``positions``
    int32[n, 2]. Each beam walks its host-computed cell list (:func:`geometry.beam_offsets`) and
    sees the cells before the first obstacle or the grid's edge, within the range limits; a
    heading's set is the OR of its fan of beams (a sparse table of ORs over the beam circle)."""
    h, w = grid.shape
    words = n_words(h * w)
    n_beams, n_w, per_heading = geometry.beam_grid(cfg.n_dirs, cfg.fov_deg, cfg.beam_step_deg)
    offsets, valid = geometry.beam_offsets(h, w, n_beams)
    d2 = offsets[..., 0].astype(np.int64) ** 2 + offsets[..., 1].astype(np.int64) ** 2
    in_range = valid & geometry.range_admits(d2, cfg.max_range, cfg.min_range)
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
            table = table[: table.shape[0] - 2**k] | table[2**k :]
        fans = table[lo] | table[lo + n_w - 2**level]
        own = (
            jnp.zeros((words,), jnp.uint32)
            .at[(r * w + c) // 32]
            .set(jnp.left_shift(jnp.uint32(1), ((r * w + c) % 32).astype(jnp.uint32)))
        )
        return fans | jnp.where(own_seen & free[r * w + c], own, jnp.uint32(0))[None]

    return jax.vmap(one)(positions)


beam_position_rows = jax.jit(beam_rows, static_argnums=2)
