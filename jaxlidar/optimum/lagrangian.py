"""A proven bound on max coverage with a budget per part, for instances too large for the MILP.

The problem: max sum_g w_g y_g over y_g <= sum_p a_gp x_p, y_g <= 1, x binary with at most k_j
poses from part j. Relaxing the coverage constraints with multipliers lambda_g >= 0 gives, for
*every* such lambda, the upper bound

    L(lambda) = sum_g max(0, w_g - lambda_g) + sum_j (the k_j largest sum_g lambda_g a_gp, p in part j)

(the y-part and the x-part separate; the x-part with budgets alone is a top-k per part). Its
minimum over lambda is the LP relaxation's value (LP duality). Two choices of lambda are familiar:
lambda = w gives the sum of the K largest sets, and lambda_g = the weight of group g that a
placement A leaves uncovered gives the submodular bound f(A) + sum of the top marginal gains. We
start from the latter and descend by subgradient steps (Polyak's step towards a level: the
placement's value, or a higher figure known to lie below the LP's, such as a restricted master's
optimum), keeping the least bound seen. Every bound is evaluated exactly: lambda is rounded to a
multiple of 1/1024, so every sum is of dyadic rationals that float64 holds without rounding.
"""

from __future__ import annotations

import math
import time

import numpy as np
import scipy.sparse as sp

from jaxlidar.validation import check_int, check_real

SCALE = 1024.0  # lambda is a multiple of 1 / SCALE: the bound's sums are exact in float64


def lagrangian_bound(
    incidence, weights, budgets, lower: int, start=None, iterations: int = 400, time_limit: float = 10.0
) -> tuple[int, int]:
    """(a proven upper bound in weight units, the iterations run). ``incidence``: CSR bool (G, P)
    of a_gp; ``weights``: int[G]; ``budgets``: [(bool[P] part, k)] (a pose in no part is
    unconstrained, as in :func:`~jaxlidar.optimum.certified.milp_upper_bound`; in several, it
    counts in each); ``lower``: the value of a known placement (the target of the step, and a
    stop: the bound cannot go below it); ``start``: float[G] first multipliers, clipped to
    [0, w_g] (default ``weights``: the K-largest-sets bound)."""
    at = sp.csr_matrix(incidence, dtype=np.float64).T.tocsr()  # (P, G): a pose's row is the groups it sees
    return descend(
        lambda lam: at @ lam,
        lambda picked: np.asarray(at[picked].sum(axis=0)).ravel(),
        at.shape,
        weights,
        budgets,
        lower,
        start,
        iterations,
        time_limit,
    )


def descend(
    values,
    seen_by,
    shape: tuple[int, int],
    weights,
    budgets,
    lower: int,
    start=None,
    iterations: int = 400,
    time_limit: float = 10.0,
    target: float | None = None,
) -> tuple[int, int]:
    """:func:`lagrangian_bound` over any representation of the sets: ``values(lam)`` float[P]
    the sum of ``lam`` over each pose's groups (exact for dyadic ``lam``), ``seen_by(picked)``
    float[G] how many of the poses ``picked`` int[n] see each group (the streamed sets of
    :mod:`jaxlidar.optimum.streamed` compute both without an incidence matrix); ``shape`` (P, G).
    ``target``: a value known to be at most the LP relaxation's (say, the optimum of the LP over a
    subset of the poses); the steps aim at it instead of ``lower`` where it is higher, which
    overshoots less (Polyak's step converges when its level is the minimum; a lower level makes
    the steps too long), and the descent stops once the bound is at the target's floor, which it
    cannot pass if the target is at most the LP's value. It only steers the steps: every bound is
    L(lambda) evaluated exactly, whatever the target."""
    w = np.asarray(weights, np.float64)
    p, g = shape
    if w.shape != (g,) or not np.all(np.isfinite(w)) or np.any(w < 0) or np.any(w != np.floor(w)):
        raise ValueError(f"weights must be {g} non-negative whole numbers (the bound is floored), got shape {w.shape}")
    parts, free = budget_parts(budgets, p)
    check_int(lower, "lower", 0)
    check_int(iterations, "iterations", 1)
    check_real(time_limit, "time_limit", 0.0, math.inf, low_open=True, high_open=True)
    level = (
        float(lower)
        if target is None
        else max(float(lower), check_real(target, "target", -math.inf, math.inf, low_open=True, high_open=True))
    )
    # the least bound the level allows: the LP's floor, were the level the LP's value (a solver's
    # figure may sit a little above it: a relative 1e-7 less; only a stop, never a bound)
    floor_at = math.floor(level - 1e-7 * max(1.0, abs(level)))
    if start is not None and (np.shape(start) != (g,) or not np.all(np.isfinite(start))):
        raise ValueError(f"start must be {g} finite numbers, got shape {np.shape(start)}")
    lam = w.copy() if start is None else np.clip(np.asarray(start, np.float64), 0.0, w)
    best, theta, stale, t0 = math.inf, 2.0, 0, time.perf_counter()
    for it in range(1, iterations + 1):  # noqa: B007 (the count is returned)
        lam = np.round(lam * SCALE) / SCALE
        value = values(lam)  # float[P]: sum_g lambda_g a_gp, exact (dyadic)
        bound, picked = relaxed_value(lam, value, w, parts, free)
        if math.floor(bound) < best:
            best, stale = math.floor(bound), 0
        else:
            stale += 1
            if stale >= 20:
                theta, stale = theta / 2, 0
        if best <= max(lower, floor_at) or bound <= level or time.perf_counter() - t0 > time_limit:
            break
        grad = seen_by(picked) - (lam < w)
        norm = float(grad @ grad)
        if norm == 0.0:
            break  # lambda is optimal: no step lowers L
        lam = np.clip(lam - theta * (bound - level) / norm * grad, 0.0, w)
    return int(best), it


def budget_parts(budgets, p: int) -> tuple[list, np.ndarray]:
    """([(pose indices of part j, k_j)], the poses in no part) of ``budgets`` [(bool[p], k)], checked."""
    if any(np.shape(part) != (p,) for part, _ in budgets):
        raise ValueError(f"every budget's part must be bool[{p}]")
    parts = [(np.flatnonzero(np.asarray(part, bool)), check_int(k, "budget", 0)) for part, k in budgets]
    free = np.ones(p, bool)
    for idx, _ in parts:
        free[idx] = False
    return parts, np.flatnonzero(free)  # in no part: every one of them may be picked


def relaxed_value(
    lam: np.ndarray, value: np.ndarray, w: np.ndarray, parts: list, free: np.ndarray
) -> tuple[float, np.ndarray]:
    """(L(lambda) (the module docstring), the poses its x-part picks) from the poses' values
    ``value`` = sum_g lambda_g a_gp: exact where lambda is dyadic, as the descent keeps it."""
    picked = np.concatenate([_top(value, idx, k) for idx, k in parts] + [free])
    return float(np.maximum(w - lam, 0.0).sum() + value[picked].sum()), picked


def _top(value: np.ndarray, idx: np.ndarray, k: int) -> np.ndarray:
    """The k members of ``idx`` with the largest ``value`` (all of them when k >= len(idx))."""
    if k == 0 or len(idx) == 0:
        return np.zeros(0, np.int64)
    if k >= len(idx):
        return idx
    return idx[np.argpartition(-value[idx], k - 1)[:k]]
