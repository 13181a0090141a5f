"""A run's key is split in one place: every method starts from the same poses for the same seed."""

import jax
import numpy as np

from jaxlidar.learners import greedy
from jaxlidar.learners.keys import extra_map_keys, split_run_key


def test_greedy_iql_and_dqn_start_from_the_same_poses(golden, golden_iql, golden_dqn):
    env, params, keys = golden.pose_env, golden.params, golden.keys
    runs = {
        "greedy": jax.jit(jax.vmap(greedy.make_solve(env, greedy.LocalSearchConfig(max_sweeps=2)), in_axes=(0, None)))(
            keys, params
        ),
        "iql": golden_iql,  # the runs of the golden setting (conftest.py), on the same keys
        "dqn": golden_dqn,
    }
    # the start stream is the first of three splits, as IQL has always drawn it (pinned, not derived)
    expected = np.stack([np.asarray(env.sample_start(jax.random.split(k, 3)[0], params)) for k in keys])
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
