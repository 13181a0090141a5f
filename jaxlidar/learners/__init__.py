"""Learners: pure, jitted placement methods, one per file, each ``make_train(env, config) -> train(key, params)``
(Greedy's is ``make_solve``), so seeds and maps run as ``jax.jit(jax.vmap(train))``.

* :mod:`~jaxlidar.learners.greedy`: static greedy (Eq. 7) and local-search greedy (Eq. 5-6).
* :mod:`~jaxlidar.learners.iql`: independent tabular Q-learning (batched Q-tables).
* :mod:`~jaxlidar.learners.dqn`: DQN in Flax + optax, map-specific and zero-shot.
* :mod:`~jaxlidar.learners.vdn`: VDN, beyond the paper: DQN's loop with a value-decomposed team TD loss.
* :mod:`~jaxlidar.learners.replay`: the ring replay buffer DQN uses.
* :mod:`~jaxlidar.learners.rollout`: epsilon-greedy, best-state tracking, the greedy evaluation rollout.
* :mod:`~jaxlidar.learners.keys`: how a run's key splits into start, training and evaluation streams.

Beyond the paper, the gain network that transfers to unseen maps lives in :mod:`jaxlidar.gain`.

Certified optimisers (host-side, with time limits and proofs) live apart, in :mod:`jaxlidar.optimum`.
"""
