"""Benchmark: env throughput, K = 4, random actions, 60x60 table-backed paper map (4 obstacles).

    python -m experiments.bench_env [--steps 200]
    python -m experiments.bench_env --side 128 --k 8 --batches 1024   # a 128 x 128 room, K = 8

JAX: B env copies stepped ``steps`` times inside one jitted ``lax.scan``, actions drawn on device
each step (16 random bits per action mapped to 0..10 by multiply-shift, bias < 2e-4: cheaper than
``jax.random.randint``, which would cost about a sixth of the step); compile time printed apart;
best of 3 runs. NumPy: the same step, vectorised over the
batch with bit-packed masks and ``np.bitwise_count`` (jaxlidar.reference.vector_env). Goal:
>= 1,000,000 env-steps/s at B = 4096 and >= 5x NumPy. With ``--side`` other than 60 the map is
``experiments.bench_visibility.room(side)`` (still table-backed) and the NumPy twin is skipped.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import jax
import jax.numpy as jnp
import numpy as np

from experiments.bench_visibility import room
from experiments.common import print_header, time_call
from jaxlidar.actions import N_ACTIONS
from jaxlidar.env import EnvConfig, LidarEnv
from jaxlidar.maps import paper_map
from jaxlidar.reference.vector_env import NumpyVectorEnv

def make_reset(env: LidarEnv, batch: int):
    return jax.jit(lambda key, params: jax.vmap(env.reset, (0, None))(jax.random.split(key, batch), params)[1])


def make_rollout(env: LidarEnv, batch: int, steps: int):
    def rollout(state, key, params):
        def body(state, k):
            bits = jax.random.bits(k, (batch, env.config.n_agents), jnp.uint32) >> 16
            actions = ((bits * N_ACTIONS) >> 16).astype(jnp.int32)
            _, state, reward, _, _, _ = jax.vmap(env.step, (None, 0, 0, None))(k, state, actions, params)
            return state, reward.mean()

        _, rewards = jax.lax.scan(body, state, jax.random.split(key, steps))
        return rewards

    return jax.jit(rollout)


def numpy_rate(env: LidarEnv, params, batch: int, steps: int) -> float:
    weights = dataclasses.asdict(params.reward)
    vec = NumpyVectorEnv(np.asarray(params.grid), np.asarray(params.table), env.config.sensor.n_dirs, weights)
    rng = np.random.default_rng(0)
    _, state = jax.vmap(env.reset, (0, None))(jax.random.split(jax.random.key(0), batch), params)
    poses = np.asarray(state.pose)
    cov, _ = vec.measure(poses)
    actions = rng.integers(0, N_ACTIONS, (steps, batch, env.config.n_agents))
    t0 = time.perf_counter()
    for t in range(steps):
        poses, cov, _, _ = vec.step(poses, cov, actions[t])
    return batch * steps / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=200, help="env steps per copy per timed run")
    ap.add_argument("--batches", type=int, nargs="+", default=[256, 1024, 4096, 16384])
    ap.add_argument("--side", type=int, default=60, help="60: the 4-obstacle paper map; else a square room of this side")
    ap.add_argument("--k", type=int, default=4, help="sensors")
    args = ap.parse_args()
    grid = paper_map(4) if args.side == 60 else room(args.side)
    what = "60x60 paper map (4 obstacles)" if args.side == 60 else f"{args.side}x{args.side} room"
    print_header(f"env throughput, K={args.k}, random actions, {what}, table-backed")
    env = LidarEnv(EnvConfig(height=args.side, width=args.side, n_agents=args.k))
    t0 = time.perf_counter()
    params = jax.block_until_ready(env.make_params(grid))
    print(f"make_params (checks and the visibility table): {time.perf_counter() - t0:.1f} s")
    print(f"{'batch':>7} {'compile+first s':>16} {'run s':>8} {'env-steps/s':>14} {'reset ms':>9}")
    rates = {}
    for batch in args.batches:
        _, reset_s, state = time_call(make_reset(env, batch), jax.random.key(0), params)
        first, best, _ = time_call(make_rollout(env, batch, args.steps), state, jax.random.key(1), params)
        rates[batch] = batch * args.steps / best
        print(f"{batch:>7} {first:>16.2f} {best:>8.3f} {rates[batch]:>14,.0f} {reset_s * 1e3:>9.2f}")
    ref_batch = 4096
    if args.side != 60:
        return
    np_rate = numpy_rate(env, params, ref_batch, max(20, args.steps // 4))
    print(f"numpy vectorised baseline, batch {ref_batch}: {np_rate:,.0f} env-steps/s")
    if ref_batch in rates:
        print(f"jax / numpy at batch {ref_batch}: {rates[ref_batch] / np_rate:.1f}x")


if __name__ == "__main__":
    main()
