"""Max coverage (Eq. 2) as a weighted set-cover instance, reduced without changing its optimum.

The problem: pick K poses (rows of a visibility table) to maximise the number of free cells seen
by at least one. Three exact reductions shrink it before any solver sees it:

1. Poses that see nothing (on an obstacle) and exact duplicates of an earlier row are dropped.
2. Dominated poses are dropped: pose p goes if some pose q sees a strict superset of p's cells
   (swapping p for q never lowers coverage). Candidates q are the poses within ``radius`` cells and
   one heading step of p, which catches the common case (a sensor that backs away from its view
   keeps it and sees more); a missed dominance only costs size, never correctness. Strictness makes
   the relation acyclic, so every dropped pose has a kept pose that sees at least as much.
3. Free cells seen by exactly the same kept poses are merged into one group with a weight.

Everything here is host-side NumPy: it runs once per map, not in a training loop.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.sparse as sp

from jaxlidar.bits import np_as_u64, np_unpack_bits
from jaxlidar.optimum.table import check_table, source_of
from jaxlidar.visibility import pose_index, pose_of
from jaxlidar.validation import check_int


@dataclasses.dataclass(frozen=True)
class CoverInstance:
    """A reduced max-coverage instance of one map.

    poses: int64[P] table rows (pose indices) of the kept poses, ascending.
    incidence: scipy CSR bool (G, P): group g is seen by kept pose p.
    weights: int64[G] free cells in each group (sums to n_free).
    n_free: free cells of the map. stats: sizes before and after each reduction step.
    source: the digest of the table and grid it was reduced from
    (:func:`~jaxlidar.optimum.table.source_of`); the solvers refuse it with any other map.
    """

    poses: np.ndarray
    incidence: sp.csr_matrix
    weights: np.ndarray
    n_free: int
    stats: dict
    source: str


def _offsets(radius: int, n_dirs: int) -> list[tuple[int, int, int]]:
    """Neighbour offsets (dr, dc, dd), nearest first (the likeliest dominators are tried first)."""
    steps = (0, -1, 1) if n_dirs > 2 else tuple(range(n_dirs))
    offsets = [(dr, dc, dd) for dd in steps for dr in range(-radius, radius + 1) for dc in range(-radius, radius + 1)
               if (dr, dc, dd) != (0, 0, 0)]
    return sorted(offsets, key=lambda o: (max(abs(o[0]), abs(o[1])), abs(o[2])))


def strictly_dominated(table, shape: tuple[int, int], n_dirs: int, radius: int = 4, candidates=None) -> np.ndarray:
    """bool[n_poses]: pose p sees a strict subset of some pose q within ``radius`` cells (Chebyshev)
    and one heading step (either way, cyclic) of p. ``table``: uint32[H * W * n_dirs, words];
    ``candidates``: bool[n_poses] poses to test (default all). A pose found dominated is not
    tested again, so the work shrinks as the nearest offsets remove most poses."""
    h, w = shape
    t = np_as_u64(table)  # uint64 words: half the operations per test
    out = np.zeros(len(t), bool)
    alive = np.flatnonzero(np.ones(len(t), bool) if candidates is None else candidates)
    r, c, d = pose_of(alive, w, n_dirs, height=h).astype(np.int64).T
    for dr, dc, dd in _offsets(radius, n_dirs):
        keep = ~out[alive]
        alive, r, c, d = alive[keep], r[keep], c[keep], d[keep]
        rr, cc = r + dr, c + dc
        ok = (rr >= 0) & (rr < h) & (cc >= 0) & (cc < w)
        p_idx = alive[ok]
        q_idx = pose_index(np.stack([rr[ok], cc[ok], (d[ok] + dd) % n_dirs], axis=-1), w, n_dirs, height=h)
        p, q = t[p_idx], t[q_idx]
        hit = ~np.any(p & ~q, axis=1)
        hit[hit] = np.any(q[hit] & ~p[hit], axis=1)
        out[p_idx[hit]] = True
    return out


def reduce_instance(table, grid, *, radius: int = 4) -> CoverInstance:
    """Build and reduce the instance of one map. ``table``: uint32[H * W * n_dirs, words] (see
    :func:`jaxlidar.visibility.visibility_table`; n_dirs is read off its shape); ``grid``:
    bool[H, W], True = obstacle."""
    table, grid, n_dirs = check_table(table, grid)
    check_int(radius, "radius", 0)
    h, w = grid.shape
    seeing = table.any(axis=1)
    _, first = np.unique(table, axis=0, return_index=True)
    keep = np.zeros(len(table), bool)
    keep[first] = True
    keep &= seeing
    n_unique = int(keep.sum())
    keep &= ~strictly_dominated(table, (h, w), n_dirs, radius, candidates=keep)
    poses = np.flatnonzero(keep)

    free = ~grid.reshape(-1)
    cols = np_unpack_bits(table[poses], h * w)[:, free]  # (P, n_free): kept pose sees free cell
    signatures = np.packbits(cols.T, axis=1)  # one row per free cell: which kept poses see it
    groups, weights = np.unique(signatures, axis=0, return_counts=True)
    incidence = sp.csr_matrix(np.unpackbits(groups, axis=1, count=len(poses)).astype(bool))
    stats = dict(poses=len(table), seeing=int(seeing.sum()), unique=n_unique, kept=len(poses),
                 free_cells=int(free.sum()), groups=len(groups), nonzeros=int(incidence.nnz))
    return CoverInstance(poses=poses, incidence=incidence, weights=weights.astype(np.int64), n_free=int(free.sum()), stats=stats,
                         source=source_of(table, grid))
