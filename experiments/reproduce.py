"""Reproduce Tables I-III and Figures 1-3 of the paper into ``results/``.

    python -m experiments.reproduce            # the paper's protocol: 5 seeds, 40,000 steps per run
    python -m experiments.reproduce --quick    # the same pipeline on tiny budgets (smoke test)
    python -m experiments.reproduce --seeds 50 --out results-seeds50   # the protocol with more seeds
    python -m experiments.reproduce --beyond   # also VDN, beyond the paper (results/beyond_the_paper*.md)

Each method's records are written atomically to ``<out>/records/<method>.json`` when it finishes;
a rerun with the same settings skips methods already done, so an interrupted run resumes. A rerun
with other settings into the same folder (``--quick`` into a full run's ``results/``) refuses
rather than overwrite finished work. Bad arguments: one line on stderr, exit status 2.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import subprocess
import sys
import time
from pathlib import Path

import jax
import numpy as np
from tqdm import tqdm

import experiments.cpu_devices  # noqa: F401  (must precede jax: one XLA device per core)
from experiments import stats
from experiments.common import cpu_name, method_settings
from jaxlidar import cli
from jaxlidar.cli import compile_cache
from jaxlidar.env.render import draw_placement
from jaxlidar.io import atomic_write_text
from jaxlidar.learners import dqn, greedy, iql
from jaxlidar.paper import figures, methods, protocol, report, reported, scores, statistics
from jaxlidar.validation import check_int
from jaxlidar.visibility import pose_masks

# Every seed of a method runs in one vmapped batch (memory grows with the seeds: IQL's Q-tables are
# 19 MB per run at K = 5, so 200 seeds x 3 maps take 11 GB); more seeds: experiments.sweep, which chunks.
MAX_SEEDS = 200
QUICK_STATS_REPS = 200  # bootstrap resamples with --quick (not a setting of the records: a rerun resumes)


def default_methods() -> tuple[str, ...]:
    """What a plain run computes: the paper's methods and the optimum, within the paper protocol's
    time budget. ``--beyond`` adds the learners beyond the paper (VDN takes about as long as
    map-specific DQN); into a finished results/ folder only the added methods run (the others
    resume as done)."""
    return methods.learners() + ("optimum",)


def settings(quick: bool, n_seeds: int | None = None) -> dict:
    """The protocol's budgets (the paper's, or tiny ones with ``quick``); ``n_seeds`` replaces the
    default seed count (5; 2 when quick)."""
    st = _settings(quick)
    if n_seeds is not None:
        st["n_seeds"] = check_int(n_seeds, "--seeds", 1, MAX_SEEDS)
    return st


def _settings(quick: bool) -> dict:
    if quick:
        return dict(
            n_seeds=2,
            ks=(1, 4),
            episode_len=40,
            iql=iql.IQLConfig(n_episodes=4),
            dqn=dqn.DQNConfig(total_steps=640, n_envs=4, learning_starts=80, buffer_size=640, curve_points=4),
            greedy=greedy.LocalSearchConfig(max_sweeps=40),
            n_train_maps=2,
            n_test_maps=2,
            optimum=dict(extend_top=0, time_limit=60.0, radius=1),
        )
    return dict(
        n_seeds=5,
        ks=protocol.PAPER_KS,
        episode_len=800,
        iql=iql.IQLConfig(),
        dqn=dqn.DQNConfig(),
        greedy=greedy.LocalSearchConfig(),
        n_train_maps=5,
        n_test_maps=5,
        optimum=dict(extend_top=32, time_limit=300.0, radius=4),
    )


def run_method(method, tables, st, on_k=None):
    """The records of ``method`` (a row of :data:`jaxlidar.paper.methods.METHODS`) under settings ``st``."""
    common = dict(ks=st["ks"], n_seeds=st["n_seeds"], episode_len=st["episode_len"], on_k=on_k)
    return methods.METHODS[method].run(tables, st, **common)


def summary_line(name, header, rows) -> str:
    """One line per table: our overall numbers (the Average row, or each method's Overall column)."""
    if rows and rows[-1][0] == "Average":
        cells = [f"{h.replace(' ours', '')} {v}" for h, v in zip(header[1:], rows[-1][1:]) if h.endswith(" ours")]
    else:
        cells = [f"{r[0].replace(' ours', '')} {r[-1]}" for r in rows if r[0].endswith(" ours")]
    return f"{name}: " + "; ".join(cells)


def describe(st) -> dict:
    return {k: (dataclasses.asdict(v) if dataclasses.is_dataclass(v) else v) for k, v in st.items()}


def learning_curve_series(records, st) -> dict:
    """{K: {label: (env steps per point, float[runs, points])}} of the IQL, map-specific DQN and
    VDN training curves, each on its own method's budget (IQL: one point per episode; DQN and
    VDN: ``curve_points`` points over ``total_steps``)."""
    curves = {}
    for k in st["ks"]:
        for m in methods.METHODS.values():
            c = [r["train_curve"] for r in records if m.curve_steps and r["method"] == m.id and r["K"] == k]
            if c:
                curves.setdefault(k, {})[m.label] = (m.curve_steps(st), np.array(c))
    return curves


def write_figures(out: Path, records, tables, st):
    import matplotlib.pyplot as plt

    figs = {}
    for name, n_obs, k in (("fig1_placement_1obs_1lidar", 1, 1), ("fig2_placement_4obs_4lidar", 4, 4)):
        rows = [r for r in records if r["method"] == "iql" and r["n_obstacles"] == n_obs and r["K"] == k]
        if not rows:
            continue
        best = max(rows, key=lambda r: r["train_best_coverage"])
        grid, table = tables[n_obs]
        poses = np.array(best["train_best_pose"])
        masks = pose_masks(table, poses, grid.shape)
        fig, ax = plt.subplots(figsize=(5, 5))
        draw_placement(
            grid,
            poses,
            masks,
            title=f"IQL, {n_obs} obstacle(s), {k} LiDAR(s): coverage {100 * best['train_best_coverage']:.2f}%",
            ax=ax,
        )
        figs[name] = fig
    summary = {}
    for m in methods.learners():
        for n in (1, 2, 4):
            by_k = {k: report.stats(records, m, K=k, n_obstacles=n) for k in st["ks"]}
            if all(v is not None for v in by_k.values()):
                summary[(m, n)] = by_k
    optimum = {key: 100 * v for key, v in report.best_known(records).items()}
    figs["fig3_coverage_by_k"] = figures.coverage_by_k(summary, optimum)
    curves = learning_curve_series(records, st)
    if curves:
        figs["learning_curves"] = figures.learning_curves(curves)
    for name, fig in figs.items():
        fig.tight_layout()
        fig.savefig(out / f"{name}.png", dpi=110)
        plt.close(fig)
    return sorted(figs)


def saved_records(path: Path, desc: dict):
    """A method's saved records if ``path`` holds them for these settings; None if there is no
    file; ValueError if it is unreadable or was computed with other settings (never overwritten)."""
    if not path.exists():
        return None
    try:
        saved = json.loads(path.read_text())
        stored = saved["settings"]
        recs = saved["records"]
        if not isinstance(recs, list) or not recs or not isinstance(saved["wall_s"], (int, float)):
            raise TypeError("records must be a non-empty list and wall_s a number")
        if not all(
            isinstance(r, dict) and r.get("method") == path.stem and {"n_obstacles", "K", "seed"} <= set(r)
            for r in recs
        ):
            raise TypeError(f"every record must be a {path.stem} record with n_obstacles, K and seed")
    except (ValueError, KeyError, TypeError) as exc:
        raise ValueError(
            f"{path} is not a records file of this script ({type(exc).__name__}: {exc}); move it aside"
        ) from None
    method = path.stem  # settings of other methods (or methods added since) do not matter here
    if method_settings(method, stored) != method_settings(method, json.loads(json.dumps(desc))):
        raise ValueError(
            f"{path} holds records computed with other settings (another --quick or --seeds?); "
            f"use another --out, or move it aside to recompute"
        )
    return saved


def main(argv=None) -> None:
    ap = cli.Parser(
        prog="experiments.reproduce", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--quick", action="store_true", help="tiny budgets: the whole pipeline in about a minute")
    ap.add_argument(
        "--seeds",
        type=int,
        default=None,
        help=f"seeds per (map, K), 1..{MAX_SEEDS} (default: the paper's 5; 2 with --quick)",
    )
    ap.add_argument("--out", default="results", help="output folder (default: results)")
    ap.add_argument(
        "--methods",
        nargs="+",
        default=None,
        choices=list(methods.METHODS),
        help="default: " + " ".join(default_methods()) + " (the paper's methods and the optimum)",
    )
    ap.add_argument(
        "--beyond",
        action="store_true",
        help="also the methods beyond the paper (" + ", ".join(methods.learners(in_paper=False)) + "): "
        "results/beyond_the_paper*.md",
    )
    args = ap.parse_args(argv)
    if args.methods is None:
        args.methods = list(default_methods())
    cli.check_unique(args.methods, "--methods")
    if args.beyond:
        beyond = methods.learners(in_paper=False)
        args.methods = [m for m in methods.METHODS if m in args.methods or m in beyond]
    out = Path(args.out)
    cli.check_output_dir(out)
    st = settings(args.quick, args.seeds)
    desc = describe(st)
    saved = {m: saved_records(out / "records" / f"{m}.json", desc) for m in args.methods}
    (out / "records").mkdir(parents=True, exist_ok=True)
    t_start, compiled_before = time.perf_counter(), compile_cache.compile_seconds()
    tables = protocol.paper_tables()
    records, walls = [], {}
    for method in args.methods:
        path = out / "records" / f"{method}.json"
        if saved[method] is not None:
            print(f"{method}: done earlier, {len(saved[method]['records'])} runs (delete {path} to redo)")
            records += saved[method]["records"]
            walls[method] = saved[method]["wall_s"]
            continue
        t0 = time.perf_counter()
        with tqdm(total=len(st["ks"]), desc=method, unit="K", leave=False) as bar:
            recs = run_method(method, tables, st, on_k=lambda k: bar.update(1))
        walls[method] = time.perf_counter() - t0
        atomic_write_text(path, json.dumps(dict(settings=desc, wall_s=walls[method], records=recs)))
        records += recs
        print(
            f"{method}: {len(recs)} runs in {walls[method]:.1f} s; average {report.fmt(report.stats(recs, method))} %"
        )

    learners = [m for m in ("greedy", "iql", "dqn_map") if m in args.methods]
    transfer = [m for m in ("iql", "dqn_map", "dqn_zero_shot") if m in args.methods]
    outputs = {
        "table1_by_obstacles": report.table_by_obstacles(records, [m for m in methods.learners() if m in args.methods]),
        "table2_by_lidars": report.table_by_k(records, learners, reported.TABLE_II, st["ks"]),
        "table2_vs_optimum": report.table_by_k_vs_optimum(records, learners, st["ks"]),
        "table3_transfer": report.table_by_k(records, transfer, reported.TABLE_III, st["ks"]),
        "table3_vs_optimum": report.table_by_k_vs_optimum(records, transfer, st["ks"]),
    }
    beyond = [m for m in methods.learners(in_paper=False) if m in args.methods]
    if beyond:  # beside the paper's DQN, whose loop it shares (same budget, networks and seeds)
        compared = [m for m in ("iql", "dqn_map") if m in args.methods] + beyond
        outputs["beyond_the_paper"] = report.table_by_k(records, compared, None, st["ks"])
        outputs["beyond_the_paper_vs_optimum"] = report.table_by_k_vs_optimum(records, compared, st["ks"])
    outputs = {name: t for name, t in outputs.items() if t is not None}
    for name, (header, rows) in outputs.items():
        atomic_write_text(out / f"{name}.csv", report.to_csv(header, rows))
        atomic_write_text(out / f"{name}.md", report.to_markdown(header, rows))
        if not name.endswith("_vs_optimum"):
            print(summary_line(name, header, rows))
    statistics_md, stat_figs = "", []
    if "optimum" in args.methods and any(m in args.methods for m in methods.learners()):
        sources = {m: dict(wall_s=walls[m]) for m in args.methods}
        stat_report = stats.build(
            records, scores.optima(records), sources, reps=QUICK_STATS_REPS if args.quick else statistics.DEFAULT_REPS
        )
        stat_figs = stats.write(out, stat_report)
        statistics_md = stat_report.markdown()
    fig_names = write_figures(out, records, tables, st) + stat_figs
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True).stdout.strip()
        dirty = bool(subprocess.run(["git", "status", "--porcelain"], capture_output=True, text=True).stdout.strip())
    except (OSError, subprocess.CalledProcessError):
        rev, dirty = "unknown", False
    wall = time.perf_counter() - t_start
    compiling = compile_cache.compile_seconds() - compiled_before
    cache = jax.config.jax_compilation_cache_dir
    compile_line = (
        f"- compiling (tracing, lowering, XLA or the persistent cache): {compiling:.1f} s of this invocation's "
        f"{wall:.1f} s; persistent compilation cache: {cache or 'off'}"
    )
    lines = [
        "# Reproduction results",
        "",
        f"- command: `{' '.join(['python -m experiments.reproduce', *(sys.argv[1:] if argv is None else argv)])}`",
        f"- git revision: {rev}{' (with uncommitted changes)' if dirty else ''}",
        f"- jax {jax.__version__}, cpu: {cpu_name()}, devices: {jax.devices()}",
        f"- seeds: {st['n_seeds']} per (map, K); K: {list(st['ks'])}; episode length {st['episode_len']}",
        f"- wall time this invocation: {wall:.1f} s; per method (recorded when it was computed): "
        + ", ".join(f"{m} {w:.1f} s" for m, w in walls.items())
        + f"; methods together: {sum(walls.values()):.1f} s",
        compile_line,
        "",
        "Which coverage each column reports: see the project README, 'Which coverage is reported'.",
        "",
    ]
    lines += [statistics_md] if statistics_md else []
    for name, (header, rows) in outputs.items():
        lines += [f"## {name}", "", report.to_markdown(header, rows)]
    lines += ["## Figures", ""] + [f"![{n}]({n}.png)" for n in fig_names]
    atomic_write_text(out / "README.md", "\n".join(lines) + "\n")
    print(
        f"wrote {out}/ (tables, figures, README.md) in {wall:.1f} s, {compiling:.1f} s of it compiling "
        f"(persistent compilation cache: {cache or 'off'})"
    )


if __name__ == "__main__":
    cli.run(main, "experiments.reproduce")
