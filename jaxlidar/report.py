"""Tables from protocol records: our mean +- std next to the paper's, as rows, CSV and Markdown."""

from __future__ import annotations

import csv
import io

import numpy as np

from jaxlidar import paper

HEADLINE = {"greedy": "coverage", "iql": "train_best_coverage", "dqn_map": "train_best_coverage", "dqn_zero_shot": "best_coverage"}
GREEDY_POLICY = {"iql": "final_coverage", "dqn_map": "final_coverage"}
LABELS = {"greedy": "Greedy", "iql": "IQL", "dqn_map": "DQN(map-specific)", "dqn_zero_shot": "DQN(zero-shot)"}


def stats(records, method, field=None, **where):
    """(mean %, std %) of ``field`` (default: the method's headline) over matching records."""
    field = field or HEADLINE[method]
    vals = [100 * r[field] for r in records if r["method"] == method and all(r[k] == v for k, v in where.items())]
    if not vals:
        return None
    return float(np.mean(vals)), float(np.std(vals))


def fmt(ms) -> str:
    return "—" if ms is None else f"{ms[0]:.1f} ± {ms[1]:.1f}"


def _columns(methods):
    cols = []
    for m in methods:
        cols.append((m, HEADLINE[m], f"{LABELS[m]} ours"))
        if m in GREEDY_POLICY:
            cols.append((m, GREEDY_POLICY[m], f"{LABELS[m]} ours, greedy policy"))
        cols.append((m, None, f"{LABELS[m]} paper"))
    return cols


def table_by_k(records, methods, paper_table, ks=(1, 2, 3, 4, 5)):
    """Tables II / III: rows K and 'Average'; per method our headline, our greedy-policy number, the paper's."""
    header = ["LiDARs"] + [c[2] for c in _columns(methods)]
    rows = []
    for k in list(ks) + ["Average"]:
        row = [str(k)]
        for m, field, label in _columns(methods):
            if field is None:
                row.append(fmt(paper_table.get(m, {}).get(k if k != "Average" else "average")))
            else:
                row.append(fmt(stats(records, m, field) if k == "Average" else stats(records, m, field, K=k)))
        rows.append(row)
    return header, rows


def table_by_obstacles(records, methods, obstacles=(1, 2, 4)):
    """Table I: rows per method (ours, ours greedy policy, paper); columns obstacle counts and overall."""
    header = ["Algorithm"] + [f"{n} obstacle{'s' if n > 1 else ''}" for n in obstacles] + ["Overall"]
    rows = []
    for m in methods:
        fields = [(HEADLINE[m], f"{LABELS[m]} ours")]
        if m in GREEDY_POLICY:
            fields.append((GREEDY_POLICY[m], f"{LABELS[m]} ours, greedy policy"))
        for field, label in fields:
            rows.append([label] + [fmt(stats(records, m, field, n_obstacles=n)) for n in obstacles] + [fmt(stats(records, m, field))])
        ref = paper.TABLE_I.get(m, {})
        rows.append([f"{LABELS[m]} paper"] + [fmt(ref.get(n)) for n in obstacles] + [fmt(ref.get("overall"))])
    return header, rows


def to_csv(header, rows) -> str:
    buf = io.StringIO()
    csv.writer(buf).writerows([header] + rows)
    return buf.getvalue()


def to_markdown(header, rows) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(["---"] * len(header)) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines) + "\n"
