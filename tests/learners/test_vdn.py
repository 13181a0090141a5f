"""VDN: the team TD loss by hand, K = 1 is DQN bit for bit, K = 2 couples the agents, vmap vs. loop."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxlidar.env import EnvConfig, LidarEnv, stack_maps
from jaxlidar.learners import dqn, vdn
from jaxlidar.learners.dqn import DQNConfig
from jaxlidar.visibility import SensorConfig

GRID = np.zeros((8, 8), bool)
GRID[2:5, 3:5] = True

# a budget that trains (learning starts at step 100 of 960) and compiles fast
TINY = DQNConfig(
    hidden=(16,),
    total_steps=960,
    n_envs=4,
    learning_starts=100,
    target_every=20,
    batch_size=16,
    buffer_size=480,
    lr=2e-3,
    gamma=0.9,
    curve_points=4,
)


def tiny_env(k=1):
    return LidarEnv(
        EnvConfig(
            height=8,
            width=8,
            n_agents=k,
            sensor=SensorConfig(n_dirs=8, fov_deg=90.0),
            episode_len=40,
            obs_kind="rich",
            obs_pool=2,
        )
    )


def test_team_td_loss_by_hand():
    q_taken = jnp.array([[1.0, 2.0], [0.5, -0.5]])
    q_next = jnp.array([[0.0, 1.0], [2.0, 2.0]])
    reward = jnp.array([1.0, 0.0])
    config = DQNConfig(gamma=0.5, huber_delta=1.0)
    # team: y = r + 0.5 * sum(q_next) = [1.5, 2.0]; Q_tot = [3.0, 0.0]; errors 1.5, -2.0, both past
    # delta, Huber = |e| - 0.5 = 1.0, 1.5; mean 1.25
    assert float(vdn.team_td_loss(config)(q_taken, q_next, reward)) == pytest.approx(1.25, abs=1e-7)
    # each agent the team's error: d loss / d q_taken[b, i] = clip(e_b, -1, 1) / B for both agents
    grad = jax.grad(lambda q: vdn.team_td_loss(config)(q, q_next, reward))(q_taken)
    np.testing.assert_allclose(np.asarray(grad), [[0.5, 0.5], [-0.5, -0.5]], atol=1e-7)
    # the paper's independent learners, for contrast: agent 0 errors 0, -0.5 (Huber 0, 0.125), agent 1
    # errors 0.5, -1.5 (0.125, 1.0): means 0.0625 + 0.5625
    assert float(dqn.independent_td_loss(config)(q_taken, q_next, reward)) == pytest.approx(0.625, abs=1e-7)


def _train(module, k, keys):
    env = tiny_env(k=k)
    maps, _ = stack_maps([env.make_params(GRID)])
    return jax.jit(jax.vmap(module.make_train(env, TINY), in_axes=(0, None)))(keys, maps), env, maps


@pytest.mark.e2e
def test_with_one_sensor_vdn_is_dqn_bit_for_bit():
    keys = jax.random.split(jax.random.key(7), 2)
    ours, _, _ = _train(vdn, 1, keys)
    theirs, _, _ = _train(dqn, 1, keys)
    for a, b in zip(jax.tree.leaves(ours), jax.tree.leaves(theirs)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


@pytest.mark.e2e
def test_two_sensors_learn_from_the_team_error_deterministically_and_vmap_equals_a_loop():
    keys = jnp.stack([jax.random.key(1), jax.random.key(2), jax.random.key(1)])
    res, env, maps = _train(vdn, 2, keys)
    leaves = [np.asarray(x) for x in jax.tree.leaves(res)]
    assert all(np.isfinite(x).all() for x in leaves if x.dtype.kind == "f" and x.ndim < 2)
    for x in leaves:  # the same key twice, the same run
        np.testing.assert_array_equal(x[0], x[2])
    one = jax.jit(vdn.make_train(env, TINY))(keys[1], maps)
    for x, y in zip(leaves, jax.tree.leaves(one)):  # poses and coverages exactly; the networks' matmuls
        if x.dtype.kind == "f":  # may round apart in the last bit per batch shape
            np.testing.assert_allclose(x[1], np.asarray(y), rtol=1e-5, atol=1e-7)
        else:
            np.testing.assert_array_equal(x[1], np.asarray(y))
    np.testing.assert_array_equal(res.best_coverage[1], one.best_coverage)
    np.testing.assert_array_equal(res.train_curve[1], one.train_curve)
    dqn_res, _, _ = _train(dqn, 2, keys[:1])  # the same loop with independent losses trains other networks
    assert not np.array_equal(np.asarray(res.loss_curve[0]), np.asarray(dqn_res.loss_curve[0]))
    assert np.isfinite(np.asarray(res.loss_curve)[:, 1:]).all()  # learning started before the second point


def test_a_td_loss_that_is_not_a_function_is_refused():
    with pytest.raises(ValueError, match="td_loss must be a function"):
        dqn.make_train(tiny_env(), TINY, td_loss="vdn")
