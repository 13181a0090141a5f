"""Rollout pieces every learner shares: epsilon-greedy with random tie-breaks, best-state
tracking, and the greedy (eps = 0) evaluation rollout."""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
from flax import struct

from jaxlidar.env import EnvParams, LidarEnv
from jaxlidar.env.actions import N_ACTIONS


def greedy_actions(noise: jax.Array, q_rows: jax.Array) -> jax.Array:
    """int32[K]: argmax of each row of q_rows float32[K, 11]; ties go to the largest of
    ``noise`` float32[K, 11] (uniform noise: ties broken uniformly at random)."""
    is_max = q_rows == jnp.max(q_rows, axis=-1, keepdims=True)
    return jnp.argmax(jnp.where(is_max, noise, -1.0), axis=-1).astype(jnp.int32)


# Steps whose action draws are made at once (the largest divisor of the step count up to this):
# one generator call per block instead of per step, and in memory a block's draws, not a run's.
DRAW_BLOCK = 100


def action_draws(keys: jax.Array, k: int) -> jax.Array:
    """float32[T, K, 13]: the uniform draws :func:`epsilon_greedy` makes from each of T step keys,
    all at once. The numbers are the per-step calls' (the random bits are elementwise in the key);
    one generator over T x K x 13 numbers instead of T small ones, whose fixed cost per call (XLA's
    CPU threefry is a rolled loop) is most of a small batch's step."""
    return jax.vmap(lambda key: _draws(key, k))(keys)


def _draws(key: jax.Array, k: int) -> jax.Array:
    """float32[K, 13]: one step's uniform draws (11 tie-break noises, the explore test, the random action)."""
    return jax.random.uniform(key, (k, N_ACTIONS + 2))


def scan_with_draws(step, carry, keys: jax.Array, k: int, unroll: int = 1):
    """``lax.scan`` of ``step(carry, (key, u)) -> (carry, y)`` over step keys int[T], u float32[K, 13]
    the step's :func:`action_draws`, made a block of steps at a time (:data:`DRAW_BLOCK`) and
    carried until used. Returns (carry, ys) as one scan over the T steps would: it is one (a scan
    of scans would also reorder XLA's reductions over the ys, e.g. an episode's mean coverage)."""
    n = keys.shape[0]
    block = math.gcd(n, DRAW_BLOCK)

    def body(c, xs):
        inner, draws = c
        t, key = xs
        draws = jax.lax.cond(
            t % block == 0, lambda: action_draws(jax.lax.dynamic_slice_in_dim(keys, t, block), k), lambda: draws
        )
        inner, y = step(inner, (key, draws[t % block]))
        return (inner, draws), y

    first = jnp.zeros((block, k, N_ACTIONS + 2), jnp.float32)
    (carry, _), ys = jax.lax.scan(body, (carry, first), (jnp.arange(n), keys), unroll=unroll)
    return carry, ys


def epsilon_greedy(key: jax.Array, q_rows: jax.Array, epsilon: jax.Array) -> jax.Array:
    """int32[K]: with probability epsilon a uniform action, else greedy with random tie-break.

    One uniform draw of shape [K, 13] feeds all three choices (one RNG call per step, not three).
    """
    return epsilon_greedy_from(_draws(key, q_rows.shape[0]), q_rows, epsilon)


def epsilon_greedy_from(u: jax.Array, q_rows: jax.Array, epsilon: jax.Array) -> jax.Array:
    """:func:`epsilon_greedy` given its uniform draws u float32[K, 13] (:func:`action_draws`)."""
    greedy = greedy_actions(u[:, :N_ACTIONS], q_rows)
    rand = jnp.minimum(jnp.floor(u[:, N_ACTIONS + 1] * N_ACTIONS), N_ACTIONS - 1).astype(jnp.int32)
    return jnp.where(u[:, N_ACTIONS] < epsilon, rand, greedy)


def keep_best(best, new, coverage=lambda s: s.coverage):
    """Whichever of two pytrees (states, or states with what goes with them) has the higher
    ``coverage(.)``, the earlier one (``best``) on ties."""
    better = coverage(new) > coverage(best)
    return jax.tree.map(lambda n, o: jnp.where(better, n, o), new, best)


@struct.dataclass
class Rollout:
    """A greedy (eps = 0) evaluation rollout: its last state (final_*), the best state along the
    way (best_*), coverage/overlap float32, poses int32[K, 3]."""

    final_coverage: jax.Array
    final_overlap: jax.Array
    best_coverage: jax.Array
    best_overlap: jax.Array
    best_pose: jax.Array
    start_pose: jax.Array

    def fields(self) -> dict:
        """The rollout's fields by name (to build a subclass result from it)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(Rollout)}


def greedy_rollout(env: LidarEnv, q_fn, params: EnvParams, start: jax.Array, key: jax.Array, steps: int) -> Rollout:
    """Roll the policy argmax q_fn(obs) (float32[K, 11]; random tie-break) for ``steps`` steps."""
    first = env.state_from_pose(start, params, 0)

    def step(carry, xs):
        obs, state, best = carry
        step_key, u = xs
        a = epsilon_greedy_from(u, q_fn(obs), 0.0)
        obs2, state2, _, _, _, _ = env.step(step_key, state, a, params)
        return (obs2, state2, keep_best(best, state2)), None

    init = (env.observe(first, params), first, first)
    (_, last, best), _ = scan_with_draws(step, init, jax.random.split(key, steps), env.config.n_agents)
    return Rollout(
        final_coverage=last.coverage,
        final_overlap=last.overlap,
        best_coverage=best.coverage,
        best_overlap=best.overlap,
        best_pose=best.pose,
        start_pose=start,
    )
