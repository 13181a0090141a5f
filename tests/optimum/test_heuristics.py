"""Lazy greedy and 1-swap local search against static greedy, a plain-Python reference and brute force."""

import jax
import numpy as np
import pytest

from jaxlidar.env import EnvConfig, LidarEnv
from jaxlidar.learners.greedy import static_greedy
from jaxlidar.maps import paper_map
from jaxlidar.optimum.heuristics import greedy_completion, lazy_greedy, swap_search
from jaxlidar.reference import greedy as ref
from jaxlidar.visibility import SensorConfig, pose_index
from jaxlidar.visibility.bits import np_unpack_bits
from tests.helpers import random_grid

SENSOR = SensorConfig(n_dirs=8, fov_deg=90.0)


def small(rng, k, shape=(7, 7), density=0.3):
    env = LidarEnv(EnvConfig(height=shape[0], width=shape[1], n_agents=k, sensor=SENSOR))
    params = env.make_params(random_grid(rng, shape, density))
    return env, params, np.asarray(params.table)


@pytest.mark.parametrize("k", [1, 2, 4])
def test_lazy_greedy_picks_what_static_greedy_picks(rng, k):
    for batch in (1, 5, 64):
        env, params, table = small(rng, k)
        rows, covered, evaluations = lazy_greedy(table, k, batch=batch)
        expected = pose_index(
            static_greedy(env, params).pose, env.config.width, SENSOR.n_dirs, height=env.config.height
        )
        assert rows.tolist() == np.asarray(expected).tolist()
        assert covered == int(np.bitwise_count(np.bitwise_or.reduce(table[rows], axis=0)).sum())
        assert len(table) <= evaluations


def test_lazy_greedy_on_a_paper_map_skips_most_evaluations():
    env = LidarEnv(EnvConfig(n_agents=5))
    params = env.make_params(paper_map(4))
    table = np.asarray(params.table)
    rows, _, evaluations = lazy_greedy(table, 5)
    assert rows.tolist() == np.asarray(pose_index(static_greedy(env, params).pose, 60, 24, height=60)).tolist()
    assert evaluations < 0.6 * 5 * len(table)  # plain greedy scores every pose 5 times


@pytest.mark.parametrize("k", [1, 2, 3])
def test_swap_search_matches_reference_and_is_a_local_optimum(rng, k):
    for _ in range(2):
        env, params, table = small(rng, k, (5, 5), 0.25)
        start = rng.choice(len(table), size=k, replace=False)
        res = swap_search(table, start)
        bools = np_unpack_bits(table, 25)
        rows, covered, swaps = ref.swap_search(bools, start.tolist())
        assert np.asarray(res.rows).tolist() == rows
        assert int(res.covered) == covered and int(res.swaps) == swaps and bool(res.local_optimum)
        assert covered >= np.logical_or.reduce(bools[start], axis=0).sum()
        # no single swap helps
        for slot in range(k):
            rest = np.logical_or.reduce(np.delete(bools[rows], slot, axis=0), axis=0) if k > 1 else np.zeros(25, bool)
            assert ((bools | rest).sum(axis=1) <= covered).all()


def test_swap_search_stops_at_max_swaps_and_is_deterministic(rng):
    _, _, table = small(rng, 3)
    a = swap_search(table, [0, 1, 2], max_swaps=1)
    b = swap_search(table, [0, 1, 2], max_swaps=1)
    assert int(a.swaps) <= 1 and jax.tree.all(jax.tree.map(lambda x, y: bool((x == y).all()), a, b))


def test_bad_inputs(rng):
    _, _, table = small(rng, 2)
    with pytest.raises(ValueError, match="k must be"):
        lazy_greedy(table, 0)
    with pytest.raises(ValueError, match="k must be"):
        lazy_greedy(table, len(table) + 1)
    with pytest.raises(ValueError, match="batch"):
        lazy_greedy(table, 2, batch=0)
    with pytest.raises(ValueError, match="rows"):
        swap_search(table, [len(table)])
    with pytest.raises(ValueError, match="max_swaps"):
        swap_search(table, [0], max_swaps=-1)


def test_a_table_on_the_device_is_not_uploaded_again(rng):
    _, _, table = small(rng, 3)
    on_device = jax.device_put(table)
    host = swap_search(table, [0, 1, 2])
    with jax.transfer_guard_host_to_device("disallow"):  # an implicit upload of the table would raise
        dev = swap_search(on_device, [0, 1, 2])
        rows = greedy_completion(table, [0], 3, on_device)
    assert np.asarray(dev.rows).tolist() == np.asarray(host.rows).tolist()
    assert rows == greedy_completion(table, [0], 3)
    with pytest.raises(ValueError, match="uint32"):
        swap_search(on_device.astype(jax.numpy.int32), [0])
