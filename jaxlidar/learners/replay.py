"""A small pure-JAX uniform replay buffer (a ring of transitions held in a pytree).

We keep our own instead of a library: it is 30 lines, DQN stores its observations compactly in it
(the pooled image as uint8 block counts, so a transition of K = 5 sensors on the 60x60 map with
10x10 pooled blocks is about 4 KB), and the one maintained JAX buffer library pulls in
tensorstore for features we do not use.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct


@struct.dataclass
class Buffer:
    """data: pytree of arrays with leading axis ``capacity``; pos: next write slot; size: filled."""

    data: object
    pos: jax.Array
    size: jax.Array


def init(example, capacity: int) -> Buffer:
    """An empty buffer whose items look like ``example`` (one transition, no batch axis)."""
    data = jax.tree.map(lambda x: jnp.zeros((capacity,) + jnp.shape(x), jnp.asarray(x).dtype), example)
    return Buffer(data=data, pos=jnp.int32(0), size=jnp.int32(0))


def capacity(buf: Buffer) -> int:
    return jax.tree.leaves(buf.data)[0].shape[0]


def add(buf: Buffer, batch) -> Buffer:
    """Append a batch (leading axis n <= capacity), overwriting the oldest items when full."""
    cap = capacity(buf)
    n = jax.tree.leaves(batch)[0].shape[0]
    slots = (buf.pos + jnp.arange(n)) % cap
    data = jax.tree.map(lambda d, b: d.at[slots].set(b), buf.data, batch)
    return Buffer(data=data, pos=(buf.pos + n) % cap, size=jnp.minimum(buf.size + n, cap))


def sample(buf: Buffer, key: jax.Array, n: int):
    """n items drawn uniformly with replacement from the filled part (buffer must be non-empty)."""
    idx = jax.random.randint(key, (n,), 0, jnp.maximum(buf.size, 1))
    return jax.tree.map(lambda d: d[idx], buf.data)
