"""DQN: learns on a tiny map, frozen evaluation, determinism, config checks."""

import jax
import numpy as np
import pytest

from jaxlidar.env import EnvConfig, LidarEnv, stack_maps
from jaxlidar.env.actions import N_ACTIONS
from jaxlidar.learners.dqn import DQNConfig, evaluate, init_net_params, make_train
from jaxlidar.visibility import SensorConfig

SENSOR = SensorConfig(n_dirs=8, fov_deg=90.0)
GRID = np.zeros((8, 8), bool)
GRID[2:5, 3:5] = True


def tiny_env(k=1, episode_len=40):
    return LidarEnv(
        EnvConfig(height=8, width=8, n_agents=k, sensor=SENSOR, episode_len=episode_len, obs_kind="rich", obs_pool=2)
    )


SMALL = DQNConfig(
    hidden=(32,),
    total_steps=8_000,
    n_envs=4,
    learning_starts=200,
    train_every=1,
    target_every=50,
    batch_size=32,
    buffer_size=4_000,
    lr=2e-3,
    gamma=0.9,
    eps_fraction=0.3,
    curve_points=10,
)


def random_policy_coverage(env, params, keys, steps):
    def run(key):
        k_start, _, k_eval = jax.random.split(key, 3)
        state = env.state_from_pose(env.sample_start(k_start, params), params, 0)

        def step(state, k):
            a = jax.random.randint(k, (env.config.n_agents,), 0, N_ACTIONS)
            _, state, _, _, _, _ = env.step(k, state, a, params)
            return state, None

        state, _ = jax.lax.scan(step, state, jax.random.split(k_eval, steps))
        return state.coverage

    return np.asarray(jax.jit(jax.vmap(run))(keys))


@pytest.mark.e2e
def test_short_training_beats_a_random_policy():
    env = tiny_env()
    params = env.make_params(GRID)
    maps, _ = stack_maps([params])
    keys = jax.random.split(jax.random.key(0), 6)
    res = jax.jit(jax.vmap(make_train(env, SMALL), in_axes=(0, None)))(keys, maps)
    learned = np.asarray(res.final_coverage)
    rand = random_policy_coverage(env, params, keys, 40)
    assert learned.mean() > rand.mean() + 0.15, (learned, rand)
    assert np.isfinite(np.asarray(res.loss_curve)[:, 1:]).all()


def test_frozen_evaluation_leaves_parameters_unchanged_and_is_deterministic():
    env = tiny_env(k=2)
    params = env.make_params(GRID)
    net = init_net_params(env, SMALL, jax.random.key(1))
    before = jax.tree.map(np.asarray, net)
    start = env.sample_start(jax.random.key(2), params)
    ev = jax.jit(lambda n, k: evaluate(env, SMALL, n, params, start, k))
    a, b = ev(net, jax.random.key(3)), ev(net, jax.random.key(3))
    jax.tree.map(np.testing.assert_array_equal, before, jax.tree.map(np.asarray, net))
    jax.tree.map(np.testing.assert_array_equal, before, jax.tree.map(np.asarray, a.net_params))
    assert float(a.best_coverage) == float(b.best_coverage) and float(a.final_coverage) == float(b.final_coverage)


def test_bad_config_and_env():
    with pytest.raises(ValueError, match="lr"):
        DQNConfig(lr=0.0)
    with pytest.raises(ValueError, match="train_start"):
        DQNConfig(train_start="middle")
    with pytest.raises(ValueError, match="buffer_size"):
        DQNConfig(n_envs=8, buffer_size=4)
    with pytest.raises(ValueError, match="obs_kind='rich'"):
        make_train(LidarEnv(EnvConfig(height=8, width=8, n_agents=1, sensor=SENSOR)), SMALL)


def test_fixed_start_refuses_several_maps():
    # the default train_start="fixed" would train on map 0 only: refused, with the way out named
    env = tiny_env(k=1, episode_len=20)
    maps, _ = stack_maps([env.make_params(GRID), env.make_params(GRID.T.copy())])
    cfg = DQNConfig(
        hidden=(8,), total_steps=160, n_envs=2, learning_starts=20, batch_size=8, buffer_size=160, curve_points=2
    )
    with pytest.raises(ValueError, match='train_start="random"'):
        make_train(env, cfg)(jax.random.key(0), maps)


@pytest.mark.e2e
def test_multi_map_training_is_deterministic_and_records_the_best_pose_with_its_map():
    # two maps whose obstacles differ: the recorded best pose, recomputed on the recorded map,
    # must give the recorded coverage (on the other map it would not, for some seed)
    env = tiny_env(k=1, episode_len=10)
    grids = [GRID, np.roll(GRID, 3, axis=1)]
    params = [env.make_params(g) for g in grids]
    maps, _ = stack_maps(params)
    cfg = DQNConfig(
        hidden=(8,),
        total_steps=320,
        n_envs=4,
        learning_starts=40,
        batch_size=8,
        buffer_size=320,
        curve_points=2,
        train_start="random",
    )
    train = jax.jit(jax.vmap(make_train(env, cfg, evaluate_after=False), in_axes=(0, None)))
    keys = jax.random.split(jax.random.key(7), 6)
    res, again = train(keys, maps), train(keys, maps)
    jax.tree.map(np.testing.assert_array_equal, res, again)  # the same keys: the same networks and records
    first = np.asarray(jax.tree.leaves(res.net_params)[0])
    assert not np.array_equal(first[0], first[1])  # another key: another network
    mismatch_elsewhere = 0
    coverage_of = jax.jit(lambda pose, p: env.state_from_pose(pose, p).coverage)
    for s in range(6):
        m = int(res.train_best_map[s])
        assert m in (0, 1)
        assert float(coverage_of(res.train_best_pose[s], params[m])) == float(res.train_best_coverage[s])
        other = coverage_of(res.train_best_pose[s], params[1 - m])
        mismatch_elsewhere += float(other) != float(res.train_best_coverage[s])
    assert mismatch_elsewhere > 0  # the map matters, so the test can tell them apart


def test_configs_that_could_never_train_or_sample_are_refused():
    with pytest.raises(ValueError, match=r"batch_size must be <= buffer_size \(64\), got 128"):
        DQNConfig(batch_size=128, buffer_size=64)
    with pytest.raises(ValueError, match=r"learning_starts must be in \[0, 639\], got 640"):
        DQNConfig(total_steps=640, n_envs=4, learning_starts=640, buffer_size=640, curve_points=4)  # would never train
    with pytest.raises(ValueError, match=r"learning_starts must be in \[0, 639\]"):
        DQNConfig(
            total_steps=642, n_envs=4, learning_starts=640, buffer_size=640, curve_points=4
        )  # 160 iterations: steps 0-639
    for bad, match in (
        (dict(hidden=64), "hidden must be a tuple"),
        (dict(double="no"), "double must be True or False"),
    ):
        with pytest.raises(ValueError, match=match):
            DQNConfig(**bad)
    env = LidarEnv(EnvConfig(height=6, width=6, n_agents=1, obs_kind="rich", obs_pool=3))
    with pytest.raises(ValueError, match="config must be a DQNConfig, got dict"):
        make_train(env, {"lr": 1e-3})
