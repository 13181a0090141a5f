"""experiments.learned end to end on tiny budgets: records, report, resume, bad arguments."""

import json

import numpy as np
import pytest

from experiments import learned
from jaxlidar import gain


def test_the_one_command_writes_every_step_and_the_table_and_resumes(tmp_path, capsys, monkeypatch):
    """experiments.learned_all --quick: the gain network's (a)-(b) records, the baselines', the
    (c)-(d) records of the same network, the combined table and figure; then a rerun resumes
    every step (nothing trained or evaluated again)."""
    from experiments import learned_all, learned_baselines, learned_large

    out = tmp_path / "learned"
    learned_all.main(["--quick", "--out", str(out)])
    for name in (
        "learned_placement.md",
        "learned_placement.csv",
        "learned_placement.png",
        "records.json",
        "gain_net.npz",
        "network.npz",
        "records_dqn.json",
        "records_iql.json",
        "learned_baselines.md",
        "records_large.json",
        "learned_large.md",
        "learned_large.csv",
        "learned_all.md",
        "learned_all.csv",
        "learned_all.png",
        "timings.json",
    ):
        assert (out / name).is_file(), name
    records = json.loads((out / "records.json").read_text())["records"]
    assert {(r["set"], r["K"]) for r in records} == {
        (s, k) for s in ("random-1", "random-2", "random-4", "paper") for k in (1, 2)
    }
    for r in records:
        assert r["optimum"] <= r["bound"] <= r["n_free"]
        for m in learned.METHODS:
            assert all(0 < c <= r["optimum"] for c in r[m]), (m, r)
        for poses in r["net_poses"] + r["net_verified_poses"]:
            assert len(poses) == r["K"]
    md = (out / "learned_placement.md").read_text()
    assert all(label in md for label in learned.LABELS.values())
    assert len((out / "learned_placement.csv").read_text().splitlines()) == 1 + 2 * len(learned.METHODS)

    # the baselines: IQL trained on each of the 4 test maps, K = 1; zero-shot DQN on the same maps
    optimum = {(r["set"], r["map"], r["K"]): r["optimum"] / r["n_free"] for r in records}
    iql = json.loads((out / "records_iql.json").read_text())["records"]
    assert sorted((r["set"], r["map"]) for r in iql) == sorted({(r["set"], r["map"]) for r in records}) and {
        r["K"] for r in iql
    } == {1}
    for r in iql:
        assert 0 < r["best_coverage"] <= optimum[(r["set"], r["map"], 1)] + 1e-6
        assert 0 < r["train_best_coverage"] <= optimum[(r["set"], r["map"], 1)] + 1e-6
        assert r["table_s"] > 0 and r["run_s"] > 0
    dqn = json.loads((out / "records_dqn.json").read_text())
    assert {r["n_obstacles"] for r in dqn["records"]} == {1, 2, 4} and all(
        len(r["test_best_coverage"]) == 1 for r in dqn["records"]
    )
    assert set(dqn["rollout_s"]) == {"1"} and len(dqn["table_s"]) == 4

    large = json.loads((out / "records_large.json").read_text())
    assert {(r["set"], r["map"], r["K"]) for r in large["records"]} == {
        ("(c) random rooms", "rooms-0", 2),
        ("(d) example sites", "office", 2),
    }
    assert large["settings"]["network"] == gain.digest(gain.load_network(out / "network.npz"))  # (a)-(b)'s network
    for r in large["records"]:
        assert 0 < r["greedy"] <= r["bound"] <= r["n_target"] and r["optimum"] <= r["bound"]
        assert r["optimum"] >= r["greedy"]  # the solver starts from greedy and only improves
        assert all(0 < r[m] <= r["bound"] for m in ("net", "net_verified")), r
        assert r["proven_optimal"] == (r["optimum"] == r["bound"])
    md = (out / "learned_large.md").read_text()
    assert all(label in md for label in learned_large.LABELS.values())

    # the combined table: every test set x method
    combined = (out / "learned_all.md").read_text()
    labels = (
        list(learned.LABELS.values()) + list(learned_baselines.LABELS.values()) + list(learned_large.LABELS.values())
    )
    assert all(label in combined for label in labels)
    csv = (out / "learned_all.csv").read_text().splitlines()
    assert len(csv) == 1 + 2 * (len(learned.METHODS) + len(learned_baselines.LABELS)) + 2 * len(learned_large.METHODS)
    assert [line.split(",")[0] for line in csv[1:]] == sorted(
        [line.split(",")[0] for line in csv[1:]]
    )  # grouped by test set
    timed = json.loads((out / "timings.json").read_text())
    assert timed["ks"] == [1, 2] and all(len(v) == 2 and min(v) > 0 for v in timed["median_ms"].values())
    swap_rows = [line.split(",") for line in csv[1:] if line.split(",")[1] == "greedy_swap"]
    assert len(swap_rows) == 2 and all(
        abs(float(r[-1]) - np.median(timed["median_ms"]["greedy_swap"])) <= 0.005 for r in swap_rows
    )
    assert all(line.split(",")[-1] for line in csv[1:])  # every method's time, measured

    capsys.readouterr()
    for module, name in [
        (learned, "evaluate_map"),
        (gain, "training_maps"),
        (learned_large, "evaluate"),
        (learned_baselines.protocol, "run_iql_per_map"),
        (learned_baselines.protocol, "run_dqn_zero_shot"),
    ]:
        monkeypatch.setattr(module, name, lambda *a, name=name, **k: pytest.fail(f"{name} ran again"))
    learned_all.main(["--quick", "--out", str(out)])  # everything done: loads the networks and every record
    assert "trained earlier" in capsys.readouterr().out
    assert json.loads((out / "records.json").read_text())["records"] == records
    assert json.loads((out / "records_large.json").read_text())["records"] == large["records"]
    with pytest.raises(ValueError, match="other settings"):
        learned_large.main(["--quick", "--ks", "3", "--out", str(out)])
    for argv, name in [(["--ks", "0"], "--ks"), (["--maps", "-1"], "--maps"), (["--time-limit", "0"], "--time-limit")]:
        with pytest.raises(ValueError, match=name):
            learned_large.parse_args(argv + ["--out", str(tmp_path)])


def test_scores_use_the_bound_where_the_optimum_is_not_proven():
    recs = [
        dict(K=1, optimum=80, bound=100, proven_optimal=False, net=[50]),
        dict(K=1, optimum=80, bound=80, proven_optimal=True, net=[40]),
    ]
    np.testing.assert_allclose(learned.scores_of(recs, "net", [1]), [[0.5], [0.5]])


@pytest.mark.parametrize(
    "argv, name",
    [
        (["--ks", "0"], "--ks"),
        (["--ks", "9"], "--ks"),
        (["--seeds", "0"], "--seeds"),
        (["--test-maps", "0"], "--test-maps"),
        (["--time-limit", "0"], "--time-limit"),
        (["--ks", "2", "2"], "--ks"),
        (["--seeds", "17"], "--seeds"),
        (["--quick", "--steps", "0"], "--steps"),
    ],
)
def test_bad_arguments_are_refused_before_any_compute(tmp_path, argv, name):
    with pytest.raises(ValueError, match=name):
        learned.parse_args(argv + ["--out", str(tmp_path)])


def test_quick_keeps_the_flags_given_and_other_records_are_refused_before_training(tmp_path, monkeypatch):
    args = learned.parse_args(["--quick", "--ks", "3", "--out", str(tmp_path)])
    assert args.ks == [3] and args.train_maps == 4
    (tmp_path / "records.json").write_text(json.dumps(dict(settings={"other": 1}, records=[])))

    def no_training(*a, **k):
        raise AssertionError("training started")

    monkeypatch.setattr(gain, "training_maps", no_training)
    with pytest.raises(ValueError, match="other settings"):
        learned.main(["--quick", "--out", str(tmp_path)])


def test_package_must_be_a_new_npz_file(tmp_path):
    for target, message in [
        (tmp_path / "net.txt", "must name a .npz file"),
        (tmp_path / "gain_net.npz", "the training's own checkpoint"),
    ]:
        with pytest.raises(ValueError, match=message):
            learned.parse_args(["--package", str(target), "--out", str(tmp_path)])
    (tmp_path / "dir.npz").mkdir()
    with pytest.raises(ValueError, match="must name a .npz file"):
        learned.parse_args(["--package", str(tmp_path / "dir.npz"), "--out", str(tmp_path)])


def test_the_baselines_are_scored_against_the_gain_network_s_optima(tmp_path):
    """experiments.learned_baselines: DQN's test map i's coverage over the optimum of (random-n, i, K)
    (the bound where not proven), the paper maps over theirs; IQL's records by their own (set,
    map); hand-worked records."""
    from experiments import learned_baselines

    learned_records = dict(
        settings=dict(ks=[1]),
        records=[
            dict(set="random-1", map=0, K=1, n_free=100, optimum=80, bound=80, proven_optimal=True),
            dict(set="random-1", map=1, K=1, n_free=200, optimum=100, bound=125, proven_optimal=False),
            dict(set="paper", map=1, K=1, n_free=50, optimum=40, bound=40, proven_optimal=True),
        ],
    )
    a, b = learned_baselines.GROUPS
    dqn_records = [dict(K=1, n_obstacles=1, test_best_coverage=[0.4, 0.5], best_coverage=0.6)]
    s = learned_baselines.scores(learned_records, dqn_records, [1])
    np.testing.assert_allclose(s[a], [[0.5], [0.8]])  # 0.4 / 0.8, 0.5 / (125 / 200)
    np.testing.assert_allclose(s[b], [[0.75]])  # 0.6 / (40 / 50)
    iql_records = [
        dict(set="random-1", map=1, K=1, best_coverage=0.25, train_best_coverage=0.5),
        dict(set="paper", map=1, K=1, best_coverage=0.4, train_best_coverage=0.7),
        dict(set="random-1", map=0, K=1, best_coverage=0.6, train_best_coverage=0.7),
    ]
    policy = learned_baselines.iql_scores(learned_records, iql_records, [1], "best_coverage")
    np.testing.assert_allclose(policy[a], [[0.4], [0.75]])  # 0.25 / 0.625, 0.6 / 0.8
    np.testing.assert_allclose(policy[b], [[0.5]])
    visited = learned_baselines.iql_scores(learned_records, iql_records, [1], "train_best_coverage")
    np.testing.assert_allclose(visited[b], [[0.875]])  # 0.7 / 0.8
    with pytest.raises(ValueError, match="run python -m experiments.learned first"):
        learned_baselines.parse_args(["--out", str(tmp_path)])
    # records.json must be experiments.learned's, finished (every test map and K), of the same --quick
    (tmp_path / "records.json").write_text("{}")
    with pytest.raises(ValueError, match="is not experiments.learned's records file"):
        learned_baselines.parse_args(["--quick", "--out", str(tmp_path)])
    cells = [dict(set=s, map=m, K=1) for s, m in [("random-1", 0), ("random-2", 0), ("random-4", 0), ("paper", 1)]]
    (tmp_path / "records.json").write_text(
        json.dumps(dict(settings=dict(ks=[1], test_maps=1, quick=True), records=cells[:3]))
    )
    with pytest.raises(ValueError, match="holds 3 of its 4 .map, K. cells"):
        learned_baselines.parse_args(["--quick", "--out", str(tmp_path)])
    (tmp_path / "records.json").write_text(
        json.dumps(dict(settings=dict(ks=[1], test_maps=1, quick=True), records=cells))
    )
    assert learned_baselines.parse_args(["--quick", "--out", str(tmp_path)]).learned["records"] == cells
    with pytest.raises(ValueError, match="holds a --quick run"):
        learned_baselines.parse_args(["--out", str(tmp_path)])
    for argv, name in [
        (["--seeds", "0"], "--seeds"),
        (["--seeds", "17"], "--seeds"),
        (["--methods", "iql", "iql"], "--methods"),
    ]:
        with pytest.raises(ValueError, match=name):
            learned_baselines.parse_args(argv + ["--out", str(tmp_path)])


def test_the_one_command_refuses_an_output_that_is_a_file(tmp_path):
    from experiments import learned_all

    (tmp_path / "file").write_text("")
    with pytest.raises(ValueError, match="--out"):
        learned_all.parse_args(["--out", str(tmp_path / "file")])
