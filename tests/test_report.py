"""Report tables on hand-made records: fractions of the best known and the optimum columns."""

import pytest

from jaxlidar import report


def rec(method, n, k, seed, **fields):
    return dict(method=method, n_obstacles=n, K=k, seed=seed, **fields)


RECORDS = [
    rec("iql", 1, 2, 0, train_best_coverage=0.5, final_coverage=0.4),
    rec("iql", 1, 2, 1, train_best_coverage=0.7, final_coverage=0.4),
    rec("optimum", 1, 2, 0, coverage=0.8, upper_bound=0.9, greedy_swap=0.6),
]


def test_fraction_of_best_is_per_run_percent_of_the_best_known():
    mean, std = report.fraction_of_best(RECORDS, "iql", report.best_known(RECORDS))
    assert mean == pytest.approx(100 * (0.5 / 0.8 + 0.7 / 0.8) / 2)  # 75.0
    assert std == pytest.approx(100 * 0.1 / 0.8)  # 12.5
    assert report.fraction_of_best(RECORDS, "iql", {}) is None


def test_tables_gain_optimum_columns_only_when_optimum_records_exist():
    header, rows = report.table_by_k(RECORDS, ["iql"], {}, ks=(2,))
    assert header[-4:] == ["Best known", "Proven upper bound", "Greedy + 1-swap", "IQL % of best known"]
    assert rows[0][-4:] == ["80.0 ± 0.0", "90.0 ± 0.0", "60.0 ± 0.0", "75.0 ± 12.5"]
    header, _ = report.table_by_k(RECORDS[:2], ["iql"], {}, ks=(2,))
    assert "Best known" not in header
    _, rows = report.table_by_obstacles(RECORDS, ["iql"], obstacles=(1,))
    assert ["IQL ours, % of best known", "75.0 ± 12.5", "75.0 ± 12.5"] in rows
