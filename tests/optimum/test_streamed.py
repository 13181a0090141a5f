"""Streamed greedy (jaxlidar.optimum.streamed): its counts are the dense table's, its picks the
dense static greedy's, and its bound a bound, on random maps and chosen positions."""

import itertools

import numpy as np
import pytest

from jaxlidar.optimum import streamed
from jaxlidar.optimum.heuristics import greedy_then_swap, lazy_greedy
from jaxlidar.visibility import SensorConfig, los_sets, memory, visibility_table
from jaxlidar.visibility.bits import np_pack_bits, np_popcount
from tests.helpers import random_grid

CONFIGS = [
    SensorConfig(n_dirs=8, fov_deg=90.0),
    SensorConfig(n_dirs=24, fov_deg=70.4, max_range=4.5, min_range=1.0),
    SensorConfig(n_dirs=36, fov_deg=360.0, max_range=3.0),
]


@pytest.mark.parametrize("cfg", CONFIGS, ids=lambda c: f"{c.n_dirs}dirs-{c.fov_deg}-{c.max_range}")
def test_gains_and_greedy_are_the_dense_table_s(rng, cfg):
    for shape, k in [((7, 9), 3), ((12, 10), 5)]:
        grid = random_grid(rng, shape, 0.25)
        table = np.asarray(visibility_table(grid, cfg))
        free = np.argwhere(~grid)
        target = ~grid & (rng.random(shape) < 0.8)
        chosen = free[np.sort(rng.permutation(len(free))[: max(3, len(free) // 2)])]  # a "mount mask", row-major
        sets = los_sets.build(grid, cfg, chosen, target=target)
        rows = (chosen[:, 0] * shape[1] + chosen[:, 1])[:, None] * cfg.n_dirs + np.arange(
            cfg.n_dirs
        )  # their table rows
        dense = table[rows.reshape(-1)] & np_pack_bits(target.reshape(-1))
        covered = np.bitwise_or.reduce(dense[rng.integers(0, len(dense), 2)], axis=0)
        np.testing.assert_array_equal(streamed.gains(sets, covered).reshape(-1), np_popcount(dense & ~covered))
        for i, d in [(0, 0), (len(chosen) - 1, cfg.n_dirs - 1)]:
            np.testing.assert_array_equal(streamed.pose_set(sets, i, d), dense[i * cfg.n_dirs + d])
        res = streamed.greedy(sets, k)
        picks, cells, _ = lazy_greedy(dense, k)
        assert (res.poses[:, 0] * cfg.n_dirs + res.poses[:, 1]).tolist() == picks.tolist() and res.covered == cells
        # the bound, by hand from the dense rows: min over prefixes of f(A) + the k largest gains
        want = None
        for j in range(k + 1):
            cover = np.bitwise_or.reduce(dense[picks[:j]], axis=0) if j else np.zeros(dense.shape[1], np.uint32)
            value = int(np_popcount(cover).sum()) + int(np.sort(np_popcount(dense & ~cover))[-k:].sum())
            want = value if want is None else min(want, value)
        assert res.bound == want


def test_the_bound_holds_against_brute_force(rng):
    cfg = SensorConfig(n_dirs=4, fov_deg=90.0, max_range=3.0)
    for _ in range(4):
        grid = random_grid(rng, (5, 6), 0.2)
        free = np.argwhere(~grid)
        sets = los_sets.build(grid, cfg, free)
        poses = [pose for pose in itertools.product(range(len(free)), range(4))]
        best = max(
            int(np_popcount(np.bitwise_or.reduce([streamed.pose_set(sets, *p) for p in combo], axis=0)).sum())
            for combo in itertools.combinations(poses, 2)
        )
        res = streamed.greedy(sets, 2)
        assert res.covered <= best <= res.bound


def test_bad_input_is_refused():
    grid = np.zeros((4, 4), bool)
    with pytest.raises(ValueError, match="exact line of sight"):
        los_sets.build(grid, SensorConfig(n_dirs=8, fov_deg=90.0, beam_step_deg=5.0), [[0, 0]])
    with pytest.raises(ValueError, match="positions must lie on the 4 x 4 grid"):
        los_sets.build(grid, SensorConfig(), [[4, 0]])
    with pytest.raises(ValueError, match=r"target must be bool\[4, 4\]"):
        los_sets.build(grid, SensorConfig(), [[0, 0]], target=np.ones((4, 5), bool))
    with pytest.raises(ValueError, match="sets has no position"):
        streamed.greedy(los_sets.build(grid, SensorConfig(), np.zeros((0, 2), int)), 1)
    with pytest.raises(ValueError, match=r"k must be in \[1, 24\]"):
        streamed.greedy(los_sets.build(grid, SensorConfig(), [[0, 0]]), 25)
    sets = los_sets.build(grid, SensorConfig(), [[0, 0], [1, 2]])
    zero = np.zeros(1, np.uint32)
    for covered in (
        np.zeros(2, np.uint32),
        np.zeros(1, np.int64),
        np.zeros((1, 1), np.uint32),
    ):  # read unchecked by Numba
        with pytest.raises(ValueError, match=r"covered must be uint32\[1\]"):
            streamed.gains(sets, covered)
    for idx in ([2], [-1], [0.5], [[0]]):
        with pytest.raises(ValueError, match=r"idx must be whole position indices in \[0, 1\]"):
            streamed.gains(sets, zero, idx=idx)
    with pytest.raises(ValueError, match=r"weight must be float64\[16\]"):
        streamed.weighted_gains(sets, np.ones(15))
    with pytest.raises(ValueError, match="the models must share n_dirs"):
        los_sets.build(grid, [SensorConfig(), SensorConfig(n_dirs=8)], [[0, 0]])


def test_several_models_share_a_position_s_set_and_count_as_their_own_tables():
    rng = np.random.default_rng(3)
    grid = rng.random((9, 11)) < 0.15
    cfgs = [
        SensorConfig(n_dirs=40, fov_deg=70.4, max_range=3.5),
        SensorConfig(n_dirs=40, fov_deg=360.0, min_range=1.5),
        SensorConfig(n_dirs=40, fov_deg=10.0),
    ]
    free = np.argwhere(~grid)
    sets = los_sets.build(grid, cfgs, free)
    covered = np_pack_bits(rng.random(grid.size) < 0.3)
    gains = streamed.gains(sets, covered)  # [positions, 3 x 40]
    lam = np.floor(rng.random(grid.size) * 1024) / 1024
    weighted = streamed.weighted_gains(sets, lam)
    cells = np.arange(grid.size)
    for m, cfg in enumerate(cfgs):
        dense = np.asarray(visibility_table(grid, cfg)).reshape(grid.size, cfg.n_dirs, -1)[
            free[:, 0] * grid.shape[1] + free[:, 1]
        ]
        dense &= np_pack_bits(~grid.reshape(-1))
        np.testing.assert_array_equal(gains[:, m * 40 : (m + 1) * 40], np_popcount(dense & ~covered))
        seen = np.unpackbits(dense.view(np.uint8), axis=-1, bitorder="little")[..., : grid.size].astype(bool)
        np.testing.assert_array_equal(weighted[:, m * 40 : (m + 1) * 40], (seen * lam[cells]).sum(axis=-1))


def test_the_runs_do_not_depend_on_the_chunks_or_the_reservation_and_the_budget_stops_the_build(rng, monkeypatch):
    """The sets are each position's line of sight as maximal runs of consecutive cells, whatever
    the chunk of positions swept at once and the runs' first reservation; runs that would pass
    ``max_spans`` stop the build with a ValueError; the estimate from a sample is the exact count
    (plus the margin) where the sample is every position."""
    cfg = SensorConfig(n_dirs=8, fov_deg=90.0)
    grid = random_grid(rng, (13, 11), 0.25)
    positions = np.argwhere(~grid)
    whole = los_sets.build(grid, cfg, positions)
    for i in range(len(positions)):
        # the headings' sets together (90 degrees x 8 cover the circle) are the line of sight
        union = np.bitwise_or.reduce([streamed.pose_set(whole, i, d) for d in range(8)])
        np.testing.assert_array_equal(whole.los(i), union)
        cells = np.flatnonzero(np.unpackbits(union.view(np.uint8), bitorder="little")[: grid.size])
        runs = np.split(cells, np.flatnonzero(np.diff(cells) > 1) + 1) if len(cells) else []  # maximal runs, by hand
        t = slice(whole.start[i], whole.start[i + 1])
        assert whole.span_first[t].tolist() == [int(r[0]) for r in runs] and whole.span_len[t].tolist() == [
            len(r) for r in runs
        ]
        assert whole.in_sight()[i] == len(cells) and not grid.reshape(-1)[cells].any()
    n_spans = int(whole.start[-1])
    monkeypatch.setattr(memory, "LOS_SETS_CHUNK_BYTES", 4 * whole.words * 5)  # 5 positions a chunk, the last one short
    for capacity in (None, 1, n_spans):  # grown from one run, or reserved exactly
        swept = []
        other = los_sets.build(grid, cfg, positions, capacity=capacity, max_spans=n_spans, on_swept=swept.append)
        assert swept == list(range(5, len(positions), 5)) + [len(positions)]  # the progress hook, chunk by chunk
        for field in ("span_first", "span_len", "start"):
            np.testing.assert_array_equal(getattr(other, field), getattr(whole, field))
    with pytest.raises(ValueError, match="outgrow the memory budget"):
        los_sets.build(grid, cfg, positions, max_spans=n_spans - 1)
    monkeypatch.setattr(los_sets, "SAMPLE", len(positions))
    assert los_sets.estimate_spans(grid, cfg, positions) == -(-los_sets.MARGIN_PERCENT * n_spans // 100)


def test_a_run_of_cells_in_sight_that_wraps_to_the_next_row_counts_each_cell_at_its_own_offset():
    """With no walls a corner position sees every cell: one run of all of them, through every row
    end; the pass steps its offsets cell by cell (no division a cell), so weight every cell apart
    and compare each heading's sum with the dense table's row."""
    grid = np.zeros((4, 5), bool)
    cfg = SensorConfig(n_dirs=8, fov_deg=90.0)
    sets = los_sets.build(grid, cfg, np.array([[0, 0], [2, 3]]))
    assert sets.start[1] - sets.start[0] == 1 and sets.span_len[0] == 20  # one run, 20 cells, through 3 row ends
    table = np.asarray(visibility_table(grid, cfg))
    weight = 2.0 ** np.arange(20)  # a sum says which cells it took
    for i, (r, c) in enumerate([(0, 0), (2, 3)]):
        rows = table[(r * 5 + c) * 8 + np.arange(8)]
        bits = np.unpackbits(rows.view(np.uint8), axis=1, bitorder="little")[:, :20]
        np.testing.assert_array_equal(streamed.weighted_gains(sets, weight, [i])[0], bits @ weight)


def test_greedy_and_swap_covers_what_the_table_s_greedy_then_swap_does(rng):
    """The same picks, ties and swaps as the table's (K 1-4 on random maps), and max_swaps=0 is
    greedy alone."""
    cfg = SensorConfig(n_dirs=8, fov_deg=90.0)
    for trial, k in enumerate([1, 2, 3, 4, 2, 3]):  # one shape: one compile of the table's search
        grid = random_grid(rng, (8, 9), 0.2)
        table = np.asarray(visibility_table(grid, cfg))
        sets = los_sets.build(grid, cfg, np.argwhere(~grid))
        assert streamed.greedy_and_swap(sets, k) == int(greedy_then_swap(table, k).swap.covered), (trial, k)
        assert streamed.greedy_and_swap(sets, k, max_swaps=0) == int(lazy_greedy(table, k)[1]), (trial, k)
