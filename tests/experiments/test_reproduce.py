"""The reproduction pipeline end to end on tiny budgets, and its resume."""

import json
import shutil

import numpy as np
import pytest

from experiments import reproduce


def test_quick_reproduction_writes_everything_and_resumes(quick_results, capsys):
    out = quick_results
    for name in ("table1_by_obstacles", "table2_by_lidars", "table3_transfer"):
        assert (out / f"{name}.csv").stat().st_size > 0
        md = (out / f"{name}.md").read_text()
        assert "paper" in md and "±" in md
    for fig in (
        "fig1_placement_1obs_1lidar",
        "fig2_placement_4obs_4lidar",
        "fig3_coverage_by_k",
        "learning_curves",
        "aggregate_metrics",
        "performance_profile",
    ):
        assert (out / f"{fig}.png").read_bytes()[:4] == b"\x89PNG"
    readme = (out / "README.md").read_text()
    assert "git revision" in readme and "jax" in readme and "--seeds" not in readme
    assert readme.index("## The paper's claims, checked") < readme.index("## table1_by_obstacles")
    table2 = (out / "table2_by_lidars.md").read_text()
    assert "89.5 ± 11.0" in table2  # the paper's IQL average, beside ours
    assert "Best known" not in table2  # the comparison with the optimum is a table of its own
    vs_optimum = (out / "table2_vs_optimum.md").read_text()
    assert "Best known" in vs_optimum and "IQL % of best known" in vs_optimum and "Greedy + 1-swap" in vs_optimum
    assert "DQN(zero-shot) % of best known" in (out / "table3_vs_optimum.md").read_text()
    assert (
        not (out / "records" / "vdn.json").exists() and not (out / "beyond_the_paper.md").exists()
    )  # only with --beyond
    opt = json.loads((out / "records" / "optimum.json").read_text())["records"]
    assert {(r["n_obstacles"], r["K"]) for r in opt} == {(n, k) for n in (1, 2, 4) for k in (1, 4)}
    assert all(r["greedy"] <= r["greedy_swap"] <= r["coverage"] <= r["upper_bound"] for r in opt)
    saved = json.loads((out / "records" / "iql.json").read_text())
    assert len(saved["records"]) == 3 * 2 * 2  # maps x K x seeds
    for r in json.loads((out / "records" / "dqn_zero_shot.json").read_text())[
        "records"
    ]:  # each test map's, and their mean
        assert len(r["test_best_coverage"]) == 2 and np.mean(r["test_best_coverage"]) == pytest.approx(
            r["test_best_coverage_mean"]
        )
    capsys.readouterr()
    reproduce.main(["--quick", "--out", str(out)])  # a rerun resumes: nothing recomputed
    printed = capsys.readouterr().out
    assert printed.count("done earlier") == 5
    assert (out / "table2_by_lidars.md").read_text() == table2


def test_beyond_adds_vdn_and_its_tables_to_a_finished_folder(quick_results, tmp_path, capsys):
    out = tmp_path / "results"
    shutil.copytree(quick_results, out)  # a finished quick run; the session's folder stays as it is
    table2 = (out / "table2_by_lidars.md").read_text()
    capsys.readouterr()
    reproduce.main(["--quick", "--beyond", "--out", str(out)])
    assert capsys.readouterr().out.count("done earlier") == 5  # only VDN ran
    beyond = (out / "beyond_the_paper.md").read_text()  # VDN beside the DQN whose loop it shares, no paper column
    assert "VDN(map-specific) ours" in beyond and "DQN(map-specific) ours" in beyond and "paper" not in beyond
    assert "VDN(map-specific) % of best known" in (out / "beyond_the_paper_vs_optimum.md").read_text()
    assert (out / "table2_by_lidars.md").read_text() == table2  # the paper's tables stay its own
    assert "VDN" not in (out / "table1_by_obstacles.md").read_text()
    assert len(json.loads((out / "records" / "vdn.json").read_text())["records"]) == 3 * 2 * 2
    assert "VDN map-specific, best visited" in (out / "stats.md").read_text()


def test_summary_line_gives_our_overall_numbers():
    header = ["LiDARs", "IQL ours", "IQL paper", "Greedy ours"]
    rows = [["1", "50.0 ± 1.0", "69.0 ± 6.2", "30.0 ± 2.0"], ["Average", "60.0 ± 3.0", "89.5 ± 11.0", "40.0 ± 4.0"]]
    assert reproduce.summary_line("t2", header, rows) == "t2: IQL 60.0 ± 3.0; Greedy 40.0 ± 4.0"
    rows = [["IQL ours", "1", "2", "88.0 ± 1.0"], ["IQL paper", "1", "2", "89.5 ± 11.0"]]
    assert reproduce.summary_line("t1", ["Algorithm", "a", "b", "Overall"], rows) == "t1: IQL 88.0 ± 1.0"


def test_learning_curves_use_each_method_s_own_budget():
    st = reproduce.settings(quick=True)  # IQL: 4 episodes of 40 steps; DQN: 640 steps in 4 points
    records = [
        dict(method="iql", K=1, train_curve=[0.1] * st["iql"].n_episodes),
        dict(method="dqn_map", K=1, train_curve=[0.2] * st["dqn"].curve_points),
    ]
    series = reproduce.learning_curve_series(records, st)
    assert list(series) == [1]  # a panel per K
    (iql_step, iql), (dqn_step, dqn) = series[1]["IQL"], series[1]["DQN(map-specific)"]
    assert iql_step * iql.shape[1] == 4 * 40 == 160  # the last point at the end of each budget
    assert dqn_step * dqn.shape[1] == 640


def test_more_seeds_change_nothing_else():
    five, fifty = reproduce.settings(quick=False), reproduce.settings(quick=False, n_seeds=50)
    assert fifty.pop("n_seeds") == 50 and five.pop("n_seeds") == 5
    assert reproduce.describe(five) == reproduce.describe(fifty)
    assert reproduce.settings(quick=True, n_seeds=3)["n_seeds"] == 3
