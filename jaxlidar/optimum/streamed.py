"""Greedy placement with a proven bound where the dense table does not fit: one line-of-sight set
per allowed position, the headings' fields of view applied while counting.

The dense table holds a row per pose, (H W)^2 n_dirs / 8 bytes (12.9 GB at 256 x 256). Here each
allowed position keeps its line of sight cut to the target cells as runs of consecutive cells
(:class:`LosSets`, 8 bytes a run: a position near a wall of a floor plan sees about a room's
worth, some 1,800 cells in 50 to 90 runs whatever the floor's size, where a bit set of the whole
floor would take H W / 8 bytes; ``python -m experiments.bench_site_growth``), built by the exact
angular sweep (:mod:`jaxlidar.line_of_sight`) a chunk of positions at a time; a pose's visible
set is that set within the heading's field of view and range, read from the same per-offset
heading masks as the table's, so every count here is the table's count of the same pose. Several sensor models share one set per position (line of
sight does not depend on the model); their poses are (position i, model m, heading d), in the
order i M n_dirs + m n_dirs + d of a site's table (:mod:`jaxlidar.placement`).

* :func:`gains` - the marginal gain of every pose of chosen positions given a cover (Numba,
  one pass over each position's uncovered cells in sight); :func:`weighted_gains` the same pass
  summing a weight per cell (a Lagrangian relaxation's pose values).
* :func:`greedy` - static greedy (Eq. 7) over the poses in the order
  i * M n_dirs + j (the dense table's order when the positions are in row-major order: the same
  picks, lowest index on ties), and the data-dependent submodular bound f(OPT) <= f(A) + the sum
  of the K largest marginal gains given A, minimised over the greedy's prefixes A (the empty one
  included): every gain is fresh each round, so the bound comes with the pick.
* :func:`greedy_and_swap` - static greedy, then the best single swap while it covers more: the
  cells :func:`jaxlidar.optimum.heuristics.greedy_then_swap` covers on the table (the same
  ties), where no table fits.
"""

from __future__ import annotations

import dataclasses

import numba as nb
import numpy as np

from jaxlidar import _geometry
from jaxlidar.bits import n_words, np_pack_bits, np_popcount
from jaxlidar.line_of_sight import check_positions, interval_capacity, reach, sweep_source
from jaxlidar.validation import check_grid, check_int, check_mask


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
        return (self.span_first.nbytes + self.span_len.nbytes + self.start.nbytes + self.masks.nbytes + self.first.nbytes
                + self.count.nbytes)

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


CHUNK_BYTES = 32 * 2**20  # the bit sets of one chunk of positions, swept together before their runs are listed
SAMPLE = 256  # positions swept to estimate the runs (evenly spaced in the given order)
MARGIN_PERCENT = 125  # the estimate's margin (the build itself stops with a ValueError if the sets outgrow the budget)


def _chunk(shape, n_positions: int) -> int:
    return max(1, min(n_positions, CHUNK_BYTES // (4 * n_words(shape[0] * shape[1]))))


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


def build_bytes(shape, n_positions: int, n_spans: int, n_models: int = 1, n_dirs: int = 24) -> int:
    """Peak bytes of :func:`build` for ``n_positions`` positions on a map of ``shape`` with
    ``n_spans`` runs of cells in sight in all (:func:`estimate_spans`), for ``n_models`` models of
    ``n_dirs`` headings: the runs, the starts, one chunk's bit sets and their counts, the
    models' heading masks and runs, and the masks' construction, one
    heading at a time (``_geometry.heading_masks``: offsets, bearings and one heading's admission;
    then :func:`heading_runs`): measured 51 bytes an offset whatever n_dirs, bounded here by 64."""
    h, w = shape
    offsets = (2 * h - 1) * (2 * w - 1)
    chunk = _chunk(shape, n_positions) if n_positions else 0
    return (8 * n_spans + 16 * (n_positions + 1) + 2 * chunk * n_words(h * w) * 4
            + n_models * (-(-n_dirs // 32) + 2) * offsets * 4 + 64 * offsets)


@nb.njit(cache=True, parallel=True)
def _build(blocked, target_bits, positions, reach, out):
    h, w = blocked.shape
    cap = interval_capacity(blocked, reach)
    for i in nb.prange(positions.shape[0]):
        seen = np.zeros((h, w), np.bool_)
        sweep_source(blocked, positions[i, 0], positions[i, 1], reach, seen, np.empty(cap, np.int64), np.empty(cap, np.int64),
                     np.empty(cap, np.int64), np.empty(cap, np.int64))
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


def build(grid, cfg, positions, target=None, capacity: int | None = None, max_spans: int | None = None,
          on_swept=None) -> LosSets:
    """The :class:`LosSets` of ``positions`` int[n, 2] on ``grid`` for sensor ``cfg`` (a
    SensorConfig, or a list of them with one n_dirs: several models; exact line of sight, no beam
    model), cut to ``target`` bool[H, W] (default every free cell). Line of sight does not depend
    on the model: it is swept once per position, out to the longest range of the models, a chunk
    of positions at a time (:data:`CHUNK_BYTES` of bit sets), each chunk then listed as runs.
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
    return LosSets(positions=positions, span_first=span_first, span_len=span_len, start=start, shape=grid.shape,
                   n_dirs=cfgs[0].n_dirs, masks=masks, first=first, count=count, target=target_bits)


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
    chunk = _chunk((h, w), len(positions))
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
            raise ValueError(f"the line-of-sight sets outgrow the memory budget: {total + n:,} runs of cells in sight after "
                             f"{lo + len(part):,} of {len(positions):,} positions, over the {limit:,} it holds (the plan's estimate, "
                             f"from a sample of positions, was lower); use a larger budget, a coarser cell or a tighter mount rule")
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
    return np.ascontiguousarray(np.stack([_geometry.heading_masks(h, w, c.n_dirs, c.fov_deg, c.max_range, c.min_range)
                                          for c in cfgs]))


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


@nb.njit(cache=True, parallel=True)
def _gains(span_first, span_len, start, positions, idx, alive, weight, first, count, n_dirs, h, w, out):
    # Per position, each alive cell in sight adds its weight to the run of headings that admit
    # its offset, as +w / -w in a difference array over the headings: O(1) a cell and model,
    # whatever n_dirs; one prefix sum per position gives every heading's sum.
    n_models = first.shape[0]
    for j in nb.prange(idx.shape[0]):
        i = idx[j]
        r0, c0 = positions[i, 0], positions[i, 1]
        diff = np.zeros((n_models, n_dirs + 1))
        for t in range(start[i], start[i + 1]):  # the runs of cells in sight, in increasing order
            k0 = span_first[t]
            a, b = h - 1 + k0 // w - r0, w - 1 + k0 % w - c0 - 1  # the offset of the cell before the run's first
            for k in range(k0, k0 + span_len[t]):
                b += 1  # one division a run, not a cell: the next cell is one column on, or the next row's first
                if b == 2 * w - 1 - c0:
                    a, b = a + 1, w - 1 - c0
                if not (alive[k >> 5] >> (k & 31)) & 1:
                    continue
                wk = weight[k]
                for m in range(n_models):
                    n = count[m, a, b]
                    if n == 0:
                        continue
                    lo = first[m, a, b]
                    diff[m, lo] += wk
                    if lo + n <= n_dirs:
                        diff[m, lo + n] -= wk
                    else:  # the run of headings wraps past the last one
                        diff[m, 0] += wk
                        diff[m, lo + n - n_dirs] -= wk
        for m in range(n_models):
            acc = 0.0
            for d in range(n_dirs):
                acc += diff[m, d]
                out[j, m * n_dirs + d] = acc


def _positions(sets: LosSets, idx) -> np.ndarray:
    """int64[n]: ``idx`` checked to be whole indices of positions (the kernel reads them unchecked)."""
    if idx is None:
        return np.arange(len(sets.positions))
    arr = np.asarray(idx)
    if arr.ndim != 1 or (arr.size and (arr.dtype.kind not in "iu" or arr.min() < 0 or arr.max() >= len(sets.positions))):
        raise ValueError(f"idx must be whole position indices in [0, {len(sets.positions) - 1}], got {arr.dtype}{arr.shape}")
    return np.ascontiguousarray(arr, np.int64)


def _cover(sets: LosSets, covered) -> np.ndarray:
    arr = np.asarray(covered)
    if arr.shape != (sets.words,) or arr.dtype != np.uint32:
        raise ValueError(f"covered must be uint32[{sets.words}] (the cells' bits), got {arr.dtype}{arr.shape}")
    return np.ascontiguousarray(arr)


def gains(sets: LosSets, covered: np.ndarray, idx=None) -> np.ndarray:
    """int64[len(idx), M n_dirs]: the gain of every pose of positions ``idx`` (default all)
    given ``covered`` uint32[words]: the target cells in its field of view, in sight, not covered."""
    idx = _positions(sets, idx)
    alive = ~_cover(sets, covered)
    out = np.zeros((len(idx), sets.poses_per_position), np.float64)  # sums of ones: exact
    h, w = sets.shape
    _gains(sets.span_first, sets.span_len, sets.start, sets.positions, idx, alive, np.ones(h * w), sets.first, sets.count, sets.n_dirs, h, w, out)
    return out.astype(np.int64)


def weighted_gains(sets: LosSets, weight: np.ndarray, idx=None) -> np.ndarray:
    """float64[len(idx), M n_dirs]: the sum of ``weight`` float64[H W] over the target cells in
    every pose's field of view and sight (the Lagrangian's pose values; cells of weight 0 skipped)."""
    idx = _positions(sets, idx)
    weight = np.ascontiguousarray(weight, np.float64)
    h, w = sets.shape
    if weight.shape != (h * w,):
        raise ValueError(f"weight must be float64[{h * w}] (one per cell), got shape {weight.shape}")
    out = np.zeros((len(idx), sets.poses_per_position), np.float64)
    _gains(sets.span_first, sets.span_len, sets.start, sets.positions, idx, np_pack_bits(weight != 0), weight, sets.first, sets.count, sets.n_dirs, h, w,
           out)
    return out


def pose_set(sets: LosSets, i: int, j: int) -> np.ndarray:
    """uint32[words]: the visible set of pose (position i, j = m n_dirs + d): model m, heading d."""
    h, w = sets.shape
    r0, c0 = sets.positions[i]
    m, d = divmod(int(j), sets.n_dirs)
    bit = (sets.masks[m, d // 32, h - 1 - r0: 2 * h - 1 - r0, w - 1 - c0: 2 * w - 1 - c0] >> np.uint32(d % 32)) & 1
    return sets.los(i) & np_pack_bits(bit.astype(bool).reshape(-1))


@dataclasses.dataclass(frozen=True)
class StreamedGreedy:
    """poses int64[K, 2] (position index, heading) in pick order; covered target cells; bound a
    proven upper bound on the cells any K poses of these positions cover, with the prefix that
    gave it (bound_at: how many of the picks)."""

    poses: np.ndarray
    covered: int
    bound: int
    bound_at: int


def greedy(sets: LosSets, k: int) -> StreamedGreedy:
    """Static greedy over the poses of ``sets`` and the submodular bound minimised over its
    prefixes (see the module docstring): each round one pass of :func:`gains` over every
    position gives both the pick (the largest gain, lowest pose index on ties) and the bound at
    the prefix so far."""
    n = len(sets.positions)
    if n == 0:
        raise ValueError("sets has no position: nowhere to place a sensor")
    per = sets.poses_per_position
    check_int(k, "k", 1, n * per)
    covered = np.zeros(sets.words, np.uint32)
    picks, best, at = [], None, 0
    for step in range(k + 1):
        g = gains(sets, covered).reshape(-1)
        bound = int(np_popcount(covered).sum()) + int(np.sort(g)[-k:].sum())
        if best is None or bound < best:
            best, at = bound, step
        if step == k:
            break
        p = int(np.argmax(g))
        picks.append((p // per, p % per))
        covered |= pose_set(sets, *picks[-1])
    return StreamedGreedy(poses=np.array(picks, np.int64), covered=int(np_popcount(covered).sum()), bound=best, bound_at=at)


def greedy_and_swap(sets: LosSets, k: int, max_swaps: int = 1_000) -> int:
    """The target cells :func:`greedy`'s K poses cover after 1-swap: each round the best single
    swap over every slot and pose (ties to the lowest slot, then the lowest pose), while it covers
    more, at most ``max_swaps`` of them; one pass of :func:`gains` a slot a round."""
    check_int(max_swaps, "max_swaps", 0)
    per = sets.poses_per_position
    picks = [int(i) * per + int(j) for i, j in greedy(sets, k).poses]
    own = [pose_set(sets, p // per, p % per) for p in picks]
    covered = int(np_popcount(np.bitwise_or.reduce(own, axis=0)).sum())
    for _ in range(max_swaps):
        best, slot, pose = covered, None, None
        for s in range(k):
            rest = np.bitwise_or.reduce(own[:s] + own[s + 1:], axis=0) if k > 1 else np.zeros(sets.words, np.uint32)
            total = int(np_popcount(rest).sum()) + gains(sets, rest).reshape(-1)
            p = int(np.argmax(total))
            if total[p] > best:  # strictly: the lowest slot on ties
                best, slot, pose = int(total[p]), s, p
        if slot is None:
            break
        covered, picks[slot], own[slot] = best, pose, pose_set(sets, pose // per, pose % per)
    return covered
