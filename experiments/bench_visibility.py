"""Benchmark: build the full bit-packed visibility table of each 60x60 paper map (86,400 poses),
and of larger open rooms.

    python -m experiments.bench_visibility [--sides 96 128] [--sweep-sides 60 128 256 512]

Prints the one-off host geometry precompute (per grid size and sensor, cached), the compile time,
and the best-of-3 build time after compilation. Goal: <= 1.0 s per map on a 2-core CPU. For each
larger side (a square room with a few random boxes, the paper's sensor): the geometry, the first
call, the build after compilation, the table's size, the builder's memory estimate (what the
memory check compares with the budget) and the peak RSS of the process so far.

Then the rows of chosen positions (``visibility_rows``, what ``jaxlidar place`` builds for the
mountable cells) by the exact angular sweep of :mod:`jaxlidar.visibility.line_of_sight`: milliseconds per
position (every heading) in rooms of each ``--sweep-sides``, on 200 random free cells, after the
first call (Numba's compile, cached on disk), beside the dense table's build time per position
where the table is built above (the same rows, all of them at once).
"""

from __future__ import annotations

import argparse
import resource
import time

import numpy as np

from experiments.common import print_header, time_call
from jaxlidar.maps import PAPER_OBSTACLE_COUNTS, paper_map
from jaxlidar.visibility import (
    SensorConfig,
    geometry,
    table_build_bytes,
    table_rows_per_chunk,
    visibility_rows,
    visibility_table,
)


def _geometry_seconds(side: int, cfg: SensorConfig) -> float:
    t0 = time.perf_counter()
    geometry.offset_geometry(side, side)
    geometry.heading_masks(side, side, cfg.n_dirs, cfg.fov_deg, cfg.max_range)
    return time.perf_counter() - t0


def room(side: int, seed: int = 0) -> np.ndarray:
    """A side x side room with side // 10 random boxes (2 to side / 6 cells a side)."""
    rng = np.random.default_rng(seed)
    grid = np.zeros((side, side), bool)
    for _ in range(side // 10):
        h, w = rng.integers(2, max(3, side // 6), 2)
        r, c = rng.integers(0, side - h), rng.integers(0, side - w)
        grid[r : r + h, c : c + w] = True
    return grid


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(
        "--sides",
        nargs="*",
        type=int,
        default=[96, 128],
        help="larger square rooms to build (none: the paper maps only)",
    )
    ap.add_argument(
        "--sweep-sides",
        nargs="*",
        type=int,
        default=[60, 128, 256, 512],
        help="rooms whose chosen positions' rows the angular sweep builds",
    )
    args = ap.parse_args()
    print_header("visibility table build (24 headings, fov 70.4, unlimited range)")
    cfg = SensorConfig()
    print(f"host geometry precompute 60x60 (once per size+sensor): {_geometry_seconds(60, cfg):.3f} s")
    print(f"{'map':>8} {'first call (compile+run) s':>27} {'build s (best of 3)':>20} {'poses':>7} {'MB':>6}")
    for n in PAPER_OBSTACLE_COUNTS:
        first, best, table = time_call(visibility_table, paper_map(n), cfg)
        print(f"{n:>4} obs {first:>27.3f} {best:>20.3f} {table.shape[0]:>7} {table.nbytes / 1e6:>6.1f}")
    if args.sides:
        print(
            f"\n{'side':>5} {'geometry s':>11} {'first call s':>13} {'build s':>8} {'rows/chunk':>11} {'table MB':>9} "
            f"{'estimate MB':>12} {'peak RSS MB':>12}"
        )
    table_ms = {}
    for side in args.sides:
        geometry_s = _geometry_seconds(side, cfg)
        grid = room(side)
        rows = table_rows_per_chunk((side, side), cfg)
        first, best, table = time_call(visibility_table, grid, cfg, repeats=2)
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(
            f"{side:>5} {geometry_s:>11.1f} {first:>13.1f} {best:>8.2f} {rows:>11} {table.nbytes / 1e6:>9.0f} "
            f"{table_build_bytes((side, side), cfg) / 1e6:>12.0f} "
            f"{peak:>12.0f}",
            flush=True,
        )
        table_ms[side] = 1e3 * best / (side * side)
    if args.sweep_sides:
        print(f"\n{'side':>5} {'sweep first call s':>19} {'sweep ms/position':>18} {'table build ms/cell':>20}")
    for side in args.sweep_sides:
        grid = room(side)
        free = np.argwhere(~grid)
        positions = free[np.random.default_rng(0).permutation(len(free))[:200]]
        first, best, _ = time_call(visibility_rows, grid, cfg, positions, repeats=2)
        table = f"{table_ms[side]:.2f}" if side in table_ms else "-"
        print(f"{side:>5} {first:>19.2f} {1e3 * best / len(positions):>18.2f} {table:>20}", flush=True)


if __name__ == "__main__":
    main()
