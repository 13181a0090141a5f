"""The host geometry (integer row-strip traversal) against brute-force rational clipping."""

import itertools

import numpy as np

from jaxlidar.reference.visibility import in_fov, segment_meets_open_cell
from jaxlidar.visibility import geometry


def test_crossed_cells_match_rational_clipping_for_every_offset():
    for a, b in itertools.product(range(-9, 10), repeat=2):
        fast = set(geometry.crossed_cells(a, b))
        lo_r, hi_r = min(0, a), max(0, a)
        lo_c, hi_c = min(0, b), max(0, b)
        brute = {
            (i, j)
            for i in range(lo_r - 1, hi_r + 2)
            for j in range(lo_c - 1, hi_c + 2)
            if segment_meets_open_cell((0, 0), (a, b), (i, j))
        }
        assert fast == brute, (a, b)


def test_crossed_cells_hand_cases():
    # Diagonal: passes only through shared corners, so just the end cells.
    assert geometry.crossed_cells(3, 3) == [(0, 0), (1, 1), (2, 2), (3, 3)]
    # Through the midpoint of the edge between (1, 0) and (1, 1): enters both.
    assert set(geometry.crossed_cells(2, 1)) == {(0, 0), (1, 0), (1, 1), (2, 1)}
    # Straight lines.
    assert geometry.crossed_cells(0, -3) == [(0, 0), (0, -1), (0, -2), (0, -3)]
    assert geometry.crossed_cells(2, 0) == [(0, 0), (1, 0), (2, 0)]


def test_offset_buckets_cover_every_offset_once():
    n_off, buckets = geometry.offset_geometry(5, 7)
    ids = np.concatenate([b[0] for b in buckets])
    assert n_off == 9 * 13
    assert sorted(ids.tolist()) == list(range(n_off))


def test_heading_masks_match_reference_fov():
    h, w, n_dirs, fov = 4, 5, 8, 90.0
    masks = geometry.heading_masks(h, w, n_dirs, fov, None)
    for dr in range(-(h - 1), h):
        for dc in range(-(w - 1), w):
            for d in range(n_dirs):
                bit = bool((masks[d // 32, dr + h - 1, dc + w - 1] >> d) & 1)
                want = (dr, dc) == (0, 0) or in_fov((0, 0), (dr, dc), d, n_dirs, fov)
                assert bit == want, (dr, dc, d)
