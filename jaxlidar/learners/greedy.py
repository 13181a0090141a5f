"""Greedy baselines (paper Eq. 5-7) on a table-backed env.

* :func:`static_greedy` - classic sequential greedy over every pose of the map (Eq. 7): K rounds,
  each picks the pose whose visible set adds the most uncovered target cells (a popcount per pose).
* :func:`make_solve` - the local-search greedy baseline (Eq. 5-6): from the run's start poses,
  sweeps over the sensors, each taking the action that maximises its one-step score J_i, until
  coverage reaches the static-greedy coverage tau, or a sweep changes nothing, or ``max_sweeps``.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
from flax import struct

from jaxlidar.env import EnvParams, LidarEnv, transition
from jaxlidar.env import reward as rw
from jaxlidar.env.actions import N_ACTIONS, STAY
from jaxlidar.fp import rounded
from jaxlidar.learners.keys import split_run_key
from jaxlidar.validation import check_int, check_type
from jaxlidar.visibility import pose_of
from jaxlidar.visibility.bits import popcount

# Actions in the order ties are broken: staying wins a tie, so a converged sweep changes nothing.
_TIE_ORDER = jnp.array([STAY] + [a for a in range(N_ACTIONS) if a != STAY], jnp.int32)


@struct.dataclass
class GreedyResult:
    """pose int32[K, 3]; coverage, overlap float32; sweeps int32 (local search only);
    coverage_curve float32[max_sweeps + 1] coverage after each sweep (last value repeated after
    the stop); tau float32 the static-greedy threshold; start_pose int32[K, 3] where the local
    search started (local search only)."""

    pose: jax.Array
    coverage: jax.Array
    overlap: jax.Array
    sweeps: jax.Array = None
    coverage_curve: jax.Array = None
    tau: jax.Array = None
    start_pose: jax.Array = None


def static_greedy(env: LidarEnv, params: EnvParams) -> GreedyResult:
    """Eq. 7 over every pose a sensor may take (its cell mountable; with several sensor models,
    its own model's headings; not a pose taken already): K rounds, ties to the lowest pose index.
    Needs a table-backed env."""
    cfg = env.config
    if cfg.visibility != "table":
        raise ValueError("static_greedy needs a table-backed env (EnvConfig(visibility='table'))")
    table = params.table
    per_cell = cfg.n_models * cfg.sensor.n_dirs
    rows = jnp.arange(table.shape[0])
    mountable = params.mount.reshape(-1)[rows // per_cell]  # bool[rows]

    def pick(carry, agent):
        covered, taken = carry
        allowed = (
            mountable
            if cfg.n_models == 1
            else mountable & ((rows % per_cell) // cfg.sensor.n_dirs == params.agent_model[agent])
        )
        # a pose already taken adds nothing, so it can win only when nothing adds anything: then
        # the next sensor takes another allowed pose, not the same one again
        gains = jnp.where(allowed & ~taken, popcount(table & ~covered[None]), -1)  # (n_poses,)
        best = jnp.argmax(gains)
        return (covered | table[best], taken.at[best].set(True)), best

    start = (jnp.zeros((cfg.n_words,), jnp.uint32), jnp.zeros(table.shape[0], bool))
    _, picks = jax.lax.scan(pick, start, jnp.arange(cfg.n_agents))
    c, o = rw.coverage_and_overlap(table[picks], params.n_target)
    pose = pose_of(picks, cfg.width, per_cell, height=cfg.height)
    if cfg.n_models > 1:  # model m's heading d is row m * n_dirs + d of its cell
        pose = pose.at[:, 2].set(pose[:, 2] % cfg.sensor.n_dirs)
    return GreedyResult(pose=pose, coverage=c, overlap=o)


def one_step_scores(env: LidarEnv, state, agent: int, params: EnvParams) -> tuple[jax.Array, object]:
    """J_i(s, a) of Eq. 5 for every action a of sensor ``agent`` (others stay): float32[11],
    and the 11 successor states (a batched EnvState)."""
    k = env.config.n_agents
    p = params.reward

    def score(a):
        actions = jnp.full((k,), STAY, jnp.int32).at[agent].set(a)
        nxt, mv = transition(env.config, state, actions, params)
        xi, _ = rw.colliding_pairs(mv.pose[:, :2])
        j = (
            (nxt.coverage - state.coverage)
            - p.w_move * mv.moved[agent]
            - p.w_rot * mv.rotated[agent]
            - p.w_invalid * mv.invalid[agent]
            - rounded(p.w_collide * xi)  # no FMA: see jaxlidar.fp
        )
        if k >= 2:
            j = j + rounded(rw.band_reward(nxt.overlap, p))
        return j.astype(jnp.float32), nxt

    return jax.vmap(score)(jnp.arange(N_ACTIONS, dtype=jnp.int32))


@dataclasses.dataclass(frozen=True)
class LocalSearchConfig:
    """max_sweeps: at most this many time steps t (each one sweep over all K sensors)."""

    max_sweeps: int = 800

    def __post_init__(self):
        check_int(self.max_sweeps, "max_sweeps", 1)


def make_sweep(env: LidarEnv, params: EnvParams):
    """``sweep(state) -> state``: one time step of Eq. 6, sensor by sensor, each taking argmax J_i.

    Since J_i(a) - J_i(stay) = Phi(s') - Phi(s) - penalties(a) with
    Phi = C + [K >= 2] R_band(O) - w_collide * Xi, a sweep never lowers Phi.
    """

    def sweep(state):
        for i in range(env.config.n_agents):  # coordinate-wise, Eq. 6: s^(i) = T_i(s^(i-1), a*)
            scores, successors = one_step_scores(env, state, i, params)
            best = _TIE_ORDER[jnp.argmax(scores[_TIE_ORDER])]
            state = jax.tree.map(lambda x: x[best], successors)
        return state

    return sweep


def make_solve(env: LidarEnv, config: LocalSearchConfig = LocalSearchConfig()):
    """Returns a pure ``solve(key, params) -> GreedyResult``; the start poses come from the key's
    start stream (:func:`~jaxlidar.learners.keys.split_run_key`, as for IQL and DQN: the same seed
    gives every method the same start), and tau is the static-greedy coverage of the map.

    Many seeds: ``jax.jit(jax.vmap(solve, in_axes=(0, None)))(keys, params)``; maps too by
    vmapping over params.
    """
    check_type(env, LidarEnv, "env")
    check_type(config, LocalSearchConfig, "config")

    def solve(key: jax.Array, params: EnvParams) -> GreedyResult:
        tau = static_greedy(env, params).coverage
        sweep = make_sweep(env, params)
        start = env.initial_pose(split_run_key(key).start, params)
        state = env.state_from_pose(start, params, 0)
        curve0 = jnp.full((config.max_sweeps + 1,), state.coverage)

        def cond(carry):
            state, t, changed, _ = carry
            return (t < config.max_sweeps) & changed & (state.coverage < tau)

        def body(carry):
            state, t, _, curve = carry
            nxt = sweep(state)
            changed = jnp.any(nxt.pose != state.pose)
            curve = jnp.where(jnp.arange(config.max_sweeps + 1) > t, nxt.coverage, curve)
            return nxt, t + 1, changed, curve

        state, t, _, curve = jax.lax.while_loop(cond, body, (state, jnp.int32(0), jnp.bool_(True), curve0))
        return rw.nan_unless_finite(
            GreedyResult(
                pose=state.pose,
                coverage=state.coverage,
                overlap=state.overlap,
                sweeps=t,
                coverage_curve=curve,
                tau=tau,
                start_pose=start,
            ),
            params.reward,
        )

    return solve
