"""Greedy baselines against plain-Python references and brute force."""

import dataclasses
import itertools

import jax
import numpy as np
import pytest

from jaxlidar.env import EnvConfig, LidarEnv
from jaxlidar.env.reward import band_reward, colliding_pairs
from jaxlidar.learners.greedy import LocalSearchConfig, make_solve, make_sweep, one_step_scores, static_greedy
from jaxlidar.maps import paper_map
from jaxlidar.reference import greedy as ref
from jaxlidar.reference import visibility as ref_vis
from jaxlidar.visibility import SensorConfig
from jaxlidar.visibility.bits import np_unpack_bits
from tests.helpers import random_grid

SENSOR = SensorConfig(n_dirs=8, fov_deg=90.0)


def small_env(k, shape=(7, 7)):
    return LidarEnv(EnvConfig(height=shape[0], width=shape[1], n_agents=k, sensor=SENSOR))


def reference_visible(grid):
    """pose -> bool[H, W] by the plain-Python ray caster (cached per pose)."""
    cache = {}
    return lambda p: ref_vis.visible_mask(grid, p, SENSOR.n_dirs, SENSOR.fov_deg, SENSOR.max_range, cache)


def bool_table(params, shape):
    return np_unpack_bits(np.asarray(params.table), shape[0] * shape[1])


@pytest.mark.parametrize("k", [1, 2, 3])
def test_static_greedy_is_argmax_at_every_step(rng, k):
    env = small_env(k)
    for _ in range(3):
        grid = random_grid(rng, (7, 7), 0.3)
        params = env.make_params(grid)
        res = jax.jit(lambda p: static_greedy(env, p))(params)
        table = bool_table(params, (7, 7))
        picks, gains, cov = ref.static_greedy(table, int((~grid).sum()), k)
        pose_idx = [(r * 7 + c) * 8 + d for r, c, d in np.asarray(res.pose)]
        assert pose_idx == picks
        assert float(res.coverage) == pytest.approx(cov, abs=1e-6)


def test_static_greedy_k1_is_the_exhaustive_optimum(rng):
    env = small_env(1)
    grid = random_grid(rng, (7, 7), 0.25)
    params = env.make_params(grid)
    table = bool_table(params, (7, 7))
    assert float(static_greedy(env, params).coverage) == pytest.approx(table.sum(1).max() / (~grid).sum())


def test_static_greedy_k2_never_beats_brute_force(rng):
    env = small_env(2, (5, 5))
    grid = random_grid(rng, (5, 5), 0.2)
    params = env.make_params(grid)
    table = bool_table(params, (5, 5))
    best = max((table[i] | table[j]).sum() for i, j in itertools.combinations(range(len(table)), 2))
    got = float(static_greedy(env, params).coverage) * (~grid).sum()
    assert got <= best + 1e-6 and got >= (1 - 1 / np.e) * best


def env_beside_reference(rng, k, density):
    """(env, grid, params, reward weights as a dict, the reference's visible sets) of a random 7 x 7 map."""
    env = small_env(k)
    grid = random_grid(rng, (7, 7), density)
    params = env.make_params(grid)
    return env, grid, params, dataclasses.asdict(params.reward), reference_visible(grid)


@pytest.mark.parametrize("k", [1, 3])
def test_one_step_scores_match_reference(rng, k):
    env, grid, params, weights, visible = env_beside_reference(rng, k, 0.3)
    scores_fn = jax.jit(lambda s, p: one_step_scores(env, s, 0, p)[0])
    for seed in range(4):
        _, state = env.reset(jax.random.key(seed), params)
        got = np.asarray(scores_fn(state, params))
        want = ref.one_step_scores(grid, visible, [tuple(x) for x in np.asarray(state.pose)], 0, 8, weights)
        np.testing.assert_allclose(got, want, atol=1e-5)


@pytest.mark.parametrize("k", [1, 2, 4])
def test_local_search_matches_reference(rng, k):
    env, grid, params, weights, visible = env_beside_reference(rng, k, 0.25)
    solve = jax.jit(jax.vmap(make_solve(env, LocalSearchConfig(max_sweeps=30)), in_axes=(0, None)))
    keys = jax.random.split(jax.random.key(0), 3)
    res = solve(keys, params)
    for i in range(3):
        start = np.asarray(env.sample_start(jax.random.split(keys[i], 3)[0], params))  # the run's start stream
        np.testing.assert_array_equal(np.asarray(res.start_pose[i]), start)
        poses, sweeps = ref.local_search(grid, visible, start, 8, weights, float(res.tau[i]), 30)
        assert np.asarray(res.pose[i]).tolist() == [list(p) for p in poses]
        assert int(res.sweeps[i]) == sweeps


def test_local_search_never_lowers_its_potential(rng):
    # J_i(a) >= J_i(stay) for the chosen a means Phi = C + band(O) - w_collide * Xi never drops.
    env = small_env(3)
    params = env.make_params(random_grid(rng, (7, 7), 0.3))
    sweep = jax.jit(make_sweep(env, params))
    p = params.reward
    for seed in range(3):
        _, state = env.reset(jax.random.key(seed), params)
        phis = []
        for _ in range(12):
            xi, _ = colliding_pairs(state.pose[:, :2])
            phis.append(float(state.coverage + band_reward(state.overlap, p) - p.w_collide * xi))
            state = sweep(state)
        assert all(b >= a - 1e-6 for a, b in zip(phis, phis[1:])), phis


def test_local_search_stops_at_tau_or_when_nothing_changes(rng):
    env = small_env(2)
    params = env.make_params(random_grid(rng, (7, 7), 0.2))
    solve = jax.jit(jax.vmap(make_solve(env, LocalSearchConfig(max_sweeps=50)), in_axes=(0, None)))
    res = solve(jax.random.split(jax.random.key(0), 8), params)
    sweep = jax.jit(make_sweep(env, params))
    for i in range(8):
        assert int(res.sweeps[i]) < 50
        if float(res.coverage[i]) < float(res.tau[i]):  # not at tau: a further sweep must change nothing
            state = env.state_from_pose(res.pose[i], params, 0)
            np.testing.assert_array_equal(np.asarray(sweep(state).pose), np.asarray(res.pose[i]))


def test_paper_maps_are_calibrated_to_the_paper_figures():
    # Fig. 1: 1 obstacle, 1 LiDAR, best coverage 68.03%; Fig. 2: 4 obstacles, 4 LiDARs, 97.06%.
    env1 = LidarEnv(EnvConfig(n_agents=1))
    c1 = float(static_greedy(env1, env1.make_params(paper_map(1))).coverage)
    env4 = LidarEnv(EnvConfig(n_agents=4))
    c4 = float(static_greedy(env4, env4.make_params(paper_map(4))).coverage)
    assert abs(c1 - 0.6803) < 0.01 and abs(c4 - 0.9706) < 0.01


def test_static_greedy_needs_a_table():
    env = LidarEnv(EnvConfig(height=5, width=5, n_agents=1, sensor=SENSOR, visibility="rays"))
    with pytest.raises(ValueError, match="table-backed"):
        static_greedy(env, env.make_params(np.zeros((5, 5), bool)))
    with pytest.raises(ValueError, match="max_sweeps"):
        LocalSearchConfig(max_sweeps=0)


def test_static_greedy_takes_distinct_legal_poses_when_nothing_is_left_to_add():
    """3 x 3 cells, (0, 0) an obstacle, a 360-degree sensor: the first pose sees every free cell,
    so the second adds nothing. It used to take the lowest row, a pose on the obstacle (0, 0);
    now it takes the lowest allowed pose not taken."""
    from jaxlidar.learners.greedy import static_greedy

    grid = np.zeros((3, 3), bool)
    grid[0, 0] = True
    env = LidarEnv(EnvConfig(height=3, width=3, n_agents=2, sensor=SensorConfig(n_dirs=4, fov_deg=360.0)))
    res = static_greedy(env, env.make_params(grid))
    pose = np.asarray(res.pose)
    assert float(res.coverage) == 1.0 and not grid[pose[:, 0], pose[:, 1]].any()
    assert pose.tolist() == [[0, 1, 0], [0, 1, 1]]  # the lowest pose that sees all 8, then the next free pose
