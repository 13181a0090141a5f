"""Exact max coverage (Eq. 2) for K = 3: a pair-table branch and bound over the kept poses.

Poses are sorted by size |S| (cells seen), largest first, and a triple is enumerated once as
i < j < k, so |S_k| <= |S_j| <= |S_i|. All pairwise intersections I[a, b] = |S_a & S_b| are
computed once (popcounts of the rows' AND, in blocks of rows that stay in cache), which gives
the union U2(a, b) = |S_a| + |S_b| - I and the residual gain D(a, k) = |S_k minus S_a| =
|S_k| - I[a, k]. Two certified cuts follow:

* pair cut: the triple (i, j, k) covers U2(i, j) + |S_k minus (S_i | S_j)|, and the last term is at
  most min(max_{k>j} D(i, k), max_{k>j} D(j, k), |S_j|); pairs whose U2 plus that cannot beat the
  incumbent are dropped without looking at any k.
* triple cut: for the pairs left, each k is scored by the bound min(D(i, k), D(j, k),
  D(i, k) + D(j, k) - |S_k| + I[i, j]) (the last by inclusion-exclusion: the three-way
  intersection is at most I[i, j]); only triples whose bound beats the incumbent are counted
  exactly, by popcount of S_i | S_j | S_k.

Roots i are searched in order and the incumbent rises as better triples appear, so the cuts tighten
as the search goes. A root's candidates k are sorted by D(i, k), largest first: the triple cut
needs D(i, k) above the pair's threshold, so a pair's candidates are a prefix of that order and
the rest is never scanned. The kernels are Numba's; a few roots at a time are searched side by
side on the cores against the same incumbent (:func:`_search_roots` says why the triple found is
the same). It is anytime: the time limit is checked before each block of roots, and once it
has run out the largest pair bound among the roots not yet searched is returned as a proven
upper bound instead of a proof (a block started before the limit is finished, so a search may
overrun it by one block).

Memory: the P x P int16 pair table, 2 P^2 bytes (0.77 GB for the 19,603 kept poses of the
4-obstacle map). Time there: see experiments/optimum.py and the README.
"""

from __future__ import annotations

import dataclasses
import time

import numba as nb
import numpy as np
from numba import types
from numba.extending import intrinsic

from jaxlidar.validation import check_int, check_real
from jaxlidar.visibility.bits import np_as_u64, np_popcount

_BLOCK = 64  # rows of the pair table computed together (29 KB of bit rows at 3,600 cells)
_ROOTS = 4  # roots searched side by side per thread, between two checks of the time limit


@dataclasses.dataclass(frozen=True)
class TripleResult:
    """rows int64[3] indices (into the given bit rows) of the best triple found (None if none beat
    the ``known`` coverage); cells its coverage (or ``known``);
    bound a proven upper bound in cells over all triples; complete True if the search finished
    (then bound == cells); pairs_scored, triples_counted how much work the cuts left; seconds."""

    rows: np.ndarray
    cells: int
    bound: int
    complete: bool
    pairs_scored: int
    triples_counted: int
    seconds: float


@intrinsic
def _ctpop(typingctx, x):
    """The number of set bits of a uint64 as an int64 (LLVM's ctpop: one POPCNT instruction on a CPU
    that has it)."""
    if x != types.uint64:
        return None

    def codegen(context, builder, signature, args):
        return builder.ctpop(args[0])

    return types.int64(types.uint64), codegen


@nb.njit(cache=True, parallel=True)
def _intersections(b64, block):
    """int16[P, P]: |S_a & S_b| of uint64[P, W] bit rows (symmetric; diagonal |S_a|). Rows in
    blocks of ``block``: a block's rows stay in cache while every later row streams past them once.
    The blocks are taken in pairs from both ends (a long one with a short one), so the two halves
    of the triangle's work are even across threads."""
    p, w = b64.shape
    out = np.empty((p, p), np.int16)
    n_blocks = (p + block - 1) // block
    for t in nb.prange((n_blocks + 1) // 2):
        for side in range(2):
            blk = t if side == 0 else n_blocks - 1 - t
            if side == 1 and blk == t:
                continue
            a0 = blk * block
            a1 = min(p, a0 + block)
            for b in range(a0, p):
                for a in range(a0, min(a1, b + 1)):
                    s = 0
                    for x in range(w):
                        s += _ctpop(b64[a, x] & b64[b, x])
                    out[a, b] = s
                    out[b, a] = s
    return out


def pair_intersections(bits: np.ndarray, block: int = _BLOCK) -> np.ndarray:
    """int16[P, P] symmetric table of |S_a & S_b| (diagonal: |S_a|) for uint32[P, W] bit rows
    with at most 32,767 bits set each, by popcounts of the rows' AND (exact integers)."""
    bits = np.asarray(bits, np.uint32)
    check_int(block, "block", 1)
    if bits.ndim != 2:
        raise ValueError(f"bits must be 2-D uint32 bit rows, got shape {bits.shape}")
    _row_sizes(bits)
    return _intersections(np_as_u64(bits), block)


def _row_sizes(bits: np.ndarray) -> np.ndarray:
    """int64[P]: the bits set in each row of uint32[P, W] ``bits``; ValueError past the int16
    pair table's 32,767."""
    size = np_popcount(bits)
    if size.max(initial=0) > np.iinfo(np.int16).max:
        raise ValueError(
            f"each row may have at most {np.iinfo(np.int16).max} bits set (the pair table is int16), got {size.max()}"
        )
    return size


@nb.njit(cache=True, parallel=True)
def _own_bounds(inter, size):
    """int64[P]: own[j] = max over k > j of D(j, k) = |S_k| - I[j, k] (0 for the last row)."""
    p = size.shape[0]
    own = np.zeros(p, np.int64)
    for j in nb.prange(p):
        m = 0
        for k in range(j + 1, p):
            m = max(m, size[k] - inter[j, k])
        own[j] = m
    return own


@nb.njit(cache=True)
def _root_gains(i, inter, size, d, suffix):
    """Fills d[k] = D(i, k) and suffix[j] = max over k > j of D(i, k) (0 past the end)."""
    p = size.shape[0]
    for k in range(p):
        d[k] = size[k] - inter[i, k]
    run = 0
    for j in range(p - 1, -1, -1):
        suffix[j] = run
        run = max(run, d[j])


@nb.njit(cache=True, inline="always")
def _pair_cut(i, j, size, own, d, suffix):
    """The pair cut of (i, j): U2(i, j) plus the most any later k could add (module docstring),
    from root i's ``d`` and ``suffix`` (:func:`_root_gains`)."""
    return size[i] + d[j] + min(suffix[j], own[j], size[j])


@nb.njit(cache=True)
def _root_bound(i, inter, size, own, d, suffix):
    """The largest pair cut of root ``i`` over its partners j > i (-1 if there are none): a
    proven bound on every triple with root i (``d``, ``suffix``: scratch)."""
    p = size.shape[0]
    _root_gains(i, inter, size, d, suffix)
    top = -1
    for j in range(i + 1, p):
        top = max(top, _pair_cut(i, j, size, own, d, suffix))
    return top


@nb.njit(cache=True)
def _search_root(i, inter, size, own, b64, best, win, d, suffix, js, ks, by_gain, union):
    """The triples of root ``i`` that beat ``best`` cells (the module docstring's two cuts), each
    counted exactly; returns (best, pairs scored, triples counted), the best triple's rows in
    ``win`` when it beats ``best``. ``d`` .. ``union``: scratch arrays. Of a pair's triples the
    one kept is the best, the lowest k among equals, and a pair's replaces the incumbent only when
    strictly better: the triple found is the first best one in (i, j, k) order, as if every triple
    were counted in that order (a triple of the best value is never cut, each cut being an upper
    bound of its coverage, until that value is reached)."""
    p, w = b64.shape
    _root_gains(i, inter, size, d, suffix)
    n_js, top_u2 = 0, -1
    for j in range(i + 1, p):
        if _pair_cut(i, j, size, own, d, suffix) > best:
            js[n_js] = j
            n_js += 1
            top_u2 = max(top_u2, size[i] + d[j])
    if n_js == 0:
        return best, 0, 0
    # a k can only help if D(i, k) beats best - U2(i, j) for the best pair partner j; those k
    # sorted by D(i, k), largest first (a counting sort: D is a cell count), so that a pair's
    # candidates are a prefix
    start = np.zeros(size[i] + 2, np.int64)
    n_ks = 0
    for k in range(js[0] + 1, p):
        if d[k] > best - top_u2:
            ks[n_ks] = k
            n_ks += 1
            start[size[i] - d[k] + 1] += 1
    for v in range(1, len(start)):
        start[v] += start[v - 1]
    for r in range(n_ks):
        k = ks[r]
        by_gain[start[size[i] - d[k]]] = k
        start[size[i] - d[k]] += 1
    pairs, counted = 0, 0
    for q in range(n_js):
        j = js[q]
        if _pair_cut(i, j, size, own, d, suffix) <= best:  # best has risen since the pair cut
            continue
        pairs += 1
        need = best - size[i] - d[j]  # the triple cut of (i, j, k) must exceed it
        i_ij = inter[i, j]
        pair_best, pair_k = best, p
        for x in range(w):
            union[x] = b64[i, x] | b64[j, x]
        for r in range(n_ks):
            k = by_gain[r]
            if d[k] <= need:
                break
            if k <= j:
                continue
            d_j = size[k] - inter[j, k]
            if d_j <= need or d[k] + d_j - size[k] + i_ij <= need:
                continue
            cells = 0
            for x in range(w):
                cells += _ctpop(union[x] | b64[k, x])
            counted += 1
            if cells > pair_best or (cells == pair_best and pair_k < p and k < pair_k):
                pair_best, pair_k = cells, k
        if pair_best > best:
            best = pair_best
            win[0], win[1], win[2] = i, j, pair_k
    return best, pairs, counted


@nb.njit(cache=True, parallel=True)
def _search_roots(i0, i1, inter, size, own, b64, best):
    """Roots i0..i1-1 searched side by side, each against the same incumbent ``best``: per root
    (the best cells found, or ``best``), its triple's rows, (pairs scored, triples counted). Taken
    in root order, a root's triple replaces the incumbent only when strictly better: a root
    searched against a lower incumbent than the one it would have met in turn counts more
    triples, but finds the same first best one."""
    n, p, w = i1 - i0, size.shape[0], b64.shape[1]
    found = np.full(n, best, np.int64)
    wins = np.zeros((n, 3), np.int64)
    work = np.zeros((n, 2), np.int64)
    for t in nb.prange(n):
        i = i0 + t
        if 3 * size[i] <= best:
            continue
        scratch = np.empty((5, p), np.int64)  # d, suffix, js, ks, by_gain: each root its own
        found[t], work[t, 0], work[t, 1] = _search_root(
            i,
            inter,
            size,
            own,
            b64,
            best,
            wins[t],
            scratch[0],
            scratch[1],
            scratch[2],
            scratch[3],
            scratch[4],
            np.empty(w, np.uint64),
        )
    return found, wins, work


def best_triple(bits, known: int = -1, time_limit: float = 300.0) -> TripleResult:
    """The best 3 rows of ``bits`` (uint32[P, W] bit rows, e.g. a map's kept poses) by coverage,
    with a proof (see the module docstring). ``known``: cells some triple is known to cover (from a
    heuristic; it seeds the cuts, and only triples that beat it are looked for); ``time_limit``:
    seconds before the search stops with a bound. ``rows`` is None when no triple beats ``known``."""
    check_real(time_limit, "time_limit", 0.0, float("inf"), low_open=True, high_open=True)
    t0 = time.perf_counter()
    bits = np.asarray(bits, np.uint32)
    if bits.ndim != 2 or len(bits) < 3:
        raise ValueError(f"bits must be 2-D with at least 3 rows, got shape {bits.shape}")
    size0 = _row_sizes(bits)
    check_int(known, "known", -1, int(size0.sum()))

    order = np.argsort(-size0, kind="stable")
    b64, size = np_as_u64(bits[order]), size0[order]  # rows sorted by size, largest first
    p = len(size)
    best_rows, best = None, known

    inter = _intersections(b64, _BLOCK)
    own = _own_bounds(inter, size)
    pairs_scored = triples_counted = 0
    complete, open_bound = True, best
    block = _ROOTS * nb.get_num_threads()
    for i0 in range(0, p - 2, block):
        if 3 * int(size[i0]) <= best:
            break  # no later root (all no larger) can beat the incumbent
        if time.perf_counter() - t0 > time_limit:
            complete = False
            d, suffix = np.empty(p, np.int64), np.empty(p, np.int64)
            open_bound = max(
                (_root_bound(r, inter, size, own, d, suffix) for r in range(i0, p - 2) if 3 * int(size[r]) > best),
                default=best,
            )
            break
        found, wins, work = _search_roots(i0, min(i0 + block, p - 2), inter, size, own, b64, best)
        pairs_scored += int(work[:, 0].sum())
        triples_counted += int(work[:, 1].sum())
        for f, win in zip(found, wins):  # in root order: a later root's triple counts only if strictly better
            if f > best:
                best, best_rows = int(f), [int(x) for x in win]
    bound = best if complete else max(best, open_bound)
    rows = None if best_rows is None else np.sort(order[best_rows])
    return TripleResult(
        rows=rows,
        cells=best,
        bound=bound,
        complete=complete,
        pairs_scored=pairs_scored,
        triples_counted=triples_counted,
        seconds=time.perf_counter() - t0,
    )
