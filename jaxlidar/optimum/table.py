"""The checks and exact counts every optimiser shares: a table against its grid, and what a
placement (a set of table rows) covers.

A table is ``uint32[H * W * n_dirs, ceil(H * W / 32)]`` as :func:`jaxlidar.visibility.visibility_table`
builds it; ``n_dirs`` is read off its shape, never assumed.
"""

from __future__ import annotations

import hashlib

import numpy as np

from jaxlidar.validation import check_grid, check_int
from jaxlidar.visibility import check_table_sees_free_cells_only, table_n_dirs
from jaxlidar.visibility.bits import np_popcount, np_unpack_bits


def check_rows(table, k: int | None = None) -> np.ndarray:
    """A uint32[n_poses, words] table of bit rows as NumPy (``k``, if given, in [1, n_poses])."""
    table = np.asarray(table)
    if table.ndim != 2 or table.dtype != np.uint32:
        raise ValueError(f"table must be uint32[n_poses, words], got {table.dtype}{table.shape}")
    if k is not None:
        check_int(k, "k", 1, table.shape[0])
    return table


def check_table(table, grid, k: int | None = None) -> tuple[np.ndarray, np.ndarray, int]:
    """(table uint32 NumPy, grid bool NumPy, n_dirs) after checking that the table fits the grid
    and, if ``k`` is given, that K distinct poses on free cells exist (1 <= k <= their number)."""
    grid = check_grid(grid)
    table = check_rows(table)
    n_dirs = table_n_dirs(table, grid.shape)
    check_table_sees_free_cells_only(table, grid)
    if k is not None:
        n_poses = int((~grid).sum()) * n_dirs  # every pose on a free cell sees at least its own cell
        check_int(k, "k", 1, n_poses)
    return table, grid, n_dirs


def digest(array) -> str:
    """A short content digest of one array (shape, dtype and bytes): what a derived result records
    of its input, so that handing it back with another table or grid is refused, not trusted."""
    arr = np.ascontiguousarray(array)
    h = hashlib.sha1(f"{arr.dtype.str}{arr.shape}".encode(), usedforsecurity=False)
    h.update(memoryview(arr).cast("B") if arr.size else b"")
    return h.hexdigest()[:20]


def source_of(table, grid) -> str:
    """The digest of a (table, grid) pair: every certified result carries the one it came from."""
    return source_of_digests(digest(table), digest(grid))


def source_of_digests(table_digest: str, grid_digest: str) -> str:
    """:func:`source_of` from digests already taken (a heuristic result keeps its table's)."""
    return f"table {table_digest}, grid {grid_digest}"


def check_source(what: str, recorded: str, expected: str) -> None:
    """ValueError unless ``what`` (an instance, a pair scan, a result...) was computed from the
    table and grid now given."""
    if recorded != expected:
        raise ValueError(
            f"{what} was computed from another table or grid ({recorded}) than the one given ({expected}); "
            f"compute it from this table and grid"
        )


def placement_counts(table: np.ndarray, rows, n_cells: int) -> np.ndarray:
    """int[n_cells]: how many of the poses ``rows`` see each cell (repeats count twice)."""
    return np_unpack_bits(np.asarray(table)[np.asarray(rows, np.int64)], n_cells).sum(axis=0)


def covered_cells(table: np.ndarray, rows) -> int:
    """The number of cells seen by at least one of the poses ``rows``."""
    return int(np_popcount(np.bitwise_or.reduce(np.asarray(table)[np.asarray(rows, np.int64)], axis=0)))


def coverage_overlap(table, rows, n_cells: int, n_free: int) -> tuple[int, float, float]:
    """(covered cells, C, O) of Eq. 4 for the poses ``rows``."""
    counts = placement_counts(table, rows, n_cells)
    covered, multi = int((counts >= 1).sum()), int((counts >= 2).sum())
    return covered, covered / n_free, (multi / covered if covered else 0.0)


def distinct_rows(table: np.ndarray, rows, k: int) -> np.ndarray:
    """``rows`` without repeats, filled up to ``k`` distinct rows with the lowest rows that see
    something (coverage can only rise). int64[k] in the order given, fillers last."""
    out = list(dict.fromkeys(int(r) for r in rows))[:k]
    if len(out) < k:
        taken = set(out)
        for r in np.flatnonzero(table.any(axis=1)):
            if int(r) not in taken:
                out.append(int(r))
                if len(out) == k:
                    break
    return np.asarray(out, np.int64)
