"""A placement from the LP's support: local search over the few poses the LP relaxation uses.

Column generation (:mod:`jaxlidar.optimum.column_generation`) ends with the LP's optimum over its
working set, and that optimum puts weight on a few hundred poses only (its *support*). A
placement better than greedy + 1-swap's often lies among them, but no rounding of the fractional
optimum finds it reliably and a MILP over them stalls (HiGHS, 230 poses: a 44% incumbent in a
minute against greedy's 87%). So this searches them directly, exactly:

1. the cells the candidate poses (the support and the placement) see are grouped by exactly
   which of them see each, so the coverage of any placement among them is a sum of group weights;
2. 1-swap over the candidates to a local optimum;
3. pair swap: for each pair of sensors in turn, take both out and try putting back each of the
   ``width`` candidates of largest gain with the best second given it, each of the model it
   replaces and keeping the rules (``allowed``); at the first pair of sensors where one of these
   raises the coverage, the best of them is taken and 1-swap runs again; until no pair raises
   it, or the time is up (checked between pairs);
4. kicks (iterated local search): from the current placement (at first the pair swap's), 2 to 4
   random sensors (at most all of them) each move to a random candidate of their model that
   keeps the rules (possibly where it stands), and a best-improvement 1-swap (the largest rise
   over every sensor's every move, each step) descends again; a descent that ends no worse
   becomes the current placement, one that ends better than any before the best. Until
   ``kicks`` kicks in a row find nothing better, or the time is up (checked between kicks). The
   pair swap's moves are systematic but few; kicks leave its local optima (the README's "Large
   sites" gives what each did on the warehouse benchmark).

Every descent step strictly raises the coverage, so each ends; the result is the best placement
seen, never worse than the start, and (unless the time ran out first) a 1-swap local optimum
among the candidates. Host NumPy and SciPy's sparse products; memory: the candidates' cell
lists, a label per cell, and a few dense (sensors x groups) arrays in the kicks' descent (the
caller bounds how many candidates there are).
"""

from __future__ import annotations

import itertools
import math
import time

import numpy as np
import scipy.sparse as sp

from jaxlidar.validation import check_int, check_real

WIDTH = 20  # first replacements tried for each pair (by gain); the second is the best given it
KICKS = 500  # kicks in a row that find nothing better before the search stops
KICK_SIZES = (2, 4)  # sensors one kick moves, fewest and most


def support_swap(
    cells_of,
    n_cells: int,
    weights,
    start,
    model,
    allowed,
    width: int = WIDTH,
    time_limit: float = 30.0,
    kicks: int = KICKS,
    seed: int = 0,
) -> tuple[list[int], int]:
    """(picks, their coverage in weight units) from ``start``, by the module docstring's search.
    ``cells_of`` [int[]]: the cells each candidate sees (its index is the candidate's);
    ``weights`` int[n_cells] per cell; ``start`` [int]: candidates placed (they keep the rules);
    ``model`` int[candidates]: each one's model (a sensor is only replaced by its own model);
    ``allowed(others)`` bool[candidates]: which may join the placement ``others`` [int] under the
    rules (one per cell, spacing; ``others`` themselves included or not, the search never re-picks
    them); ``kicks``: the kicks in a row without a better placement before it stops (0: none);
    ``seed``: the kicks' random choices (where the time limit does not cut the search, the result
    is a function of the arguments, ``allowed`` being one)."""
    n_cells = check_int(n_cells, "n_cells", 1)
    width = check_int(width, "width", 1)
    kicks = check_int(kicks, "kicks", 0)
    seed = check_int(seed, "seed", 0)
    time_limit = check_real(time_limit, "time_limit", 0.0, math.inf, low_open=True, high_open=True)
    raw = np.asarray(weights)
    w = raw.astype(np.int64) if raw.dtype.kind in "biuf" else np.zeros(0, np.int64)
    if raw.shape != (n_cells,) or w.shape != raw.shape or np.any(w != raw) or np.any(w < 0):
        raise ValueError(f"weights must be {n_cells} non-negative whole numbers, got {raw.dtype}{raw.shape}")
    n = len(cells_of)
    if any(len(c) and (np.min(c) < 0 or np.max(c) >= n_cells) for c in cells_of):
        raise ValueError(f"cells_of must list cells in [0, {n_cells - 1}]")
    model = np.asarray(model, np.int64)
    if model.shape != (n,):
        raise ValueError(f"model must be one per candidate ({n}), got shape {model.shape}")
    picks = [int(i) for i in start]
    if any(i < 0 or i >= n for i in picks) or len(set(picks)) != len(picks):
        raise ValueError(f"start must be distinct candidate indices in [0, {n - 1}]")
    deadline = time.perf_counter() + time_limit
    sees, group_w = _groups(cells_of, n_cells, w)

    def seen(sel) -> np.ndarray:
        """bool[groups]: the groups placement ``sel`` sees."""
        return sees[sel].sum(axis=0).A1 > 0 if sel else np.zeros(len(group_w), bool)

    def value(sel) -> int:
        return int(group_w[seen(sel)].sum())

    def joinable(others, m) -> np.ndarray:
        """bool[candidates]: those of model m that may join ``others`` (not already in it)."""
        ok = allowed(others) & (model == m)
        ok[others] = False
        return ok

    def best_of(others, m) -> np.ndarray:
        """Candidates of model m that may join ``others``, by gain (largest first)."""
        gains = sees @ np.where(seen(others), 0, group_w)
        idx = np.flatnonzero(joinable(others, m))
        return idx[np.argsort(-gains[idx], kind="stable")]

    def one_swap(sel, cur):
        improved = True
        while improved and time.perf_counter() < deadline:
            improved = False
            for s in range(len(sel)):
                others = sel[:s] + sel[s + 1 :]
                order = best_of(others, model[sel[s]])
                if not len(order):
                    continue
                trial = others + [int(order[0])]
                v = value(trial)
                if v > cur:
                    sel, cur, improved = trial, v, True
        return sel, cur

    picks, cur = one_swap(picks, value(picks))
    improved = True
    while improved and time.perf_counter() < deadline:
        improved = False
        for a, b in itertools.combinations(range(len(picks)), 2):
            if time.perf_counter() >= deadline:
                break
            others = [picks[j] for j in range(len(picks)) if j not in (a, b)]
            best = (cur, None)
            for i in best_of(others, model[picks[a]])[:width]:
                second = best_of(others + [int(i)], model[picks[b]])
                if len(second):
                    v = value(others + [int(i), int(second[0])])
                    if v > best[0]:
                        best = (v, others + [int(i), int(second[0])])
            if best[1] is not None:
                picks, cur = one_swap(best[1], best[0])
                improved = True
                break
    if not picks or not kicks or cur == int(group_w.sum()):  # nothing to kick, or every group already seen
        return picks, cur

    def descend(sel) -> tuple[list[int], int]:
        """Best-improvement 1-swap from ``sel``: each step takes the largest rise over every
        sensor's every move (gains of all candidates for all sensors in one sparse product)."""
        sel = list(sel)
        while True:
            own = sees[sel].toarray()  # (K, groups): the groups each sensor sees
            alone = (own.sum(axis=0)[None, :] - own == 0) * group_w  # (K, groups): weight no other sensor sees
            rise = (sees @ alone.T) - (own * alone).sum(axis=1)  # (candidates, K): a move's change
            for s in range(len(sel)):
                rise[~joinable(sel[:s] + sel[s + 1 :], model[sel[s]]), s] = -np.inf
            i, s = np.unravel_index(np.argmax(rise), rise.shape)
            if rise[i, s] < 0.5:  # weights are whole: no move raises it
                return sel, int(group_w[own.any(axis=0)].sum())  # own is sel's: its value
            sel[s] = int(i)

    rng = np.random.default_rng(seed)
    here, here_v = picks, cur
    since = 0
    while since < kicks and time.perf_counter() < deadline:
        trial = list(here)
        size = rng.integers(min(KICK_SIZES[0], len(trial)), min(KICK_SIZES[1], len(trial)) + 1)
        for s in rng.choice(len(trial), size=size, replace=False):
            ok = np.flatnonzero(joinable(trial[:s] + trial[s + 1 :], model[trial[s]]))
            if len(ok):
                trial[s] = int(rng.choice(ok))
        trial, v = descend(trial)
        if v >= here_v:
            here, here_v = trial, v
        since += 1
        if v > cur:
            picks, cur, since = trial, v, 0
    return picks, cur


def _groups(cells_of, n_cells: int, w: np.ndarray) -> tuple[sp.csr_matrix, np.ndarray]:
    """(which candidates see each group, CSR float64 (candidates, groups); each group's weight
    int64[groups]): the cells of weight > 0 any candidate sees, grouped by exactly which
    candidates see them. The partition is refined one candidate at a time (the cells it sees
    leave their group for a new one, one per group they came from), so memory is a label per
    cell and the candidates' cell lists, never cells x candidates."""
    n = len(cells_of)
    cells_of = [c[w[c] > 0] for c in (np.asarray(c, np.int64) for c in cells_of)]  # a repeated cell is harmless
    label, next_label = np.zeros(n_cells, np.int64), 1  # 0: seen by no candidate so far
    for c in cells_of:
        old, inverse = np.unique(label[c], return_inverse=True)
        label[c] = next_label + inverse.reshape(-1)
        next_label += len(old)
    at = np.flatnonzero(label)
    if not len(at):
        return sp.csr_matrix((n, 0)), np.zeros(0, np.int64)
    labels, group = np.unique(label[at], return_inverse=True)
    group_of = np.zeros(n_cells, np.int64)
    group_of[at] = group.reshape(-1)
    group_w = np.bincount(group_of[at], weights=w[at], minlength=len(labels)).astype(np.int64)
    per = [np.unique(group_of[c]) for c in cells_of]
    rows = np.concatenate([np.full(len(g), j, np.int64) for j, g in enumerate(per)])
    sees = sp.csr_matrix((np.ones(len(rows)), (rows, np.concatenate(per))), shape=(n, len(labels)))
    return sees, group_w
