"""The memory module every builder, command and learner asks: the budget in force
(:func:`memory_budget`, ``JAXLIDAR_MEMORY_BUDGET_MB``) and the byte estimates checked against it
before any compute: the dense table and its build, the streamed line-of-sight sets, a site
search's arrays and the solvers' copies of a table, and IQL's Q-tables."""

from __future__ import annotations

import contextlib
import contextvars
import os

import jax

from jaxlidar.validation import check_int
from jaxlidar.visibility.bits import n_words
from jaxlidar.visibility.sensor import SensorConfig


def table_bytes(shape: tuple[int, int], n_dirs: int) -> int:
    """Bytes of the visibility table of a map of ``shape``: a bit row per pose."""
    return shape[0] * shape[1] * n_dirs * n_words(shape[0] * shape[1]) * 4


TABLE_CHUNK_BYTES = 2**29  # the builder's working set per chunk of source rows (one chunk at 60 x 60)


def _chunk_bytes_per_row(shape, cfg: SensorConfig) -> int:
    """Working bytes of one source row of the table build: per (source, target) pair the line-of-
    sight word, the heading-mask words and a bool per heading (an upper estimate: XLA fuses most)."""
    h, w = shape
    n_dw = -(-cfg.n_dirs // 32)
    return w * h * w * (cfg.n_dirs + 4 * n_dw + 8)


def table_rows_per_chunk(shape, cfg: SensorConfig) -> int:
    """Source rows per step of the table build: the largest divisor of H whose working set stays
    within :data:`TABLE_CHUNK_BYTES` (at least 1). Any value gives the same table (tested)."""
    per_row = _chunk_bytes_per_row(shape, cfg)
    return max(r for r in range(1, shape[0] + 1) if shape[0] % r == 0 and (r == 1 or r * per_row <= TABLE_CHUNK_BYTES))


def table_build_bytes(shape: tuple[int, int], cfg: SensorConfig) -> int:
    """An upper estimate of the memory :func:`visibility_table` needs for one map: twice the table,
    the packed line of sight by offset and its shifted free masks, and one chunk's working set
    (``python -m experiments.bench_visibility`` prints it beside the build's peak memory)."""
    h, w = shape
    los = (2 * h - 1) * (2 * w - 1) * h * n_words(w) * 4
    return (
        2 * table_bytes(shape, cfg.n_dirs)
        + 2 * los
        + table_rows_per_chunk(shape, cfg) * _chunk_bytes_per_row(shape, cfg)
    )


_BUDGET = contextvars.ContextVar("jaxlidar_memory_budget", default=None)


@contextlib.contextmanager
def memory_budget(n_bytes: int):
    """Within the ``with`` block, :func:`memory_budget_bytes` is ``n_bytes`` (a whole number >= 1),
    whatever the environment says: a command's ``--memory-budget-mb``."""
    token = _BUDGET.set(check_int(n_bytes, "memory budget (bytes)", 1))
    try:
        yield
    finally:
        _BUDGET.reset(token)


def memory_budget_bytes() -> int:
    """The memory a table build may take: the :func:`memory_budget` in force, else
    ``JAXLIDAR_MEMORY_BUDGET_MB`` if set, else 9/10 of the default device's memory where it
    reports a limit (GPUs), else 3/4 of the host's physical memory (CPU devices live there)."""
    if _BUDGET.get() is not None:
        return _BUDGET.get()
    env = os.environ.get("JAXLIDAR_MEMORY_BUDGET_MB")
    if env is not None:
        try:
            return check_int(int(env), "JAXLIDAR_MEMORY_BUDGET_MB", 1) * 2**20
        except ValueError:
            raise ValueError(f"JAXLIDAR_MEMORY_BUDGET_MB must be a whole number of MiB >= 1, got {env!r}") from None
    stats = jax.local_devices()[0].memory_stats() or {}  # this process's: another's (multi-process) has no stats here
    if stats.get("bytes_limit"):
        return int(0.9 * stats["bytes_limit"])
    return int(0.75 * os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))


def check_table_memory(shape: tuple[int, int], cfg: SensorConfig) -> None:
    """ValueError before the build if the table of a map of ``shape`` would not fit the budget."""
    need, budget = table_build_bytes(shape, cfg), memory_budget_bytes()
    if need > budget:
        side = int((8 * budget / cfg.n_dirs) ** 0.25) + 1  # the table alone is (side^2)^2 n_dirs / 8 bytes
        while side > 1 and table_build_bytes((side, side), cfg) > budget:  # the largest square map that fits
            side -= 1
        raise ValueError(
            f"the visibility table of a {shape[0]} x {shape[1]} map needs about {need / 2**30:,.1f} GiB to build, "
            f"over the memory budget of {budget / 2**30:,.1f} GiB (JAXLIDAR_MEMORY_BUDGET_MB); maps up to about "
            f"{side} x {side} cells fit, or read each sensor's line of sight from runs of cells "
            "(EnvConfig(visibility='runs'))"
        )


LOS_SETS_CHUNK_BYTES = 32 * 2**20  # the bit sets of one chunk of positions, swept together before their runs are listed
CG_RESERVE_BYTES = 2**30  # the process itself (Python, NumPy, the search's arrays) beside a column generation's LP
SEARCH_BYTES_PER_POSE = 128  # a site search's per-pose arrays (rows, models, cells, sizes) and a pass's temporaries
# a site's table, its residual, the search's rows, the optimiser's 64-bit copy (2x) and its device copy
SOLVER_TABLE_COPIES = 6


def los_sets_chunk(shape, n_positions: int) -> int:
    """Positions swept together by :func:`~jaxlidar.visibility.los_sets.build`: as many bit sets
    of the map as :data:`LOS_SETS_CHUNK_BYTES` holds (at least 1)."""
    return max(1, min(n_positions, LOS_SETS_CHUNK_BYTES // (4 * n_words(shape[0] * shape[1]))))


def los_sets_bytes(shape, n_positions: int, n_spans: int, n_models: int = 1, n_dirs: int = 24) -> int:
    """Peak bytes of :func:`~jaxlidar.visibility.los_sets.build` for ``n_positions`` positions on a
    map of ``shape`` with ``n_spans`` runs of cells in sight in all
    (:func:`~jaxlidar.visibility.los_sets.estimate_spans`), for ``n_models`` models of ``n_dirs``
    headings: the runs, the starts, one chunk's bit sets and their counts, the models' heading
    masks and runs, and the masks' construction, one heading at a time (``geometry.heading_masks``:
    offsets, bearings and one heading's admission; then
    :func:`~jaxlidar.visibility.los_sets.heading_runs`): 64 bytes an offset, above the 51 that
    construction takes whatever n_dirs."""
    h, w = shape
    offsets = (2 * h - 1) * (2 * w - 1)
    chunk = los_sets_chunk(shape, n_positions) if n_positions else 0
    return (
        8 * n_spans
        + 16 * (n_positions + 1)
        + 2 * chunk * n_words(h * w) * 4
        + n_models * (-(-n_dirs // 32) + 2) * offsets * 4
        + 64 * offsets
    )


def q_table_bytes(k: int, n_states: int, n_actions: int) -> int:
    """Bytes of one copy of K float32 Q-tables of ``n_states`` x ``n_actions`` (IQL's)."""
    return 4 * k * n_states * n_actions
