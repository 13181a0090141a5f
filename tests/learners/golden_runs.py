"""The golden setting of test_golden.py (its numbers are pinned there), as runs a test can make,
compiled with the process's XLA flags or with ``compiler_options`` overriding some of them."""

import types

import jax
import numpy as np

from jaxlidar.env import EnvConfig, LidarEnv, stack_maps
from jaxlidar.learners import dqn, iql
from jaxlidar.visibility import SensorConfig

GRID = np.zeros((8, 8), bool)
GRID[2:5, 3:5] = True
GRID[6, 1:4] = True
SENSOR = SensorConfig(n_dirs=8, fov_deg=90.0)
GOLDEN_DQN = dqn.DQNConfig(
    hidden=(8,), total_steps=320, n_envs=4, learning_starts=40, batch_size=8, buffer_size=320, curve_points=2
)
PINNED = {
    "iql": ("train_best_coverage", "final_coverage", "train_curve"),
    "dqn": ("train_best_coverage", "final_coverage", "loss_curve"),
}


def setting():
    """An 8 x 8 map, K = 2, 8 headings of 90 degrees, 20-step episodes, 3 seeds."""
    pose_env = LidarEnv(EnvConfig(height=8, width=8, n_agents=2, sensor=SENSOR, episode_len=20))
    rich_env = LidarEnv(
        EnvConfig(height=8, width=8, n_agents=2, sensor=SENSOR, episode_len=20, obs_kind="rich", obs_pool=2)
    )
    return types.SimpleNamespace(
        grid=GRID,
        keys=jax.random.split(jax.random.key(0), 3),
        pose_env=pose_env,
        rich_env=rich_env,
        params=pose_env.make_params(GRID),
    )


def run_iql(golden, compiler_options=None):
    """IQL, 3 episodes, one run per key (``compiler_options``: XLA options over the process's flags)."""
    train = jax.jit(
        jax.vmap(iql.make_train(golden.pose_env, iql.IQLConfig(n_episodes=3)), in_axes=(0, None)),
        compiler_options=compiler_options,
    )
    return train(golden.keys, golden.params)


def run_dqn(golden, compiler_options=None):
    """DQN (GOLDEN_DQN, fixed start, evaluated after training), one run per key."""
    maps, _ = stack_maps([golden.rich_env.make_params(golden.grid)])
    train = jax.jit(
        jax.vmap(dqn.make_train(golden.rich_env, GOLDEN_DQN), in_axes=(0, None)), compiler_options=compiler_options
    )
    return train(golden.keys, maps)
