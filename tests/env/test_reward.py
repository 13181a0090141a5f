"""Coverage, overlap and reward against hand-computed values and the plain-Python reference."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxlidar.env import reward as rw
from jaxlidar.reference import reward as ref
from jaxlidar.visibility.bits import np_pack_bits

P = rw.RewardParams()


@pytest.mark.parametrize(
    "r, want",
    [
        (0.0, -0.05),
        (0.15, -0.025),
        (0.30, 0.0),
        (0.325, 0.05),
        (0.35, 0.10),
        (0.375, 0.05),
        (0.40, 0.0),
        (0.70, -0.05),
        (1.0, -0.10),
    ],
)
def test_band_hand_values(r, want):
    assert float(rw.band_reward(jnp.float32(r), P)) == pytest.approx(want, abs=1e-6)
    assert ref.band(r) == pytest.approx(want, abs=1e-12)


def test_band_is_continuous_at_the_band_edges():
    for edge in (0.30, 0.40):
        below = float(rw.band_reward(jnp.float32(edge - 1e-4), P))
        above = float(rw.band_reward(jnp.float32(edge + 1e-4), P))
        assert abs(below - above) < 1e-3
    # The peak is at the band centre.
    rs = jnp.linspace(0, 1, 1001)
    vals = np.asarray(rw.band_reward(rs, P))
    assert rs[int(np.argmax(vals))] == pytest.approx(0.35, abs=1e-3)


def test_band_matches_reference_on_random_ratios_and_bands(rng):
    for _ in range(50):
        lo, hi = sorted(rng.uniform(0, 1, 2))
        p = dataclasses.replace(P, band_low=float(lo), band_high=float(hi))
        for r in rng.uniform(0, 1, 10):
            want = ref.band(r, lo, hi)
            got = float(rw.band_reward(jnp.float32(r), p))
            assert got == pytest.approx(want, abs=2e-5 * max(1.0, 1.0 / max(hi - lo, 1e-3)))


def test_coverage_and_overlap_hand_case():
    # 2x3 grid, one obstacle at (0, 2): 5 free cells.
    grid = np.array([[0, 0, 1], [0, 0, 0]], bool)
    a = np.array([[1, 1, 0], [0, 0, 0]], bool)
    b = np.array([[0, 1, 0], [0, 1, 0]], bool)
    masks = jnp.asarray(np_pack_bits(np.stack([a, b]).reshape(2, -1)))
    covered, multi = rw.coverage_counts(masks)
    assert int(covered) == 3 and int(multi) == 1  # cells (0,0), (0,1), (1,1); (0,1) twice
    c, o = rw.coverage_and_overlap(masks, 5)
    assert float(c) == pytest.approx(3 / 5) and float(o) == pytest.approx(1 / 3)
    assert ref.coverage_overlap([a, b], grid)[:2] == pytest.approx((3 / 5, 1 / 3))


def test_overlap_is_zero_when_nothing_is_covered():
    c, o = rw.coverage_and_overlap(jnp.zeros((3, 2), jnp.uint32), 10)
    assert float(c) == 0.0 and float(o) == 0.0


def test_coverage_counts_match_numpy_on_random_masks(rng):
    for k in range(1, 6):
        bools = rng.random((k, 100)) < 0.4
        covered, multi = rw.coverage_counts(jnp.asarray(np_pack_bits(bools)))
        counts = bools.sum(0)
        assert int(covered) == (counts >= 1).sum() and int(multi) == (counts >= 2).sum()


def test_proximity_penalty_hand_values():
    pos = jnp.array([[0, 0], [3, 4], [0, 20]])
    # pairs: d=5 -> 7, d=20 -> 0, d=sqrt(9+256)~16.28 -> 0; mean over 3 pairs
    assert float(rw.proximity_penalty(pos, 12.0)) == pytest.approx(7 / 3, rel=1e-6)
    assert float(rw.proximity_penalty(pos[:1], 12.0)) == 0.0


def test_colliding_pairs():
    xi, col = rw.colliding_pairs(jnp.array([[1, 1], [1, 1], [2, 2], [1, 1], [0, 0]]))
    assert int(xi) == 3  # three sensors in one cell make three pairs
    assert np.asarray(col).tolist() == [True, True, False, True, False]


@pytest.mark.parametrize("k", [1, 2, 3, 5, 8])
def test_pair_terms_match_brute_force_and_do_not_depend_on_the_batch(rng, k):
    # a 6 x 6 floor, so that random sensors often share a cell and often stand closer than d_min
    pos = rng.integers(0, 6, (256, k, 2)).astype(np.int32)
    d_min = np.float32(3.7)
    xi, collided = jax.jit(jax.vmap(rw.colliding_pairs))(jnp.asarray(pos))
    prox = np.asarray(jax.jit(jax.vmap(lambda p: rw.proximity_penalty(p, d_min)))(jnp.asarray(pos)))
    for b in range(len(pos)):
        pairs = [(i, j) for i in range(k) for j in range(i + 1, k)]
        same = [(i, j) for i, j in pairs if (pos[b, i] == pos[b, j]).all()]
        assert int(xi[b]) == len(same)
        assert np.asarray(collided[b]).tolist() == [any(i in p for p in same) for i in range(k)]
        assert prox[b] == pytest.approx(ref.proximity(pos[b].tolist(), float(d_min)) if k > 1 else 0.0, abs=1e-6)
    # one sensor set at a time, with and without jit: the same float32 bits as inside the batch (a
    # masked K x K sum let XLA pick the summation order by batch shape)
    single = jax.jit(lambda p: rw.proximity_penalty(p, d_min))
    for b in range(0, len(pos), 8):
        assert np.float32(single(jnp.asarray(pos[b]))).view(np.uint32) == prox[b].view(np.uint32)
        assert np.float32(rw.proximity_penalty(jnp.asarray(pos[b]), d_min)).view(np.uint32) == prox[b].view(np.uint32)


def test_team_reward_hand_case():
    # K = 2, one valid move and one rotation, no collision, overlap in the band centre.
    args = dict(
        delta_coverage=jnp.float32(0.05),
        overlap=jnp.float32(0.35),
        moved=jnp.array([True, False]),
        rotated=jnp.array([False, True]),
        invalid=jnp.array([False, False]),
        collided=jnp.array([False, False]),
        positions=jnp.array([[0, 0], [10, 10]]),
    )
    want = 0.05 - (0.01 + 0.003) / 2 + 0.10
    assert float(rw.team_reward(**args, p=P)) == pytest.approx(want, abs=1e-6)
    # w_prox switches the Eq. 11 term on: distance 14.14 > 12, so nothing changes.
    assert float(rw.team_reward(**args, p=dataclasses.replace(P, w_prox=1.0))) == pytest.approx(want, abs=1e-6)
    # K = 1: no band term.
    one = {k: v[:1] if k not in ("delta_coverage", "overlap") else v for k, v in args.items()}
    assert float(rw.team_reward(**one, p=P)) == pytest.approx(0.05 - 0.01, abs=1e-6)


def test_reward_params_vmap_over_band():
    ps = jax.tree.map(
        lambda *x: jnp.stack(x), *[dataclasses.replace(P, band_low=lo, band_high=lo + 0.1) for lo in (0.1, 0.3, 0.5)]
    )
    vals = jax.vmap(rw.band_reward, in_axes=(None, 0))(jnp.float32(0.35), ps)
    assert np.allclose(np.asarray(vals), [ref.band(0.35, lo, lo + 0.1) for lo in (0.1, 0.3, 0.5)], atol=1e-6)


@pytest.mark.parametrize(
    "field, value, match",
    [
        ("band_low", -0.1, "band_low"),
        ("band_high", 1.5, "band_high"),
        ("band_low", 0.5, "band_low must be <= band_high"),
        ("w_move", -1.0, "w_move"),
        ("d_min", float("nan"), "d_min"),
    ],
)
def test_bad_reward_params(field, value, match):
    with pytest.raises(ValueError, match=match):
        dataclasses.replace(P, **{field: value}).validate()


def test_batched_reward_params_are_validated_and_one_run_vmaps_over_them(rng):
    from jaxlidar.env import EnvConfig, LidarEnv, reward_axes
    from jaxlidar.learners import iql
    from jaxlidar.visibility import SensorConfig
    from tests.helpers import random_grid

    env = LidarEnv(
        EnvConfig(height=6, width=6, n_agents=2, sensor=SensorConfig(n_dirs=8, fov_deg=90.0), episode_len=15)
    )
    grid = random_grid(rng, (6, 6), 0.2)
    settings = [rw.RewardParams(band_low=0.0, band_high=0.1), rw.RewardParams(band_low=0.6, band_high=0.7)]
    params = env.make_params(grid, reward=rw.stack(settings))  # batched weights are accepted and checked
    train = iql.make_train(env, iql.IQLConfig(n_episodes=3))
    key = jax.random.key(3)
    both = jax.jit(jax.vmap(train, in_axes=(None, reward_axes(params))))(key, params)
    for i, setting in enumerate(settings):
        alone = jax.jit(train)(key, env.make_params(grid, table=params.table, reward=setting))
        np.testing.assert_array_equal(np.asarray(both.train_curve[i]), np.asarray(alone.train_curve))
        np.testing.assert_array_equal(np.asarray(both.train_best_pose[i]), np.asarray(alone.train_best_pose))
    assert not np.array_equal(np.asarray(both.train_curve[0]), np.asarray(both.train_curve[1]))  # the band mattered
    # every element of a batch is checked, NaN included, and batch shapes must agree
    with pytest.raises(ValueError, match="band_low must be <= band_high"):
        rw.RewardParams(band_low=np.array([0.1, 0.5]), band_high=np.array([0.2, 0.4])).validate()
    with pytest.raises(ValueError, match="w_move must be finite"):
        env.make_params(grid, reward=rw.RewardParams(w_move=np.array([0.01, np.nan])))
    with pytest.raises(ValueError, match="one batch shape"):
        rw.RewardParams(w_move=np.zeros(2), w_rot=np.zeros(3)).validate()
