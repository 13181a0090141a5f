"""The learned-placement evaluation from one command: every test set x method, with intervals and
placement times, in one table and one figure.

    python -m experiments.learned_all [--quick] [--out results/learned]     (also: make learned)

Runs, each resuming what an earlier run (of it or of the step alone) finished:

1. ``experiments.learned``: trains the gain network (or loads it), scores it, its ablation, static
   greedy and greedy + 1-swap on (a) the zero-shot test maps and (b) the paper maps, K = 1..5,
   against the certified optima; packages seed 0's network as ``<out>/network.npz``;
2. ``experiments.learned_baselines``: the paper's zero-shot DQN and IQL on the same maps, against
   the same optima;
3. ``experiments.learned_large``: that same network (``--network <out>/network.npz``) on (c) random
   floor plans of 120 x 120 cells and (d) the example sites, K = 2, 4, 6, 8, against the site
   solver's proven bound;

then writes ``<out>/learned_all.md``, ``.csv`` and ``.png`` from their records. ``--quick`` runs
every step on its tiny budgets (the test suite's run). The steps run with their default settings
(their own ``--help`` lists the others); records of other settings in ``--out`` are refused, as
each step refuses them. Bad arguments: one line on stderr, exit status 2.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

import experiments.cpu_devices  # noqa: F401  (must precede jax: one XLA device per core)
import experiments.xla_flags  # noqa: F401
from experiments import learned, learned_baselines, learned_large
from experiments.common import csv_fields, percent, print_header, score_intervals
from jaxlidar import cli
from jaxlidar.io import atomic_write_text
from jaxlidar.paper import statistics

SETS = learned.SETS  # (a) and (b)


def parse_args(argv=None):
    ap = cli.Parser(
        prog="experiments.learned_all", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--quick", action="store_true", help="every step on its tiny budgets (the test suite's run)")
    ap.add_argument(
        "--out", type=Path, default=None, help="default results/learned (results-quick/learned with --quick)"
    )
    args = ap.parse_args(argv)
    args.out = args.out or Path("results-quick/learned" if args.quick else "results/learned")
    cli.check_output_dir(args.out)
    args.reps = 200 if args.quick else statistics.DEFAULT_REPS
    return args


def k_text(ks) -> str:
    ks = sorted(ks)
    return f"{ks[0]}-{ks[-1]}" if len(ks) > 2 and ks == list(range(ks[0], ks[-1] + 1)) else ", ".join(map(str, ks))


def rows(out: Path) -> list[dict]:
    """One row per (test set, method): its scores (float[runs, K], a fraction of the optimum or the
    bound), the K values, the median placement time in ms (None where it is not measured apart)."""
    table = []
    found = json.loads((out / "records.json").read_text())
    ks = found["settings"]["ks"]
    timed = json.loads((out / "timings.json").read_text())["median_ms"]  # the greedy methods' times, timed apart
    for group, member in SETS.items():
        recs = [r for r in found["records"] if member(r["set"])]
        for m in learned.METHODS:
            table.append(
                dict(
                    set=group,
                    method=m,
                    label=learned.LABELS[m],
                    ks=ks,
                    scores=learned.scores_of(recs, m, ks),
                    ms=learned.median_ms(recs, m, timed),
                )
            )
    results = {m: json.loads((out / f).read_text()) for m, f in learned_baselines.FILES.items() if (out / f).is_file()}
    if results:
        base_ks = next(iter(results.values()))["settings"]["ks"]
        for name, s, ms in learned_baselines.method_scores(found, results, base_ks):
            for group in SETS:
                table.append(
                    dict(
                        set=group, method=name, label=learned_baselines.LABELS[name], ks=base_ks, scores=s[group], ms=ms
                    )
                )
    large = json.loads((out / "records_large.json").read_text())
    large_ks = large["settings"]["ks"]
    for group in dict.fromkeys(r["set"] for r in large["records"]):
        recs = [r for r in large["records"] if r["set"] == group]
        for m in learned_large.METHODS:
            table.append(
                dict(
                    set=group,
                    method=m,
                    label=learned_large.LABELS[m],
                    ks=large_ks,
                    scores=learned_large.scores_of(recs, m, large_ks),
                    ms=1000 * float(np.median([r[f"{m}_s"] for r in recs])),
                )
            )
    order = list(dict.fromkeys(r["set"] for r in table))
    return sorted(table, key=lambda r: order.index(r["set"]))  # stable: each set's methods in the order above


def report(args, table) -> str:
    """Markdown of ``table`` (also written as CSV with every interval's ends); returns it."""
    lines = [
        "| Test set | Method | K | Mean % of optimum or bound [95% CI] | IQM % [95% CI] | Median placement time (ms) |",
        "|---|---|---|---|---|---|",
    ]
    csv = ["test_set,method,ks,mean,mean_low,mean_high,iqm,iqm_low,iqm_high,median_ms"]
    for row in table:
        mean, iqm = score_intervals(row["scores"], args.reps, f"{row['set']}/{row['method']}")
        row.update(mean=mean, iqm=iqm)
        ms = learned.time_text(row["ms"], row["method"] if row["set"] in SETS else "")  # (a), (b): greedy's timed apart
        lines.append(
            f"| {row['set']} | {row['label']} | {k_text(row['ks'])} | {percent(mean)} | {percent(iqm)} | {ms} |"
        )
        csv.append(
            ",".join(
                [row["set"], row["method"], " ".join(map(str, row["ks"]))]
                + csv_fields(mean, iqm)
                + ["" if row["ms"] is None else f"{row['ms']:.2f}"]
            )
        )
    atomic_write_text(args.out / "learned_all.csv", "\n".join(csv) + "\n")
    return "\n".join(lines)


def figure(args, table) -> None:
    """One panel per test set: each method's mean % (of the optimum, or of the bound on (c), (d))
    with its 95% interval."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = list(dict.fromkeys(r["set"] for r in table))
    fig, axes = plt.subplots(
        len(groups),
        1,
        figsize=(8, 1.2 + 0.42 * len(table)),
        squeeze=False,
        gridspec_kw=dict(height_ratios=[sum(r["set"] == g for r in table) for g in groups]),
    )
    for ax, group in zip(axes[:, 0], groups):
        mine = [r for r in table if r["set"] == group]
        y = np.arange(len(mine))[::-1]
        means = np.array([100 * r["mean"].estimate for r in mine])
        err = np.array(
            [[100 * (r["mean"].estimate - r["mean"].low), 100 * (r["mean"].high - r["mean"].estimate)] for r in mine]
        ).T
        colors = [
            "tab:green"
            if r["method"].startswith("net")
            else "tab:gray"
            if r["method"] == "random_verified"
            else "tab:red"
            if r["method"] in learned_baselines.LABELS
            else "tab:blue"
            for r in mine
        ]
        ax.barh(y, means, xerr=err, color=colors, capsize=2)
        ax.set_yticks(y, [r["label"] for r in mine], fontsize=7)
        ax.set_xlim(0, 102)
        ax.set_title(
            group + (" (% of the optimum)" if group in SETS else " (% of the proven bound)"), fontsize=9, loc="left"
        )
    axes[-1, 0].set_xlabel("mean coverage, % [95% CI]")
    fig.tight_layout()
    fig.savefig(args.out / "learned_all.png", dpi=120)
    plt.close(fig)


def main(argv=None) -> None:
    args = parse_args(argv)
    quick = ["--quick"] if args.quick else []
    network = args.out / "network.npz"
    learned.main(quick + ["--out", str(args.out), "--package", str(network)])
    learned_baselines.main(quick + ["--out", str(args.out)])
    learned_large.main(quick + ["--out", str(args.out), "--network", str(network)])
    print_header("learned placement: every test set and method")
    table = rows(args.out)
    text = report(args, table)
    figure(args, table)
    atomic_write_text(
        args.out / "learned_all.md",
        "# Learned placement: every test set and method\n\n"
        "Coverage as a fraction of the certified optimum of each (map, K) on (a) and (b) (of the proven bound where "
        "the optimum is not proven), of the least proven bound on (c) and (d); mean and IQM over the (map, K) "
        "cells with 95% stratified-bootstrap intervals (maps resampled within each K). Placement time on a new map, "
        "compilation excluded, everything else the method needs included (the table or the visible sets for the "
        "exact methods and the baselines; IQL's training on the map, 8 maps at once); static greedy's and greedy + "
        "1-swap's on (a) and (b) timed apart "
        "from the evaluation on the paper maps and 3 test maps per obstacle count (the median over K). From "
        f"`python -m experiments.learned_all{' --quick' if args.quick else ''}`.\n\n{text}\n\n"
        "![learned_all](learned_all.png)\n",
    )
    print(text)
    print(f"wrote {args.out}/ (learned_all.md, .csv, .png)")


if __name__ == "__main__":
    cli.run(main, "experiments.learned_all")
