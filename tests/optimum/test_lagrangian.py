"""The Lagrangian bound of max coverage with a budget per part: never below the brute-force
optimum, its two textbook multipliers give their textbook bounds, and it comes down to the LP."""

import itertools

import numpy as np
import pytest
import scipy.optimize as so
import scipy.sparse as sp

from jaxlidar.optimum.lagrangian import descend, lagrangian_bound


def random_instance(rng, g, p, density):
    a = rng.random((g, p)) < density
    w = rng.integers(1, 4, g)
    part = np.arange(p) < p // 2
    return sp.csr_matrix(a), w, part


def brute_force(a, w, budgets):
    """max over every choice of exactly k_j poses per part (all choices: budgets are small)."""
    a = a.toarray()
    choices = [itertools.combinations(np.flatnonzero(part), k) for part, k in budgets]
    best = 0
    for pick in itertools.product(*choices):
        cols = [c for group in pick for c in group]
        best = max(best, int(w[a[:, cols].any(axis=1)].sum()))
    return best


def lp_value(a, w, budgets):
    g, p = a.shape
    cover = sp.hstack([-a.astype(float), sp.identity(g)], format="csr")
    parts = sp.csr_matrix(np.stack([np.r_[np.asarray(part, float), np.zeros(g)] for part, _ in budgets]))
    res = so.linprog(
        np.r_[np.zeros(p), -w.astype(float)],
        A_ub=sp.vstack([cover, parts]),
        b_ub=np.r_[np.zeros(g), [k for _, k in budgets]],
        bounds=(0, 1),
        method="highs",
    )
    return -res.fun


@pytest.mark.parametrize("seed", range(6))
def test_never_below_the_optimum_and_down_to_the_lp(seed):
    rng = np.random.default_rng(seed)
    a, w, part = random_instance(rng, 30, 10, 0.2)
    budgets = [(part, 2), (~part, 1)]
    opt = brute_force(a, w, budgets)
    bound, _ = lagrangian_bound(a, w, budgets, lower=0, iterations=2000, time_limit=30)
    lp = lp_value(a, w, budgets)
    assert opt <= bound  # valid
    assert np.floor(lp + 1e-9) <= bound <= np.floor(lp + 1e-9) + 0.05 * w.sum()  # weak duality; and close to the LP


def test_the_textbook_multipliers():
    rng = np.random.default_rng(0)
    a, w, part = random_instance(rng, 40, 12, 0.25)
    budgets = [(part, 2), (~part, 2)]
    dense = a.toarray()
    sizes = w @ dense  # lambda = w: the weight of each set; the bound is the K largest per part
    by_hand = sum(np.sort(sizes[pt])[-k:].sum() for pt, k in budgets)
    assert lagrangian_bound(a, w, budgets, lower=0, iterations=1)[0] == by_hand
    # lambda = what a placement leaves uncovered: f(A) + the top marginal gains per part
    picks = [0, 1, part.size - 1, part.size - 2]
    covered = dense[:, picks].any(axis=1)
    gains = (w * ~covered) @ dense
    submodular = w[covered].sum() + sum(np.sort(gains[pt])[-k:].sum() for pt, k in budgets)
    start = np.where(covered, 0, w)
    assert lagrangian_bound(a, w, budgets, lower=0, start=start, iterations=1)[0] == submodular
    # more steps only lower it, never below the placement's own value
    more, _ = lagrangian_bound(a, w, budgets, lower=int(w[covered].sum()), start=start, iterations=300)
    assert w[covered].sum() <= more <= submodular


def test_bad_input_is_refused():
    a = sp.csr_matrix(np.eye(3, dtype=bool))
    with pytest.raises(ValueError, match="weights must be 3"):
        lagrangian_bound(a, np.ones(2), [(np.ones(3, bool), 1)], lower=0)
    with pytest.raises(ValueError, match="part must be bool"):
        lagrangian_bound(a, np.ones(3), [(np.ones(2, bool), 1)], lower=0)
    with pytest.raises(ValueError, match="iterations"):
        lagrangian_bound(a, np.ones(3), [(np.ones(3, bool), 1)], lower=0, iterations=0)


def test_poses_in_no_part_are_unconstrained_as_in_the_milp():
    a = sp.csr_matrix(np.array([[True, True], [False, True]]))
    w = np.array([1, 2])
    budgets = [(np.array([True, False]), 0)]  # pose 1 is in no part: it may be picked freely
    # by hand: pose 1 alone sees both groups, so the optimum is 3; with lambda = w the bound is
    # 0 (no group left over) + pose 1's weight 3 (taken, being in no part) + nothing from part 0
    assert lagrangian_bound(a, w, budgets, lower=0, iterations=1)[0] == 3
    assert lagrangian_bound(a, w, budgets, lower=0)[0] == 3


def test_fractional_weights_nan_starts_and_negative_lower_are_refused():
    a = sp.csr_matrix(np.eye(2, dtype=bool))
    part = [(np.ones(2, bool), 1)]
    with pytest.raises(ValueError, match="whole numbers"):
        lagrangian_bound(a, np.array([1.5, 1.5]), part, lower=0)
    with pytest.raises(ValueError, match="start must be 2 finite"):
        lagrangian_bound(a, np.ones(2), part, lower=0, start=np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match="lower"):
        lagrangian_bound(a, np.ones(2), part, lower=-1)


def gapped_instance(seed):
    """(incidence, weights, budgets, brute-force optimum, LP value by HiGHS) of a random instance
    of 40 cells and 12 poses, 2 from each half: large enough that the LP often sits above the
    optimum, small enough for brute force."""
    a, w, part = random_instance(np.random.default_rng(seed), 40, 12, 0.3)
    budgets = [(part, 2), (~part, 2)]
    return a, w, budgets, brute_force(a, w, budgets), lp_value(a, w, budgets)


def dense_oracles(a):
    """descend's values(lam) and seen_by(picked) over a (cells, poses) incidence."""
    at = a.T.tocsr()
    return (lambda lam: at @ lam), (lambda picked: np.asarray(at[picked].sum(axis=0)).ravel()), at.shape


@pytest.mark.parametrize("seed", range(4))
def test_a_target_only_steers_the_steps(seed):
    # targets at the LP (HiGHS apart), between it and the start's bound, above the start's bound
    # and below the placement's value: every bound returned is still L(lambda), never below the
    # brute-force optimum nor the LP's floor (weak duality), never above the start's
    a, w, budgets, opt, lp = gapped_instance(seed)
    values, seen_by, shape = dense_oracles(a)
    by_hand = sum(np.sort((w @ a.toarray())[pt])[-k:].sum() for pt, k in budgets)  # lambda = w: the K largest sets
    for target in (lp, (lp + by_hand) / 2):
        bound, steps = descend(values, seen_by, shape, w, budgets, lower=opt, iterations=100, target=target)
        assert max(opt, np.floor(lp + 1e-9)) <= bound <= by_hand and steps >= 2
    # a level at or above the start's own bound: nothing to step towards, the start's bound comes back
    assert descend(values, seen_by, shape, w, budgets, lower=opt, iterations=100, target=by_hand) == (by_hand, 1)
    # a target below the placement's value (and a fraction): the placement's value is the level, as without one
    assert descend(values, seen_by, shape, w, budgets, lower=opt, iterations=50, target=opt - 0.5) == descend(
        values, seen_by, shape, w, budgets, lower=opt, iterations=50
    )


def test_the_descent_stops_at_the_targets_floor():
    # a target at the LP: once the bound is the LP's floor it cannot go lower, so the descent
    # stops there instead of running out its iterations; without the target it runs on (the
    # placement's value, its only other stop, lies below)
    a, w, budgets, opt, lp = gapped_instance(3)
    assert opt < np.floor(lp)  # the instance has a gap of a cell or more (HiGHS apart, brute force)
    values, seen_by, shape = dense_oracles(a)
    aimed, steps = descend(values, seen_by, shape, w, budgets, lower=opt, iterations=2000, target=lp)
    plain, all_steps = descend(values, seen_by, shape, w, budgets, lower=opt, iterations=2000)
    assert aimed == plain == np.floor(lp) and steps < all_steps == 2000


def test_bad_targets_are_refused():
    a = sp.csr_matrix(np.eye(2, dtype=bool))
    values, seen_by, shape = dense_oracles(a)
    for bad in (np.nan, np.inf, -np.inf, "2"):
        with pytest.raises(ValueError, match="target"):
            descend(values, seen_by, shape, np.ones(2), [(np.ones(2, bool), 1)], lower=0, target=bad)
