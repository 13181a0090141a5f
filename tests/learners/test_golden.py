"""Golden numbers: IQL bit for bit and DQN to 4 digits, as release 0f81e1f computed them (before
the learners/optimum split). A refactor that changes a learner's numbers fails here."""

import jax
import numpy as np

from jaxlidar.env import EnvConfig, LidarEnv, stack_maps
from jaxlidar.learners import dqn, iql
from jaxlidar.visibility import SensorConfig

GRID = np.zeros((8, 8), bool)
GRID[2:5, 3:5] = True
GRID[6, 1:4] = True
SENSOR = SensorConfig(n_dirs=8, fov_deg=90.0)
KEYS = jax.random.split(jax.random.key(0), 3)

IQL_BEST = ["0x1.0df6b00000000p-1", "0x1.3c82540000000p-1", "0x1.61bed60000000p-1"]
IQL_FINAL = ["0x1.bed61c0000000p-4", "0x1.bed61c0000000p-3", "0x1.3c82540000000p-2"]
IQL_CURVE = ["0x1.1aff120000000p-2", "0x1.138c900000000p-3", "0x1.094f1e0000000p-2", "0x1.403b960000000p-2",
             "0x1.97bcfa0000000p-2", "0x1.f6b0de0000000p-3", "0x1.d0860a0000000p-2", "0x1.02caf20000000p-1",
             "0x1.99999a0000000p-2"]
DQN_BEST = [0.9454545, 0.8545455, 0.8545455]  # 0x1.e4129ep-1, 0x1.b586fap-1
DQN_FINAL = [0.4182, 0.7273, 0.3818]
DQN_LOSS = [0.0893, 0.0439, 0.098, 0.0599, 0.0988, 0.0532]


def _hex(x):
    return [float(v).hex() for v in np.asarray(x).ravel()]


def test_iql_numbers_are_bit_for_bit_those_of_the_previous_release():
    env = LidarEnv(EnvConfig(height=8, width=8, n_agents=2, sensor=SENSOR, episode_len=20))
    res = jax.jit(jax.vmap(iql.make_train(env, iql.IQLConfig(n_episodes=3)), in_axes=(0, None)))(KEYS, env.make_params(GRID))
    assert _hex(res.train_best_coverage) == IQL_BEST
    assert _hex(res.final_coverage) == IQL_FINAL
    assert _hex(res.train_curve) == IQL_CURVE


def test_dqn_numbers_are_those_of_the_previous_release_to_four_digits():
    env = LidarEnv(EnvConfig(height=8, width=8, n_agents=2, sensor=SENSOR, episode_len=20, obs_kind="rich", obs_pool=2))
    maps, _ = stack_maps([env.make_params(GRID)])
    cfg = dqn.DQNConfig(hidden=(8,), total_steps=320, n_envs=4, learning_starts=40, batch_size=8, buffer_size=320, curve_points=2)
    res = jax.jit(jax.vmap(dqn.make_train(env, cfg), in_axes=(0, None)))(KEYS, maps)
    np.testing.assert_allclose(np.asarray(res.train_best_coverage), DQN_BEST, atol=1e-6)
    np.testing.assert_allclose(np.asarray(res.final_coverage), DQN_FINAL, atol=5e-5)
    np.testing.assert_allclose(np.asarray(res.loss_curve).ravel(), DQN_LOSS, atol=5e-5)
