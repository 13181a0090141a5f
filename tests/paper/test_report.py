"""Report tables on hand-made records: fractions of the best known and the optimum columns."""

import pytest

from jaxlidar.paper import report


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


def test_the_optimum_table_exists_only_when_optimum_records_do():
    header, rows = report.table_by_k_vs_optimum(RECORDS, ["iql"], ks=(2,))
    assert header == ["LiDARs", "Best known", "Proven upper bound", "Greedy + 1-swap", "IQL % of best known"]
    assert rows == [
        ["2", "80.0 ± 0.0", "90.0 ± 0.0", "60.0 ± 0.0", "75.0 ± 12.5"],
        ["Average", "80.0 ± 0.0", "90.0 ± 0.0", "60.0 ± 0.0", "75.0 ± 12.5"],
    ]
    assert report.table_by_k_vs_optimum(RECORDS[:2], ["iql"], ks=(2,)) is None
    header, rows = report.table_by_k(RECORDS, ["iql"], {"iql": {2: (69.0, 6.2)}}, ks=(2,))  # beside the paper only
    assert header == ["LiDARs", "IQL ours", "IQL ours, greedy policy", "IQL paper"]
    assert rows[0] == ["2", "60.0 ± 10.0", "40.0 ± 0.0", "69.0 ± 6.2"]
    _, rows = report.table_by_obstacles(RECORDS, ["iql"], obstacles=(1,))
    assert ["IQL ours, % of best known", "75.0 ± 12.5", "75.0 ± 12.5"] in rows
