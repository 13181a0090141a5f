"""One conformance test for every env variant (pgx's api_test is the model): the spaces are the
truth about what reset and step emit, under jit and vmap, deterministically, compiled once."""

import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxlidar.env import EnvConfig, LidarEnv, spaces
from jaxlidar.visibility import SensorConfig
from tests.helpers import random_grid

SENSOR = SensorConfig(n_dirs=8, fov_deg=90.0)
VARIANTS = {
    "pose-table": dict(obs_kind="pose", visibility="table"),
    "pose-raycast": dict(obs_kind="pose", visibility="rays"),
    "rich-table": dict(obs_kind="rich", visibility="table"),
    "rich-raycast": dict(obs_kind="rich", visibility="rays"),
    "pose-runs": dict(obs_kind="pose", visibility="runs"),
    "rich-runs": dict(obs_kind="rich", visibility="runs"),
}


def _obs_dict(obs) -> dict:
    return {k: v for k, v in vars(obs).items() if v is not None}


def _check_obs(space, obs, batch=None):
    fields = _obs_dict(obs)
    assert set(fields) == set(space.spaces), (set(fields), set(space.spaces))
    for name, sub in space.spaces.items():
        x = np.asarray(fields[name])
        for i in range(1 if batch is None else batch):
            one = x if batch is None else x[i]
            assert sub.contains(one), (name, one.shape, one.dtype, sub)


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_env_conforms_to_its_spaces(rng, variant):
    env = LidarEnv(
        EnvConfig(height=8, width=8, n_agents=3, sensor=SENSOR, episode_len=5, obs_pool=2, **VARIANTS[variant])
    )
    obs_space, act_space = env.observation_space(), env.action_space()
    chex.clear_trace_counter()  # the counter is per function body, shared by the parameters
    assert isinstance(act_space, spaces.Discrete) and act_space.shape == (3,) and act_space.n == 11

    @jax.jit
    @chex.assert_max_traces(n=1)
    def rollout(keys, params):  # vmap over copies; 5 steps of random actions from the action space
        obs0, state = jax.vmap(env.reset, (0, None))(keys, params)

        def body(state, k):
            a = jax.vmap(act_space.sample)(jax.random.split(k, keys.shape[0]))
            out = jax.vmap(env.step, (None, 0, 0, None))(k, state, a, params)
            return out[1], out

        _, outs = jax.lax.scan(body, state, jax.random.split(keys[0], 5))
        return obs0, state, outs

    # a new map: same trace (not for a runs-backed env, whose arrays are as long as its map's runs:
    # one map, so its compile is paid once)
    for m in range(1 if env.config.visibility == "runs" else 2):
        params = env.make_params(random_grid(rng, (8, 8), 0.2))
        keys = jax.random.split(jax.random.key(m), 4)
        obs0, state0, (obs, state, reward, term, trunc, info) = rollout(keys, params)
        _check_obs(obs_space, obs0, batch=4)
        for t in range(5):
            _check_obs(obs_space, jax.tree.map(lambda x: x[t], obs), batch=4)
        assert state.pose.dtype == jnp.int32 and state.coverage.dtype == jnp.float32 and state.t.dtype == jnp.int32
        assert reward.dtype == jnp.float32 and np.isfinite(np.asarray(reward)).all()
        assert term.dtype == jnp.bool_ and trunc.dtype == jnp.bool_
        assert np.asarray(trunc[-1]).all() and not np.asarray(trunc[:-1]).any()  # truncated after episode_len
        assert info["n_invalid"].dtype == jnp.int32 and info["coverage"].dtype == jnp.float32
        # determinism by key: the same keys give the same run, other keys another start
        again = rollout(keys, params)
        chex.assert_trees_all_equal(again[2], (obs, state, reward, term, trunc, info))
        other = rollout(jax.random.split(jax.random.key(99), 4), params)
        assert not np.array_equal(np.asarray(other[1].pose), np.asarray(state0.pose))
    # one unbatched copy, not jitted, also conforms
    obs, _ = env.reset(jax.random.key(5), params)
    _check_obs(obs_space, obs)


@pytest.mark.parametrize("obs_kind", ["pose", "rich"])
def test_pettingzoo_spaces_are_the_env_spaces_per_agent(rng, obs_kind):
    pytest.importorskip("pettingzoo")
    from jaxlidar.wrappers.pettingzoo_env import LidarParallelEnv

    grid = random_grid(rng, (8, 8), 0.2)
    pz = LidarParallelEnv(grid, n_agents=2, episode_len=4, obs_kind=obs_kind, obs_pool=2, sensor=SENSOR)
    own = spaces.per_agent(pz.env.observation_space()).spaces
    obs, _ = pz.reset(seed=1)
    for _ in range(4):
        for agent in pz.possible_agents:
            space = pz.observation_space(agent)
            assert space.contains(obs[agent])
            if obs_kind == "rich":
                for name in ("image", "vector"):
                    assert space[name].shape == own[name].shape and space[name].dtype == own[name].dtype
                    np.testing.assert_array_equal(space[name].low, np.broadcast_to(own[name].low, own[name].shape))
            else:
                np.testing.assert_array_equal(space.nvec, np.asarray(own["pose"].high) + 1)
        assert pz.action_space("lidar_0").n == pz.env.action_space().n
        obs, *_ = pz.step({a: pz.action_space(a).sample() for a in pz.agents})
    again, _ = pz.reset(seed=1)
    first, _ = LidarParallelEnv(grid, n_agents=2, episode_len=4, obs_kind=obs_kind, obs_pool=2, sensor=SENSOR).reset(
        seed=1
    )
    jax.tree.map(np.testing.assert_array_equal, again, first)  # determinism by seed
