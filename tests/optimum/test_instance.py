"""The reductions' fast paths against plain definitions: first rows, dominance, the CSR build."""

import numpy as np
import pytest
import scipy.sparse as sp

from jaxlidar.optimum.instance import _csr_of_bits, first_of_each_row, strictly_dominated
from jaxlidar.visibility import SensorConfig
from jaxlidar.visibility.bits import np_unpack_bits
from tests.helpers import grid_and_table

SENSOR = SensorConfig(n_dirs=8, fov_deg=90.0)


def test_first_of_each_row_is_what_np_unique_finds(rng):
    for n, w, values in ((1, 1, 2), (50, 3, 2), (400, 7, 3), (300, 2, 2**32 - 1)):
        rows = rng.integers(0, values, size=(n, w), dtype=np.uint64).astype(np.uint32)
        want = np.zeros(n, bool)
        want[np.unique(rows, axis=0, return_index=True)[1]] = True
        np.testing.assert_array_equal(first_of_each_row(rows), want)
    rows = np.zeros((5, 4), np.uint32)  # all equal: only row 0
    np.testing.assert_array_equal(first_of_each_row(rows), [True, False, False, False, False])


@pytest.mark.parametrize("radius", [0, 1, 2])
def test_strictly_dominated_is_its_definition(rng, radius):
    grid, table = grid_and_table(rng, (6, 7), 0.2, SENSOR)
    h, w = grid.shape
    n = SENSOR.n_dirs
    cells = np_unpack_bits(table, grid.size)
    want = np.zeros(len(table), bool)
    for p in range(len(table)):
        r, c, d = p // (w * n), (p // n) % w, p % n
        for dr in range(-radius, radius + 1):
            for dc in range(-radius, radius + 1):
                for dd in (-1, 0, 1):
                    rr, cc = r + dr, c + dc
                    if 0 <= rr < h and 0 <= cc < w:
                        q = (rr * w + cc) * n + (d + dd) % n
                        want[p] |= bool((cells[q] >= cells[p]).all() and cells[q].sum() > cells[p].sum())
    np.testing.assert_array_equal(strictly_dominated(table, grid.shape, n, radius), want)
    assert want.any() or radius == 0


def test_csr_of_bits_is_scipy_s_csr_of_the_dense_rows(rng):
    for n_rows, n_cols in ((1, 1), (9, 7), (9, 8), (5, 13), (30, 100)):
        rows = np.packbits(rng.random((n_rows, n_cols)) < 0.4, axis=1)
        got = _csr_of_bits(rows, n_cols)
        want = sp.csr_matrix(np.unpackbits(rows, axis=1, count=n_cols).astype(bool))
        assert got.shape == want.shape and got.dtype == want.dtype and got.has_canonical_format
        for part in ("indptr", "indices", "data"):
            np.testing.assert_array_equal(getattr(got, part), getattr(want, part))
            assert getattr(got, part).dtype == getattr(want, part).dtype
