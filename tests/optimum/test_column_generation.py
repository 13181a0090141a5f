"""The Lagrangian bound by column generation: never below the brute-force optimum, down to the
LP relaxation (HiGHS over the whole instance, solved apart) when it converges, its master's value
never above that LP, and still a bound when time or memory cut it short."""

import numpy as np
import pytest

from jaxlidar.optimum.column_generation import column_generation_bound
from tests.optimum.test_lagrangian import brute_force, gapped_instance, lp_value, random_instance


def oracles(a):
    """values(lam) and cells_of(p) of a dense (cells, poses) incidence: what the streamed sets give."""
    dense = a.toarray()

    def values(lam):
        return lam @ dense

    def cells_of(p):
        return np.flatnonzero(dense[:, p])

    return values, cells_of


@pytest.mark.parametrize("seed", range(6))
def test_never_below_the_optimum_and_down_to_the_lp(seed):
    rng = np.random.default_rng(seed)
    a, w, part = random_instance(rng, 30, 10, 0.2)
    budgets = [(part, 2), (~part, 1)]
    opt, lp = brute_force(a, w, budgets), lp_value(a, w, budgets)
    values, cells_of = oracles(a)
    res = column_generation_bound(values, cells_of, a.shape[1], w, budgets, start_poses=[0], add=2, time_limit=30)
    assert opt <= res.bound  # valid
    assert (
        res.converged and res.stop == "converged" and res.rounds >= 2
    )  # two poses a round: the working set had to grow
    assert res.relaxation_at_least <= lp + 1e-6  # the master is the LP over fewer poses
    # converged: the LP's own value, up to lambda's rounding to 1/1024 (30 cells, each off by < 1/1024)
    assert np.floor(lp + 1e-9) <= res.bound <= lp + 30 / 1024 + 1e-9
    assert res.lam.shape == w.shape and np.all((0 <= res.lam) & (res.lam <= w))
    # given the optimum's value it stops there, never below it
    at = column_generation_bound(
        values, cells_of, a.shape[1], w, budgets, start_poses=[0], add=2, time_limit=30, lower=opt
    )
    assert opt <= at.bound and at.rounds <= res.rounds
    assert at.stop == ("optimal" if at.bound == opt else "converged")
    # a placement's value at the start's own bound: proven at once, no master
    start_bound = column_generation_bound(values, cells_of, a.shape[1], w, budgets, start_poses=[0], max_bytes=1).bound
    done = column_generation_bound(values, cells_of, a.shape[1], w, budgets, start_poses=[0], lower=start_bound)
    assert (done.stop, done.rounds, done.bound) == ("optimal", 0, start_bound)
    assert np.all(res.lam * 1024 == np.round(res.lam * 1024))  # dyadic: the bound's sums were exact


def test_the_start_multipliers_are_the_first_bound_and_a_run_cut_short_still_bounds():
    rng = np.random.default_rng(7)
    a, w, part = random_instance(rng, 40, 12, 0.25)
    budgets = [(part, 2), (~part, 2)]
    opt = brute_force(a, w, budgets)
    values, cells_of = oracles(a)
    dense = a.toarray()
    by_hand = sum(np.sort((w @ dense)[pt])[-k:].sum() for pt, k in budgets)  # lambda = w: the K largest sets per part
    # no memory for any pose: no master is solved, the start's bound is the result
    res = column_generation_bound(values, cells_of, a.shape[1], w, budgets, start_poses=[], max_bytes=1, time_limit=30)
    assert (res.bound, res.rounds, res.working, res.stop, len(res.support)) == (by_hand, 0, 0, "memory", 0)
    # no time for a master after the first pass: the same
    hurried = column_generation_bound(values, cells_of, a.shape[1], w, budgets, start_poses=[], time_limit=1e-6)
    assert (hurried.bound, hurried.rounds, hurried.stop) == (by_hand, 0, "time")
    # room for one small master only: it stops when the next would not fit, with a valid bound
    tight = column_generation_bound(
        values, cells_of, a.shape[1], w, budgets, start_poses=[], add=1, max_bytes=4 * 4 * 40
    )
    full = column_generation_bound(values, cells_of, a.shape[1], w, budgets, start_poses=[], add=1, time_limit=30)
    assert tight.rounds >= 1 and tight.working < full.working and not tight.converged and full.converged
    assert tight.stop == "memory"
    assert opt <= full.bound <= tight.bound <= by_hand


def test_poses_in_no_part_are_unconstrained():
    a = np.array([[True, True], [False, True]])
    import scipy.sparse as sp

    a = sp.csr_matrix(a)
    w = np.array([1, 2])
    values, cells_of = oracles(a)
    # pose 1 is in no part: taken freely, it sees both cells: the optimum and the bound are 3
    res = column_generation_bound(
        values, cells_of, 2, w, [(np.array([True, False]), 0)], start_poses=[0], time_limit=10
    )
    assert res.bound == 3


def test_bad_input_is_refused():
    a = np.eye(3, dtype=bool)
    import scipy.sparse as sp

    values, cells_of = oracles(sp.csr_matrix(a))
    ok = [(np.ones(3, bool), 1)]
    with pytest.raises(ValueError, match="whole numbers"):
        column_generation_bound(values, cells_of, 3, np.array([1.5, 1, 1]), ok, [0])
    with pytest.raises(ValueError, match="part must be bool"):
        column_generation_bound(values, cells_of, 3, np.ones(3), [(np.ones(2, bool), 1)], [0])
    with pytest.raises(ValueError, match="start_poses"):
        column_generation_bound(values, cells_of, 3, np.ones(3), ok, [3])
    with pytest.raises(ValueError, match="time_limit"):
        column_generation_bound(values, cells_of, 3, np.ones(3), ok, [0], time_limit=0)
    with pytest.raises(ValueError, match="open_limit"):
        column_generation_bound(values, cells_of, 3, np.ones(3), ok, [0], open_limit=0)
    with pytest.raises(ValueError, match="start must be 3 finite"):
        column_generation_bound(values, cells_of, 3, np.ones(3), ok, [0], start=np.array([np.nan, 0, 0]))


@pytest.mark.parametrize("seed, gapped", [(0, True), (1, True), (2, True), (7, False)])
def test_the_open_limit_stops_the_rounds_only_once_the_lp_is_above_the_placement(seed, gapped):
    # instances with an integrality gap: seeds 0-2 have an LP (HiGHS apart) at least a cell above
    # the optimum (brute force), seed 7 half a cell (so no master can pass the optimum by a cell)
    a, w, budgets, opt, lp = gapped_instance(seed)
    assert (lp >= opt + 1 - 1e-6) == gapped and (gapped or lp == pytest.approx(opt + 0.5))
    values, cells_of = oracles(a)
    full = column_generation_bound(
        values, cells_of, a.shape[1], w, budgets, start_poses=[0], add=1, time_limit=30, lower=opt
    )
    short = column_generation_bound(
        values, cells_of, a.shape[1], w, budgets, start_poses=[0], add=1, time_limit=30, lower=opt, open_limit=1e-9
    )
    assert full.stop == ("converged" if gapped else "optimal") and opt <= full.bound <= short.bound  # valid either way
    if gapped:  # rounds until a master passed the optimum by a cell, and none after that one
        assert short.stop == "share" and short.relaxation_at_least >= opt + 1 - 1e-6
        assert 1 <= short.rounds < full.rounds
    else:
        assert (short.stop, short.rounds, short.bound) == ("optimal", full.rounds, full.bound)
    # an open limit at or past the time limit changes nothing
    late = column_generation_bound(
        values, cells_of, a.shape[1], w, budgets, start_poses=[0], add=1, time_limit=30, lower=opt, open_limit=30
    )
    assert (late.stop, late.rounds, late.bound) == (full.stop, full.rounds, full.bound)


@pytest.mark.parametrize("status, share, stop", [(1, False, "time"), (1, True, "share"), (4, False, "master")])
def test_a_master_the_solver_did_not_finish_ends_the_rounds_with_the_bound_so_far(monkeypatch, status, share, stop):
    # HiGHS's status 1 (its time limit) or 4 (numerical trouble) on a master: the rounds before
    # stand, and the stop says which limit it was (with an open limit: the master after the first
    # one a cell above the optimum, so the open limit was the one in force)
    from jaxlidar.optimum import column_generation as cg

    a, w, budgets, opt, _ = gapped_instance(0)
    values, cells_of = oracles(a)
    one = column_generation_bound(
        values, cells_of, a.shape[1], w, budgets, start_poses=[0], add=1, time_limit=30, lower=opt
    )
    calls, real = [], cg.linprog

    def failing(*args, **kwargs):
        res = real(*args, **kwargs)
        if calls and (not share or calls[-1] >= opt + 1 - 1e-6):
            res.status = status
        calls.append(-res.fun)
        return res

    monkeypatch.setattr(cg, "linprog", failing)
    res = column_generation_bound(
        values,
        cells_of,
        a.shape[1],
        w,
        budgets,
        start_poses=[0],
        add=1,
        time_limit=30,
        lower=opt,
        open_limit=29 if share else None,
    )
    assert (res.rounds, res.stop) == (len(calls) - 1, stop) and res.rounds < one.rounds and opt <= res.bound
    assert res.rounds == 1 if not share else calls[-2] >= opt + 1 - 1e-6 > max(calls[:-2], default=0)


@pytest.mark.parametrize("seed", range(4))
def test_dropping_poses_outside_the_support_keeps_the_masters_rising_and_still_converges_to_the_lp(monkeypatch, seed):
    # 40 poses, one joins a round and at most three are kept: the working set must drop poses
    from jaxlidar.optimum import column_generation as cg

    rng = np.random.default_rng(100 + seed)
    a, w, part = random_instance(rng, 40, 40, 0.1)
    budgets = [(part, 2), (~part, 1)]
    lp = lp_value(a, w, budgets)
    values, cells_of = oracles(a)
    masters, real = [], cg._master

    def recorded(working, *args):
        out = real(working, *args)
        masters.append((set(working.tolist()), out[3]))
        return out

    monkeypatch.setattr(cg, "_master", recorded)
    res = column_generation_bound(
        values, cells_of, a.shape[1], w, budgets, start_poses=[0], add=1, keep=3, time_limit=60
    )
    assert res.converged and np.floor(lp + 1e-9) <= res.bound <= lp + 40 / 1024 + 1e-9  # the LP of every pose
    optima = [v for _, v in masters]
    assert all(later >= earlier - 1e-6 for earlier, later in zip(optima, optima[1:]))  # the support kept: never falls
    drops = [i for i in range(len(masters) - 1) if masters[i][0] - masters[i + 1][0]]  # after master i, a pose left
    assert drops  # it had to drop
    assert all(optima[i] > optima[j] + 1e-3 for j, i in zip(drops, drops[1:]))  # each drop after a rise: no cycling
    # the support: the LP over those poses alone (HiGHS apart) is the last master's optimum, and so the LP's
    support = res.support
    assert len(support) == len(set(support.tolist())) and 0 <= support.min() and support.max() < a.shape[1]
    alone = lp_value(a[:, support], w, [(np.asarray(p)[support], k) for p, k in budgets])
    assert alone == pytest.approx(res.relaxation_at_least, abs=1e-6) and alone == pytest.approx(lp, abs=1e-6)
    # without dropping: the same LP, the working set only growing
    grown = column_generation_bound(
        values, cells_of, a.shape[1], w, budgets, start_poses=[0], add=1, keep=None, time_limit=60
    )
    assert grown.converged and grown.relaxation_at_least == pytest.approx(lp, abs=1e-6)
    later = [ws for ws, _ in masters[len(optima) :]]
    assert all(before <= after for before, after in zip(later, later[1:]))
    # keep 1, below any support here (three sensors): the support alone is kept, and it converges the same
    least = column_generation_bound(
        values, cells_of, a.shape[1], w, budgets, start_poses=[0], add=1, keep=1, time_limit=60
    )
    assert least.converged and least.relaxation_at_least == pytest.approx(lp, abs=1e-6) and len(least.support) > 1
    with pytest.raises(ValueError, match="keep"):
        column_generation_bound(values, cells_of, a.shape[1], w, budgets, [0], keep=0)
