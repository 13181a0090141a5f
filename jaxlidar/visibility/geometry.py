"""Host-side, map-independent geometry, computed once per (grid size, sensor) and cached.

Line of sight between two cell centres depends only on their offset, and field of view and range
depend only on the offset and the heading. So everything that does not depend on the obstacle
layout is computed here once, in exact integer / float64 NumPy arithmetic, and handed to the
jitted JAX code as constants:

* ``crossed_cells(a, b)``: the cells whose open interior the closed segment from (0, 0) to (a, b)
  meets (exact integer arithmetic, row-strip by row-strip).
* ``offset_geometry(H, W)``: for every offset in [-(H-1), H-1] x [-(W-1), W-1] the list of
  intermediate cells (endpoints excluded) that must be free for the target to be in sight,
  grouped into buckets of similar list length so padding stays small.
* ``heading_masks(H, W, ...)``: per offset, a bit set over headings (uint32 words) of the poses
  whose field of view and range (maximum and blind zone) admit that offset.

This module is an *independent* derivation from :mod:`jaxlidar.reference`, which answers the same
questions by brute-force rational clipping; the tests compare the two.
"""

from __future__ import annotations

import functools
import math

import numpy as np

FOV_TOLERANCE_RAD = 1e-9


def _ceil_div(n: int, d: int) -> int:
    return -((-n) // d)


def crossed_cells(a: int, b: int) -> list[tuple[int, int]]:
    """Cells (i, j) whose open square (i-1/2, i+1/2) x (j-1/2, j+1/2) meets segment (0,0)-(a,b).

    Works in the first quadrant and reflects: cells are centred on integer points, so the set is
    symmetric under sign flips of either coordinate. For each row strip i in 0..|a| the segment's
    column coordinate runs over y in [y_lo, y_hi] with y = x * |b| / |a|; the open squares of that
    strip it meets are the integers j with y_lo - 1/2 < j < y_hi + 1/2 (strict, because squares are
    open; the strip's own bounds are open too, except at the segment's end points, which does not
    change the integer range). All bounds are rationals with denominator 2|a|.
    """
    sa, sb = (1 if a >= 0 else -1), (1 if b >= 0 else -1)
    a, b = abs(a), abs(b)
    if a == 0:
        return [(0, sb * j) for j in range(b + 1)]
    cells = []
    den = 2 * a
    for i in range(a + 1):
        # x range of the strip clipped to [0, a]: [max(i - 1/2, 0), min(i + 1/2, a)]
        lo_num = 0 if i == 0 else (2 * i - 1) * b  # y_lo * 2a
        hi_num = 2 * a * b if i == a else (2 * i + 1) * b  # y_hi * 2a
        # j > y_lo - 1/2  <=>  2a*j > lo_num - a ;  j < y_hi + 1/2  <=>  2a*j < hi_num + a
        j_min = (lo_num - a) // den + 1
        j_max = _ceil_div(hi_num + a, den) - 1
        cells.extend((sa * i, sb * j) for j in range(j_min, j_max + 1))
    return cells


@functools.lru_cache(maxsize=16)
def offset_geometry(height: int, width: int, n_buckets: int = 12):
    """Blocking lists of every offset, bucketed by length.

    Returns a tuple ``(n_offsets, buckets)``. Offsets are indexed row-major over
    ``(dr + H - 1, dc + W - 1)``. Each bucket is ``(offset_ids int32[n], shift_ids int32[n, L])``:
    the offsets in it and, per offset, the shift index ``(br + H - 1) * (2W - 1) + (bc + W - 1)``
    of each intermediate cell, padded with the sentinel ``n_shifts`` (a shift that is always free).
    """
    n_dr, n_dc = 2 * height - 1, 2 * width - 1
    n_shifts = n_dr * n_dc
    lists = []
    for dr in range(-(height - 1), height):
        for dc in range(-(width - 1), width):
            inner = [
                (i + height - 1) * n_dc + (j + width - 1)
                for i, j in crossed_cells(dr, dc)
                if (i, j) != (0, 0) and (i, j) != (dr, dc)
            ]
            lists.append(inner)
    lengths = np.array([len(x) for x in lists])
    order = np.argsort(lengths, kind="stable")
    buckets = []
    for chunk in np.array_split(order, min(n_buckets, len(order))):
        if len(chunk) == 0:
            continue
        width_l = max(1, int(lengths[chunk].max()))
        ids = np.full((len(chunk), width_l), n_shifts, dtype=np.int32)
        for row, off in enumerate(chunk):
            ids[row, : lengths[off]] = lists[off]
        buckets.append((chunk.astype(np.int32), ids))
    for _, ids in buckets:
        ids.setflags(write=False)
    return n_dr * n_dc, tuple(buckets)


def _within_fov(bearing, theta, fov_deg: float):
    """bool: |wrap(bearing - theta)| <= fov/2 (+ FOV_TOLERANCE_RAD), in float64 (radians)."""
    diff = bearing - theta
    wrapped = np.remainder(diff + math.pi, 2.0 * math.pi) - math.pi  # wrap to [-pi, pi)
    return np.abs(wrapped) <= math.radians(fov_deg) / 2.0 + FOV_TOLERANCE_RAD


def range_admits(d2, max_range: float | None, min_range: float = 0.0):
    """bool (array): squared distances ``d2`` (cells^2) within the range limits, min_range**2 <=
    d2 <= max_range**2 (None = unlimited). A cell exactly min_range away is admitted (the 1e-9
    tolerance: sqrt(2)**2 > 2 in floats). The one range rule of the line-of-sight and beam paths."""
    ok = d2 >= min_range * min_range - 1e-9
    if max_range is not None:
        ok = ok & (d2 <= max_range * max_range)
    return ok


@functools.lru_cache(maxsize=16)
def heading_masks(
    height: int, width: int, n_dirs: int, fov_deg: float, max_range: float | None, min_range: float = 0.0
):
    """uint32[n_dir_words, 2H-1, 2W-1]: bit d of word d // 32 set iff heading d admits the offset.

    Admission = field of view and range (squared distance in [min_range**2, max_range**2]); the
    zero offset (the sensor's own cell) admits all headings unless min_range > 0. Line of sight
    and free cells are applied per map by the JAX code.
    """
    dr = np.arange(-(height - 1), height)[:, None] * np.ones((1, 2 * width - 1), dtype=np.int64)
    dc = np.arange(-(width - 1), width)[None, :] * np.ones((2 * height - 1, 1), dtype=np.int64)
    bearing = np.arctan2(dr.astype(np.float64), dc.astype(np.float64))
    admits = range_admits(dr * dr + dc * dc, max_range, min_range)
    theta = np.arange(n_dirs, dtype=np.float64) * (2.0 * math.pi / n_dirs)
    n_words = (n_dirs + 31) // 32
    masks = np.zeros((n_words,) + dr.shape, dtype=np.uint32)
    for d in range(n_dirs):  # heading by heading: the memory of one heading's admission, not n_dirs of them
        ok = _within_fov(bearing, theta[d], fov_deg)
        ok[height - 1, width - 1] = True  # the own cell, whatever the heading (the blind zone may still hide it)
        masks[d // 32] |= (ok & admits).astype(np.uint32) << np.uint32(d % 32)
    masks.setflags(write=False)
    return masks


BEAM_TIE = 1e-9  # boundary crossings closer than this (in the ray's parameter) are one corner crossing


def beam_grid(n_dirs: int, fov_deg: float, step_deg: float) -> tuple[int, int, int]:
    """(n_beams, beams per heading, beam index of heading 1): beams point at j * step_deg, j in
    [0, n_beams); heading d uses the n_w beams centred on beam d * per_heading (those whose angle
    is within fov/2 of the heading, +1e-9 degrees). ``step_deg`` must divide 360 / n_dirs."""
    per_heading = round(360.0 / n_dirs / step_deg)
    n_beams = per_heading * n_dirs
    half = math.floor(fov_deg / 2.0 / step_deg + 1e-9)
    return n_beams, min(2 * half + 1, n_beams), per_heading


def beam_cells(dr: float, dc: float, height: int, width: int) -> list[tuple[int, int]]:
    """The cells, in order, whose open interior the half-line from the centre of cell (0, 0) in
    direction (dr, dc) enters, until it leaves [-(H-1), H-1] x [-(W-1), W-1] (the start cell
    excluded). Amanatides-Woo stepping in float64; two boundaries crossed within BEAM_TIE are a
    corner, crossed diagonally (the cells beside the corner are not entered, as in Eq. 1)."""
    cells, r, c = [], 0, 0
    step_r, step_c = (1 if dr > 0 else -1), (1 if dc > 0 else -1)
    t_r = 0.5 / abs(dr) if abs(dr) > 1e-15 else math.inf
    t_c = 0.5 / abs(dc) if abs(dc) > 1e-15 else math.inf
    d_r = 1.0 / abs(dr) if abs(dr) > 1e-15 else math.inf
    d_c = 1.0 / abs(dc) if abs(dc) > 1e-15 else math.inf
    while True:
        if math.isfinite(t_r) and math.isfinite(t_c) and abs(t_r - t_c) <= BEAM_TIE * max(1.0, t_r):
            r, c, t_r, t_c = r + step_r, c + step_c, t_r + d_r, t_c + d_c
        elif t_r < t_c:
            r, t_r = r + step_r, t_r + d_r
        else:
            c, t_c = c + step_c, t_c + d_c
        if abs(r) > height - 1 or abs(c) > width - 1:
            return cells
        cells.append((r, c))


@functools.lru_cache(maxsize=16)
def beam_offsets(height: int, width: int, n_beams: int) -> tuple[np.ndarray, np.ndarray]:
    """(offsets int32[n_beams, L, 2], valid bool[n_beams, L]): the cells each beam j (angle
    j * 360 / n_beams, bearing atan2(dr, dc)) enters from a cell centre, padded; map- and
    position-independent, like the line-of-sight lists."""
    lists = []
    for j in range(n_beams):
        phi = 2.0 * math.pi * j / n_beams
        lists.append(beam_cells(math.sin(phi), math.cos(phi), height, width))
    length = max(1, max(len(x) for x in lists))
    offsets = np.zeros((n_beams, length, 2), np.int32)
    valid = np.zeros((n_beams, length), bool)
    for j, cells in enumerate(lists):
        if cells:
            offsets[j, : len(cells)] = cells
            valid[j, : len(cells)] = True
    offsets.setflags(write=False)
    valid.setflags(write=False)
    return offsets, valid
