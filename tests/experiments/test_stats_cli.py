"""experiments.stats: the statistics report from reproduce records and sweep JSONL files."""

import json

import numpy as np
import pytest

from experiments import stats
from jaxlidar.maps import save_map
from jaxlidar.optimum.table import digest
from jaxlidar.reference import visibility as ref_vis


def test_report_of_the_quick_reproduction(quick_results, tmp_path, capsys):
    out = tmp_path / "stats"
    stats.main([str(quick_results), "--out", str(out), "--reps", "200"])
    md = (out / "stats.md").read_text()
    assert "## The paper's claims, checked" in md and "IQL achieves the highest average coverage" in md
    assert "| DQN zero-shot, frozen policy | 2 | 6 |" in md  # 2 seeds, 3 maps x K in (1, 4)
    saved = json.loads((out / "stats.json").read_text())
    assert saved["tasks"][0] == ["paper:1", 1] and len(saved["tasks"]) == 6
    iqm = saved["aggregates"]["Greedy"]["IQM"]
    assert 0 < iqm["low"] <= iqm["estimate"] <= iqm["high"] <= 1
    for fig in ("aggregate_metrics", "performance_profile"):
        assert (out / f"{fig}.png").read_bytes()[:4] == b"\x89PNG"
    assert "wrote" in capsys.readouterr().out
    assert not (out / "optimum.json").exists()  # every task had its optimum in the records


def sweep_lines(map_spec, grid, values, method="greedy", **settings):
    base = dict(
        method=method,
        base_seed=0,
        learner={"max_sweeps": 800},
        env={"episode_len": 800},
        map_shape=list(grid.shape),
        map_digest=digest(grid),
    )
    base.update(settings)
    return [
        json.dumps(dict(method=method, map=map_spec, K=k, seed=s, wall_s=0.5, settings=base, coverage=v))
        for (k, s), v in values.items()
    ]


def test_a_sweep_on_a_map_file_is_certified_here_once(tmp_path, capsys):
    grid = np.zeros((8, 8), bool)
    grid[3:5, 3:5] = True
    save_map(tmp_path / "room.txt", grid)
    spec = f"file:{tmp_path / 'room.txt'}"
    values = {(k, s): 0.2 + 0.05 * s for k in (1, 2) for s in range(6)}
    (tmp_path / "g.jsonl").write_text("\n".join(sweep_lines(spec, grid, values)) + "\n")
    out = tmp_path / "stats"
    stats.main([str(tmp_path / "g.jsonl"), "--out", str(out), "--reps", "200"])
    assert "certifying 2 (map, K) task(s)" in capsys.readouterr().out
    opt = json.loads((out / "optimum.json").read_text())["records"]
    assert {(r["map"], r["K"]) for r in opt} == {(spec, 1), (spec, 2)} and all(r["proven_optimal"] for r in opt)
    # the optima by brute force over the plain-Python reference's visible sets
    table = ref_vis.visibility_table(grid).astype(np.int64)[np.repeat(~grid.reshape(-1), 24)]
    sizes = table.sum(1)
    best = {1: sizes.max(), 2: (sizes[:, None] + sizes[None, :] - table @ table.T).max()}
    n_free = int((~grid).sum())
    for r in opt:
        assert r["coverage"] == pytest.approx(best[r["K"]] / n_free)
    first = json.loads((out / "stats.json").read_text())
    scores = np.array([[values[(k, s)] * n_free / best[k] for k in (1, 2)] for s in range(6)])
    assert first["aggregates"]["Greedy"]["Mean"]["estimate"] == pytest.approx(scores.mean())
    stats.main([str(tmp_path / "g.jsonl"), str(out / "optimum.json"), "--out", str(out), "--reps", "200"])
    assert "certifying" not in capsys.readouterr().out
    assert json.loads((out / "stats.json").read_text()) == first
    save_map(tmp_path / "room.txt", ~grid)  # the file changed since the runs
    with pytest.raises(ValueError, match="not the map its runs were recorded on"):
        stats.main([str(tmp_path / "g.jsonl"), "--out", str(tmp_path / "other"), "--reps", "200"])


def test_bad_inputs_are_refused_before_any_compute(tmp_path):
    grid = np.zeros((8, 8), bool)
    good = sweep_lines("paper:1", grid, {(1, 0): 0.5})
    (tmp_path / "a.jsonl").write_text("\n".join(good) + "\n")
    (tmp_path / "b.jsonl").write_text("\n".join(sweep_lines("paper:2", grid, {(1, 0): 0.5}, base_seed=7)) + "\n")
    (tmp_path / "torn.jsonl").write_text(good[0] + "\n" + good[0][:20])
    (tmp_path / "junk.json").write_text("[1, 2]")
    (tmp_path / "opt.json").write_text(
        json.dumps(
            dict(
                records=[
                    dict(
                        method="optimum", n_obstacles=1, K=1, seed=0, coverage=0.9, upper_bound=0.9, proven_optimal=True
                    )
                ]
            )
        )
    )
    out = str(tmp_path / "o")
    cases = [
        ([str(tmp_path / "nope.jsonl")], "no such file or folder"),
        ([str(tmp_path / "a.jsonl"), str(tmp_path / "b.jsonl")], "other settings than those in"),
        ([str(tmp_path / "torn.jsonl")], "line 2 is not JSON"),
        ([str(tmp_path / "junk.json")], "is not a records file"),
        ([str(tmp_path / "opt.json")], "only optimum records"),
        ([str(tmp_path / "a.jsonl"), "--reps", "5"], r"--reps must be in \[100, 1000000\]"),
        ([str(tmp_path / "a.jsonl"), "--optimum-time-limit", "0"], "--optimum-time-limit must be in"),
        ([str(tmp_path / "empty")], "no records/"),
        ([str(tmp_path / "twice.jsonl")], "two records for map paper:1, K = 1, seed 0"),
        ([str(tmp_path / "nofield.jsonl")], "has no finite number in 'coverage'"),
        ([str(tmp_path / "unknown.jsonl")], "no runs of a method this report knows"),
        ([str(tmp_path / "a.jsonl"), str(tmp_path / "oldopt.json")], "another version of that map"),
    ]
    (tmp_path / "twice.jsonl").write_text("\n".join(good + good) + "\n")
    (tmp_path / "nofield.jsonl").write_text(good[0].replace('"coverage": 0.5', '"coverage": null') + "\n")
    (tmp_path / "unknown.jsonl").write_text(good[0].replace('"method": "greedy"', '"method": "qmix"') + "\n")
    (tmp_path / "oldopt.json").write_text(
        json.dumps(
            dict(
                records=[
                    dict(
                        method="optimum",
                        map="paper:1",
                        K=1,
                        seed=0,
                        coverage=0.9,
                        upper_bound=0.9,
                        proven_optimal=True,
                        map_digest="0" * 16,
                    )
                ]
            )
        )
    )
    (tmp_path / "empty").mkdir()
    for argv, match in cases:
        with pytest.raises(ValueError, match=match):
            stats.main(argv + ["--out", out])
