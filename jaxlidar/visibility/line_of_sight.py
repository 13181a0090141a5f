"""Exact line of sight from many sources, one source at a time, by an angular sweep (Numba).

The JAX table builder casts line of sight as offset-parallel ANDs over each offset's crossed
cells: its work grows as (H W) x (the sum of the crossed-list lengths), about R^3 per source for
a map R cells across, which is what stops the dense table at sites of a few hundred cells a side.
This module computes the same sets (Eq. 1 as :mod:`jaxlidar.visibility` states it: the closed
segment between the two cell centres meets the interior of no obstacle cell) in O(cells within
reach) per source, exactly, by the sweep below. :func:`swept_rows` then applies the headings'
field of view and range limits from the host-precomputed per-offset heading masks
(:func:`jaxlidar.visibility.geometry.heading_masks`), so its rows are bit for bit those of
:func:`jaxlidar.visibility.visibility_table`.

**The sweep.** Split the plane around the source into 8 octants; in an octant's frame a cell is
(x, y) with 0 <= y <= x (rotations and reflections of the grid map cells to cells, so the
semantics are the same in every octant). An obstacle square S = (x_S, y_S) blocks the target
t = (x, y) iff the direction of t lies strictly inside the open angular interval S subtends and
x_S < x: along a ray of slope in [0, 1] the x coordinate grows, so S's interior (x in
(x_S - 1/2, x_S + 1/2)) is met before t exactly when x_S < x, and a square of t's own column
never is (the ray stays within 1/2 of t's row over that column, and its other cells are at least
1 away). Squares outside 0 <= y_S <= x_S, or with x_S < 1, subtend no slope of [0, 1] that an
open interval could hold. So, column by column (x = 1, 2, ...), a cell is in sight iff it is free
and its slope y / x lies in none of the open intervals of the obstacles of the earlier columns;
then the column's obstacles join that union. Slopes are rationals with small integer terms
(cell centres y / x, square corners (2y +- 1) / (2x +- 1)), compared by cross-multiplication in
int64: no rounding anywhere. A slope equal to an interval's end grazes a corner and is in sight,
as the semantics say; two intervals meeting at one slope leave that slope in sight (the ray
passes between the two squares' corners). Once the union covers every slope of [0, 1], the rest
of the octant is hidden.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from jaxlidar.validation import check_grid
from jaxlidar.visibility import geometry
from jaxlidar.visibility.bits import n_words, np_unpack_bits

# octant frames: (dr, dc) = (x * XR + y * YR, x * XC + y * YC)
_XR = np.array([0, 1, 1, 0, 0, -1, -1, 0], np.int64)
_YR = np.array([1, 0, 0, 1, -1, 0, 0, -1], np.int64)
_XC = np.array([1, 0, 0, -1, -1, 0, 0, 1], np.int64)
_YC = np.array([0, 1, -1, 0, 0, -1, 1, 0], np.int64)


@nb.njit(cache=True)
def _insert(lo_n, lo_d, hi_n, hi_d, n, a_n, a_d, b_n, b_d):
    """Adds the open interval (a, b) to the sorted disjoint open intervals [0, n); returns the new
    count. Intervals that overlap (strictly) merge; ones that only touch stay apart."""
    i = 0
    while i < n and hi_n[i] * a_d <= a_n * hi_d[i]:  # hi_i <= a: entirely before
        i += 1
    k = i - 1
    while k + 1 < n and lo_n[k + 1] * b_d < b_n * lo_d[k + 1]:  # lo_{k+1} < b: overlaps
        k += 1
    if k < i:  # no overlap: insert at i
        for j in range(n, i, -1):
            lo_n[j], lo_d[j], hi_n[j], hi_d[j] = lo_n[j - 1], lo_d[j - 1], hi_n[j - 1], hi_d[j - 1]
        lo_n[i], lo_d[i], hi_n[i], hi_d[i] = a_n, a_d, b_n, b_d
        return n + 1
    if lo_n[i] * a_d < a_n * lo_d[i]:  # lo_i < a
        a_n, a_d = lo_n[i], lo_d[i]
    if b_n * hi_d[k] < hi_n[k] * b_d:  # b < hi_k
        b_n, b_d = hi_n[k], hi_d[k]
    lo_n[i], lo_d[i], hi_n[i], hi_d[i] = a_n, a_d, b_n, b_d
    gone = k - i
    if gone:
        for j in range(i + 1, n - gone):
            lo_n[j], lo_d[j], hi_n[j], hi_d[j] = lo_n[j + gone], lo_d[j + gone], hi_n[j + gone], hi_d[j + gone]
    return n - gone


@nb.njit(cache=True)
def sweep_source(blocked, r0, c0, reach, seen, lo_n, lo_d, hi_n, hi_d):
    """seen bool[H, W] (all False on entry): the cells in sight of (r0, c0) within ``reach``
    columns of every octant (Chebyshev distance <= reach). lo_n .. hi_d: int64 scratch of
    :func:`interval_capacity` entries each (a Numba function: call it from Numba code)."""
    h, w = blocked.shape
    if blocked[r0, c0]:
        return
    seen[r0, c0] = True
    for o in range(8):
        xr, yr, xc, yc = _XR[o], _YR[o], _XC[o], _YC[o]
        n = 0
        for x in range(1, reach + 1):
            r, c = r0 + x * xr, c0 + x * xc
            if r < 0 or r >= h or c < 0 or c >= w:  # the column's y = 0 cell is off the grid: so is the rest
                break
            j = 0
            for y in range(x + 1):
                r, c = r0 + x * xr + y * yr, c0 + x * xc + y * yc
                if r < 0 or r >= h or c < 0 or c >= w:
                    break
                while j < n and hi_n[j] * x <= y * hi_d[j]:  # hi_j <= y / x
                    j += 1
                if not (j < n and lo_n[j] * x < y * lo_d[j]) and not blocked[r, c]:  # not lo_j < y / x < hi_j
                    seen[r, c] = True
            for y in range(x + 1):
                r, c = r0 + x * xr + y * yr, c0 + x * xc + y * yc
                if r < 0 or r >= h or c < 0 or c >= w:
                    break
                if blocked[r, c]:
                    if y == 0:
                        a_n, a_d = -1, 2 * x - 1
                    else:
                        a_n, a_d = 2 * y - 1, 2 * x + 1
                    n = _insert(lo_n, lo_d, hi_n, hi_d, n, a_n, a_d, 2 * y + 1, 2 * x - 1)
            if n == 1 and lo_n[0] < 0 and hi_n[0] > hi_d[0]:  # (lo < 0, hi > 1): every slope hidden
                break


@nb.njit(cache=True)
def interval_capacity(blocked, reach):
    """How many intervals an octant's union can hold: one per obstacle at most."""
    return min(4 * (reach + 2) * (reach + 2), int(blocked.sum())) + 2


@nb.njit(cache=True, parallel=True)
def _rows(blocked, positions, masks, n_dirs, reach, out):
    """out uint32[n, n_dirs, words] (zeros on entry): every heading's visible set at each position."""
    h, w = blocked.shape
    cap = interval_capacity(blocked, reach)
    n_dw = masks.shape[0]
    for i in nb.prange(positions.shape[0]):
        r0, c0 = positions[i, 0], positions[i, 1]
        seen = np.zeros((h, w), np.bool_)
        lo_n = np.empty(cap, np.int64)
        lo_d = np.empty(cap, np.int64)
        hi_n = np.empty(cap, np.int64)
        hi_d = np.empty(cap, np.int64)
        sweep_source(blocked, r0, c0, reach, seen, lo_n, lo_d, hi_n, hi_d)
        for r in range(h):
            for c in range(w):
                if seen[r, c]:
                    k = r * w + c
                    bit = np.uint32(1) << np.uint32(k & 31)
                    for dw in range(n_dw):
                        m = masks[dw, h - 1 + r - r0, w - 1 + c - c0]
                        d = 32 * dw
                        while m:
                            if m & np.uint32(1):
                                if d < n_dirs:
                                    out[i, d, k >> 5] |= bit
                            m >>= np.uint32(1)
                            d += 1


def reach(shape, cfg) -> int:
    """Columns an octant's sweep goes out to: the map's longer side, or less within a range limit
    (a cell more than max_range columns away is farther than max_range)."""
    side = max(shape)
    return side if cfg.max_range is None else max(0, min(side, int(np.floor(cfg.max_range))))


def check_positions(positions, shape) -> np.ndarray:
    """int64[n, 2]: ``positions`` checked to be integer (row, column) pairs on a grid of
    ``shape`` (the kernels read the grid unchecked), else a ValueError naming them."""
    arr = np.asarray(positions)
    if arr.size == 0:
        return np.zeros((0, 2), np.int64)
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.dtype == np.bool_ or not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"positions must be int[n, 2] = (row, column), got {arr.dtype}{arr.shape}")
    h, w = shape
    if arr.min() < 0 or (arr[:, 0] >= h).any() or (arr[:, 1] >= w).any():
        raise ValueError(f"positions must lie on the {h} x {w} grid (rows in [0, {h - 1}], columns in [0, {w - 1}])")
    return np.ascontiguousarray(arr, np.int64)


def line_of_sight(grid, positions) -> np.ndarray:
    """bool[n, H, W]: the cells in sight of each position int[n, 2] = (r, c) (its own cell
    included; nothing from an obstacle), before any field of view or range."""
    grid = check_grid(grid)
    positions = check_positions(positions, grid.shape)
    h, w = grid.shape
    out = np.zeros((len(positions), 1, n_words(h * w)), np.uint32)
    every = np.full((1, 2 * h - 1, 2 * w - 1), 1, np.uint32)  # one "heading" that admits every offset
    _rows(grid, positions, every, 1, max(h, w), out)
    return np_unpack_bits(out[:, 0], h * w).reshape(len(positions), h, w)


def swept_rows(grid, cfg, positions) -> np.ndarray:
    """uint32[n * n_dirs, words]: the table rows of every heading at ``positions`` int[n, 2],
    position-major, for the exact line of sight of ``cfg`` (a SensorConfig without a beam
    model); bit for bit :func:`jaxlidar.visibility.visibility_table`'s rows of those poses."""
    grid = check_grid(grid)
    positions = check_positions(positions, grid.shape)
    h, w = grid.shape
    masks = geometry.heading_masks(h, w, cfg.n_dirs, cfg.fov_deg, cfg.max_range, cfg.min_range)
    out = np.zeros((len(positions), cfg.n_dirs, n_words(h * w)), np.uint32)
    _rows(grid, positions, np.ascontiguousarray(masks), cfg.n_dirs, reach(grid.shape, cfg), out)
    return out.reshape(len(positions) * cfg.n_dirs, -1)
