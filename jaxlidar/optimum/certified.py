"""The certified solver: the best K-pose coverage of a map (Eq. 2) with a proven upper bound.

:func:`max_coverage` works on a :class:`~jaxlidar.optimum.instance.CoverInstance` (the
exactly reduced problem) and certifies what it returns instead of trusting a solver:

* K = 1: exhaustive argmax over every pose. Exact.
* K = 2: exhaustive over all pairs of kept poses (19,603 kept poses on the 4-obstacle map is 192
  million pairs), skipping pairs whose sizes alone cannot beat the best pair so far. Exact.
* K >= 3: first the best of lazy greedy + 1-swap and, for each of the ``extend_top`` best pairs, a
  greedy extension to K poses followed by 1-swap.
* K = 3, unless that already covers every free cell: the pair-table branch and bound of
  :mod:`jaxlidar.optimum.triples`, seeded with that coverage. Exact when it finishes within
  ``time_limit``, else a proven bound.
* K >= 4: the bound is the trivial one (every free cell), tightened by the HiGHS MILP
  (``scipy.optimize.milp``) when the instance has at most ``milp_max_nonzeros`` nonzeros. On the
  paper maps the instances are too large for HiGHS (it does not finish presolve within its time
  limit), and the LP relaxation is no help there: for K = 3 it already reaches every free cell.

Coverage is always recomputed from the table by popcount; bounds are in whole cells (every
placement covers a whole number of cells), so ``gap = (ub - best) / ub`` and gap 0 proves optimality.
The placement always has K distinct poses on free cells (when the instance keeps fewer than K
poses, the others are filled in: they cannot lower coverage).
"""

from __future__ import annotations

import dataclasses
import time

import jax
import numpy as np
import scipy.optimize as so
import scipy.sparse as sp

from jaxlidar.optimum.heuristics import GreedySwap, greedy_completion, greedy_then_swap, swap_search
from jaxlidar.optimum.instance import CoverInstance
from jaxlidar.optimum.table import (
    check_source,
    check_table,
    coverage_overlap,
    covered_cells,
    digest,
    distinct_rows,
    source_of,
    source_of_digests,
)
from jaxlidar.optimum.triples import best_triple
from jaxlidar.validation import check_int, check_real, check_type
from jaxlidar.visibility import pose_of, table_n_dirs
from jaxlidar.visibility.bits import np_as_u64, np_popcount


@dataclasses.dataclass(frozen=True)
class OptimumResult:
    """pose int32[K, 3] the best placement found; coverage, overlap its exact C and O (Eq. 4);
    upper_bound a proven bound on C over all placements (band variant: over in-band placements);
    gap (upper_bound - coverage) / upper_bound; proven_optimal gap == 0; seconds wall time of the
    solve (the reduction excluded); status how the bound was obtained (or HiGHS's message);
    source the digest of the table and grid solved (:func:`~jaxlidar.optimum.table.source_of`)."""

    pose: np.ndarray
    coverage: float
    overlap: float
    upper_bound: float
    gap: float
    proven_optimal: bool
    seconds: float
    status: str
    source: str


def placement_result(table, grid, rows, ub_cells, n_free, seconds, status, source) -> OptimumResult:
    """The :class:`OptimumResult` of placement ``rows`` (table rows; repeats dropped and the rest
    filled up to K distinct poses) against a bound of ``ub_cells`` cells, its coverage recounted."""
    h, w = grid.shape
    n_dirs = table_n_dirs(table, grid.shape)
    rows = distinct_rows(table, rows, len(rows))
    covered, c, o = coverage_overlap(table, rows, h * w, n_free)
    ub_cells = min(ub_cells, n_free)
    if ub_cells < covered:  # a solver bound below a verified placement: a bug, not a result
        raise RuntimeError(f"upper bound {ub_cells} cells is below the placement found ({covered} cells)")
    return OptimumResult(
        pose=pose_of(np.sort(rows), w, n_dirs, height=h),
        coverage=c,
        overlap=o,
        upper_bound=ub_cells / n_free,
        gap=(ub_cells - covered) / ub_cells if ub_cells else 0.0,
        proven_optimal=covered == ub_cells,
        seconds=seconds,
        status=status,
        source=source,
    )


def _milp_bound(instance: CoverInstance, k: int, time_limit: float):
    """(proven bound in cells, incumbent kept-pose indices or None, HiGHS message)."""
    return milp_upper_bound(
        instance.incidence, instance.weights, [(np.ones(instance.incidence.shape[1], bool), k)], time_limit
    )


def milp_upper_bound(incidence, weights, budgets, time_limit: float):
    """HiGHS on max sum_g w_g y_g subject to y_g <= sum_p a_gp x_p, one budget sum_{p in part} x_p
    <= k per (part bool[P], k) in ``budgets``, x binary and y in [0, 1]: (a proven bound in
    weight units, the best x found as pose indices or None, HiGHS's message). ``incidence``: CSR
    (G, P) of a_gp; ``weights`` int[G]. Without a finite dual bound the bound is sum(weights)."""
    a = incidence.astype(np.float64)  # (G, P)
    g, p = a.shape
    cover = sp.hstack([-a, sp.identity(g, format="csr")], format="csr")  # y_g - sum_p x_p <= 0
    parts = np.stack([np.concatenate([np.asarray(part, np.float64), np.zeros(g)]) for part, _ in budgets])
    res = so.milp(
        c=np.concatenate([np.zeros(p), -np.asarray(weights, np.float64)]),
        constraints=[
            so.LinearConstraint(cover, -np.inf, 0.0),
            so.LinearConstraint(sp.csr_matrix(parts), 0, np.array([k for _, k in budgets], np.float64)),
        ],
        integrality=np.concatenate([np.ones(p), np.zeros(g)]),
        bounds=so.Bounds(0.0, 1.0),
        options=dict(time_limit=float(time_limit), mip_rel_gap=0.0),
    )
    bound = getattr(res, "mip_dual_bound", None)
    total = int(np.sum(weights))
    cells = total if bound is None or not np.isfinite(bound) else int(np.floor(-bound + 1e-4))
    chosen = None if res.x is None else np.flatnonzero(res.x[:p] > 0.5)
    return cells, chosen, res.message


@dataclasses.dataclass(frozen=True)
class BestPairs:
    """The exhaustive pair scan of one reduced instance (see :func:`best_pairs`): cells int64[P],
    partner int64[P], and the instance's source (the table and grid it came from)."""

    cells: np.ndarray
    partner: np.ndarray
    source: str


def best_pairs(table, grid, instance: CoverInstance) -> BestPairs:
    """Exhaustive pairs over the kept poses, pruned by size: cells int64[P], partner int64[P].

    Poses are taken largest first; pose i is paired with every later (smaller or equal) pose j
    for which |S_i| + |S_j| beats the best pair found so far (no other j can: a union is at most
    the sum), and the scan stops once 2 |S_i| cannot. cells[i] is the best |S_i | S_j| over the
    pairs tried for i (-1 if none) and partner[i] that j, so max(cells) is the exact pair optimum
    (with one kept pose nothing is tried: that pose alone is the optimum, see :func:`max_coverage`).
    """
    table, grid, _ = check_table(table, grid)
    check_source("instance", check_type(instance, CoverInstance, "instance").source, source_of(table, grid))
    t = np_as_u64(table[instance.poses])
    size = np_popcount(t)
    order = np.argsort(-size, kind="stable")
    t, size = t[order], size[order]
    cells, partner = np.full(len(t), -1, np.int64), np.full(len(t), -1, np.int64)
    best = int(size[0]) if len(t) else 0  # a pose with itself: a valid (if poor) pair
    for i in range(len(t) - 1):
        if 2 * size[i] <= best:
            break
        stop = i + 1 + int(np.searchsorted(-size[i + 1 :], best - size[i], side="left"))  # size[j] > best - size[i]
        if stop <= i + 1:
            continue
        union = np_popcount(t[i] | t[i + 1 : stop])
        j = int(np.argmax(union))
        cells[order[i]], partner[order[i]] = union[j], order[i + 1 + j]
        best = max(best, int(union[j]))
    return BestPairs(cells=cells, partner=partner, source=instance.source)


def max_coverage(
    table,
    grid,
    k: int,
    instance: CoverInstance,
    *,
    extend_top: int = 32,
    milp_max_nonzeros: int = 2_000_000,
    time_limit: float = 300.0,
    pairs=None,
    triple_max_poses: int = 25_000,
    heuristic: GreedySwap | None = None,
    table_dev=None,
) -> OptimumResult:
    """Best coverage of K poses with a proven bound (see the module docstring). ``table``
    uint32[H * W * n_dirs, words] (n_dirs read off its shape), ``grid`` bool[H, W]; ``instance``
    from :func:`~jaxlidar.optimum.instance.reduce_instance` on the same map; ``extend_top`` best
    pairs extended (0: none); ``time_limit`` seconds for the K = 3 branch and bound, or for HiGHS
    (K >= 4, small instances only); ``pairs``: :func:`best_pairs` of this map if already computed
    (it does not depend on K); ``triple_max_poses``: the most kept poses the K = 3 branch and bound
    takes on (its pair table takes 2 P^2 bytes: 1.25 GB at 25,000); beyond it K = 3 falls back to
    the K >= 4 path; ``heuristic``: :func:`~jaxlidar.optimum.heuristics.greedy_then_swap` of this
    map and K if already computed; ``table_dev``: the table already on the device. ``instance``,
    ``pairs`` and ``heuristic`` must come from this table and grid (their recorded digests are
    checked: a bound from another map would certify nothing)."""
    table, grid, _ = check_table(table, grid, k)
    source = source_of(table, grid)
    check_source("instance", check_type(instance, CoverInstance, "instance").source, source)
    if pairs is not None:
        check_source("pairs", check_type(pairs, BestPairs, "pairs").source, source)
    if heuristic is not None:
        check_type(heuristic, GreedySwap, "heuristic")
        if len(heuristic.greedy_rows) != k:
            raise ValueError(
                f"heuristic must be greedy_then_swap for k = {k}, got one for k = {len(heuristic.greedy_rows)}"
            )
        check_source("heuristic", source_of_digests(heuristic.table, digest(grid)), source)
    check_int(extend_top, "extend_top", 0)
    check_int(milp_max_nonzeros, "milp_max_nonzeros", 0)
    check_int(triple_max_poses, "triple_max_poses", 0)
    check_real(time_limit, "time_limit", 0.0, float("inf"), low_open=True, high_open=True)
    n_free = instance.n_free
    t0 = time.perf_counter()

    def done(rows, bound, status):
        return placement_result(table, grid, rows, bound, n_free, time.perf_counter() - t0, status, source)

    if k == 1:
        gains = np_popcount(table)
        row = int(np.argmax(gains))
        return done([row], int(gains[row]), "exhaustive")
    if k == 2:
        if len(instance.poses) == 1:  # every pose is a duplicate of, or dominated by, this one
            return done(list(instance.poses) * 2, covered_cells(table, instance.poses), "one kept pose")
        pairs = pairs if pairs is not None else best_pairs(table, grid, instance)
        i = int(np.argmax(pairs.cells))
        return done(instance.poses[[i, pairs.partner[i]]], int(pairs.cells[i]), "exhaustive pairs")

    if table_dev is not None and tuple(table_dev.shape) != table.shape:
        raise ValueError(
            f"table_dev must be this table on the device, shape {table.shape}, got {tuple(table_dev.shape)}"
        )
    table_dev = jax.device_put(table) if table_dev is None else table_dev  # once, not once per search
    heuristic = heuristic if heuristic is not None else greedy_then_swap(table, k, table_dev)
    candidates = [np.asarray(heuristic.swap.rows)]
    if extend_top and covered_cells(table, candidates[0]) < n_free:
        pairs = pairs if pairs is not None else best_pairs(table, grid, instance)
        for i in np.argsort(-pairs.cells, kind="stable")[:extend_top]:
            start = greedy_completion(
                table, [int(instance.poses[i]), int(instance.poses[pairs.partner[i]])], k, table_dev
            )
            candidates.append(np.asarray(swap_search(table_dev, start).rows))
            if covered_cells(table, candidates[-1]) == n_free:  # every free cell is covered: nothing left to find
                break
    scores = [covered_cells(table, c) for c in candidates]
    best_cells = max(scores)
    bound, status = (
        n_free,
        f"heuristic; trivial bound (instance has {instance.incidence.nnz:,} nonzeros > {milp_max_nonzeros:,})",
    )
    if best_cells == n_free:
        bound, status = n_free, "heuristic covers every free cell"
    elif k == 3 and 3 <= len(instance.poses) <= triple_max_poses:
        res = best_triple(table[instance.poses], known=best_cells, time_limit=time_limit)
        if res.rows is not None:
            candidates.append(instance.poses[res.rows])
            scores.append(res.cells)
        how = "finished" if res.complete else f"stopped at the {time_limit:g} s limit"
        bound, status = (
            res.bound,
            (f"exact triples ({how}; {res.pairs_scored:,} pairs scored, {res.triples_counted:,} triples counted)"),
        )
    elif instance.incidence.nnz <= milp_max_nonzeros:
        bound, chosen, status = _milp_bound(instance, k, time_limit)
        if chosen is not None and 0 < len(chosen) <= k:
            candidates.append(np.asarray(greedy_completion(table, list(instance.poses[chosen]), k, table_dev)))
            scores.append(covered_cells(table, candidates[-1]))
    return done(candidates[int(np.argmax(scores))], bound, status)  # the first of the best, as max() took
