"""Greedy placement with a proven bound where the dense table does not fit, over the streamed
line-of-sight sets of :mod:`jaxlidar.visibility.los_sets` (every count here is the table's count
of the same pose; poses (position i, model m, heading d) in the order i M n_dirs + m n_dirs + d
of a site's table).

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

from jaxlidar.validation import check_int
from jaxlidar.visibility.bits import np_pack_bits, np_popcount
from jaxlidar.visibility.los_sets import LosSets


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
    if arr.ndim != 1 or (
        arr.size and (arr.dtype.kind not in "iu" or arr.min() < 0 or arr.max() >= len(sets.positions))
    ):
        raise ValueError(
            f"idx must be whole position indices in [0, {len(sets.positions) - 1}], got {arr.dtype}{arr.shape}"
        )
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
    _gains(
        sets.span_first,
        sets.span_len,
        sets.start,
        sets.positions,
        idx,
        alive,
        np.ones(h * w),
        sets.first,
        sets.count,
        sets.n_dirs,
        h,
        w,
        out,
    )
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
    _gains(
        sets.span_first,
        sets.span_len,
        sets.start,
        sets.positions,
        idx,
        np_pack_bits(weight != 0),
        weight,
        sets.first,
        sets.count,
        sets.n_dirs,
        h,
        w,
        out,
    )
    return out


def pose_set(sets: LosSets, i: int, j: int) -> np.ndarray:
    """uint32[words]: the visible set of pose (position i, j = m n_dirs + d): model m, heading d."""
    h, w = sets.shape
    r0, c0 = sets.positions[i]
    m, d = divmod(int(j), sets.n_dirs)
    bit = (sets.masks[m, d // 32, h - 1 - r0 : 2 * h - 1 - r0, w - 1 - c0 : 2 * w - 1 - c0] >> np.uint32(d % 32)) & 1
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
    return StreamedGreedy(
        poses=np.array(picks, np.int64), covered=int(np_popcount(covered).sum()), bound=best, bound_at=at
    )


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
            rest = np.bitwise_or.reduce(own[:s] + own[s + 1 :], axis=0) if k > 1 else np.zeros(sets.words, np.uint32)
            total = int(np_popcount(rest).sum()) + gains(sets, rest).reshape(-1)
            p = int(np.argmax(total))
            if total[p] > best:  # strictly: the lowest slot on ties
                best, slot, pose = int(total[p]), s, p
        if slot is None:
            break
        covered, picks[slot], own[slot] = best, pose, pose_set(sets, pose // per, pose % per)
    return covered
