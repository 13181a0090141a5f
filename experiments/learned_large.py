"""Learned placement on larger maps and real sites: the frozen gain network against the site
solver's proven bound, test sets (c) and (d) of the learned-placement protocol (README, "Beyond
the paper: learned placement that transfers"; (a) and (b) are ``experiments.learned``'s).

    python -m experiments.learned_large [--quick] [--network FILE] [--maps 10] [--ks 2 4 6 8]
                                        [--time-limit 20] [--out results/learned]

* (c) ``--maps`` random floor plans of 120 x 120 cells of 10 cm (12 m x 12 m:
  :func:`jaxlidar.maps.floor_plans.random_rooms` with its defaults, seeds ``LARGE_SEED + i``, disjoint
  from the training plans' ``jaxlidar.gain.ROOMS_SEED + i``), every free cell mountable and a target,
  Livox Mid-70 sensors (the paper's sensor: 70.4 degrees, 90 m; it does not see its own cell);
* (d) the three example sites (:mod:`jaxlidar.sites.example_sites`) with their mount rule, cell size and
  spacing, and the network's sensor in place of theirs: livox-mid70 (office, warehouse),
  livox-avia (intersection).

For each map and K: the site solver on the streamed visible sets (``sites.solve(method=
"optimum", sets=...)``: greedy + 1-swap under the rules, then the Lagrangian bound over every
mountable pose in what is left of ``--time-limit`` s; the dense table's certified optimiser is
too slow at 120 x 120: 130-280 s a K for a trivial bound), greedy under the rules, and the
network (``sites.place_by_network``) alone and with its 32 best positions checked a step.
Score: coverage over the least proven bound of the (map, K) (the optimum where it is proven).
Times: the placement on the map, the visible sets' build included for greedy and the solver
(compilation excluded).
Records go to ``<out>/records_large.json`` after each map (atomic; a rerun with the same settings
resumes); the report to ``<out>/learned_large.md`` and ``.csv``. ``--quick``: one 40 x 40 plan
and the office at 25 cm, K = 2, a 2 s limit (the test suite's run). Bad arguments: one line on
stderr, exit status 2.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import experiments.xla_flags  # noqa: F401  (must precede jax)
from experiments.common import check_placement_args, csv_fields, load_records, percent, print_header, score_intervals
from jaxlidar import cli, gain, sites
from jaxlidar.io import atomic_write_text
from jaxlidar.maps.floor_plans import random_rooms
from jaxlidar.paper import statistics
from jaxlidar.sites import example_sites
from jaxlidar.sites.sensors import preset
from jaxlidar.validation import check_int

LARGE_SEED = 40_000  # random floor plan i of (c) is random_rooms(shape, LARGE_SEED + i)
SITE_SENSORS = {"office": "livox-mid70", "warehouse": "livox-mid70", "intersection": "livox-avia"}
VERIFY = sites.VERIFY
METHODS = ("optimum", "greedy", "net", "net_verified")
LABELS = {
    "optimum": "Site solver (greedy + 1-swap, Lagrangian bound)",
    "greedy": "Greedy under the rules",
    "net": "Gain network",
    "net_verified": f"Gain network + its {VERIFY} best positions checked",
}


def parse_args(argv=None):
    ap = cli.Parser(
        prog="experiments.learned_large", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--quick", action="store_true", help="tiny budgets (the test suite's run)")
    ap.add_argument(
        "--network", type=Path, default=None, help="a packaged network (default jaxlidar/data/gain_net.npz)"
    )
    ap.add_argument("--maps", type=int, default=None, help="random floor plans of (c) (default 10; 1 with --quick)")
    ap.add_argument("--ks", nargs="+", type=int, default=None, help="default 2 4 6 8 (2 with --quick)")
    ap.add_argument(
        "--time-limit",
        type=cli.finite_float,
        default=None,
        help="the site solver's, per (map, K) (default 20; 2 with --quick)",
    )
    ap.add_argument(
        "--out", type=Path, default=None, help="default results/learned (results-quick/learned with --quick)"
    )
    args = ap.parse_args(argv)
    defaults = dict(maps=1, ks=[2], time_limit=2.0) if args.quick else dict(maps=10, ks=[2, 4, 6, 8], time_limit=20.0)
    for name, value in defaults.items():  # --quick sets the budgets a flag does not
        if getattr(args, name) is None:
            setattr(args, name, value)
    check_int(args.maps, "--maps", 0, 100)
    check_placement_args(args, 16, "results-quick/learned", "results/learned")
    args.reps = 200 if args.quick else statistics.DEFAULT_REPS
    return args


def test_sites(args):
    """(test set, name, a function of K that gives the SiteProblem) of every map of (c) and (d)."""
    side, cell = (40, 0.25) if args.quick else (120, 0.10)
    out = []
    for i in range(args.maps):
        grid = random_rooms((side, side), LARGE_SEED + i)
        site = sites.Site(np.where(grid, sites.OCCUPIED, sites.FREE).astype(np.uint8), sites.MapFrame(0.10))
        out.append(
            (
                "(c) 120 x 120 random rooms" if not args.quick else "(c) random rooms",
                f"rooms-{i}",
                lambda k, site=site: sites.make_problem(site, [(preset("livox-mid70"), k)]),
            )
        )
    for name in ("office",) if args.quick else tuple(SITE_SENSORS):
        rules = example_sites.RULES[name]
        site = example_sites.EXAMPLES[name]()
        site = sites.resample(site, cell if args.quick else rules.cell) if (args.quick or rules.cell) else site
        mount = sites.mount_near_walls(site.obstacles(), rules.near_walls / site.frame.resolution)
        out.append(
            (
                "(d) example sites",
                name,
                lambda k, site=site, mount=mount, rules=rules, name=name: sites.make_problem(
                    site,
                    [(preset(SITE_SENSORS[name]), k)],
                    mount=mount,
                    min_spacing=rules.min_spacing / site.frame.resolution,
                ),
            )
        )
    return out


def evaluate(args, network, make) -> list[dict]:
    """One record per K on one site (see the module docstring)."""
    t0 = time.perf_counter()
    sets = sites.build_sets(make(args.ks[0]))  # the same for every K: the counts are not in them
    sets_s = time.perf_counter() - t0
    records = []
    for k in args.ks:
        problem = make(k)
        rec = dict(K=k, n_target=int(problem.target.sum()))
        bounds = []
        for method in ("optimum", "greedy"):
            plan = sites.solve(problem, method, time_limit=args.time_limit, sets=sets)
            rec[method], rec[f"{method}_s"] = plan.covered, sets_s + plan.seconds
            rec[f"{method}_status"] = plan.status
            bounds.append(round(plan.upper_bound * plan.n_target))
        for name, verify in (("net", 0), ("net_verified", VERIFY)):
            placed = sites.place_by_network(problem, network, verify)
            rec[name], rec[f"{name}_s"] = placed.covered, placed.seconds
        rec["bound"] = min(bounds)
        rec["proven_optimal"] = rec["optimum"] == rec["bound"]
        records.append(rec)
    return records


def scores_of(rows, method: str, ks) -> np.ndarray:
    """float[maps, K]: ``method``'s coverage over the least proven bound of each (map, K)."""
    return np.stack([np.array([r[method] / r["bound"] for r in rows if r["K"] == k]) for k in ks], axis=1)


def report(args, records) -> str:
    """Markdown (also written with a CSV): per test set and method, the mean and IQM of coverage
    over the bound with 95% stratified-bootstrap intervals (maps resampled within each K), the
    median placement time; then the mean by K."""
    lines = [
        "| Test set | Method | Mean % of the bound [95% CI] | IQM % [95% CI] | Median placement time (s) |",
        "|---|---|---|---|---|",
    ]
    csv = ["test_set,method,mean,mean_low,mean_high,iqm,iqm_low,iqm_high,median_s"]
    for group in dict.fromkeys(r["set"] for r in records):
        rows = [r for r in records if r["set"] == group]
        for m in METHODS:
            mean, iqm = score_intervals(scores_of(rows, m, args.ks), args.reps, f"{group}/{m}")
            sec = float(np.median([r[f"{m}_s"] for r in rows]))
            lines.append(f"| {group} | {LABELS[m]} | {percent(mean)} | {percent(iqm)} | {sec:.3f} |")
            csv.append(",".join([group, m] + csv_fields(mean, iqm) + [f"{sec:.4f}"]))
    lines += [
        "",
        "Mean % of the bound by K (every map of a set):",
        "",
        "| Test set | Method | " + " | ".join(f"K={k}" for k in args.ks) + " |",
        "|---|---|" + "---|" * len(args.ks),
    ]
    for group in dict.fromkeys(r["set"] for r in records):
        for m in METHODS:
            by_k = [np.mean([r[m] / r["bound"] for r in records if r["set"] == group and r["K"] == k]) for k in args.ks]
            lines.append(f"| {group} | {LABELS[m]} | " + " | ".join(f"{100 * v:.1f}" for v in by_k) + " |")
    unproven = sum(not r["proven_optimal"] for r in records)
    table = "\n".join(lines)
    atomic_write_text(args.out / "learned_large.csv", "\n".join(csv) + "\n")
    atomic_write_text(
        args.out / "learned_large.md",
        f"# Learned placement on larger maps and sites\n\n"
        f"{len({(r['set'], r['map']) for r in records})} maps, K in {args.ks}; the optimum proven in "
        f"{len(records) - unproven} of {len(records)} (map, K) cells (elsewhere scored against the proven bound).\n\n"
        f"{table}\n",
    )
    return table


def main(argv=None) -> None:
    args = parse_args(argv)
    print_header("learned placement on larger maps and sites: the gain network against the proven bound")
    network = gain.load_network(args.network)
    # not --maps: a map's records do not depend on how many there are (a rerun with more adds maps);
    # the network by its weights, not its file: the same network from another file resumes
    settings = dict(
        network=gain.digest(network), ks=args.ks, time_limit=args.time_limit, quick=args.quick, verify=VERIFY
    )
    path = args.out / "records_large.json"
    records = load_records(path, settings)  # before any compute
    done = {(r["set"], r["map"]) for r in records}
    for group, name, make in test_sites(args):
        if (group, name) in done:
            continue
        t0 = time.perf_counter()
        new = [dict(set=group, map=name, **r) for r in evaluate(args, network, make)]
        records += new
        atomic_write_text(path, json.dumps(dict(settings=settings, records=records)))
        print(
            f"{name}: "
            + "  ".join(
                f"K={r['K']} bound {r['bound']} solver {r['optimum']} greedy {r['greedy']} net {r['net']} "
                f"checked {r['net_verified']}"
                for r in new
            )
            + f"  ({time.perf_counter() - t0:.1f} s)",
            flush=True,
        )
    print(report(args, records))
    print(f"wrote {args.out}/ (learned_large.md, .csv, records_large.json)")


if __name__ == "__main__":
    cli.run(main, "experiments.learned_large")
