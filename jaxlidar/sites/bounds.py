"""Bounds that prove how good a site's placement is, beyond the submodular bound of the search:

* :func:`partition_bound`: the HiGHS MILP with a budget per model over the reduced instance
  where it is small enough, its Lagrangian relaxation (:mod:`jaxlidar.optimum.lagrangian`) where
  it is not (the dense table);
* :func:`streamed_bound`: the Lagrangian relaxation over every mountable pose, its multipliers
  from the LP over a working set of poses (column generation), then subgradient steps; between
  the two a pair swap and kicks over the poses the LP uses (:mod:`jaxlidar.optimum.support_swap`)
  may find a better placement (the streamed sets);
* :func:`certified_placement`: the certified optimiser on the residual table (one model, no spacing);
* :func:`robust_swap` and :func:`robust_bound`: the worst-failure objective's search and bound."""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from jaxlidar.optimum import streamed
from jaxlidar.optimum.certified import max_coverage, milp_upper_bound
from jaxlidar.optimum.column_generation import STOPS, column_generation_bound
from jaxlidar.optimum.instance import first_of_each_row, reduce_instance, strictly_dominated
from jaxlidar.optimum.lagrangian import descend, lagrangian_bound
from jaxlidar.optimum.search import far_from
from jaxlidar.optimum.support_swap import support_swap
from jaxlidar.visibility import memory_budget_bytes, pose_index
from jaxlidar.visibility.bits import np_pack_bits, np_popcount, np_unpack_bits
from jaxlidar.visibility.memory import CG_RESERVE_BYTES


def partition_bound(problem, search, targets, placed_rows, time_limit, max_nonzeros: int = 150_000) -> tuple[int, str]:
    """(a proven bound in residual cells, how it was proven) for a placement not yet proven
    optimal (any number of models): the max-coverage MILP with one budget per model (spacing and
    one sensor per cell relaxed), over each model's poses reduced exactly *within* the model (a duplicate, or a pose
    dominated by one of the same
    model, can be swapped for it without breaking a budget; across models it could not) and
    target cells grouped by who sees them. HiGHS does not always keep to its time limit on
    large instances (it can run many times over it), so above ``max_nonzeros`` the bound is
    the Lagrangian one of the same instance (:func:`~jaxlidar.optimum.lagrangian.lagrangian_bound`),
    started from the placement ``placed_rows`` (global) and given the same time limit."""
    h, w = problem.grid.shape
    n_dirs, n_cells = problem.n_dirs, h * w
    # its dense steps are not in the table's memory check: a bool per kept pose and cell (the rows
    # unpacked), then per kept pose and target cell twice (the cut, the group incidence), and each
    # model's table in full; skip it, rather than risk the memory, where they would not fit
    need = len(search.rows) * (n_cells + 2 * int(targets.sum())) + n_cells * n_dirs * search.source.words * 4
    if need > memory_budget_bytes():
        return int(
            targets.sum()
        ), f"trivial (the bound's refinement would need {need / 2**30:.1f} GiB, over the memory budget)"
    keep = np.zeros(len(search.rows), bool)
    for m in range(len(search.quota)):
        idx = np.flatnonzero(search.model == m)
        rows = search.source.t[idx]
        alive = first_of_each_row(rows) & rows.any(axis=1)
        own = np.zeros((n_cells * n_dirs, rows.shape[1]), np.uint32)  # this model's table in the standard layout
        pose = (search.rows[idx] // search.stride) * n_dirs + search.rows[idx] % n_dirs
        own[pose] = rows
        candidates = np.zeros(len(own), bool)
        candidates[pose[alive]] = True
        dominated = strictly_dominated(own, (h, w), n_dirs, radius=2, candidates=candidates)
        keep[idx[alive & ~dominated[pose]]] = True
    kept = np.flatnonzero(keep)
    cols = np_unpack_bits(search.source.t[kept], n_cells)[:, targets]  # (P, residual targets)
    groups, group_of, weights = np.unique(np.packbits(cols.T, axis=1), axis=0, return_inverse=True, return_counts=True)
    incidence = sp.csr_matrix(np.unpackbits(groups, axis=1, count=len(kept)).astype(bool))
    budgets = [(search.model[kept] == m, int(q)) for m, q in enumerate(search.quota)]
    if incidence.nnz <= max_nonzeros:
        cells, _, message = milp_upper_bound(incidence, weights, budgets, time_limit)
        return cells, f"MILP with a budget per model over the reduced instance ({message})"
    uncovered = ~np_unpack_bits(search.cover(placed_rows), n_cells)[targets]  # per residual target cell
    start = np.bincount(
        group_of.ravel(), weights=uncovered, minlength=len(weights)
    )  # the submodular bound's multipliers
    cells, iterations = lagrangian_bound(
        incidence, weights, budgets, lower=search.cells(placed_rows), start=start, time_limit=time_limit
    )
    return cells, (
        f"Lagrangian relaxation with a budget per model over the reduced instance ({incidence.shape[1]} poses, "
        f"{incidence.shape[0]} cell groups, {iterations} subgradient steps)"
    )


def streamed_bound(search, targets, placed_rows, time_limit) -> tuple[int, str, np.ndarray, str]:
    """(a proven bound in residual cells, how, a placement at least as good as ``placed_rows``,
    what found it: "" where it is ``placed_rows``) on the streamed path: the Lagrangian relaxation of
    max coverage with a budget per model over every mountable pose and every residual target cell,
    its multipliers from the LP over a working set of poses (column generation,
    :mod:`jaxlidar.optimum.column_generation`, started from the placement ``placed_rows`` and the
    submodular bound's multipliers there), then subgradient steps from the best of them
    (:func:`~jaxlidar.optimum.lagrangian.descend`, aimed at the last master's optimum) in what is
    left of ``time_limit``; one weighted gain pass over the streamed sets evaluates each bound. Once
    a master's optimum is above the placement's value (no bound of this kind can then prove it
    optimal), the rounds stop at :data:`CG_SHARE` of the time and the descent has the rest (the
    README's "Large sites" gives what that did on the benchmark). Between the two, the last
    master's support guides a search for a better placement (:func:`_support_placement`, until
    :data:`SUPPORT_SHARE` of the time left has passed, checked between its moves), which the
    descent then has as its placement. The memory budget, less what the sets hold and
    :data:`~jaxlidar.visibility.memory.CG_RESERVE_BYTES`, bounds the working set and its LP."""
    src, n_cells = search.source, targets.shape[0]
    uncovered = targets & ~np_unpack_bits(search.cover(placed_rows), n_cells)
    weights = targets.astype(np.float64)

    def values(lam):
        return streamed.weighted_gains(src.los, lam).reshape(-1)

    def cells_of(p):
        return np.flatnonzero(np_unpack_bits(src.sets([p])[0], n_cells))

    def seen_by(picked):
        return np_unpack_bits(src.sets(picked), n_cells).sum(axis=0, dtype=np.float64)

    budgets = [(search.model == m, int(q)) for m, q in enumerate(search.quota)]
    t0, lower, shape = time.perf_counter(), search.cells(placed_rows), (len(search.rows), n_cells)
    how = (
        f"Lagrangian relaxation with a budget per model over the streamed sets ({len(search.rows):,} poses, "
        f"{int(targets.sum()):,} cells): "
    )
    room = max(memory_budget_bytes() - src.los.nbytes - CG_RESERVE_BYTES, 2**20)
    left = time_limit - (time.perf_counter() - t0)
    if left <= 0:  # counting the placement took what was left: the trivial bound, so the caller's stands
        return int(targets.sum()), "trivial (no time left for the Lagrangian bound)", placed_rows, ""
    cg = column_generation_bound(
        values,
        cells_of,
        len(search.rows),
        weights,
        budgets,
        [search.index[int(r)] for r in placed_rows],
        start=uncovered.astype(np.float64),
        time_limit=left,
        max_bytes=room,
        lower=lower,
        open_limit=CG_SHARE * left,
    )
    cells, steps, rows, found, swap_bound = cg.bound, 0, placed_rows, "", int(targets.sum())
    left = time_limit - (time.perf_counter() - t0)
    # only where the LP over the last working set is a cell or more above the placement: below
    # that, no placement among the working poses is better
    if cells > lower and len(cg.support) and left > 0 and cg.relaxation_at_least >= lower + 1 - 1e-3:
        rows, lower, swap_bound, found = _support_placement(
            search,
            cells_of,
            targets,
            placed_rows,
            lower,
            cg.support[:SUPPORT_MAX],
            time.perf_counter() + SUPPORT_SHARE * left,
        )
    left = time_limit - (time.perf_counter() - t0)
    if min(cells, swap_bound) > lower and left > 0:
        more, steps = descend(
            values,
            seen_by,
            shape,
            weights,
            budgets,
            lower=lower,
            start=cg.lam,
            time_limit=left,
            target=cg.relaxation_at_least,
        )
        cells = min(cells, more)
    lp = (
        f"; the LP over its last working set reached {cg.relaxation_at_least:,.0f} cells, so no bound of this kind "
        f"can fall below that"
        if cg.rounds
        else ""
    )
    how += (
        f"{cg.rounds} rounds of column generation ({cg.working:,} working poses; stopped: "
        f"{STOPS[cg.stop]}), then {steps} subgradient steps, {time.perf_counter() - t0:.0f} s{lp}"
    )
    if swap_bound < cells:  # the submodular bound at a placement the last 1-swap visited is the least
        cells, how = (
            swap_bound,
            f"submodular, at a placement 1-swap visited after the support search (the Lagrangian: {how})",
        )
    return cells, how, rows, found


def _support_placement(
    search, cells_of, targets, placed_rows, before, support, deadline
) -> tuple[np.ndarray, int, int, str]:
    """(a placement at least as good as ``placed_rows`` (which covers ``before`` cells), the
    cells it covers, the least submodular bound its 1-swap visited (the number of target cells
    where none ran), what was done): the pair swap and kicks of
    :mod:`jaxlidar.optimum.support_swap` over the LP's ``support`` (search indices) and the
    placement, then, where it raised the coverage, 1-swap over every pose under the rules; both
    stop at ``deadline`` (a perf_counter time; the 1-swap checks it before each sensor's pass)."""
    start = [search.index[int(r)] for r in placed_rows]
    candidates = np.union1d(np.asarray(support, np.int64), start)
    rc = search.rc[candidates]
    unchanged = (np.asarray(placed_rows), before, int(targets.sum()), "")

    def allowed(others):
        return far_from(rc, np.concatenate([search.fixed_rc, rc[others]]), search.spacing2)

    left = deadline - time.perf_counter()
    if left <= 0:
        return unchanged
    picks, cells = support_swap(
        [cells_of(int(p)) for p in candidates],
        targets.shape[0],
        targets.astype(np.int64),
        [int(np.searchsorted(candidates, i)) for i in start],
        search.model[candidates],
        allowed,
        time_limit=left,
    )
    if cells <= before:  # its coverage in target cells (weight 1 each): the placement's own
        return unchanged
    rows, bound, swapped = search.rows[candidates[picks]], int(targets.sum()), ""
    if time.perf_counter() < deadline:
        rows, bound = search.swap(rows, deadline=deadline)
        cells, swapped = search.cells(rows), ", then 1-swap"
    if not search.feasible(rows):
        raise RuntimeError("the placement from the LP's support breaks the rules")
    return (
        rows,
        cells,
        bound,
        f"a pair swap and kicks over the LP's support ({len(candidates):,} poses){swapped}: +{cells - before:,} cells",
    )


# of the bound's time left after the rounds, at most, for the pair swap and kicks over the LP's support
SUPPORT_SHARE = 0.1


SUPPORT_MAX = 1200  # poses of the support it searches at most (those of largest x): the search's memory is their cells


# of the bound's time, for the rounds once the LP is above the placement (the search and steps: the rest)
CG_SHARE = 0.8


def robust_swap(search, full: np.ndarray, fixed: np.ndarray, picks: list, max_rounds: int = 50) -> list:
    """1-swap under the rules for (worst single-failure coverage, coverage), lexicographically,
    from ``picks`` (indices into the search's rows); ``full``: those rows cut to the target (not to
    what the pre-placed sensors leave: they can fail too); ``fixed``: the pre-placed sensors' rows.
    For a slot s with the others O, a candidate x scores min(|cover(O)|, min_j |cover(O - j) | x|)."""
    n_cells = full.shape[1] * 32  # the padding bits are zero in every row
    for _ in range(max_rounds):
        improved = False
        for s in range(len(picks)):
            others = picks[:s] + picks[s + 1 :]
            sets = np.concatenate([fixed, full[others]]) if len(fixed) else full[others]
            if len(sets) == 0:
                continue
            seen = np_unpack_bits(sets, n_cells)
            counts = seen.sum(axis=0)
            base = np_pack_bits(counts > 0)
            n_base = int(np_popcount(base))
            worst = np.full(len(full), n_base, np.int64)  # x itself fails: O is left
            for row in seen:
                left = np_pack_bits((counts - row) > 0)
                worst = np.minimum(worst, int(np_popcount(left)) + np_popcount(full & ~left))
            cover = n_base + np_popcount(full & ~base)
            score = worst * (n_cells + 1) + cover
            cand = (search.model == search.model[picks[s]]) & search.far(
                np.concatenate([search.fixed_rc, search.rc[others]])
            )
            cand[others] = False
            i = int(np.argmax(np.where(cand, score, -1)))
            if score[i] > score[picks[s]]:
                picks[s], improved = i, True
        if not improved:
            break
    return picks


def robust_bound(problem, search, residual, targets, fixed, time_limit, exact) -> int:
    """A proven bound, in target cells, on the worst single-failure coverage of any placement
    that keeps the rules: when placed sensor i (of model m) fails, the rest is a placement with one
    model-m sensor fewer, so the value is at most the best coverage of k - e_m sensors (plus the
    pre-placed ones), for every model m placed; the least of those bounds."""
    fixed_cells = int(np_popcount(np.bitwise_or.reduce(fixed, axis=0))) if len(fixed) else 0
    best = None
    for m, q in enumerate(search.quota):
        if q == 0:
            continue
        quota = search.quota.copy()
        quota[m] -= 1
        if quota.sum() == 0:
            cells = 0
        else:
            cells = search.gains_and_bound(search.empty_cover(), quota)[1]
            try:
                cells = min(cells, search.greedy(quota)[1])
            except ValueError:  # greedy could not fit them under the spacing: the bound at no placement stands
                pass
            if exact and search.sizes.any():
                cells = min(cells, certified_placement(problem, residual, targets, time_limit, k=int(quota.sum()))[1])
        best = fixed_cells + cells if best is None else min(best, fixed_cells + cells)
    return best


def certified_placement(problem, residual, targets, time_limit, k=None):
    """(rows, bound in cells, status) of the certified optimiser on the residual table. It counts
    the free cells of the grid it is given, so it gets the residual target cells as the free ones
    (a target no pose sees still counts: the bound stays a bound on the site's coverage)."""
    h, w = problem.grid.shape
    grid = ~targets.reshape(h, w)
    inst = reduce_instance(residual, grid)
    res = max_coverage(residual, grid, problem.k if k is None else k, inst, time_limit=time_limit)
    rows = pose_index(np.asarray(res.pose, np.int64), w, problem.n_dirs * len(problem.sensors), height=h)
    return rows, int(round(res.upper_bound * inst.n_free)), res.status
