"""Floating-point determinism helpers.

XLA's CPU backend fuses a multiply and the add that consumes it into one FMA (one rounding instead
of two) in some fusions and not in others, and which it picks depends on the batch shape. A run's
numbers would then change, in the last bit and, through ties, in its decisions, with the number of
runs vmapped or sharded beside it. :func:`rounded` forces a product to be rounded on its own.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


def rounded(x: jax.Array) -> jax.Array:
    """``x`` unchanged, rounded to its dtype before any consumer: a select between the product and
    the add stops FMA contraction. NaN stays NaN (the select's other branch is NaN), so a NaN that
    reaches it, e.g. from a NaN reward weight inside jit, shows in the result instead of becoming 0."""
    return jnp.where(x == x, x, jnp.full_like(x, jnp.nan))
