"""What each sensor observes, and the space it lives in (the one source of shapes and bounds).

Two kinds (``EnvConfig.obs_kind``):

* ``"pose"``: the sensor's own pose and its tabular state index (for IQL).
* ``"rich"``: adds a pooled image of the map and the coverage, and a small vector (for DQN).

Pure functions of the state: the env, DQN's networks, the PettingZoo wrapper and ``render`` read
shapes from :func:`observation_space` rather than repeating them.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from jaxlidar.env import spaces
from jaxlidar.env.types import EnvConfig
from jaxlidar.visibility import pose_index
from jaxlidar.visibility.bits import unpack_bits

IMAGE_CHANNELS = ("obstacle fraction", "team coverage fraction", "own coverage fraction", "own position")
VECTOR_FIELDS = ("r / (H - 1)", "c / (W - 1)", "sin(theta)", "cos(theta)", "coverage C(s)", "overlap O(s)")
_VECTOR_LOW = np.array([0.0, 0.0, -1.0, -1.0, 0.0, 0.0], np.float32)
_VECTOR_HIGH = np.ones(len(VECTOR_FIELDS), np.float32)


@struct.dataclass
class Observation:
    """pose int32[K, 3]; state_index int32[K] = (r * W + c) * n_dirs + d (the tabular state);
    image float32[K, ceil(H/pool), ceil(W/pool), 4] (rich only): the channels of :data:`IMAGE_CHANNELS`;
    vector float32[K, 6] (rich only): :data:`VECTOR_FIELDS`."""

    pose: jax.Array
    state_index: jax.Array
    image: jax.Array | None = None
    vector: jax.Array | None = None


def pose_space(config: EnvConfig) -> spaces.Box:
    """int32[K, 3] poses (r, c, d) on the grid."""
    high = np.array([config.height - 1, config.width - 1, config.sensor.n_dirs - 1], np.int32)
    return spaces.Box(np.zeros(3, np.int32), high, (config.n_agents, 3), np.int32)


def observation_space(config: EnvConfig) -> spaces.Dict:
    """The joint observation of :func:`observe` for this config (fields as in :class:`Observation`)."""
    k = config.n_agents
    n_states = config.height * config.width * config.sensor.n_dirs
    fields = {"pose": pose_space(config), "state_index": spaces.Discrete(n_states, (k,))}
    if config.obs_kind == "rich":
        hp, wp = pooled_shape((config.height, config.width), config.obs_pool)
        fields["image"] = spaces.Box(0.0, 1.0, (k, hp, wp, len(IMAGE_CHANNELS)), np.float32)
        fields["vector"] = spaces.Box(_VECTOR_LOW, _VECTOR_HIGH, (k, len(VECTOR_FIELDS)), np.float32)
    return spaces.Dict(fields)


def state_index(pose: jax.Array, config: EnvConfig) -> jax.Array:
    """int32[K]: the tabular state (the visibility-table row) of each sensor."""
    return pose_index(jnp.asarray(pose, jnp.int32), config.width, config.sensor.n_dirs, height=config.height)


def pooled_shape(shape: tuple[int, int], pool: int) -> tuple[int, int]:
    """(ceil(H / pool), ceil(W / pool)): the pooled image's shape."""
    return -(-shape[0] // pool), -(-shape[1] // pool)


def pooled_fraction(cells: jax.Array, shape: tuple[int, int], pool: int, outside: bool = False) -> jax.Array:
    """bool[..., H * W] -> float32[..., ceil(H/pool), ceil(W/pool)]: the fraction of each pool x
    pool block set. Where pool does not divide H or W, the last blocks reach past the map: their
    cells beyond it count as ``outside`` (True for the obstacle channel: beyond the map is wall).

    Integer block sums, not pooling matmuls (those were 20x slower per env copy)."""
    (h, w), (hp, wp) = shape, pooled_shape(shape, pool)
    grid = cells.reshape(cells.shape[:-1] + (h, w))
    if (hp * pool, wp * pool) != (h, w):
        grid = jnp.pad(
            grid, [(0, 0)] * (grid.ndim - 2) + [(0, hp * pool - h), (0, wp * pool - w)], constant_values=outside
        )
    blocks = grid.reshape(grid.shape[:-2] + (hp, pool, wp, pool))
    return jnp.sum(blocks, axis=(-3, -1), dtype=jnp.int32).astype(jnp.float32) * (1.0 / (pool * pool))


def rich_observation(config: EnvConfig, pose, coverage, overlap, masks, grid) -> Observation:
    """The rich observation of sensors at ``pose`` int32[K, 3] with visible sets ``masks``
    uint32[K, words] on ``grid`` bool[H, W], team coverage and overlap float32."""
    h, w, p, k = config.height, config.width, config.obs_pool, config.n_agents
    hp, wp = pooled_shape((h, w), p)
    team = jax.lax.reduce(masks, jnp.uint32(0), jax.lax.bitwise_or, (0,))
    own = pooled_fraction(unpack_bits(masks, h * w), (h, w), p)  # (K, hp, wp)
    # (2, hp, wp); where the last blocks reach past the map, beyond its edge is wall and uncovered
    shared = jnp.stack(
        [
            pooled_fraction(grid.reshape(-1), (h, w), p, outside=True),
            pooled_fraction(unpack_bits(team, h * w), (h, w), p),
        ]
    )
    # own position, one-hot over pooled blocks (comparisons, not a scatter: cheap under vmap)
    here = (jnp.arange(hp)[None, :, None] == (pose[:, 0] // p)[:, None, None]) & (
        jnp.arange(wp)[None, None, :] == (pose[:, 1] // p)[:, None, None]
    )
    image = jnp.concatenate(
        [
            jnp.broadcast_to(jnp.moveaxis(shared, 0, -1), (k, hp, wp, 2)),
            own[..., None],
            here[..., None].astype(jnp.float32),
        ],
        axis=-1,
    )
    theta = pose[:, 2].astype(jnp.float32) * (2 * jnp.pi / config.sensor.n_dirs)
    vector = jnp.stack(
        [
            pose[:, 0] / max(h - 1, 1),
            pose[:, 1] / max(w - 1, 1),
            jnp.sin(theta),
            jnp.cos(theta),
            jnp.broadcast_to(coverage, (k,)),
            jnp.broadcast_to(overlap, (k,)),
        ],
        axis=-1,
    ).astype(jnp.float32)
    return Observation(pose=pose, state_index=state_index(pose, config), image=image, vector=vector)
