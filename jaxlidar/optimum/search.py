"""One host-side search for a placement under rules, over any rows source (:mod:`jaxlidar.optimum.rows`):
greedy and 1-swap that keep the counts per model and the spacing between sensors, with the
submodular bound f(OPT) <= f(A) + the sum, per model m, of the k_m largest marginal gains given
A, at every placement A they visit."""

from __future__ import annotations

import math
import time

import numpy as np

from jaxlidar.optimum.rows import RowIndex
from jaxlidar.visibility import pose_of
from jaxlidar.visibility.bits import np_popcount


class Search:
    """Greedy and 1-swap over the mountable rows that keep the rules (counts per model, spacing),
    with the submodular bound of every placement visited. ``source`` gives the rows' sets
    (:class:`TableRows` or :class:`StreamedRows`, mountable cells in row-major order, each
    cell's M n_dirs poses side by side: the table's order)."""

    def __init__(
        self,
        source,
        rows,
        *,
        shape: tuple[int, int],
        n_models: int,
        n_dirs: int,
        quota,
        min_spacing: float = 0.0,
        fixed_rc=(),
    ):
        """``rows`` int64[P]: the global rows ``source`` holds, sorted (row ``(r W + c) M n_dirs +
        m n_dirs + d`` is model m at pose (r, c, d) of a grid of ``shape``); ``quota`` the sensors
        to place per model; ``min_spacing`` the least distance between sensors' cells (cells);
        ``fixed_rc`` int[n, 2] the cells of pre-placed sensors, which the spacing keeps off too."""
        h, w = shape
        m = n_models
        self.rows = np.asarray(rows, np.int64)
        self.source = source
        self.model = (self.rows % (m * n_dirs)) // n_dirs
        pos = pose_of(self.rows, w, m * n_dirs, height=h)
        self.rc = pos[:, :2].astype(np.int64)
        self.quota = np.asarray(quota, np.int64)
        self.spacing2 = min_spacing**2
        self.fixed_rc = np.asarray(fixed_rc, np.int64).reshape(-1, 2)
        self.k = int(self.quota.sum())
        self.stride, self.n_dirs = m * n_dirs, n_dirs
        self.index = RowIndex(self.rows)
        self._sizes = None

    @property
    def sizes(self) -> np.ndarray:
        """int64[rows]: what each row sees (its gain given no cover; one pass, kept)."""
        if self._sizes is None:
            self._sizes = self.source.gains(self.empty_cover())
        return self._sizes

    def empty_cover(self) -> np.ndarray:
        return np.zeros(self.source.words, np.uint32)

    def cover_of(self, idx) -> np.ndarray:
        """uint32[words]: the union of the sets of rows ``idx`` (indices into the search's rows)."""
        return np.bitwise_or.reduce(self.source.sets(idx), axis=0) if len(idx) else self.empty_cover()

    def far(self, rc) -> np.ndarray:
        """bool[rows]: rows whose cell is none of the cells rc and keeps the spacing from each."""
        return far_from(self.rc, rc, self.spacing2)

    def gains_and_bound(self, covered, quota=None) -> tuple[np.ndarray, int]:
        """(gains of every row given ``covered``, the submodular bound in cells for ``quota``
        sensors per model, default the problem's)."""
        gains = self.sizes if not covered.any() else self.source.gains(covered)
        extra = 0
        for j, q in enumerate(self.quota if quota is None else quota):
            if q == 0:
                continue
            g = gains[self.model == j]
            extra += int(np.partition(g, len(g) - q)[-q:].sum()) if len(g) > q else int(g.sum())
        return gains, int(np_popcount(covered)) + extra

    def greedy(self, quota=None, start=()) -> tuple[np.ndarray, int]:
        """(global rows in pick order, the least bound over the greedy's prefixes), for ``quota``
        sensors per model (default the problem's), from the placement ``start`` (indices into
        the search's rows, which must keep the rules; default none)."""
        quota = self.quota if quota is None else np.asarray(quota)
        picks = [int(i) for i in start]
        covered = self.cover_of(picks)
        left = quota - np.bincount(self.model[picks], minlength=len(quota))
        ok = self.far(np.concatenate([self.fixed_rc, self.rc[picks]]))
        best_bound = None
        for _ in range(int(left.sum())):
            gains, bound = self.gains_and_bound(covered, quota)
            best_bound = bound if best_bound is None else min(best_bound, bound)
            cand = ok & (left[self.model] > 0)
            if not cand.any():
                raise ValueError(
                    f"greedy could not fit {int(quota.sum())} sensors: after {len(picks)}, no mountable cell keeps the "
                    f"minimum spacing (a placement may still exist); lower the spacing or allow more mountable cells"
                )
            i = int(np.argmax(np.where(cand, gains, -1)))
            picks.append(i)
            covered |= self.source.sets([i])[0]
            left[self.model[i]] -= 1
            ok &= self.far(self.rc[i])
            ok[i] = False
        best_bound = min(self.gains_and_bound(covered, quota)[1], best_bound if best_bound is not None else np.inf)
        return self.rows[picks], int(best_bound)

    def swap(self, rows, max_rounds: int = 100, deadline: float = math.inf) -> tuple[np.ndarray, int]:
        """1-swap from ``rows`` (global), each sensor replaced only by a pose of its own model that
        keeps the spacing, while coverage strictly rises, until ``deadline`` (a perf_counter time,
        checked before each sensor's pass); (rows, least bound visited)."""
        picks = [self.index[int(r)] for r in rows]
        bound = self.gains_and_bound(self.cover_of(picks))[1]
        for _ in range(max_rounds):
            improved = False
            for s in range(len(picks)):
                if time.perf_counter() >= deadline:
                    return self.rows[picks], bound
                others = picks[:s] + picks[s + 1 :]
                cov = self.cover_of(others)
                gains = self.sizes if not cov.any() else self.source.gains(cov)
                cand = (self.model == self.model[picks[s]]) & self.far(np.concatenate([self.fixed_rc, self.rc[others]]))
                cand[others] = False
                i = int(np.argmax(np.where(cand, gains, -1)))
                if gains[i] > gains[picks[s]]:
                    picks[s], improved = i, True
                    bound = min(bound, self.gains_and_bound(cov | self.source.sets([i])[0])[1])
            if not improved:
                break
        return self.rows[picks], bound

    def keep_rules(self, rows) -> tuple[np.ndarray, int]:
        """(``rows`` made to keep the rules, how many sensors were placed again): sensors one per
        cell and at the minimum spacing from each other and the pre-placed ones are kept, in the
        order of what each sees (most first); the others are placed again, each by its own model,
        by :meth:`greedy` from the kept ones (ValueError where no cell keeps the rules). For
        placements found without the rules (the learners')."""
        idx = [self.index[int(r)] for r in rows]
        order = sorted(range(len(idx)), key=lambda i: (-int(self.sizes[idx[i]]), i))
        kept, dropped = [], []
        for i in order:
            (
                kept if self.far(np.concatenate([self.fixed_rc, self.rc[[idx[j] for j in kept]]]))[idx[i]] else dropped
            ).append(i)
        if not dropped:
            return np.asarray(rows, np.int64), 0
        return self.greedy(start=[idx[i] for i in kept])[0], len(dropped)

    def mountable(self, rows) -> np.ndarray:
        """``rows`` with any row off the mount mask (it sees nothing: a solver's filler) replaced by
        an unused mountable row of the same model, so every sensor stands where it may."""
        used = {int(r) for r in rows if int(r) in self.index}
        out = []
        for r in (int(x) for x in rows):
            if r not in self.index:
                model = (r % self.stride) // self.n_dirs
                r = next(int(x) for x, mm in zip(self.rows, self.model) if mm == model and int(x) not in used)
                used.add(r)
            out.append(r)
        return np.asarray(out, np.int64)

    def feasible(self, rows) -> bool:
        """Do ``rows`` keep the counts per model and the spacing?"""
        idx = [self.index.get(int(r)) for r in rows]
        if any(i is None for i in idx) or len(set(idx)) != len(idx):
            return False
        if (np.bincount(self.model[idx], minlength=len(self.quota)) != self.quota).any():
            return False
        rc = self.rc[idx]
        for j in range(len(idx)):
            if not self.far(np.concatenate([self.fixed_rc, rc[:j], rc[j + 1 :]]))[idx[j]]:
                return False
        return True

    def cover(self, rows) -> np.ndarray:
        """uint32[words]: the residual target cells that placement ``rows`` (global, mountable) sees."""
        return self.cover_of([self.index[int(r)] for r in rows])

    def bound_at(self, rows) -> int:
        """The submodular bound at placement ``rows`` (global, mountable)."""
        return self.gains_and_bound(self.cover(rows))[1]

    def cells(self, rows) -> int:
        return int(np_popcount(self.cover(rows)))


def far_from(rc: np.ndarray, points, spacing2: float) -> np.ndarray:
    """bool[len(rc)]: which cells ``rc`` int[n, 2] are none of ``points`` (r, c) and keep the
    spacing (squared: ``spacing2``) from each."""
    ok = np.ones(len(rc), bool)
    for r, c in np.asarray(points).reshape(-1, 2):
        d2 = (rc[:, 0] - r) ** 2 + (rc[:, 1] - c) ** 2
        ok &= (d2 > 0) & (d2 >= spacing2 - 1e-9)
    return ok
