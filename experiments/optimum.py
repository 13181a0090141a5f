"""Best known coverage, a proven upper bound and the gap for every paper map and K.

    python -m experiments.optimum [--maps 1 2 4] [--ks 1 2 3 4 5] [--band 0.30 0.40 | --no-band] [--out results]

Per map: the visibility table and its exact reduction (duplicates, dominated poses, merged cells);
per (map, K): lazy static greedy, greedy + 1-swap, and :func:`jaxlidar.optimum.certified.max_coverage`
(exact for K <= 3 within the time limit; for K >= 4 the best of several swap searches against a
proven bound); and for K >= 2 the same with the overlap kept inside the band of Eq. 10 (exact for
K = 2), so the coverage the band reward costs can be read off.
Prints one row per (map, K) and rewrites ``<out>/optimum.json`` atomically after each row;
a rerun with the same settings skips rows already there. Bad arguments are refused before any
compute: one line on stderr, exit status 2 (:mod:`jaxlidar.cli`). ``make reproduce`` computes the same
records into its Tables I-II (``<out>/records/optimum.json``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import experiments.xla_flags  # noqa: F401  (must precede jax)
from experiments.common import print_header
from jaxlidar import cli
from jaxlidar.io import atomic_write_text
from jaxlidar.maps import PAPER_OBSTACLE_COUNTS, paper_map
from jaxlidar.optimum.records import run_optimum
from jaxlidar.paper import protocol
from jaxlidar.validation import check_int, check_real
from jaxlidar.visibility import SensorConfig

RECORD_FIELDS = {
    "n_obstacles",
    "K",
    "greedy",
    "greedy_swap",
    "coverage",
    "upper_bound",
    "gap",
    "proven_optimal",
    "solve_s",
    "reduce_s",
    "reduction",
}


def print_row(r) -> None:
    s = r["reduction"]
    print(
        f"{r['n_obstacles']} obstacle(s), K={r['K']}: greedy {100 * r['greedy']:6.2f}  greedy+swap "
        f"{100 * r['greedy_swap']:6.2f}  "
        f"best {100 * r['coverage']:6.2f}  bound {100 * r['upper_bound']:6.2f}  gap {100 * r['gap']:5.2f}%  "
        f"{'optimal' if r['proven_optimal'] else 'bounded'}  solve {r['solve_s']:5.1f} s  "
        f"(reduction {s['seeing']} -> {s['kept']} poses, {s['groups']} cell groups, {r['reduce_s']:.1f} s)",
        flush=True,
    )
    if "band_coverage" in r:
        print(
            f"    overlap in [{r['band_low']:.2f}, {r['band_high']:.2f}]: best {100 * r['band_coverage']:6.2f} "
            f"(overlap {100 * r['band_overlap']:5.1f}%)  bound {100 * r['band_upper_bound']:6.2f}  gap "
            f"{100 * r['band_gap']:5.2f}%  "
            f"{'optimal' if r['band_proven_optimal'] else 'bounded'}  cost of the band "
            f"{100 * (r['coverage'] - r['band_coverage']):5.2f} pts  "
            f"{r['band_s']:5.1f} s",
            flush=True,
        )


def parse_args(argv=None):
    ap = cli.Parser(
        prog="experiments.optimum", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument(
        "--maps", nargs="+", type=int, default=list(PAPER_OBSTACLE_COUNTS), choices=list(PAPER_OBSTACLE_COUNTS)
    )
    ap.add_argument("--ks", nargs="+", type=int, default=list(protocol.PAPER_KS))
    ap.add_argument("--extend-top", type=int, default=32, help="best pairs extended to K poses (K >= 3; 0: none)")
    ap.add_argument(
        "--time-limit",
        type=cli.finite_float,
        default=300.0,
        help="seconds per (map, K) for the K = 3 branch and bound (or HiGHS, small instances only)",
    )
    ap.add_argument(
        "--band",
        nargs=2,
        type=cli.finite_float,
        default=[0.30, 0.40],
        metavar=("LOW", "HIGH"),
        help="overlap band of the constrained variant (paper: 0.30 0.40)",
    )
    ap.add_argument("--no-band", action="store_true", help="skip the band-constrained variant")
    ap.add_argument("--radius", type=int, default=4, help="dominance search radius in cells")
    ap.add_argument("--out", type=Path, default=Path("results"))
    args = ap.parse_args(argv)
    n_poses = min(int((~paper_map(n)).sum()) for n in args.maps) * SensorConfig().n_dirs
    for k in args.ks:
        check_int(k, "--ks", 1, n_poses)  # K distinct poses on free cells must exist
    cli.check_unique(args.ks, "--ks")
    cli.check_unique(args.maps, "--maps")
    check_real(args.time_limit, "--time-limit", 0.0, float("inf"), low_open=True, high_open=True)
    check_int(args.extend_top, "--extend-top", 0)
    check_int(args.radius, "--radius", 0)
    if not 0.0 <= args.band[0] <= args.band[1] <= 1.0:
        raise ValueError(f"--band must satisfy 0 <= LOW <= HIGH <= 1, got {args.band}")
    cli.check_output_dir(args.out)
    return args


def main(argv=None) -> None:
    args = parse_args(argv)
    print_header("certified max coverage on the paper maps")
    path = args.out / "optimum.json"
    settings = dict(
        extend_top=args.extend_top,
        time_limit=args.time_limit,
        radius=args.radius,
        band=None if args.no_band else list(args.band),
    )
    records = []
    if path.exists():
        try:
            saved = json.loads(path.read_text())
            saved_settings, saved_records = saved["settings"], saved["records"]
        except (ValueError, KeyError, TypeError) as exc:
            raise ValueError(
                f"{path} is not an optimum record file ({type(exc).__name__}: {exc}); move it aside"
            ) from None
        if not isinstance(saved_records, list) or not all(
            isinstance(r, dict) and RECORD_FIELDS <= set(r) for r in saved_records
        ):
            raise ValueError(f"{path} holds incomplete records (each needs {sorted(RECORD_FIELDS)}); move it aside")
        if saved_settings != json.loads(json.dumps(settings)):
            raise ValueError(
                f"{path} holds records computed with other settings ({saved_settings}, now {settings}); "
                f"use another --out, or move it aside"
            )
        records = saved_records
    for r in records:
        print_row(r)

    def save(rec):
        records.append(rec)
        atomic_write_text(path, json.dumps(dict(settings=settings, wall_s=None, records=records)))
        print_row(rec)

    tables = {n: t for n, t in protocol.paper_tables().items() if n in args.maps}
    run_optimum(tables, ks=args.ks, skip={(r["n_obstacles"], r["K"]) for r in records}, on_record=save, **settings)
    print(f"records: {path}")


if __name__ == "__main__":
    cli.run(main, "experiments.optimum")
