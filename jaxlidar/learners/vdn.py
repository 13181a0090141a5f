"""VDN, a cooperative baseline the paper does not have (Sunehag et al., "Value-Decomposition
Networks For Cooperative Multi-Agent Learning", AAMAS 2018).

The paper's learners are independent: each DQN (or IQL table) fits the *team* reward as if the
other sensors were part of the environment, so every agent is credited with its teammates' moves.
VDN keeps the same K networks, observations, replay, schedule and greedy evaluation as
:mod:`jaxlidar.learners.dqn` and changes one thing, the TD loss: the team's value is the sum of
the agents' values, Q_tot(o, a) = sum_i Q_i(o_i, a_i), and it alone is fitted to the team target

    y = r + gamma * sum_i Q_i^target(o'_i, argmax_a Q_i(o'_i, a))     (Double DQN, as DQN here)
    loss = mean over the batch of Huber(Q_tot(o, a) - y)

so each network's gradient is the team's TD error, not its own. Acting stays decentralised (each
sensor takes the argmax of its own Q_i, which maximises the sum). Why VDN rather than IPPO: it
isolates the effect of credit assignment against the paper's DQN (same budget, networks and
hyperparameters; with K = 1 it *is* that DQN, tested bit for bit), and value decomposition is
what cooperative benchmarks with a shared reward and discrete actions favour among off-policy
methods (Papoudakis et al., "Benchmarking Multi-Agent Deep RL Algorithms in Cooperative Tasks",
NeurIPS 2021 Datasets: VDN and QMIX lead the value-based methods on most tasks).

``make_train(env, config) -> train(key, maps) -> DQNResult``, pure; seeds run as
``jax.vmap(train, in_axes=(0, None))``, exactly as DQN's.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import optax

from jaxlidar.env import LidarEnv
from jaxlidar.learners import dqn
from jaxlidar.learners.dqn import DQNConfig


def team_td_loss(config: DQNConfig):
    """``loss(q_taken, q_next, reward)``, q_taken and q_next float32[B, K], reward float32[B]:
    Huber(sum_i q_taken_i - (r + gamma sum_i q_next_i)), averaged over the batch."""

    def loss(q_taken, q_next, reward):
        y = jax.lax.stop_gradient(reward + config.gamma * jnp.sum(q_next, axis=-1))
        return jnp.mean(optax.huber_loss(jnp.sum(q_taken, axis=-1), y, delta=config.huber_delta))

    return loss


def make_train(env: LidarEnv, config: DQNConfig = DQNConfig(), evaluate_after: bool = True):
    """DQN's training loop (see :func:`jaxlidar.learners.dqn.make_train`) with the team TD loss."""
    return dqn.make_train(env, config, evaluate_after, td_loss=team_td_loss)
