"""The one place where a run's PRNG key is split, so that every method reads it the same way.

A run (one map, K and seed) gets one key (:func:`jaxlidar.paper.protocol.run_keys`). Every method splits
it with :func:`split_run_key` into three independent streams, each used once:

* ``start``: the run's start poses (``env.sample_start``). Greedy, IQL and DQN draw them from the
  same stream, so the same seed gives every method the same start poses.
* ``train``: everything the learner draws while training (exploration, replay, resets, init).
* ``eval``: the evaluation rollout's tie-break noise.

Evaluations on further maps (zero-shot test maps) take their keys from :func:`extra_map_keys`,
derived from the ``eval`` stream by ``fold_in`` with the map's index, so they are disjoint from
the run's own start and rollout and from each other.
"""

from __future__ import annotations

import jax
from flax import struct


@struct.dataclass
class RunKeys:
    """start, train, eval: independent PRNG keys of one run (see the module docstring)."""

    start: jax.Array
    train: jax.Array
    eval: jax.Array


def split_run_key(key: jax.Array) -> RunKeys:
    """The three streams of a run's key."""
    start, train, evaluate = jax.random.split(key, 3)
    return RunKeys(start=start, train=train, eval=evaluate)


def extra_map_keys(keys: RunKeys, index: jax.Array) -> tuple[jax.Array, jax.Array]:
    """(start key, rollout key) for evaluating the run on extra map ``index`` (0, 1, ...)."""
    start, rollout = jax.random.split(jax.random.fold_in(keys.eval, index))
    return start, rollout
