"""A small pure-JAX uniform replay buffer (a ring of transitions held in a pytree).

We keep our own instead of a library: it is 60 lines, DQN stores its observations compactly in it
(the pooled image as uint8 block counts, so a transition of K = 5 sensors on the 60x60 map with
10x10 pooled blocks is about 4 KB), and the one maintained JAX buffer library pulls in
tensorstore for features we do not use.

Each field is stored flattened, one row per item, and uint8 fields four bytes to a uint32 word:
XLA's CPU scatter computes the index of every element it writes, so a write of 32 pooled images
as 6-D uint8 arrays (a batch of runs, the ring, K sensors, two image axes and the channels) took a
fifth of a DQN iteration; as rows of words it takes a fraction of that. The bytes are the same, so
what a sample returns is too.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
from flax import struct


@struct.dataclass
class Buffer:
    """data: tuple of arrays [capacity, width], one per field of the items (flattened; uint8
    fields as uint32 words); pos: next write slot; size: filled; layout: (the items' tree
    structure, each field's (shape, dtype)), static."""

    data: tuple
    pos: jax.Array
    size: jax.Array
    layout: tuple = struct.field(pytree_node=False, default=None)


def _as_words(shape, dtype) -> bool:
    return jnp.dtype(dtype) == jnp.uint8 and math.prod(shape) % 4 == 0


def _store(x, shape, dtype):
    """Items [n, *shape] as stored rows [n, width]."""
    rows = x.reshape(x.shape[0], -1)
    return (
        jax.lax.bitcast_convert_type(rows.reshape(rows.shape[0], -1, 4), jnp.uint32)
        if _as_words(shape, dtype)
        else rows
    )


def _load(rows, shape, dtype):
    """Stored rows [n, width] as items [n, *shape]."""
    if _as_words(shape, dtype):
        rows = jax.lax.bitcast_convert_type(rows, jnp.uint8)
    return rows.reshape((rows.shape[0],) + tuple(shape))


def init(example, capacity: int) -> Buffer:
    """An empty buffer whose items look like ``example`` (one transition, no batch axis)."""
    leaves, treedef = jax.tree.flatten(example)
    fields = tuple((tuple(jnp.shape(x)), jnp.asarray(x).dtype) for x in leaves)
    data = tuple(_store(jnp.zeros((capacity,) + shape, dtype), shape, dtype) for shape, dtype in fields)
    return Buffer(data=data, pos=jnp.int32(0), size=jnp.int32(0), layout=(treedef, fields))


def capacity(buf: Buffer) -> int:
    return buf.data[0].shape[0]


def add(buf: Buffer, batch) -> Buffer:
    """Append a batch (leading axis n <= capacity), overwriting the oldest items when full."""
    cap = capacity(buf)
    leaves = jax.tree.leaves(batch)
    n = leaves[0].shape[0]
    slots = (buf.pos + jnp.arange(n)) % cap
    data = tuple(
        d.at[slots].set(_store(b, shape, dtype)) for d, b, (shape, dtype) in zip(buf.data, leaves, buf.layout[1])
    )
    return buf.replace(data=data, pos=(buf.pos + n) % cap, size=jnp.minimum(buf.size + n, cap))


def rows(buf: Buffer, idx: jax.Array):
    """The items in slots ``idx`` int[n], shaped as the example with a leading axis n."""
    treedef, fields = buf.layout
    return jax.tree.unflatten(treedef, [_load(d[idx], shape, dtype) for d, (shape, dtype) in zip(buf.data, fields)])


def sample(buf: Buffer, key: jax.Array, n: int):
    """n items drawn uniformly with replacement from the filled part (buffer must be non-empty)."""
    return rows(buf, jax.random.randint(key, (n,), 0, jnp.maximum(buf.size, 1)))
