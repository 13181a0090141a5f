"""The paper's zero-shot DQN as the learned-placement baseline on test sets (a) and (b): the
protocol's zero-shot DQN (``protocol.run_dqn_zero_shot``, the paper's budget and our
hyperparameters: 40,000 env steps on random training maps per (#obstacles, K), frozen), evaluated
on the same test maps as the gain network, scored against the same optima.

    python -m experiments.learned_dqn [--quick] [--seeds 1] [--out results/learned]

Reads the optima from ``<out>/records.json`` (``python -m experiments.learned`` first, with the
same ``--quick``), trains and evaluates DQN on (a) its ``test_maps`` zero-shot test maps per
obstacle count (the protocol's test maps i = 0.., the gain network's (a) maps) and (b) the paper
maps (the best state of the frozen networks' greedy rollout from each seed's start, as the
protocol's Table III reads it), and writes ``<out>/learned_dqn.md`` and ``records_dqn.json``.
Bad arguments: one line on stderr, exit status 2.
"""

from __future__ import annotations

import experiments.cpu_devices  # noqa: F401  (must precede jax: one XLA device per core)
import experiments.xla_flags  # noqa: F401

import argparse
import json
import time
from pathlib import Path

import numpy as np

from experiments.common import print_header
from experiments.reproduce import settings as reproduce_settings
from jaxlidar import cli, protocol, statistics
from jaxlidar.io import atomic_write_text
from jaxlidar.validation import check_int


def parse_args(argv=None):
    ap = cli.Parser(prog="experiments.learned_dqn", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="the protocol's tiny budgets, on experiments.learned --quick's maps")
    ap.add_argument("--seeds", type=int, default=1, help="DQN runs per (#obstacles, K) (default 1)")
    ap.add_argument("--out", type=Path, default=None, help="default results/learned (results-quick/learned with --quick)")
    args = ap.parse_args(argv)
    check_int(args.seeds, "--seeds", 1, 16)
    args.out = args.out or Path("results-quick/learned" if args.quick else "results/learned")
    if not (args.out / "records.json").is_file():
        raise ValueError(f"{args.out / 'records.json'} does not exist: run python -m experiments.learned"
                         f"{' --quick' if args.quick else ''} first (it holds the optima)")
    return args


def scores(learned: dict, dqn_records: list[dict]) -> dict:
    """{"(a)": float[seeds x maps, K], "(b)": ...}: DQN's coverage over each (map, K)'s optimum
    (the proven bound where the optimum is not proven), from the gain network's records."""
    ref = {(r["set"], r["map"], r["K"]): (r["optimum"] if r["proven_optimal"] else r["bound"]) / r["n_free"] for r in learned["records"]}
    ks = learned["settings"]["ks"]
    out = {}
    for group in ("(a)", "(b)"):
        cols = []
        for k in ks:
            col = []
            for r in (x for x in dqn_records if x["K"] == k):
                if group == "(a)":
                    col += [c / ref[(f"random-{r['n_obstacles']}", i, k)] for i, c in enumerate(r["test_best_coverage"])]
                elif ("paper", r["n_obstacles"], k) in ref:
                    col.append(r["best_coverage"] / ref[("paper", r["n_obstacles"], k)])
            cols.append(col)
        out[group] = np.array(cols, float).T
    return out


def main(argv=None) -> None:
    args = parse_args(argv)
    print_header("learned placement: the paper's zero-shot DQN on the gain network's test maps")
    learned = json.loads((args.out / "records.json").read_text())
    ks, n_test = learned["settings"]["ks"], learned["settings"]["test_maps"]
    st = reproduce_settings(args.quick)
    t0 = time.perf_counter()
    records = protocol.run_dqn_zero_shot(protocol.paper_tables(), ks=ks, n_seeds=args.seeds, config=st["dqn"], episode_len=st["episode_len"],
                                         n_train_maps=st["n_train_maps"], n_test_maps=n_test)
    seconds = time.perf_counter() - t0
    atomic_write_text(args.out / "records_dqn.json", json.dumps(dict(settings=dict(quick=args.quick, seeds=args.seeds, ks=ks,
                                                                                   test_maps=n_test), records=records)))
    reps = 200 if args.quick else statistics.DEFAULT_REPS
    lines = ["| Test set | Method | Mean % of optimum [95% CI] | IQM % [95% CI] |", "|---|---|---|---|"]
    for group, s in scores(learned, records).items():
        mean = statistics.interval(s, statistics.mean, reps=reps, name=f"dqn/{group}/mean")
        iqm = statistics.interval(s, statistics.iqm, reps=reps, name=f"dqn/{group}/iqm")
        lines.append(f"| {group} | The paper's zero-shot DQN ({args.seeds} seed(s)) | {100 * mean.estimate:.1f} [{100 * mean.low:.1f}, "
                     f"{100 * mean.high:.1f}] | {100 * iqm.estimate:.1f} [{100 * iqm.low:.1f}, {100 * iqm.high:.1f}] |")
    table = "\n".join(lines)
    atomic_write_text(args.out / "learned_dqn.md", f"# The paper's zero-shot DQN on the learned-placement test maps\n\n"
                      f"K in {ks}; trained and evaluated in {seconds:.0f} s (compilation included).\n\n{table}\n")
    print(table)
    print(f"wrote {args.out}/ (learned_dqn.md, records_dqn.json)")


if __name__ == "__main__":
    cli.run(main, "experiments.learned_dqn")
