"""The ring replay buffer."""

import jax
import jax.numpy as jnp
import numpy as np

from jaxlidar.learners import replay


def test_ring_overwrites_oldest_and_tracks_size():
    buf = replay.init(dict(x=jnp.int32(0), v=jnp.zeros(2)), capacity=5)
    assert int(buf.size) == 0
    for start in (0, 3, 6):
        buf = replay.add(buf, dict(x=jnp.arange(start, start + 3), v=jnp.ones((3, 2)) * start))
    # 9 items written into 5 slots: items 4..8 remain, item 8 written last at slot (8 % 5) = 3
    assert int(buf.size) == 5 and int(buf.pos) == 4
    stored = replay.rows(buf, jnp.arange(5))
    assert sorted(np.asarray(stored["x"]).tolist()) == [4, 5, 6, 7, 8]
    assert int(stored["x"][3]) == 8 and np.asarray(stored["v"][3]).tolist() == [6.0, 6.0]


def test_sample_only_from_filled_part():
    buf = replay.init(dict(x=jnp.int32(-1)), capacity=100)
    buf = replay.add(buf, dict(x=jnp.arange(7)))
    got = np.asarray(replay.sample(buf, jax.random.key(0), 2000)["x"])
    assert set(got.tolist()) == set(range(7))
    counts = np.bincount(got, minlength=7)
    assert counts.min() > 200  # uniform: about 286 each


def test_fields_of_every_shape_and_dtype_come_back_bit_for_bit(rng):
    # uint8 images packed four bytes to a word, a uint8 field that does not pack, floats with NaN
    # and -0.0, ints, bools, under vmap over runs as DQN holds it
    def item(i):
        return dict(
            img=jnp.asarray(rng.integers(0, 256, (3, 2, 4, 2)), jnp.uint8),
            odd=jnp.asarray(rng.integers(0, 256, (3,)), jnp.uint8),
            f=jnp.asarray(rng.normal(size=(2, 3)), jnp.float32).at[0, 0].set(jnp.nan).at[1, 2].set(-0.0),
            a=jnp.asarray(rng.integers(-5, 5, (4,)), jnp.int32),
            b=jnp.asarray(rng.random(2) < 0.5),
        )

    runs = [[item(i) for i in range(6)] for _ in range(2)]
    batches = jax.tree.map(
        lambda *x: jnp.stack(x), *[jax.tree.map(lambda *x: jnp.stack(x), *r) for r in runs]
    )  # [run, n, ...]
    example = jax.tree.map(lambda x: x[0, 0], batches)
    bufs = jax.vmap(lambda _: replay.init(example, capacity=4))(jnp.arange(2))
    bufs = jax.jit(jax.vmap(replay.add))(bufs, jax.tree.map(lambda x: x[:, :3], batches))
    bufs = jax.jit(jax.vmap(replay.add))(bufs, jax.tree.map(lambda x: x[:, 3:], batches))  # wraps: slots 3, 0, 1
    got = jax.jit(jax.vmap(replay.rows, (0, None)))(bufs, jnp.array([3, 0, 1, 2]))
    want = jax.tree.map(lambda x: x[:, jnp.array([3, 4, 5, 2])], batches)
    for name in want:
        assert got[name].dtype == want[name].dtype and got[name].shape == want[name].shape, name
        a, b = np.asarray(got[name]), np.asarray(want[name])
        np.testing.assert_array_equal(a.view(np.uint8), b.view(np.uint8), err_msg=name)
