"""Benchmark: placement with a proven bound on sites too large for the dense table, through
``jaxlidar.sites.solver`` on its streamed path (one line-of-sight set per mountable cell,
:mod:`jaxlidar.visibility.los_sets`).

    python -m experiments.bench_sites [--sites office 256 512] [--time-limit S]
    python -m experiments.bench_sites --via-place FOLDER [--sites ...]   # the same rows through `jaxlidar place`

Each site is a random floor plan (:mod:`jaxlidar.maps.floor_plans`, seed 0) at 10 cm:

* ``office`` - 30 m x 20 m (200 x 300 cells), rooms of 3 m or more, 0.9 m doors, 10 cm walls;
  4 mixed sensors (2 Livox Mid-70, 1 Velodyne VLP-16, 1 SICK TiM571), mounted within 0.3 m of
  a wall, 1.5 m apart (the real-sites benchmark: a certificate within 60 s);
* ``256`` - 256 x 256 cells, every free cell may hold a sensor, 8 Livox Mid-70;
* ``512`` - 512 x 512 cells, 20 cm walls, mounted within 2 cells of a wall, 12 Livox Mid-70;
* ``warehouse`` - 100 m x 50 m (500 x 1000 cells, :func:`jaxlidar.maps.floor_plans.warehouse_racks`):
  rack rows 1 m deep, 3 m aisles, cross aisles; 16 Hokuyo UTM-30LX (270 degrees, 30 m),
  mounted within 0.2 m of a rack or wall.

With ``--via-place`` each site's floor plan is written to FOLDER as map_server files
(``<site>.yaml`` and ``.pgm``) and the row runs as the command a user types (printed first):
``jaxlidar place --map FOLDER/<site>.yaml --sensor ... --mount ... --time-limit ... --out
FOLDER/<site>-plan``, with its memory plan, progress bar and result line; the problem it solves is
the benchmark's own (:func:`place_argv`, tested).

24 headings throughout. Printed apart: Numba's first call (compile, or load from its disk cache),
the sets' build, the solve (greedy, 1-swap under the rules, the streamed Lagrangian bound in what
is left of the time limit), coverage, the proven bound, the gap, the sets' memory, the dense
table's (what would not fit) and the peak RSS.
"""

from __future__ import annotations

import argparse
import resource
import shlex
import time
from pathlib import Path

import numpy as np

from experiments.common import print_header
from jaxlidar import sites
from jaxlidar.cli import commands
from jaxlidar.maps.floor_plans import random_rooms, warehouse_racks
from jaxlidar.sites import FREE, OCCUPIED, MapFrame, Site
from jaxlidar.sites.sensors import preset

RESOLUTION = 0.1
# name: (floor plan, its arguments, sensors, mount within metres of a wall (None: every free cell), spacing m, time
# limit s)
SITES = {
    "office": (
        random_rooms,
        dict(shape=(200, 300), min_room=30, door=9, wall=1),
        (("livox-mid70", 2), ("vlp16", 1), ("sick-tim571", 1)),
        0.3,
        1.5,
        55.0,
    ),
    "256": (random_rooms, dict(shape=(256, 256), min_room=30, door=9, wall=1), (("livox-mid70", 8),), None, 0.0, 100.0),
    "512": (
        random_rooms,
        dict(shape=(512, 512), min_room=40, door=10, wall=2),
        (("livox-mid70", 12),),
        0.2,
        0.0,
        270.0,
    ),
    "warehouse": (warehouse_racks, dict(shape=(500, 1000)), (("hokuyo-utm30lx", 16),), 0.2, 0.0, 540.0),
}


def site_problem(name: str) -> sites.SiteProblem:
    draw, args, sensors, near_walls, spacing, _ = SITES[name]
    return floor_problem(draw(seed=0, **args), sensors, near_walls, spacing)


def place_argv(name: str, folder, time_limit: float | None = None) -> list[str]:
    """Write site ``name``'s floor plan to ``folder/<name>.yaml`` (and ``.pgm``) and return the
    arguments of ``jaxlidar place`` (after ``place``) that solve :func:`site_problem` ``(name)`` on
    it, plan into ``folder/<name>-plan``."""
    draw, args, sensors, near_walls, spacing, limit = SITES[name]
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    grid = draw(seed=0, **args)
    path = folder / f"{name}.yaml"
    sites.save_ros_map(path, _site(grid))
    argv = [
        "--map",
        str(path),
        *(f"--sensor={s}:{n}" for s, n in sensors),
        "--mount",
        "all" if near_walls is None else f"near-walls:{near_walls:g}",
    ]
    argv += ["--min-spacing", f"{spacing:g}"] if spacing else []
    return argv + ["--time-limit", f"{time_limit or limit:g}", "--out", str(folder / f"{name}-plan")]


def _site(grid) -> Site:
    return Site(np.where(grid, OCCUPIED, FREE).astype(np.uint8), MapFrame(RESOLUTION))


def floor_problem(grid, sensors, near_walls: float | None, spacing: float = 0.0) -> sites.SiteProblem:
    """The placement problem of floor plan ``grid`` at :data:`RESOLUTION`: ``sensors`` (preset
    name, count) pairs mounted within ``near_walls`` metres of a wall (None: every free cell),
    ``spacing`` metres apart."""
    site = _site(grid)
    mount = None if near_walls is None else sites.mount_near_walls(grid, near_walls / RESOLUTION)
    return sites.make_problem(site, [(preset(s), n) for s, n in sensors], mount=mount, min_spacing=spacing / RESOLUTION)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sites", nargs="+", default=list(SITES), choices=list(SITES))
    ap.add_argument(
        "--time-limit",
        type=float,
        default=None,
        help="seconds for each solve, the bound's descent included (default: 55 for the office, 100 for 256, "
        "270 for 512, 540 for the warehouse)",
    )
    ap.add_argument(
        "--via-place",
        metavar="FOLDER",
        default=None,
        help="write each site's map into FOLDER and run the row as `jaxlidar place` on it",
    )
    args = ap.parse_args(argv)
    if args.via_place is not None:
        return via_place(args.sites, args.via_place, args.time_limit)
    print_header("placement on streamed visible sets (24 headings, random rooms at 10 cm)")
    t0 = time.perf_counter()
    warm = site_problem("office")
    tiny = sites.make_problem(Site(warm.site.cells[:20, :20].copy(), warm.site.frame), [(preset("livox-mid70"), 1)])
    sites.solve(tiny, "optimum", time_limit=1.0, sets=sites.build_sets(tiny))
    print(f"Numba first calls (compile or cache load): {time.perf_counter() - t0:.1f} s")
    print(
        f"{'site':>7} {'cells':>9} {'positions':>9} {'poses':>10} {'K':>3} {'sets s':>7} {'solve s':>8} "
        f"{'coverage':>9} "
        f"{'bound':>7} {'gap':>6} {'sets MiB':>9} {'dense GiB':>10} {'peak RSS MiB':>13}"
    )
    for name in args.sites:
        problem = site_problem(name)
        t0 = time.perf_counter()
        sets = sites.build_sets(problem)
        t1 = time.perf_counter()
        plan = sites.solve(problem, "optimum", time_limit=args.time_limit or SITES[name][-1], sets=sets)
        t2 = time.perf_counter()
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        h, w = problem.grid.shape
        n_pos = int(problem.mount.sum())
        print(
            f"{name:>7} {f'{h}x{w}':>9} {n_pos:>9} {n_pos * sets.poses_per_position:>10} {problem.k:>3} "
            f"{t1 - t0:>7.1f} "
            f"{t2 - t1:>8.1f} {100 * plan.coverage:>8.2f}% {100 * plan.upper_bound:>6.2f}% {100 * plan.gap:>5.2f}% "
            f"{sets.nbytes / 2**20:>9.0f} {sites.site_table_bytes(problem) / 2**30:>10.1f} {peak:>13.0f}",
            flush=True,
        )
        print(f"        {plan.status}", flush=True)


def via_place(names, folder, time_limit: float | None) -> None:
    """Each site as ``jaxlidar place`` on its written map: the command, its own output, its wall
    time (the map read, the sets, the solve and the plan's files) and the peak RSS so far."""
    print_header("the benchmark's sites through `jaxlidar place` (24 headings, random rooms at 10 cm)")
    for name in names:
        argv = place_argv(name, folder, time_limit)
        print(f"\n$ jaxlidar place {shlex.join(argv)}", flush=True)
        t0 = time.perf_counter()
        commands.main(["place", *argv])
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(f"{name}: {time.perf_counter() - t0:.1f} s for the command; peak RSS so far {peak:.0f} MiB", flush=True)


if __name__ == "__main__":
    main()
