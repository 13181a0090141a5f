"""jaxlidar.paper.scores (records as normalised score matrices) and jaxlidar.paper.claims (the paper's claims
checked), on synthetic records whose answers are known."""

import numpy as np
import pytest

from jaxlidar.paper import claims, scores

MAPS = (1, 2, 4)
KS = (1, 2, 3)


def optimum_records(best=lambda n, k: 0.5 + 0.1 * k):
    return [
        dict(
            method="optimum",
            n_obstacles=n,
            K=k,
            seed=0,
            coverage=best(n, k),
            upper_bound=best(n, k),
            proven_optimal=True,
        )
        for n in MAPS
        for k in KS
    ]


def method_records(method, fields, n_seeds, value, rng):
    """value(n, k, seed, rng) -> the fraction of the optimum each field of a run reaches."""
    out = []
    for n in MAPS:
        for k in KS:
            for s in range(n_seeds):
                v = value(n, k, s, rng)
                out.append(dict(method=method, n_obstacles=n, K=k, seed=s, **{f: v * (0.5 + 0.1 * k) for f in fields}))
    return out


LEARNED = ("train_best_coverage", "final_coverage", "best_coverage")


def test_score_matrix_normalises_by_the_task_optimum():
    recs = optimum_records() + method_records("iql", LEARNED, 3, lambda n, k, s, r: 0.9, None)
    best = scores.optima(recs)
    m = scores.score_matrix(recs, scores.MEASURES[1], best)
    assert m.scores.shape == (3, 9) and m.seeds == (0, 1, 2) and m.dropped == 0
    np.testing.assert_allclose(m.scores, 0.9)
    assert m.tasks[0] == ("paper:1", 1)
    raw = scores.score_matrix(recs, scores.MEASURES[1], best, normalise=False)
    np.testing.assert_allclose(raw.column(("paper:4", 3)), 0.9 * 0.8)


def test_score_matrix_keeps_the_seeds_every_task_has():
    recs = optimum_records() + method_records("greedy", ("coverage",), 4, lambda *a: 0.5, None)
    recs = [
        r for r in recs if not (r["method"] == "greedy" and r["n_obstacles"] == 2 and r["K"] == 3 and r["seed"] == 1)
    ]
    m = scores.score_matrix(recs, scores.MEASURES[0], scores.optima(recs))
    assert m.seeds == (0, 2, 3) and m.dropped == 8  # seed 1 of the 8 other tasks


def test_score_matrix_refuses_what_it_cannot_normalise_or_count_twice():
    recs = method_records("greedy", ("coverage",), 2, lambda *a: 0.5, None)
    with pytest.raises(ValueError, match="no best known coverage for paper:1 K=1"):
        scores.score_matrix(recs, scores.MEASURES[0], {})
    with pytest.raises(ValueError, match="two records for map paper:1, K = 1, seed 0"):
        scores.score_matrix(recs + recs[:1], scores.MEASURES[0], scores.optima(optimum_records()))
    with pytest.raises(ValueError, match="two optimum records"):
        scores.optima(optimum_records() * 2)
    assert scores.score_matrix(recs, scores.MEASURES[1], {}) is None  # no IQL records
    assert scores.map_name(dict(map="file:a.txt", n_obstacles=1)) == "file:a.txt"


def by_verdict(result):
    return {c.claim: c.verdict for c in result}


def test_claims_hold_where_the_records_say_so():
    rng = np.random.default_rng(0)
    recs = (
        optimum_records()
        + method_records("iql", LEARNED, 12, lambda n, k, s, r: 0.95 + 0.005 * r.standard_normal(), rng)
        + method_records("greedy", ("coverage",), 12, lambda n, k, s, r: 0.6 + 0.1 * r.standard_normal(), rng)
        # DQN: coverage falls from K = 2 to K = 3 (irregular scaling)
        + method_records(
            "dqn_map", LEARNED, 12, lambda n, k, s, r: (0.8 if k < 3 else 0.5) + 0.05 * r.standard_normal(), rng
        )
        + method_records(
            "dqn_zero_shot", ("best_coverage",), 12, lambda n, k, s, r: 0.3 + 0.05 * r.standard_normal(), rng
        )
    )
    verdicts = by_verdict(claims.check(recs, scores.optima(recs), reps=300))
    assert set(verdicts.values()) == {claims.HOLDS}, verdicts
    assert len(verdicts) == 6
    md = claims.to_markdown(claims.check(recs, scores.optima(recs), reps=300))
    assert md.count("**holds**") == 6


def test_claims_fail_where_the_records_contradict_them():
    rng = np.random.default_rng(1)
    recs = (
        optimum_records()
        + method_records("iql", LEARNED, 12, lambda n, k, s, r: 0.6 + 0.1 * r.standard_normal(), rng)
        + method_records("greedy", ("coverage",), 12, lambda n, k, s, r: 0.95 + 0.005 * r.standard_normal(), rng)
        + method_records("dqn_map", LEARNED, 12, lambda n, k, s, r: 0.97 + 0.005 * r.standard_normal(), rng)
    )
    # zero-shot exactly as good as map-specific (the same numbers): P(improvement) = 0.5
    recs += [dict(r, method="dqn_zero_shot") for r in recs if r["method"] == "dqn_map"]
    verdicts = by_verdict(claims.check(recs, scores.optima(recs), reps=300))
    assert verdicts["IQL achieves the highest average coverage (best placement visited)"] == claims.FAILS
    assert verdicts["IQL has low variance across seeds (lower than Greedy and DQN)"] == claims.FAILS
    assert verdicts["IQL outperforms the Greedy baseline"] == claims.FAILS
    # normalised scores are flat in K, raw coverage grows: regular scaling
    assert verdicts["DQN exhibits irregular scaling with the number of LiDARs"] == claims.FAILS
    # equal distributions: neither side is resolved
    assert verdicts["Zero-shot transfer of DQN is weak (generalisation remains challenging)"] == claims.OPEN


def test_a_claim_split_by_measure_says_which_holds():
    rng = np.random.default_rng(2)
    iql = method_records("iql", LEARNED, 10, lambda n, k, s, r: 0.95 + 0.005 * r.standard_normal(), rng)
    for r in iql:
        r["final_coverage"] *= 0.5  # the policy is poor, the best visited good
    recs = (
        optimum_records()
        + iql
        + method_records("greedy", ("coverage",), 10, lambda n, k, s, r: 0.7 + 0.01 * r.standard_normal(), rng)
    )
    verdicts = by_verdict(claims.check(recs, scores.optima(recs), reps=300))
    assert verdicts["IQL outperforms the Greedy baseline"] == "holds (best visited); does not hold (policy)"
    assert "DQN exhibits irregular scaling with the number of LiDARs" not in verdicts  # no DQN records


def test_too_few_seeds_or_other_tasks_give_no_false_verdict():
    rng = np.random.default_rng(3)
    few = (
        optimum_records()
        + method_records("iql", LEARNED, 3, lambda n, k, s, r: 0.95 + 0.005 * r.standard_normal(), rng)
        + method_records("greedy", ("coverage",), 3, lambda n, k, s, r: 0.6 + 0.01 * r.standard_normal(), rng)
    )
    assert set(by_verdict(claims.check(few, scores.optima(few), reps=300)).values()) == {claims.OPEN}  # 3 < MIN_SEEDS
    # Greedy also ran K = 1 on an extra map: the comparison stays on the tasks both ran
    recs = (
        optimum_records()
        + [dict(method="optimum", map="file:x", K=1, seed=0, coverage=0.5, upper_bound=0.5, proven_optimal=True)]
        + method_records("iql", LEARNED, 8, lambda n, k, s, r: 0.95 + 0.005 * r.standard_normal(), rng)
        + method_records("greedy", ("coverage",), 8, lambda n, k, s, r: 0.6 + 0.01 * r.standard_normal(), rng)
        + [dict(method="greedy", map="file:x", K=1, seed=s, coverage=0.5) for s in range(8)]
    )
    verdicts = by_verdict(claims.check(recs, scores.optima(recs), reps=300))
    assert verdicts["IQL outperforms the Greedy baseline"] == claims.HOLDS
