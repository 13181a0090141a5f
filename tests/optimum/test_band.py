"""Band-constrained max coverage: exact pairs equal brute force, bounds hold, placements are in band."""

import numpy as np
import pytest

from jaxlidar.optimum.band import band_max_coverage, band_swap_search, in_band
from jaxlidar.optimum.certified import max_coverage
from jaxlidar.optimum.instance import reduce_instance
from jaxlidar.visibility import SensorConfig
from jaxlidar.visibility.bits import np_as_u64, np_unpack_bits
from tests.helpers import grid_and_table

SENSOR = SensorConfig(n_dirs=8, fov_deg=60.0, max_range=4.0)
LOW, HIGH = 0.30, 0.40


def small_map(rng, shape=(7, 7)):
    return grid_and_table(rng, shape, 0.15, SENSOR)


def brute_force_band(table, grid, k):
    """Best in-band coverage (cells) over all K-sets (K = 2, 3) of distinct seeing poses, with one
    integer bitmask per pose (<= 64 cells)."""
    assert grid.size <= 64 and k in (2, 3)
    bools = np_unpack_bits(table, grid.size)
    v = (bools[bools.any(axis=1)].astype(np.uint64) << np.arange(grid.size, dtype=np.uint64)).sum(
        axis=1, dtype=np.uint64
    )
    a, b = v[:, None], v[None, :]
    best = 0
    for i in range(len(v) if k == 3 else 1):
        if k == 2:
            cells, multi, valid = (
                np.bitwise_count(a | b),
                np.bitwise_count(a & b),
                np.triu(np.ones((len(v),) * 2, bool), 1),
            )
        else:
            c = v[i]
            cells = np.bitwise_count(a | b | c)
            multi = np.bitwise_count((a & b) | (a & c) | (b & c))
            idx = np.arange(len(v))
            valid = (idx[:, None] > i) & (idx[None, :] > idx[:, None])
        cells, multi = cells.astype(np.int64), multi.astype(np.int64)
        ok = valid & (multi >= LOW * cells) & (multi <= HIGH * cells)
        best = max(best, int(cells[ok].max(initial=0)))
    return best


def solve(table, grid, k):
    inst = reduce_instance(table, grid)
    free = max_coverage(table, grid, k, inst)
    return free, band_max_coverage(table, grid, k, free, LOW, HIGH)


def check_placement(res, table, grid):
    rows = [(r * grid.shape[1] + c) * SENSOR.n_dirs + d for r, c, d in res.pose]
    counts = np_unpack_bits(table[rows], grid.size).sum(axis=0)
    cells, multi = int((counts >= 1).sum()), int((counts >= 2).sum())
    n_free = int((~grid).sum())
    assert cells == round(res.coverage * n_free) and in_band(cells, multi, LOW, HIGH)
    assert res.overlap == pytest.approx(multi / cells)


def test_k2_is_exact(rng):
    for _ in range(3):
        grid, table = small_map(rng)
        free, band = solve(table, grid, 2)
        n_free = int((~grid).sum())
        assert round(band.coverage * n_free) == brute_force_band(table, grid, 2)
        assert band.proven_optimal and "exhaustive" in band.status
        assert band.coverage <= free.coverage
        check_placement(band, table, grid)


def test_k3_is_in_band_and_bounded(rng):
    grid, table = small_map(rng, (6, 6))
    free, band = solve(table, grid, 3)
    n_free = int((~grid).sum())
    exact = brute_force_band(table, grid, 3)
    assert round(band.coverage * n_free) <= exact <= round(band.upper_bound * n_free)
    assert band.upper_bound <= free.upper_bound
    check_placement(band, table, grid)


def test_swap_search_enters_the_band_and_stops_at_a_local_optimum(rng):
    grid, table = small_map(rng)
    t = np_as_u64(table[table.any(axis=1)])
    rows, cells, multi = band_swap_search(t, [0, 1, 2], LOW, HIGH)
    assert in_band(cells, multi, LOW, HIGH)
    again, cells2, _ = band_swap_search(t, rows, LOW, HIGH)
    assert (again == rows).all() and cells2 == cells


def test_bad_inputs(rng):
    grid, table = small_map(rng)
    inst = reduce_instance(table, grid)
    free = max_coverage(table, grid, 2, inst)
    with pytest.raises(ValueError, match="k must be"):
        band_max_coverage(table, grid, 1, free)
    with pytest.raises(ValueError, match="high"):
        band_max_coverage(table, grid, 2, free, 0.4, 0.3)


def test_an_unconstrained_result_of_another_map_or_k_is_refused(rng):
    grid, table = small_map(rng)
    other_grid, other_table = small_map(rng)
    other = max_coverage(other_table, other_grid, 2, reduce_instance(other_table, other_grid))
    with pytest.raises(ValueError, match="unconstrained was computed from another table or grid"):
        band_max_coverage(table, grid, 2, other, LOW, HIGH)
    free3 = max_coverage(table, grid, 3, reduce_instance(table, grid))
    with pytest.raises(ValueError, match="for k = 2, got a placement of 3 poses"):
        band_max_coverage(table, grid, 2, free3, LOW, HIGH)
