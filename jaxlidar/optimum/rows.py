"""Rows sources: the visible sets of a placement problem's mountable poses, as the search and the
bounds read them (every row's gain given a cover, and the sets of some rows), from the dense
table (:class:`TableRows`) or from streamed line-of-sight sets (:class:`StreamedRows`), in the
same order and with the same counts. :class:`RowIndex` maps a global row to its place among them."""

from __future__ import annotations

import numpy as np

from jaxlidar.optimum import streamed
from jaxlidar.visibility import los_sets
from jaxlidar.visibility.bits import np_popcount


class RowIndex:
    """Global row -> its index in the search's sorted rows (a dict of a million poses would take
    about 100 MB; a binary search takes nothing)."""

    def __init__(self, rows: np.ndarray):
        self.rows = rows

    def get(self, r: int):
        i = int(np.searchsorted(self.rows, r))
        return i if i < len(self.rows) and self.rows[i] == r else None

    def __contains__(self, r: int) -> bool:
        return self.get(r) is not None

    def __getitem__(self, r: int) -> int:
        i = self.get(r)
        if i is None:
            raise KeyError(r)
        return i


class TableRows:
    """The mountable rows of the residual table (global rows ``rows``), as :class:`Search` reads
    them: every row's gain given a cover, and the visible sets of some rows."""

    def __init__(self, residual: np.ndarray, rows: np.ndarray):
        self.t = residual[rows]
        self.words = residual.shape[1]

    def gains(self, covered) -> np.ndarray:
        return np_popcount(self.t & ~covered)

    def sets(self, idx) -> np.ndarray:
        return self.t[np.asarray(idx, np.int64)]


class StreamedRows:
    """The same rows, in the same order, from streamed line-of-sight sets (:func:`build_sets`):
    a gain pass is one Numba pass over every mountable cell's uncovered cells in sight."""

    def __init__(self, sets: los_sets.LosSets):
        self.los = sets
        self.words = sets.words

    def gains(self, covered) -> np.ndarray:
        return streamed.gains(self.los, covered).reshape(-1)

    def sets(self, idx) -> np.ndarray:
        per = self.los.poses_per_position
        out = np.zeros((len(idx), self.words), np.uint32)
        for j, i in enumerate(np.asarray(idx, np.int64).reshape(-1)):
            out[j] = streamed.pose_set(self.los, int(i) // per, int(i) % per)
        return out
