"""Benchmark: build the full bit-packed visibility table of each 60x60 paper map (86,400 poses).

    python -m experiments.bench_visibility

Prints the one-off host geometry precompute (per grid size and sensor, cached), the compile time,
and the best-of-3 build time after compilation. Goal: <= 1.0 s per map on a 2-core CPU.
"""

from __future__ import annotations

import time

from experiments.common import print_header, time_call
from jaxlidar import _geometry
from jaxlidar.maps import PAPER_OBSTACLE_COUNTS, paper_map
from jaxlidar.visibility import SensorConfig, visibility_table


def main() -> None:
    print_header("visibility table build (60x60, 24 headings, fov 70.4, unlimited range)")
    cfg = SensorConfig()
    t0 = time.perf_counter()
    _geometry.offset_geometry(60, 60)
    _geometry.heading_masks(60, 60, cfg.n_dirs, cfg.fov_deg, cfg.max_range)
    print(f"host geometry precompute (once per size+sensor): {time.perf_counter() - t0:.3f} s")
    print(f"{'map':>8} {'first call (compile+run) s':>27} {'build s (best of 3)':>20} {'poses':>7} {'MB':>6}")
    for n in PAPER_OBSTACLE_COUNTS:
        first, best, table = time_call(visibility_table, paper_map(n), cfg)
        print(f"{n:>4} obs {first:>27.3f} {best:>20.3f} {table.shape[0]:>7} {table.nbytes / 1e6:>6.1f}")


if __name__ == "__main__":
    main()
