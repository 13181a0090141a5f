"""Benchmark: how the streamed placement's time and memory grow with the side of the site.

    python -m experiments.bench_site_growth [--sides 64 128 256 512 1024] [--k 8] [--out docs]

Each side is a square random floor plan (:func:`jaxlidar.maps.floor_plans.random_rooms`, seed 0, rooms
of 3 m or more, 0.9 m doors, 10 cm walls, at 10 cm a cell), K Livox Mid-70 mounted within 0.2 m
of a wall, 24 headings, solved on the streamed path (:func:`jaxlidar.sites.build_sets`, then
``solve(method="greedy")``: greedy under the rules and the submodular bound; no time-limited
descent, so the time is the work's, not a limit's). Each side runs in a fresh process, so its peak
RSS is its own; a side whose sets would not fit ``--memory-budget-mb`` (default 4 GiB) is refused
before anything is built, and the bytes it would need are printed. Numba's first calls (compile or cache load) are made
on a small plan first, untimed. Printed (and written to ``<out>/site_growth.json`` and a log-log plot
``<out>/site_growth.png``): the mountable positions, the sets' build and the solve in seconds,
coverage, bound and gap, the sets' memory, the dense table's (what the streamed path avoids), the
peak RSS, the cells in a position's line of sight (mean and 95th percentile) and the runs of
consecutive cells the sets keep them as (mean).
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

SENSOR = "livox-mid70"
NEAR_WALLS = 0.2  # metres from a wall within which the sensors may stand


def one(side: int, k: int, budget_mb: int) -> dict:
    """The measurements of one side, in this process; where the streamed sets would not fit the
    memory budget, the bytes they would need instead (the build is refused before it allocates)."""
    from experiments.bench_sites import floor_problem
    from jaxlidar import sites
    from jaxlidar.maps.floor_plans import random_rooms
    from jaxlidar.visibility import memory_budget

    def problem_of(grid, k):
        return floor_problem(grid, [(SENSOR, k)], NEAR_WALLS)

    warm = problem_of(
        random_rooms(shape=(32, 32), min_room=30, door=9, wall=1, seed=0), 2
    )  # Numba's first calls, not timed
    sites.solve(warm, "greedy", sets=sites.build_sets(warm))
    grid = random_rooms(shape=(side, side), min_room=30, door=9, wall=1, seed=0)
    problem = problem_of(grid, k)
    need = sites.sets_bytes(problem)
    if need > budget_mb * 2**20:
        return dict(
            side=side,
            k=k,
            positions=int(problem.mount.sum()),
            need_bytes=int(need),
            dense_bytes=int(sites.site_table_bytes(problem)),
        )
    t0 = time.perf_counter()
    with memory_budget(budget_mb * 2**20):
        sets = sites.build_sets(problem)
    t1 = time.perf_counter()
    plan = sites.solve(problem, "greedy", sets=sets)
    t2 = time.perf_counter()
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    in_sight = sets.in_sight()  # the cells each position's line of sight holds
    return dict(
        side=side,
        k=k,
        positions=int(problem.mount.sum()),
        need_bytes=int(need),
        sets_s=t1 - t0,
        solve_s=t2 - t1,
        coverage=plan.coverage,
        bound=plan.upper_bound,
        gap=plan.gap,
        mean_in_sight=float(in_sight.mean()),
        p95_in_sight=float(np.percentile(in_sight, 95)),
        mean_runs=float(sets.start[-1] / len(sets.positions)),
        sets_bytes=int(sets.nbytes),
        dense_bytes=int(sites.site_table_bytes(problem)),
        peak_rss_bytes=peak,
    )


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    everything, refused = rows, [r for r in rows if "sets_s" not in r]
    rows = [r for r in rows if "sets_s" in r]
    sides = np.array([r["side"] for r in rows], float)
    fig, (ax_t, ax_m) = plt.subplots(1, 2, figsize=(10, 4))
    for key, label in (("sets_s", "line-of-sight sets"), ("solve_s", "greedy + submodular bound")):
        ax_t.loglog(sides, [r[key] for r in rows], "o-", label=label)
    ax_t.loglog(sides, rows[0]["sets_s"] * (sides / sides[0]) ** 2, "k:", label="slope 2 (cells)")
    ax_t.set_xlabel("side (cells)"), ax_t.set_ylabel("seconds"), ax_t.legend(fontsize=8)
    for key, label in (("sets_bytes", "streamed sets"), ("peak_rss_bytes", "peak RSS")):
        ax_m.loglog(sides, [r[key] / 2**20 for r in rows], "o-", label=label)
    ax_m.loglog(
        [r["side"] for r in everything],
        [r["dense_bytes"] / 2**20 for r in everything],
        "o--",
        label="dense table (not built)",
    )
    if refused:
        ax_m.loglog(
            [r["side"] for r in refused],
            [r["need_bytes"] / 2**20 for r in refused],
            "rx",
            ms=9,
            label="streamed sets needed (over the budget: refused)",
        )
    ax_m.set_xlabel("side (cells)"), ax_m.set_ylabel("MiB"), ax_m.legend(fontsize=8)
    fig.suptitle(f"streamed placement of {rows[0]['k']} {SENSOR} on random rooms, mounted near walls")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sides", type=int, nargs="+", default=[64, 128, 256, 512, 1024])
    ap.add_argument("--k", type=int, default=8)
    ap.add_argument(
        "--memory-budget-mb", type=int, default=4096, help="the budget the sets must fit (default 4096: 4 GiB)"
    )
    ap.add_argument(
        "--out",
        type=Path,
        default=Path("docs"),
        help="where site_growth.json and .png go (default docs/, the README's figure)",
    )
    ap.add_argument("--one", type=int, default=None, help=argparse.SUPPRESS)  # a child: one side, JSON on stdout
    args = ap.parse_args(argv)
    if args.one is not None:
        print(json.dumps(one(args.one, args.k, args.memory_budget_mb)))
        return
    from experiments.common import print_header
    from jaxlidar.io import atomic_write_text

    print_header(
        f"streamed placement: growth with the side ({args.k} {SENSOR}, mounted within {NEAR_WALLS} m of a wall, "
        "24 headings)"
    )
    print(
        f"{'side':>5} {'positions':>9} {'sets s':>7} {'solve s':>8} {'coverage':>9} {'bound':>7} {'gap':>6} "
        f"{'sets MiB':>9} "
        f"{'dense GiB':>10} {'peak RSS MiB':>13} {'in sight: mean':>14} {'p95':>6} {'runs: mean':>10}",
        flush=True,
    )
    rows = []
    for side in args.sides:
        proc = subprocess.run(
            [
                sys.executable,
                "-m",
                "experiments.bench_site_growth",
                "--one",
                str(side),
                "--k",
                str(args.k),
                "--memory-budget-mb",
                str(args.memory_budget_mb),
            ],
            capture_output=True,
            text=True,
        )
        if proc.returncode:
            raise SystemExit(f"side {side} failed:\n{proc.stderr[-2000:]}")
        r = json.loads(proc.stdout.splitlines()[-1])
        rows.append(r)
        if "sets_s" not in r:
            print(
                f"{side:>5} {r['positions']:>9}   streamed sets need {r['need_bytes'] / 2**20:,.0f} MiB, over the "
                f"{args.memory_budget_mb:,} MiB budget: refused before building",
                flush=True,
            )
            continue
        print(
            f"{side:>5} {r['positions']:>9} {r['sets_s']:>7.1f} {r['solve_s']:>8.1f} {100 * r['coverage']:>8.2f}% "
            f"{100 * r['bound']:>6.2f}% {100 * r['gap']:>5.2f}% {r['sets_bytes'] / 2**20:>9.0f} "
            f"{r['dense_bytes'] / 2**30:>10.1f} "
            f"{r['peak_rss_bytes'] / 2**20:>13.0f} {r['mean_in_sight']:>14.0f} {r['p95_in_sight']:>6.0f} "
            f"{r['mean_runs']:>10.0f}",
            flush=True,
        )
    args.out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out / "site_growth.json", json.dumps(rows, indent=1))
    plot(rows, args.out / "site_growth.png")
    done = [r for r in rows if "sets_s" in r and r["side"] >= 128]  # 64: fixed costs
    if len(done) >= 2:
        for what, of in (
            ("time (sets + solve)", lambda r: r["sets_s"] + r["solve_s"]),
            ("sets memory", lambda r: r["sets_bytes"]),
        ):
            slope = np.polyfit(np.log([r["side"] for r in done]), np.log([of(r) for r in done]), 1)[0]
            print(f"{what} grows as side^{slope:.2f} from {done[0]['side']} to {done[-1]['side']}")
    print(f"wrote {args.out}/site_growth.json, site_growth.png")


if __name__ == "__main__":
    main()
