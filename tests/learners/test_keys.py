"""A run's key is split in one place: every method starts from the same poses for the same seed."""

import jax
import numpy as np

from jaxlidar.env import EnvConfig, LidarEnv, stack_maps
from jaxlidar.learners import dqn, greedy, iql
from jaxlidar.learners.keys import extra_map_keys, split_run_key
from jaxlidar.visibility import SensorConfig

SENSOR = SensorConfig(n_dirs=8, fov_deg=90.0)
GRID = np.zeros((6, 6), bool)
GRID[2:4, 2:4] = True


def test_greedy_iql_and_dqn_start_from_the_same_poses():
    pose_env = LidarEnv(EnvConfig(height=6, width=6, n_agents=2, sensor=SENSOR, episode_len=4))
    rich_env = LidarEnv(EnvConfig(height=6, width=6, n_agents=2, sensor=SENSOR, episode_len=4, obs_kind="rich", obs_pool=2))
    params = pose_env.make_params(GRID)
    maps, _ = stack_maps([rich_env.make_params(GRID)])
    tiny = dqn.DQNConfig(hidden=(4,), total_steps=16, n_envs=2, learning_starts=4, batch_size=2, buffer_size=16, curve_points=2)
    keys = jax.random.split(jax.random.key(0), 3)
    runs = {
        "greedy": jax.jit(jax.vmap(greedy.make_solve(pose_env, greedy.LocalSearchConfig(max_sweeps=2)), in_axes=(0, None)))(keys, params),
        "iql": jax.jit(jax.vmap(iql.make_train(pose_env, iql.IQLConfig(n_episodes=1)), in_axes=(0, None)))(keys, params),
        "dqn": jax.jit(jax.vmap(dqn.make_train(rich_env, tiny, evaluate_after=False), in_axes=(0, None)))(keys, maps),
    }
    # the start stream is the first of three splits, as IQL has always drawn it (pinned, not derived)
    expected = np.stack([np.asarray(pose_env.sample_start(jax.random.split(k, 3)[0], params)) for k in keys])
    for name, res in runs.items():
        np.testing.assert_array_equal(np.asarray(res.start_pose), expected, err_msg=name)

def test_streams_are_distinct_and_extra_maps_get_their_own():
    keys = split_run_key(jax.random.key(0))
    extra = [extra_map_keys(keys, i) for i in range(3)]
    raw = [keys.start, keys.train, keys.eval] + [k for pair in extra for k in pair]
    data = {tuple(np.asarray(jax.random.key_data(k)).tolist()) for k in raw}
    assert len(data) == len(raw)  # nine different keys: nothing is reused
    # the run's streams are the three splits of its key, in this order (what IQL has always used)
    for got, want in zip((keys.start, keys.train, keys.eval), jax.random.split(jax.random.key(0), 3)):
        np.testing.assert_array_equal(jax.random.key_data(got), jax.random.key_data(want))
