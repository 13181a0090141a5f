"""Max coverage (Eq. 2) subject to the overlap band of Eq. 10: the coverage the band reward costs.

The constrained problem: pick K poses maximising the covered free cells C subject to
theta_low <= O <= theta_high, with O = multi / C the overlap ratio of Eq. 4 (multi: cells seen by
two or more). As a MILP it is Eq. 2's with a binary "seen twice" per cell and two linear rows,
theta_low * sum(y) <= sum(z) <= theta_high * sum(y), but those variables must also be forced *up*
(y_c >= x_p for every pose p seeing c), which doubles the nonzeros of an instance HiGHS cannot
already solve. Nor do the exact reductions of :mod:`jaxlidar.optimum.instance` carry over:
a dominated pose can be the one that puts a placement inside the band. So this module works on
all seeing poses:

* K = 2, exact: every pair (a, b) is scored by C = |S_a | S_b| and multi = |S_a & S_b|. Feasible
  pairs satisfy |S_a| + |S_b| = C + multi >= (1 + theta_low) C, so pairs whose sizes alone are
  at most (1 + theta_low) * best are skipped.
* K >= 3, heuristic: a band-aware 1-swap search (first get inside the band, then raise C among
  placements that stay inside) from the unconstrained optimum, from lazy greedy and from a few
  seeded random K-sets. The bound is
  the unconstrained bound (the band only removes placements), tightened by
  C <= (sum of the K largest |S|) / (1 + theta_low).

Feasibility is tested in float64 as ``multi >= theta_low * C and multi <= theta_high * C``, the
same comparison the band reward makes on r_ov = multi / C.
"""

from __future__ import annotations

import time

import numpy as np

from jaxlidar.optimum.certified import OptimumResult
from jaxlidar.optimum.heuristics import lazy_greedy
from jaxlidar.optimum.table import check_source, check_table, source_of
from jaxlidar.validation import check_int, check_real, check_type
from jaxlidar.visibility import pose_index, pose_of
from jaxlidar.visibility.bits import np_as_u64, np_popcount


def in_band(cells, multi, low: float, high: float):
    """bool (array): multi / cells lies in [low, high] (cells > 0)."""
    cells, multi = np.asarray(cells, np.float64), np.asarray(multi, np.float64)
    return (cells > 0) & (multi >= low * cells) & (multi <= high * cells)


def _violation(cells, multi, low, high):
    """Cells by which multi misses the band (0 inside)."""
    cells, multi = np.asarray(cells, np.float64), np.asarray(multi, np.float64)
    return np.maximum(np.maximum(low * cells - multi, multi - high * cells), 0.0)


def band_pairs(t: np.ndarray, low: float, high: float, known: int = -1, time_limit: float = 300.0):
    """Exact best in-band pair of rows of uint64 words ``t`` (P, W): (rows or None, cells, bound,
    complete). Only pairs beating ``known`` cells are looked for; past ``time_limit`` seconds the
    search stops and ``bound`` is the size bound of the pairs not yet scored."""
    t0 = time.perf_counter()
    size = np_popcount(t)
    order = np.argsort(-size, kind="stable")
    t, size = t[order], size[order]
    best, rows = known, None
    cap = 1.0 + low
    complete, bound = True, known
    for i in range(len(t) - 1):
        if 2 * size[i] <= cap * best:
            break  # later roots and partners are no larger
        if time.perf_counter() - t0 > time_limit:
            complete, bound = False, max(best, int(np.floor((size[i] + size[i + 1]) / cap)))
            break
        stop = (
            i + 1 + int(np.searchsorted(-size[i + 1 :], size[i] - cap * best, side="left"))
        )  # size_j > cap best - size_i
        if stop <= i + 1:
            continue
        cells = np_popcount(t[i] | t[i + 1 : stop])
        multi = np_popcount(t[i] & t[i + 1 : stop])
        ok = in_band(cells, multi, low, high) & (cells > best)
        if ok.any():
            j = int(np.argmax(np.where(ok, cells, -1)))
            best, rows = int(cells[j]), np.sort(order[[i, i + 1 + j]])
    return rows, best, (best if complete else bound), complete


def _cover_and_multi(t: np.ndarray, rows) -> tuple[np.ndarray, np.ndarray]:
    covered, multi = np.zeros(t.shape[1], np.uint64), np.zeros(t.shape[1], np.uint64)
    for r in rows:
        multi |= covered & t[r]
        covered |= t[r]
    return covered, multi


def band_swap_search(t: np.ndarray, rows, low: float, high: float, max_rounds: int = 200):
    """Band-aware 1-swap local search over rows of uint64 words ``t`` from ``rows``: each round
    applies the single swap that best lowers the band violation or, once inside the band, that most
    raises coverage while staying inside. (rows int64[K], cells, multi) at a local optimum."""
    rows = [int(r) for r in rows]
    for _ in range(max_rounds):
        covered, multi = _cover_and_multi(t, rows)
        cur = (_violation(np_popcount(covered), np_popcount(multi), low, high), -int(np_popcount(covered)))
        best_key, best_move = cur, None
        for pos in range(len(rows)):
            others = rows[:pos] + rows[pos + 1 :]
            u, m = _cover_and_multi(t, others)
            cells = np_popcount(u | t)
            mult = np_popcount(m | (u & t))
            viol = _violation(cells, mult, low, high)
            viol[others] = np.inf  # distinct poses
            key = np.lexsort((-cells, viol))[0]  # least violation, then most cells
            cand = (float(viol[key]), -int(cells[key]))
            if cand < best_key:
                best_key, best_move = cand, (pos, int(key))
        if best_move is None:
            break
        rows[best_move[0]] = best_move[1]
    covered, multi = _cover_and_multi(t, rows)
    return np.asarray(rows, np.int64), int(np_popcount(covered)), int(np_popcount(multi))


def band_max_coverage(
    table,
    grid,
    k: int,
    unconstrained: OptimumResult,
    low: float = 0.30,
    high: float = 0.40,
    *,
    time_limit: float = 300.0,
    restarts: int = 8,
    seed: int = 0,
) -> OptimumResult:
    """Best coverage of K >= 2 poses whose overlap ratio lies in [low, high], with a proven bound
    (see the module docstring). ``table`` uint32[H * W * n_dirs, words] (n_dirs read off its
    shape), ``grid`` bool[H, W];
    ``unconstrained``: :func:`jaxlidar.optimum.certified.max_coverage` of the same map and K (its
    placement seeds the search and its bound caps this one); ``restarts`` more searches from
    uniformly random K-sets (NumPy generator ``seed``: the result is deterministic). ``coverage``
    is 0 and ``pose`` empty when no in-band placement was found."""
    table, grid, n_dirs = check_table(table, grid, k)
    check_int(k, "k", 2)
    source = source_of(table, grid)
    check_source("unconstrained", check_type(unconstrained, OptimumResult, "unconstrained").source, source)
    check_int(seed, "seed", 0)
    if len(unconstrained.pose) != k:
        raise ValueError(
            f"unconstrained must be max_coverage of this map for k = {k}, got a placement of "
            f"{len(unconstrained.pose)} poses"
        )
    check_real(low, "low", 0.0, 1.0)
    check_real(high, "high", low, 1.0)
    check_real(time_limit, "time_limit", 0.0, float("inf"), low_open=True, high_open=True)
    check_int(restarts, "restarts", 0)
    t0 = time.perf_counter()
    h, w = grid.shape
    n_free = int((~grid).sum())
    seeing = np.flatnonzero(table.any(axis=1))
    t = np_as_u64(table[seeing])
    index = {int(r): i for i, r in enumerate(seeing)}
    start_rows = [index[int(p)] for p in pose_index(unconstrained.pose, w, n_dirs, height=h) if int(p) in index]
    rng = np.random.default_rng(seed)
    starts = [start_rows, [index[int(r)] for r in lazy_greedy(table, k)[0] if int(r) in index]]
    starts += [rng.choice(len(t), k, replace=False) for _ in range(restarts if k >= 3 else 0)]  # K = 2 is exact below
    ub_cells = int(round(unconstrained.upper_bound * n_free))
    size = np.sort(np_popcount(t))[::-1]
    ub_cells = min(ub_cells, int(np.floor(size[:k].sum() / (1.0 + low))))
    best_rows, best = None, 0
    for s in starts:
        if len(set(int(r) for r in s)) != k or best == ub_cells:
            continue
        rows, cells, multi = band_swap_search(t, s, low, high)
        if in_band(cells, multi, low, high) and cells > best:
            best_rows, best = rows, cells
    status = "band-aware 1-swap search; bound: unconstrained bound and sizes / (1 + low)"
    if k == 2:
        rows, cells, bound, complete = band_pairs(t, low, high, known=best, time_limit=time_limit)
        if rows is not None:
            best_rows, best = rows, cells
        ub_cells = min(ub_cells, bound)
        status = "exhaustive in-band pairs" + ("" if complete else f" (stopped at the {time_limit:g} s limit)")
    ub_cells = max(ub_cells, best)
    if best_rows is None:
        return OptimumResult(
            pose=np.zeros((0, 3), np.int32),
            coverage=0.0,
            overlap=0.0,
            upper_bound=ub_cells / n_free,
            gap=1.0 if ub_cells else 0.0,
            proven_optimal=ub_cells == 0,
            seconds=time.perf_counter() - t0,
            status=status + "; no in-band placement found",
            source=source,
        )
    chosen = seeing[np.asarray(best_rows)]
    _, multi = _cover_and_multi(t, best_rows)
    return OptimumResult(
        pose=pose_of(np.sort(chosen), w, n_dirs, height=h),
        coverage=best / n_free,
        overlap=int(np_popcount(multi)) / best,
        upper_bound=ub_cells / n_free,
        gap=(ub_cells - best) / ub_cells,
        proven_optimal=best == ub_cells,
        seconds=time.perf_counter() - t0,
        status=status,
        source=source,
    )
