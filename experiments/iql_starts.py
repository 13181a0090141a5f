"""How IQL's Table II average depends on the reading of the budget E x M x T.

    python -m experiments.iql_starts [--seeds 5]

Runs the paper grid (3 fixed maps x K = 1..5 x seeds, 40,000 env steps per run, the paper's
hyperparameters) once per reading of where episodes start, and prints IQL's best-visited coverage
per map and K and the overall average (compare with the proven optima, README "How good is good"):

* fixed: 50 episodes of 800 steps, all from the run's start poses (our default);
* 5 blocks: M = 5 start configurations, E = 10 episodes from each in turn;
* 5 cycle: the same 5 starts taken in turn episode by episode;
* 50 blocks: a fresh start configuration every episode.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import experiments.cpu_devices  # noqa: F401  (must precede jax: one XLA device per core)
from experiments.common import print_header
from jaxlidar.learners import iql
from jaxlidar.maps import PAPER_OBSTACLE_COUNTS
from jaxlidar.paper import protocol, reported

READINGS = {
    "fixed": iql.IQLConfig(),
    "5 blocks": iql.IQLConfig(n_starts=5),
    "5 cycle": iql.IQLConfig(n_starts=5, start_order="cycle"),
    "50 blocks": iql.IQLConfig(n_starts=50),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--readings", nargs="+", default=list(READINGS), choices=list(READINGS))
    args = ap.parse_args()
    if args.seeds < 1:
        ap.error("--seeds must be >= 1")
    print_header("IQL: where do episodes start?")
    tables = protocol.paper_tables()
    print(f"paper IQL Table II average: {reported.TABLE_II['iql']['average'][0]:.1f}")
    for name in args.readings:
        t0 = time.perf_counter()
        recs = protocol.run_iql(tables, n_seeds=args.seeds, config=READINGS[name])
        cov = {
            (n, k): 100 * np.mean([r["train_best_coverage"] for r in recs if r["n_obstacles"] == n and r["K"] == k])
            for n in PAPER_OBSTACLE_COUNTS
            for k in protocol.PAPER_KS
        }
        print(f"\n{name}: average {np.mean(list(cov.values())):.2f}  ({time.perf_counter() - t0:.1f} s)")
        for n in PAPER_OBSTACLE_COUNTS:
            row = "  ".join(f"K={k} {cov[n, k]:5.1f}" for k in protocol.PAPER_KS)
            print(f"  {n} obstacle(s): {row}")


if __name__ == "__main__":
    main()
