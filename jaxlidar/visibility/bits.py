"""Bit-packing helpers: a bool mask over n cells <-> uint32 words, cell k in bit k % 32 of word k // 32."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np


def n_words(n_cells: int) -> int:
    """Number of uint32 words that hold ``n_cells`` bits."""
    return (n_cells + 31) // 32


def pack_bits(mask: jax.Array) -> jax.Array:
    """bool[..., n] -> uint32[..., ceil(n / 32)]; padding bits are zero."""
    n = mask.shape[-1]
    pad = n_words(n) * 32 - n
    m = jnp.pad(mask, [(0, 0)] * (mask.ndim - 1) + [(0, pad)])
    m = m.reshape(m.shape[:-1] + (-1, 32)).astype(jnp.uint32)
    return jnp.sum(m << jnp.arange(32, dtype=jnp.uint32), axis=-1, dtype=jnp.uint32)


def unpack_bits(words: jax.Array, n: int) -> jax.Array:
    """uint32[..., w] -> bool[..., n] (the first n bits)."""
    bits = (words[..., None] >> jnp.arange(32, dtype=jnp.uint32)) & jnp.uint32(1)
    return bits.reshape(words.shape[:-1] + (-1,))[..., :n].astype(bool)


# Up to this many bits a float32 sum of per-word counts is exact in any order (every partial sum
# is an integer below 2**24).
EXACT_F32_BITS = 2**24


def popcount(words: jax.Array) -> jax.Array:
    """int32[...]: number of set bits over the last axis of uint32 words.

    The per-word counts are summed by a float32 matrix-vector product with ones where that is exact
    (fewer than 2**24 bits a row): XLA's CPU backend splits an integer sum over a long axis into a
    windowed partial sum that reads the counts from memory once more, while the product runs as one
    pass (``python -m experiments.bench_env`` times the env step). HIGHEST precision keeps the product in
    float32 on every backend (no TF32 or bfloat16 passes)."""
    counts = jax.lax.population_count(words)
    n = words.shape[-1]
    if n * 32 >= EXACT_F32_BITS:
        return jnp.sum(counts.astype(jnp.int32), axis=-1)
    ones = jnp.ones((n,), jnp.float32)
    return jnp.dot(counts.astype(jnp.float32), ones, precision=jax.lax.Precision.HIGHEST).astype(jnp.int32)


def np_pack_bits(mask: np.ndarray) -> np.ndarray:
    """NumPy twin of :func:`pack_bits` (same layout), for references and baselines."""
    mask = np.asarray(mask, dtype=bool)
    n = mask.shape[-1]
    pad = n_words(n) * 32 - n
    m = np.pad(mask, [(0, 0)] * (mask.ndim - 1) + [(0, pad)])
    return np.packbits(m, axis=-1, bitorder="little").view("<u4").astype(np.uint32)


def np_unpack_bits(words: np.ndarray, n: int) -> np.ndarray:
    """NumPy twin of :func:`unpack_bits`."""
    w = np.ascontiguousarray(words, dtype="<u4")
    return np.unpackbits(w.view(np.uint8), axis=-1, bitorder="little")[..., :n].astype(bool)


def np_as_u64(words: np.ndarray) -> np.ndarray:
    """uint32[P, W] bit rows as contiguous uint64[P, ceil(W / 2)] (half the popcounts; same bits)."""
    words = np.asarray(words, np.uint32)
    if words.shape[1] % 2:
        words = np.pad(words, [(0, 0), (0, 1)])
    return np.ascontiguousarray(words).view(np.uint64)


def np_popcount(words: np.ndarray) -> np.ndarray:
    """int64[...]: NumPy twin of :func:`popcount` (uint32 or uint64 words)."""
    return np.bitwise_count(words).sum(axis=-1, dtype=np.int64)
