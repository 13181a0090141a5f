"""Runs shared by several learner tests, computed once per session (each is a compiled program
of several seconds): the golden setting of test_golden.py, whose numbers are pinned there."""

import types

import jax
import numpy as np
import pytest

from jaxlidar.env import EnvConfig, LidarEnv, stack_maps
from jaxlidar.learners import dqn, iql
from jaxlidar.visibility import SensorConfig

GRID = np.zeros((8, 8), bool)
GRID[2:5, 3:5] = True
GRID[6, 1:4] = True
SENSOR = SensorConfig(n_dirs=8, fov_deg=90.0)
GOLDEN_DQN = dqn.DQNConfig(hidden=(8,), total_steps=320, n_envs=4, learning_starts=40, batch_size=8, buffer_size=320, curve_points=2)


@pytest.fixture(scope="session")
def golden():
    """The golden setting: an 8 x 8 map, K = 2, 8 headings of 90 degrees, 20-step episodes, 3 seeds."""
    pose_env = LidarEnv(EnvConfig(height=8, width=8, n_agents=2, sensor=SENSOR, episode_len=20))
    rich_env = LidarEnv(EnvConfig(height=8, width=8, n_agents=2, sensor=SENSOR, episode_len=20, obs_kind="rich", obs_pool=2))
    return types.SimpleNamespace(grid=GRID, keys=jax.random.split(jax.random.key(0), 3), pose_env=pose_env, rich_env=rich_env,
                                 params=pose_env.make_params(GRID))


@pytest.fixture(scope="session")
def golden_iql(golden):
    """IQL, 3 episodes, one run per key."""
    train = jax.jit(jax.vmap(iql.make_train(golden.pose_env, iql.IQLConfig(n_episodes=3)), in_axes=(0, None)))
    return train(golden.keys, golden.params)


@pytest.fixture(scope="session")
def golden_dqn(golden):
    """DQN (GOLDEN_DQN, fixed start, evaluated after training), one run per key."""
    maps, _ = stack_maps([golden.rich_env.make_params(golden.grid)])
    return jax.jit(jax.vmap(dqn.make_train(golden.rich_env, GOLDEN_DQN), in_axes=(0, None)))(golden.keys, maps)
