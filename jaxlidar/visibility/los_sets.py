"""Visible sets where the dense table does not fit: one line-of-sight set per allowed position,
the headings' fields of view applied while counting.

The dense table holds a row per pose, (H W)^2 n_dirs / 8 bytes (12.9 GB at 256 x 256). Here each
allowed position keeps its line of sight cut to the target cells as runs of consecutive cells
(:class:`LosSets`, 8 bytes a run: a position near a wall of a floor plan sees about a room's
worth of cells in a few dozen runs whatever the floor's size, where a bit set of the whole floor
would take H W / 8 bytes; ``python -m experiments.bench_site_growth`` prints both), built by the
exact angular sweep (:mod:`jaxlidar.visibility.line_of_sight`) a chunk of positions at a time
(:func:`build`); a pose's visible set is that set within the heading's field of view and range,
read from the same per-offset heading masks as the table's (:func:`model_masks`,
:func:`heading_runs`), so every count is the table's count of the same pose. Several sensor
models share one set per position (line of sight does not depend on the model).
:func:`estimate_spans` estimates the runs from a sample of positions, for the memory plan."""

from __future__ import annotations

import dataclasses

import numba as nb
import numpy as np

from jaxlidar.validation import check_grid, check_mask
from jaxlidar.visibility import geometry
from jaxlidar.visibility.bits import n_words, np_pack_bits
from jaxlidar.visibility.line_of_sight import check_positions, interval_capacity, reach, sweep_source
from jaxlidar.visibility.memory import los_sets_chunk


@dataclasses.dataclass(frozen=True, eq=False)
class LosSets:
    """positions int64[n, 2] (r, c); span_first, span_len int32[n_spans], start int64[n + 1]: the
    target cells in sight of position i are the runs t = start[i] .. start[i + 1] - 1 of cells
    span_first[t] .. span_first[t] + span_len[t] - 1 (cell k = r W + c; runs increasing, maximal:
    two never touch); shape (H, W); n_dirs headings per model; masks
    uint32[M, n_dir_words, 2H-1, 2W-1]: the per-offset heading masks (field of view and range)
    of each of the M sensor models, and the same as runs: first, count int32[M, 2H-1, 2W-1], the
    headings that admit an offset are first, first + 1, ... (count of them, mod n_dirs; a field
    of view is an arc, so they always are). A pose is (position i, j = m n_dirs + d): model m,
    heading d. target uint32[words]: the target cells the sets were cut to."""

    positions: np.ndarray
    span_first: np.ndarray
    span_len: np.ndarray
    start: np.ndarray
    shape: tuple[int, int]
    n_dirs: int
    masks: np.ndarray
    first: np.ndarray
    count: np.ndarray
    target: np.ndarray

    @property
    def nbytes(self) -> int:
        return (
            self.span_first.nbytes
            + self.span_len.nbytes
            + self.start.nbytes
            + self.masks.nbytes
            + self.first.nbytes
            + self.count.nbytes
        )

    @property
    def words(self) -> int:
        """uint32 words of a bit set of the map's cells."""
        return n_words(self.shape[0] * self.shape[1])

    def in_sight(self) -> np.ndarray:
        """int64[n]: how many target cells each position has in sight."""
        total = np.concatenate([[0], np.cumsum(self.span_len, dtype=np.int64)])
        return total[self.start[1:]] - total[self.start[:-1]]

    def los(self, i: int) -> np.ndarray:
        """uint32[words]: position i's line of sight (cut to the target) as a bit set of the cells."""
        bits = np.zeros(self.shape[0] * self.shape[1], bool)
        for t in range(self.start[i], self.start[i + 1]):
            bits[self.span_first[t] : self.span_first[t] + self.span_len[t]] = True
        return np_pack_bits(bits)

    @property
    def poses_per_position(self) -> int:
        """M n_dirs: every model's headings, side by side (the site table's layout)."""
        return self.masks.shape[0] * self.n_dirs


SAMPLE = 256  # positions swept to estimate the runs (evenly spaced in the given order)


MARGIN_PERCENT = 125  # the estimate's margin (the build itself stops with a ValueError if the sets outgrow the budget)


def estimate_spans(grid, cfg, positions, target=None) -> int:
    """An estimate of the runs of cells in sight of all ``positions`` (:func:`build`'s
    arguments): the mean over :data:`SAMPLE` of them, evenly spaced, times their number, plus the
    margin :data:`MARGIN_PERCENT` (what the memory plan reserves; rounded up, in integers)."""
    grid = check_grid(grid)
    positions = check_positions(positions, grid.shape)
    if not len(positions):
        return 0
    sample = positions[np.unique(np.linspace(0, len(positions) - 1, min(SAMPLE, len(positions))).astype(np.int64))]
    _, _, start = _sweep(grid, _configs(cfg), sample, _target_bits(grid, target))
    return -(-MARGIN_PERCENT * int(start[-1]) * len(positions) // (100 * len(sample)))


@nb.njit(cache=True, parallel=True)
def _build(blocked, target_bits, positions, reach, out):
    h, w = blocked.shape
    cap = interval_capacity(blocked, reach)
    for i in nb.prange(positions.shape[0]):
        seen = np.zeros((h, w), np.bool_)
        sweep_source(
            blocked,
            positions[i, 0],
            positions[i, 1],
            reach,
            seen,
            np.empty(cap, np.int64),
            np.empty(cap, np.int64),
            np.empty(cap, np.int64),
            np.empty(cap, np.int64),
        )
        for r in range(h):
            for c in range(w):
                if seen[r, c]:
                    k = r * w + c
                    out[i, k >> 5] |= np.uint32(1) << np.uint32(k & 31)
        for j in range(out.shape[1]):
            out[i, j] &= target_bits[j]


@nb.njit(cache=True, parallel=True)
def _spans(bits, offsets, first, length, counts, fill):
    # The maximal runs of consecutive set bits in each row i of bits: their number into counts[i]
    # (fill False), or the runs themselves as (first cell, length) from first[offsets[i]] on.
    for i in nb.prange(bits.shape[0]):
        t, prev = offsets[i] - 1, -2
        for word in range(bits.shape[1]):
            v = np.int64(bits[i, word])
            while v:
                low = v & -v
                v ^= low
                k = word * 32 + _popcount(low - 1)
                if k != prev + 1:
                    t += 1
                    if fill:
                        first[t], length[t] = k, 0
                if fill:
                    length[t] += 1
                prev = k
        counts[i] = t + 1 - offsets[i]


def build(
    grid, cfg, positions, target=None, capacity: int | None = None, max_spans: int | None = None, on_swept=None
) -> LosSets:
    """The :class:`LosSets` of ``positions`` int[n, 2] on ``grid`` for sensor ``cfg`` (a
    SensorConfig, or a list of them with one n_dirs: several models; exact line of sight, no beam
    model), cut to ``target`` bool[H, W] (default every free cell). Line of sight does not depend
    on the model: it is swept once per position, out to the longest range of the models, a chunk
    of positions at a time (:data:`~jaxlidar.visibility.memory.LOS_SETS_CHUNK_BYTES` of bit sets), each chunk then
    listed as runs.
    ``capacity``: the runs to reserve room for (the memory plan's :func:`estimate_spans`; the
    lists grow past it if they must); ``max_spans``: the most runs the sets may hold in all (what
    the memory budget holds): a ValueError stops the build as soon as a chunk would pass it.
    ``on_swept(n)``, if given, is called after each chunk with the positions done so far (a
    progress bar's hook)."""
    grid, cfgs = check_grid(grid), _configs(cfg)
    positions = check_positions(positions, grid.shape)
    target_bits = _target_bits(grid, target)
    span_first, span_len, start = _sweep(grid, cfgs, positions, target_bits, capacity, max_spans, on_swept)
    masks = model_masks(grid.shape, cfgs)
    first, count = heading_runs(masks, cfgs[0].n_dirs)
    return LosSets(
        positions=positions,
        span_first=span_first,
        span_len=span_len,
        start=start,
        shape=grid.shape,
        n_dirs=cfgs[0].n_dirs,
        masks=masks,
        first=first,
        count=count,
        target=target_bits,
    )


def _target_bits(grid, target) -> np.ndarray:
    """uint32[words]: ``target`` bool[H, W] (checked; default every free cell) within the free cells, bit-packed."""
    target = ~grid if target is None else check_mask(target, "target", grid.shape) & ~grid
    return np_pack_bits(target.reshape(-1))


def _configs(cfg) -> list:
    """``cfg`` (a SensorConfig or a list of them) as a checked list: exact line of sight, one n_dirs."""
    cfgs = list(cfg) if isinstance(cfg, (list, tuple)) else [cfg]
    if not cfgs:
        raise ValueError("cfg must be a SensorConfig or a non-empty list of them")
    if any(c.beam_step_deg is not None for c in cfgs):
        raise ValueError("streamed sets need the exact line of sight (beam_step_deg=None)")
    if len({c.n_dirs for c in cfgs}) != 1:
        raise ValueError(f"the models must share n_dirs, got {sorted({c.n_dirs for c in cfgs})}")
    return cfgs


def _sweep(grid, cfgs, positions, target_bits, capacity=None, max_spans=None, on_swept=None):
    """(span_first, span_len, start) of :class:`LosSets` for checked arguments (see :func:`build`):
    the sweep a chunk of positions at a time, each chunk's runs counted, then listed."""
    h, w = grid.shape
    blocked, far = np.ascontiguousarray(grid), max(reach(grid.shape, c) for c in cfgs)
    chunk = los_sets_chunk((h, w), len(positions))
    bits = np.zeros((chunk, n_words(h * w)), np.uint32)
    start, total = np.zeros(len(positions) + 1, np.int64), 0
    limit = max_spans if max_spans is not None else np.iinfo(np.int64).max
    size = min(limit, capacity if capacity is not None else chunk * 64)
    span_first, span_len = np.empty(size, np.int32), np.empty(size, np.int32)  # grown as they fill
    counts, no_runs = np.zeros(chunk, np.int64), np.zeros(0, np.int32)
    for lo in range(0, len(positions), chunk):
        part = bits[: min(chunk, len(positions) - lo)]
        part[:] = 0
        _build(blocked, target_bits, positions[lo : lo + len(part)], far, part)
        _spans(part, np.zeros(len(part), np.int64), no_runs, no_runs, counts[: len(part)], False)
        n = int(counts[: len(part)].sum())
        if total + n > limit:
            raise ValueError(
                f"the line-of-sight sets outgrow the memory budget: {total + n:,} runs of cells in sight after "
                f"{lo + len(part):,} of {len(positions):,} positions, over the {limit:,} it holds (the "
                "plan's estimate, "
                f"from a sample of positions, was lower); use a larger budget, a coarser cell or a tighter mount rule"
            )
        if total + n > len(span_first):
            size = min(limit, max(total + n, len(span_first) * 3 // 2))
            span_first = np.concatenate([span_first[:total], np.empty(size - total, np.int32)])
            span_len = np.concatenate([span_len[:total], np.empty(size - total, np.int32)])
        offsets = total + np.concatenate([[0], np.cumsum(counts[: len(part)])[:-1]])
        _spans(part, offsets, span_first, span_len, counts[: len(part)], True)
        start[lo + 1 : lo + len(part) + 1] = counts[: len(part)]
        total += n
        if on_swept is not None:
            on_swept(lo + len(part))
    return span_first[:total], span_len[:total], np.cumsum(start)


def model_masks(shape, cfgs) -> np.ndarray:
    """uint32[M, n_dir_words, 2H-1, 2W-1]: each model's per-offset heading masks."""
    h, w = shape
    return np.ascontiguousarray(
        np.stack([geometry.heading_masks(h, w, c.n_dirs, c.fov_deg, c.max_range, c.min_range) for c in cfgs])
    )


def heading_runs(masks: np.ndarray, n_dirs: int) -> tuple[np.ndarray, np.ndarray]:
    """(first, count) int32[M, 2H-1, 2W-1] of heading masks uint32[M, n_dir_words, 2H-1, 2W-1]:
    the headings that admit each offset as one circular run; RuntimeError if some offset's are not
    one run (a field of view that is not an arc: a bug, not an input)."""
    m, _, a, b = masks.shape
    first, count = np.zeros((m, a, b), np.int32), np.zeros((m, a, b), np.int32)
    for j in range(m):  # heading by heading: a bool and two counters an offset, not a bool per heading
        starts = np.zeros((a, b), np.int32)
        last = ((masks[j, (n_dirs - 1) // 32] >> np.uint32((n_dirs - 1) % 32)) & 1).astype(bool)
        for d in range(n_dirs):
            bit = ((masks[j, d // 32] >> np.uint32(d % 32)) & 1).astype(bool)
            start = bit & ~last  # heading d admits, d - 1 does not
            first[j][start] = d
            starts += start
            count[j] += bit
            last = bit
        partial = (count[j] > 0) & (count[j] < n_dirs)
        if np.any(starts[partial] != 1):
            raise RuntimeError("a sensor's headings do not admit an offset in one circular run")
        first[j][~partial] = 0
    return np.ascontiguousarray(first), np.ascontiguousarray(count)


@nb.njit(cache=True, inline="always")
def _popcount(x):
    x = x - ((x >> 1) & 0x55555555)
    x = (x & 0x33333333) + ((x >> 2) & 0x33333333)
    x = (x + (x >> 4)) & 0x0F0F0F0F
    return ((x * 0x01010101) & 0xFFFFFFFF) >> 24
