"""How far tabular IQL stays useful as the map grows, on the paper's budget.

    python -m experiments.iql_scale [--sides 60 96 128] [--k 4] [--seeds 3]
    python -m experiments.iql_scale --visibility runs --sides 128 256   # past the table

IQL with the paper's hyperparameters and budget (50 episodes x 800 env steps per run) on square
rooms of growing side (``experiments.bench_visibility.room``: a few random boxes), against lazy
greedy + 1-swap on the same table, which needs no training. Per side: IQL's Q-tables per run
(K x H W n_dirs x 11 float32), the best placement IQL visited and its trained policy's
placement (mean over seeds, % of free cells), greedy + 1-swap's, IQL's best as a fraction of
greedy + 1-swap's, and the wall times (IQL: compile apart; greedy + 1-swap: after the table).
The Q-table grows with the map while the step budget does not, so the share of state-actions
IQL ever visits falls as 1 / (H W): the question is where that starts to cost coverage.

``--visibility runs``: no table; IQL trains on the runs-backed env (``EnvConfig(visibility="runs")``, the
same visible sets, so the same numbers where both run) with the same run
keys as :func:`jaxlidar.paper.protocol.run_iql`, and greedy + 1-swap runs on the streamed sets
(:func:`jaxlidar.optimum.streamed.greedy_and_swap`: the cells the table's
:func:`~jaxlidar.optimum.heuristics.greedy_then_swap` covers, where no table fits).
"""

from __future__ import annotations

import time

import jax
import numpy as np

import experiments.cpu_devices  # noqa: F401  (must precede jax: one XLA device per core)
from experiments.bench_visibility import room
from experiments.common import print_header
from jaxlidar import cli
from jaxlidar.env import EnvConfig, LidarEnv
from jaxlidar.learners import iql
from jaxlidar.optimum import streamed
from jaxlidar.optimum.heuristics import greedy_then_swap
from jaxlidar.paper import protocol
from jaxlidar.validation import check_int
from jaxlidar.visibility import SensorConfig, los_sets, visibility_table

MAX_SIDE = {
    "table": 200,
    "runs": 512,
}  # the table's memory; the streamed greedy's gain passes over a room's cells in sight


def runs_row(grid, k: int, n_seeds: int) -> tuple[list[dict], int, float]:
    """(IQL's records as run_iql's, greedy + 1-swap's cells, its seconds) without a table."""
    env = LidarEnv(EnvConfig(height=grid.shape[0], width=grid.shape[1], n_agents=k, visibility="runs"))
    params = env.make_params(grid)
    train = jax.jit(jax.vmap(iql.make_train(env), in_axes=(0, None)))
    keys = protocol.run_keys(0, 1, n_seeds)[0]
    t0 = time.perf_counter()
    compiled = train.lower(keys, params).compile()
    t1 = time.perf_counter()
    res = jax.block_until_ready(compiled(keys, params))
    t2 = time.perf_counter()
    recs = [
        dict(
            train_best_coverage=float(res.train_best_coverage[s]),
            final_coverage=float(res.final_coverage[s]),
            compile_s=t1 - t0,
            run_s=t2 - t1,
        )
        for s in range(n_seeds)
    ]
    t3 = time.perf_counter()
    sets = los_sets.build(grid, SensorConfig(), np.argwhere(~grid))
    return recs, streamed.greedy_and_swap(sets, k), time.perf_counter() - t3


def main(argv=None) -> None:
    ap = cli.Parser(prog="experiments.iql_scale", description=__doc__)
    ap.add_argument("--sides", nargs="+", type=int, default=[60, 96, 128])
    ap.add_argument("--k", type=int, default=4)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument(
        "--visibility",
        choices=tuple(MAX_SIDE),
        default="table",
        help="the env's visible sets: the table, "
        "or (past it) each cell's line of sight as runs, with greedy + 1-swap on the streamed sets",
    )
    args = ap.parse_args(argv)
    for side in args.sides:
        check_int(side, "--sides", 4, MAX_SIDE[args.visibility])
    check_int(args.k, "--k", 1, 8)
    check_int(args.seeds, "--seeds", 1, 50)
    cli.check_unique(args.sides, "--sides")
    print_header(
        f"tabular IQL against map size: K={args.k}, {args.seeds} seeds, 50 x 800 env steps per run, "
        f"visible sets: {args.visibility}"
    )
    n_dirs = SensorConfig().n_dirs
    print(
        f"{'side':>5} {'Q MB/run':>9} {'IQL best %':>11} {'IQL policy %':>13} {'greedy+swap %':>14} {'IQL / g+s':>10} "
        f"{'IQL compile s':>14} {'IQL run s':>10} {'g+s s':>7}"
    )
    for side in args.sides:
        grid = room(side)
        n_free = int((~grid).sum())
        if args.visibility == "runs":
            recs, cells, seconds = runs_row(grid, args.k, args.seeds)
        else:
            table = visibility_table(grid)
            recs = protocol.run_iql({0: (grid, table)}, ks=(args.k,), n_seeds=args.seeds)
            gs = greedy_then_swap(np.asarray(table), args.k)
            cells, seconds = int(gs.swap.covered), gs.seconds
        best = 100 * np.mean([r["train_best_coverage"] for r in recs])
        policy = 100 * np.mean([r["final_coverage"] for r in recs])
        swap = 100 * cells / n_free
        q_mb = args.k * side * side * n_dirs * 11 * 4 / 2**20
        print(
            f"{side:>5} {q_mb:>9.0f} {best:>11.2f} {policy:>13.2f} {swap:>14.2f} {best / swap:>10.3f} "
            f"{recs[0]['compile_s']:>14.1f} {recs[0]['run_s']:>10.1f} {seconds:>7.1f}",
            flush=True,
        )


if __name__ == "__main__":
    cli.run(main, "experiments.iql_scale")
