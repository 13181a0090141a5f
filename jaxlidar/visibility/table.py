"""The visibility table: every pose's visible set of one map, bit-packed (:func:`visibility_table`),
and the rows of chosen positions in bounded memory (:func:`visibility_rows`)."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from jaxlidar.validation import check_grid, check_int
from jaxlidar.visibility.bits import n_words, np_unpack_bits, pack_bits
from jaxlidar.visibility.memory import (
    check_table_memory,
    memory_budget_bytes,
    table_build_bytes,
    table_rows_per_chunk,
)
from jaxlidar.visibility.poses import check_pose
from jaxlidar.visibility.rays import (
    beam_position_rows,
    beam_rows,
    heading_masks,
    los_by_offset,
)
from jaxlidar.visibility.sensor import SensorConfig, check_sensor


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
    headings. The exact line of sight is the angular sweep of :mod:`jaxlidar.visibility.line_of_sight`
    (O(cells within reach) a position, where the table's offset-parallel casting costs O(H W) a
    position; ``python -m experiments.bench_visibility`` times both). The beam model casts its beams in JAX, ``chunk``
    positions at a time, or, asked for an eighth of the cells or more, builds the whole table
    where that fits the memory budget (:func:`table_build_bytes`) and takes the rows from it."""
    check_sensor(cfg)
    grid = check_grid(grid)
    check_int(chunk, "chunk", 1)
    positions = np.asarray(positions)
    if positions.ndim != 2 or positions.shape[1] != 2:
        raise ValueError(f"positions must be int[n, 2] = (row, column), got shape {positions.shape}")
    if len(positions):
        check_pose(
            np.concatenate([positions, np.zeros((len(positions), 1), positions.dtype)], axis=1),
            cfg.n_dirs,
            *grid.shape,
            name="positions",
        )
    words = n_words(grid.size)
    if not len(positions):
        return np.zeros((0, words), np.uint32)
    if cfg.beam_step_deg is None:  # exact line of sight: the angular sweep, O(cells in reach) a position
        from jaxlidar.visibility import line_of_sight

        return line_of_sight.swept_rows(grid, cfg, positions)
    if 8 * len(positions) >= grid.size and table_build_bytes(grid.shape, cfg) <= memory_budget_bytes():
        table = np.asarray(visibility_table(grid, cfg))
        cells = positions[:, 0].astype(np.int64) * grid.shape[1] + positions[:, 1].astype(np.int64)
        return table.reshape(grid.size, cfg.n_dirs, words)[cells].reshape(len(positions) * cfg.n_dirs, words)
    chunk = max(1, min(chunk, 2**26 // (cfg.n_dirs * grid.size)))  # a chunk's bits stay under 64 M
    pad = -len(positions) % chunk  # whole chunks: one compiled program per (shape, sensor, chunk)
    padded = np.concatenate([positions, np.repeat(positions[:1], pad, axis=0)]).astype(np.int32).reshape(-1, chunk, 2)
    g = jnp.asarray(grid)
    out = np.concatenate([np.asarray(beam_position_rows(g, jnp.asarray(p), cfg)) for p in padded])
    return out[: len(positions)].reshape(len(positions) * cfg.n_dirs, words)


def _beam_table(grid: jax.Array, cfg: SensorConfig, chunk: int = 16) -> jax.Array:
    """The beam model's table (the layout of :func:`visibility_table`), ``chunk`` positions at a time."""
    h, w = grid.shape
    n = h * w
    pad = -n % chunk
    cells = jnp.arange(n + pad) % n
    positions = jnp.stack([cells // w, cells % w], axis=-1).reshape(-1, chunk, 2)
    rows = jax.lax.map(lambda p: beam_rows(grid, p, cfg), positions)  # (n_chunks, chunk, n_dirs, words)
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
        raise ValueError(
            f"table rows see {int(bad[:n_cells].sum())} obstacle cell(s) and {int(bad[n_cells:].sum())} "
            f"padding bit(s); a visibility table of this grid sees neither (was it built for another map?)"
        )


@functools.partial(jax.jit, static_argnums=(1, 2))
def _table(grid: jax.Array, cfg: SensorConfig, rows_per_chunk: int) -> jax.Array:
    """The table, ``rows_per_chunk`` source rows (a divisor of H) at a time: memory grows with the
    chunk and the table, not with the (H W)^2 n_dirs bits of the whole build at once."""
    h, w = grid.shape
    if cfg.beam_step_deg is not None:
        return _beam_table(grid, cfg)
    free = ~grid
    los = los_by_offset(free)  # ((2H-1)(2W-1), H, ceil(W/32)), packed over the source column
    hm = jnp.asarray(heading_masks(grid.shape, cfg))  # (n_dw, 2H-1, 2W-1)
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
