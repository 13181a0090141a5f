"""The search over a few candidate poses: its coverage recounted apart, never below the start,
the rules and the models' counts kept, a 1-swap local optimum at the end (brute force over every
single swap), out of a 1-swap local optimum that only a pair of moves leaves (by hand), and the
kicks reaching brute force's optimum where the pair swap stops short of it."""

import collections
import itertools
import time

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
    return len(set(site[picks])) == len(picks) and sorted(model[picks].tolist()) == sorted(model[start].tolist())


@pytest.mark.parametrize("seed", range(8))
def test_random_candidates_against_brute_force(seed):
    cells_of, n_cells, w, model, site, start, allowed = random_case(seed)
    start_value = covered(cells_of, w, start)
    checked = asked_only_of_placements_that_keep_the_rules(site, model, start)
    picks, value = support_swap(cells_of, n_cells, w, start, model, checked, kicks=100)
    assert value == covered(cells_of, w, picks) >= start_value
    assert keeps_rules(picks, model, site, start)
    # no single swap (same model, keeping the rules) raises it: a 1-swap local optimum
    for s, j in itertools.product(range(len(picks)), range(len(cells_of))):
        trial = picks[:s] + [j] + picks[s + 1 :]
        if j not in picks and model[j] == model[picks[s]] and keeps_rules(trial, model, site, start):
            assert covered(cells_of, w, trial) <= value
    # and never above the best placement that keeps the rules (brute force)
    best = max(
        covered(cells_of, w, list(c))
        for c in itertools.combinations(range(len(cells_of)), len(start))
        if keeps_rules(list(c), model, site, start)
    )
    assert value <= best
    assert support_swap(cells_of, n_cells, w, start, model, allowed, kicks=100) == (picks, value)  # deterministic


MIXED_SEEDS = (1, 2, 5, 6, 10, 23, 44, 50)


def asked_only_of_placements_that_keep_the_rules(site, model, start):
    """``allowed`` (one sensor per site) that also fails the test if the search asks it about a
    placement (``others``) that breaks the rules: sites shared, or more sensors of a model than
    the start has."""
    quota = collections.Counter(model[start].tolist())

    def allowed(others):
        others = list(others)
        assert len(set(site[others])) == len(others)
        assert all(quota[m] >= c for m, c in collections.Counter(model[others].tolist()).items())
        return ~np.isin(site, site[others])

    return allowed


# every seed in 0-39 (one model) and 0-59 (two) where 1-swap and the pair swap end below the best
# placement that keeps the rules (brute force); with kicks each reaches it
@pytest.mark.parametrize("models, seed", [*((1, s) for s in (2, 3, 4, 9, 19, 32, 39)), *((2, s) for s in MIXED_SEEDS)])
def test_kicks_reach_the_optimum_where_the_pair_swap_stops_short(models, seed):
    # 20 candidates on 12 sites, 5 sensors: of one model, or 3 of model 0 and 2 of model 1
    rng = np.random.default_rng(seed)
    n, n_cells, k = 20, 80, 5
    cells_of = [np.flatnonzero(rng.random(n_cells) < rng.uniform(0.05, 0.3)) for _ in range(n)]
    w = rng.integers(0, 4, n_cells)
    if models == 1:
        model, site = np.zeros(n, np.int64), rng.integers(0, 12, n)
    else:
        model = rng.integers(0, 2, n)
        model[:k] = [0, 0, 0, 1, 1]
        site = rng.integers(0, 12, n)
    start = list(range(k))
    site[start] = np.arange(k)
    allowed = asked_only_of_placements_that_keep_the_rules(site, model, start)
    best = max(
        covered(cells_of, w, list(c))
        for c in itertools.combinations(range(n), k)
        if keeps_rules(list(c), model, site, start)
    )
    _, pair_only = support_swap(cells_of, n_cells, w, start, model, allowed, kicks=0)
    picks, value = support_swap(cells_of, n_cells, w, start, model, allowed, kicks=50)
    assert pair_only < best
    assert value == best == covered(cells_of, w, picks) and keeps_rules(picks, model, site, start)
    assert support_swap(cells_of, n_cells, w, start, model, allowed, kicks=50) == (picks, value)  # deterministic


def test_a_tiny_time_limit_returns_a_placement_no_worse_and_bad_input_is_refused():
    cells_of, n_cells, w, model, site, start, allowed = random_case(3)
    picks, value = support_swap(cells_of, n_cells, w, start, model, allowed, time_limit=1e-9)
    assert value == covered(cells_of, w, picks) >= covered(cells_of, w, start)
    ok = dict(cells_of=cells_of, n_cells=n_cells, weights=w, start=start, model=model, allowed=allowed)
    for name, bad, match in [
        ("weights", w[:-1], "weights must be"),
        ("weights", -w, "weights must be"),
        ("weights", w + 0.5, "weights must be"),
        ("weights", np.array(["a"] * n_cells), "weights must be"),
        ("cells_of", [*cells_of[:-1], [n_cells]], "cells_of must list"),
        ("model", model[:-1], "model must be"),
        ("start", [start[0], start[0]], "start must be"),
        ("start", [len(cells_of)], "start must be"),
        ("n_cells", 0, "n_cells"),
        ("width", 0, "width"),
        ("time_limit", 0, "time_limit"),
        ("kicks", -1, "kicks"),
        ("seed", -1, "seed"),
        ("kicks", 1.5, "kicks"),
    ]:
        with pytest.raises(ValueError, match=match):
            support_swap(**{**ok, name: bad})
    # a candidate that sees nothing of weight: no group, the start stands
    assert support_swap([[0], [1]], 2, np.zeros(2, np.int64), [0], np.zeros(2, np.int64), anywhere(2)) == ([0], 0)


def unit_case(seed, n, n_cells, density, k):
    """(cells_of, weights, support_swap's first six arguments): n random candidates over cells of
    weight 1, one model, no rules, the first k placed."""
    rng = np.random.default_rng(seed)
    cells_of = [np.flatnonzero(rng.random(n_cells) < density) for _ in range(n)]
    w = np.ones(n_cells, np.int64)
    return cells_of, w, (cells_of, n_cells, w, list(range(k)), np.zeros(n, np.int64), anywhere(n))


def test_the_time_limit_is_kept_between_pairs():
    # 600 candidates, 12 sensors: the pair swap takes longer than 0.2 s (it is run in full to
    # check that); cut at 0.2 s it returns soon after (a pair's tries at most), no worse than the start
    cells_of, w, args = unit_case(seed=5, n=600, n_cells=6000, density=0.03, k=12)
    t0 = time.perf_counter()
    full = support_swap(*args, time_limit=60, kicks=0)
    whole = time.perf_counter() - t0
    t0 = time.perf_counter()
    picks, value = support_swap(*args, time_limit=min(0.2, whole / 2), kicks=0)
    assert time.perf_counter() - t0 < whole / 2 + 2.0  # one pair's tries past the limit, generously
    assert value == covered(cells_of, w, picks) >= covered(cells_of, w, list(range(12)))
    assert len(picks) == 12 and full[1] == covered(cells_of, w, full[0]) >= value


def test_kicks_without_end_stop_at_the_time_limit():
    # a patience no run reaches: the kicks stop at the limit (checked between kicks, so one
    # descent past it), with the pair swap's placement or better
    cells_of, w, args = unit_case(seed=6, n=80, n_cells=2000, density=0.05, k=6)
    t0 = time.perf_counter()
    pair = support_swap(*args, kicks=0)
    limit = 4 * (time.perf_counter() - t0) + 0.5  # the pair swap ends well before it
    t0 = time.perf_counter()
    picks, value = support_swap(*args, time_limit=limit, kicks=10**9)
    assert limit <= time.perf_counter() - t0 < limit + 1.0
    assert value == covered(cells_of, w, picks) >= pair[1] and len(picks) == 6
