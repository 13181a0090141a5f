"""The paper's learners as the learned-placement baselines on test sets (a) and (b), on the gain
network's test maps and scored against the same optima (``<out>/records.json``, written by
``python -m experiments.learned``, with the same ``--quick``):

* **zero-shot DQN** (``protocol.run_dqn_zero_shot``: the paper's budget and our hyperparameters,
  40,000 env steps on random training maps per (#obstacles, K), then frozen), scored by the best
  state of the frozen networks' greedy rollout on (a) each test map (the protocol's zero-shot test
  map i is the gain network's map i) and (b) each paper map from the seed's start (as Table III
  reads it); records in ``records_dqn.json``;
* **IQL** (``protocol.run_iql_per_map``): tabular, so it cannot carry anything to a new map; it is
  trained on each test map itself with the paper's budget (50 episodes of 800 steps), one compiled
  program per K for every map, and scored twice: its trained greedy policy (the rollout's best
  state, as DQN) and the best placement it visited while training; records in ``records_iql.json``.

Placement time on a new map, compilation excluded: the map's visibility table (both methods' env
reads it; timed here, map by map) plus, for DQN, one frozen rollout of ``episode_len`` steps
(timed apart per K, best of 3: it runs a fixed number of steps whatever the map), for IQL its
training on the map (a chunk's run time shared out over the chunk's maps, trained together).

    python -m experiments.learned_baselines [--quick] [--seeds 1] [--methods dqn_zero_shot iql]
                                            [--out results/learned]

Each method's records are written atomically when it finishes; a rerun with the same settings
reuses them. Writes ``<out>/learned_baselines.md``. ``--quick``: the protocol's tiny budgets on
``experiments.learned --quick``'s maps, K = 1 only. Bad arguments: one line on stderr, exit status 2.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import jax
import numpy as np

import experiments.cpu_devices  # noqa: F401  (must precede jax: one XLA device per core)
import experiments.xla_flags  # noqa: F401
from experiments import learned
from experiments.common import load_records, percent, print_header, score_intervals, timed_table
from experiments.reproduce import settings as reproduce_settings
from jaxlidar import cli
from jaxlidar.io import atomic_write_text
from jaxlidar.learners import dqn
from jaxlidar.paper import protocol, statistics
from jaxlidar.validation import check_int
from jaxlidar.visibility import SensorConfig, visibility_table

METHODS = ("dqn_zero_shot", "iql")
LABELS = {
    "dqn_zero_shot": "The paper's zero-shot DQN (frozen)",
    "iql": "IQL, trained on the test map (its policy)",
    "iql_visited": "IQL, trained on the test map (best placement visited)",
}
FILES = {"dqn_zero_shot": "records_dqn.json", "iql": "records_iql.json"}
GROUPS = tuple(learned.SETS)  # the test sets (a) and (b), as experiments.learned names them
IQL_CHUNK = 8  # maps trained together (each brings its 39 MB table and K x 2 MB Q-tables)


def parse_args(argv=None):
    ap = cli.Parser(
        prog="experiments.learned_baselines", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument(
        "--quick", action="store_true", help="the protocol's tiny budgets, on experiments.learned --quick's maps, K = 1"
    )
    ap.add_argument(
        "--seeds", type=int, default=1, help="runs per (#obstacles, K) for DQN, per (map, K) for IQL (default 1)"
    )
    ap.add_argument("--methods", nargs="+", choices=METHODS, default=list(METHODS), help="default: both")
    ap.add_argument(
        "--out", type=Path, default=None, help="default results/learned (results-quick/learned with --quick)"
    )
    args = ap.parse_args(argv)
    check_int(args.seeds, "--seeds", 1, 16)
    cli.check_unique(args.methods, "--methods")
    args.out = args.out or Path("results-quick/learned" if args.quick else "results/learned")
    args.learned, args.test_maps = finished_learned_records(args.out / "records.json", args.quick)
    return args


def finished_learned_records(path: Path, quick: bool) -> tuple[dict, list]:
    """``experiments.learned``'s records.json, checked before any compute: a finished run (every
    test map of its settings, every K: it is rewritten after each map, so an interrupted run's is
    partial) with the same ``--quick``; and its test maps, (set, map, grid) in its order
    (:func:`experiments.learned.test_maps`). ValueError otherwise."""
    again = f"run python -m experiments.learned{' --quick' if quick else ''}"
    if not path.is_file():
        raise ValueError(f"{path} does not exist: {again} first (it holds the optima)")
    try:
        found = json.loads(path.read_text())
        settings, records = found["settings"], found["records"]
        have = {(r["set"], r["map"], r["K"]) for r in records}
        names = learned.test_maps(argparse.Namespace(test_maps=settings["test_maps"], quick=settings["quick"]))
        want = {(s, m, k) for s, m, _ in names for k in settings["ks"]}
    except (ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"{path} is not experiments.learned's records file ({exc!r})") from None
    if settings["quick"] != quick:
        raise ValueError(f"{path} holds a {'--quick' if settings['quick'] else 'full'} run; give the same --quick here")
    if not want <= have:
        raise ValueError(f"{path} holds {len(have & want)} of its {len(want)} (map, K) cells: {again} to the end first")
    return found, names


def references(found: dict) -> dict:
    """{(set, map, K): the optimum's coverage (the proven bound's where it is not proven)}, a fraction."""
    return {
        (r["set"], r["map"], r["K"]): (r["optimum"] if r["proven_optimal"] else r["bound"]) / r["n_free"]
        for r in found["records"]
    }


def relative(found: dict, rows, ks) -> dict:
    """{test set: float[runs, K]}: each row's coverage ``value`` (a fraction) over the optimum of
    its (set, map, K) (the proven bound where the optimum is not proven), a column a K, in the
    rows' order."""
    ref = references(found)
    return {
        group: np.array(
            [[r["value"] / ref[(r["set"], r["map"], k)] for r in rows if r["K"] == k and member(r["set"])] for k in ks],
            float,
        ).T
        for group, member in learned.SETS.items()
    }


def scores(found: dict, dqn_records: list[dict], ks) -> dict:
    """:func:`relative` of zero-shot DQN's records: test map i's best coverage is (random-n, i)'s,
    the fixed map's is (paper, n)'s where ``found`` has that paper map."""
    ref = references(found)
    rows = []
    for r in dqn_records:
        n, k = r["n_obstacles"], r["K"]
        rows += [dict(set=f"random-{n}", map=i, K=k, value=c) for i, c in enumerate(r["test_best_coverage"])]
        if ("paper", n, k) in ref:
            rows.append(dict(set="paper", map=n, K=k, value=r["best_coverage"]))
    return relative(found, rows, ks)


def iql_scores(found: dict, iql_records: list[dict], ks, field: str) -> dict:
    """:func:`relative` of IQL's records (one per test map, K and seed) by ``field``
    (``best_coverage``: the policy's; ``train_best_coverage``: the best visited)."""
    return relative(found, [dict(r, value=r[field]) for r in iql_records], ks)


def table_seconds(grids) -> list[float]:
    """The seconds each grid's visibility table takes to build (the builder compiled first; each
    table dropped once timed, so memory holds one)."""
    timed_table(grids[0], SensorConfig())
    return [timed_table(g, SensorConfig())[1] for g in grids]


def rollout_seconds(st: dict, ks, grid, table) -> dict:
    """{K: seconds of one frozen DQN rollout of episode_len steps}, compiled apart, best of 3
    (untrained networks: the rollout runs the same steps whatever the weights)."""
    out = {}
    config = dataclasses.replace(st["dqn"], train_start="random")
    for k in ks:
        env = protocol.dqn_env(k, st["episode_len"])
        params = env.make_params(grid, table=table)
        net_params = dqn.init_net_params(env, config, jax.random.key(0))

        @jax.jit
        def rollout(key, net_params=net_params, params=params, env=env):
            k1, k2 = jax.random.split(key)
            return dqn.evaluate(env, config, net_params, params, env.sample_start(k1, params), k2).best_coverage

        jax.block_until_ready(rollout(jax.random.key(1)))
        times = []
        for i in range(3):
            t0 = time.perf_counter()
            jax.block_until_ready(rollout(jax.random.key(2 + i)))
            times.append(time.perf_counter() - t0)
        out[str(k)] = min(times)
    return out


def run_dqn(args, st, ks, n_test) -> dict:
    return dict(
        records=protocol.run_dqn_zero_shot(
            protocol.paper_tables(),
            ks=ks,
            n_seeds=args.seeds,
            config=st["dqn"],
            episode_len=st["episode_len"],
            n_train_maps=st["n_train_maps"],
            n_test_maps=n_test,
        )
    )


def run_iql(args, st, ks, names) -> dict:
    records = protocol.run_iql_per_map(
        [g for _, _, g in names],
        ks=ks,
        n_seeds=args.seeds,
        config=st["iql"],
        episode_len=st["episode_len"],
        chunk=IQL_CHUNK,
    )
    for r in records:
        s, m, _ = names[r["map"]]
        r.update(set=s, map=m)
    return dict(records=records)


def method_scores(found, results, ks) -> list[tuple[str, dict, float]]:
    """(method, {test set: scores} (see :func:`scores`), median placement time in ms) of each baseline in
    ``results`` (IQL twice: its policy, the best placement it visited)."""
    rows = []
    if "dqn_zero_shot" in results:
        res = results["dqn_zero_shot"]
        ms = 1000 * (float(np.median(res["table_s"])) + float(np.median([res["rollout_s"][str(k)] for k in ks])))
        rows += [("dqn_zero_shot", scores(found, res["records"], ks), ms)]
    if "iql" in results:
        recs = results["iql"]["records"]
        ms = 1000 * float(np.median([r["table_s"] + r["run_s"] for r in recs]))
        rows += [
            ("iql", iql_scores(found, recs, ks, "best_coverage"), ms),
            ("iql_visited", iql_scores(found, recs, ks, "train_best_coverage"), ms),
        ]
    return rows


def report(args, found, results, ks) -> str:
    reps = 200 if args.quick else statistics.DEFAULT_REPS
    rows = method_scores(found, results, ks)
    lines = [
        "| Test set | Method | Mean % of optimum [95% CI] | IQM % [95% CI] | Median placement time (ms) |",
        "|---|---|---|---|---|",
    ]
    for group in GROUPS:
        for name, s, ms in rows:
            mean, iqm = score_intervals(s[group], reps, f"{group}/{name}")
            lines.append(
                f"| {group} | {LABELS[name]} ({args.seeds} seed(s)) | {percent(mean)} | {percent(iqm)} | {ms:.0f} |"
            )
    return "\n".join(lines)


def main(argv=None) -> None:
    args = parse_args(argv)
    print_header("learned placement: the paper's zero-shot DQN and IQL on the gain network's test maps")
    found = args.learned
    ks = found["settings"]["ks"][:1] if args.quick else found["settings"]["ks"]
    n_test = found["settings"]["test_maps"]
    settings = dict(quick=args.quick, seeds=args.seeds, ks=ks, test_maps=n_test)
    saved = {m: load_records(args.out / FILES[m], settings) for m in args.methods}  # before any compute
    st = reproduce_settings(args.quick)
    names = args.test_maps
    results = {}
    for m in args.methods:
        path = args.out / FILES[m]
        if saved[m]:
            results[m] = json.loads(path.read_text())
            print(f"{m}: done earlier ({path})")
        else:
            t0 = time.perf_counter()
            results[m] = run_dqn(args, st, ks, n_test) if m == "dqn_zero_shot" else run_iql(args, st, ks, names)
            results[m].update(settings=settings, seconds=time.perf_counter() - t0)
            print(f"{m}: trained and evaluated in {results[m]['seconds']:.0f} s (compilation included)")
        timed = m != "dqn_zero_shot" or "rollout_s" in results[m]
        if not timed:  # its placement time: the map's table, then one frozen rollout
            grid = names[0][2]
            results[m].update(
                rollout_s=rollout_seconds(st, ks, grid, visibility_table(grid, SensorConfig())),
                table_s=table_seconds([g for _, _, g in names]),
            )
        if not saved[m] or not timed:
            atomic_write_text(path, json.dumps(results[m]))
    table = report(args, found, results, ks)
    atomic_write_text(
        args.out / "learned_baselines.md",
        f"# The paper's learners on the learned-placement test maps\n\nK in {ks}; {len(names)} test maps.\n\n{table}\n",
    )
    print(table)
    print(f"wrote {args.out}/ (learned_baselines.md, " + ", ".join(FILES[m] for m in args.methods) + ")")


if __name__ == "__main__":
    cli.run(main, "experiments.learned_baselines")
