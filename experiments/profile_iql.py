"""Where IQL's training step spends its time: XLA's per-kernel trace of the sweep's program.

    python -m experiments.profile_iql [--seeds 250] [--episodes 2] [--k 2]

IQL with the paper's hyperparameters on the 1-obstacle paper map, ``--seeds`` runs vmapped on one
CPU device (the sweep's batch per device is 125-250), ``--episodes`` episodes of 800 steps. The
program is compiled and run once untraced (warm), then run under ``jax.profiler.trace`` with
XLA's per-kernel trace events (``--xla_cpu_enable_xprof_traceme``). Printed: the wall time of
the traced and untraced runs, the kernels that ran once a run apart (the Q-tables' zero fill is
most of them), then the other kernels' time per env step (the training episodes' and the greedy evaluation's) grouped
by what they are (by XLA's fusion names: gathers,
scatters, reductions, the random generator's additions, copies/conversions, the rest) and the
ten largest kernels. The numbers of the run are not changed by tracing.
"""

from __future__ import annotations

import os

os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + " --xla_cpu_enable_xprof_traceme=true").strip()

import argparse  # noqa: E402
import collections  # noqa: E402
import gzip  # noqa: E402
import json  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import jax  # noqa: E402

import experiments.xla_flags  # noqa: E402,F401  (must precede jax)
from experiments.common import print_header  # noqa: E402
from jaxlidar import cli  # noqa: E402
from jaxlidar.env import EnvConfig, LidarEnv  # noqa: E402
from jaxlidar.learners import iql  # noqa: E402
from jaxlidar.maps import paper_map  # noqa: E402
from jaxlidar.validation import check_int  # noqa: E402

# XLA's CPU fusion names say what a kernel does: the first group with a word in the name
GROUPS = (
    (("scatter",), "scatter"),
    (("gather",), "gather"),
    (("reduce",), "reductions (max, argmax, sums)"),
    (("broadcast_add",), "random generator (threefry additions)"),
    (("copy", "convert", "concatenate"), "copies, conversions, concatenations"),
)


def kernel_times(trace_dir: Path) -> tuple[collections.Counter, collections.Counter]:
    """({kernel name: microseconds}, {kernel name: executions}) over the trace's complete events,
    XLA's kernels only (not the Python frames, ``$...``, nor the executor and loop events that
    contain kernels)."""
    trace = json.load(gzip.open(next(trace_dir.rglob("*.json.gz"))))
    times, counts = collections.Counter(), collections.Counter()
    for event in trace["traceEvents"] if isinstance(trace, dict) else trace:
        name = event.get("name", "")
        if event.get("ph") == "X" and not name.startswith(("$", "ThunkExecutor", "while")):
            times[name] += event.get("dur", 0)
            counts[name] += 1
    return times, counts


def group_of(name: str) -> str:
    return next((label for words, label in GROUPS if any(w in name for w in words)), "the rest")


def main(argv=None) -> None:
    ap = cli.Parser(
        prog="experiments.profile_iql", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--seeds", type=int, default=250)
    ap.add_argument("--episodes", type=int, default=2)
    ap.add_argument("--k", type=int, default=2)
    args = ap.parse_args(argv)
    check_int(args.seeds, "--seeds", 1, 4096)
    check_int(args.episodes, "--episodes", 1, 50)
    check_int(args.k, "--k", 1, 5)
    print_header(
        f"IQL's training step, kernel by kernel: K={args.k}, {args.seeds} runs on one device, "
        f"{args.episodes} episodes of 800 steps, 1-obstacle paper map"
    )
    env = LidarEnv(EnvConfig(n_agents=args.k))
    params = env.make_params(paper_map(1))
    keys = jax.random.split(jax.random.key(0), args.seeds)
    train = jax.jit(jax.vmap(iql.make_train(env, iql.IQLConfig(n_episodes=args.episodes)), in_axes=(0, None)))
    compiled = train.lower(keys, params).compile()
    jax.block_until_ready(compiled(keys, params))
    t0 = time.perf_counter()
    jax.block_until_ready(compiled(keys, params))
    untraced = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as folder:
        with jax.profiler.trace(folder, create_perfetto_trace=True):
            t0 = time.perf_counter()
            jax.block_until_ready(compiled(keys, params))
            traced = time.perf_counter() - t0
        times, counts = kernel_times(Path(folder))
    steps = (args.episodes + 1) * env.config.episode_len  # the training episodes and the greedy evaluation
    once = sum(times.pop(name) for name in [n for n, c in counts.items() if c == 1])  # the zero Q-tables among them
    total = sum(times.values())
    print(
        f"run: {untraced:.3f} s untraced, {traced:.3f} s traced; kernels run once (the Q-tables' zero fill): "
        f"{once / 1e6:.3f} s; "
        f"every other kernel: {total / 1e6:.3f} s over {steps} steps a run (training and the greedy evaluation), "
        f"{total / steps:.1f} us a step of all {args.seeds} runs ({steps * args.seeds / total:.2f} M env-steps/s)"
    )
    groups = collections.Counter()
    for name, us in times.items():
        groups[group_of(name)] += us
    for label, us in groups.most_common():
        print(f"  {label:<40} {us / steps:>8.1f} us a step {100 * us / total:>6.1f}%")
    print("largest kernels:")
    for name, us in times.most_common(10):
        print(f"  {name:<40} {us / steps:>8.1f} us a step {100 * us / total:>6.1f}%")


if __name__ == "__main__":
    cli.run(main, "experiments.profile_iql")
