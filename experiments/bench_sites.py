"""Benchmark: placement with a proven bound on sites too large for the dense table (streamed
line-of-sight sets, :mod:`jaxlidar.optimum.streamed`).

    python -m experiments.bench_sites [--sides 256 512]

Each site is a square room with boxes (``experiments.bench_visibility.room``; side // 10 boxes);
the paper's sensor (24 headings, 70.4 degrees, unlimited range). 256: every free cell may hold
a sensor, K = 8; 512: cells within 2 cells of a box (a mount mask near walls), K = 12. Printed
apart: Numba's first call (compile, or load from its disk cache), the line-of-sight sets' build,
the greedy with its bound (K + 1 passes over every pose's gain), the coverage, the bound (the
submodular one, capped at every target cell), the gap, the sets' memory and the peak RSS.
The dense table of the same poses is printed for comparison (what would not fit).
"""

from __future__ import annotations

import argparse
import resource
import time

import numpy as np
import scipy.ndimage as ndi

from experiments.bench_visibility import room
from experiments.common import print_header
from jaxlidar.optimum import streamed
from jaxlidar.visibility import SensorConfig, table_bytes

SITES = {256: ("every free cell", 8), 512: ("within 2 cells of a box", 12)}


def positions_of(grid: np.ndarray, rule: str) -> np.ndarray:
    free = ~grid
    if rule == "every free cell":
        return np.argwhere(free)
    return np.argwhere(free & (ndi.distance_transform_edt(free) <= 2.0 + 1e-9))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sides", nargs="+", type=int, default=sorted(SITES), choices=sorted(SITES))
    args = ap.parse_args(argv)
    print_header("streamed placement with a proven bound (24 headings, fov 70.4, unlimited range)")
    cfg = SensorConfig()
    t0 = time.perf_counter()
    streamed.greedy(streamed.build(np.zeros((4, 4), bool), cfg, [[0, 0]]), 1)
    print(f"Numba first call (compile or cache load): {time.perf_counter() - t0:.1f} s")
    print(f"{'side':>5} {'positions':>22} {'K':>3} {'poses':>9} {'sets s':>7} {'greedy+bound s':>15} {'coverage':>9} "
          f"{'bound':>7} {'gap':>6} {'sets MiB':>9} {'dense GiB':>10} {'peak RSS MiB':>13}")
    for side in args.sides:
        rule, k = SITES[side]
        grid = room(side)
        positions = positions_of(grid, rule)
        n_target = int((~grid).sum())
        t0 = time.perf_counter()
        sets = streamed.build(grid, cfg, positions)
        t1 = time.perf_counter()
        res = streamed.greedy(sets, k)
        t2 = time.perf_counter()
        bound = min(res.bound, n_target)
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        dense = len(positions) * cfg.n_dirs * table_bytes((side, side), 1) / (side * side) / 2**30
        print(f"{side:>5} {f'{len(positions)} ({rule})':>22} {k:>3} {len(positions) * cfg.n_dirs:>9} {t1 - t0:>7.1f} {t2 - t1:>15.1f} "
              f"{100 * res.covered / n_target:>8.2f}% {100 * bound / n_target:>6.2f}% {100 * (bound - res.covered) / bound:>5.2f}% "
              f"{sets.nbytes / 2**20:>9.0f} {dense:>10.1f} {peak:>13.0f}", flush=True)


if __name__ == "__main__":
    main()
