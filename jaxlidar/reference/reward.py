"""Reference coverage, overlap and reward in plain Python floats (paper Eq. 4, 8-11)."""

from __future__ import annotations

import itertools
import math

import numpy as np

EPS = 1e-6


def coverage_overlap(masks, grid) -> tuple[float, float, int, int]:
    """(C, O, covered, multi) of bool masks [K, H, W] on grid bool[H, W] (Eq. 4)."""
    count = np.sum(np.asarray(masks, bool), axis=0) * ~np.asarray(grid, bool)
    covered = int((count >= 1).sum())
    multi = int((count >= 2).sum())
    n_free = int((~np.asarray(grid, bool)).sum())
    return covered / n_free, (multi / covered if covered else 0.0), covered, multi


def band(r, low=0.30, high=0.40, under=0.05, inside=0.10, over=0.10) -> float:
    """Eq. 10 written as in the paper, generalised to centre (low + high) / 2 and width high - low."""
    if r < low:
        return -under * (low - r) / max(low, EPS)
    if r > high:
        return -over * (r - high) / max(1.0 - high, EPS)
    return inside * (1.0 - 2.0 * abs(r - (low + high) / 2.0) / max(high - low, EPS))


def proximity(positions, d_min) -> float:
    """Eq. 11."""
    pairs = list(itertools.combinations(positions, 2))
    if not pairs:
        return 0.0
    return sum(max(0.0, d_min - math.dist(a, b)) for a, b in pairs) / len(pairs)


def team_reward(delta_c, overlap, moved, rotated, invalid, collided, positions, w) -> float:
    """Eq. 8 with the penalty indicators per agent (lists of bools) and weights dict ``w``."""
    k = len(moved)
    pen = (
        sum(
            w["w_move"] * m + w["w_rot"] * r + w["w_invalid"] * i + w["w_collide"] * c
            for m, r, i, c in zip(moved, rotated, invalid, collided)
        )
        / k
    )
    out = delta_c - pen
    if k >= 2:
        out += band(overlap, w["band_low"], w["band_high"], w["band_under"], w["band_in"], w["band_over"])
        out -= w["w_prox"] * proximity(positions, w["d_min"])
    return out
