"""Certified max coverage: reductions keep the optimum, the MILP equals brute force, bounds hold."""

import numpy as np
import pytest

from jaxlidar.env import EnvConfig, LidarEnv
from jaxlidar.optimum.certified import max_coverage
from jaxlidar.optimum.heuristics import lazy_greedy
from jaxlidar.optimum.instance import reduce_instance, strictly_dominated
from jaxlidar.visibility import SensorConfig
from jaxlidar.visibility.bits import np_unpack_bits
from tests.helpers import grid_and_table, random_grid

SENSOR = SensorConfig(n_dirs=8, fov_deg=90.0)


def small_map(rng, shape=(6, 6), density=0.2):
    return grid_and_table(rng, shape, density, SENSOR)


def as_u64(table):  # <= 64 cells: one integer bitmask per pose
    t = table.astype(np.uint64)
    return t[:, 0] | (t[:, 1] << np.uint64(32)) if t.shape[1] > 1 else t[:, 0]


def brute_force(table, k):
    """The best covered-cell count over all K-subsets of poses (repeats allowed: they add nothing)."""
    v = np.unique(as_u64(table))
    if k == 1:
        return int(np.bitwise_count(v).max())
    if k == 2:
        return int(np.bitwise_count(v[:, None] | v[None, :]).max())
    return max(int(np.bitwise_count(v[i] | v[:, None] | v[None, :]).max()) for i in range(len(v)))


def test_dominated_poses_are_strict_subsets_of_a_kept_pose(rng):
    grid, table = small_map(rng)
    inst = reduce_instance(table, grid, radius=2)
    bools = np_unpack_bits(table, grid.size)
    kept = bools[inst.poses]
    for p in np.flatnonzero(bools.any(axis=1)):
        assert (kept >= bools[p]).all(axis=1).any(), f"pose {p} has no kept superset"
    dom = strictly_dominated(table, grid.shape, SENSOR.n_dirs, radius=2)
    for p in np.flatnonzero(dom):
        sup = (bools >= bools[p]).all(axis=1) & (bools.sum(axis=1) > bools[p].sum())
        assert sup.any()
    assert inst.weights.sum() == inst.n_free == (~grid).sum()
    assert len(inst.poses) < bools.any(axis=1).sum()


def test_groups_are_cells_with_the_same_kept_poses(rng):
    grid, table = small_map(rng)
    inst = reduce_instance(table, grid)
    cols = np_unpack_bits(table[inst.poses], grid.size)[:, ~grid.reshape(-1)].T  # (cells, P)
    inc = inst.incidence.toarray()
    for g in range(inc.shape[0]):
        assert (cols == inc[g]).all(axis=1).sum() == inst.weights[g]


@pytest.mark.parametrize("k", [1, 2, 3])
def test_optimum_equals_brute_force_and_bounds_hold(rng, k):
    for _ in range(3):
        grid, table = small_map(rng)
        inst = reduce_instance(table, grid)
        res = max_coverage(table, grid, k, inst, time_limit=60.0)
        n_free = int((~grid).sum())
        best = brute_force(table, k)
        assert round(res.coverage * n_free) == best
        assert res.upper_bound * n_free >= best - 1e-9
        assert res.proven_optimal and res.gap == 0.0
        _, greedy_cells, _ = lazy_greedy(table, k)
        assert res.coverage * n_free >= greedy_cells
        # the returned poses really cover that much
        rows = [(r * grid.shape[1] + c) * SENSOR.n_dirs + d for r, c, d in res.pose]
        assert np.logical_or.reduce(np_unpack_bits(table[rows], grid.size), axis=0).sum() == best


def test_bad_inputs(rng):
    grid, table = small_map(rng)
    inst = reduce_instance(table, grid)
    with pytest.raises(ValueError, match="k must be"):
        max_coverage(table, grid, 0, inst)
    with pytest.raises(ValueError, match="time_limit"):
        max_coverage(table, grid, 2, inst, time_limit=0.0)
    with pytest.raises(ValueError, match="table must have shape"):
        reduce_instance(table[:-1], grid)
    with pytest.raises(ValueError, match="radius"):
        reduce_instance(table, grid, radius=-1)


NARROW = SensorConfig(n_dirs=8, fov_deg=45.0, max_range=3.0)  # three sensors cannot see all of 8 x 8


def narrow_map(rng):
    grid = random_grid(rng, (8, 8), 0.15)
    env = LidarEnv(EnvConfig(height=8, width=8, sensor=NARROW))
    return grid, np.asarray(env.make_params(grid).table)


def test_k3_branch_and_bound_equals_brute_force_where_the_heuristic_falls_short(rng):
    engaged = 0
    for _ in range(4):
        grid, table = narrow_map(rng)
        inst = reduce_instance(table, grid)
        res = max_coverage(table, grid, 3, inst, extend_top=0)
        n_free = int((~grid).sum())
        assert round(res.coverage * n_free) == brute_force(table, 3)
        assert res.proven_optimal
        engaged += "exact triples" in res.status
    assert engaged == 4  # no map was fully covered, so every proof came from the branch and bound


def test_heuristic_path_without_milp_is_bounded_and_beats_greedy(rng):
    grid, table = narrow_map(rng)
    inst = reduce_instance(table, grid)
    n_free = int((~grid).sum())
    res = max_coverage(table, grid, 4, inst, milp_max_nonzeros=0, extend_top=4)
    assert res.upper_bound == 1.0 and "trivial bound" in res.status
    assert lazy_greedy(table, 4)[1] <= round(res.coverage * n_free) < n_free
    assert res.gap == pytest.approx(1.0 - res.coverage)
    # and K = 3 with the branch and bound switched off takes the same path
    off = max_coverage(table, grid, 3, inst, milp_max_nonzeros=0, triple_max_poses=0)
    assert "trivial bound" in off.status


@pytest.mark.parametrize(
    "grid",
    [
        np.array([[False]]),  # one free cell: every pose is a duplicate of one
        np.array([[False, True], [True, True]]),
        np.array([[False, False]]),
        np.array([[False, True, False], [False, False, False]]),
    ],
    ids=["one-cell", "one-free-of-four", "1x2", "2x3"],
)
@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_any_k_on_tiny_maps_gives_the_brute_force_optimum_with_k_distinct_free_poses(grid, k):
    cfg = SensorConfig(n_dirs=4, fov_deg=90.0)
    table = np.asarray(
        LidarEnv(EnvConfig(height=grid.shape[0], width=grid.shape[1], n_agents=1, sensor=cfg)).make_params(grid).table
    )
    n_free = int((~grid).sum())
    inst = reduce_instance(table, grid)
    if k > n_free * cfg.n_dirs:
        with pytest.raises(ValueError, match="k must be in"):
            max_coverage(table, grid, k, inst)
        return
    res = max_coverage(table, grid, k, inst)
    assert round(res.coverage * n_free) == brute_force(table, min(k, 3)) and res.proven_optimal
    assert len({tuple(p) for p in res.pose.tolist()}) == k  # K distinct poses
    assert not grid[res.pose[:, 0], res.pose[:, 1]].any()  # all on free cells


def test_inputs_from_another_map_are_refused_not_certified(rng):
    """An instance, pair scan or heuristic from another map of the same shape would bound the wrong
    problem: every one is refused by its recorded digest (the table, or the grid, differing)."""
    from jaxlidar.optimum.certified import best_pairs
    from jaxlidar.optimum.heuristics import greedy_then_swap

    grid, table = small_map(rng, (8, 8), 0.1)
    other_grid, other_table = small_map(rng, (8, 8), 0.3)
    assert not np.array_equal(table, other_table)
    foreign = reduce_instance(other_table, other_grid)
    for k in (1, 2, 3):
        with pytest.raises(ValueError, match="instance was computed from another table or grid"):
            max_coverage(table, grid, k, foreign)
    inst = reduce_instance(table, grid)
    with pytest.raises(ValueError, match="pairs was computed from another"):
        max_coverage(table, grid, 2, inst, pairs=best_pairs(other_table, other_grid, foreign))
    with pytest.raises(ValueError, match="heuristic was computed from another"):
        max_coverage(table, grid, 4, inst, heuristic=greedy_then_swap(other_table, 4))
    with pytest.raises(ValueError, match="heuristic must be greedy_then_swap for k = 3, got one for k = 5"):
        max_coverage(table, grid, 3, inst, heuristic=greedy_then_swap(table, 5))
    with pytest.raises(ValueError, match="instance was computed from another"):
        best_pairs(table, grid, foreign)
    flipped = grid.copy()
    flipped[np.argwhere(~grid)[0][0], np.argwhere(~grid)[0][1]] = True
    with pytest.raises(ValueError, match=r"table rows see 1 obstacle cell\(s\)"):
        max_coverage(table, flipped, 2, inst)  # same table, another grid: the table sees the new obstacle
    with pytest.raises(ValueError, match=r"table rows see \d+ obstacle cell"):
        reduce_instance(other_table, grid)  # another map's table with this grid
    res = max_coverage(
        table, grid, 2, inst, pairs=best_pairs(table, grid, inst), heuristic=greedy_then_swap(table, 2)
    )  # the matching inputs are accepted
    assert res.proven_optimal and round(res.coverage * inst.n_free) == brute_force(table, 2)
