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

from jaxlidar.optimum.table import check_table, source_of
from jaxlidar.validation import check_int
from jaxlidar.visibility import pose_index, pose_of
from jaxlidar.visibility.bits import np_as_u64, np_popcount, np_unpack_bits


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
    offsets = [
        (dr, dc, dd)
        for dd in steps
        for dr in range(-radius, radius + 1)
        for dc in range(-radius, radius + 1)
        if (dr, dc, dd) != (0, 0, 0)
    ]
    return sorted(offsets, key=lambda o: (max(abs(o[0]), abs(o[1])), abs(o[2])))


def strictly_dominated(table, shape: tuple[int, int], n_dirs: int, radius: int = 4, candidates=None) -> np.ndarray:
    """bool[n_poses]: pose p sees a strict subset of some pose q within ``radius`` cells (Chebyshev)
    and one heading step (either way, cyclic) of p. ``table``: uint32[H * W * n_dirs, words];
    ``candidates``: bool[n_poses] poses to test (default all). A pose found dominated is not
    tested again, so the work shrinks as the nearest offsets remove most poses."""
    h, w = shape
    t = np_as_u64(table)  # uint64 words: half the operations per test
    count = np_popcount(t)  # a strict subset has fewer cells: pairs without that are not tested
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
        fewer = count[p_idx] < count[q_idx]
        p_idx, q_idx = p_idx[fewer], q_idx[fewer]
        hit = ~np.any(t[p_idx] & ~t[q_idx], axis=1)  # p within q and smaller: a strict subset
        out[p_idx[hit]] = True
    return out


def first_of_each_row(rows) -> np.ndarray:
    """bool[N]: row i is the first occurrence of its value in ``rows`` (uint32[N, W]); what
    ``np.unique(rows, axis=0, return_index=True)`` finds, without its lexicographic sort of whole
    rows (slow on a table's long rows). Rows are grouped by a 64-bit hash, every row is compared with the
    first of its group, and a collision (never seen; possible in principle) falls back to np.unique."""
    rows = np.ascontiguousarray(rows, np.uint32)
    mult = np.random.default_rng(0).integers(1, 2**63, size=rows.shape[1], dtype=np.uint64) | np.uint64(1)
    with np.errstate(over="ignore"):
        digest = (rows.astype(np.uint64) * mult).sum(axis=1, dtype=np.uint64)  # wraps mod 2**64
    order = np.lexsort((np.arange(len(rows)), digest))  # by hash, then by index
    sorted_digest = digest[order]
    starts = np.r_[True, sorted_digest[1:] != sorted_digest[:-1]]
    first = order[starts]
    leader = first[np.cumsum(starts) - 1]  # the first row of each row's hash group
    out = np.zeros(len(rows), bool)
    if np.array_equal(rows[order], rows[leader]):
        out[first] = True
    else:
        out[np.unique(rows, axis=0, return_index=True)[1]] = True
    return out


def _csr_of_bits(rows: np.ndarray, n_cols: int) -> sp.csr_matrix:
    """CSR bool (len(rows), n_cols) of packed bit rows (np.packbits layout), built straight from
    the row-major positions of the set bits: ``sp.csr_matrix(dense)`` builds the same matrix
    through COO and spends over a second on a 60 x 60 map."""
    dense = np.unpackbits(rows, axis=1, count=n_cols).view(bool)
    flat = np.flatnonzero(dense)  # row-major: each row's columns ascending, as CSR keeps them
    idx = np.int32 if max(len(flat), n_cols) < 2**31 else np.int64
    indptr = np.zeros(len(rows) + 1, idx)
    np.cumsum(np.count_nonzero(dense, axis=1), out=indptr[1:])
    return sp.csr_matrix((np.ones(len(flat), bool), (flat % n_cols).astype(idx), indptr), shape=dense.shape)


def reduce_instance(table, grid, *, radius: int = 4) -> CoverInstance:
    """Build and reduce the instance of one map. ``table``: uint32[H * W * n_dirs, words] (see
    :func:`jaxlidar.visibility.visibility_table`; n_dirs is read off its shape); ``grid``:
    bool[H, W], True = obstacle."""
    table, grid, n_dirs = check_table(table, grid)
    check_int(radius, "radius", 0)
    h, w = grid.shape
    seeing = table.any(axis=1)
    keep = first_of_each_row(table) & seeing
    n_unique = int(keep.sum())
    keep &= ~strictly_dominated(table, (h, w), n_dirs, radius, candidates=keep)
    poses = np.flatnonzero(keep)

    free = ~grid.reshape(-1)
    cols = np_unpack_bits(table[poses], h * w)[:, free]  # (P, n_free): kept pose sees free cell
    signatures = np.packbits(cols.T, axis=1)  # one row per free cell: which kept poses see it
    groups, weights = np.unique(signatures, axis=0, return_counts=True)
    incidence = _csr_of_bits(groups, len(poses))
    stats = dict(
        poses=len(table),
        seeing=int(seeing.sum()),
        unique=n_unique,
        kept=len(poses),
        free_cells=int(free.sum()),
        groups=len(groups),
        nonzeros=int(incidence.nnz),
    )
    return CoverInstance(
        poses=poses,
        incidence=incidence,
        weights=weights.astype(np.int64),
        n_free=int(free.sum()),
        stats=stats,
        source=source_of(table, grid),
    )
