"""The runs-backed env (EnvConfig(visibility="runs")): its visible sets are the table's rows and the
NumPy reference's, bit for bit, and its episodes are the table-backed env's; bad input is refused
before the sweep."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxlidar.env import EnvConfig, LidarEnv, stack_maps
from jaxlidar.reference import visibility as ref_vis
from jaxlidar.visibility import SensorConfig, los_runs, memory, memory_budget, visibility_table
from jaxlidar.visibility.bits import np_pack_bits
from tests.helpers import random_grid

SENSORS = {
    "90deg-8dirs": SensorConfig(n_dirs=8, fov_deg=90.0),
    "270deg-range-min-range": SensorConfig(n_dirs=24, fov_deg=270.0, max_range=4.5, min_range=1.0),
    "paper": SensorConfig(),
}


def site(rng, shape):
    """A random map with random mount and target masks (each a non-empty part of the free cells)."""
    grid = random_grid(rng, shape, 0.25)
    free = ~grid
    mount, target = free & (rng.random(shape) < 0.6), free & (rng.random(shape) < 0.7)
    mount.flat[np.flatnonzero(free)[0]] = target.flat[np.flatnonzero(free)[-1]] = True
    return grid, mount, target


def env_of(shape, cfg, k=1, **config):
    return LidarEnv(EnvConfig(height=shape[0], width=shape[1], n_agents=k, sensor=cfg, visibility="runs", **config))


# rows shorter than a word, one row, rows of 33 cells (words across rows) and of 64 (whole words),
# shared out among the sensors (each shape is a compile)
SHAPES = {
    "90deg-8dirs": [(9, 7), (1, 6), (3, 33)],
    "270deg-range-min-range": [(5, 12), (3, 33)],
    "paper": [(9, 7), (2, 64)],
}


@pytest.mark.parametrize("name", list(SENSORS))
def test_every_pose_s_set_is_the_table_s_row_and_the_reference_s(rng, name):
    cfg = SENSORS[name]
    for shape in SHAPES[name]:
        grid, mount, target = site(rng, shape)
        env = env_of(shape, cfg)
        params = env.make_params(grid, mount=mount, target=target)
        poses = np.array([(r, c, d) for r, c in np.argwhere(mount) for d in range(cfg.n_dirs)], np.int32)
        got = np.asarray(jax.jit(jax.vmap(lambda p: env.visible_masks(p[None], params)[0]))(jnp.asarray(poses)))
        table = np.asarray(visibility_table(grid, cfg)) & np_pack_bits(target.reshape(-1))
        rows = (poses[:, 0] * shape[1] + poses[:, 1]) * cfg.n_dirs + poses[:, 2]
        np.testing.assert_array_equal(got, table[rows])
        cache = {}
        for p in poses[rng.choice(len(poses), min(len(poses), 40), replace=False)]:
            ref = (
                ref_vis.visible_mask(grid, tuple(p), cfg.n_dirs, cfg.fov_deg, cfg.max_range, cache, cfg.min_range)
                & target
            )
            np.testing.assert_array_equal(
                got[(rows == (p[0] * shape[1] + p[1]) * cfg.n_dirs + p[2])][0], np_pack_bits(ref.reshape(-1))
            )
        # no runs for a cell no sensor may stand on
        assert np.all(np.diff(np.asarray(params.los.start))[~mount.reshape(-1)] == 0)


def test_episodes_are_the_table_backed_env_s(rng):
    cfg, shape, k = SENSORS["270deg-range-min-range"], (10, 9), 3
    grid, mount, target = site(rng, shape)
    runs = env_of(shape, cfg, k, obs_kind="rich", obs_pool=3, episode_len=12)
    table = LidarEnv(
        EnvConfig(height=shape[0], width=shape[1], n_agents=k, sensor=cfg, obs_kind="rich", obs_pool=3, episode_len=12)
    )
    p_runs, p_table = (
        runs.make_params(grid, mount=mount, target=target),
        table.make_params(grid, mount=mount, target=target),
    )

    def rollout(env, params, key):
        obs, state = env.reset(key, params)

        def body(state, k):
            obs, state, reward, term, trunc, _ = env.step(
                k, state, jax.random.randint(k, (env.config.n_agents,), 0, 11), params
            )
            return state, (obs, state, reward, term, trunc)

        return obs, jax.lax.scan(body, state, jax.random.split(key, 15))[1]

    for seed in range(2):
        a = jax.jit(lambda key: rollout(runs, p_runs, key))(jax.random.key(seed))
        b = jax.jit(lambda key: rollout(table, p_table, key))(jax.random.key(seed))
        jax.tree.map(np.testing.assert_array_equal, a, b)
        assert np.all(np.isfinite(np.asarray(a[1][2])))


def test_bad_input_is_refused_before_the_sweep(rng):
    cfg, shape = SENSORS["paper"], (8, 8)
    grid, mount, target = site(rng, shape)
    with pytest.raises(ValueError, match="visibility must be one of"):
        EnvConfig(height=8, width=8, n_agents=1, sensor=cfg, visibility="beams")
    with pytest.raises(ValueError, match="visibility 'runs' needs the exact line of sight"):
        EnvConfig(height=8, width=8, n_agents=1, sensor=SensorConfig(beam_step_deg=5.0), visibility="runs")
    with pytest.raises(ValueError, match="visibility must be one of"):
        EnvConfig(height=8, width=8, n_agents=1, sensor=cfg, visibility=1)
    with pytest.raises(ValueError, match="n_models > 1"):
        EnvConfig(height=8, width=8, n_agents=1, sensor=cfg, visibility="runs", n_models=2)
    env = env_of(shape, cfg)
    with memory_budget(4096), pytest.raises(ValueError, match="over the memory budget"):
        env.make_params(grid, mount=mount)
    with pytest.raises(ValueError, match="target must lie within the free cells"):
        env.make_params(grid, target=grid | target)
    params = env.make_params(grid, mount=mount, target=target)
    with pytest.raises(ValueError, match="cannot be stacked"):
        stack_maps([params, env.make_params(grid, mount=mount, target=target)])  # the same map, built twice
    rays = LidarEnv(EnvConfig(height=8, width=8, n_agents=1, sensor=cfg, visibility="rays"))
    with pytest.raises(ValueError, match="params.los must be"):
        rays.state_from_pose(np.array([[*np.argwhere(mount)[0], 0]]), params)
    with pytest.raises(ValueError, match="params.los must be"):
        env.state_from_pose(np.array([[*np.argwhere(mount)[0], 0]]), rays.make_params(grid))
    with pytest.raises(ValueError, match="visibility 'table' or 'runs'"):
        rays.make_params(grid, target=target)


def test_the_budget_counts_the_runs_three_times_over(rng):
    """The plan: the sweep's own memory (memory.los_sets_bytes without runs) plus 24 bytes a run
    (the host's runs, their padded copy, the device's) for the estimated runs (every cell is
    sampled on a small map, so the estimate is the count and the streamed margin, 125%): a budget
    holding 16 bytes a run is refused before the sweep, one holding 30 (24 x 1.25) is enough."""

    cfg = SENSORS["paper"]
    grid, mount, _ = site(rng, (12, 12))
    built = los_runs.build(grid, cfg, mount=mount)
    n_runs = int(built.start[-1])
    base = memory.los_sets_bytes(grid.shape, int(mount.sum()), 0, 1, cfg.n_dirs)
    with memory_budget(base + 16 * n_runs), pytest.raises(ValueError, match="runs-backed env's line-of-sight sets"):
        los_runs.build(grid, cfg, mount=mount)
    with memory_budget(base + 30 * n_runs + 24):
        again = los_runs.build(grid, cfg, mount=mount)
    np.testing.assert_array_equal(np.asarray(again.first), np.asarray(built.first))


def test_copies_of_one_map_s_params_stack_and_step_as_the_map_itself(rng):
    """DQN's training takes a stack of maps: a runs-backed env's params stack with copies of
    themselves, their runs shared (not mapped), and select_map gives the same steps back."""
    from jaxlidar.env import select_map

    cfg, shape = SENSORS["270deg-range-min-range"], (9, 9)
    grid, mount, target = site(rng, shape)
    env = env_of(shape, cfg, 2)
    params = env.make_params(grid, mount=mount, target=target)
    stacked, axes = stack_maps([params, params])
    assert stacked.los is params.los and axes.los is None
    key = jax.random.key(3)
    a = jax.jit(lambda p: env.reset(key, p))(params)
    b = jax.jit(lambda p: env.reset(key, select_map(p, 1)))(stacked)
    jax.tree.map(np.testing.assert_array_equal, a, b)
    both = jax.jit(jax.vmap(lambda p: env.reset(key, p)[1].coverage, in_axes=(axes,)))(stacked)
    np.testing.assert_array_equal(np.asarray(both), [a[1].coverage] * 2)
