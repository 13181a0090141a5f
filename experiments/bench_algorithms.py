"""Benchmark and quality check of every method on the paper grid (3 maps x K = 1..5 x seeds).

    python -m experiments.bench_algorithms [--methods greedy iql dqn_map dqn_zero_shot] [--seeds 5]

Prints wall time (compile and run apart, table builds included in the total) and, per K, mean +-
std coverage over maps x seeds next to the paper's Table II / III. Goals: IQL grid <= 30 s and
DQN (map-specific + zero-shot pre-training) <= 6 min on a 2-core CPU, including compilation.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import experiments.cpu_devices  # noqa: F401  (must precede jax: one XLA device per core)
from experiments.common import print_header
from experiments.reproduce import settings
from jaxlidar import cli
from jaxlidar.paper import methods, protocol, reported
from jaxlidar.paper.methods import METHODS

# the zero-shot DQN's mean over its test maps, beside its headline
ALSO = {"dqn_zero_shot": "test_best_coverage_mean"}


def also(method: str) -> str | None:
    """The field printed beside the method's headline: its trained policy's greedy rollout, if any."""
    return METHODS[method].frozen_policy or ALSO.get(method)


def summarise(method, records):
    print(
        f"\n## {method}: {METHODS[method].headline}"
        + (f" (and {also(method)})" if also(method) else "")
        + " in %, mean +- std over maps x seeds"
    )
    ref = reported.TABLE_III.get(method) or reported.TABLE_II.get(method)
    for k in sorted({r["K"] for r in records}):
        rows = [r for r in records if r["K"] == k]
        head = 100 * np.array([r[METHODS[method].headline] for r in rows])
        line = f"K={k}: {head.mean():5.1f} +- {head.std():4.1f}"
        if also(method):
            beside = 100 * np.array([r[also(method)] for r in rows])
            line += f"   ({also(method)} {beside.mean():5.1f} +- {beside.std():4.1f})"
        if ref:
            line += f"   paper {ref[k][0]:.1f} +- {ref[k][1]:.1f}"
        print(line)
    head = 100 * np.array([r[METHODS[method].headline] for r in records])
    line = f"average: {head.mean():5.1f} +- {head.std():4.1f}"
    if also(method):
        beside = 100 * np.array([r[also(method)] for r in records])
        line += f"   ({also(method)} {beside.mean():5.1f} +- {beside.std():4.1f})"
    print(line + (f"   paper {ref['average'][0]:.1f} +- {ref['average'][1]:.1f}" if ref else ""))


def main(argv=None) -> None:
    ap = cli.Parser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    learners = methods.learners() + methods.learners(in_paper=False)
    ap.add_argument("--methods", nargs="+", default=list(learners), choices=list(learners))
    ap.add_argument("--seeds", type=int, default=5)
    args = ap.parse_args(argv)
    st = settings(False, args.seeds)  # the paper's budgets
    print_header("algorithms on the paper grid: 3 maps x K=1..5")
    t0 = time.perf_counter()
    tables = protocol.paper_tables()
    print(f"visibility tables for the 3 maps: {time.perf_counter() - t0:.2f} s (included in every total below)")
    table_s = time.perf_counter() - t0
    for method in args.methods:
        t0 = time.perf_counter()
        records = METHODS[method].run(tables, st, ks=st["ks"], n_seeds=st["n_seeds"], episode_len=st["episode_len"])
        total = time.perf_counter() - t0 + table_s
        per_k = {r["K"]: (r["compile_s"], r["run_s"]) for r in records}
        compile_s = sum(c for c, _ in per_k.values())
        run_s = sum(r for _, r in per_k.values())
        print(f"\n{method}: total {total:.1f} s (compile {compile_s:.1f} s, run {run_s:.1f} s, {len(records)} runs)")
        summarise(method, records)


if __name__ == "__main__":
    cli.run(main, "experiments.bench_algorithms", compile_cache=False)  # its compile times are compiling, not loading
