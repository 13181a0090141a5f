"""Learned placement that transfers: the gain network trained on random maps only, frozen, then
placing sensors on maps it never saw, scored against the certified optimum of each (map, K).

    python -m experiments.learned [--quick] [--out results/learned] [--train-maps 300] [--steps 4000]
                                  [--seeds 1] [--test-maps 30] [--ks 1 2 3 4 5] [--time-limit 30]
                                  [--package FILE.npz] [--train-only]

``--package FILE`` also writes seed 0's network in the format ``jaxlidar place --method learned``
loads (:func:`jaxlidar.gain.construct.load_network`; the network in the repository,
``jaxlidar/data/gain_net.npz``, is this command's with its default settings:
``python -m experiments.learned --train-only --package jaxlidar/data/gain_net.npz``);
``--train-only`` stops after training.

1. **Train** (skipped when ``<out>/gain_net.npz`` holds networks trained with the same settings):
   states of greedy placements on ``--train-maps`` maps of the paper's zero-shot *training*
   distribution and random floor plans (:mod:`jaxlidar.gain.data`), then ``--seeds``
   networks in one ``jax.jit(jax.vmap(train))`` program (:mod:`jaxlidar.gain.network`).
2. **Evaluate**, per test map (records in ``<out>/records.json``, rewritten atomically after each
   map; a rerun skips the maps already there): (a) ``--test-maps`` maps of each obstacle count
   1, 2, 4 of the paper's zero-shot *test* distribution, disjoint by seed from every training
   map; (b) the three paper maps. For each K: the certified optimum and its proven bound
   (:func:`jaxlidar.optimum.records.run_optimum`, ``--time-limit`` seconds for K = 3's branch and
   bound), static greedy and greedy + 1-swap on the table, and each network's placement
   (:mod:`jaxlidar.gain.construct`), alone and with its 32 best positions checked exactly a
   step, and the ablation that checks 32 random positions a step instead (what the network adds).
   Placement times include everything a method needs on a new map: greedy's table build, the
   network's forward passes and line of sight (compilation excluded for both: done once per shape).
3. **Report**: ``<out>/learned_placement.md`` and ``.csv``, per test set and method: the mean and
   IQM of coverage as a fraction of the optimum (of the proven bound where the optimum is not
   proven) with 95% stratified-bootstrap intervals (maps resampled within each K), and the median
   placement time, by K, and the placement time of K = 8 on random floor plans of 60, 120 and
   256 cells a side; and the figure ``<out>/learned_placement.png``. Placement times by K timed
   apart from the evaluation (the network, static greedy and greedy + 1-swap, tables included,
   on the paper maps and 3 test maps per obstacle count) also go to ``<out>/timings.json``; the
   summary table's times of the two greedy methods are those.

``--quick`` runs the same pipeline on tiny budgets (the test suite's run: one test map per obstacle
count, paper map 1, K = 1, 2). Bad arguments are refused
before any compute: one line on stderr, exit status 2.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import jax
import numpy as np

import experiments.xla_flags  # noqa: F401  (must precede jax)
from experiments.common import (
    check_placement_args,
    csv_fields,
    load_records,
    percent,
    print_header,
    score_intervals,
    timed_table,
)
from jaxlidar import checkpoint, cli, gain, maps
from jaxlidar.io import atomic_write_text
from jaxlidar.maps.floor_plans import random_rooms
from jaxlidar.optimum.heuristics import greedy_then_swap, lazy_greedy, swap_search
from jaxlidar.optimum.records import run_optimum
from jaxlidar.paper import gain_runs, statistics
from jaxlidar.validation import check_int
from jaxlidar.visibility import SensorConfig, visibility_rows, visibility_table

TEST_OBSTACLES = (1, 2, 4)
TIMING_SIDES = (60, 120, 256)  # square random floor plans the placement time is measured on, K = 8
TIMING_SEED = 30_000  # their seeds: TIMING_SEED + side (the training plans draw from jaxlidar.gain.ROOMS_SEED)
VERIFY = 32  # positions checked exactly a step by the verified variant
SETS = {
    "(a) zero-shot test maps": lambda name: name.startswith("random-"),
    "(b) paper maps": lambda name: name == "paper",
}
METHODS = ("greedy", "greedy_swap", "net", "net_verified", "random_verified")
LABELS = {
    "greedy": "Static greedy (table)",
    "greedy_swap": "Greedy + 1-swap (table)",
    "net": "Gain network",
    "net_verified": f"Gain network + its {VERIFY} best positions checked",
    "random_verified": f"{VERIFY} random positions checked (ablation: no network)",
}


def parse_args(argv=None):
    ap = cli.Parser(
        prog="experiments.learned", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--quick", action="store_true", help="tiny budgets: the whole pipeline in about a minute")
    ap.add_argument("--train-maps", type=int, default=None, help="default 300 (4 with --quick)")
    ap.add_argument("--steps", type=int, default=None, help="Adam steps (default 4000; 4 with --quick)")
    ap.add_argument("--seeds", type=int, default=1, help="networks trained (one vmapped program), each evaluated")
    ap.add_argument(
        "--test-maps", type=int, default=None, help="test maps per obstacle count (default 30; 1 with --quick)"
    )
    ap.add_argument("--ks", nargs="+", type=int, default=None, help="default 1 2 3 4 5 (1 2 with --quick)")
    ap.add_argument(
        "--time-limit",
        type=cli.finite_float,
        default=None,
        help="seconds for the optimum's K = 3 branch and bound (default 30; 5 with --quick)",
    )
    ap.add_argument(
        "--out", type=Path, default=None, help="default results/learned (results-quick/learned with --quick)"
    )
    ap.add_argument(
        "--package",
        type=Path,
        default=None,
        help="also write seed 0's network here (.npz), as jaxlidar place --method learned loads it",
    )
    ap.add_argument("--train-only", action="store_true", help="stop after training (and --package)")
    args = ap.parse_args(argv)
    defaults = (
        dict(train_maps=4, steps=4, test_maps=1, ks=[1, 2], time_limit=5.0)
        if args.quick
        else dict(train_maps=300, steps=4000, test_maps=30, ks=[1, 2, 3, 4, 5], time_limit=30.0)
    )
    for name, value in defaults.items():  # --quick sets the budgets a flag does not
        if getattr(args, name) is None:
            setattr(args, name, value)
    args.reps = 200 if args.quick else statistics.DEFAULT_REPS  # bootstrap resamples of each interval
    check_int(args.train_maps, "--train-maps", 1)
    check_int(args.steps, "--steps", 1)
    check_int(args.seeds, "--seeds", 1, 16)  # each seed trains its own network in the one program
    check_int(args.test_maps, "--test-maps", 1)
    check_placement_args(args, 8, "results-quick/learned", "results/learned")
    if args.package is not None:
        if args.package.suffix.lower() != ".npz" or args.package.is_dir():
            raise ValueError(f"--package must name a .npz file, got {args.package}")
        if args.package.resolve() == (args.out / "gain_net.npz").resolve():
            raise ValueError(
                f"--package {args.package} is the training's own checkpoint (every seed's networks): name another file"
            )
        cli.check_output_dir(args.package.parent, "--package")
    return args


def net_config(args) -> gain.GainNetConfig:
    if args.quick:
        return gain.GainNetConfig(widths=(8, 8), batch=2, steps=args.steps, log_every=args.steps)
    return gain.trained_for(args.steps)


def train_settings(args) -> dict:
    return dict(config=dataclasses.asdict(net_config(args)), train_maps=args.train_maps, seeds=args.seeds, data_seed=0)


def trained_networks(args, config):
    """The ``--seeds`` networks (stacked on a leading axis) and their loss curves: loaded from
    ``<out>/gain_net.npz`` when it was trained with these settings, else trained and saved."""
    path = args.out / "gain_net.npz"
    meta = json.loads(json.dumps(train_settings(args)))
    if path.exists():
        like = jax.jit(jax.vmap(lambda k: gain.init_net(k, config)))(jax.random.split(jax.random.key(0), args.seeds))
        try:
            params, stored = checkpoint.load(path, like)
        except ValueError:
            stored = None
        if stored is not None and stored.get("settings") == meta:
            print(f"networks: {path} (trained earlier with these settings)")
            return params, np.asarray(stored["loss"])
    # the protocol's recipe (gain_runs.train_gain_nets): seed s trains from split(key(0), seeds)[s]
    nets, loss, info = gain_runs.train_gain_nets(args.seeds, config, args.train_maps, data_seed=0, base_seed=0)
    print(
        f"trained {args.seeds} network(s) on {info['n_states']} states of {args.train_maps} maps "
        f"({info['data_s']:.1f} s of "
        f"data), {config.steps} steps, in {info['train_s']:.1f} s (compile included); loss {loss[:, 0].mean():.4f} -> "
        f"{loss[:, -1].mean():.4f}",
        flush=True,
    )
    checkpoint.save(path, nets, dict(settings=meta, loss=loss.tolist(), **info))
    return nets, loss


def network(nets, seed: int):
    """Seed ``seed``'s network of the stack ``nets`` (a leading seed axis on every leaf)."""
    return jax.tree.map(lambda x: x[seed], nets)


def test_maps(args) -> list[tuple[str, int, np.ndarray]]:
    """(test set, index, grid) of every test map."""
    out = [
        (f"random-{n}", i, g)
        for n in TEST_OBSTACLES
        for i, g in enumerate(maps.zero_shot_maps("test", n, args.test_maps))
    ]
    paper = maps.PAPER_OBSTACLE_COUNTS[:1] if args.quick else maps.PAPER_OBSTACLE_COUNTS
    return out + [("paper", n, maps.paper_map(n)) for n in paper]


def evaluate_map(args, config, nets, grid) -> list[dict]:
    """One record per K on one map (see the module docstring)."""
    cfg = SensorConfig()
    n_free = int((~grid).sum())
    table, table_s = timed_table(grid, cfg)
    optimum = {r["K"]: r for r in run_optimum({0: (grid, table)}, ks=args.ks, time_limit=args.time_limit)}
    seeds = [network(nets, s) for s in range(args.seeds)]
    records = []
    for k in args.ks:
        o = optimum[k]
        t0 = time.perf_counter()
        _, greedy_cells, _ = lazy_greedy(table, k)
        greedy_s = table_s + time.perf_counter() - t0
        rec = dict(
            K=k,
            n_free=n_free,
            optimum=round(o["coverage"] * n_free),
            bound=round(o["upper_bound"] * n_free),
            proven_optimal=o["proven_optimal"],
            greedy=[greedy_cells],
            greedy_swap=[round(o["greedy_swap"] * n_free)],
            greedy_s=[greedy_s],
            net=[],
            net_s=[],
            net_verified=[],
            net_verified_s=[],
            net_poses=[],
            net_verified_poses=[],
        )
        for params in seeds:
            for name, verify in (("net", 0), ("net_verified", VERIFY)):
                placed = gain.place(params, config, grid, k, cfg, verify=verify)
                rec[name].append(placed.covered)
                rec[f"{name}_s"].append(placed.seconds)
                rec[f"{name}_poses"].append(placed.poses.tolist())
        placed = gain.place_random(grid, k, cfg, verify=VERIFY, seed=k)
        rec.update(random_verified=[placed.covered], random_verified_s=[placed.seconds])
        records.append(rec)
    return records


def size_timings(args, config, nets) -> list[str]:
    """Markdown rows: the placement time of K = 8 sensors on a random floor plan per side of
    ``TIMING_SIDES`` (60 only with --quick), the network compiled for the shape first, best of 3."""
    params = network(nets, 0)
    rows = ["| Map | Gain network (s) | Gain network + 32 checked (s) |", "|---|---|---|"]
    for side in TIMING_SIDES[:1] if args.quick else TIMING_SIDES:
        grid = random_rooms((side, side), TIMING_SEED + side)
        gain.score_map(params, config, grid, grid)
        best = [min(gain.place(params, config, grid, 8, verify=v).seconds for _ in range(3)) for v in (0, VERIFY)]
        rows.append(f"| {side} x {side} random rooms, K = 8 | {best[0]:.3f} | {best[1]:.3f} |")
    return rows


def timing_grids(args) -> list[np.ndarray]:
    """The maps placement is timed on apart from the evaluation: the paper maps and the first 3
    test maps of each obstacle count (paper map 1 only with --quick)."""
    return [g for name, i, g in test_maps(args) if name == "paper" or i < 3]


def exact_seconds(args, grids) -> dict:
    """{"greedy": [[s by map] by K], "greedy_swap": ...}: seconds of static greedy and of greedy +
    1-swap on a new map, the map's table build (timed once a map) included, each K compiled on the
    first map first."""
    built = [timed_table(g, SensorConfig()) for g in grids]
    out = {"greedy": [], "greedy_swap": []}
    for k in args.ks:
        greedy_then_swap(built[0][0], k)  # compiles for this K (and the table's shape)
        greedy, swap = [], []
        for table, table_s in built:  # greedy + 1-swap is greedy, then 1-swap from its picks: greedy runs once
            t0 = time.perf_counter()
            rows, _, _ = lazy_greedy(table, k)
            t1 = time.perf_counter()
            jax.block_until_ready(swap_search(table, rows))
            greedy.append(table_s + t1 - t0)
            swap.append(table_s + time.perf_counter() - t0)
        out["greedy"].append(greedy)
        out["greedy_swap"].append(swap)
    return out


def timings_by_k(args, config, nets) -> tuple[list[str], int, dict]:
    """Markdown rows: the placement time by K timed apart from the evaluation (whose times are
    single calls between the optimum's runs, which leave the caches cold), on
    :func:`timing_grids`: the network's first call on each map (new to the placer; the network
    compiled for the shape before), and greedy + 1-swap with the table build (which the evaluation
    does not time: run_optimum runs it); the median over the maps, in ms. Also returns the number
    of maps and {method: [ms by K]}."""
    params = network(nets, 0)
    grids = timing_grids(args)
    rows = ["| Method | " + " | ".join(f"K={k}" for k in args.ks) + " |", "|---|" + "---|" * len(args.ks)]
    timed = {}
    for name, verify in (("net", 0), ("net_verified", VERIFY)):
        timed[name] = [
            1000 * float(np.median([gain.place(params, config, g, k, verify=verify).seconds for g in grids]))
            for k in args.ks
        ]
    for name, seconds in exact_seconds(args, grids).items():
        timed[name] = [1000 * float(np.median(s)) for s in seconds]
    for name, label in (
        ("net", "Gain network"),
        ("net_verified", f"Gain network + {VERIFY} checked"),
        ("greedy", "Static greedy, table included"),
        ("greedy_swap", "Greedy + 1-swap, table included"),
    ):
        rows.append(f"| {label} | " + " | ".join(f"{v:.1f}" for v in timed[name]) + " |")
    return rows, len(grids), timed


def warm_up(config, nets, shape) -> None:
    """Compile the table builder and the network for ``shape`` once, outside every timing."""
    grid = np.zeros(shape, bool)
    jax.block_until_ready(visibility_table(grid, SensorConfig()))
    visibility_rows(grid, SensorConfig(), np.zeros((1, 2), int))  # the line-of-sight kernel (Numba)
    gain.score_map(network(nets, 0), config, grid, grid)


def scores_of(records, method: str, ks) -> np.ndarray:
    """float[seeds x maps, K]: coverage over the optimum (the bound where not proven), one column a K."""
    cols = []
    for k in ks:
        rows = [r for r in records if r["K"] == k]
        cols.append(
            np.concatenate(
                [np.asarray(r[method], float) / (r["optimum"] if r["proven_optimal"] else r["bound"]) for r in rows]
            )
        )
    return np.stack(cols, axis=1)


TIMED_APART = ("greedy", "greedy_swap")  # summary times from timings_by_k, not from the evaluation


def median_ms(rows, method: str, timed: dict | None = None) -> float | None:
    """The median placement time (ms) of ``method`` over ``rows``. Static greedy and greedy + 1-swap
    take theirs from ``timed`` (the timed-apart medians by K of :func:`timings_by_k`, their median
    over K): the evaluation does not time 1-swap (run_optimum runs it), and the two are compared on
    the same maps, the same way; None for them without ``timed``."""
    if method in TIMED_APART:
        return None if timed is None else float(np.median(timed[method]))
    return 1000 * float(np.median([t for r in rows for t in r[f"{method}_s"]]))


def time_text(ms: float | None, method: str) -> str:
    """A table's time cell: '-' where there is none; the timed-apart ones marked."""
    return "-" if ms is None else f"{ms:.1f}" + (" (apart)" if method in TIMED_APART else "")


def report(args, config, nets, records) -> str:
    sets = [f"random-{n}" for n in TEST_OBSTACLES] + ["paper"]
    groups = {group: [s for s in sets if member(s)] for group, member in SETS.items()}
    lines = [
        "| Test set | Method | Mean % of optimum [95% CI] | IQM % [95% CI] | Median placement time (ms) |",
        "|---|---|---|---|---|",
    ]
    csv = ["test_set,method,mean,mean_low,mean_high,iqm,iqm_low,iqm_high,median_ms"]
    timing_rows, n_timed, timed = timings_by_k(args, config, nets)
    atomic_write_text(args.out / "timings.json", json.dumps(dict(ks=args.ks, maps=n_timed, median_ms=timed)))
    for group, members in groups.items():
        rows = [r for r in records if r["set"] in members]
        for m in METHODS:
            mean, iqm = score_intervals(scores_of(rows, m, args.ks), args.reps, f"{group}/{m}")
            ms = median_ms(rows, m, timed)
            lines.append(f"| {group} | {LABELS[m]} | {percent(mean)} | {percent(iqm)} | {time_text(ms, m)} |")
            csv.append(",".join([group, m] + csv_fields(mean, iqm) + [f"{ms:.2f}" if ms is not None else ""]))
    atomic_write_text(args.out / "learned_placement.csv", "\n".join(csv) + "\n")
    lines += [
        "",
        "Mean % of optimum by K, every test map:",
        "",
        "| Method | " + " | ".join(f"K={k}" for k in args.ks) + " |",
        "|---|" + "---|" * len(args.ks),
    ]
    for m in METHODS:
        by_k = scores_of(records, m, args.ks).mean(axis=0)
        lines.append(f"| {LABELS[m]} | " + " | ".join(f"{100 * v:.1f}" for v in by_k) + " |")
    lines += [
        "",
        "Median placement time (ms) by K, every test map:",
        "",
        "| Method | " + " | ".join(f"K={k}" for k in args.ks) + " |",
        "|---|" + "---|" * len(args.ks),
    ]
    for m in ("greedy", "net", "net_verified", "random_verified"):
        ms = [1000 * np.median([t for r in records if r["K"] == k for t in r[f"{m}_s"]]) for k in args.ks]
        lines.append(f"| {LABELS[m]} | " + " | ".join(f"{v:.1f}" for v in ms) + " |")
    lines += [
        "",
        f"Placement time by K timed apart from the evaluation: the first call on each of {n_timed} maps (the "
        "paper maps, 3 test maps per obstacle count), median (ms):",
        "",
    ] + timing_rows
    lines += ["", "Placement time on larger maps (the same frozen network):", ""] + size_timings(args, config, nets)
    table = "\n".join(lines)
    n_maps = len({(r["set"], r["map"]) for r in records})
    unproven = sum(not r["proven_optimal"] for r in records)
    atomic_write_text(
        args.out / "learned_placement.md",
        f"# Learned placement\n\n{n_maps} test maps, K in {args.ks}; "
        f"{unproven} of {len(records)} (map, K) cells scored against the proven bound (optimum not proven).\n\n"
        f"{table}\n",
    )
    figure(args, records, sets)
    return table


def figure(args, records, sets) -> None:
    """Left: mean % of the optimum by K over every test map; right: by test set, mean over K."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (by_k, by_set) = plt.subplots(1, 2, figsize=(10, 3.8), gridspec_kw=dict(width_ratios=[1, 1.2]))
    width = 0.8 / len(METHODS)
    for j, m in enumerate(METHODS):
        by_k.plot(args.ks, 100 * scores_of(records, m, args.ks).mean(axis=0), marker="o", label=LABELS[m])
        means = [scores_of([r for r in records if r["set"] == s], m, args.ks).mean() for s in sets]
        by_set.bar(np.arange(len(sets)) + (j - (len(METHODS) - 1) / 2) * width, 100 * np.asarray(means), width)
    by_k.set_xlabel("K (LiDARs)")
    by_k.set_xticks(args.ks)
    by_k.set_ylabel("% of the optimum")
    by_k.legend(fontsize=7, loc="lower right")
    by_set.set_xticks(np.arange(len(sets)), sets)
    by_set.set_ylim(80, 100.5)
    by_set.set_title("by test set, mean over K", fontsize=9)
    by_k.set_title("by K, every test map", fontsize=9)
    fig.tight_layout()
    fig.savefig(args.out / "learned_placement.png", dpi=120)
    plt.close(fig)


def main(argv=None) -> None:
    args = parse_args(argv)
    print_header("learned placement: the gain network against the certified optimum")
    config = net_config(args)
    settings = json.loads(
        json.dumps(
            dict(
                train=train_settings(args),
                test_maps=args.test_maps,
                quick=args.quick,
                ks=args.ks,
                time_limit=args.time_limit,
                verify=VERIFY,
            )
        )
    )
    path = args.out / "records.json"
    records = load_records(path, settings)  # before any compute: records of other settings are refused
    nets, loss = trained_networks(args, config)
    if args.package is not None:
        gain.save_network(
            args.package,
            network(nets, 0),
            config,
            SensorConfig(),
            dict(
                trained_by="python -m experiments.learned",
                settings=train_settings(args),
                final_loss=float(np.asarray(loss)[0, -1]),
            ),
        )
        print(f"wrote {args.package} (seed 0's network, for jaxlidar place --method learned)")
    if args.train_only:
        return
    done = {(r["set"], r["map"]) for r in records}
    warm_up(config, nets, (60, 60))
    for name, index, grid in test_maps(args):
        if (name, index) in done:
            continue
        t0 = time.perf_counter()
        new = [dict(set=name, map=index, **r) for r in evaluate_map(args, config, nets, grid)]
        records += new
        atomic_write_text(path, json.dumps(dict(settings=settings, records=records)))
        print(
            f"{name} map {index}: "
            + "  ".join(
                f"K={r['K']} opt {r['optimum']} greedy {r['greedy'][0]} net {np.mean(r['net']):.0f} "
                f"checked {np.mean(r['net_verified']):.0f}"
                for r in new
            )
            + f"  ({time.perf_counter() - t0:.1f} s)",
            flush=True,
        )
    print(report(args, config, nets, records))
    print(f"wrote {args.out}/ (learned_placement.md, .csv, .png, timings.json, records.json, gain_net.npz)")


if __name__ == "__main__":
    cli.run(main, "experiments.learned")
