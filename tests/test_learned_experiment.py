"""experiments.learned end to end on tiny budgets: records, report, resume, bad arguments."""

import json

import numpy as np
import pytest

from experiments import learned


def test_quick_run_writes_the_report_and_resumes(tmp_path, capsys):
    out = tmp_path / "learned"
    learned.main(["--quick", "--out", str(out)])
    for name in ("learned_placement.md", "learned_placement.csv", "learned_placement.png", "records.json", "gain_net.npz"):
        assert (out / name).is_file(), name
    records = json.loads((out / "records.json").read_text())["records"]
    assert {(r["set"], r["K"]) for r in records} == {(s, k) for s in ("random-1", "random-2", "random-4", "paper") for k in (1, 2)}
    for r in records:
        assert r["optimum"] <= r["bound"] <= r["n_free"]
        for m in learned.METHODS:
            assert all(0 < c <= r["optimum"] for c in r[m]), (m, r)
        for poses in r["net_poses"] + r["net_verified_poses"]:
            assert len(poses) == r["K"]
    md = (out / "learned_placement.md").read_text()
    assert all(label in md for label in learned.LABELS.values())
    csv = (out / "learned_placement.csv").read_text().splitlines()
    assert len(csv) == 1 + 2 * len(learned.METHODS)
    capsys.readouterr()
    learned.main(["--quick", "--out", str(out)])  # everything done: loads the networks and records
    printed = capsys.readouterr().out
    assert "trained earlier" in printed and " map " not in printed
    assert json.loads((out / "records.json").read_text())["records"] == records


def test_scores_use_the_bound_where_the_optimum_is_not_proven():
    recs = [dict(K=1, optimum=80, bound=100, proven_optimal=False, net=[50]),
            dict(K=1, optimum=80, bound=80, proven_optimal=True, net=[40])]
    np.testing.assert_allclose(learned.scores_of(recs, "net", [1]), [[0.5], [0.5]])


@pytest.mark.parametrize("argv, name", [(["--ks", "0"], "--ks"), (["--ks", "9"], "--ks"), (["--seeds", "0"], "--seeds"),
                                        (["--test-maps", "0"], "--test-maps"), (["--time-limit", "0"], "--time-limit"),
                                        (["--ks", "2", "2"], "--ks"), (["--seeds", "17"], "--seeds"),
                                        (["--quick", "--steps", "0"], "--steps")])
def test_bad_arguments_are_refused_before_any_compute(tmp_path, argv, name):
    with pytest.raises(ValueError, match=name):
        learned.parse_args(argv + ["--out", str(tmp_path)])


def test_quick_keeps_the_flags_given_and_other_records_are_refused_before_training(tmp_path, monkeypatch):
    args = learned.parse_args(["--quick", "--ks", "3", "--out", str(tmp_path)])
    assert args.ks == [3] and args.train_maps == 4
    (tmp_path / "records.json").write_text(json.dumps(dict(settings={"other": 1}, records=[])))

    def no_training(*a, **k):
        raise AssertionError("training started")

    monkeypatch.setattr(learned.gain_data, "training_maps", no_training)
    with pytest.raises(ValueError, match="other settings"):
        learned.main(["--quick", "--out", str(tmp_path)])


def test_larger_maps_and_sites_quick_run_scores_against_the_bound_and_resumes(tmp_path, capsys, monkeypatch):
    """experiments.learned_large --quick: one random floor plan and the office, K = 2, the
    packaged network; every method's coverage under the least proven bound, the report, resume."""
    from experiments import learned_large

    out = tmp_path / "large"
    learned_large.main(["--quick", "--out", str(out)])
    records = json.loads((out / "records_large.json").read_text())["records"]
    assert {(r["set"], r["map"], r["K"]) for r in records} == {("(c) random rooms", "rooms-0", 2), ("(d) example sites", "office", 2)}
    for r in records:
        assert 0 < r["greedy"] <= r["bound"] <= r["n_target"] and r["optimum"] <= r["bound"]
        assert r["optimum"] >= r["greedy"]  # the solver starts from greedy and only improves
        assert all(0 < r[m] <= r["bound"] for m in ("net", "net_verified")), r
        assert r["proven_optimal"] == (r["optimum"] == r["bound"])
    md = (out / "learned_large.md").read_text()
    assert all(label in md for label in learned_large.LABELS.values())
    assert len((out / "learned_large.csv").read_text().splitlines()) == 1 + 2 * len(learned_large.METHODS)
    monkeypatch.setattr(learned_large, "evaluate", lambda *a: pytest.fail("a finished map was evaluated again"))
    learned_large.main(["--quick", "--out", str(out)])
    assert json.loads((out / "records_large.json").read_text())["records"] == records
    with pytest.raises(ValueError, match="other settings"):
        learned_large.main(["--quick", "--ks", "3", "--out", str(out)])
    for argv, name in [(["--ks", "0"], "--ks"), (["--maps", "-1"], "--maps"), (["--time-limit", "0"], "--time-limit")]:
        with pytest.raises(ValueError, match=name):
            learned_large.parse_args(argv + ["--out", str(tmp_path)])


def test_package_must_be_a_new_npz_file(tmp_path):
    for target, message in [(tmp_path / "net.txt", "must name a .npz file"), (tmp_path / "gain_net.npz", "the training's own checkpoint")]:
        with pytest.raises(ValueError, match=message):
            learned.parse_args(["--package", str(target), "--out", str(tmp_path)])
    (tmp_path / "dir.npz").mkdir()
    with pytest.raises(ValueError, match="must name a .npz file"):
        learned.parse_args(["--package", str(tmp_path / "dir.npz"), "--out", str(tmp_path)])


def test_the_zero_shot_dqn_baseline_is_scored_against_the_gain_network_s_optima(tmp_path):
    """experiments.learned_dqn: test map i's coverage over the optimum of (random-n, i, K) (the
    bound where not proven), the paper maps over theirs; hand-worked records."""
    from experiments import learned_dqn

    learned_records = dict(settings=dict(ks=[1]), records=[
        dict(set="random-1", map=0, K=1, n_free=100, optimum=80, bound=80, proven_optimal=True),
        dict(set="random-1", map=1, K=1, n_free=200, optimum=100, bound=125, proven_optimal=False),
        dict(set="paper", map=1, K=1, n_free=50, optimum=40, bound=40, proven_optimal=True)])
    dqn_records = [dict(K=1, n_obstacles=1, test_best_coverage=[0.4, 0.5], best_coverage=0.6)]
    s = learned_dqn.scores(learned_records, dqn_records)
    np.testing.assert_allclose(s["(a)"], [[0.5], [0.8]])  # 0.4 / 0.8, 0.5 / (125 / 200)
    np.testing.assert_allclose(s["(b)"], [[0.75]])  # 0.6 / (40 / 50)
    with pytest.raises(ValueError, match="run python -m experiments.learned first"):
        learned_dqn.parse_args(["--out", str(tmp_path)])
