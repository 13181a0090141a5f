"""Tables from protocol records: our mean +- std next to the paper's, as rows, CSV and Markdown."""

from __future__ import annotations

import csv
import io

import numpy as np

from jaxlidar.paper import reported
from jaxlidar.paper.methods import METHODS

# Columns the "optimum" records add (jaxlidar.optimum.records): field, label.
OPTIMUM_COLUMNS = (
    ("coverage", "Best known"),
    ("upper_bound", "Proven upper bound"),
    ("greedy_swap", "Greedy + 1-swap"),
)


def stats(records, method, field=None, **where):
    """(mean %, std %) of ``field`` (default: the method's headline) over matching records."""
    field = field or METHODS[method].headline
    vals = [100 * r[field] for r in records if r["method"] == method and all(r[k] == v for k, v in where.items())]
    if not vals:
        return None
    return float(np.mean(vals)), float(np.std(vals))


def best_known(records) -> dict:
    """{(n_obstacles, K): best known coverage} from the "optimum" records (empty if none)."""
    return {(r["n_obstacles"], r["K"]): r["coverage"] for r in records if r["method"] == "optimum"}


def fraction_of_best(records, method, best, field=None, **where):
    """(mean %, std %) of the method's coverage as a percentage of the best known on each run's (map, K)."""
    field = field or METHODS[method].headline
    vals = [
        100 * r[field] / best[(r["n_obstacles"], r["K"])]
        for r in records
        if r["method"] == method and all(r[k] == v for k, v in where.items()) and (r["n_obstacles"], r["K"]) in best
    ]
    if not vals:
        return None
    return float(np.mean(vals)), float(np.std(vals))


def fmt(ms) -> str:
    return "—" if ms is None else f"{ms[0]:.1f} ± {ms[1]:.1f}"


def _columns(methods, with_paper=True):
    cols = []
    for m in methods:
        method = METHODS[m]
        cols.append((m, method.headline, f"{method.label} ours"))
        if method.frozen_policy:
            cols.append((m, method.frozen_policy, f"{method.label} ours, greedy policy"))
        if with_paper:
            cols.append((m, None, f"{METHODS[m].label} paper"))
    return cols


def table_by_k(records, methods, paper_table, ks=(1, 2, 3, 4, 5)):
    """Tables II / III beside the paper: rows K and 'Average'; per method our headline, our
    greedy-policy number and the paper's (mean +- std % over seeds); ``paper_table`` None: no
    paper columns (methods beyond the paper)."""
    columns = _columns(methods, with_paper=paper_table is not None)
    header = ["LiDARs"] + [c[2] for c in columns]
    rows = []
    for k in list(ks) + ["Average"]:
        where = {} if k == "Average" else {"K": k}
        row = [str(k)]
        for m, field, _ in columns:
            if field is None:
                row.append(fmt(paper_table.get(m, {}).get(k if k != "Average" else "average")))
            else:
                row.append(fmt(stats(records, m, field, **where)))
        rows.append(row)
    return header, rows


def table_by_k_vs_optimum(records, methods, ks=(1, 2, 3, 4, 5)):
    """Tables II / III against the optimum: rows K and 'Average'; the "optimum" records' columns
    (best known, proven upper bound, greedy + 1-swap), then each method's headline as a
    percentage of the best known on its own (map, K). None without optimum records."""
    best = best_known(records)
    if not best:
        return None
    header = (
        ["LiDARs"] + [label for _, label in OPTIMUM_COLUMNS] + [f"{METHODS[m].label} % of best known" for m in methods]
    )
    rows = []
    for k in list(ks) + ["Average"]:
        where = {} if k == "Average" else {"K": k}
        rows.append(
            [str(k)]
            + [fmt(stats(records, "optimum", field, **where)) for field, _ in OPTIMUM_COLUMNS]
            + [fmt(fraction_of_best(records, m, best, **where)) for m in methods]
        )
    return header, rows


def table_by_obstacles(records, methods, obstacles=(1, 2, 4)):
    """Table I: rows per method (ours, ours greedy policy, paper); columns obstacle counts and overall."""
    header = ["Algorithm"] + [f"{n} obstacle{'s' if n > 1 else ''}" for n in obstacles] + ["Overall"]
    rows = []
    for m in methods:
        method = METHODS[m]
        fields = [(method.headline, f"{method.label} ours")]
        if method.frozen_policy:
            fields.append((method.frozen_policy, f"{method.label} ours, greedy policy"))
        for field, label in fields:
            rows.append(
                [label]
                + [fmt(stats(records, m, field, n_obstacles=n)) for n in obstacles]
                + [fmt(stats(records, m, field))]
            )
        ref = reported.TABLE_I.get(m, {})
        rows.append([f"{METHODS[m].label} paper"] + [fmt(ref.get(n)) for n in obstacles] + [fmt(ref.get("overall"))])
    best = best_known(records)
    if best:
        for field, label in OPTIMUM_COLUMNS:
            rows.append(
                [label]
                + [fmt(stats(records, "optimum", field, n_obstacles=n)) for n in obstacles]
                + [fmt(stats(records, "optimum", field))]
            )
        for m in methods:
            rows.append(
                [f"{METHODS[m].label} ours, % of best known"]
                + [fmt(fraction_of_best(records, m, best, n_obstacles=n)) for n in obstacles]
                + [fmt(fraction_of_best(records, m, best))]
            )
    return header, rows


def to_csv(header, rows) -> str:
    buf = io.StringIO()
    csv.writer(buf).writerows([header] + rows)
    return buf.getvalue()


def to_markdown(header, rows) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(["---"] * len(header)) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines) + "\n"
