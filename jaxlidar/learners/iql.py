"""Independent Q-Learning (paper Sec. III-B1): one tabular Q per sensor, shared team reward.

Q has shape float32[K, H*W*n_dirs, 11]; agent i's state is its own pose index. Budget: the paper's
E x M x T = 10 x 5 x 800 env steps, read as ``n_episodes = E * M = 50`` episodes of ``T = 800``
steps, every episode restarting from the run's start poses (drawn from the run's key; with
``n_starts`` > 1 the run draws that many start configurations and episodes go through them, a
multi-start reading of E x M x T with M = 5 starts, kept as an option: see the README). Epsilon
decays exponentially per episode from eps_start to eps_end (0.40 -> 0.03). Truncation at T is a
time limit, so the TD target still bootstraps. Greedy action ties are broken uniformly at random
(with an all-zero initial Q, first-index tie-breaking would make every agent walk east).

Two readings of "the placement IQL found" are reported. ``train_best_*``: the best joint pose
visited during training (what a placement method run for a budget outputs; the paper's figures
quote a "best coverage"). ``final_*`` / ``best_*``: a greedy (eps = 0, random tie-break) rollout
of T steps from the start poses after training: its last state and the best state along the way.

``make_train(env, config) -> train(key, params)`` is pure:
``jax.jit(jax.vmap(train, in_axes=(0, None)))(keys, params)`` runs seeds, and vmapping over
``EnvParams`` too runs maps of one size at once (:func:`make_train_on_maps`).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
from flax import struct

from jaxlidar.env import EnvParams, LidarEnv
from jaxlidar.env.actions import N_ACTIONS
from jaxlidar.env.reward import nan_unless_finite
from jaxlidar.fp import rounded
from jaxlidar.learners.keys import split_run_key
from jaxlidar.learners.rollout import Rollout, epsilon_greedy_from, greedy_rollout, keep_best, scan_with_draws
from jaxlidar.validation import check_bool, check_int, check_real, check_type
from jaxlidar.visibility.memory import memory_budget_bytes, q_table_bytes

# Q-tables a run holds at once in its loops (the episode scan's carry, the step scan's, the TD
# update's result; XLA updates in place where it can): the bound the check below and
# jaxlidar.sites.learners' memory plan assume
Q_COPIES = 3


@dataclasses.dataclass(frozen=True)
class IQLConfig:
    """Hyperparameters (paper defaults). n_episodes * episode_len = the env-step budget."""

    alpha: float = 0.10
    gamma: float = 0.95
    eps_start: float = 0.40
    eps_end: float = 0.03
    n_episodes: int = 50
    n_starts: int = 1  # start configurations per run (1: every episode restarts from the same poses)
    start_order: str = "blocks"  # "blocks": E episodes per start in turn; "cycle": starts alternate
    eval_steps: int | None = None  # default: the env's episode length
    return_q: bool = False  # return the Q tables (K * S * 11 floats per run)
    unroll: int = 1  # lax.scan unroll of the step loop (speed only; results are identical)

    def __post_init__(self):
        check_real(self.alpha, "alpha", 0.0, 1.0, low_open=True)
        check_real(self.gamma, "gamma", 0.0, 1.0)
        check_real(self.eps_start, "eps_start", 0.0, 1.0)
        check_real(self.eps_end, "eps_end", 0.0, self.eps_start)
        check_int(self.n_episodes, "n_episodes", 1)
        check_int(self.unroll, "unroll", 1)
        check_bool(self.return_q, "return_q")
        check_int(self.n_starts, "n_starts", 1, self.n_episodes)
        if self.start_order not in ("blocks", "cycle"):
            raise ValueError(f"start_order must be 'blocks' or 'cycle', got {self.start_order!r}")
        if self.eval_steps is not None:
            check_int(self.eval_steps, "eval_steps", 1)


@struct.dataclass
class IQLResult(Rollout):
    """The greedy evaluation rollout (see :class:`Rollout`) plus training: train_curve
    float32[n_episodes] mean coverage per training episode; train_best_coverage,
    train_best_overlap float32, train_best_pose int32[K, 3]: the best joint pose visited while
    training; q float32[K, S, 11] (only with return_q, else None)."""

    train_curve: jax.Array = None
    train_best_coverage: jax.Array | None = None
    train_best_overlap: jax.Array | None = None
    train_best_pose: jax.Array | None = None
    q: jax.Array | None = None


def epsilon_schedule(config: IQLConfig) -> jax.Array:
    """float32[n_episodes]: eps_start * (eps_end / eps_start) ** (e / (n_episodes - 1))."""
    e = jnp.arange(config.n_episodes, dtype=jnp.float32) / max(config.n_episodes - 1, 1)
    if config.eps_start == 0.0:
        return jnp.zeros((config.n_episodes,), jnp.float32)
    return (config.eps_start * (config.eps_end / config.eps_start) ** e).astype(jnp.float32)


def episode_starts(config: IQLConfig) -> jax.Array:
    """int32[n_episodes]: which of the run's n_starts start configurations each episode begins at."""
    e = jnp.arange(config.n_episodes, dtype=jnp.int32)
    return e * config.n_starts // config.n_episodes if config.start_order == "blocks" else e % config.n_starts


def td_update(q, s, a, r, s2, alpha, gamma):
    """Eq. 3 for every agent i at once: Q_i(s_i, a_i) <- (1 - alpha) Q_i(s_i, a_i)
    + alpha (r + gamma max_a' Q_i(s2_i, a')). q float32[K, S, 11]; s, a, s2 int32[K]; r float32."""
    agents = jnp.arange(q.shape[0])
    target = r + rounded(gamma * jnp.max(q[agents, s2], axis=-1))
    return q.at[agents, s, a].set(rounded((1.0 - alpha) * q[agents, s, a]) + rounded(alpha * target))


def make_train(env: LidarEnv, config: IQLConfig = IQLConfig()):
    """Returns pure ``train(key, params) -> IQLResult``; ValueError at once where one run's
    Q-tables (:data:`Q_COPIES` of them) would not fit the memory budget
    (:func:`~jaxlidar.visibility.memory_budget_bytes`; seeds vmapped together multiply it)."""
    check_type(env, LidarEnv, "env")
    check_type(config, IQLConfig, "config")
    if config.n_starts > 1 and env.config.start == "fixed":
        raise ValueError(
            "n_starts must be 1 with EnvConfig(start='fixed') (every episode starts at params.start), got "
            f"{config.n_starts}"
        )
    k = env.config.n_agents
    n_states = env.config.height * env.config.width * env.config.sensor.n_dirs
    q_bytes, budget = q_table_bytes(k, n_states, N_ACTIONS), memory_budget_bytes()
    if Q_COPIES * q_bytes > budget:  # before anything is traced: the Q-tables grow with the map, the budget does not
        raise ValueError(
            f"IQL's Q-tables on a {env.config.height} x {env.config.width} map with K = {k} take "
            f"{q_bytes / 2**30:,.2f} GiB a copy (K x H W n_dirs x {N_ACTIONS} float32), {Q_COPIES} copies a run, over "
            f"the memory budget of {budget / 2**30:,.2f} GiB (JAXLIDAR_MEMORY_BUDGET_MB): use a smaller map, fewer "
            f"headings or sensors, or greedy / the optimiser"
        )
    horizon = env.config.episode_len
    eval_steps = config.eval_steps or horizon
    eps = epsilon_schedule(config)
    agents = jnp.arange(k)

    def train(key: jax.Array, params: EnvParams) -> IQLResult:
        keys = split_run_key(key)
        if config.n_starts == 1:  # the paper protocol (bit-identical to earlier releases for start="random")
            starts = env.initial_pose(keys.start, params)[None]
        else:
            starts = jax.vmap(env.sample_start, in_axes=(0, None))(
                jax.random.split(keys.start, config.n_starts), params
            )
        start = starts[0]  # the greedy evaluation rolls out from the first start
        first = env.state_from_pose(start, params, 0)

        def episode(carry, xs):
            q, best = carry
            ep_key, epsilon, w = xs
            s0 = env.state_from_pose(starts[w], params, 0)
            obs0 = env.observe(s0, params)

            def step(carry, xs):
                q, obs, state, best = carry
                step_key, u = xs
                a = epsilon_greedy_from(u, q[agents, obs.state_index], epsilon)
                obs2, state2, r, _, _, _ = env.step(step_key, state, a, params)
                q = td_update(q, obs.state_index, a, r, obs2.state_index, config.alpha, config.gamma)
                return (q, obs2, state2, keep_best(best, state2)), state2.coverage

            init = (q, obs0, s0, best)
            step_keys = jax.random.split(ep_key, horizon)
            (q, _, _, best), cov = scan_with_draws(step, init, step_keys, k, config.unroll)
            return (q, best), jnp.mean(cov)

        q0 = jnp.zeros((k, n_states, N_ACTIONS), jnp.float32)
        xs = (jax.random.split(keys.train, config.n_episodes), eps, episode_starts(config))
        (q, best), curve = jax.lax.scan(episode, (q0, first), xs)
        result = evaluate(env, q, params, start, keys.eval, eval_steps)
        return nan_unless_finite(
            result.replace(
                train_curve=curve,
                train_best_coverage=best.coverage,
                train_best_overlap=best.overlap,
                train_best_pose=best.pose,
                q=q if config.return_q else None,
            ),
            params.reward,
        )

    return train


def evaluate(env: LidarEnv, q: jax.Array, params: EnvParams, start: jax.Array, key: jax.Array, steps: int) -> IQLResult:
    """Greedy (eps = 0) rollout of ``steps`` steps from ``start``: final and best coverage."""
    agents = jnp.arange(env.config.n_agents)
    rollout = greedy_rollout(env, lambda obs: q[agents, obs.state_index], params, start, key, steps)
    return IQLResult(**rollout.fields())


def make_train_on_maps(env: LidarEnv, config: IQLConfig = IQLConfig()):
    """``train(keys int[M, S], params batched over M maps) -> IQLResult[M, S]``: maps x seeds."""
    train = make_train(env, config)
    return jax.vmap(jax.vmap(train, in_axes=(0, None)), in_axes=(0, 0))
