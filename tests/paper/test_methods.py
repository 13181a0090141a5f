"""The protocol's methods table: the paper's rows, the checks of register, and a toy method added
through it alone reaching the runner, the settings id and the tables."""

import pytest

from experiments import reproduce
from experiments.common import method_settings
from jaxlidar.paper import methods, report
from jaxlidar.paper.methods import METHODS, Method


def test_the_paper_s_methods_are_rows_of_the_table():
    assert methods.learners() == ("greedy", "iql", "dqn_map", "dqn_zero_shot")
    assert methods.learners(in_paper=False) == ("vdn",)
    assert list(METHODS) == ["greedy", "iql", "dqn_map", "dqn_zero_shot", "vdn", "optimum"]
    assert {m.id: m.headline for m in METHODS.values()} == {
        "greedy": "coverage",
        "iql": "train_best_coverage",
        "dqn_map": "train_best_coverage",
        "dqn_zero_shot": "best_coverage",
        "vdn": "train_best_coverage",
        "optimum": "coverage",
    }
    assert len({m.label for m in METHODS.values()}) == len(METHODS)
    assert reproduce.default_methods() == ("greedy", "iql", "dqn_map", "dqn_zero_shot", "optimum")


def test_register_refuses_a_taken_id_and_what_is_not_a_method():
    with pytest.raises(ValueError, match="'iql' is registered already"):
        methods.register(METHODS["iql"])
    with pytest.raises(ValueError, match="must be a Method"):
        methods.register({"id": "toy"})


def toy_run(tables, settings, *, ks, n_seeds, episode_len, on_k=None):
    """A placement method that covers a fixed share of each map: settings["share"]."""
    out = []
    for k in ks:
        out += [
            dict(method="toy", n_obstacles=n, K=k, seed=s, coverage=settings["share"] * k / max(ks))
            for n in sorted(tables)
            for s in range(n_seeds)
        ]
        if on_k:
            on_k(k)
    return out


@pytest.fixture
def toy():
    """The toy method, registered for one test and removed after it."""
    yield methods.register(Method("toy", "Toy", "Toy method", "tab:gray", "coverage", run=toy_run, budget=("share",)))
    METHODS.pop("toy")


def test_a_method_added_by_one_register_call_runs_and_is_tabulated(toy):
    assert methods.learners(in_paper=False) == ("vdn", "toy")
    st = {"ks": (1, 2), "n_seeds": 3, "episode_len": 10, "share": 0.5}
    done = []
    records = reproduce.run_method("toy", {1: None, 4: None}, st, on_k=done.append)
    assert done == [1, 2] and len(records) == 2 * 2 * 3
    assert method_settings("toy", st) == {"share": 0.5, "episode_len": 10, "n_seeds": 3, "ks": (1, 2)}
    header, rows = report.table_by_k(records, ["toy"], None, (1, 2))
    assert rows[0][0] == "1" and "Toy ours" in header
    # K = 1 covers a quarter of each map, K = 2 a half: the table's means are the toy's own numbers
    assert [row[header.index("Toy ours")] for row in rows[:2]] == [report.fmt((25.0, 0.0)), report.fmt((50.0, 0.0))]
    assert toy is METHODS["toy"]
