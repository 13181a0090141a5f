"""Benchmark: env throughput against the machine's memory bandwidth and a vectorised NumPy twin.

    python -m experiments.bench_env                      # K = 1..5, batches 256..16384, 60x60 paper map
    python -m experiments.bench_env --k 4 --batches 4096 # one cell of the table
    python -m experiments.bench_env --side 128 --k 8 --batches 1024   # a 128 x 128 room, K = 8
    python -m experiments.bench_env --visibility runs --map rooms --side 512 --k 8 --batches 16 64

JAX: B env copies stepped ``steps`` times inside one jitted ``lax.scan`` over joint actions drawn
before the timed runs (int8 on the device, the NumPy twin's way: the figure is the env step's, not a
random generator's); compile time printed apart; best of 5 runs. At K = 4, B = 4096 the same
rollout with the actions drawn on the device each step is timed too (16 random bits per action
mapped to 0..10 by multiply-shift). NumPy: the same step, vectorised over the batch with bit-packed
masks and ``np.bitwise_count`` (:mod:`jaxlidar.reference.vector_env`), at K = 4, B = 4096. Goals:
>= 3,000,000 env-steps/s at K = 4, B = 4096 and >= 8x NumPy.

The memory-bandwidth limit: a step must read its K visible sets, K rows of the table (K x 113 words,
1.8 KB at K = 4 on 60 x 60); the machine's copy bandwidth is measured here (NumPy copying 256 MiB,
best of 5, bytes read + bytes written per second), and the limit is that bandwidth over the bytes a
step reads. With ``--side`` other than 60 the map is ``experiments.bench_visibility.room(side)``
(``--map room``, a room with boxes) or a floor plan of rooms at 10 cm (``--map rooms``:
:func:`jaxlidar.maps.floor_plans.random_rooms`, seed 0, rooms of at least 3 m, 0.9 m doors), and the
NumPy twin is skipped. ``--visibility``: the env's visible sets from the table (``table``), from
rays cast each step (``rays``, ``EnvConfig(visibility="rays")``) or from each cell's line of sight
kept as runs (``runs``, ``EnvConfig(visibility="runs")``); the bandwidth limit is the
table's only.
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
from jaxlidar.env import EnvConfig, LidarEnv
from jaxlidar.env.actions import N_ACTIONS
from jaxlidar.maps import paper_map
from jaxlidar.maps.floor_plans import random_rooms
from jaxlidar.reference.vector_env import NumpyVectorEnv

COPY_BYTES = 256 * 2**20
REF_K, REF_BATCH = 4, 4096
VISIBILITY = {
    "table": dict(visibility="table"),
    "rays": dict(visibility="rays"),
    "runs": dict(visibility="runs"),
}
REPEATS = 5  # best of: the VM's speed varies from one run to the next


def copy_bandwidth(repeats: int = 5) -> float:
    """Bytes per second a NumPy copy of COPY_BYTES moves (read + write), best of ``repeats``."""
    src = np.ones(COPY_BYTES // 8, np.uint64)
    dst = np.empty_like(src)
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        np.copyto(dst, src)
        best = min(best, time.perf_counter() - t0)
    return 2 * COPY_BYTES / best


def make_reset(env: LidarEnv, batch: int):
    return jax.jit(lambda key, params: jax.vmap(env.reset, (0, None))(jax.random.split(key, batch), params)[1])


def _rollout(env: LidarEnv, actions_of):
    """The timed loop: B env copies stepped once per ``xs`` item, ``actions_of(x)`` their int32[B, K]
    joint actions; returns the mean reward per step."""

    def rollout(state, xs, params):
        def body(state, x):
            _, state, reward, _, _, _ = jax.vmap(env.step, (None, 0, 0, None))(None, state, actions_of(x), params)
            return state, reward.mean()

        return jax.lax.scan(body, state, xs)[1]

    return rollout


def make_rollout(env: LidarEnv):
    """rollout(state, actions int8[steps, B, K], params) -> mean reward per step."""
    return jax.jit(_rollout(env, lambda a: a.astype(jnp.int32)))


def make_drawing_rollout(env: LidarEnv, batch: int, steps: int):
    """rollout(state, key, params): the same, the actions drawn on the device each step."""

    def actions_of(k):
        bits = jax.random.bits(k, (batch, env.config.n_agents), jnp.uint32) >> 16
        return ((bits * N_ACTIONS) >> 16).astype(jnp.int32)

    rollout = _rollout(env, actions_of)
    return jax.jit(lambda state, key, params: rollout(state, jax.random.split(key, steps), params))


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
    ap.add_argument(
        "--side", type=int, default=60, help="60: the 4-obstacle paper map; else a square room of this side"
    )
    ap.add_argument("--k", type=int, nargs="+", default=[1, 2, 3, 4, 5], help="sensors, one table row each")
    ap.add_argument(
        "--map",
        choices=("room", "rooms"),
        default="room",
        help="with --side other than 60: a room with boxes, or a floor plan of rooms",
    )
    ap.add_argument(
        "--visibility", choices=tuple(VISIBILITY), default="table", help="where the env's visible sets come from"
    )
    args = ap.parse_args()
    if args.side == 60:
        grid, what = paper_map(4), "60x60 paper map (4 obstacles)"
    elif args.map == "room":
        grid, what = room(args.side), f"{args.side}x{args.side} room"
    else:
        grid, what = (
            random_rooms((args.side, args.side), seed=0, min_room=30, door=9),
            f"{args.side}x{args.side} floor of rooms",
        )
    print_header(f"env throughput, random actions drawn beforehand, {what}, visible sets: {args.visibility}")
    bandwidth = copy_bandwidth()
    print(f"copy bandwidth (NumPy, {COPY_BYTES >> 20} MiB, read + write): {bandwidth / 1e9:.1f} GB/s")
    print(
        f"{'K':>2} {'batch':>7} {'compile+first s':>16} {'run s':>8} {'env-steps/s':>12} "
        f"{'bytes/step':>10} {'limit':>11} {'of limit':>8}"
    )
    rates = {}
    for k in args.k:
        env = LidarEnv(EnvConfig(height=args.side, width=args.side, n_agents=k, **VISIBILITY[args.visibility]))
        t0 = time.perf_counter()
        params = jax.block_until_ready(env.make_params(grid))
        if k == args.k[0]:
            made = {"table": "the visibility table", "rays": "no table", "runs": "the line-of-sight runs"}[
                args.visibility
            ]
            held = (
                f", {params.los.nbytes / 2**20:,.0f} MiB of runs, at most {params.los.max_runs} a cell"
                if params.los
                else ""
            )
            print(f"make_params (checks and {made}): {time.perf_counter() - t0:.1f} s{held}")
        row_bytes = k * env.config.n_words * 4  # the K table rows a step reads
        limit = bandwidth / row_bytes if args.visibility == "table" else float("nan")
        rollout = make_rollout(env)
        for batch in args.batches:
            state = make_reset(env, batch)(jax.random.key(0), params)
            actions = jax.random.randint(jax.random.key(1), (args.steps, batch, k), 0, N_ACTIONS, jnp.int8)
            first, best, _ = time_call(rollout, state, actions, params, repeats=REPEATS)
            rates[k, batch] = batch * args.steps / best
            print(
                f"{k:>2} {batch:>7} {first:>16.2f} {best:>8.3f} {rates[k, batch]:>12,.0f} "
                f"{row_bytes:>10,} {limit:>11,.0f} {rates[k, batch] / limit:>8.0%}",
                flush=True,
            )
            if (
                args.visibility != "table"
            ):  # the step's scratch grows with the map's cells (a table-backed step reads rows)
                memory = rollout.lower(state, actions, params).compile().memory_analysis()
                if memory is not None:
                    print(
                        f"   XLA's scratch for the rollout: {memory.temp_size_in_bytes / 2**20:,.0f} MiB "
                        f"({memory.temp_size_in_bytes / batch / 2**20:,.1f} MiB an env copy)",
                        flush=True,
                    )
            if (k, batch) == (REF_K, REF_BATCH):
                first, best, _ = time_call(
                    make_drawing_rollout(env, batch, args.steps), state, jax.random.key(1), params, repeats=REPEATS
                )
                print(
                    f"   (the same with the actions drawn on the device each step: {batch * args.steps / best:,.0f} "
                    f"env-steps/s, compile+first {first:.2f} s)",
                    flush=True,
                )
                if args.side == 60 and args.visibility == "table":
                    np_rate = numpy_rate(env, params, batch, max(20, args.steps // 4))
                    print(
                        f"   numpy vectorised twin, K={k}, batch {batch}: {np_rate:,.0f} env-steps/s; "
                        f"jax / numpy: {rates[k, batch] / np_rate:.1f}x",
                        flush=True,
                    )


if __name__ == "__main__":
    main()
