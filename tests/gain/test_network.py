"""The gain network, its training data and its placement: data against the plain-Python ray
caster, the symmetry augmentation against recomputed gains, the network on two map sizes, the
training loop vmapped vs looped and by seed, and placement against static greedy."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxlidar import checkpoint, gain
from jaxlidar.gain import construct
from jaxlidar.optimum.heuristics import lazy_greedy
from jaxlidar.reference import greedy as ref_greedy
from jaxlidar.reference import visibility as ref_vis
from jaxlidar.visibility import SensorConfig, pose_of, visibility_table
from jaxlidar.visibility.bits import np_unpack_bits
from tests.helpers import random_grid

SENSOR = SensorConfig(n_dirs=8, fov_deg=90.0)
TINY = gain.GainNetConfig(widths=(4, 8), n_dirs=8, batch=4, steps=40, log_every=20, lr=3e-3)


def reference_states(grid, n_states, n_random, rng):
    """The states of gain.map_states by the plain-Python caster and table: bool rows, pose
    index order, the first n_random picks drawn as map_states draws them (one integer each over
    the free cells' poses, position-major), then the first largest gain."""
    h, w = grid.shape
    table = ref_vis.visibility_table(grid, SENSOR.n_dirs, SENSOR.fov_deg)
    free_rows = np.flatnonzero(np.repeat(~grid.reshape(-1), SENSOR.n_dirs))  # the free cells' poses, in order
    covered, states = np.zeros(h * w, bool), []
    for j in range(n_states):
        gain = (table & ~covered).sum(axis=1)
        if gain.max() == 0:
            break
        states.append((covered.reshape(h, w).copy(), gain.reshape(h, w, SENSOR.n_dirs)))
        pick = free_rows[int(rng.integers(len(free_rows)))] if j < n_random else int(np.argmax(gain))
        covered |= table[pick]
    return states


@pytest.mark.parametrize("n_random", [0, 2])
def test_states_and_gains_match_the_reference_caster(rng, n_random):
    for shape in [(7, 9), (10, 10)]:
        grid = random_grid(rng, shape, 0.25)
        seed = int(rng.integers(1 << 30))
        covered, gains = gain.map_states(grid, 6, n_random, np.random.default_rng(seed), SENSOR)
        ref = reference_states(grid, 6, n_random, np.random.default_rng(seed))
        assert len(covered) == len(ref) >= 1
        for (c, g), (rc, rg) in zip(zip(covered, gains), ref):
            np.testing.assert_array_equal(c, rc)
            np.testing.assert_array_equal(g, rg)


def test_greedy_states_follow_static_greedy(rng):
    grid = random_grid(rng, (9, 9), 0.2)
    table = ref_vis.visibility_table(grid, SENSOR.n_dirs, SENSOR.fov_deg)
    picks, gains, _ = ref_greedy.static_greedy(table, int((~grid).sum()), 4)
    _, states = gain.map_states(grid, 4, 0, np.random.default_rng(0), SENSOR)
    assert [int(s.max()) for s in states] == gains[: len(states)]
    assert [int(np.argmax(s)) for s in states] == picks[: len(states)]


def test_build_scales_each_state_by_its_largest_gain(rng):
    grids = np.stack([random_grid(rng, (8, 8), 0.2) for _ in range(3)])
    data = gain.build(grids, n_states=3, seed=5, cfg=SENSOR)
    assert data.gains.dtype == np.float16 and data.gains.shape == (len(data), 8, 8, 8)
    np.testing.assert_array_equal(data.gains.reshape(len(data), -1).max(axis=1), 1.0)
    assert (data.gains[data.grids] == 0).all()
    np.testing.assert_array_equal(data.grids, grids[data.map_id])
    again = gain.build(grids, n_states=3, seed=5, cfg=SENSOR)
    np.testing.assert_array_equal(again.gains, data.gains)
    np.testing.assert_array_equal(again.covered, data.covered)


def test_training_maps_mix_the_paper_train_maps_and_rooms():
    from jaxlidar import maps

    grids = gain.training_maps(8, rooms_fraction=0.25)
    assert grids.shape == (8, 60, 60)
    paper = [maps.zero_shot_maps("train", n, 2) for n in gain.TRAIN_OBSTACLES]
    expected_paper = [paper[i % 3][i // 3] for i in range(6)]
    is_paper = [any(np.array_equal(g, p) for p in expected_paper) for g in grids]
    assert sum(is_paper) == 6
    test = [m for n in (1, 2, 4) for m in maps.zero_shot_maps("test", n, 3)]
    assert not any(np.array_equal(g, t) for g in grids for t in test)
    np.testing.assert_array_equal(gain.training_maps(4), grids[:4])


@pytest.mark.parametrize("flips", [(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 1), (0, 1, 1)])
def test_the_symmetry_augmentation_is_exact(rng, flips):
    """The gains of the turned map are the turned gains, headings permuted (recomputed, not assumed)."""
    sensor = SensorConfig(n_dirs=8, fov_deg=70.4)
    grid = random_grid(rng, (9, 9), 0.25)
    cover, gains = gain.map_states(grid, 1, 0, np.random.default_rng(0), sensor)
    f = jnp.asarray(flips, bool)
    turned = np.asarray(gain.symmetry(jnp.asarray(grid), f, 8, False))
    _, turned_gains = gain.map_states(turned, 1, 0, np.random.default_rng(0), sensor)
    np.testing.assert_array_equal(np.asarray(gain.symmetry(jnp.asarray(gains[0]), f, 8, True)), turned_gains[0])


def test_patches_and_native_convolutions_agree_on_two_map_sizes(rng):
    params = gain.init_net(jax.random.key(0), TINY)
    scores = jax.jit(gain.scores, static_argnums=(1, 4))
    for shape in [(9, 13), (16, 16)]:
        grid, covered = rng.random(shape) < 0.2, rng.random(shape) < 0.5
        a = scores(params, TINY, grid, covered, False)
        b = scores(params, TINY, grid, covered, True)
        assert a.shape == shape + (8,) and np.isfinite(np.asarray(a)).all()
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-5, atol=1e-6)


def test_patches_is_a_3x3_neighbourhood():
    x = jnp.arange(2 * 5 * 3, dtype=jnp.float32).reshape(5, 3, 2)
    p = np.asarray(gain.patches(x))
    padded = np.pad(np.asarray(x), ((1, 1), (1, 1), (0, 0)))
    for r in range(5):
        for c in range(3):
            np.testing.assert_array_equal(p[r, c], padded[r : r + 3, c : c + 3].reshape(-1))
    np.testing.assert_array_equal(np.asarray(gain.patches(x, stride=2)), p[::2, ::2])


def _tiny_data(rng):
    grids = np.stack([random_grid(rng, (8, 8), 0.2) for _ in range(3)])
    d = gain.build(grids, n_states=2, seed=0, cfg=SENSOR)
    return jax.tree.map(jnp.asarray, d)


@pytest.mark.e2e
def test_training_vmapped_equals_looped_learns_and_is_deterministic_by_seed(rng):
    data = _tiny_data(rng)
    train = gain.make_train(TINY)
    keys = jax.random.split(jax.random.key(3), 2)
    batched = jax.jit(jax.vmap(train, in_axes=(0, None)))(keys, data)
    looped = [jax.jit(train)(k, data) for k in keys]
    for i, one in enumerate(looped):
        for a, b in zip(jax.tree.leaves(one), jax.tree.leaves(batched)):
            np.testing.assert_allclose(np.asarray(a), np.asarray(b)[i], rtol=1e-5, atol=1e-6)
    assert np.isfinite(np.asarray(batched.loss)).all() and batched.loss.shape == (2, 2)
    assert (batched.loss[:, 1] < batched.loss[:, 0]).all()  # it learns
    again = jax.jit(train)(keys[0], data)
    for a, b in zip(jax.tree.leaves(again), jax.tree.leaves(looped[0])):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    assert not np.array_equal(np.asarray(looped[0].loss), np.asarray(looped[1].loss))


def test_checkpoint_round_trip(tmp_path):
    params = gain.init_net(jax.random.key(1), TINY)
    checkpoint.save(tmp_path / "net.npz", params, {"config": "tiny"})
    loaded, meta = checkpoint.load(tmp_path / "net.npz", gain.init_net(jax.random.key(2), TINY), {"config": "tiny"})
    assert meta == {"config": "tiny"}
    for a, b in zip(jax.tree.leaves(params), jax.tree.leaves(loaded)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_placement_verifying_every_position_is_static_greedy(rng):
    """Checked exactly at every free cell, the network only orders the candidates: the picks are
    static greedy's on the table, whatever the weights."""
    params = gain.init_net(jax.random.key(0), TINY)
    for shape in [(8, 8), (9, 12)]:
        grid = random_grid(rng, shape, 0.25)
        table = np.asarray(visibility_table(grid, SENSOR))
        rows, cells, _ = lazy_greedy(table, 3)
        placed = gain.place(params, TINY, grid, 3, SENSOR, verify=int((~grid).sum()))
        expected = [pose_of(int(r), shape[1], SENSOR.n_dirs, height=shape[0]) for r in rows]
        np.testing.assert_array_equal(placed.poses, np.array([tuple(map(int, p)) for p in expected]))
        assert placed.covered == cells


def test_placement_by_the_network_alone_takes_its_best_score(rng):
    """Every pick is the free pose the network scores highest given the cover so far, the scores
    recomputed apart (the training path's patch convolutions, not placement's XLA convolutions)
    and the cover from the table."""
    params = gain.init_net(jax.random.key(4), TINY)
    grid = random_grid(rng, (10, 10), 0.2)
    placed = gain.place(params, TINY, grid, 3, SENSOR, verify=0)
    table = np.asarray(visibility_table(grid, SENSOR))
    h, w = grid.shape
    covered = np.zeros(h * w, bool)
    for pose in placed.poses:
        s = np.asarray(gain.scores(params, TINY, grid, covered.reshape(h, w)))
        s = np.where(grid[..., None], -np.inf, s)
        assert tuple(pose) == np.unravel_index(int(np.argmax(s)), s.shape)
        covered |= np_unpack_bits(table[(pose[0] * w + pose[1]) * SENSOR.n_dirs + pose[2]], h * w)
    rows = [(r * w + c) * SENSOR.n_dirs + d for r, c, d in placed.poses]
    assert placed.covered == int(np.bitwise_count(np.bitwise_or.reduce(table[rows], axis=0)).sum()) == covered.sum()
    assert not grid[placed.poses[:, 0], placed.poses[:, 1]].any()


def test_each_checked_step_takes_the_best_exact_pose_of_the_best_scored_positions(rng):
    """The verified path against the table: with a score that ranks free cells by a fixed random
    order, every pick is the largest exact gain (lowest pose index on ties) among the ``verify``
    best-ranked free cells' poses, given the cover so far."""
    grid = random_grid(rng, (9, 11), 0.25)
    h, w = grid.shape
    table = np_unpack_bits(np.asarray(visibility_table(grid, SENSOR)), h * w)
    rank = rng.random((h, w))
    placed = construct._construct(
        grid, 4, SENSOR, 5, lambda covered: np.repeat(rank[..., None], SENSOR.n_dirs, axis=-1)
    )
    covered = np.zeros(h * w, bool)
    free = [(r, c) for r in range(h) for c in range(w) if not grid[r, c]]
    top = sorted(sorted(free, key=lambda p: -rank[p])[:5])
    for pose in placed.poses:
        gains = {
            (r, c, d): int((table[(r * w + c) * SENSOR.n_dirs + d] & ~covered).sum())
            for r, c in top
            for d in range(SENSOR.n_dirs)
        }
        best = max(gains.values())
        assert tuple(pose) == min(p for p, g in gains.items() if g == best)
        covered |= table[(pose[0] * w + pose[1]) * SENSOR.n_dirs + pose[2]]
    assert placed.covered == covered.sum()


def test_random_candidates_checking_every_free_cell_is_static_greedy(rng):
    grid = random_grid(rng, (8, 9), 0.2)
    table = np.asarray(visibility_table(grid, SENSOR))
    rows, cells, _ = lazy_greedy(table, 3)
    placed = gain.place_random(grid, 3, SENSOR, verify=int((~grid).sum()), seed=1)
    assert [int((r * 9 + c) * SENSOR.n_dirs + d) for r, c, d in placed.poses] == list(rows) and placed.covered == cells
    small = [gain.place_random(grid, 3, SENSOR, verify=2, seed=s).covered for s in range(6)]
    assert all(c <= cells for c in small) and len(set(small)) > 1  # other draws, other placements


def test_placement_refuses_scores_that_are_not_finite():
    params = jax.tree.map(lambda x: x * np.nan, gain.init_net(jax.random.key(0), TINY))
    grid = np.zeros((6, 6), bool)
    grid[5] = True
    for verify in (0, 4):
        with pytest.raises(ValueError, match="not all finite"):
            gain.place(params, TINY, grid, 2, SENSOR, verify=verify)


def test_bad_data_and_params_are_refused(rng):
    grid = np.zeros((6, 6), bool)
    for kwargs, name in [
        (dict(n_states=0), "n_states"),
        (dict(n_random=-1), "n_random"),
        (dict(rng=0), "rng"),
        (dict(cfg=None), "cfg"),
    ]:
        args = dict(grid=grid, n_states=2, n_random=0, rng=np.random.default_rng(0), cfg=SENSOR) | kwargs
        with pytest.raises(ValueError, match=name):
            gain.map_states(**args)
    with pytest.raises(ValueError, match="N >= 1"):
        gain.build(np.zeros((0, 6, 6), bool), cfg=SENSOR)
    data = _tiny_data(rng)
    train = gain.make_train(TINY)
    for bad, name in [
        (data.replace(gains=data.gains[..., :1]), "data.gains"),
        (data.replace(covered=data.covered[:, :4]), "data.covered"),
        (
            data.replace(grids=data.grids[:, :, :5], covered=data.covered[:, :, :5], gains=data.gains[:, :, :5]),
            "square",
        ),
    ]:
        with pytest.raises(ValueError, match=name):
            train(jax.random.key(0), bad)
    other = gain.init_net(jax.random.key(0), dataclasses.replace(TINY, widths=(4, 4)))
    for params in (None, other):
        with pytest.raises(ValueError, match="net_params"):
            gain.place(params, TINY, grid, 1, SENSOR)
    with pytest.raises(ValueError, match="widths"):
        gain.GainNetConfig(widths=(True,))
    assert type(gain.GainNetConfig(n_dirs=np.int64(8)).n_dirs) is int


def test_placement_refuses_bad_input():
    params = gain.init_net(jax.random.key(0), TINY)
    grid = np.zeros((6, 6), bool)
    with pytest.raises(ValueError, match="n_dirs"):
        gain.place(params, TINY, grid, 1, SensorConfig(n_dirs=12))
    for k in (0, 36 * 8 + 1):  # at most every free cell's poses
        with pytest.raises(ValueError, match="k must"):
            gain.place(params, TINY, grid, k, SENSOR)
    with pytest.raises(ValueError, match="verify"):
        gain.place(params, TINY, grid, 1, SENSOR, verify=37)
    with pytest.raises(ValueError, match="free cell"):
        gain.place(params, TINY, np.ones((4, 4), bool), 1, SENSOR)
    with pytest.raises(ValueError, match="multiple of 4"):
        gain.GainNetConfig(n_dirs=6)
    with pytest.raises(ValueError, match="log_every"):
        gain.GainNetConfig(steps=10, log_every=3)
