"""The env's visible sets past the dense table's reach: each mountable cell's line of sight kept
as runs of consecutive cells, built once per map, and a pose's set read from them each step.

The dense table holds a row per pose, (H W)^2 n_dirs / 8 bytes (0.8 GB at 128 x 128, 12.9 GB at
256 x 256). Rays cast on the fly (:func:`jaxlidar.visibility.ray_cast_mask`) need no table, but
each sensor's step gathers every cell's blocking list, H W x (the longest list) indices, and the
lists' own table is (2H - 1)(2W - 1) x max(H, W) int32s (2.1 GB at 512 x 512). Here the
line of sight of every mountable cell, cut to the target cells, is swept once by the exact angular
sweep (:func:`jaxlidar.visibility.los_sets.build`, the placement's streamed sets: a cell near a
wall sees about a room's worth of cells in a few dozen runs, whatever the floor's size) and kept as runs (8 bytes each);
a step builds a sensor's set a word of 32 cells at a time: its runs' ends as toggled bits, a
prefix XOR (within each word by five shifts, across words by the words' parities) for the cells
in sight, ANDed with its heading's admission, the W bits of each row cut from the table's own
per-offset heading masks kept as packed rows (a funnel shift a word). So its sets are the
table's rows bit for bit (tests/visibility/test_los_runs.py), 32 cells an operation
(``experiments.bench_env --visibility runs`` prints the throughput and XLA's scratch).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from jaxlidar.validation import check_grid, check_mask
from jaxlidar.visibility import los_sets
from jaxlidar.visibility.bits import n_words, np_pack_bits
from jaxlidar.visibility.memory import los_sets_bytes, memory_budget_bytes
from jaxlidar.visibility.sensor import SensorConfig

# copies of the runs beside the host's while the params are made: the device's, and the padded one
DEVICE_COPIES = 2


@struct.dataclass
class LosRuns:
    """first, length int32[n_runs + max_runs]: run t covers cells first[t] .. first[t] + length[t]
    - 1 (cell k = r W + c), the runs of cell k being t = start[k] .. start[k + 1] - 1 (none for a
    cell no sensor may stand on), then max_runs empty runs (first H W, length 0) so that a window
    of max_runs from any start stays in the array; start int32[H W + 1]; heading_rows
    uint32[n_dirs, 2H - 1, words(2W - 1) + 1]: bit x of row a for heading d says whether d admits
    the offset (a - (H - 1), x - (W - 1)) (field of view and range: the table's per-offset heading
    masks), a spare zero word at each row's end; max_runs: the most runs of one cell (static: the
    window a step reads)."""

    first: jax.Array
    length: jax.Array
    start: jax.Array
    heading_rows: jax.Array
    max_runs: int = struct.field(pytree_node=False, default=1)

    @property
    def nbytes(self) -> int:
        return sum(int(np.prod(x.shape)) * 4 for x in (self.first, self.length, self.start, self.heading_rows))


def build(grid, cfg: SensorConfig, mount=None, target=None) -> LosRuns:
    """The :class:`LosRuns` of every ``mount`` cell (bool[H, W], default every free cell) on
    ``grid`` for sensor ``cfg`` (exact line of sight, no beam model), cut to ``target`` (bool[H, W],
    default every free cell). ValueError before the sweep where the memory budget
    (:func:`~jaxlidar.visibility.memory_budget_bytes`) would not hold the sets (estimated from a
    sample of the cells), and during it as soon as they outgrow it."""
    grid = check_grid(grid)
    mount = ~grid if mount is None else check_mask(mount, "mount", grid.shape) & ~grid
    positions = np.argwhere(mount)  # row-major: the runs come out in cell order
    h, w = grid.shape
    budget = memory_budget_bytes()
    estimate = los_sets.estimate_spans(grid, cfg, positions, target=target)
    base = los_sets_bytes(grid.shape, len(positions), 0, 1, cfg.n_dirs)
    per_run = 8 * (1 + DEVICE_COPIES)  # the host's runs (first, length) and their device copies
    need = base + per_run * estimate
    _check_int32(estimate, len(positions), "about ")
    if need > budget:
        raise ValueError(
            f"the runs-backed env's line-of-sight sets of {len(positions):,} mountable cells need about "
            f"{need / 2**30:,.2f} GiB, over the memory budget of {budget / 2**30:,.2f} GiB "
            f"(JAXLIDAR_MEMORY_BUDGET_MB); use a larger budget, a coarser cell or fewer mountable cells"
        )
    sets = los_sets.build(
        grid, cfg, positions, target=target, capacity=estimate, max_spans=max(1, (budget - base) // per_run)
    )
    per_position = np.diff(sets.start)
    per_cell = np.zeros(h * w, np.int64)
    per_cell[positions[:, 0] * w + positions[:, 1]] = per_position
    start = np.concatenate([[0], np.cumsum(per_cell)])
    max_runs = max(1, int(per_position.max(initial=0)))
    _check_int32(int(start[-1]) + max_runs, len(positions))
    first = np.concatenate([sets.span_first, np.full(max_runs, h * w, np.int32)])
    length = np.concatenate([sets.span_len, np.zeros(max_runs, np.int32)])
    return LosRuns(
        first=jnp.asarray(first, jnp.int32),
        length=jnp.asarray(length, jnp.int32),
        start=jnp.asarray(start, jnp.int32),
        heading_rows=jnp.asarray(_heading_rows(sets.masks[0], cfg.n_dirs)),
        max_runs=max_runs,
    )


def _heading_rows(masks: np.ndarray, n_dirs: int) -> np.ndarray:
    """:attr:`LosRuns.heading_rows` of per-offset heading masks uint32[n_dir_words, 2H - 1, 2W - 1]."""
    _, a, b = masks.shape
    rows = np.zeros((n_dirs, a, n_words(b) + 1), np.uint32)  # the spare word: a funnel shift reads one past
    for d in range(n_dirs):
        rows[d, :, :-1] = np_pack_bits(((masks[d // 32] >> np.uint32(d % 32)) & 1).astype(bool))
    return rows


def _check_int32(n_runs: int, n_positions: int, about: str = "") -> None:
    """The step indexes the runs (and their padding) in int32."""
    if n_runs >= 2**31:
        raise ValueError(
            f"the runs-backed env holds at most 2^31 - 1 runs of cells in sight; these {n_positions:,} mountable "
            f"cells have {about}{n_runs:,}: use a coarser cell or fewer mountable cells"
        )


def visible_masks(los: LosRuns, pose: jax.Array, shape: tuple[int, int]) -> jax.Array:
    """uint32[K, n_words]: the bit-packed visible sets of poses int32[K, 3] on a map of ``shape``
    (pure: the env's step runs it inside jit)."""
    return jax.vmap(lambda p: _visible(los, p, shape))(pose)


def _visible(los: LosRuns, pose: jax.Array, shape) -> jax.Array:
    h, w = shape
    n_cells_words = n_words(h * w)
    r, c, d = pose[0], pose[1], pose[2]
    cell = r * w + c
    first = jax.lax.dynamic_slice(los.first, (los.start[cell],), (los.max_runs,))
    length = jax.lax.dynamic_slice(los.length, (los.start[cell],), (los.max_runs,))
    mine = jnp.arange(los.max_runs) < los.start[cell + 1] - los.start[cell]
    # in sight: a bit toggled where each run begins and one past its end (runs never touch, so no
    # bit is toggled twice and adding is OR), then the prefix XOR of the toggles
    ends = jnp.concatenate([first, first + length])
    ok = jnp.concatenate([mine, mine])
    toggles = (
        jnp.zeros(n_cells_words + 1, jnp.uint32)
        .at[jnp.where(ok, ends >> 5, n_cells_words)]
        .add(jnp.where(ok, jnp.uint32(1) << (ends & 31).astype(jnp.uint32), jnp.uint32(0)))[:n_cells_words]
    )
    in_word = toggles
    for shift in (1, 2, 4, 8, 16):  # bit i: the XOR of the word's bits 0..i
        in_word = in_word ^ (in_word << shift)
    parity = (jax.lax.population_count(toggles) & 1).astype(jnp.int32)
    odd_before = ((jnp.cumsum(parity) - parity) & 1) == 1  # an odd number of toggles in the words before
    in_sight = jnp.where(odd_before, ~in_word, in_word)  # the padding bits past H W are cleared below
    # admitted: row y's W bits from bit W - 1 - c of heading row y - r + H - 1, placed at bit y W
    row_words = n_words(w)
    q = jnp.arange(row_words)[None, :]
    y = jnp.arange(h)[:, None]
    at = (w - 1 - c) + 32 * q
    word, shift = at >> 5, (at & 31).astype(jnp.uint32)
    heading = los.heading_rows[d, jnp.arange(h) - r + h - 1]  # (H, words(2W - 1) + 1)
    lo = jnp.take_along_axis(heading, jnp.broadcast_to(word, (h, row_words)), axis=1)
    hi = jnp.take_along_axis(heading, jnp.broadcast_to(word + 1, (h, row_words)), axis=1)
    bits = jnp.where(shift == 0, lo, (lo >> shift) | (hi << ((32 - shift) & 31)))
    tail = w - 32 * (row_words - 1)  # the row's bits in its last word
    bits = bits & jnp.where(
        q == row_words - 1, jnp.uint32((1 << tail) - 1 if tail < 32 else 0xFFFFFFFF), jnp.uint32(0xFFFFFFFF)
    )
    flat = y * w + 32 * q  # the cell of each piece's first bit
    word, shift = (flat >> 5).reshape(-1), (flat & 31).astype(jnp.uint32).reshape(-1)
    bits = bits.reshape(-1)
    admitted = jnp.zeros(n_cells_words + 1, jnp.uint32).at[word].add(bits << shift)  # pieces' bits never overlap
    admitted = admitted.at[word + 1].add(jnp.where(shift == 0, jnp.uint32(0), bits >> ((32 - shift) & 31)))
    return in_sight & admitted[:n_cells_words]
