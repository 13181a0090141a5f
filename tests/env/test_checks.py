"""Nothing silent at the env's entry points: bad params, poses, states, actions and keys raise a
ValueError naming what is wrong (shapes even under jit; values out of jit), and what cannot be
checked inside jit (NaN reward weights) shows in the result instead of vanishing."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxlidar.env import EnvConfig, LidarEnv
from jaxlidar.env import reward as rw
from jaxlidar.visibility import SensorConfig, pose_index

SENSOR = SensorConfig(n_dirs=4, fov_deg=90.0)


def env_and_params(k=2, shape=(6, 6)):
    grid = np.zeros(shape, bool)
    grid[2, 2] = True
    env = LidarEnv(EnvConfig(height=shape[0], width=shape[1], n_agents=k, sensor=SENSOR, episode_len=5))
    return env, env.make_params(grid)


@pytest.mark.parametrize(
    "pose, match",
    [
        ([[100, 100, 100], [0, 0, 0]], r"pose rows must be in \[0, 5\]"),
        ([[-1, 0, 0], [0, 0, 0]], r"pose rows must be in \[0, 5\]"),
        ([[0, 0, 4], [0, 1, 0]], r"pose headings must be in \[0, 3\]"),
        ([[0, 0, 0], [0, 1, 0], [0, 2, 0]], r"pose must have shape \(2, 3\)"),
        ([[2, 2, 0], [0, 1, 0]], "pose must lie on free cells; sensors \\[0\\] are on obstacles"),
        ([[0.5, 0, 0], [0, 1, 0]], "pose must be integers"),
    ],
)
def test_state_from_pose_refuses_bad_poses(pose, match):
    env, params = env_and_params()
    with pytest.raises(ValueError, match=match):
        env.state_from_pose(np.array(pose), params)


def test_a_state_with_poses_off_the_grid_cannot_be_stepped_or_observed():
    env, params = env_and_params()
    _, state = env.reset(jax.random.key(0), params)
    bad = state.replace(pose=jnp.array([[100, 100, 3], [0, 0, 0]], jnp.int32))
    with pytest.raises(ValueError, match="state.pose rows must be in"):
        env.step(None, bad, jnp.array([10, 10]), params)
    with pytest.raises(ValueError, match="state.pose rows must be in"):
        env.observe(bad, params)
    with pytest.raises(ValueError, match="state must be the EnvState"):
        env.step(None, {"pose": state.pose}, jnp.array([10, 10]), params)
    with pytest.raises(ValueError, match="state.t must be a step count"):
        env.step(None, state.replace(t=jnp.int32(-1)), jnp.array([10, 10]), params)


def test_params_of_another_map_size_are_refused_even_under_jit():
    env, _ = env_and_params(shape=(6, 6))
    _, params8 = env_and_params(shape=(8, 8))
    with pytest.raises(ValueError, match=r"params.grid has shape \(8, 8\), but this env is 6 x 6"):
        env.reset(jax.random.key(0), params8)
    with pytest.raises(ValueError, match=r"params.grid has shape \(8, 8\), but this env is 6 x 6"):
        jax.jit(env.reset)(jax.random.key(0), params8)  # shapes are static: checked while tracing
    with pytest.raises(ValueError, match="params must be the EnvParams"):
        env.reset(jax.random.key(0), {"grid": params8.grid})


def test_a_table_that_sees_obstacles_or_padding_is_refused():
    env, params = env_and_params()
    grid = np.asarray(params.grid)
    ones = np.full(params.table.shape, 0xFFFFFFFF, np.uint32)  # "coverage 1.067" before this check
    with pytest.raises(ValueError, match=r"table rows see 1 obstacle cell\(s\) and 28 padding bit\(s\)"):
        env.make_params(grid, table=ones)
    with pytest.raises(ValueError, match="table must be uint32"):
        env.make_params(grid, table=np.asarray(params.table).astype(np.int32))
    env.make_params(grid, table=params.table)  # the env's own table passes


@pytest.mark.parametrize(
    "actions, match",
    [
        (np.array([2.7, 0.0]), "actions must be integers"),
        (np.array([np.nan, 0.0]), "actions must be integers"),
        (np.array([True, False]), "actions must be integers"),
        (np.array([11, 0]), r"actions must be in \[0, 10\]"),
        (np.array([-1, 0]), r"actions must be in \[0, 10\]"),
        (np.array([0, 0, 0]), r"actions must have shape \(2,\)"),
    ],
)
def test_non_integer_or_out_of_range_actions_are_refused(actions, match):
    env, params = env_and_params()
    _, state = env.reset(jax.random.key(0), params)
    with pytest.raises(ValueError, match=match):
        env.step(None, state, actions, params)


def test_keys_and_configs_of_the_wrong_type_are_refused():
    env, params = env_and_params()
    with pytest.raises(ValueError, match=r"key must be a JAX PRNG key \(jax.random.key\(seed\)\), got int"):
        env.reset(0, params)
    with pytest.raises(ValueError, match="key must be a single PRNG key"):
        env.reset(jax.random.split(jax.random.key(0), 3), params)
    env.reset(jax.random.PRNGKey(0), params)  # raw uint32[2] key data is a key too
    with pytest.raises(ValueError, match="config must be an EnvConfig, got str"):
        LidarEnv("x")
    with pytest.raises(ValueError, match="config must be an EnvConfig, got dict"):
        LidarEnv({"height": 6})
    with pytest.raises(ValueError, match="sensor must be a SensorConfig, got dict"):
        EnvConfig(sensor={"n_dirs": 4})
    with pytest.raises(ValueError, match="reward must be a RewardParams, got dict"):
        env.make_params(np.zeros((6, 6), bool), reward={"w_move": 0.01})


def test_nan_reward_weights_are_refused_out_of_jit_and_give_nan_inside():
    env, params = env_and_params(k=1)
    state = env.state_from_pose(np.array([[0, 0, 0]]), params)
    nan_params = params.replace(reward=dataclasses.replace(params.reward, w_move=float("nan")))
    with pytest.raises(ValueError, match="w_move must be finite"):
        env.step(None, state, jnp.array([0]), nan_params)  # replace() skips make_params' check
    _, _, r, _, _, _ = jax.jit(env.step)(None, state, jnp.array([0]), nan_params)  # a valid move pays w_move
    assert np.isnan(float(r))  # the NaN shows (fp.rounded used to turn it into a silent 0)
    _, _, r_ok, _, _, _ = jax.jit(env.step)(None, state, jnp.array([0]), params)
    assert np.isfinite(float(r_ok))


def test_pose_index_refuses_poses_it_would_encode_as_another_pose():
    assert pose_index(np.array([1, 2, 3]), 5, 4, height=3) == (1 * 5 + 2) * 4 + 3
    for bad, what in (([0, 5, 0], "columns"), ([0, 0, 4], "headings"), ([-1, 0, 0], "rows"), ([3, 0, 0], "rows")):
        with pytest.raises(ValueError, match=f"pose {what} must be in"):
            pose_index(np.array(bad), 5, 4, height=3)
    with pytest.raises(ValueError, match="pose columns must be in"):
        pose_index(jnp.array([0, 10**6, 0]), 5, 4, height=3)  # concrete JAX input is checked as well
    assert int(jax.jit(lambda p: pose_index(p, 5, 4, height=3))(jnp.array([0, 1, 2]))) == 6  # traced: not checkable


def test_valid_jax_and_numpy_scalars_are_accepted_as_reward_weights():
    rw.RewardParams(w_move=jnp.float32(0.01)).validate()
    rw.RewardParams(w_move=np.float64(0.01), band_low=np.float32(0.3)).validate()
    env, _ = env_and_params()
    env.make_params(np.zeros((6, 6), bool), reward=rw.RewardParams(w_move=jnp.float32(0.02)))


def test_traced_use_is_not_refused_stacked_maps_keys_and_indices():
    """The checks read values only when concrete: under jit and vmap, with stacked maps, keys
    split inside the program and a traced map index, nothing valid is refused."""
    from jaxlidar.env import select_map, stack_maps

    env, p1 = env_and_params()
    grid2 = np.zeros((6, 6), bool)
    grid2[4, 1] = True
    maps, axes = stack_maps([p1, env.make_params(grid2)])

    @jax.jit
    def run(key, i):
        keys = jax.random.split(key, 3)
        params = select_map(maps, i)
        _, states = jax.vmap(env.reset, (0, None))(keys, params)
        out = jax.vmap(env.step, (0, 0, 0, None))(keys, states, jnp.zeros((3, 2), jnp.int32), params)
        return out[1].coverage

    for i in (0, 1):
        assert np.all(np.asarray(run(jax.random.key(0), i)) > 0)
    _, states = jax.vmap(env.reset, (0, axes))(jax.random.split(jax.random.key(1), 2), maps)
    assert states.pose.shape == (2, 2, 3)
    with pytest.raises(ValueError, match=r"index must be in \[0, 1\], got 2"):
        select_map(maps, 2)  # a concrete index is checked
