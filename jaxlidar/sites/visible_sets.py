"""A problem's visible sets, and the memory plan that picks how they are held.

**Tables** (:func:`build_table`). Each model gets a visibility table in the standard layout (a
row per pose of the grid), computed only for mountable cells
(:func:`~jaxlidar.visibility.visibility_rows`; the other rows are zero, so no solver can gain by
them) and cut to the target cells that the pre-placed sensors leave uncovered
(:func:`residual_table`). Max coverage on that table *is* the site's problem, so the certified
optimiser's certificate is the site's. Several models share one table with their headings side
by side: row ``(r W + c) M n_dirs + m n_dirs + d`` is model m at pose (r, c, d).

**Streamed** (:func:`build_sets`, chosen by :func:`visibility_plan` where the table does not fit
the memory budget): one line-of-sight set per mountable cell, every model's headings applied
while counting (:mod:`jaxlidar.visibility.los_sets`, the table's counts exactly).

:func:`search_of` is the rule-keeping search over either (:mod:`jaxlidar.optimum.search`)."""

from __future__ import annotations

import numpy as np

from jaxlidar.optimum.search import Search
from jaxlidar.sites.methods import TABLE_LEARNERS
from jaxlidar.sites.problem import SiteProblem
from jaxlidar.visibility import los_sets, memory, memory_budget_bytes, pose_of, visibility_rows
from jaxlidar.visibility.bits import n_words, np_pack_bits, np_unpack_bits


def site_table_bytes(problem: SiteProblem) -> int:
    """Bytes of the problem's table: a row per (cell, model, heading)."""
    return memory.table_bytes(problem.grid.shape, len(problem.sensors) * problem.n_dirs)


def check_site_table(problem: SiteProblem) -> None:
    """ValueError if the problem's table, with the copies the solvers make of it, would not fit
    the memory budget (:func:`~jaxlidar.visibility.memory_budget_bytes`)."""
    need, budget = table_need(problem), memory_budget_bytes()
    if need > budget:
        raise ValueError(
            f"the site's table needs about {need / 2**20:,.0f} MiB with the solvers' copies "
            f"(a {problem.grid.shape[0]} x {problem.grid.shape[1]} map, {len(problem.sensors)} model(s) x "
            f"{problem.n_dirs} headings), over the "
            f"memory budget of {budget / 2**20:,.0f} MiB: use a coarser cell, fewer headings or a larger budget "
            f"(--memory-budget-mb, JAXLIDAR_MEMORY_BUDGET_MB)"
        )


def table_need(problem: SiteProblem) -> int:
    # the table, its residual, the search's rows, the optimiser's 64-bit copy (2x) and its device copy
    return memory.SOLVER_TABLE_COPIES * site_table_bytes(problem)


def sets_bytes(problem: SiteProblem) -> int:
    """Bytes the streamed path takes at its peak: the sets and the models' heading masks while
    they are built (:func:`~jaxlidar.visibility.memory.los_sets_bytes`, for the runs of cells in sight
    that :func:`~jaxlidar.visibility.los_sets.estimate_spans` estimates from a sample of the mountable
    cells), then the search's arrays and a gain pass's temporaries
    (:data:`~jaxlidar.visibility.memory.SEARCH_BYTES_PER_POSE`
    a pose)."""
    return _sets_plan(problem, residual_target(problem))[1]


def _sets_plan(problem: SiteProblem, target: np.ndarray) -> tuple[int, int]:
    # (the estimated runs of cells in sight, the bytes of sets_bytes); 8 bytes a run on top of the rest
    n_spans = los_sets.estimate_spans(problem.grid, model_configs(problem), np.argwhere(problem.mount), target=target)
    return n_spans, _sets_fixed_bytes(problem) + 8 * n_spans


def _sets_fixed_bytes(problem: SiteProblem) -> int:
    # what the streamed path takes whatever the cells in sight: 8 bytes a run of them come on top
    n_mount, m = int(problem.mount.sum()), len(problem.sensors)
    return (
        memory.los_sets_bytes(problem.grid.shape, n_mount, 0, m, problem.n_dirs)
        + memory.SEARCH_BYTES_PER_POSE * n_mount * m * problem.n_dirs
    )


def residual_target(problem: SiteProblem) -> np.ndarray:
    # bool[H, W]: what a placed sensor can still add, the target cells the pre-placed ones leave uncovered
    return residual_cover(problem, fixed_rows(problem))[1].reshape(problem.grid.shape)


def visibility_plan(problem: SiteProblem, method: str = "optimum", objective: str = "coverage") -> tuple[str, int]:
    """("table", bytes) where the dense table, with the solvers' copies, fits the memory budget;
    else ("streamed", bytes): the site's visible sets as one line-of-sight set per mountable cell
    (:mod:`jaxlidar.visibility.los_sets`), where those fit. ValueError, before anything is built,
    where neither fits, or where ``method`` / ``objective`` needs the table and it does not fit
    (the learners train on it; the worst-failure search reads it whole). On the streamed path
    ``method="optimum"`` is greedy + 1-swap and the streamed Lagrangian bound (no certified
    optimiser, no exact reduction: they read every pose's set side by side)."""
    budget = memory_budget_bytes()
    if table_need(problem) <= budget:
        return "table", table_need(problem)
    needs_table = ([f"--method {method}"] if method in TABLE_LEARNERS else []) + (
        [f"--objective {objective}"] if objective != "coverage" else []
    )
    if needs_table:
        raise ValueError(
            f"{' with '.join(needs_table)} needs the site's dense table, about {table_need(problem) / 2**20:,.0f} "
            "MiB with "
            f"the solvers' copies, over the memory budget of {budget / 2**20:,.0f} MiB: use a coarser cell, fewer "
            f"headings or a larger budget (--memory-budget-mb, JAXLIDAR_MEMORY_BUDGET_MB); the coverage objective "
            f"with --method greedy or optimum streams the visible sets instead"
        )
    return "streamed", check_sets_memory(problem)[1]


def check_sets_memory(problem: SiteProblem, target: np.ndarray | None = None) -> tuple[int, int]:
    """(the estimated runs of cells in sight, :func:`sets_bytes`) of the problem, whose
    :func:`residual_target` ``target`` is if given; ValueError if the bytes would not fit the
    memory budget."""
    (n_spans, need), budget = (
        _sets_plan(problem, residual_target(problem) if target is None else target),
        memory_budget_bytes(),
    )
    if need > budget:
        raise ValueError(
            f"the site's visible sets need about {need / 2**20:,.0f} MiB even streamed (one line-of-sight set per "
            f"mountable cell: {int(problem.mount.sum()):,} of them on {problem.grid.shape[0]} x "
            f"{problem.grid.shape[1]} "
            f"cells), over the memory budget of {budget / 2**20:,.0f} MiB: use a coarser cell, a tighter mount rule "
            f"or a larger budget (--memory-budget-mb, JAXLIDAR_MEMORY_BUDGET_MB)"
        )
    return n_spans, need


def build_sets(problem: SiteProblem, on_swept=None) -> los_sets.LosSets:
    """The problem's visible sets, streamed (:func:`visibility_plan`): one line-of-sight set per
    mountable cell (row-major, the table's order), cut to the target cells the pre-placed sensors
    leave uncovered (what a placed sensor can still add), every model's heading masks beside.
    ValueError before building if their estimate would not fit the memory budget
    (:func:`check_sets_memory`), and while building if the sets themselves outgrow it.
    ``on_swept(n)``: called as the mountable cells' lines of sight are swept (n done so far)."""
    target = residual_target(problem)
    n_spans, need = check_sets_memory(problem, target)
    most = (
        memory_budget_bytes() - need
    ) // 8 + n_spans  # the runs the budget holds (need counts 8 bytes a planned run)
    return los_sets.build(
        problem.grid,
        model_configs(problem),
        np.argwhere(problem.mount),
        target=target,
        capacity=n_spans,
        max_spans=most,
        on_swept=on_swept,
    )


def model_configs(problem: SiteProblem) -> list:
    """Each model's SensorConfig on the problem's cells and headings."""
    return [m.config(problem.site.frame.resolution, problem.n_dirs) for m in problem.models]


def build_table(problem: SiteProblem) -> np.ndarray:
    """uint32[H W M n_dirs, words]: every model's visible sets cut to the target cells, zero off
    the mount mask (the module docstring gives the layout). ValueError before building if it
    would not fit the memory budget (:func:`check_site_table`)."""
    check_site_table(problem)
    h, w = problem.grid.shape
    m, n_dirs = len(problem.sensors), problem.n_dirs
    words = n_words(h * w)
    positions = np.argwhere(problem.mount)
    target_bits = np_pack_bits(problem.target.reshape(-1))
    table = np.zeros((h * w, m, n_dirs, words), np.uint32)
    cells = positions[:, 0] * w + positions[:, 1]
    for j, cfg in enumerate(model_configs(problem)):
        rows = visibility_rows(problem.grid, cfg, positions)
        table[cells, j] = rows.reshape(len(positions), n_dirs, words) & target_bits
    return table.reshape(h * w * m * n_dirs, words)


def sensor_rows(problem: SiteProblem, sensors) -> np.ndarray:
    """uint32[len(sensors), words]: the visible sets of ``sensors`` [(SensorModel, (r, c, d))],
    cut to the target cells (the table's rows of those poses, built one position at a time)."""
    out = np.zeros((len(sensors), n_words(problem.grid.size)), np.uint32)
    target_bits = np_pack_bits(problem.target.reshape(-1))
    for i, (model, pose) in enumerate(sensors):
        rows = visibility_rows(problem.grid, model.config(problem.site.frame.resolution, problem.n_dirs), [pose[:2]])
        out[i] = rows[pose[2]] & target_bits
    return out


def fixed_rows(problem: SiteProblem) -> np.ndarray:
    """uint32[n_fixed, words]: the pre-placed sensors' visible sets, cut to the target cells."""
    return sensor_rows(problem, [(f.model, f.pose) for f in problem.fixed])


def residual_table(
    problem: SiteProblem, table: np.ndarray, fixed: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(``table`` cut to what the pre-placed sensors leave uncovered: what a placed sensor can
    still add, bool[H W] the target cells they leave). ``fixed``: :func:`fixed_rows` if built."""
    cover, targets = residual_cover(problem, fixed_rows(problem) if fixed is None else fixed)
    return table & ~cover, targets


def residual_cover(problem: SiteProblem, fixed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(uint32[words] what the pre-placed sensors' rows ``fixed`` cover, bool[H W] the target
    cells they leave uncovered)."""
    cover = np.bitwise_or.reduce(fixed, axis=0) if len(fixed) else np.zeros(n_words(problem.grid.size), np.uint32)
    return cover, problem.target.reshape(-1) & ~np_unpack_bits(cover, problem.grid.size)


def mountable_rows(problem: SiteProblem) -> np.ndarray:
    """int64[n_mount M n_dirs]: the table's rows of every pose on a mountable cell, in order."""
    stride = len(problem.sensors) * problem.n_dirs
    cells = np.flatnonzero(problem.mount.reshape(-1))
    return (cells[:, None] * stride + np.arange(stride)[None]).reshape(-1)


def placed_sets(problem, table, rows) -> np.ndarray:
    """uint32[K, words]: the visible sets of placement ``rows`` (global) cut to the target cells:
    the table's rows, or (streamed) each sensor's built again from its pose."""
    rows = np.asarray(rows, np.int64)
    if table is not None:
        return table[rows]
    pose = pose_of(rows, problem.grid.shape[1], len(problem.sensors) * problem.n_dirs, height=problem.grid.shape[0])
    return sensor_rows(
        problem, [(problem.models[int(d) // problem.n_dirs], (r, c, int(d) % problem.n_dirs)) for r, c, d in pose]
    )


def search_of(problem: SiteProblem, source) -> Search:
    """The rule-keeping search (:class:`~jaxlidar.optimum.search.Search`) of ``problem`` over the
    rows source ``source`` of its mountable poses (:func:`mountable_rows`)."""
    return Search(
        source,
        mountable_rows(problem),
        shape=problem.grid.shape,
        n_models=len(problem.sensors),
        n_dirs=problem.n_dirs,
        quota=[n for _, n in problem.sensors],
        min_spacing=problem.min_spacing,
        fixed_rc=[f.pose[:2] for f in problem.fixed],
    )
