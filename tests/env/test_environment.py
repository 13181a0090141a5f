"""The JAX env stepped beside the plain-Python reference env and the NumPy vector env."""

import dataclasses

import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxlidar.env import EnvConfig, LidarEnv
from jaxlidar.env import reward as rw
from jaxlidar.env.actions import N_ACTIONS
from jaxlidar.maps import paper_map
from jaxlidar.reference import visibility as ref_vis
from jaxlidar.reference.env import ReferenceEnv
from jaxlidar.reference.vector_env import NumpyVectorEnv
from jaxlidar.visibility import SensorConfig
from tests.helpers import random_grid

SENSOR = SensorConfig(n_dirs=8, fov_deg=90.0)
SHAPE = (7, 8)


def make(k, visibility="table", obs_kind="pose"):
    env = LidarEnv(
        EnvConfig(
            height=SHAPE[0],
            width=SHAPE[1],
            n_agents=k,
            sensor=SENSOR,
            episode_len=20,
            visibility=visibility,
            obs_kind=obs_kind,
        )
    )
    return env


def reference_for(env, grid, params):
    cfg = env.config.sensor
    cache = {}
    return ReferenceEnv(
        grid,
        lambda p: ref_vis.visible_mask(grid, p, cfg.n_dirs, cfg.fov_deg, cfg.max_range, cache),
        cfg.n_dirs,
        dataclasses.asdict(params.reward),
        env.config.episode_len,
    )


@pytest.mark.parametrize("k, visibility", [(1, "table"), (3, "table"), (4, "rays"), (5, "table")])
def test_steps_match_reference_env(rng, k, visibility):
    env = make(k, visibility)
    reward = rw.RewardParams(w_prox=0.01)  # exercise Eq. 11 too
    step = jax.jit(env.step)
    for episode in range(2):
        grid = random_grid(rng, SHAPE, 0.25)
        params = env.make_params(grid, reward=reward)
        obs, state = jax.jit(env.reset)(jax.random.key(episode), params)
        ref = reference_for(env, grid, params)
        ref.reset(np.asarray(state.pose))
        assert float(state.coverage) == pytest.approx(ref.coverage, abs=1e-6)
        for t in range(20):
            actions = rng.integers(0, N_ACTIONS, k)
            obs, state, r, term, trunc, info = step(jax.random.key(t), state, jnp.asarray(actions), params)
            poses, r_ref, trunc_ref, info_ref = ref.step(actions)
            np.testing.assert_array_equal(np.asarray(state.pose), np.array(poses))
            assert float(r) == pytest.approx(r_ref, abs=1e-5)
            assert float(info["coverage"]) == pytest.approx(info_ref["coverage"], abs=1e-6)
            assert float(info["overlap"]) == pytest.approx(info_ref["overlap"], abs=1e-6)
            assert int(info["n_invalid"]) == info_ref["n_invalid"]
            assert int(info["n_colliding_pairs"]) == info_ref["n_colliding_pairs"]
            assert bool(trunc) == trunc_ref and not bool(term)


def test_batched_steps_match_numpy_vector_env(rng):
    env = make(4)
    grid = random_grid(rng, SHAPE, 0.2)
    params = env.make_params(grid)
    vec = NumpyVectorEnv(grid, np.asarray(params.table), SENSOR.n_dirs, dataclasses.asdict(params.reward))
    b = 64
    _, state = jax.jit(jax.vmap(env.reset, (0, None)))(jax.random.split(jax.random.key(0), b), params)
    poses, cov = np.asarray(state.pose), np.asarray(state.coverage, np.float64)
    step = jax.jit(jax.vmap(env.step, (None, 0, 0, None)))
    for t in range(10):
        actions = rng.integers(0, N_ACTIONS, (b, 4))
        _, state, r, _, _, info = step(jax.random.key(t), state, jnp.asarray(actions), params)
        poses, cov, ov, r_np = vec.step(poses, cov, actions)
        np.testing.assert_array_equal(np.asarray(state.pose), poses)
        np.testing.assert_allclose(np.asarray(r), r_np, atol=1e-5)
        np.testing.assert_allclose(np.asarray(info["overlap"]), ov, atol=1e-6)


@pytest.mark.parametrize("k", [3, 5])
def test_a_step_s_reward_is_the_same_alone_and_inside_a_batch(k):
    # the mean penalty over agents was a reduction whose order XLA picked by the program around it:
    # on the paper map a few rewards in a hundred of a batched step differed in their last bit
    env = LidarEnv(EnvConfig(n_agents=k))
    params = env.make_params(paper_map(4))
    n = 256  # compared alone, of a batch of 2,048 (the batch shape decided XLA's reduction order)
    _, state = jax.jit(jax.vmap(env.reset, (0, None)))(jax.random.split(jax.random.key(0), 2048), params)
    actions = jax.random.randint(jax.random.key(1), (2048, k), 0, N_ACTIONS)
    batched = np.asarray(jax.jit(jax.vmap(env.step, (None, 0, 0, None)))(jax.random.key(0), state, actions, params)[2])
    alone = jax.jit(env.step)
    got = [
        np.float32(alone(jax.random.key(0), jax.tree.map(lambda x: x[i], state), actions[i], params)[2])
        for i in range(n)
    ]
    np.testing.assert_array_equal(np.array(got).view(np.uint32), batched[:n].view(np.uint32))


def test_invalid_moves_and_collisions_by_hand():
    grid = np.zeros((3, 3), bool)
    grid[1, 2] = True
    env = LidarEnv(EnvConfig(height=3, width=3, n_agents=2, sensor=SENSOR, start="fixed"))
    params = env.make_params(grid, start=np.array([[0, 0, 0], [1, 1, 0]]))
    _, state = env.reset(jax.random.key(0), params)
    # agent 0 moves up (off the grid: invalid), agent 1 moves right into the obstacle: invalid.
    _, s1, r, _, _, info = env.step(None, state, jnp.array([6, 0]), params)
    assert np.asarray(s1.pose).tolist() == [[0, 0, 0], [1, 1, 0]] and int(info["n_invalid"]) == 2
    assert float(r) == pytest.approx(-0.02 + float(rw.band_reward(s1.overlap, params.reward)), abs=1e-6)
    # agent 0 moves down-right onto agent 1: a valid move and a collision for both.
    _, s2, r, _, _, info = env.step(None, s1, jnp.array([1, 10]), params)
    assert np.asarray(s2.pose)[:, :2].tolist() == [[1, 1], [1, 1]] and int(info["n_colliding_pairs"]) == 1
    expected = (
        float(s2.coverage - s1.coverage) - (0.01 + 0.02 + 0.02) / 2 + float(rw.band_reward(s2.overlap, params.reward))
    )
    assert float(r) == pytest.approx(expected, abs=1e-6)
    # rotations wrap around
    _, s3, _, _, _, _ = env.step(None, s2, jnp.array([9, 8]), params)
    assert np.asarray(s3.pose)[:, 2].tolist() == [7, 1]


def test_jit_equals_no_jit_and_vmap_equals_loop(rng):
    env = make(3)
    params = env.make_params(random_grid(rng, SHAPE, 0.2))
    keys = jax.random.split(jax.random.key(1), 4)
    actions = jnp.asarray(rng.integers(0, N_ACTIONS, (4, 3)))
    _, states = jax.jit(jax.vmap(env.reset, (0, None)))(keys, params)
    out_b = jax.jit(jax.vmap(env.step, (0, 0, 0, None)))(keys, states, actions, params)
    for i in range(4):
        with jax.disable_jit():
            _, s = env.reset(keys[i], params)
            out = env.step(keys[i], s, actions[i], params)
        chex.assert_trees_all_close(jax.tree.map(lambda x: x[i], out_b), out, atol=1e-6)


def test_step_compiles_once_and_has_fixed_dtypes(rng):
    env = make(2)

    @jax.jit
    @chex.assert_max_traces(n=1)
    def run(key, params):
        _, state = env.reset(key, params)
        return env.step(key, state, jnp.array([0, 8]), params)

    for seed in range(3):  # new maps and new reward weights: same trace
        params = env.make_params(random_grid(rng, SHAPE, 0.3), reward=rw.RewardParams(w_move=0.01 * seed))
        obs, state, r, term, trunc, info = run(jax.random.key(seed), params)
    assert state.pose.dtype == jnp.int32 and obs.state_index.dtype == jnp.int32
    assert r.dtype == jnp.float32 and state.coverage.dtype == jnp.float32 and trunc.dtype == jnp.bool_
    assert info["n_invalid"].dtype == jnp.int32


def test_reset_distinct_free_cells_deterministic_and_finite(rng):
    env = make(5)
    grid = random_grid(rng, SHAPE, 0.4)
    params = env.make_params(grid)
    reset = jax.jit(env.reset)
    for seed in range(20):
        _, s = reset(jax.random.key(seed), params)
        cells = [tuple(p[:2]) for p in np.asarray(s.pose)]
        assert len(set(cells)) == 5 and not any(grid[c] for c in cells)
        _, s_again = reset(jax.random.key(seed), params)
        np.testing.assert_array_equal(np.asarray(s.pose), np.asarray(s_again.pose))
    keys = jax.random.split(jax.random.key(0), 32)
    _, states = jax.jit(jax.vmap(env.reset, (0, None)))(keys, params)
    acts = jnp.asarray(rng.integers(0, N_ACTIONS, (32, 5)))
    _, _, r, _, _, info = jax.jit(jax.vmap(env.step, (0, 0, 0, None)))(keys, states, acts, params)
    assert np.isfinite(np.asarray(r)).all() and np.isfinite(np.asarray(info["overlap"])).all()


def test_truncation_after_episode_len(rng):
    env = make(1)
    params = env.make_params(random_grid(rng, SHAPE, 0.2))
    _, s = env.reset(jax.random.key(0), params)
    step = jax.jit(env.step)
    for t in range(20):
        _, s, _, _, trunc, _ = step(None, s, jnp.array([10]), params)
        assert bool(trunc) == (t == 19)


def test_rich_observation(rng):
    env = LidarEnv(EnvConfig(height=8, width=8, n_agents=2, sensor=SENSOR, obs_kind="rich", obs_pool=2))
    grid = random_grid(rng, (8, 8), 0.2)
    params = env.make_params(grid)
    obs, s = env.reset(jax.random.key(0), params)
    assert obs.image.shape == (2, 4, 4, 4) and obs.vector.shape == (2, 6)
    np.testing.assert_allclose(np.asarray(obs.image[0, ..., 0]), grid.reshape(4, 2, 4, 2).mean((1, 3)))
    assert float(obs.image[..., 3].sum()) == 2.0  # one-hot own position per agent
    assert float(obs.vector[0, 4]) == pytest.approx(float(s.coverage))
    covered = np.asarray(obs.image[0, ..., 1]).sum() * 4  # team coverage, pooled 2x2
    assert covered == pytest.approx(float(s.coverage) * (~grid).sum())


def test_rich_observation_pools_a_map_its_pool_does_not_divide(rng):
    """7 x 10 cells pooled 3 x 3: the last blocks reach past the map, where the obstacle channel
    counts wall and the coverage channels nothing (hand-padded NumPy means as the reference)."""
    h, w, p = 7, 10, 3
    env = LidarEnv(EnvConfig(height=h, width=w, n_agents=2, sensor=SENSOR, obs_kind="rich", obs_pool=p))
    grid = random_grid(rng, (h, w), 0.2)
    params = env.make_params(grid)
    obs, s = env.reset(jax.random.key(0), params)
    space = env.observation_space(params).spaces["image"]
    assert obs.image.shape == (2, 3, 4, 4) == space.shape and space.contains(obs.image)

    def pooled(cells, outside):
        padded = np.full((9, 12), outside)
        padded[:h, :w] = cells
        return padded.reshape(3, 3, 4, 3).mean((1, 3))

    masks = np.asarray(env.visible_masks(s.pose, params))
    from jaxlidar.visibility.bits import np_unpack_bits

    seen = np_unpack_bits(masks, h * w).reshape(2, h, w)
    np.testing.assert_allclose(np.asarray(obs.image[0, ..., 0]), pooled(grid, True), rtol=1e-6)
    np.testing.assert_allclose(np.asarray(obs.image[0, ..., 1]), pooled(seen.any(0), False), rtol=1e-6)
    np.testing.assert_allclose(np.asarray(obs.image[1, ..., 2]), pooled(seen[1], False), rtol=1e-6)
    r, c = np.asarray(s.pose)[1, :2]
    assert obs.image[1, r // p, c // p, 3] == 1.0 and float(obs.image[1, ..., 3].sum()) == 1.0


def test_bad_inputs():
    with pytest.raises(ValueError, match="n_agents"):
        EnvConfig(n_agents=0)
    with pytest.raises(ValueError, match="obs_kind"):
        EnvConfig(obs_kind="pixels")
    with pytest.raises(ValueError, match=r"obs_pool must be in \[1, 6\]"):
        EnvConfig(height=6, width=4, obs_kind="rich", obs_pool=7)
    env = LidarEnv(EnvConfig(height=3, width=3, n_agents=3, sensor=SENSOR))
    crowded = np.ones((3, 3), bool)
    crowded[0, :2] = False
    with pytest.raises(ValueError, match="n_agents must be in"):
        env.make_params(crowded)
    with pytest.raises(ValueError, match="grid shape"):
        env.make_params(np.zeros((4, 4), bool))
    with pytest.raises(ValueError, match="band_low"):
        env.make_params(np.zeros((3, 3), bool), reward=rw.RewardParams(band_low=0.6, band_high=0.5))
    params = env.make_params(np.zeros((3, 3), bool))
    _, s = env.reset(jax.random.key(0), params)
    with pytest.raises(ValueError, match="actions must be in"):
        env.step(None, s, jnp.array([0, 11, 0]), params)
    with pytest.raises(ValueError, match="actions must have shape"):
        env.step(None, s, jnp.array([0, 1]), params)
    with pytest.raises(ValueError, match="start"):
        env.make_params(np.zeros((3, 3), bool), start=np.array([[0, 0, 0], [0, 1, 0], [5, 0, 0]]))


# ---------------------------------------------------------------- a site's rules: mixed models, mount, target

MODELS = (SensorConfig(n_dirs=8, fov_deg=90.0), SensorConfig(n_dirs=8, fov_deg=360.0, max_range=2.5))


def site_case(rng, k):
    """A random grid, mount and target masks, agents' models, and the mixed-model table in
    jaxlidar.sites's layout (row (cell * M + m) * n_dirs + d), built cell by cell by the
    reference visibility and cut to the target."""
    from jaxlidar.visibility.bits import np_pack_bits

    grid = random_grid(rng, SHAPE, 0.2)
    free = ~grid
    mount = free & (rng.random(SHAPE) < 0.6)
    target = free & (rng.random(SHAPE) < 0.7)
    for mask in (mount, target):  # enough cells to start and to count
        mask[np.unravel_index(np.flatnonzero(free)[: k + 1], SHAPE)] = True
    h, w = SHAPE
    caches = [{} for _ in MODELS]

    def visible(m, pose):
        s = MODELS[m]
        return ref_vis.visible_mask(grid, pose, s.n_dirs, s.fov_deg, s.max_range, caches[m])

    rows = []
    for r in range(h):
        for c in range(w):
            for m in range(len(MODELS)):
                for d in range(8):
                    seen = visible(m, (r, c, d)) & target if free[r, c] else np.zeros(SHAPE, bool)
                    rows.append(np_pack_bits(seen.reshape(-1)))
    agent_model = rng.integers(0, len(MODELS), k)
    return grid, mount, target, agent_model, np.stack(rows), visible


@pytest.mark.parametrize("k", [1, 3])
def test_mixed_models_mount_and_target_match_the_reference_env(rng, k):
    env = LidarEnv(
        EnvConfig(height=SHAPE[0], width=SHAPE[1], n_agents=k, sensor=SENSOR, episode_len=30, n_models=len(MODELS))
    )
    step, reset = jax.jit(env.step), jax.jit(env.reset)
    for episode in range(2):
        grid, mount, target, agent_model, table, visible = site_case(rng, k)
        params = env.make_params(grid, table=table, mount=mount, target=target, agent_model=agent_model)
        obs, state = reset(jax.random.key(episode), params)
        start = np.asarray(state.pose)
        assert mount[start[:, 0], start[:, 1]].all() and len({(r, c) for r, c, _ in start}) == k
        ref = ReferenceEnv(
            grid,
            [lambda p, m=m: visible(m, p) for m in agent_model],
            8,
            dataclasses.asdict(params.reward),
            env.config.episode_len,
            mount=mount,
            target=target,
        )
        ref.reset(start)
        assert float(state.coverage) == pytest.approx(ref.coverage, abs=1e-6)
        n_invalid = 0
        for t in range(30):
            actions = rng.integers(0, N_ACTIONS, k)
            obs, state, r, term, trunc, info = step(jax.random.key(t), state, jnp.asarray(actions), params)
            poses, r_ref, _, info_ref = ref.step(actions)
            np.testing.assert_array_equal(np.asarray(state.pose), np.array(poses))
            assert mount[np.asarray(state.pose)[:, 0], np.asarray(state.pose)[:, 1]].all()
            assert float(r) == pytest.approx(r_ref, abs=1e-5)
            assert float(info["coverage"]) == pytest.approx(info_ref["coverage"], abs=1e-6)
            assert float(info["overlap"]) == pytest.approx(info_ref["overlap"], abs=1e-6)
            assert int(info["n_invalid"]) == info_ref["n_invalid"]
            n_invalid += info_ref["n_invalid"]
        assert n_invalid > 0  # the rules were exercised: some moves hit a wall or left the mount mask


def test_static_greedy_keeps_each_sensors_model_and_the_mount_mask(rng):
    from jaxlidar.learners.greedy import static_greedy
    from jaxlidar.visibility.bits import np_popcount

    k = 3
    env = LidarEnv(EnvConfig(height=SHAPE[0], width=SHAPE[1], n_agents=k, sensor=SENSOR, n_models=len(MODELS)))
    for _ in range(3):
        grid, mount, target, agent_model, table, _ = site_case(rng, k)
        res = static_greedy(
            env, env.make_params(grid, table=table, mount=mount, target=target, agent_model=agent_model)
        )
        # plain greedy: sensor i takes the lowest row of its own model on a mountable cell that adds the most
        covered, want = np.zeros(table.shape[1], np.uint32), []
        for m in agent_model:
            best = max(
                (int(np_popcount(table[row] & ~covered)), -row)
                for row in range(len(table))
                if mount.reshape(-1)[row // 16] and (row // 8) % 2 == m
            )
            row = -best[1]
            covered |= table[row]
            want.append((row // 16 // SHAPE[1], row // 16 % SHAPE[1], row % 8))
        np.testing.assert_array_equal(np.asarray(res.pose), np.array(want))
        assert float(res.coverage) == pytest.approx(int(np_popcount(covered)) / target.sum(), abs=1e-6)


def test_site_rules_are_checked_before_any_compute(rng):
    grid, mount, target, agent_model, table, _ = site_case(rng, 2)
    env = LidarEnv(EnvConfig(height=SHAPE[0], width=SHAPE[1], n_agents=2, sensor=SENSOR, n_models=2))
    good = dict(table=table, mount=mount, target=target, agent_model=agent_model)
    obstacle = np.argwhere(grid)[0]
    cases = [
        (dict(mount=mount | grid), "mount must lie within the free cells"),
        (dict(target=target.astype(int)), "target must be bool"),
        (dict(agent_model=[0, 2]), r"agent_model must be in \[0, 1\]"),
        (dict(agent_model=[0]), r"agent_model must be int\[2\]"),
        (dict(table=None), "a table is required with n_models = 2"),
        (dict(table=table[:-8]), "table must be uint32"),
        (dict(target=~grid & ~target | target & False), "see"),  # the table sees cells the new target leaves out
        (dict(mount=np.zeros(SHAPE, bool)), r"n_agents must be in \[1, 0\] \(the number of mountable cells\)"),
    ]
    off_mount = np.argwhere(~grid & ~mount)
    if len(off_mount):
        cases.append(
            (dict(start=np.array([[*off_mount[0], 0], [*np.argwhere(mount)[0], 0]])), "must lie on mountable cells")
        )
    for change, match in cases:
        with pytest.raises(ValueError, match=match):
            env.make_params(grid, **(good | change))
    with pytest.raises(ValueError, match="n_models > 1 needs a table-backed env"):
        EnvConfig(height=SHAPE[0], width=SHAPE[1], n_agents=2, sensor=SENSOR, n_models=2, visibility="rays")
    params = env.make_params(grid, **good)
    state = env.state_from_pose(np.array([[*np.argwhere(mount)[0], 0], [*np.argwhere(mount)[1], 0]]), params)
    with pytest.raises(ValueError, match="on obstacles"):
        env.step(
            jax.random.key(0),
            state.replace(pose=state.pose.at[0, :2].set(jnp.asarray(obstacle))),
            jnp.zeros(2, jnp.int32),
            params,
        )
