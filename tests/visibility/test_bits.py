"""Bit packing and counting against NumPy, on random words and hand-worked rows."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxlidar.visibility.bits import (
    EXACT_F32_BITS,
    np_pack_bits,
    np_popcount,
    np_unpack_bits,
    pack_bits,
    popcount,
    unpack_bits,
)


@pytest.mark.parametrize("shape", [(7,), (5, 1), (64, 4, 113), (3, 2, 1000)])
def test_popcount_equals_numpy_on_random_words(rng, shape):
    words = rng.integers(0, 2**32, shape, dtype=np.uint64).astype(np.uint32)
    words[..., 0] = 0xFFFFFFFF  # a full word in every row
    want = np_popcount(words)
    got = jax.jit(popcount)(jnp.asarray(words))
    assert got.dtype == jnp.int32 and got.shape == shape[:-1]
    np.testing.assert_array_equal(np.asarray(got), want)
    np.testing.assert_array_equal(np.asarray(popcount(jnp.asarray(words))), want)  # without jit


def test_popcount_is_exact_at_the_float32_limit_and_past_it():
    # all-ones rows: the last row length summed in float32 (2**24 - 32 bits) and the first summed in
    # int32 (2**24 bits), where float32 could no longer tell n from n + 1
    below = EXACT_F32_BITS // 32 - 1
    for n_words, want in [(below, 2**24 - 32), (below + 1, 2**24)]:
        words = jnp.full((2, n_words), 0xFFFFFFFF, jnp.uint32).at[1, 0].set(0xFFFFFFFE)
        assert np.asarray(jax.jit(popcount)(words)).tolist() == [want, want - 1]


def test_pack_and_unpack_round_trip_and_match_numpy(rng):
    mask = rng.random((6, 77)) < 0.4
    words = np.asarray(pack_bits(jnp.asarray(mask)))
    np.testing.assert_array_equal(words, np_pack_bits(mask))
    np.testing.assert_array_equal(np.asarray(unpack_bits(jnp.asarray(words), 77)), mask)
    np.testing.assert_array_equal(np_unpack_bits(words, 77), mask)
    assert np.asarray(popcount(jnp.asarray(words))).tolist() == mask.sum(axis=1).tolist()
