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
