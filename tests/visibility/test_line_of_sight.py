"""The angular-sweep line of sight (jaxlidar.visibility.line_of_sight) against the plain-Python reference
and the JAX table, exactly, on random maps, plus hand-worked cases."""

import numpy as np
import pytest

from jaxlidar.reference import visibility as ref
from jaxlidar.visibility import SensorConfig, line_of_sight, visibility_table
from jaxlidar.visibility.bits import np_unpack_bits
from tests.helpers import random_grid

CONFIGS = [
    SensorConfig(n_dirs=8, fov_deg=90.0),
    SensorConfig(n_dirs=24, fov_deg=70.4, max_range=3.5, min_range=np.sqrt(2.0)),
    SensorConfig(n_dirs=5, fov_deg=360.0, max_range=np.sqrt(5.0)),
    SensorConfig(n_dirs=40, fov_deg=20.0),  # two words of headings
]


def every_cell(shape):
    return np.argwhere(np.ones(shape, bool))


def test_line_of_sight_equals_the_reference_segment_test_on_random_maps(rng):
    for shape in [(6, 7), (9, 4), (1, 8), (8, 8)]:
        for _ in range(4):
            grid = random_grid(rng, shape, density=rng.uniform(0.05, 0.5))
            got = line_of_sight.line_of_sight(grid, every_cell(shape))
            for i, (r, c) in enumerate(every_cell(shape)):
                want = np.array(
                    [
                        [
                            not grid[r, c] and not grid[a, b] and ref.line_of_sight(grid, (r, c), (a, b))
                            for b in range(shape[1])
                        ]
                        for a in range(shape[0])
                    ]
                )
                np.testing.assert_array_equal(got[i], want, err_msg=f"{shape} from {(r, c)}")


@pytest.mark.parametrize("cfg", CONFIGS, ids=lambda c: f"{c.n_dirs}dirs-{c.fov_deg}-{c.max_range}-{c.min_range:g}")
def test_rows_are_the_tables_bit_for_bit(rng, cfg):
    for shape in [(6, 7), (13, 11)]:
        for _ in range(3):
            grid = random_grid(rng, shape, density=rng.uniform(0.1, 0.45))
            np.testing.assert_array_equal(
                line_of_sight.swept_rows(grid, cfg, every_cell(shape)), np.asarray(visibility_table(grid, cfg))
            )
    grid = random_grid(rng, (6, 7), 0.3)  # and the reference's own table, cell by cell
    got = np_unpack_bits(line_of_sight.swept_rows(grid, cfg, every_cell((6, 7))), 42)
    np.testing.assert_array_equal(
        got, ref.visibility_table(grid, cfg.n_dirs, cfg.fov_deg, cfg.max_range, cfg.min_range)
    )


def test_a_large_open_room_with_pillars_equals_the_table(rng):
    """Long sight lines (slopes with large terms) and many merged intervals: 40 x 50 cells."""
    grid = np.zeros((40, 50), bool)
    grid[rng.integers(0, 40, 60), rng.integers(0, 50, 60)] = True
    cfg = SensorConfig(n_dirs=24, fov_deg=70.4)
    positions = every_cell(grid.shape)[rng.permutation(2000)[:150]]
    table = np.asarray(visibility_table(grid, cfg)).reshape(2000, 24, -1)
    np.testing.assert_array_equal(
        line_of_sight.swept_rows(grid, cfg, positions).reshape(150, 24, -1),
        table[positions[:, 0] * 50 + positions[:, 1]],
    )


def test_hand_worked_cases():
    los = line_of_sight.line_of_sight
    g = np.array([[0, 1], [1, 0]], bool)  # obstacles meet the diagonal only at the corner (0.5, 0.5)
    assert los(g, [[0, 0]])[0, 1, 1] and los(g, [[1, 1]])[0, 0, 0]
    g = np.zeros((3, 2), bool)
    g[1, 1] = True  # (0,0)->(2,1) passes (1, 0.5), the edge between (1,0) and (1,1): enters (1,1)'s interior
    assert not los(g, [[0, 0]])[0, 2, 1]
    g = np.zeros((5, 7), bool)
    g[1, 3] = True  # (2,0)->(0,6) passes through the obstacle's centre
    assert not los(g, [[2, 0]])[0, 0, 6]
    g = np.zeros((1, 6), bool)
    g[0, 3] = True  # a corridor: nothing behind the block, and the block itself unseen
    assert los(g, [[0, 0]])[0, 0].tolist() == [True, True, True, False, False, False]
    g = np.zeros((3, 3), bool)
    g[1, 1] = True  # from an obstacle nothing is seen; from a corner the block hides its far side
    assert not los(g, [[1, 1]]).any()
    seen = los(g, [[0, 0]])[0]
    # (2, 2) straight behind; (2, 1) and (1, 2) through the block's edge midpoints (1, 0.5) and (0.5, 1)
    assert seen.tolist() == [[True, True, True], [True, False, False], [True, False, False]]
    # two blocks whose shadows meet at one slope: the ray through the shared corner slope passes
    g = np.zeros((5, 5), bool)
    g[1, 2] = g[2, 1] = True  # corners (1.5, 1.5) both, on the diagonal from (0, 0) through (4, 4)
    assert los(g, [[0, 0]])[0, 4, 4] and ref.line_of_sight(g, (0, 0), (4, 4))
    assert not los(g, [[0, 0]])[0, 3, 4] and not los(g, [[0, 0]])[0, 4, 3]  # just off the diagonal: through a block


def test_positions_off_the_grid_or_not_integers_are_refused():
    grid = np.zeros((4, 4), bool)
    for bad, match in [
        ([[-1, 0]], r"positions must lie on the 4 x 4 grid"),
        ([[0, 4]], "positions must lie on the 4 x 4 grid"),
        ([[0.5, 1]], r"positions must be int\[n, 2\]"),
        ([[1, 2, 3]], r"positions must be int\[n, 2\]"),
    ]:
        for fn in (
            lambda p: line_of_sight.line_of_sight(grid, p),
            lambda p: line_of_sight.swept_rows(grid, SensorConfig(), p),
        ):
            with pytest.raises(ValueError, match=match):
                fn(bad)
