"""Greedy placement with a proven bound where the dense table does not fit: one line-of-sight set
per allowed position, the headings' fields of view applied while counting.

The dense table holds a row per pose, (H W)^2 n_dirs / 8 bytes (12.9 GB at 256 x 256). Here each
allowed position keeps one bit set, its line of sight cut to the target cells (:class:`LosSets`,
H W / 8 bytes a position: 0.5 GB for every cell of 256 x 256), built by the exact angular sweep
(:mod:`jaxlidar.line_of_sight`); a pose's visible set is that set within the heading's field of
view and range, read from the same per-offset heading masks as the table's, so every count here
is the table's count of the same pose.

* :func:`gains` - the marginal gain of every heading of chosen positions given a cover (Numba,
  one pass over each position's uncovered cells in sight).
* :func:`greedy` - static greedy (Eq. 7) over the poses (position i, heading d) in the order
  i * n_dirs + d (the dense table's order when the positions are in row-major order: the same
  picks, lowest index on ties), and the data-dependent submodular bound f(OPT) <= f(A) + the sum
  of the K largest marginal gains given A, minimised over the greedy's prefixes A (the empty one
  included): every gain is fresh each round, so the bound comes with the pick.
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
    """positions int64[n, 2] (r, c); los uint32[n, words]: the target cells in sight of each
    (bit k of word k // 32 is cell k = r W + c); shape (H, W); n_dirs; masks uint32[n_dir_words,
    2H-1, 2W-1]: the per-offset heading masks of the sensor (field of view and range)."""

    positions: np.ndarray
    los: np.ndarray
    shape: tuple[int, int]
    n_dirs: int
    masks: np.ndarray

    @property
    def nbytes(self) -> int:
        return self.los.nbytes


def los_bytes(shape, n_positions: int) -> int:
    """Bytes of the line-of-sight sets of ``n_positions`` positions on a map of ``shape``."""
    return n_positions * n_words(shape[0] * shape[1]) * 4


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


def build(grid, cfg, positions, target=None) -> LosSets:
    """The :class:`LosSets` of ``positions`` int[n, 2] on ``grid`` for sensor ``cfg`` (exact line
    of sight, no beam model), cut to ``target`` bool[H, W] (default every free cell)."""
    grid = check_grid(grid)
    if cfg.beam_step_deg is not None:
        raise ValueError("streamed sets need the exact line of sight (beam_step_deg=None)")
    h, w = grid.shape
    positions = check_positions(positions, grid.shape)
    target = ~grid if target is None else check_mask(target, "target", grid.shape) & ~grid
    los = np.zeros((len(positions), n_words(h * w)), np.uint32)
    _build(np.ascontiguousarray(grid), np_pack_bits(target.reshape(-1)), positions, reach(grid.shape, cfg), los)
    masks = np.ascontiguousarray(_geometry.heading_masks(h, w, cfg.n_dirs, cfg.fov_deg, cfg.max_range, cfg.min_range))
    return LosSets(positions=positions, los=los, shape=(h, w), n_dirs=cfg.n_dirs, masks=masks)


@nb.njit(cache=True, parallel=True)
def _gains(los, positions, idx, covered, masks, n_dirs, h, w, out):
    n_dw = masks.shape[0]
    for j in nb.prange(idx.shape[0]):
        i = idx[j]
        r0, c0 = positions[i, 0], positions[i, 1]
        for word in range(los.shape[1]):
            v = los[i, word] & ~covered[word]
            b = 0
            while v:
                if v & np.uint32(1):
                    k = word * 32 + b
                    r, c = k // w, k % w
                    for dw in range(n_dw):
                        m = masks[dw, h - 1 + r - r0, w - 1 + c - c0]
                        d = 32 * dw
                        while m:
                            if m & np.uint32(1) and d < n_dirs:
                                out[j, d] += 1
                            m >>= np.uint32(1)
                            d += 1
                v >>= np.uint32(1)
                b += 1


def gains(sets: LosSets, covered: np.ndarray, idx=None) -> np.ndarray:
    """int64[len(idx), n_dirs]: the gain of every heading of positions ``idx`` (default all)
    given ``covered`` uint32[words]: the target cells in its field of view, in sight, not covered."""
    idx = np.arange(len(sets.positions)) if idx is None else np.ascontiguousarray(idx, np.int64)
    out = np.zeros((len(idx), sets.n_dirs), np.int64)
    h, w = sets.shape
    _gains(sets.los, sets.positions, idx, np.ascontiguousarray(covered, np.uint32), sets.masks, sets.n_dirs, h, w, out)
    return out


def pose_set(sets: LosSets, i: int, d: int) -> np.ndarray:
    """uint32[words]: the visible set of pose (position i, heading d)."""
    h, w = sets.shape
    r0, c0 = sets.positions[i]
    bit = (sets.masks[d // 32, h - 1 - r0: 2 * h - 1 - r0, w - 1 - c0: 2 * w - 1 - c0] >> np.uint32(d % 32)) & 1
    return sets.los[i] & np_pack_bits(bit.astype(bool).reshape(-1))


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
    check_int(k, "k", 1, n * sets.n_dirs)
    covered = np.zeros(sets.los.shape[1], np.uint32)
    picks, best, at = [], None, 0
    for step in range(k + 1):
        g = gains(sets, covered).reshape(-1)
        bound = int(np_popcount(covered).sum()) + int(np.sort(g)[-k:].sum())
        if best is None or bound < best:
            best, at = bound, step
        if step == k:
            break
        p = int(np.argmax(g))
        picks.append((p // sets.n_dirs, p % sets.n_dirs))
        covered |= pose_set(sets, *picks[-1])
    return StreamedGreedy(poses=np.array(picks, np.int64), covered=int(np_popcount(covered).sum()), bound=best, bound_at=at)
