"""The pair swap over a few candidate poses: its coverage recounted apart, never below the start,
the rules and the models' counts kept, a 1-swap local optimum at the end (brute force over every
single swap), and out of a 1-swap local optimum that only a pair of moves leaves (by hand)."""

import itertools

import numpy as np
import pytest

from jaxlidar.optimum.support_swap import support_swap


def covered(cells_of, w, picks):
    """The weight of the cells the picks see, counted by hand."""
    seen = set()
    for i in picks:
        seen.update(int(c) for c in cells_of[i])
    return int(sum(w[c] for c in seen))


def anywhere(n):
    return lambda others: np.ones(n, bool)


def test_a_pair_of_moves_leaves_a_one_swap_local_optimum():
    # A = {0,1,2,3}, B = {4}: 5 cells; C = {0,1,4}, D = {2,3,5}: all 6. No single swap from {A, B}
    # raises it ({C,B} 3, {D,B} 4, {A,C} 5, {A,D} 5), the pair {C, D} does
    cells_of = [[0, 1, 2, 3], [4], [0, 1, 4], [2, 3, 5]]
    w = np.ones(6, np.int64)
    picks, value = support_swap(cells_of, 6, w, [0, 1], np.zeros(4, np.int64), anywhere(4))
    assert sorted(picks) == [2, 3] and value == 6
    # C and D may not stand together (say, too close): 5 is then the best that keeps the rules
    apart = lambda others: np.array([True, True, 3 not in others, 2 not in others])  # noqa: E731
    picks, value = support_swap(cells_of, 6, w, [0, 1], np.zeros(4, np.int64), apart)
    assert value == 5 == covered(cells_of, w, picks) and not {2, 3} <= set(picks)
    # a sensor is only replaced by its own model: A and B of model 0, C and D of model 1, no move
    picks, value = support_swap(cells_of, 6, w, [0, 1], np.array([0, 0, 1, 1]), anywhere(4))
    assert sorted(picks) == [0, 1] and value == 5


def random_case(seed):
    rng = np.random.default_rng(seed)
    n, n_cells = 14, 60
    cells_of = [np.flatnonzero(rng.random(n_cells) < rng.uniform(0.05, 0.3)) for _ in range(n)]
    w = rng.integers(0, 4, n_cells)
    model = rng.integers(0, 2, n)
    site = rng.integers(0, 6, n)  # candidates on the same site may not stand together (one sensor per cell)
    model[:3] = [0, 0, 1]
    start = [0, 1, 2]
    site[start] = [0, 1, 2]  # the start keeps the rules

    def allowed(others):
        return ~np.isin(site, site[list(others)])

    return cells_of, n_cells, w, model, site, start, allowed


def keeps_rules(picks, model, site, start):
    return (len(set(site[picks])) == len(picks)
            and sorted(model[picks].tolist()) == sorted(model[start].tolist()))


@pytest.mark.parametrize("seed", range(8))
def test_random_candidates_against_brute_force(seed):
    cells_of, n_cells, w, model, site, start, allowed = random_case(seed)
    start_value = covered(cells_of, w, start)
    picks, value = support_swap(cells_of, n_cells, w, start, model, allowed)
    assert value == covered(cells_of, w, picks) >= start_value
    assert keeps_rules(picks, model, site, start)
    # no single swap (same model, keeping the rules) raises it: a 1-swap local optimum
    for s, j in itertools.product(range(len(picks)), range(len(cells_of))):
        trial = picks[:s] + [j] + picks[s + 1:]
        if j not in picks and model[j] == model[picks[s]] and keeps_rules(trial, model, site, start):
            assert covered(cells_of, w, trial) <= value
    # and never above the best placement that keeps the rules (brute force)
    best = max(covered(cells_of, w, list(c)) for c in itertools.combinations(range(len(cells_of)), len(start))
               if keeps_rules(list(c), model, site, start))
    assert value <= best
    assert support_swap(cells_of, n_cells, w, start, model, allowed) == (picks, value)  # deterministic


def test_a_tiny_time_limit_returns_a_placement_no_worse_and_bad_input_is_refused():
    cells_of, n_cells, w, model, site, start, allowed = random_case(3)
    picks, value = support_swap(cells_of, n_cells, w, start, model, allowed, time_limit=1e-9)
    assert value == covered(cells_of, w, picks) >= covered(cells_of, w, start)
    ok = dict(cells_of=cells_of, n_cells=n_cells, weights=w, start=start, model=model, allowed=allowed)
    for name, bad, match in [("weights", w[:-1], "weights must be"), ("weights", -w, "weights must be"), ("weights", w + 0.5, "weights must be"),
                             ("weights", np.array(["a"] * n_cells), "weights must be"),
                             ("cells_of", [*cells_of[:-1], [n_cells]], "cells_of must list"),
                             ("model", model[:-1], "model must be"), ("start", [start[0], start[0]], "start must be"),
                             ("start", [len(cells_of)], "start must be"), ("n_cells", 0, "n_cells"),
                             ("width", 0, "width"), ("time_limit", 0, "time_limit")]:
        with pytest.raises(ValueError, match=match):
            support_swap(**{**ok, name: bad})
    # a candidate that sees nothing of weight: no group, the start stands
    assert support_swap([[0], [1]], 2, np.zeros(2, np.int64), [0], np.zeros(2, np.int64), anywhere(2)) == ([0], 0)


def test_the_time_limit_is_kept_between_pairs():
    # 600 candidates, 12 sensors: the whole search takes longer than 0.2 s (it is run in full to
    # check that); cut at 0.2 s it returns soon after (a pair's tries at most), no worse than the start
    import time

    rng = np.random.default_rng(5)
    n, n_cells = 600, 6000
    cells_of = [np.flatnonzero(rng.random(n_cells) < 0.03) for _ in range(n)]
    w = np.ones(n_cells, np.int64)
    args = (cells_of, n_cells, w, list(range(12)), np.zeros(n, np.int64), anywhere(n))
    t0 = time.perf_counter()
    full = support_swap(*args, time_limit=60)
    whole = time.perf_counter() - t0
    t0 = time.perf_counter()
    picks, value = support_swap(*args, time_limit=min(0.2, whole / 2))
    assert time.perf_counter() - t0 < whole / 2 + 2.0  # one pair's tries past the limit, generously
    assert value == covered(cells_of, w, picks) >= covered(cells_of, w, list(range(12)))
    assert len(picks) == 12 and full[1] == covered(cells_of, w, full[0]) >= value
