"""Benchmark: XLA compile time of the programs the tests and the experiments compile most.

    python -m experiments.bench_compile [--repeats 2]

Each program is lowered and compiled ``repeats`` times, JAX's caches cleared before each (best
time printed; the persistent compilation cache stays off, unless JAX_COMPILATION_CACHE_DIR asks
for it), on the paper's 60 x 60 map with 4 obstacles and K = 4, quick budgets (compile time
hardly depends on the budget). It runs with the experiments' compiler flags
(``experiments/xla_flags.py``: LLVM level 1), as the tests do. The DQN rows split its training
program into what the evaluation rollout and double DQN add; the rest is the learning step
inside the training scan.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import jax
import jax.numpy as jnp

import experiments.xla_flags  # noqa: F401  (must precede jax)
from experiments.common import print_header
from jaxlidar import cli
from jaxlidar.env import EnvConfig, LidarEnv, stack_maps
from jaxlidar.learners import dqn, greedy, iql
from jaxlidar.paper import protocol


def best_compile(fn, args, repeats: int) -> float:
    """Best of ``repeats`` compiles (seconds), each from a fresh lowering: JAX's in-memory caches
    are cleared first (it would otherwise hand back the executable of the first compile)."""
    times = []
    for _ in range(repeats):
        jax.clear_caches()
        lowered = fn.lower(*args)
        t0 = time.perf_counter()
        lowered.compile()
        times.append(time.perf_counter() - t0)
    return min(times)


def programs():
    """(name, jitted function, arguments) of each program measured."""
    grid, table = protocol.paper_tables()[4]
    keys = jax.random.split(jax.random.key(0), 2)
    pose_env = LidarEnv(EnvConfig(n_agents=4, episode_len=40))
    params = pose_env.make_params(grid, table=table)
    rich_env = protocol.dqn_env(4, 40)
    maps, _ = stack_maps([rich_env.make_params(grid, table=table)])
    _, state = pose_env.reset(jax.random.key(0), params)
    cfg = dqn.DQNConfig(total_steps=640, n_envs=4, learning_starts=80, buffer_size=640, curve_points=4)

    def step(key, s, p):
        return pose_env.step(key, s, jnp.zeros((4,), jnp.int32), p)

    def dqn_train(config, evaluate_after=True):
        return jax.jit(jax.vmap(dqn.make_train(rich_env, config, evaluate_after=evaluate_after), in_axes=(0, None))), (
            keys,
            maps,
        )

    return [
        ("env reset", jax.jit(pose_env.reset), (jax.random.key(0), params)),
        ("env step", jax.jit(step), (jax.random.key(0), state, params)),
        (
            "greedy solve",
            jax.jit(jax.vmap(greedy.make_solve(pose_env, greedy.LocalSearchConfig(max_sweeps=40)), in_axes=(0, None))),
            (keys, params),
        ),
        (
            "IQL train",
            jax.jit(jax.vmap(iql.make_train(pose_env, iql.IQLConfig(n_episodes=4)), in_axes=(0, None))),
            (keys, params),
        ),
        ("DQN train", *dqn_train(cfg)),
        ("DQN train, no evaluation", *dqn_train(cfg, evaluate_after=False)),
        ("DQN train, no double DQN", *dqn_train(dataclasses.replace(cfg, double=False))),
    ]


def main(argv=None) -> None:
    ap = cli.Parser(
        prog="experiments.bench_compile", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--repeats", type=int, default=2, help="compiles per program, best printed (default 2)")
    args = ap.parse_args(argv)
    if args.repeats < 1:
        raise ValueError(f"--repeats must be >= 1, got {args.repeats}")
    print_header("XLA compile time, 60 x 60 paper map (4 obstacles), K = 4")
    print(f"{'program':28s} {'compile s':>9s}")
    for name, fn, fn_args in programs():
        print(f"{name:28s} {best_compile(fn, fn_args, args.repeats):9.2f}", flush=True)


if __name__ == "__main__":
    cli.run(main, "experiments.bench_compile", compile_cache=False)  # it measures compiling, not loading
