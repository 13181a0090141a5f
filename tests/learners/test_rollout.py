"""The rollout pieces the learners share: draws made at once equal the per-step draws."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxlidar.env.actions import N_ACTIONS
from jaxlidar.learners.rollout import action_draws, epsilon_greedy, epsilon_greedy_from, scan_with_draws


def test_draws_made_at_once_are_the_per_step_draws_bit_for_bit():
    keys = jax.random.split(jax.random.key(3), 37)
    at_once = np.asarray(jax.jit(action_draws, static_argnums=1)(keys, 4))
    assert at_once.shape == (37, 4, N_ACTIONS + 2) and at_once.dtype == np.float32
    for t in range(37):
        one = np.asarray(jax.jit(lambda k: jax.random.uniform(k, (4, N_ACTIONS + 2)))(keys[t]))
        np.testing.assert_array_equal(at_once[t].view(np.uint32), one.view(np.uint32))
    # what the draws mean, worked out from them by hand: with eps = 0 the largest tie-break noise
    # among each row's maxima, with eps = 1 floor(11 * the last draw)
    q = np.random.default_rng(0).integers(0, 3, (4, N_ACTIONS)).astype(np.float32)  # many ties
    for t in range(37):
        u = at_once[t]
        greedy = [max(np.flatnonzero(q[i] == q[i].max()), key=lambda a: u[i, a]) for i in range(4)]
        assert np.asarray(epsilon_greedy_from(jnp.asarray(u), jnp.asarray(q), 0.0)).tolist() == greedy
        explore = [min(int(np.floor(u[i, N_ACTIONS + 1] * N_ACTIONS)), N_ACTIONS - 1) for i in range(4)]
        assert np.asarray(epsilon_greedy_from(jnp.asarray(u), jnp.asarray(q), 1.0)).tolist() == explore


@pytest.mark.parametrize("steps", [7, 120, 300])  # draw blocks of 1, 20 and 100 steps
def test_a_scan_with_draws_in_blocks_is_the_scan_with_a_draw_per_step(steps):
    q = jnp.asarray(np.random.default_rng(1).integers(0, 2, (3, N_ACTIONS)), jnp.float32)

    def step(total, xs):  # a carry that depends on every action, in order
        key, u = xs
        a = epsilon_greedy_from(u, q, 0.3)
        return total * 7 + jnp.sum(a), a

    def plain(total, key):
        a = epsilon_greedy(key, q, 0.3)
        return total * 7 + jnp.sum(a), a

    keys = jax.random.split(jax.random.key(5), steps)
    got = jax.jit(lambda c, k: scan_with_draws(step, c, k, 3))(jnp.int32(1), keys)
    want = jax.jit(lambda c, k: jax.lax.scan(plain, c, k))(jnp.int32(1), keys)
    assert int(got[0]) == int(want[0])
    np.testing.assert_array_equal(np.asarray(got[1]), np.asarray(want[1]))
    assert got[1].shape == (steps, 3)
