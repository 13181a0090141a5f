"""Observation and action spaces, gymnax style: shape, dtype and bounds of what the env emits.

The env is joint (K sensors on a leading axis), so its spaces carry that axis; :func:`per_agent`
drops it for frameworks that speak per-agent spaces (PettingZoo, JaxMARL). These are specs, not
samplers for training: ``contains`` checks an array against the spec on the host, ``sample``
draws a uniform member with a JAX key (for random policies and tests).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np


@dataclasses.dataclass(frozen=True)
class Discrete:
    """Integers in [0, n) of ``dtype``, one per entry of ``shape`` (``()`` for a single action)."""

    n: int
    shape: tuple[int, ...] = ()
    dtype: type = np.int32

    def contains(self, x) -> bool:
        x = np.asarray(x)
        return x.shape == self.shape and x.dtype == self.dtype and bool(((x >= 0) & (x < self.n)).all())

    def sample(self, key: jax.Array) -> jax.Array:
        return jax.random.randint(key, self.shape, 0, self.n, self.dtype)


@dataclasses.dataclass(frozen=True)
class Box:
    """Arrays of ``shape`` and ``dtype`` with low <= x <= high elementwise (``low`` and ``high``
    broadcast to ``shape``; for integer dtypes both ends are included)."""

    low: object
    high: object
    shape: tuple[int, ...]
    dtype: type = np.float32

    def contains(self, x) -> bool:
        x = np.asarray(x)
        if x.shape != self.shape or x.dtype != self.dtype:
            return False
        return bool(np.all(np.isfinite(x)) and np.all(x >= self.low) and np.all(x <= self.high))

    def sample(self, key: jax.Array) -> jax.Array:
        low = jnp.broadcast_to(jnp.asarray(self.low), self.shape)
        high = jnp.broadcast_to(jnp.asarray(self.high), self.shape)
        if np.issubdtype(self.dtype, np.integer):
            return jax.random.randint(key, self.shape, low, high + 1, self.dtype)
        return jax.random.uniform(key, self.shape, self.dtype, low, high)


@dataclasses.dataclass(frozen=True)
class Dict:
    """A named collection of spaces (an observation with several fields)."""

    spaces: dict

    def contains(self, x) -> bool:
        get = x.get if isinstance(x, dict) else lambda name: getattr(x, name, None)
        return all(get(name) is not None and s.contains(get(name)) for name, s in self.spaces.items())

    def sample(self, key: jax.Array) -> dict:
        keys = jax.random.split(key, len(self.spaces))
        return {name: s.sample(k) for (name, s), k in zip(self.spaces.items(), keys)}


def per_agent(space):
    """The same space without its leading agent axis."""
    if isinstance(space, Dict):
        return Dict({name: per_agent(s) for name, s in space.spaces.items()})
    if isinstance(space, Discrete):
        return dataclasses.replace(space, shape=space.shape[1:])

    def drop(bound):
        b = np.asarray(bound)
        return b[0] if b.ndim == len(space.shape) else b

    return Box(drop(space.low), drop(space.high), space.shape[1:], space.dtype)
