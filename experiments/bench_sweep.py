"""Scaling of sharded seed sweeps: IQL runs/s and memory for 1, 10, 100 and 1,000 seeds.

    python -m experiments.bench_sweep [--seeds 1 10 100 1000] [--k 2] [--memory-budget-mb 4096]
    XLA_FLAGS=--xla_force_host_platform_device_count=2 python -m experiments.bench_sweep   # 2 CPU "devices"

IQL with the paper's budget (50 episodes x 800 steps) on the 1-obstacle paper map. Per row: the chunk
the memory planner chose, XLA's bytes per device for one chunk, compile and run time apart
(``block_until_ready``), runs/s, and the process's peak resident memory so far.
"""

from __future__ import annotations

import argparse
import resource
import time

import jax
import numpy as np

import experiments.xla_flags  # noqa: F401  (must precede jax)
from experiments.common import print_header
from jaxlidar.env import EnvConfig, LidarEnv
from jaxlidar.learners import iql
from jaxlidar.maps import paper_map
from jaxlidar.paper import sharding


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", nargs="+", type=int, default=[1, 10, 100, 1000])
    ap.add_argument("--k", type=int, default=2)
    ap.add_argument("--chunk", type=int, default=250, help="at most this many runs per batch")
    ap.add_argument("--memory-budget-mb", type=int, default=4096)
    args = ap.parse_args()
    print_header(f"sharded IQL sweeps, K={args.k}, 1-obstacle paper map, 40,000 env steps per run")
    mesh = sharding.runs_mesh()
    env = LidarEnv(EnvConfig(n_agents=args.k))
    params = env.make_params(paper_map(1))
    per_run = args.k * 60 * 60 * 24 * 11 * 4
    print(
        f"{mesh.size} device(s); Q-tables {per_run / 2**20:.1f} MiB per run; budget {args.memory_budget_mb} MiB "
        "per device"
    )
    print(
        f"{'seeds':>6} {'chunk':>6} {'MiB/device':>11} {'compile s':>10} {'run s':>8} {'runs/s':>8} "
        f"{'peak RSS MiB':>13}"
    )
    train = iql.make_train(env, iql.IQLConfig())
    for n in args.seeds:
        t0 = time.perf_counter()
        fn, plan = sharding.make_sharded(train, params, mesh, n, args.chunk, args.memory_budget_mb * 2**20)
        compile_s = time.perf_counter() - t0
        keys = np.asarray(jax.random.key_data(jax.random.split(jax.random.key(0), n)))
        t0 = time.perf_counter()
        best = []
        for i in range(0, n, plan.chunk):
            raw = keys[i : i + plan.chunk]
            raw = np.concatenate([raw, np.repeat(raw[-1:], plan.chunk - len(raw), axis=0)])
            best.append(sharding.gather(jax.block_until_ready(fn(raw))).train_best_coverage[: min(plan.chunk, n - i)])
        run_s = time.perf_counter() - t0
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        assert len(np.concatenate(best)) == n
        print(
            f"{n:>6} {plan.chunk:>6} {plan.bytes_per_device / 2**20:>11.1f} {compile_s:>10.1f} {run_s:>8.1f} "
            f"{n / run_s:>8.1f} {peak:>13.0f}",
            flush=True,
        )


if __name__ == "__main__":
    main()
