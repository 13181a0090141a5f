"""Independent Q-learning: the update rule, exploration, and end-to-end behaviour on small maps."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxlidar.env import EnvConfig, LidarEnv
from jaxlidar.learners.greedy import static_greedy
from jaxlidar.learners.iql import IQLConfig, episode_starts, epsilon_schedule, make_train, make_train_on_maps, td_update
from jaxlidar.learners.rollout import epsilon_greedy
from jaxlidar.visibility import SensorConfig
from tests.helpers import random_grid

SENSOR = SensorConfig(n_dirs=8, fov_deg=90.0)


def small(k, episode_len=60):
    return LidarEnv(EnvConfig(height=7, width=7, n_agents=k, sensor=SENSOR, episode_len=episode_len))


def test_td_update_matches_the_formula(rng):
    q = rng.normal(size=(3, 20, 11)).astype(np.float32)
    s, a, s2 = rng.integers(0, 20, 3), rng.integers(0, 11, 3), rng.integers(0, 20, 3)
    r, alpha, gamma = 0.7, 0.1, 0.95
    want = q.copy()
    for i in range(3):
        want[i, s[i], a[i]] = (1 - alpha) * q[i, s[i], a[i]] + alpha * (r + gamma * q[i, s2[i]].max())
    got = td_update(jnp.asarray(q), jnp.asarray(s), jnp.asarray(a), jnp.float32(r), jnp.asarray(s2), alpha, gamma)
    np.testing.assert_allclose(np.asarray(got), want, rtol=1e-6)


def test_epsilon_schedule_endpoints_and_monotone():
    eps = np.asarray(epsilon_schedule(IQLConfig()))
    assert eps[0] == pytest.approx(0.40) and eps[-1] == pytest.approx(0.03) and len(eps) == 50
    assert (np.diff(eps) < 0).all()
    ratios = eps[1:] / eps[:-1]
    assert np.allclose(ratios, ratios[0], rtol=1e-5)  # exponential


def test_epsilon_greedy_breaks_ties_uniformly_and_explores():
    q = jnp.array([[0.0, 1.0, 1.0, 0.5, 1.0, 0, 0, 0, 0, 0, 0]], jnp.float32)
    keys = jax.random.split(jax.random.key(0), 6000)
    greedy = np.asarray(jax.vmap(lambda k: epsilon_greedy(k, q, 0.0))(keys))[:, 0]
    counts = np.bincount(greedy, minlength=11)
    assert set(np.nonzero(counts)[0]) == {1, 2, 4} and counts[[1, 2, 4]].min() > 1800
    explore = np.asarray(jax.vmap(lambda k: epsilon_greedy(k, q, 1.0))(keys))[:, 0]
    assert np.bincount(explore, minlength=11).min() > 400  # every action, about 6000 / 11 each


def test_k1_finds_the_best_single_pose_on_a_small_map(rng):
    env = small(1)
    grid = random_grid(rng, (7, 7), 0.2)
    params = env.make_params(grid)
    best = float(static_greedy(env, params).coverage)  # K = 1: exhaustive optimum
    res = jax.jit(jax.vmap(make_train(env, IQLConfig(n_episodes=40)), in_axes=(0, None)))(
        jax.random.split(jax.random.key(0), 4), params
    )
    assert np.asarray(res.train_best_coverage).max() == pytest.approx(best, abs=1e-6)
    assert np.asarray(res.train_best_coverage).mean() >= best - 0.05
    assert (np.asarray(res.best_coverage) <= best + 1e-6).all()


def test_vmap_over_seeds_and_maps_equals_separate_runs(rng):
    env = small(2, episode_len=20)
    cfg = IQLConfig(n_episodes=3)
    grids = [random_grid(rng, (7, 7), 0.2) for _ in range(2)]
    ps = [env.make_params(g) for g in grids]
    params = jax.tree.map(lambda *x: jnp.stack(x), *ps)
    keys = jnp.stack([jax.random.split(jax.random.key(m), 3) for m in range(2)])
    batched = jax.jit(make_train_on_maps(env, cfg))(keys, params)
    single = jax.jit(make_train(env, cfg))
    for m in range(2):
        for s in range(3):
            one = single(keys[m, s], ps[m])
            for name in ("final_coverage", "best_coverage", "train_best_coverage"):
                assert float(getattr(batched, name)[m, s]) == float(getattr(one, name))
            np.testing.assert_array_equal(np.asarray(batched.train_best_pose[m, s]), np.asarray(one.train_best_pose))


def test_bad_config():
    with pytest.raises(ValueError, match="alpha"):
        IQLConfig(alpha=0.0)
    with pytest.raises(ValueError, match="gamma"):
        IQLConfig(gamma=1.5)
    with pytest.raises(ValueError, match="eps_end"):
        IQLConfig(eps_start=0.1, eps_end=0.2)
    with pytest.raises(ValueError, match="n_episodes"):
        IQLConfig(n_episodes=0)
    with pytest.raises(ValueError, match="n_starts"):
        IQLConfig(n_episodes=4, n_starts=5)
    with pytest.raises(ValueError, match="start_order"):
        IQLConfig(start_order="random")


def test_q_tables_over_the_memory_budget_are_refused_before_anything_is_traced():
    """A 1000 x 1000 runs-backed env (only its config: nothing is built) with K = 8: 7.87 GiB of
    Q-tables a copy, three copies a run, over an 8 GiB budget; the paper map's 4 sensors (14.5 MiB
    a copy: 4 x 86,400 states x 11 actions x 4 bytes) fit 44 MiB, not 43."""
    from jaxlidar.visibility import memory_budget

    big = LidarEnv(EnvConfig(height=1000, width=1000, n_agents=8, visibility="runs"))
    with (
        memory_budget(8 * 2**30),
        pytest.raises(ValueError, match=r"7\.87 GiB a copy .* 3 copies a run, over the memory budget of 8\.00 GiB"),
    ):
        make_train(big)
    paper = LidarEnv(EnvConfig(n_agents=4))
    with memory_budget(43 * 2**20), pytest.raises(ValueError, match="3 copies a run, over the memory budget"):
        make_train(paper)
    with memory_budget(44 * 2**20):
        assert callable(make_train(paper))


def test_episode_starts_blocks_and_cycle():
    assert episode_starts(IQLConfig(n_episodes=6, n_starts=3)).tolist() == [0, 0, 1, 1, 2, 2]
    assert episode_starts(IQLConfig(n_episodes=6, n_starts=3, start_order="cycle")).tolist() == [0, 1, 2, 0, 1, 2]
    assert episode_starts(IQLConfig(n_episodes=5)).tolist() == [0] * 5


def test_td_update_and_training_do_not_depend_on_the_batch():
    """Regression: XLA fused a product and its add into an FMA in the unbatched program only, so a
    run's Q-table (then its ties, then its result) changed when it was vmapped with others."""
    q = jax.random.normal(jax.random.key(3), (16, 1, 2400, 11))
    s = jax.random.randint(jax.random.key(4), (16, 1), 0, 2400)
    a = jax.random.randint(jax.random.key(5), (16, 1), 0, 11)
    r = jax.random.normal(jax.random.key(6), (16,))
    batched = jax.jit(jax.vmap(lambda q, s, a, r: td_update(q, s, a, r, s, 0.1, 0.95)))(q, s, a, r)
    single = jax.jit(lambda q, s, a, r: td_update(q, s, a, r, s, 0.1, 0.95))
    for i in range(16):
        np.testing.assert_array_equal(np.asarray(single(q[i], s[i], a[i], r[i])), np.asarray(batched[i]))
    grid = np.zeros((10, 10), bool)
    grid[2:4, 5:8] = True
    env = LidarEnv(EnvConfig(height=10, width=10, n_agents=1, episode_len=10))
    params = env.make_params(grid)
    train = make_train(env, IQLConfig(n_episodes=2))
    keys = jax.random.split(jax.random.key(0), 4)
    res = jax.jit(jax.vmap(train, in_axes=(0, None)))(keys, params)
    for i in range(4):
        one = jax.jit(train)(keys[i], params)
        assert float(res.final_coverage[i]) == float(one.final_coverage)
        np.testing.assert_array_equal(np.asarray(res.train_curve[i]), np.asarray(one.train_curve))


def test_same_key_same_result_finite_and_multi_start_changes_training(rng):
    env = small(2, episode_len=15)
    params = env.make_params(random_grid(rng, (7, 7), 0.2))
    one = jax.jit(make_train(env, IQLConfig(n_episodes=4, return_q=True)))
    multi = jax.jit(make_train(env, IQLConfig(n_episodes=4, n_starts=4, return_q=True)))
    a, b, c = one(jax.random.key(5), params), one(jax.random.key(5), params), one(jax.random.key(6), params)
    np.testing.assert_array_equal(np.asarray(a.q), np.asarray(b.q))
    assert not np.array_equal(np.asarray(a.q), np.asarray(c.q))
    assert np.isfinite(np.asarray(a.q)).all() and a.q.shape == (2, 7 * 7 * 8, 11)
    assert np.isfinite(np.asarray(a.train_curve)).all() and a.train_curve.shape == (4,)
    m, m_again = multi(jax.random.key(5), params), multi(jax.random.key(5), params)
    np.testing.assert_array_equal(np.asarray(m.q), np.asarray(m_again.q))
    assert not np.array_equal(np.asarray(m.q), np.asarray(a.q))  # four start poses, not one: another run
    assert np.isfinite(np.asarray(m.q)).all()


def test_unchecked_fields_and_wrong_types_are_refused():
    for bad, match in (
        (dict(unroll=0), "unroll must be >= 1"),
        (dict(return_q="no"), "return_q must be True or False"),
    ):
        with pytest.raises(ValueError, match=match):
            IQLConfig(**bad)
    with pytest.raises(ValueError, match="config must be an IQLConfig, got str"):
        make_train(LidarEnv(EnvConfig(height=4, width=4, n_agents=1)), "fast")
    with pytest.raises(ValueError, match="env must be a LidarEnv, got NoneType"):
        make_train(None, IQLConfig())


def test_a_nan_reward_weight_inside_jit_shows_in_every_float_the_run_returns():
    """replace() skips the weights' check and jit cannot raise: the run's numbers become NaN
    (the coverage it reports used to look normal, 0.486 in the probe)."""
    import dataclasses

    from jaxlidar.learners.greedy import LocalSearchConfig, make_solve

    env = LidarEnv(EnvConfig(height=5, width=5, n_agents=2, sensor=SensorConfig(n_dirs=4, fov_deg=90.0), episode_len=6))
    params = env.make_params(np.zeros((5, 5), bool))
    nan = params.replace(reward=dataclasses.replace(params.reward, w_move=float("nan")))
    train = jax.jit(make_train(env, IQLConfig(n_episodes=2)))
    bad, good = train(jax.random.key(0), nan), train(jax.random.key(0), params)
    assert np.isnan(float(bad.train_best_coverage)) and np.isnan(np.asarray(bad.train_curve)).all()
    assert np.isfinite(float(good.train_best_coverage)) and np.isfinite(np.asarray(good.train_curve)).all()
    np.testing.assert_array_equal(np.asarray(bad.train_best_pose).shape, (2, 3))  # integers are left as they are
    solve = jax.jit(make_solve(env, LocalSearchConfig(max_sweeps=3)))
    assert np.isnan(float(solve(jax.random.key(0), nan).coverage)) and np.isfinite(
        float(solve(jax.random.key(0), params).coverage)
    )
