"""Classical heuristics for max coverage (Eq. 2): lazy greedy, greedy completion and 1-swap.

* :func:`lazy_greedy` - the static greedy of Eq. 7 (same picks, same lowest-index tie-break as
  :func:`jaxlidar.learners.greedy.static_greedy`) with lazy evaluation: a marginal gain only shrinks
  as the cover grows, so a stale gain is an upper bound and poses whose bound is already below the
  best are never re-scored. Host NumPy; it reports how many gains it evaluated.
* :func:`greedy_completion` - extends a partial placement greedily to K poses.
* :func:`swap_search` - from any K poses, repeatedly applies the best single swap (one pose out,
  any pose in) while it strictly raises coverage; it stops at a 1-swap local optimum. Jitted JAX:
  one swap round is K popcounts over the whole table.
* :func:`greedy_then_swap` - lazy greedy followed by 1-swap: the "Greedy + 1-swap" baseline.

The jitted ones take the table already on the device (``jax.device_put(table)`` once per map) or
a host array, which is then uploaded on each call.
"""

from __future__ import annotations

import dataclasses
import time

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from jaxlidar.optimum.table import check_rows, digest
from jaxlidar.validation import check_int
from jaxlidar.visibility.bits import popcount


def _device_table(table) -> jax.Array:
    """The table on the device: a device array as it is (no copy), a host array uploaded."""
    if isinstance(table, jax.Array):
        if table.ndim != 2 or table.dtype != jnp.uint32:
            raise ValueError(f"table must be uint32[n_poses, words], got {table.dtype}{table.shape}")
        return table
    return jax.device_put(check_rows(table, 1))


def lazy_greedy(table, k: int, batch: int = 4096) -> tuple[np.ndarray, int, int]:
    """(rows int64[k] in pick order, covered cells, gain evaluations). ``table`` uint32[n_poses, words].

    ``bound[p]`` is p's gain when last scored, an upper bound on its gain now. A round takes the
    pose with the largest bound (lowest row on ties) once that bound is fresh; until then it
    re-scores the ``batch`` largest stale bounds at once. A fresh maximum is the true maximum
    gain, and no lower row can tie it (its bound would tie too and argmax would pick it), so the
    picks are exactly static greedy's.
    """
    table = check_rows(table, k)
    check_int(batch, "batch", 1)
    bound = np.bitwise_count(table).sum(axis=1, dtype=np.int64)
    fresh = np.ones(len(table), bool)
    covered = np.zeros(table.shape[1], np.uint32)
    picks, evaluations = [], len(table)
    while len(picks) < k:
        best = int(np.argmax(bound))
        if fresh[best]:
            picks.append(best)
            covered |= table[best]
            fresh[:] = False
            continue
        stale = np.flatnonzero(~fresh)
        if len(stale) > batch:
            stale = stale[np.argpartition(-bound[stale], batch - 1)[:batch]]
        bound[stale] = np.bitwise_count(table[stale] & ~covered).sum(axis=1, dtype=np.int64)
        fresh[stale] = True
        evaluations += len(stale)
    return np.array(picks, np.int64), int(np.bitwise_count(covered).sum()), evaluations


@struct.dataclass
class SwapResult:
    """rows int32[K] the final poses (table rows); covered int32 cells they cover; swaps int32
    swaps applied; local_optimum bool: no single swap raises coverage (False only if max_swaps hit)."""

    rows: jax.Array
    covered: jax.Array
    swaps: jax.Array
    local_optimum: jax.Array


def _union(table, rows, skip):
    """OR of table[rows[j]] over j != skip (skip = -1: all)."""
    keep = jnp.arange(rows.shape[0]) != skip
    return jax.lax.reduce(jnp.where(keep[:, None], table[rows], 0), jnp.uint32(0), jax.lax.bitwise_or, (0,))


@jax.jit
def _swap_round(table, rows):
    """Best single swap: (slot, new row, covered after it), ties to the lowest slot then row."""

    def per_slot(i):
        rest = _union(table, rows, i)
        total = popcount(rest) + popcount(table & ~rest[None])  # (n_poses,)
        best = jnp.argmax(total)
        return best, total[best]

    best_rows, best_cov = jax.vmap(per_slot)(jnp.arange(rows.shape[0]))
    slot = jnp.argmax(best_cov)
    return slot, best_rows[slot], best_cov[slot]


def swap_search(table, rows, max_swaps: int = 1_000) -> SwapResult:
    """1-swap local search from table rows ``rows`` int[K] (``table`` uint32[n_poses, words], on
    the device or on the host)."""
    table = _device_table(table)
    rows = np.asarray(rows)
    if rows.ndim != 1 or len(rows) < 1 or (rows < 0).any() or (rows >= table.shape[0]).any():
        raise ValueError(
            f"rows must be a 1-D array of K >= 1 table rows in [0, {table.shape[0] - 1}], got {rows.tolist()}"
        )
    check_int(max_swaps, "max_swaps", 0)
    return _swap_loop(table, jax.device_put(rows.astype(np.int32)), jax.device_put(np.int32(max_swaps)))


@jax.jit
def _swap_loop(table, rows, max_swaps):
    def cond(c):
        return ~c.local_optimum & (c.swaps < max_swaps)

    def body(c):
        slot, new, cov = _swap_round(table, c.rows)
        better = cov > c.covered
        return SwapResult(
            rows=jnp.where(better, c.rows.at[slot].set(new.astype(jnp.int32)), c.rows),
            covered=jnp.maximum(cov, c.covered),
            swaps=c.swaps + better,
            local_optimum=~better,
        )

    start = SwapResult(
        rows=rows, covered=popcount(_union(table, rows, -1)), swaps=jnp.int32(0), local_optimum=jnp.bool_(False)
    )
    return jax.lax.while_loop(cond, body, start)


@jax.jit
def _extend(table: jax.Array, covered: jax.Array) -> jax.Array:
    """One greedy step: the row with the largest gain over ``covered`` (lowest row on ties)."""
    return jnp.argmax(popcount(table & ~covered[None]))


def greedy_completion(table: np.ndarray, rows, k: int, table_dev=None) -> list:
    """``rows`` extended greedily to k poses (``table_dev``: the same table on the device, if
    already there)."""
    table = check_rows(table, k)
    table_dev = _device_table(table if table_dev is None else table_dev)
    covered = np.bitwise_or.reduce(table[list(rows)], axis=0) if len(rows) else np.zeros(table.shape[1], np.uint32)
    rows = [int(r) for r in rows]
    while len(rows) < k:
        nxt = int(_extend(table_dev, jax.device_put(covered)))
        rows.append(nxt)
        covered = covered | table[nxt]
    return rows


@dataclasses.dataclass(frozen=True)
class GreedySwap:
    """greedy_rows int64[K] lazy greedy's picks and greedy_cells what they cover; swap the
    1-swap local search from them; seconds the wall time of both; table the digest of the table
    searched (:func:`~jaxlidar.optimum.table.digest`)."""

    greedy_rows: np.ndarray
    greedy_cells: int
    swap: SwapResult
    seconds: float
    table: str


def greedy_then_swap(table, k: int, table_dev=None) -> GreedySwap:
    """Lazy static greedy, then 1-swap from its picks (``table_dev`` as in :func:`greedy_completion`)."""
    t0 = time.perf_counter()
    rows, cells, _ = lazy_greedy(table, k)
    swap = swap_search(table if table_dev is None else table_dev, rows)
    jax.block_until_ready(swap)
    return GreedySwap(
        greedy_rows=rows,
        greedy_cells=cells,
        swap=swap,
        seconds=time.perf_counter() - t0,
        table=digest(check_rows(table)),
    )
