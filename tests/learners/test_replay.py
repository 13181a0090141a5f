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
    assert sorted(np.asarray(buf.data["x"]).tolist()) == [4, 5, 6, 7, 8]
    assert int(buf.data["x"][3]) == 8


def test_sample_only_from_filled_part():
    buf = replay.init(dict(x=jnp.int32(-1)), capacity=100)
    buf = replay.add(buf, dict(x=jnp.arange(7)))
    got = np.asarray(replay.sample(buf, jax.random.key(0), 2000)["x"])
    assert set(got.tolist()) == set(range(7))
    counts = np.bincount(got, minlength=7)
    assert counts.min() > 200  # uniform: about 286 each
