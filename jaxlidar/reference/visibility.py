"""Reference visibility: per-cell loops, rational clipping for line of sight, no JAX."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np

FOV_TOLERANCE_RAD = 1e-9


def segment_meets_open_cell(p, q, cell) -> bool:
    """Does the closed segment between cell centres p and q meet the open unit square of ``cell``?

    Liang-Barsky clipping in exact rationals: the segment is p + t (q - p), t in [0, 1]; each axis
    gives the open interval of t where the point is strictly inside the square's slab.
    """
    lo, hi = Fraction(-1), Fraction(2)  # open bounds on t; start wider than [0, 1]
    for axis in (0, 1):
        start, delta, centre = p[axis], q[axis] - p[axis], cell[axis]
        if delta == 0:
            if abs(start - centre) >= Fraction(1, 2):
                return False
            continue
        t1 = Fraction(2 * (centre - start) - 1, 2 * delta)
        t2 = Fraction(2 * (centre - start) + 1, 2 * delta)
        lo, hi = max(lo, min(t1, t2)), min(hi, max(t1, t2))
    # (lo, hi) open intersected with the closed [0, 1]
    return lo < hi and lo < 1 and hi > 0


def line_of_sight(grid: np.ndarray, p, q) -> bool:
    """True iff no obstacle cell's interior meets the segment between the centres of p and q."""
    (r0, c0), (r1, c1) = p, q
    for i in range(min(r0, r1), max(r0, r1) + 1):
        for j in range(min(c0, c1), max(c0, c1) + 1):
            if grid[i, j] and segment_meets_open_cell(p, q, (i, j)):
                return False
    return True


def in_fov(p, q, d: int, n_dirs: int, fov_deg: float) -> bool:
    bearing = math.atan2(q[0] - p[0], q[1] - p[1])
    theta = d * 2.0 * math.pi / n_dirs
    diff = (bearing - theta + math.pi) % (2.0 * math.pi) - math.pi
    return abs(diff) <= math.radians(fov_deg) / 2.0 + FOV_TOLERANCE_RAD


def visible_mask(
    grid: np.ndarray,
    pose,
    n_dirs: int = 24,
    fov_deg: float = 70.4,
    max_range=None,
    los_cache=None,
    min_range: float = 0.0,
) -> np.ndarray:
    """bool[H, W]: the visible set of pose (r, c, d), cell by cell.

    ``los_cache`` (a dict) memoises line-of-sight answers across calls on the same grid.
    ``min_range``: cells whose centre is closer than it (the sensor's own included) are not seen.
    """
    grid = np.asarray(grid, bool)
    h, w = grid.shape
    r, c, d = (int(x) for x in pose)
    cache = {} if los_cache is None else los_cache
    out = np.zeros((h, w), bool)
    if grid[r, c]:
        return out
    for i in range(h):
        for j in range(w):
            if grid[i, j]:
                continue
            if (i - r) ** 2 + (j - c) ** 2 < min_range**2 - 1e-9:  # the blind zone (its boundary is seen)
                continue
            if (i, j) == (r, c):
                out[i, j] = True
                continue
            if max_range is not None and (i - r) ** 2 + (j - c) ** 2 > max_range**2:
                continue
            if not in_fov((r, c), (i, j), d, n_dirs, fov_deg):
                continue
            key = (min((r, c), (i, j)), max((r, c), (i, j)))  # line of sight is symmetric
            if key not in cache:
                cache[key] = line_of_sight(grid, (r, c), (i, j))
            out[i, j] = cache[key]
    return out


def visibility_table(
    grid: np.ndarray, n_dirs: int = 24, fov_deg: float = 70.4, max_range=None, min_range: float = 0.0
) -> np.ndarray:
    """bool[H * W * n_dirs, H * W]: every pose's visible set, rows in pose_index order."""
    grid = np.asarray(grid, bool)
    h, w = grid.shape
    cache: dict = {}
    rows = [
        visible_mask(grid, (r, c, d), n_dirs, fov_deg, max_range, cache, min_range).reshape(-1)
        for r in range(h)
        for c in range(w)
        for d in range(n_dirs)
    ]
    return np.stack(rows)


def ray_interval(p, phi: float, cell):
    """(t_in, t_out) of the half-line p + t (sin phi, cos phi), t >= 0, inside the open unit square
    of ``cell`` (rows, columns; Liang-Barsky in float64), or None if it does not enter it along a
    positive length (a corner touch is not an entry)."""
    d = (math.sin(phi), math.cos(phi))
    lo, hi = 0.0, math.inf
    for axis in (0, 1):
        start = p[axis] - cell[axis]
        if abs(d[axis]) < 1e-15:
            if abs(start) >= 0.5:
                return None
            continue
        t1, t2 = (-0.5 - start) / d[axis], (0.5 - start) / d[axis]
        lo, hi = max(lo, min(t1, t2)), min(hi, max(t1, t2))
    return (lo, hi) if hi - lo > 1e-9 * max(1.0, hi) else None


def beam_visible_mask(
    grid: np.ndarray, pose, n_dirs: int, fov_deg: float, step_deg: float, max_range=None, min_range: float = 0.0
) -> np.ndarray:
    """bool[H, W]: the beam model, cell by cell. Beams point every ``step_deg`` degrees (angle
    j * step_deg); heading d uses those within fov/2 (+1e-9 degrees) of d * 360 / n_dirs. A free
    cell is seen if a beam enters it before the beam enters any obstacle, and its centre is within
    [min_range, max_range] of the sensor's; the own cell is seen iff min_range == 0."""
    grid = np.asarray(grid, bool)
    h, w = grid.shape
    r, c, d = (int(x) for x in pose)
    out = np.zeros((h, w), bool)
    if grid[r, c]:
        return out
    n_beams = round(360.0 / step_deg)
    theta = d * 360.0 / n_dirs
    for j in range(n_beams):
        angle = j * 360.0 / n_beams
        if abs((angle - theta + 180.0) % 360.0 - 180.0) > fov_deg / 2.0 + 1e-9:
            continue
        phi = math.radians(angle)
        hits = [
            (iv[0], (i, k))
            for i in range(h)
            for k in range(w)
            if (i, k) != (r, c) and (iv := ray_interval((r, c), phi, (i, k))) is not None
        ]
        block = min((t for t, cell in hits if grid[cell]), default=math.inf)
        for t, cell in hits:
            if t < block and not grid[cell]:
                out[cell] = True
    dist2 = (np.arange(h)[:, None] - r) ** 2 + (np.arange(w)[None, :] - c) ** 2
    out &= dist2 >= min_range**2 - 1e-9
    if max_range is not None:
        out &= dist2 <= max_range**2
    out[r, c] = min_range == 0.0
    return out
