"""How good is good: the best K-pose coverage of a map (Eq. 2) with a proven upper bound.

:func:`max_coverage` works on a :class:`~jaxlidar.agents.cover_instance.CoverInstance` (the
exactly reduced problem) and certifies what it returns instead of trusting a solver:

* K = 1: exhaustive argmax over every pose. Exact.
* K = 2: exhaustive over all pairs of kept poses (19,603 kept poses on the 4-obstacle map is 192
  million pairs), skipping pairs whose sizes alone cannot beat the best pair so far. Exact.
* K >= 3: first the best of lazy greedy + 1-swap and, for each of the ``extend_top`` best pairs, a
  greedy extension to K poses followed by 1-swap.
* K = 3, unless that already covers every free cell: the pair-table branch and bound of
  :mod:`jaxlidar.agents.exact_triples`, seeded with that coverage. Exact when it finishes within
  ``time_limit``, else a proven bound.
* K >= 4: the bound is the trivial one (every free cell), tightened by the HiGHS MILP
  (``scipy.optimize.milp``) when the instance has at most ``milp_max_nonzeros`` nonzeros. On the
  paper maps the instances are too large for HiGHS (it does not finish presolve within its time
  limit), and the LP relaxation is no help there: for K = 3 it already reaches every free cell.

Coverage is always recomputed from the table by popcount; bounds are in whole cells (every
placement covers a whole number of cells), so ``gap = (ub - best) / ub`` and gap 0 proves optimality.
"""

from __future__ import annotations

import dataclasses
import time

import jax
import jax.numpy as jnp
import numpy as np
import scipy.optimize as so
import scipy.sparse as sp

from jaxlidar.agents.cover_instance import CoverInstance
from jaxlidar.agents.exact_triples import best_triple
from jaxlidar.agents.greedy_swap import lazy_greedy, swap_search
from jaxlidar.bits import np_as_u64, np_popcount, np_unpack_bits, popcount
from jaxlidar.validation import check_int, check_real


@dataclasses.dataclass(frozen=True)
class OptimumResult:
    """pose int32[K, 3] the best placement found; coverage, overlap its exact C and O (Eq. 4);
    upper_bound a proven bound on C over all placements (band variant: over in-band placements);
    gap (upper_bound - coverage) / upper_bound; proven_optimal gap == 0; seconds wall time of the
    solve (the reduction excluded); status HiGHS's message (or 'exhaustive')."""

    pose: np.ndarray
    coverage: float
    overlap: float
    upper_bound: float
    gap: float
    proven_optimal: bool
    seconds: float
    status: str


def pose_of(index: np.ndarray, width: int, n_dirs: int) -> np.ndarray:
    """int32[..., 3] (r, c, d) of table rows (inverse of :func:`jaxlidar.visibility.pose_index`)."""
    index = np.asarray(index, np.int64)
    cell, d = index // n_dirs, index % n_dirs
    return np.stack([cell // width, cell % width, d], axis=-1).astype(np.int32)


def placement_counts(table: np.ndarray, rows, n_cells: int) -> np.ndarray:
    """int[n_cells]: how many of the poses ``rows`` see each cell (repeats count twice)."""
    return np_unpack_bits(np.asarray(table)[np.asarray(rows, np.int64)], n_cells).sum(axis=0)


def _coverage_overlap(table, rows, n_cells, n_free) -> tuple[int, float, float]:
    counts = placement_counts(table, rows, n_cells)
    covered, multi = int((counts >= 1).sum()), int((counts >= 2).sum())
    return covered, covered / n_free, (multi / covered if covered else 0.0)


def _check(table, grid, k):
    check_int(k, "k", 1)
    table = np.asarray(table, np.uint32)
    if table.ndim != 2:
        raise ValueError(f"table must be 2-D (n_poses, words), got shape {table.shape}")
    if k > table.shape[0]:
        raise ValueError(f"k must be in [1, {table.shape[0]}] (the number of poses), got {k}")
    return table, np.asarray(grid)


def _result(table, grid, n_dirs, rows, ub_cells, n_free, seconds, status) -> OptimumResult:
    h, w = grid.shape
    covered, c, o = _coverage_overlap(table, rows, h * w, n_free)
    ub_cells = min(ub_cells, n_free)
    if ub_cells < covered:  # a solver bound below a verified placement: a bug, not a result
        raise RuntimeError(f"upper bound {ub_cells} cells is below the placement found ({covered} cells)")
    return OptimumResult(
        pose=pose_of(np.sort(np.asarray(rows)), w, n_dirs), coverage=c, overlap=o, upper_bound=ub_cells / n_free,
        gap=(ub_cells - covered) / ub_cells if ub_cells else 0.0, proven_optimal=covered == ub_cells,
        seconds=seconds, status=status,
    )


@jax.jit
def _extend(table: jax.Array, covered: jax.Array) -> jax.Array:
    """One greedy step: the row with the largest gain over ``covered`` (lowest row on ties)."""
    return jnp.argmax(popcount(table & ~covered[None]))


def _greedy_completion(table: np.ndarray, table_dev: jax.Array, rows: list, k: int) -> list:
    """``rows`` extended greedily to k poses (``table_dev``: the same table, already on the device)."""
    covered = np.bitwise_or.reduce(table[rows], axis=0)
    rows = list(rows)
    while len(rows) < k:
        nxt = int(_extend(table_dev, jnp.asarray(covered)))
        rows.append(nxt)
        covered |= table[nxt]
    return rows


def _milp_bound(instance: CoverInstance, k: int, time_limit: float):
    """(proven bound in cells, incumbent kept-pose indices or None, HiGHS message)."""
    a = instance.incidence.astype(np.float64)  # (G, P)
    g, p = a.shape
    cover = sp.hstack([-a, sp.identity(g, format="csr")], format="csr")  # y_g - sum_p x_p <= 0
    budget = sp.csr_matrix(np.concatenate([np.ones(p), np.zeros(g)])[None])
    res = so.milp(
        c=np.concatenate([np.zeros(p), -instance.weights.astype(np.float64)]),
        constraints=[so.LinearConstraint(cover, -np.inf, 0.0), so.LinearConstraint(budget, 0, k)],
        integrality=np.concatenate([np.ones(p), np.zeros(g)]),
        bounds=so.Bounds(0.0, 1.0),
        options=dict(time_limit=float(time_limit), mip_rel_gap=0.0),
    )
    bound = getattr(res, "mip_dual_bound", None)
    cells = instance.n_free if bound is None or not np.isfinite(bound) else int(np.floor(-bound + 1e-4))
    chosen = None if res.x is None else np.flatnonzero(res.x[:p] > 0.5)
    return cells, chosen, res.message


def best_pairs(table, instance: CoverInstance) -> tuple[np.ndarray, np.ndarray]:
    """Exhaustive pairs over the kept poses, pruned by size: (cells int64[P], partner int64[P]).

    Poses are taken largest first; pose i is paired with every later (smaller or equal) pose j
    for which |S_i| + |S_j| beats the best pair found so far (no other j can: a union is at most
    the sum), and the scan stops once 2 |S_i| cannot. cells[i] is the best |S_i | S_j| over the
    pairs tried for i (-1 if none) and partner[i] that j, so max(cells) is the exact pair optimum.
    """
    t = np_as_u64(np.asarray(table, np.uint32)[instance.poses])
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
    return cells, partner


def max_coverage(table, grid, k: int, instance: CoverInstance, n_dirs: int = 24, extend_top: int = 32,
                 milp_max_nonzeros: int = 2_000_000, time_limit: float = 300.0, pairs=None,
                 triple_max_poses: int = 25_000) -> OptimumResult:
    """Best coverage of K poses with a proven bound (see the module docstring). ``table``
    uint32[H * W * n_dirs, words], ``grid`` bool[H, W]; ``instance`` from
    :func:`~jaxlidar.agents.cover_instance.reduce_instance` on the same map; ``extend_top`` best
    pairs extended (0: none); ``time_limit`` seconds for the K = 3 branch and bound, or for HiGHS
    (K >= 4, small instances only);
    ``pairs``: :func:`best_pairs` of this map if already computed (it does not depend on K);
    ``triple_max_poses``: the most kept poses the K = 3 branch and bound takes on (its pair
    tables take 6 P^2 bytes: 3.75 GB at 25,000); beyond it K = 3 falls back to the K >= 4 path."""
    table, grid = _check(table, grid, k)
    check_int(extend_top, "extend_top", 0)
    check_int(milp_max_nonzeros, "milp_max_nonzeros", 0)
    check_int(triple_max_poses, "triple_max_poses", 0)
    check_real(time_limit, "time_limit", 0.0, float("inf"), low_open=True, high_open=True)
    n_free, n_cells = instance.n_free, grid.size
    t0 = time.perf_counter()
    if k == 1:
        gains = np_popcount(table)
        row = int(np.argmax(gains))
        return _result(table, grid, n_dirs, [row], int(gains[row]), n_free, time.perf_counter() - t0, "exhaustive")

    def covered(rows):
        return _coverage_overlap(table, rows, n_cells, n_free)[0]

    if k == 2:
        pair_cov, partner = pairs if pairs is not None else best_pairs(table, instance)
        i = int(np.argmax(pair_cov))
        rows = instance.poses[[i, partner[i]]]
        return _result(table, grid, n_dirs, rows, int(pair_cov[i]), n_free, time.perf_counter() - t0, "exhaustive pairs")
    table_dev = jnp.asarray(table)  # once, not once per extension
    greedy_rows, _, _ = lazy_greedy(table, k)
    candidates = [np.asarray(swap_search(table, greedy_rows).rows)]
    if extend_top and covered(candidates[0]) < n_free:
        pair_cov, partner = pairs if pairs is not None else best_pairs(table, instance)
        for i in np.argsort(-pair_cov, kind="stable")[:extend_top]:
            start = _greedy_completion(table, table_dev, [int(instance.poses[i]), int(instance.poses[partner[i]])], k)
            candidates.append(np.asarray(swap_search(table, start).rows))
            if covered(candidates[-1]) == n_free:  # every free cell is covered: nothing left to find
                break
    best_cells = max(covered(c) for c in candidates)
    bound, status = n_free, f"heuristic; trivial bound (instance has {instance.incidence.nnz:,} nonzeros > {milp_max_nonzeros:,})"
    if best_cells == n_free:
        bound, status = n_free, "heuristic covers every free cell"
    elif k == 3 and 3 <= len(instance.poses) <= triple_max_poses:
        res = best_triple(table[instance.poses], known=best_cells, time_limit=time_limit)
        if res.rows is not None:
            candidates.append(instance.poses[res.rows])
        how = "finished" if res.complete else f"stopped at the {time_limit:g} s limit"
        bound, status = res.bound, (f"exact triples ({how}; {res.pairs_scored:,} pairs scored, "
                                    f"{res.triples_counted:,} triples counted)")
    elif instance.incidence.nnz <= milp_max_nonzeros:
        bound, chosen, status = _milp_bound(instance, k, time_limit)
        if chosen is not None and 0 < len(chosen) <= k:
            candidates.append(np.asarray(_greedy_completion(table, table_dev, list(instance.poses[chosen]), k)))
    best = max(candidates, key=covered)
    return _result(table, grid, n_dirs, best, bound, n_free, time.perf_counter() - t0, status)
