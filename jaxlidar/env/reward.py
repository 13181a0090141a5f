"""Coverage, overlap and the team reward (paper Eq. 4, 8-11), on bit-packed visible sets.

All functions are pure and jittable. Visible sets are ``uint32[K, n_words]`` (see
:mod:`jaxlidar.visibility.bits`); counts are exact int32, ratios float32.

Divisions by a parameter are written as multiplications by its reciprocal: under ``vmap`` XLA
rewrites ``x / broadcast(y)`` into ``x * (1 / y)``, so an explicit reciprocal is what keeps a batched
run bit-identical to a single one (and keeps greedy tie-breaks identical).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from jaxlidar.fp import rounded
from jaxlidar.validation import check_real_array
from jaxlidar.visibility.bits import popcount

BAND_EPS = 1e-6  # the paper's epsilon in Eq. 10


@struct.dataclass
class RewardParams:
    """Traced reward parameters. Defaults are the paper's. Every field is a traced leaf, so one
    compiled run serves any values; fields may also be arrays with a leading batch axis (a set of
    settings, see :func:`stack`), vmapped with ``jaxlidar.env.reward_axes``.

    w_move, w_rot, w_invalid, w_collide: penalty weights of Eq. 8 (and Eq. 5).
    w_prox, d_min: weight and minimum separation (cells) of the proximity penalty, Eq. 11.
    band_low, band_high: the overlap target band [theta_low, theta_high] of Eq. 10.
    band_under, band_in, band_over: the three scales of Eq. 10 (0.05, 0.10, 0.10).
    """

    w_move: float = 0.01
    w_rot: float = 0.003
    w_invalid: float = 0.02
    w_collide: float = 0.02
    w_prox: float = 0.0
    d_min: float = 12.0
    band_low: float = 0.30
    band_high: float = 0.40
    band_under: float = 0.05
    band_in: float = 0.10
    band_over: float = 0.10

    def validate(self) -> RewardParams:
        """Check concrete values on the host (numbers, or arrays of one batch shape: every element
        is checked); returns self. Raises ValueError naming the field."""
        inf = float("inf")
        shapes = {}
        for name in (
            "w_move",
            "w_rot",
            "w_invalid",
            "w_collide",
            "w_prox",
            "d_min",
            "band_under",
            "band_in",
            "band_over",
        ):
            shapes[name] = check_real_array(getattr(self, name), name, 0.0, inf, high_open=True).shape
        lo = check_real_array(self.band_low, "band_low", 0.0, 1.0)
        hi = check_real_array(self.band_high, "band_high", 0.0, 1.0)
        shapes.update(band_low=lo.shape, band_high=hi.shape)
        batched = {s for s in shapes.values() if s != ()}
        if len(batched) > 1:
            raise ValueError(f"reward fields given as arrays must share one batch shape, got {shapes}")
        if (lo > hi).any():
            raise ValueError(
                f"band_low must be <= band_high, got band_low={self.band_low} > band_high={self.band_high}"
            )
        return self


def stack(settings: list[RewardParams]) -> RewardParams:
    """Several settings as one :class:`RewardParams` of float32 arrays with a leading batch axis
    (each setting validated)."""
    if not settings:
        raise ValueError("settings must hold at least one RewardParams")
    for s in settings:
        if not isinstance(s, RewardParams):
            raise ValueError(f"settings must be RewardParams, got {type(s).__name__}")
        s.validate()
    return jax.tree.map(lambda *v: jnp.asarray(np.stack([np.float32(x) for x in v])), *settings)


def nan_unless_finite(tree, reward: RewardParams):
    """``tree`` with every float leaf NaN when any reward weight is not finite, else unchanged (bit
    for bit). Inside jit a NaN or infinite weight cannot raise; a learner's result passes through
    this so that it shows in every number the run reports, not only in rewards it never returns."""
    ok = jnp.all(jnp.stack([jnp.all(jnp.isfinite(jnp.asarray(v, jnp.float32))) for v in jax.tree.leaves(reward)]))
    return jax.tree.map(
        lambda x: jnp.where(ok, x, jnp.nan).astype(x.dtype) if jnp.issubdtype(x.dtype, jnp.floating) else x, tree
    )


def coverage_counts(masks: jax.Array) -> tuple[jax.Array, jax.Array]:
    """(covered, multi): int32 numbers of cells seen by >= 1 and by >= 2 of the K masks (uint32[K, w])."""
    once = masks[0]
    twice = jnp.zeros_like(once)
    for k in range(1, masks.shape[0]):  # K is small and static: unrolled, fused by XLA
        twice = twice | (once & masks[k])
        once = once | masks[k]
    return popcount(once), popcount(twice)


def coverage_and_overlap(masks: jax.Array, n_target: jax.Array) -> tuple[jax.Array, jax.Array]:
    """(C, O) of Eq. 4: covered / ``n_target`` (|F|, the cells coverage counts) and multiply-covered / covered (0 when
    nothing is covered)."""
    covered, multi = coverage_counts(masks)
    c = rounded(covered.astype(jnp.float32) * (1.0 / jnp.asarray(n_target, jnp.float32)))
    o = jnp.where(covered > 0, multi.astype(jnp.float32) / jnp.maximum(covered, 1).astype(jnp.float32), 0.0)
    return c, o


def band_reward(r_ov: jax.Array, p: RewardParams) -> jax.Array:
    """Eq. 10, with the band centre (low + high) / 2 and width high - low (0.35 and 0.10 in the paper)."""
    lo, hi = p.band_low, p.band_high
    mid = 0.5 * (lo + hi)
    under = -p.band_under * (lo - r_ov) * (1.0 / jnp.maximum(lo, BAND_EPS))
    inside = p.band_in * (1.0 - rounded(2.0 * jnp.abs(r_ov - mid) * (1.0 / jnp.maximum(hi - lo, BAND_EPS))))
    over = -p.band_over * (r_ov - hi) * (1.0 / jnp.maximum(1.0 - hi, BAND_EPS))
    return jnp.where(r_ov < lo, under, jnp.where(r_ov > hi, over, inside)).astype(jnp.float32)


def _pairs(k: int) -> list[tuple[int, int]]:
    """The pairs i < j of K sensors, row by row: (0, 1), (0, 2), ..., (K-2, K-1)."""
    return [(i, j) for i in range(k) for j in range(i + 1, k)]


# The pair terms below are unrolled over the K(K-1)/2 pairs (K is small and static) rather than
# built as K x K matrices: under vmap a K x K intermediate is a [B, K, K] array that XLA re-derives
# from the actions in every fusion that reads it, a fifth of the env step at K = 4. Sums run over
# the pairs in row order, the order the masked K x K sum took, so the numbers are the same.


def proximity_penalty(positions: jax.Array, d_min: jax.Array) -> jax.Array:
    """Eq. 11: mean over pairs i < j of max(0, d_min - ||p_i - p_j||) (cells); 0 for K = 1."""
    k = positions.shape[0]
    if k < 2:
        return jnp.float32(0.0)
    r, c = positions[:, 0], positions[:, 1]
    total = jnp.float32(0.0)
    for i, j in _pairs(k):
        dr = (r[i] - r[j]).astype(jnp.float32)
        dc = (c[i] - c[j]).astype(jnp.float32)
        total = total + jnp.maximum(0.0, d_min - jnp.sqrt(dr * dr + dc * dc))
    return total * (1.0 / (k * (k - 1) // 2))


def colliding_pairs(positions: jax.Array) -> tuple[jax.Array, jax.Array]:
    """(Xi, collided): number of sensor pairs sharing a cell (int32) and bool[K] 'shares a cell'."""
    k = positions.shape[0]
    r, c = positions[:, 0], positions[:, 1]
    same = {(i, j): (r[i] == r[j]) & (c[i] == c[j]) for i, j in _pairs(k)}
    xi = sum((s.astype(jnp.int32) for s in same.values()), jnp.int32(0))
    collided = [jnp.bool_(False)] * k
    for (i, j), s in same.items():
        collided[i], collided[j] = collided[i] | s, collided[j] | s
    return xi, jnp.stack(collided)


def team_reward(
    delta_coverage: jax.Array,
    overlap: jax.Array,
    moved: jax.Array,
    rotated: jax.Array,
    invalid: jax.Array,
    collided: jax.Array,
    positions: jax.Array,
    p: RewardParams,
) -> jax.Array:
    """Eq. 8: R = dC - (1/K) sum_i sum_j w_j 1_j(a_i) + R_band(O) [K >= 2] - w_prox P_prox.

    moved/rotated/invalid/collided: bool[K] penalty indicators per agent; positions int32[K, 2].
    """
    k = moved.shape[0]
    per_agent = (
        p.w_move * moved.astype(jnp.float32)
        + p.w_rot * rotated.astype(jnp.float32)
        + p.w_invalid * invalid.astype(jnp.float32)
        + p.w_collide * collided.astype(jnp.float32)
    )
    # The mean over agents summed in agent order, not by jnp.mean: XLA picked that reduction's order
    # by the program around it, so a step's reward could differ in its last bit alone and inside a
    # batch. rounded(): no FMA contraction, for the same reason (see jaxlidar.fp).
    total = per_agent[0]
    for i in range(1, k):
        total = total + per_agent[i]
    r = delta_coverage - rounded(total * (1.0 / k))
    if k >= 2:
        r = r + rounded(band_reward(overlap, p)) - rounded(p.w_prox * proximity_penalty(positions, p.d_min))
    return r.astype(jnp.float32)
