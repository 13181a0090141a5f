"""Statistics over protocol and sweep records: optimum-normalised scores with intervals, the paper's
claims checked, an aggregate-metrics plot and performance profiles.

    python -m experiments.stats results-seeds50 results-seeds20 --out stats-big
    python -m experiments.stats sweeps/*.jsonl --out stats-sweeps

Inputs: a results folder of ``experiments.reproduce`` (its ``records/*.json``), one such records
file, or a JSONL file of ``experiments.sweep``. Each method's records must come with one set of
settings (two sweeps of IQL with different ``--episodes`` are refused, not pooled), and a
(map, K, seed) at most once. Scores are each run's coverage over the best known coverage of its
(map, K), from the "optimum" records among the inputs (``make reproduce`` writes them); tasks
without one are certified here (:func:`jaxlidar.optimum.records.run_optimum`, at most
``--optimum-time-limit`` s each) and saved to ``<out>/optimum.json``, an input for the next call.
Writes ``<out>/stats.md`` (also printed), ``stats.json``, ``aggregate_metrics.png`` and
``performance_profile.png``. Bad arguments: one line on stderr, exit status 2.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import time
from pathlib import Path

from experiments.common import method_settings
from jaxlidar import cli
from jaxlidar.io import atomic_write_text
from jaxlidar.paper import claims as paper_claims
from jaxlidar.paper import figures, scores, statistics
from jaxlidar.paper.report import to_markdown
from jaxlidar.validation import check_int, check_real

MAX_TIME_LIMIT = 3600.0


# ---------------------------------------------------------------- reading records


def _settings_key(method: str, settings) -> str:
    return json.dumps({"method": method, "settings": settings}, sort_keys=True)


def read_inputs(paths) -> tuple[list, dict]:
    """(records, {method: {"settings", "files", "wall_s"}}) of every input; ValueError naming the
    file on anything unreadable, and on a method whose records disagree on their settings."""
    files = []
    for p in map(Path, paths):
        if p.is_dir():
            found = sorted((p / "records").glob("*.json")) if (p / "records").is_dir() else sorted(p.glob("*.json"))
            if not found:
                raise ValueError(f"{p}: no records/*.json or *.json in this folder")
            files += found
        elif p.is_file():
            files.append(p)
        else:
            raise ValueError(f"{p}: no such file or folder")
    records, sources = [], {}
    for f in files:
        for method, recs, settings, wall in _read_file(f):
            src = sources.setdefault(method, {"settings": _settings_key(method, settings), "files": [], "wall_s": 0.0})
            # optimum records are facts about a (map, K), whatever solved them: any source may add some
            if method != "optimum" and src["settings"] != _settings_key(method, settings):
                raise ValueError(
                    f"{method} records in {f} have other settings than those in {src['files'][0]}; "
                    f"give one set of settings per method"
                )
            if str(f) not in src["files"]:
                src["files"].append(str(f))
            src["wall_s"] += wall
            records += recs
    if not any(r["method"] != "optimum" for r in records):
        raise ValueError("the inputs hold no method's runs, only optimum records")
    known = {m.method for m in scores.MEASURES} | {"optimum"}
    if not any(r["method"] in known - {"optimum"} for r in records):
        raise ValueError(
            f"the inputs hold no runs of a method this report knows ({', '.join(sorted(known - {'optimum'}))})"
        )
    _check_runs(records)
    return records, sources


def _check_runs(records) -> None:
    """Before any compute: every measure's field present and finite, seeds integers, no
    (method, map, K, seed) twice, and an optimum record's map the map its runs were made on."""
    for r in records:
        if (
            isinstance(r["seed"], bool)
            or not isinstance(r["seed"], int)
            or isinstance(r["K"], bool)
            or not isinstance(r["K"], int)
        ):
            raise ValueError(
                f"a {r['method']} record has a seed or K that is not an integer: seed {r['seed']!r}, K {r['K']!r}"
            )
    for measure in scores.MEASURES:
        for r in records:
            if r["method"] != measure.method:
                continue
            _check_number(r, measure.field)
        scores.runs_by_task(records, measure)  # a repeated (map, K, seed) is refused here
    for r in records:
        if r["method"] == "optimum":
            for field in ("coverage", "upper_bound"):
                _check_number(r, field)
    recorded = {}
    for r in records:
        if r["method"] != "optimum" and "map_digest" in r.get("settings", {}):
            recorded.setdefault(scores.map_name(r), set()).add(r["settings"]["map_digest"])
    for name, digests in recorded.items():
        if len(digests) > 1:
            raise ValueError(f"runs on map {name} were made on {len(digests)} different versions of it")
    for r in records:
        if (
            r["method"] == "optimum"
            and "map_digest" in r
            and recorded.get(scores.map_name(r), {r["map_digest"]}) != {r["map_digest"]}
        ):
            raise ValueError(
                f"the optimum record of map {scores.map_name(r)} K={r['K']} is for another version of that map "
                f"than its runs (it changed since): certify it again (leave its optimum file out)"
            )


def _check_number(r, field) -> None:
    value = r.get(field)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(
            f"a {r['method']} record (map {scores.map_name(r)}, K {r['K']}, seed {r['seed']}) has no finite "
            f"number in {field!r}: {value!r}"
        )


def _read_file(path: Path):
    """[(method, records, settings, wall_s)] of one reproduce JSON or sweep JSONL file."""
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: cannot read ({exc})") from None
    try:
        if path.suffix == ".jsonl":
            groups = {}
            for number, line in enumerate(text.splitlines(), 1):
                if not line.strip():
                    continue
                try:
                    r = json.loads(line)
                except ValueError:
                    raise ValueError(
                        f"line {number} is not JSON (a torn last line: rerun the sweep, which drops it)"
                    ) from None
                _check_record(r, path)
                settings = {k: v for k, v in r["settings"].items() if k not in ("map_shape", "map_digest")}
                g = groups.setdefault(
                    (r["method"], json.dumps(settings, sort_keys=True)),
                    dict(method=r["method"], records=[], settings=settings, wall_s=0.0),
                )
                g["records"].append(r)
                g["wall_s"] += float(r.get("wall_s", 0.0))
            if not groups:
                raise ValueError("no records")
            return [(g["method"], g["records"], g["settings"], g["wall_s"]) for g in groups.values()]
        saved = json.loads(text)
        recs = saved["records"]
        if not isinstance(recs, list) or not recs:
            raise TypeError("records must be a non-empty list")
        for r in recs:
            _check_record(r, path)
        methods = {r["method"] for r in recs}
        if len(methods) != 1:
            raise TypeError(f"one method per records file, got {sorted(methods)}")
        method = methods.pop()
        return [
            (
                method,
                recs,
                method_settings(method, saved.get("settings", {}), runs=False),
                float(saved.get("wall_s", 0.0)),
            )
        ]
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise ValueError(
            f"{path} is not a records file of experiments.reproduce or experiments.sweep ({type(exc).__name__}: {exc})"
        ) from None


def _check_record(r, path):
    if not isinstance(r, dict) or not {"method", "K", "seed"} <= set(r) or not ({"map", "n_obstacles"} & set(r)):
        raise TypeError(f"every record needs method, K, seed and map or n_obstacles; got {str(r)[:80]}")


# ---------------------------------------------------------------- optima


def certify_missing(records, best, time_limit: float, sources) -> list:
    """Optimum records (with ``map``) for every task in ``records`` that ``best`` lacks."""
    from experiments.sweep import recorded_sensor, resolve_map
    from jaxlidar.optimum.records import run_optimum
    from jaxlidar.optimum.table import digest
    from jaxlidar.visibility import SensorConfig, visibility_table

    tasks = sorted({scores.task_of(r) for r in records if r["method"] != "optimum"} - set(best))
    if not tasks:
        return []
    for method, src in sources.items():
        sensor = json.loads(src["settings"])["settings"].get("env", {}).get("sensor")
        if sensor is not None and sensor != json.loads(json.dumps(recorded_sensor(dataclasses.asdict(SensorConfig())))):
            raise ValueError(
                f"{method}: certifying optima for a non-default sensor is not supported; give its optimum records"
            )
    maps = sorted({m for m, _ in tasks})
    print(
        f"certifying {len(tasks)} (map, K) task(s) without optimum records, at most {time_limit:g} s each: "
        + ", ".join(maps)
    )
    out = []
    for i, name in enumerate(maps):
        grid = resolve_map(name)
        recorded = {
            r["settings"]["map_digest"]
            for r in records
            if r.get("map") == name and "map_digest" in r.get("settings", {})
        }
        if recorded and recorded != {digest(grid)}:
            raise ValueError(f"map {name} is not the map its runs were recorded on (its content changed since)")
        ks = sorted(k for m, k in tasks if m == name)
        for rec in run_optimum({i: (grid, visibility_table(grid, SensorConfig()))}, ks=ks, time_limit=time_limit):
            rec.pop("n_obstacles")
            out.append(dict(rec, map=name, map_digest=digest(grid)))
    return out


# ---------------------------------------------------------------- the report


def score_matrices(records, best) -> dict[str, scores.ScoreMatrix]:
    """{measure label: ScoreMatrix} of every measure present, all over the tasks they share."""
    tasks = scores.common_tasks(records, scores.MEASURES, best)
    mats = {m.label: scores.score_matrix(records, m, best, tasks=tasks) for m in scores.MEASURES}
    return {k: v for k, v in mats.items() if v is not None}


@dataclasses.dataclass(frozen=True)
class StatsReport:
    summary: dict  # plain values: stats.json
    intervals: dict  # {measure label: {aggregate: Interval}}
    profiles: dict  # {measure label: (profile, low, high)} over statistics.PROFILE_TAUS
    aggregate_table: tuple  # (header, rows)
    improvement_table: tuple  # (header, rows)
    claims: list  # [claims.Claim]

    def markdown(self) -> str:
        tasks, unproven = self.summary["tasks"], self.summary["unproven_tasks"]
        normaliser = "all certified optimal" if not unproven else f"not proven optimal on {scores.task_names(unproven)}"
        lines = [
            "## The paper's claims, checked",
            "",
            paper_claims.to_markdown(self.claims),
            "## Every method, normalised by the optimum",
            "",
            f"Score = a run's coverage / the best known coverage of its (map, K) ({normaliser}); "
            f"{len(tasks)} tasks: {scores.task_names(tasks)}. IQM: interquartile mean over runs x tasks; "
            f"intervals: 95% stratified bootstrap over seeds within tasks, {self.summary['reps']} resamples, "
            f"seed {self.summary['seed']}.",
            "",
            to_markdown(*self.aggregate_table),
            "## Probability of improvement",
            "",
            "P(a run of the row method scores above a run of the column method on the same task), averaged over "
            "tasks, with its 95% interval.",
            "",
            to_markdown(*self.improvement_table),
        ]
        return "\n".join(lines)


def build(records, best, sources, reps: int = statistics.DEFAULT_REPS, seed: int = 0) -> StatsReport:
    """Every statistic of the report: ``best`` {task: Optimum}; ``sources`` {method: {"wall_s"}}."""
    mats = score_matrices(records, best)
    tasks = next(iter(mats.values())).tasks
    agg = statistics.aggregate_intervals({k: m.scores for k, m in mats.items()}, reps, seed)
    profiles = statistics.performance_profiles({k: m.scores for k, m in mats.items()}, reps=reps, seed=seed)
    method_of = {m.label: m.method for m in scores.MEASURES}
    header = (
        ["Method, measure", "Seeds", "Tasks"]
        + [f"{a} [95% CI]" for a in statistics.AGGREGATES]
        + ["Wall time (method)"]
    )
    rows = [
        [label, str(len(m.seeds)), str(len(tasks))]
        + [str(agg[label][a]) for a in statistics.AGGREGATES]
        + [f"{sources[method_of[label]]['wall_s']:.0f} s"]
        for label, m in mats.items()
    ]
    labels = list(mats)
    poi_rows = [
        [a]
        + [
            "—"
            if a == b
            else str(statistics.improvement_interval(mats[a].scores, mats[b].scores, reps, seed, f"{a}>{b}"))
            for b in labels
        ]
        for a in labels
    ]
    claims = paper_claims.check(records, best, reps, seed, tasks=tasks)
    summary = dict(
        tasks=[list(t) for t in tasks],
        measures=labels,
        reps=reps,
        seed=seed,
        aggregates={k: {a: vars(iv) for a, iv in v.items()} for k, v in agg.items()},
        seeds={k: list(m.seeds) for k, m in mats.items()},
        dropped_runs={k: m.dropped for k, m in mats.items()},
        profiles={
            k: dict(taus=statistics.PROFILE_TAUS.tolist(), profile=p.tolist(), low=lo.tolist(), high=hi.tolist())
            for k, (p, lo, hi) in profiles.items()
        },
        claims=[vars(c) for c in claims],
        unproven_tasks=[list(t) for t in tasks if not best[t].proven],
    )
    return StatsReport(summary, agg, profiles, (header, rows), (["P(row > column)"] + labels, poi_rows), claims)


def write(out: Path, report: StatsReport) -> list[str]:
    """stats.md, stats.json and the two figures into ``out``; the figure names."""
    import matplotlib.pyplot as plt

    atomic_write_text(out / "stats.md", "# Statistics\n\n" + report.markdown())
    atomic_write_text(out / "stats.json", json.dumps(report.summary, indent=1))
    figs = {
        "aggregate_metrics": figures.aggregate_metrics(report.intervals),
        "performance_profile": figures.performance_profiles(statistics.PROFILE_TAUS, report.profiles),
    }
    for name, fig in figs.items():
        fig.savefig(out / f"{name}.png", dpi=110)
        plt.close(fig)
    return list(figs)


def main(argv=None) -> None:
    ap = cli.Parser(prog="experiments.stats", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("inputs", nargs="+", help="results folders, records .json files, sweep .jsonl files")
    ap.add_argument("--out", default="stats", help="output folder (default: stats)")
    ap.add_argument(
        "--reps", type=int, default=statistics.DEFAULT_REPS, help="bootstrap resamples per interval (100..1000000)"
    )
    ap.add_argument("--seed", type=int, default=0, help="seed of the bootstrap resampling")
    ap.add_argument(
        "--optimum-time-limit",
        type=cli.finite_float,
        default=300.0,
        help="seconds per (map, K) to certify tasks that have no optimum records",
    )
    args = ap.parse_args(argv)
    check_int(args.reps, "--reps", 100, 1_000_000)
    check_int(args.seed, "--seed", 0, 2**32 - 1)
    check_real(args.optimum_time_limit, "--optimum-time-limit", 0.0, MAX_TIME_LIMIT, low_open=True)
    out = Path(args.out)
    cli.check_output_dir(out)
    records, sources = read_inputs(args.inputs)
    best = scores.optima(records)
    t0 = time.perf_counter()
    new = certify_missing(records, best, args.optimum_time_limit, sources)
    if new:
        atomic_write_text(out / "optimum.json", json.dumps(dict(wall_s=time.perf_counter() - t0, records=new)))
        print(f"wrote {out / 'optimum.json'} (pass it as an input next time)")
        records += new
        best = scores.optima(records)
    report = build(records, best, sources, args.reps, args.seed)
    dropped = {k: n for k, n in report.summary["dropped_runs"].items() if n}
    if dropped:
        print(
            "left out (their seed is missing on some other task): "
            + ", ".join(f"{k}: {n} run(s)" for k, n in dropped.items())
        )
    write(out, report)
    print(report.markdown())
    print(f"wrote {out}/ (stats.md, stats.json, aggregate_metrics.png, performance_profile.png)")


if __name__ == "__main__":
    cli.run(main, "experiments.stats")
