"""The Lagrangian bound of max coverage by column generation, where every pose's sets cannot sit
side by side (the streamed sets of :mod:`jaxlidar.visibility.los_sets`).

The bound is :mod:`jaxlidar.optimum.lagrangian`'s: for *any* multipliers lambda_c in [0, w_c], one
per cell,

    L(lambda) = sum_c (w_c - lambda_c) + sum over parts j of (the k_j largest sum_{c in p} lambda_c, p in part j)

is a proven upper bound, and its minimum is the LP relaxation's value. Subgradient steps reach it
slowly where every pose sees thousands of cells and each step is a pass over all of them. Here the
multipliers come from the LP itself, solved exactly (HiGHS, through SciPy) over a
*working set* of poses (the restricted master):

1. the working poses' cells are grouped by which working poses see them (two 64-bit random keys
   summed per cell, one per pose: cells with the same sums fall in one group; a collision only
   blurs the multipliers, never the bound, which is always evaluated cell by cell over every pose);
2. the master LP, max sum_g W_g y_g with y_g <= sum_{p sees g} x_p, y_g <= 1, x_p <= 1 and the
   budgets, is one row a group; its duals mu_g give each cell of group g the multiplier
   w_c mu_g / W_g, and a cell no working pose sees gets w_c (the master cannot cover it);
3. one pass over every pose gives every pose's value sum_c lambda_c (``values``) and with it
   L(lambda), rounded as in the descent (lambda a multiple of 1/1024: exact sums in float64);
4. the poses of largest value outside the working set (the ones the master undervalues most)
   join it, and the next round begins; the least bound is kept. Past ``keep`` working poses, a
   round first drops those of least value outside the last master's support (the poses its
   optimum uses), so each master stays small: its optimum stays feasible, so the masters' optima
   never fall, and a dropped pose may join again when its value rises. It drops only after the
   master has risen since its last drop, so the drops cannot cycle.

The master's own optimum is a lower bound on the LP relaxation (it is the LP over fewer poses),
so it also says how far *any* bound of this kind (Lagrangian or LP) can fall: the returned
``relaxation_at_least`` (unless two groups' keys collided, merging them: about 2^-128 a pair).
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
import scipy.sparse as sp
from scipy.optimize import linprog

from jaxlidar.optimum.lagrangian import SCALE, budget_parts, relaxed_value
from jaxlidar.validation import check_int, check_real

ADD = 400  # poses that join the working set a round
SUPPORT_X = 1e-7  # a master's x above this (HiGHS's feasibility tolerance) puts its pose in the support
KEEP = 800  # working poses kept from a round to the next (the master's support first)
RISE = 1e-3  # weight units the master must rise by, at least, between two drops
GROWTH = 2.5  # a round takes at most this many times the last one: the next starts only if that fits the time left
# what the master LP holds per pose-group nonzero: its column entry, y's identity, SciPy's matrices and
# HiGHS's copies (measured: about 180 bytes, the warehouse's 12 million nonzeros in 2.2 GB)
LP_BYTES_PER_NONZERO = 200


@dataclasses.dataclass(frozen=True)
class ColumnGenerationBound:
    """bound: the least L(lambda) over the rounds, floored (weight units); lam float64[G] its
    multipliers; relaxation_at_least: the last master's optimum (the LP relaxation, and so every
    Lagrangian bound, is at least this, up to HiGHS's tolerance); rounds run, and the working
    poses at the end; stop: why the rounds stopped, one of :data:`STOPS`; support int64[]: the
    poses the last master's optimum uses (x_p > :data:`SUPPORT_X`), by decreasing x_p (ties by
    pose; empty where no master was solved): a better placement than the caller's may lie
    among them, as the LP over them alone is the master's optimum."""

    bound: int
    lam: np.ndarray
    relaxation_at_least: float
    rounds: int
    working: int
    stop: str
    support: np.ndarray

    @property
    def converged(self) -> bool:
        """No pose outside the working set could raise the master: the bound is then the LP
        relaxation's value, up to the rounding of lambda."""
        return self.stop == "converged"


STOPS = {
    "converged": "converged",
    "optimal": "the bound reached the placement's value",
    "time": "the time limit",
    "share": "the rounds' share of the time (the working set's LP is a cell or more above the placement's value)",
    "memory": "the memory budget",
    "master": "HiGHS did not solve a master",
}


def column_generation_bound(
    values,
    cells_of,
    n_poses: int,
    weights,
    budgets,
    start_poses,
    start=None,
    time_limit: float = 60.0,
    add: int = ADD,
    max_bytes: int = 2**30,
    seed: int = 0,
    lower: int | None = None,
    open_limit: float | None = None,
    keep: int | None = KEEP,
) -> ColumnGenerationBound:
    """The rounds of the module docstring within ``time_limit`` seconds. ``values(lam)``
    float[P]: the sum of ``lam`` float64[G] over each pose's cells (exact for dyadic lam);
    ``cells_of(p)`` int[]: the cells pose p sees (only cells of weight > 0 count); ``weights``
    int[G] per cell; ``budgets`` [(bool[P] part, k)] as :func:`~jaxlidar.optimum.lagrangian.descend`;
    ``start_poses`` the first working set (say, the placements found); ``start`` float[G] the
    first multipliers (default ``weights``), evaluated before any master; ``add`` poses join a
    round; ``max_bytes`` bounds the working set's cell lists and the master LP (no pose joins past
    it); ``seed`` draws the grouping keys; ``lower``: a known placement's value (the rounds stop
    once the bound reaches it: proven optimal); ``open_limit``: seconds (ignored without ``lower``,
    and at or past ``time_limit``): once a master's optimum passes ``lower`` by a cell or more, no
    round starts that would end past it (by the same GROWTH rule as ``time_limit``) and the
    master's solver is held to it. The LP relaxation is then above the placement's value, so no
    bound of this kind can prove it optimal, and the caller may spend the rest on a cheaper descent
    from these multipliers (observed on the benchmark sites: each round's master takes longer
    and gains less, each step of the descent costs one pass). ``keep``: the working poses kept
    from a round to the next (the module docstring; None: all, the working set only grows)."""
    w = np.asarray(weights, np.float64)
    g_cells = len(w)
    if w.ndim != 1 or not np.all(np.isfinite(w)) or np.any(w < 0) or np.any(w != np.floor(w)):
        raise ValueError(f"weights must be non-negative whole numbers, one per cell, got shape {w.shape}")
    n_poses = check_int(n_poses, "n_poses", 1)
    parts, free = budget_parts(budgets, n_poses)
    time_limit = check_real(time_limit, "time_limit", 0.0, math.inf, low_open=True, high_open=True)
    if open_limit is not None:
        open_limit = check_real(open_limit, "open_limit", 0.0, math.inf, low_open=True, high_open=True)
        if lower is None or open_limit >= time_limit:
            open_limit = None  # no placement to be above, or no earlier limit: it changes nothing
    add, max_bytes = check_int(add, "add", 1), check_int(max_bytes, "max_bytes", 1)
    keep = None if keep is None else check_int(keep, "keep", 1)
    working = np.unique(np.asarray(start_poses, np.int64).reshape(-1))
    if working.size and (working[0] < 0 or working[-1] >= n_poses):
        raise ValueError(f"start_poses must be pose indices in [0, {n_poses - 1}]")
    if start is not None and (np.shape(start) != (g_cells,) or not np.all(np.isfinite(start))):
        raise ValueError(f"start must be {g_cells} finite numbers, got shape {np.shape(start)}")
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    lam = np.round(np.clip(w if start is None else np.asarray(start, np.float64), 0.0, w) * SCALE) / SCALE
    value = values(lam)
    best, best_lam = math.floor(relaxed_value(lam, value, w, parts, free)[0]), lam
    cells, master, rounds, stop, support = {}, 0.0, 0, "optimal", np.zeros(0, np.int64)
    dropped_at = -math.inf  # the master's optimum at the last drop
    last = one_pass = time.perf_counter() - t0  # a round costs a master and a pass
    while lower is None or best > lower:
        r0 = time.perf_counter()
        # a cell above, less a margin for the solver's tolerance (it only decides the time, never the bound)
        share = open_limit is not None and master >= lower + 1 - 1e-3
        limit = open_limit if share else time_limit
        if r0 - t0 + GROWTH * last > limit:
            stop = "share" if share and r0 - t0 + GROWTH * last <= time_limit else "time"
            break
        # drop only once the master has risen since the last drop: a pose dropped may rejoin and
        # be dropped again without end where the masters stall (degenerate duals). Each drop needs
        # the master RISE (or a relative 1e-6, above HiGHS's tolerance) above the last drop's, and
        # the masters are bounded by the LP, so the drops end and the rounds converge as without them
        if keep is not None and rounds and len(working) > keep and master > dropped_at + max(RISE, 1e-6 * abs(master)):
            working, dropped_at = _kept(working, support, value, keep, cells), master
        before = len(working)
        working, held = _join(working, value, add, cells, cells_of, max_bytes, n_poses)
        if not len(working) or (rounds and len(working) == before):  # no room for a pose, or for another
            stop = "memory"
            break
        mu, x, groups, master_value, status = _master(
            working, cells, w, budgets, rng, limit - (time.perf_counter() - t0) - one_pass, max_bytes - held
        )
        if status != 0:  # the master would outgrow the memory, or HiGHS ran out of time: the bound so far stands
            stop = {-1: "memory", 1: "share" if share else "time"}.get(status, "master")  # 1: HiGHS's time limit
            break
        master = master_value
        used = x > SUPPORT_X  # by decreasing x (the first are the ones the LP leans on most), ties by pose
        support = working[used][np.lexsort((working[used], -x[used]))]
        lam = w.copy()  # a cell no working pose sees: the master cannot cover it
        seen = groups >= 0
        group_w = np.bincount(groups[seen], weights=w[seen])
        mu = np.nan_to_num(mu, nan=1.0, posinf=1.0, neginf=0.0)  # insurance only: any lambda in [0, w] bounds
        lam[seen] = w[seen] * np.clip(mu[groups[seen]] / np.maximum(group_w[groups[seen]], 1.0), 0.0, 1.0)
        lam = np.round(lam * SCALE) / SCALE
        value = values(lam)
        bound = math.floor(relaxed_value(lam, value, w, parts, free)[0])
        if bound < best:
            best, best_lam = bound, lam
        rounds += 1
        last = time.perf_counter() - r0
        outside = np.ones(n_poses, bool)
        outside[working] = False
        if lower is not None and best <= lower:
            break  # proven optimal ("optimal"), whether or not the master has converged too
        if not _raises_master(value, outside, parts, free):
            stop = "converged"
            break
    return ColumnGenerationBound(
        bound=int(best),
        lam=best_lam,
        relaxation_at_least=float(master),
        rounds=rounds,
        working=len(working),
        stop=stop,
        support=support,
    )


def _kept(working, support, value, keep, cells):
    """The working poses kept for the next master: the last master's support (its optimum stays
    feasible, so the next master's is at least as high) and, up to ``keep`` in all, the others of
    largest value; the cell lists of the dropped ones are freed."""
    rest = np.setdiff1d(working, support)
    rest = rest[np.argsort(-value[rest], kind="stable")[: max(keep - len(support), 0)]]
    kept = np.union1d(support, rest)
    for p in np.setdiff1d(working, kept):
        cells.pop(int(p), None)
    return kept


def _join(working, value, add, cells, cells_of, max_bytes, n_poses):
    """The working set with the ``add`` poses of largest ``value`` outside it, as far as the
    working poses' cell lists ``cells`` (filled in here, 4 bytes a cell) fit a quarter of
    ``max_bytes``; (working, bytes the lists hold)."""
    for p in (int(q) for q in working):
        if p not in cells:
            cells[p] = np.asarray(cells_of(p), np.int32)
    held = 4 * sum(len(c) for c in cells.values())
    outside = np.ones(n_poses, bool)
    outside[working] = False
    idx = np.flatnonzero(outside)
    joined = []
    for p in (int(q) for q in idx[np.argsort(-value[idx], kind="stable")[:add]]):
        c = np.asarray(cells_of(p), np.int32)
        if held + 4 * len(c) > max_bytes // 4:  # the lists take at most a quarter; the master the rest
            break
        cells[p], held = c, held + 4 * len(c)
        joined.append(p)
    return np.union1d(working, np.asarray(joined, np.int64)), held


def _master(working, cells, w, budgets, rng, time_left, max_bytes):
    """(duals mu float[groups], its optimal x float[working] (None where it was not solved),
    group of every cell int[G] (-1: no working pose sees it), the master's optimum, status: 0
    optimal, -1 the master's nonzeros would take more than ``max_bytes``, else HiGHS's) of the
    restricted master over ``working``."""
    n_cells = len(w)
    keys = rng.integers(1, 2**63, (2, len(working)), dtype=np.uint64)
    h1, h2 = np.zeros(n_cells, np.uint64), np.zeros(n_cells, np.uint64)
    for j, p in enumerate(working):
        c = cells[int(p)]
        h1[c] += keys[0, j]  # a pose lists each cell once: no repeated index in one add
        h2[c] += keys[1, j]
    seen = ((h1 != 0) | (h2 != 0)) & (w > 0)
    groups = np.full(n_cells, -1, np.int64)
    at = np.flatnonzero(seen)
    if not len(at):
        return np.zeros(0), np.zeros(len(working)), groups, 0.0, 0
    _, gid = np.unique(np.stack([h1[at], h2[at]], axis=1), axis=0, return_inverse=True)
    groups[at] = gid.reshape(-1)
    n_groups = int(groups.max()) + 1
    weight = np.bincount(groups[at], weights=w[at], minlength=n_groups)
    rows, cols = [], []
    for j, p in enumerate(working):
        g = np.unique(groups[cells[int(p)]])
        g = g[g >= 0]
        rows.append(g)
        cols.append(np.full(len(g), j, np.int64))
    nnz = sum(len(r) for r in rows)
    if nnz * LP_BYTES_PER_NONZERO > max_bytes:
        return np.zeros(n_groups), None, groups, 0.0, -1
    seen_by = sp.csr_matrix(
        (np.ones(nnz), (np.concatenate(rows), np.concatenate(cols))), shape=(n_groups, len(working))
    )
    # variables: x (working poses) then y (groups); rows: y_g - sum_p a_gp x_p <= 0, then one per budget
    budget_rows = [sp.csr_matrix(np.asarray(part, bool)[working].astype(np.float64)[None]) for part, _ in budgets]
    a_ub = sp.vstack(
        [sp.hstack([-seen_by, sp.eye(n_groups)])]
        + [sp.hstack([row, sp.csr_matrix((1, n_groups))]) for row in budget_rows]
    ).tocsr()
    b_ub = np.concatenate([np.zeros(n_groups), [float(k) for _, k in budgets]])
    c = np.concatenate([np.zeros(len(working)), -weight])
    res = linprog(
        c, A_ub=a_ub, b_ub=b_ub, bounds=(0.0, 1.0), method="highs", options={"time_limit": max(time_left, 1.0)}
    )
    if res.status != 0:
        return np.zeros(n_groups), None, groups, 0.0, res.status
    return -res.ineqlin.marginals[:n_groups], res.x[: len(working)], groups, float(-res.fun), 0


def _raises_master(value, outside, parts, free) -> bool:
    """Could a pose outside the working set raise the master? Only one whose value passes the
    least value picked in its part (where its part is not all picked) or any free one outside."""
    if free.size and outside[free].any():
        return True
    for idx, k in parts:
        if k == 0 or not outside[idx].any():
            continue
        inside = idx[~outside[idx]]
        if len(inside) < k:
            return True
        kth = np.partition(value[inside], len(inside) - k)[len(inside) - k]
        if value[idx[outside[idx]]].max() > kth:
            return True
    return False
