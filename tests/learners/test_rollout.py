"""The rollout pieces the learners share: draws made at once equal the per-step draws."""

import jax
import jax.numpy as jnp
import numpy as np

from jaxlidar.actions import N_ACTIONS
from jaxlidar.learners.rollout import action_draws, epsilon_greedy, epsilon_greedy_from


def test_draws_made_at_once_are_the_per_step_draws_bit_for_bit():
    keys = jax.random.split(jax.random.key(3), 37)
    at_once = np.asarray(jax.jit(action_draws, static_argnums=1)(keys, 4))
    assert at_once.shape == (37, 4, N_ACTIONS + 2) and at_once.dtype == np.float32
    for t in range(37):
        one = np.asarray(jax.jit(lambda k: jax.random.uniform(k, (4, N_ACTIONS + 2)))(keys[t]))
        np.testing.assert_array_equal(at_once[t].view(np.uint32), one.view(np.uint32))
    # and the actions they give are those of epsilon_greedy on each step's key
    q = jnp.asarray(np.random.default_rng(0).integers(0, 3, (4, N_ACTIONS)), jnp.float32)  # many ties
    for eps in (0.0, 0.5, 1.0):
        got = [np.asarray(epsilon_greedy_from(jnp.asarray(at_once[t]), q, eps)).tolist() for t in range(37)]
        want = [np.asarray(epsilon_greedy(keys[t], q, eps)).tolist() for t in range(37)]
        assert got == want
