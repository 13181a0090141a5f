"""Placing real sensors on a real site, with a proven bound: the problem and its solution.

**The problem** (:func:`make_problem`): a :class:`~jaxlidar.sites.Site`, the sensors to place as
(model, count) pairs (K = the sum), and the rules:

* ``mount`` bool[H, W]: cells where a sensor may stand (default every free cell);
* ``target`` bool[H, W]: the cells whose coverage counts; C and O (Eq. 4) are over these cells
  only (default every free cell, the paper's setting);
* ``fixed``: pre-placed sensors, which count toward coverage and overlap and are not moved;
* ``min_spacing``: the least distance between the centres of two sensors' cells (placed ones, and
  placed to pre-placed ones), in cells. Whatever the spacing, one sensor per cell.

**Tables.** Each model gets a visibility table in the standard layout (a row per pose of the
grid), computed only for mountable cells (:func:`~jaxlidar.visibility.visibility_rows`; the other
rows are zero, so no solver can gain by them) and cut to the target cells that the pre-placed
sensors leave uncovered. Max coverage on that table *is* the site's problem, so the certified
optimiser's certificate is the site's. Several models share one table with their headings side
by side: row ``(r W + c) M n_dirs + m n_dirs + d`` is model m at pose (r, c, d).

**Solving** (:func:`solve`):

* ``method="optimum"`` with one model and no spacing: the certified optimiser
  (:func:`~jaxlidar.optimum.certified.max_coverage`), its placement and its bound.
* otherwise a placement that keeps every rule (counts per model, spacing) from greedy followed by
  1-swap within each model, and a bound that holds under the rules: the submodular bound
  f(OPT) <= f(A) + sum over models m of the k_m largest marginal gains of model m's poses given A,
  minimised over every placement A the search visits (rules only remove placements, so the bound
  ignores spacing); with one model and ``method="optimum"`` also the optimiser's bound for the
  problem without spacing, and its placement where it keeps the spacing; then, unless that proves
  the placement optimal, the HiGHS MILP with a budget per model (:func:`_partition_bound`) where
  the reduced instance is small enough, its Lagrangian relaxation
  (:mod:`jaxlidar.optimum.lagrangian`) where it is not. The smallest bound is kept.
* ``method="greedy"``: the greedy placement alone, with the submodular bound.
* **Streamed** (:func:`build_sets`, chosen by :func:`visibility_plan` where the table does not fit
  the memory budget): the same search over one line-of-sight set per mountable cell, every
  model's headings applied while counting (:mod:`jaxlidar.optimum.streamed`, the table's counts
  exactly); ``"optimum"`` then bounds by the Lagrangian relaxation over every mountable pose
  (:func:`_streamed_bound`: multipliers from the LP over a working set of poses, then
  subgradient steps) in what is left of the time limit, and between the two a pair swap and kicks
  over the poses the LP uses (:mod:`jaxlidar.optimum.support_swap`) may find a better placement. The learners and the
  worst-failure objective need the table.
* ``method="iql"`` / ``"dqn"``: the paper's learner trained on the site's own table
  (:mod:`jaxlidar.sites.learners`, one run of the paper's budget from ``seed``), its placement
  made to keep the rules, with the submodular bound.
* ``method="learned"``: the gain network trained on random maps
  (:mod:`jaxlidar.gain.construct`, the packaged one unless ``network`` says), placing
  sensors one after another under the rules with ``verify`` positions a step checked by exact
  line of sight: no training and no table for the placement (milliseconds); the table or the
  streamed sets are still built for the submodular bound. One sensor model, of the network's
  headings and field of view (ranges may differ: the check is exact).

Coverage, overlap and single-failure robustness of the result are recounted from the tables.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
import scipy.ndimage as ndi
import scipy.sparse as sp

from jaxlidar.visibility.bits import n_words, np_pack_bits, np_popcount, np_unpack_bits
from jaxlidar.optimum import streamed
from jaxlidar.visibility import los_sets
from jaxlidar.optimum.certified import max_coverage, milp_upper_bound
from jaxlidar.optimum.instance import first_of_each_row, reduce_instance, strictly_dominated
from jaxlidar.optimum.column_generation import STOPS, column_generation_bound
from jaxlidar.optimum.lagrangian import descend, lagrangian_bound
from jaxlidar.optimum.support_swap import support_swap
from jaxlidar.sites.sensors import PRESETS, SensorModel
from jaxlidar.sites.site_map import Site
from jaxlidar.validation import check_int, check_real, check_type
from jaxlidar.visibility import check_pose, memory_budget_bytes, pose_index, pose_of, visibility_rows
from jaxlidar.visibility import table_bytes as visibility_table_bytes

METHODS = ("optimum", "greedy", "iql", "dqn", "learned")
LEARNED = ("iql", "dqn")  # jaxlidar.sites.learners's (imported when used: Flax and optax are for them only)
VERIFY = 32  # method "learned": positions a step whose exact line of sight decides (gain.place)
MAX_N_DIRS = 360
OBJECTIVES = ("coverage", "worst-failure")


@dataclasses.dataclass(frozen=True)
class FixedSensor:
    """A pre-placed sensor: its model and cell pose (r, c, d)."""

    model: SensorModel
    pose: tuple[int, int, int]


@dataclasses.dataclass(frozen=True, eq=False)
class SiteProblem:
    """A validated placement problem (see the module docstring); build it with :func:`make_problem`.

    grid bool[H, W]: what the visibility sees as obstacles (the site's, unknown cells as chosen);
    mount, target bool[H, W] (both within the free cells); sensors ((model, count), ...); fixed
    (FixedSensor, ...); min_spacing cells; n_dirs headings per model."""

    site: Site
    grid: np.ndarray
    sensors: tuple[tuple[SensorModel, int], ...]
    mount: np.ndarray
    target: np.ndarray
    fixed: tuple[FixedSensor, ...]
    min_spacing: float
    n_dirs: int

    @property
    def k(self) -> int:
        return sum(n for _, n in self.sensors)

    @property
    def models(self) -> tuple[SensorModel, ...]:
        return tuple(m for m, _ in self.sensors)

    @property
    def models_by_name(self) -> dict[str, SensorModel]:
        """Every model in the problem, placed or pre-placed, by name (names are unique: checked)."""
        return {m.name: m for m in self.models} | {f.model.name: f.model for f in self.fixed}


def mount_near_walls(grid, distance_cells: float) -> np.ndarray:
    """bool[H, W]: free cells whose centre lies within ``distance_cells`` of an obstacle cell's
    centre (Euclidean; a cell beside a wall is 1 away, diagonal 1.41). The grid's edge is not a
    wall: draw walls as obstacles (unknown cells count, when they are opaque)."""
    grid = np.asarray(grid, bool)
    distance_cells = check_real(distance_cells, "distance_cells", 0.0, math.inf, high_open=True)
    if not grid.any():
        return np.zeros(grid.shape, bool)
    return ~grid & (ndi.distance_transform_edt(~grid) <= distance_cells + 1e-9)


def make_problem(site: Site, sensors, *, mount=None, target=None, fixed=(), min_spacing: float = 0.0,
                 n_dirs: int = 24, unknown: str = "opaque") -> SiteProblem:
    """A :class:`SiteProblem`, every input checked (ValueError naming it): ``sensors`` a list of
    (SensorModel, count >= 1) with no model twice; ``mount``/``target`` bool[H, W] or None (every
    free cell), cut to the free cells, each leaving at least one; ``fixed`` FixedSensors on free
    cells; ``min_spacing`` >= 0 cells; ``unknown`` as :meth:`Site.obstacles`."""
    check_type(site, Site, "site")
    grid = site.obstacles(unknown)
    free = ~grid
    h, w = grid.shape
    if not free.any():
        raise ValueError("the map has no free cell: nothing to cover and nowhere to stand")
    n_dirs = check_int(n_dirs, "n_dirs", 1, MAX_N_DIRS)  # at most a heading every degree
    sensors = tuple(sensors) if isinstance(sensors, (list, tuple)) else sensors
    if not isinstance(sensors, tuple) or not sensors:
        raise ValueError("sensors must be a non-empty list of (SensorModel, count) pairs")
    names = []
    for item in sensors:
        if not (isinstance(item, tuple) and len(item) == 2 and isinstance(item[0], SensorModel)):
            raise ValueError(f"sensors must be (SensorModel, count) pairs, got {item!r}")
        check_int(item[1], f"count of {item[0].name}", 1)
        names.append(item[0].name)
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ValueError(f"sensors lists {', '.join(repeated)} more than once; give one count per model")
    mount = free if mount is None else _mask(mount, "mount", grid.shape) & free
    target = free if target is None else _mask(target, "target", grid.shape) & free
    k = sum(n for _, n in sensors)
    if not mount.any():
        raise ValueError(f"no mountable cell: the mount rule leaves none of the {int(free.sum())} free cells")
    if not target.any():
        raise ValueError("no target cell: the target mask leaves no free cell to cover")
    if not isinstance(fixed, (list, tuple)):
        raise ValueError(f"fixed must be a list of FixedSensor, got {type(fixed).__name__}")
    fixed = tuple(fixed)
    by_name = {m.name: m for m, _ in sensors}
    for i, f in enumerate(fixed):
        check_type(f, FixedSensor, f"fixed[{i}]")
        check_type(f.model, SensorModel, f"fixed[{i}].model")
        if by_name.setdefault(f.model.name, f.model) != f.model:
            raise ValueError(f"fixed[{i}] is a {f.model.name!r} unlike the model of that name it is placed with; give them different names")
        check_pose(np.asarray(f.pose), n_dirs, h, w, name=f"fixed[{i}] pose")
        if grid[f.pose[0], f.pose[1]]:
            raise ValueError(f"fixed[{i}] pose {tuple(f.pose)} stands on an obstacle")
    taken = {(int(f.pose[0]), int(f.pose[1])) for f in fixed}
    if len(taken) < len(fixed):
        raise ValueError("two pre-placed sensors share a cell; one sensor per cell")
    mount = mount.copy()
    for r, c in taken:
        mount[r, c] = False  # a pre-placed sensor's cell is taken
    n_mount = int(mount.sum())
    if n_mount == 0:
        raise ValueError("no mountable cell: the pre-placed sensors take every cell the mount rule leaves")
    if k > n_mount:
        raise ValueError(f"{k} sensors but only {n_mount} mountable cells; place at most {n_mount} (one sensor per cell)")
    diagonal = math.hypot(h, w)
    min_spacing = check_real(min_spacing, "min_spacing", 0.0, diagonal)  # (cells) beyond the diagonal no two sensors fit
    return SiteProblem(site=site, grid=grid, sensors=sensors, mount=mount, target=target, fixed=fixed,
                       min_spacing=min_spacing, n_dirs=n_dirs)


def _mask(mask, name, shape) -> np.ndarray:
    arr = np.asarray(mask)
    if arr.shape != shape or arr.dtype != np.bool_:
        raise ValueError(f"{name} must be a bool[{shape[0]}, {shape[1]}] mask of the site's cells, got {arr.dtype}{arr.shape}")
    return arr


# ---------------------------------------------------------------- tables


def table_bytes(problem: SiteProblem) -> int:
    """Bytes of the problem's table: a row per (cell, model, heading)."""
    return visibility_table_bytes(problem.grid.shape, len(problem.sensors) * problem.n_dirs)


def check_table_memory(problem: SiteProblem) -> None:
    """ValueError if the problem's table, with the copies the solvers make of it, would not fit
    the memory budget (:func:`~jaxlidar.visibility.memory_budget_bytes`)."""
    need, budget = _table_need(problem), memory_budget_bytes()
    if need > budget:
        raise ValueError(f"the site's table needs about {need / 2**20:,.0f} MiB with the solvers' copies (a {problem.grid.shape[0]} x "
                         f"{problem.grid.shape[1]} map, {len(problem.sensors)} model(s) x {problem.n_dirs} headings), over the "
                         f"memory budget of {budget / 2**20:,.0f} MiB: use a coarser cell, fewer headings or a larger budget "
                         f"(--memory-budget-mb, JAXLIDAR_MEMORY_BUDGET_MB)")


def _table_need(problem: SiteProblem) -> int:
    # the table, its residual, the search's rows, the optimiser's 64-bit copy (2x) and its device copy
    return 6 * table_bytes(problem)


SEARCH_BYTES_PER_POSE = 128  # the search's per-pose arrays (rows, models, cells, sizes) and a pass's temporaries


def sets_bytes(problem: SiteProblem) -> int:
    """Bytes the streamed path takes at its peak: the sets and the models' heading masks while
    they are built (:func:`~jaxlidar.optimum.los_sets.build_bytes`, for the runs of cells in sight
    that :func:`~jaxlidar.optimum.los_sets.estimate_spans` estimates from a sample of the mountable
    cells), then the search's arrays and a gain pass's temporaries (:data:`SEARCH_BYTES_PER_POSE`
    a pose)."""
    return _sets_plan(problem, _sets_target(problem))[1]


def _sets_plan(problem: SiteProblem, target: np.ndarray) -> tuple[int, int]:
    # (the estimated runs of cells in sight, the bytes of sets_bytes); 8 bytes a run on top of the rest
    n_spans = los_sets.estimate_spans(problem.grid, _configs(problem), np.argwhere(problem.mount), target=target)
    return n_spans, _sets_fixed_bytes(problem) + 8 * n_spans


def _sets_fixed_bytes(problem: SiteProblem) -> int:
    # what the streamed path takes whatever the cells in sight: 8 bytes a run of them come on top
    n_mount, m = int(problem.mount.sum()), len(problem.sensors)
    return los_sets.build_bytes(problem.grid.shape, n_mount, 0, m, problem.n_dirs) + SEARCH_BYTES_PER_POSE * n_mount * m * problem.n_dirs


def _sets_target(problem: SiteProblem) -> np.ndarray:
    # bool[H, W]: what a placed sensor can still add, the target cells the pre-placed ones leave uncovered
    return residual_cover(problem, fixed_rows(problem))[1].reshape(problem.grid.shape)


def visibility_plan(problem: SiteProblem, method: str = "optimum", objective: str = "coverage") -> tuple[str, int]:
    """("table", bytes) where the dense table, with the solvers' copies, fits the memory budget;
    else ("streamed", bytes): the site's visible sets as one line-of-sight set per mountable cell
    (:mod:`jaxlidar.optimum.streamed`), where those fit. ValueError, before anything is built,
    where neither fits, or where ``method`` / ``objective`` needs the table and it does not fit
    (the learners train on it; the worst-failure search reads it whole). On the streamed path
    ``method="optimum"`` is greedy + 1-swap and the streamed Lagrangian bound (no certified
    optimiser, no exact reduction: they read every pose's set side by side)."""
    budget = memory_budget_bytes()
    if _table_need(problem) <= budget:
        return "table", _table_need(problem)
    needs_table = ([f"--method {method}"] if method in LEARNED else []) + ([f"--objective {objective}"] if objective != "coverage"
                                                                           else [])
    if needs_table:
        raise ValueError(f"{' with '.join(needs_table)} needs the site's dense table, about {_table_need(problem) / 2**20:,.0f} MiB with "
                         f"the solvers' copies, over the memory budget of {budget / 2**20:,.0f} MiB: use a coarser cell, fewer "
                         f"headings or a larger budget (--memory-budget-mb, JAXLIDAR_MEMORY_BUDGET_MB); the coverage objective "
                         f"with --method greedy or optimum streams the visible sets instead")
    return "streamed", check_sets_memory(problem)[1]


def check_sets_memory(problem: SiteProblem, target: np.ndarray | None = None) -> tuple[int, int]:
    """(the estimated runs of cells in sight, :func:`sets_bytes`) of the problem, whose
    :func:`_sets_target` ``target`` is if given; ValueError if the bytes would not fit the
    memory budget."""
    (n_spans, need), budget = _sets_plan(problem, _sets_target(problem) if target is None else target), memory_budget_bytes()
    if need > budget:
        raise ValueError(f"the site's visible sets need about {need / 2**20:,.0f} MiB even streamed (one line-of-sight set per "
                         f"mountable cell: {int(problem.mount.sum()):,} of them on {problem.grid.shape[0]} x {problem.grid.shape[1]} "
                         f"cells), over the memory budget of {budget / 2**20:,.0f} MiB: use a coarser cell, a tighter mount rule "
                         f"or a larger budget (--memory-budget-mb, JAXLIDAR_MEMORY_BUDGET_MB)")
    return n_spans, need


def build_sets(problem: SiteProblem, on_swept=None) -> los_sets.LosSets:
    """The problem's visible sets, streamed (:func:`visibility_plan`): one line-of-sight set per
    mountable cell (row-major, the table's order), cut to the target cells the pre-placed sensors
    leave uncovered (what a placed sensor can still add), every model's heading masks beside.
    ValueError before building if their estimate would not fit the memory budget
    (:func:`check_sets_memory`), and while building if the sets themselves outgrow it.
    ``on_swept(n)``: called as the mountable cells' lines of sight are swept (n done so far)."""
    target = _sets_target(problem)
    n_spans, need = check_sets_memory(problem, target)
    most = (memory_budget_bytes() - need) // 8 + n_spans  # the runs the budget holds (need counts 8 bytes a planned run)
    return los_sets.build(problem.grid, _configs(problem), np.argwhere(problem.mount), target=target,
                          capacity=n_spans, max_spans=most, on_swept=on_swept)


def _configs(problem: SiteProblem) -> list:
    """Each model's SensorConfig on the problem's cells and headings."""
    return [m.config(problem.site.frame.resolution, problem.n_dirs) for m in problem.models]


def build_table(problem: SiteProblem) -> np.ndarray:
    """uint32[H W M n_dirs, words]: every model's visible sets cut to the target cells, zero off
    the mount mask (the module docstring gives the layout). ValueError before building if it
    would not fit the memory budget (:func:`check_table_memory`)."""
    check_table_memory(problem)
    h, w = problem.grid.shape
    m, n_dirs = len(problem.sensors), problem.n_dirs
    words = n_words(h * w)
    positions = np.argwhere(problem.mount)
    target_bits = np_pack_bits(problem.target.reshape(-1))
    table = np.zeros((h * w, m, n_dirs, words), np.uint32)
    cells = positions[:, 0] * w + positions[:, 1]
    for j, cfg in enumerate(_configs(problem)):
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


def residual_table(problem: SiteProblem, table: np.ndarray, fixed: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(``table`` cut to what the pre-placed sensors leave uncovered: what a placed sensor can
    still add, bool[H W] the target cells they leave). ``fixed``: :func:`fixed_rows` if built."""
    cover, targets = residual_cover(problem, fixed_rows(problem) if fixed is None else fixed)
    return table & ~cover, targets


def residual_cover(problem: SiteProblem, fixed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(uint32[words] what the pre-placed sensors' rows ``fixed`` cover, bool[H W] the target
    cells they leave uncovered)."""
    cover = np.bitwise_or.reduce(fixed, axis=0) if len(fixed) else np.zeros(n_words(problem.grid.size), np.uint32)
    return cover, problem.target.reshape(-1) & ~np_unpack_bits(cover, problem.grid.size)


# ---------------------------------------------------------------- the plan


@dataclasses.dataclass(frozen=True)
class PlacedSensor:
    """One sensor of a plan: its model, cell pose (r, c, d), map-frame pose (x, y in metres, yaw
    in degrees) and whether it was pre-placed."""

    model: str
    r: int
    c: int
    d: int
    x: float
    y: float
    yaw_deg: float
    fixed: bool


@dataclasses.dataclass(frozen=True)
class Plan:
    """A placement and its certificate. coverage, overlap over the target cells (pre-placed
    sensors included); upper_bound a proven bound on coverage under the rules; gap
    (upper_bound - coverage) / upper_bound; robustness_min / robustness_mean the coverage left when
    one sensor fails (the worst and the average over every sensor, pre-placed ones included; 0
    with a single sensor); objective what the search maximised ("coverage" or "worst-failure");
    robust_upper_bound, with "worst-failure", a proven bound on robustness_min; status how the bound was proven; seconds the solve's wall time."""

    sensors: tuple[PlacedSensor, ...]
    n_target: int
    covered: int
    coverage: float
    overlap: float
    upper_bound: float
    gap: float
    proven_optimal: bool
    robustness_min: float
    robustness_mean: float
    method: str
    status: str
    seconds: float
    objective: str = "coverage"
    robust_upper_bound: float | None = None


def check_network(problem: SiteProblem, network) -> None:
    """ValueError unless the trained gain network ``network`` (a
    :class:`~jaxlidar.gain.construct.TrainedNetwork`) can place ``problem``'s sensors: one
    sensor model, with the network's headings and field of view."""
    sensor = network.sensor
    if network.config.n_dirs != sensor.n_dirs:
        raise ValueError(f"the network scores {network.config.n_dirs} headings but was trained for a sensor of {sensor.n_dirs}")
    if len(problem.sensors) != 1:
        raise ValueError(f"--method learned places one sensor model (the network scores one kind of sensor), got "
                         f"{len(problem.sensors)}: {', '.join(m.name for m in problem.models)}")
    if problem.n_dirs != sensor.n_dirs:
        raise ValueError(f"--method learned: the network scores {sensor.n_dirs} headings; give --n-dirs {sensor.n_dirs} "
                         f"(got {problem.n_dirs})")
    cfg = problem.models[0].config(problem.site.frame.resolution, problem.n_dirs)
    if not math.isclose(cfg.fov_deg, sensor.fov_deg, rel_tol=0, abs_tol=1e-9):
        fits = [m.name for m in PRESETS.values() if math.isclose(m.fov_deg, sensor.fov_deg, rel_tol=0, abs_tol=1e-9)]
        raise ValueError(f"--method learned: the network was trained for a {sensor.fov_deg:g} degree field of view"
                         f"{' (' + ', '.join(fits) + ')' if fits else ''}; {problem.models[0].name} has {cfg.fov_deg:g} degrees")
    if cfg.beam_step_deg != sensor.beam_step_deg:
        def cast(step):
            return f"{step:g} degree beams" if step else "exact line of sight"

        raise ValueError(f"--method learned: the network was trained for {cast(sensor.beam_step_deg)}; "
                         f"{problem.models[0].name} is cast with {cast(cfg.beam_step_deg)}")


def solve(problem: SiteProblem, method: str = "optimum", time_limit: float = 60.0, table=None,
          objective: str = "coverage", seed: int = 0, learner_config=None, episode_len: int = 800, sets=None,
          network=None, verify: int = VERIFY) -> Plan:
    """The best placement found for ``problem`` by ``method`` (see the module docstring), with its
    bound. ``table``: :func:`build_table` of this problem if already built, or ``sets``: its
    :func:`build_sets` (the streamed path); neither: whichever :func:`visibility_plan` picks for
    the memory budget. ``objective``:
    "coverage" (default), or "worst-failure" to maximise the coverage left when the worst single
    sensor fails (see :func:`_robust_swap`; the plan then also carries a bound on that).
    ``seed``: the learners' run (the other methods are deterministic); ``learner_config`` (an
    IQLConfig / DQNConfig, default the paper's) and ``episode_len`` (T) theirs too. ``network``
    (method "learned"): a TrainedNetwork (default the packaged one), ``verify`` its positions
    checked exactly a step (0: the network alone)."""
    check_type(problem, SiteProblem, "problem")
    seed = check_int(seed, "seed", 0, 2**31 - 1)
    if method == "learned":
        if objective != "coverage":
            raise ValueError(f"method 'learned' places for coverage; objective {objective!r} needs --method optimum or greedy")
        network, verify = _network_inputs(problem, network, verify)
    if method in LEARNED:
        from jaxlidar.sites import learners

        learner_config, episode_len = learners.check_config(method, learner_config, episode_len)
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be one of {', '.join(OBJECTIVES)}, got {objective!r}")
    time_limit = check_real(time_limit, "time_limit", 0.0, math.inf, low_open=True, high_open=True)
    t0 = time.perf_counter()
    fixed = fixed_rows(problem)  # what the pre-placed sensors see: the sets' check and the residual both cut by it
    if table is not None and sets is not None:
        raise ValueError("give table or sets, not both")
    if table is None and sets is None:
        kind = visibility_plan(problem, method, objective)[0]
        table, sets = (build_table(problem), None) if kind == "table" else (None, build_sets(problem))
    elif sets is not None:
        h, w = problem.grid.shape
        if not (isinstance(sets, los_sets.LosSets) and sets.shape == (h, w) and sets.n_dirs == problem.n_dirs
                and np.array_equal(sets.positions, np.argwhere(problem.mount))
                and np.array_equal(sets.target, np_pack_bits(residual_cover(problem, fixed)[1]))
                and np.array_equal(sets.masks, los_sets.model_masks(problem.grid.shape, _configs(problem)))):
            raise ValueError("sets must be build_sets(problem): the line-of-sight sets of its mountable cells, cut to its "
                             "target cells, with its models' fields of view")
    else:
        h, w = problem.grid.shape
        shape = (h * w * len(problem.sensors) * problem.n_dirs, n_words(h * w))
        table = np.asarray(table)
        if table.shape != shape or table.dtype != np.uint32:
            raise ValueError(f"table must be build_table(problem): uint32{shape}, got {table.dtype}{table.shape}")
    if sets is not None:
        if method in LEARNED or objective != "coverage":
            what = f"method {method!r}" if method in LEARNED else f"objective {objective!r}"
            raise ValueError(f"{what} needs the dense table (build_table), not streamed sets")
        _, targets = residual_cover(problem, fixed)
        residual, search = None, _Search(problem, _StreamedRows(sets))
    else:
        residual, targets = residual_table(problem, table, fixed)
        search = _Search(problem, _TableRows(residual, mountable_rows(problem)))
    n_res = int(targets.sum())
    exact = residual is not None and method == "optimum" and len(problem.sensors) == 1 and problem.k <= n_res * problem.n_dirs
    try:
        rows, bound = search.greedy()
    except ValueError:  # greedy could not keep the spacing: the network may still (its bound is then its own)
        if method != "learned":
            raise
        rows, bound = None, None
    if n_res == 0 or not search.sizes.any():
        status = ("the pre-placed sensors cover every target cell" if n_res == 0 else
                  "no mountable pose sees a target cell the pre-placed sensors leave uncovered")
    else:
        placed_by, bound_by, late = "greedy", "submodular", ""
        if method in LEARNED:
            learners.check_memory(problem, method, learner_config)
            found, facts = learners.train(problem, method, residual, targets, seed, learner_config, episode_len)
            label = (f"{learners.LABELS[method]}, the best state of its {facts['reading']} (seed {seed}, "
                     f"{facts['env_steps']:,} env steps)")
            try:
                rows, replaced = search.keep_rules(found)
                placed_by = label + (f", {replaced} sensor(s) placed again by greedy to keep the rules" if replaced else "")
            except ValueError:  # the sensors it kept leave no room at the spacing: greedy's placement keeps the rules
                placed_by = f"greedy ({label} could not be repaired under the spacing rule)"
            bound = min(bound, search.bound_at(rows))
        if method == "learned":
            rows, placed_by = _learned(problem, network, verify, targets, search)
            bound = search.bound_at(rows) if bound is None else min(bound, search.bound_at(rows))
        if method == "optimum":
            rows, swap_bound = search.swap(rows)
            bound, placed_by = min(bound, swap_bound), "greedy + 1-swap under the rules"
        if exact:
            opt_rows, opt_bound, opt_status = _certified(problem, residual, targets, time_limit)
            opt_rows = search.mountable(opt_rows)
            bound = min(bound, search.bound_at(opt_rows))
            if search.feasible(opt_rows) and search.cells(opt_rows) >= search.cells(rows):
                rows, placed_by = opt_rows, "certified optimiser"
            without = " without the spacing rule" if problem.min_spacing > 0 else ""
            if opt_bound <= bound:
                bound, bound_by = opt_bound, f"certified optimiser{without} ({opt_status})"
            else:
                bound_by = f"submodular (the certified optimiser{without} proved {opt_bound} cells: {opt_status})"
        if method == "optimum" and bound > search.cells(rows):  # not proven optimal yet
            if residual is not None:
                cells, how = _partition_bound(problem, search, targets, rows, time_limit)
            elif time.perf_counter() - t0 < time_limit:  # in what is left of the time limit
                cells, how, better, found = _streamed_bound(search, targets, rows, time_limit - (time.perf_counter() - t0))
                if found:
                    rows, placed_by = better, f"{placed_by}, then {found}"
            else:
                cells, how = bound, bound_by
                late = f"; greedy and 1-swap took the whole time limit ({time_limit:g} s): no Lagrangian bound"
            if cells < bound:
                bound, bound_by = cells, how
        if bound >= n_res:
            bound, bound_by = n_res, "trivial (every target cell)"
        status = f"placement: {placed_by}; bound: {bound_by}{late}"
    robust_bound = None
    if objective == "worst-failure":
        full = table[search.rows]
        rows = search.rows[_robust_swap(search, full, fixed, [search.index[int(r)] for r in rows])]
        robust_bound = _robust_bound(problem, search, residual, targets, fixed, time_limit, exact)
        status += "; then 1-swap for the worst single failure"
    plan = _plan(problem, fixed, rows, _placed_sets(problem, table, rows), bound, method, status, time.perf_counter() - t0)
    if robust_bound is None:
        return plan
    ub = min(plan.n_target, robust_bound)
    if ub < round(plan.robustness_min * plan.n_target):
        raise RuntimeError(f"worst-failure bound {ub} cells is below the placement's")
    return dataclasses.replace(plan, objective=objective, robust_upper_bound=ub / plan.n_target)


def place_by_network(problem: SiteProblem, network=None, verify: int = VERIFY):
    """The gain network's placement of ``problem`` under its rules (method "learned" of
    :func:`solve`, which adds the bound): a :class:`~jaxlidar.gain.construct.LearnedPlacement`
    whose ``covered`` counts the target cells the pre-placed sensors leave that it covers, and
    whose ``seconds`` exclude compiling the network for the map's shape (done first)."""
    check_type(problem, SiteProblem, "problem")
    network, verify = _network_inputs(problem, network, verify)
    return _place_by_network(problem, network, verify, residual_cover(problem, fixed_rows(problem))[1])


def _network_inputs(problem, network, verify):
    """(the network, packaged unless given, checked against ``problem``; ``verify`` checked)."""
    from jaxlidar import gain

    network = gain.load_network() if network is None else check_type(network, gain.TrainedNetwork, "network")
    check_network(problem, network)
    return network, check_int(verify, "verify", 0, int(problem.mount.sum()))


def _place_by_network(problem, network, verify, targets):
    """:func:`place_by_network` on checked inputs, ``targets`` bool[H W] the target cells the
    pre-placed sensors leave."""
    from jaxlidar import gain

    h, w = problem.grid.shape
    rules = gain.SiteRules(mount=problem.mount, target=targets.reshape(h, w), fixed_cover=np.zeros(n_words(h * w), np.uint32),
                                 fixed_rc=np.array([f.pose[:2] for f in problem.fixed], np.int64).reshape(-1, 2),
                                 min_spacing=float(problem.min_spacing))
    cfg = problem.models[0].config(problem.site.frame.resolution, problem.n_dirs)
    gain.score_map(network.net_params, network.config, problem.grid, problem.grid)  # compiled for the shape
    visibility_rows(problem.grid, cfg, np.argwhere(problem.mount)[:1])  # and the line-of-sight kernel
    return gain.place(network.net_params, network.config, problem.grid, problem.k, cfg, verify=verify, site=rules)


def _learned(problem, network, verify, targets, search) -> tuple[np.ndarray, str]:
    """(rows, how they were placed) of :func:`place_by_network`, inside :func:`solve`."""
    t0 = time.perf_counter()
    placed = _place_by_network(problem, network, verify, targets)
    compile_s = time.perf_counter() - t0 - placed.seconds
    h, w = problem.grid.shape
    rows = pose_index(placed.poses, w, problem.n_dirs, height=h)
    if not search.feasible(rows):  # the constructor keeps the rules: a placement that does not is a bug
        raise RuntimeError(f"the gain network's placement {placed.poses.tolist()} breaks the site's rules")
    how = (f"gain network ({'alone' if verify == 0 else f'its {verify} best positions checked a step'}), "
           f"placed in {1000 * placed.seconds:.0f} ms after {compile_s:.1f} s compiling for the map's shape")
    return rows, how


def _partition_bound(problem, search, targets, placed_rows, time_limit, max_nonzeros: int = 150_000) -> tuple[int, str]:
    """(a proven bound in residual cells, how it was proven) for a placement not yet proven
    optimal (any number of models): the max-coverage MILP with one budget per model (spacing and
    one sensor per cell relaxed), over each model's poses reduced exactly *within* the model (a duplicate, or a pose dominated by one of the same
    model, can be swapped for it without breaking a budget; across models it could not) and
    target cells grouped by who sees them. HiGHS does not always keep to its time limit (a
    670,000-nonzero instance ran 78 s against a 3 s limit), so above ``max_nonzeros`` the bound is
    the Lagrangian one of the same instance (:func:`~jaxlidar.optimum.lagrangian.lagrangian_bound`),
    started from the placement ``placed_rows`` (global) and given the same time limit."""
    h, w = problem.grid.shape
    n_dirs, n_cells = problem.n_dirs, h * w
    # its dense steps are not in the table's memory check: a bool per kept pose and cell (the rows
    # unpacked), then per kept pose and target cell twice (the cut, the group incidence), and each
    # model's table in full; skip it, rather than risk the memory, where they would not fit
    need = len(search.rows) * (n_cells + 2 * int(targets.sum())) + n_cells * n_dirs * search.source.words * 4
    if need > memory_budget_bytes():
        return int(targets.sum()), f"trivial (the bound's refinement would need {need / 2**30:.1f} GiB, over the memory budget)"
    keep = np.zeros(len(search.rows), bool)
    for m in range(len(search.quota)):
        idx = np.flatnonzero(search.model == m)
        rows = search.source.t[idx]
        alive = first_of_each_row(rows) & rows.any(axis=1)
        own = np.zeros((n_cells * n_dirs, rows.shape[1]), np.uint32)  # this model's table in the standard layout
        pose = (search.rows[idx] // search.stride) * n_dirs + search.rows[idx] % n_dirs
        own[pose] = rows
        candidates = np.zeros(len(own), bool)
        candidates[pose[alive]] = True
        dominated = strictly_dominated(own, (h, w), n_dirs, radius=2, candidates=candidates)
        keep[idx[alive & ~dominated[pose]]] = True
    kept = np.flatnonzero(keep)
    cols = np_unpack_bits(search.source.t[kept], n_cells)[:, targets]  # (P, residual targets)
    groups, group_of, weights = np.unique(np.packbits(cols.T, axis=1), axis=0, return_inverse=True, return_counts=True)
    incidence = sp.csr_matrix(np.unpackbits(groups, axis=1, count=len(kept)).astype(bool))
    budgets = [(search.model[kept] == m, int(q)) for m, q in enumerate(search.quota)]
    if incidence.nnz <= max_nonzeros:
        cells, _, message = milp_upper_bound(incidence, weights, budgets, time_limit)
        return cells, f"MILP with a budget per model over the reduced instance ({message})"
    uncovered = ~np_unpack_bits(search.cover(placed_rows), n_cells)[targets]  # per residual target cell
    start = np.bincount(group_of.ravel(), weights=uncovered, minlength=len(weights))  # the submodular bound's multipliers
    cells, iterations = lagrangian_bound(incidence, weights, budgets, lower=search.cells(placed_rows), start=start, time_limit=time_limit)
    return cells, (f"Lagrangian relaxation with a budget per model over the reduced instance ({incidence.shape[1]} poses, "
                   f"{incidence.shape[0]} cell groups, {iterations} subgradient steps)")


def _streamed_bound(search, targets, placed_rows, time_limit) -> tuple[int, str, np.ndarray, str]:
    """(a proven bound in residual cells, how, a placement at least as good as ``placed_rows``,
    what found it: "" where it is ``placed_rows``) on the streamed path: the Lagrangian relaxation of
    max coverage with a budget per model over every mountable pose and every residual target cell,
    its multipliers from the LP over a working set of poses (column generation,
    :mod:`jaxlidar.optimum.column_generation`, started from the placement ``placed_rows`` and the
    submodular bound's multipliers there), then subgradient steps from the best of them
    (:func:`~jaxlidar.optimum.lagrangian.descend`, aimed at the last master's optimum) in what is
    left of ``time_limit``; one weighted gain pass over the streamed sets evaluates each bound. Once
    a master's optimum is above the placement's value (no bound of this kind can then prove it
    optimal), the rounds stop at :data:`CG_SHARE` of the time and the descent has the rest (the
    README's "Large sites" gives what that did on the benchmark). Between the two, the last
    master's support guides a search for a better placement (:func:`_support_placement`, until
    :data:`SUPPORT_SHARE` of the time left has passed, checked between its moves), which the
    descent then has as its placement. The memory budget, less what the sets hold and
    :data:`CG_RESERVE_BYTES`, bounds the working set and its LP."""
    src, n_cells = search.source, targets.shape[0]
    uncovered = targets & ~np_unpack_bits(search.cover(placed_rows), n_cells)
    weights = targets.astype(np.float64)

    def values(lam):
        return streamed.weighted_gains(src.los, lam).reshape(-1)

    def cells_of(p):
        return np.flatnonzero(np_unpack_bits(src.sets([p])[0], n_cells))

    def seen_by(picked):
        return np_unpack_bits(src.sets(picked), n_cells).sum(axis=0, dtype=np.float64)

    budgets = [(search.model == m, int(q)) for m, q in enumerate(search.quota)]
    t0, lower, shape = time.perf_counter(), search.cells(placed_rows), (len(search.rows), n_cells)
    how = (f"Lagrangian relaxation with a budget per model over the streamed sets ({len(search.rows):,} poses, "
           f"{int(targets.sum()):,} cells): ")
    room = max(memory_budget_bytes() - src.los.nbytes - CG_RESERVE_BYTES, 2**20)
    left = time_limit - (time.perf_counter() - t0)
    if left <= 0:  # counting the placement took what was left: the trivial bound, so the caller's stands
        return int(targets.sum()), "trivial (no time left for the Lagrangian bound)", placed_rows, ""
    cg = column_generation_bound(values, cells_of, len(search.rows), weights, budgets,
                                 [search.index[int(r)] for r in placed_rows], start=uncovered.astype(np.float64),
                                 time_limit=left, max_bytes=room, lower=lower, open_limit=CG_SHARE * left)
    cells, steps, rows, found, swap_bound = cg.bound, 0, placed_rows, "", int(targets.sum())
    left = time_limit - (time.perf_counter() - t0)
    # only where the LP over the last working set is a cell or more above the placement: below
    # that, no placement among the working poses is better
    if cells > lower and len(cg.support) and left > 0 and cg.relaxation_at_least >= lower + 1 - 1e-3:
        rows, lower, swap_bound, found = _support_placement(search, cells_of, targets, placed_rows, lower,
                                                            cg.support[:SUPPORT_MAX], time.perf_counter() + SUPPORT_SHARE * left)
    left = time_limit - (time.perf_counter() - t0)
    if min(cells, swap_bound) > lower and left > 0:
        more, steps = descend(values, seen_by, shape, weights, budgets, lower=lower, start=cg.lam, time_limit=left,
                              target=cg.relaxation_at_least)
        cells = min(cells, more)
    lp = (f"; the LP over its last working set reached {cg.relaxation_at_least:,.0f} cells, so no bound of this kind "
          f"can fall below that" if cg.rounds else "")
    how += (f"{cg.rounds} rounds of column generation ({cg.working:,} working poses; stopped: "
            f"{STOPS[cg.stop]}), then {steps} subgradient steps, {time.perf_counter() - t0:.0f} s{lp}")
    if swap_bound < cells:  # the submodular bound at a placement the last 1-swap visited is the least
        cells, how = swap_bound, f"submodular, at a placement 1-swap visited after the support search (the Lagrangian: {how})"
    return cells, how, rows, found


def _support_placement(search, cells_of, targets, placed_rows, before, support, deadline) -> tuple[np.ndarray, int, int, str]:
    """(a placement at least as good as ``placed_rows`` (which covers ``before`` cells), the
    cells it covers, the least submodular bound its 1-swap visited (the number of target cells
    where none ran), what was done): the pair swap and kicks of
    :mod:`jaxlidar.optimum.support_swap` over the LP's ``support`` (search indices) and the
    placement, then, where it raised the coverage, 1-swap over every pose under the rules; both
    stop at ``deadline`` (a perf_counter time; the 1-swap checks it before each sensor's pass)."""
    start = [search.index[int(r)] for r in placed_rows]
    candidates = np.union1d(np.asarray(support, np.int64), start)
    rc = search.rc[candidates]
    unchanged = (np.asarray(placed_rows), before, int(targets.sum()), "")

    def allowed(others):
        return _far_from(rc, np.concatenate([search.fixed_rc, rc[others]]), search.spacing2)

    left = deadline - time.perf_counter()
    if left <= 0:
        return unchanged
    picks, cells = support_swap([cells_of(int(p)) for p in candidates], targets.shape[0], targets.astype(np.int64),
                            [int(np.searchsorted(candidates, i)) for i in start], search.model[candidates], allowed,
                            time_limit=left)
    if cells <= before:  # its coverage in target cells (weight 1 each): the placement's own
        return unchanged
    rows, bound, swapped = search.rows[candidates[picks]], int(targets.sum()), ""
    if time.perf_counter() < deadline:
        rows, bound = search.swap(rows, deadline=deadline)
        cells, swapped = search.cells(rows), ", then 1-swap"
    if not search.feasible(rows):
        raise RuntimeError("the placement from the LP's support breaks the rules")
    return rows, cells, bound, f"a pair swap and kicks over the LP's support ({len(candidates):,} poses){swapped}: +{cells - before:,} cells"


SUPPORT_SHARE = 0.1  # of the bound's time left after the rounds, at most, for the pair swap and kicks over the LP's support
SUPPORT_MAX = 1200  # poses of the support it searches at most (those of largest x): the search's memory is their cells
CG_SHARE = 0.8  # of the bound's time, for the rounds once the LP is above the placement (the search and steps: the rest)
CG_RESERVE_BYTES = 2**30  # the process itself (Python, NumPy, the search's arrays) beside the column generation's


def _robust_swap(search, full: np.ndarray, fixed: np.ndarray, picks: list, max_rounds: int = 50) -> list:
    """1-swap under the rules for (worst single-failure coverage, coverage), lexicographically,
    from ``picks`` (indices into the search's rows); ``full``: those rows cut to the target (not to
    what the pre-placed sensors leave: they can fail too); ``fixed``: the pre-placed sensors' rows.
    For a slot s with the others O, a candidate x scores min(|cover(O)|, min_j |cover(O - j) | x|)."""
    n_cells = full.shape[1] * 32  # the padding bits are zero in every row
    for _ in range(max_rounds):
        improved = False
        for s in range(len(picks)):
            others = picks[:s] + picks[s + 1:]
            sets = np.concatenate([fixed, full[others]]) if len(fixed) else full[others]
            if len(sets) == 0:
                continue
            seen = np_unpack_bits(sets, n_cells)
            counts = seen.sum(axis=0)
            base = np_pack_bits(counts > 0)
            n_base = int(np_popcount(base))
            worst = np.full(len(full), n_base, np.int64)  # x itself fails: O is left
            for row in seen:
                left = np_pack_bits((counts - row) > 0)
                worst = np.minimum(worst, int(np_popcount(left)) + np_popcount(full & ~left))
            cover = n_base + np_popcount(full & ~base)
            score = worst * (n_cells + 1) + cover
            cand = (search.model == search.model[picks[s]]) & search._far(np.concatenate([search.fixed_rc, search.rc[others]]))
            cand[others] = False
            i = int(np.argmax(np.where(cand, score, -1)))
            if score[i] > score[picks[s]]:
                picks[s], improved = i, True
        if not improved:
            break
    return picks


def _robust_bound(problem, search, residual, targets, fixed, time_limit, exact) -> int:
    """A proven bound, in target cells, on the worst single-failure coverage of any placement
    that keeps the rules: when placed sensor i (of model m) fails, the rest is a placement with one
    model-m sensor fewer, so the value is at most the best coverage of k - e_m sensors (plus the
    pre-placed ones), for every model m placed; the least of those bounds."""
    fixed_cells = int(np_popcount(np.bitwise_or.reduce(fixed, axis=0))) if len(fixed) else 0
    best = None
    for m, q in enumerate(search.quota):
        if q == 0:
            continue
        quota = search.quota.copy()
        quota[m] -= 1
        if quota.sum() == 0:
            cells = 0
        else:
            cells = search._bound(search._none(), quota)[1]
            try:
                cells = min(cells, search.greedy(quota)[1])
            except ValueError:  # greedy could not fit them under the spacing: the bound at no placement stands
                pass
            if exact and search.sizes.any():
                cells = min(cells, _certified(problem, residual, targets, time_limit, k=int(quota.sum()))[1])
        best = fixed_cells + cells if best is None else min(best, fixed_cells + cells)
    return best


def _certified(problem, residual, targets, time_limit, k=None):
    """(rows, bound in cells, status) of the certified optimiser on the residual table. It counts
    the free cells of the grid it is given, so it gets the residual target cells as the free ones
    (a target no pose sees still counts: the bound stays a bound on the site's coverage)."""
    h, w = problem.grid.shape
    grid = ~targets.reshape(h, w)
    inst = reduce_instance(residual, grid)
    res = max_coverage(residual, grid, problem.k if k is None else k, inst, time_limit=time_limit)
    rows = pose_index(np.asarray(res.pose, np.int64), w, problem.n_dirs * len(problem.sensors), height=h)
    return rows, int(round(res.upper_bound * inst.n_free)), res.status


class _RowIndex:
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


def mountable_rows(problem: SiteProblem) -> np.ndarray:
    """int64[n_mount M n_dirs]: the table's rows of every pose on a mountable cell, in order."""
    stride = len(problem.sensors) * problem.n_dirs
    cells = np.flatnonzero(problem.mount.reshape(-1))
    return (cells[:, None] * stride + np.arange(stride)[None]).reshape(-1)


class _TableRows:
    """The mountable rows of the residual table (global rows ``rows``), as :class:`_Search` reads
    them: every row's gain given a cover, and the visible sets of some rows."""

    def __init__(self, residual: np.ndarray, rows: np.ndarray):
        self.t = residual[rows]
        self.words = residual.shape[1]

    def gains(self, covered) -> np.ndarray:
        return np_popcount(self.t & ~covered)

    def sets(self, idx) -> np.ndarray:
        return self.t[np.asarray(idx, np.int64)]


class _StreamedRows:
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


class _Search:
    """Greedy and 1-swap over the mountable rows that keep the rules (counts per model, spacing),
    with the submodular bound of every placement visited. ``source`` gives the rows' sets
    (:class:`_TableRows` or :class:`_StreamedRows`, mountable cells in row-major order, each
    cell's M n_dirs poses side by side: the table's order)."""

    def __init__(self, problem: SiteProblem, source):
        h, w = problem.grid.shape
        m, n_dirs = len(problem.sensors), problem.n_dirs
        self.rows = mountable_rows(problem)
        self.source = source
        self.model = (self.rows % (m * n_dirs)) // n_dirs
        pos = pose_of(self.rows, w, m * n_dirs, height=h)
        self.rc = pos[:, :2].astype(np.int64)
        self.quota = np.array([n for _, n in problem.sensors])
        self.spacing2 = problem.min_spacing ** 2
        self.fixed_rc = np.array([f.pose[:2] for f in problem.fixed], np.int64).reshape(-1, 2)
        self.k = problem.k
        self.stride, self.n_dirs = m * n_dirs, n_dirs
        self.index = _RowIndex(self.rows)
        self._sizes = None

    @property
    def sizes(self) -> np.ndarray:
        """int64[rows]: what each row sees (its gain given no cover; one pass, kept)."""
        if self._sizes is None:
            self._sizes = self.source.gains(self._none())
        return self._sizes

    def _none(self) -> np.ndarray:
        return np.zeros(self.source.words, np.uint32)

    def _cover_of(self, idx) -> np.ndarray:
        """uint32[words]: the union of the sets of rows ``idx`` (indices into the search's rows)."""
        return np.bitwise_or.reduce(self.source.sets(idx), axis=0) if len(idx) else self._none()

    def _far(self, rc) -> np.ndarray:
        """bool[rows]: rows whose cell is none of the cells rc and keeps the spacing from each."""
        return _far_from(self.rc, rc, self.spacing2)

    def _bound(self, covered, quota=None) -> tuple[np.ndarray, int]:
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
        covered = self._cover_of(picks)
        left = quota - np.bincount(self.model[picks], minlength=len(quota))
        ok = self._far(np.concatenate([self.fixed_rc, self.rc[picks]]))
        best_bound = None
        for _ in range(int(left.sum())):
            gains, bound = self._bound(covered, quota)
            best_bound = bound if best_bound is None else min(best_bound, bound)
            cand = ok & (left[self.model] > 0)
            if not cand.any():
                raise ValueError(f"greedy could not fit {int(quota.sum())} sensors: after {len(picks)}, no mountable cell keeps the "
                                 f"minimum spacing (a placement may still exist); lower the spacing or allow more mountable cells")
            i = int(np.argmax(np.where(cand, gains, -1)))
            picks.append(i)
            covered |= self.source.sets([i])[0]
            left[self.model[i]] -= 1
            ok &= self._far(self.rc[i])
            ok[i] = False
        best_bound = min(self._bound(covered, quota)[1], best_bound if best_bound is not None else np.inf)
        return self.rows[picks], int(best_bound)

    def swap(self, rows, max_rounds: int = 100, deadline: float = math.inf) -> tuple[np.ndarray, int]:
        """1-swap from ``rows`` (global), each sensor replaced only by a pose of its own model that
        keeps the spacing, while coverage strictly rises, until ``deadline`` (a perf_counter time,
        checked before each sensor's pass); (rows, least bound visited)."""
        picks = [self.index[int(r)] for r in rows]
        bound = self._bound(self._cover_of(picks))[1]
        for _ in range(max_rounds):
            improved = False
            for s in range(len(picks)):
                if time.perf_counter() >= deadline:
                    return self.rows[picks], bound
                others = picks[:s] + picks[s + 1:]
                cov = self._cover_of(others)
                gains = self.sizes if not cov.any() else self.source.gains(cov)
                cand = (self.model == self.model[picks[s]]) & self._far(np.concatenate([self.fixed_rc, self.rc[others]]))
                cand[others] = False
                i = int(np.argmax(np.where(cand, gains, -1)))
                if gains[i] > gains[picks[s]]:
                    picks[s], improved = i, True
                    bound = min(bound, self._bound(cov | self.source.sets([i])[0])[1])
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
            (kept if self._far(np.concatenate([self.fixed_rc, self.rc[[idx[j] for j in kept]]]))[idx[i]] else dropped).append(i)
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
            if not self._far(np.concatenate([self.fixed_rc, rc[:j], rc[j + 1:]]))[idx[j]]:
                return False
        return True

    def cover(self, rows) -> np.ndarray:
        """uint32[words]: the residual target cells that placement ``rows`` (global, mountable) sees."""
        return self._cover_of([self.index[int(r)] for r in rows])

    def bound_at(self, rows) -> int:
        """The submodular bound at placement ``rows`` (global, mountable)."""
        return self._bound(self.cover(rows))[1]

    def cells(self, rows) -> int:
        return int(np_popcount(self.cover(rows)))


def _far_from(rc: np.ndarray, points, spacing2: float) -> np.ndarray:
    """bool[len(rc)]: which cells ``rc`` int[n, 2] are none of ``points`` (r, c) and keep the
    spacing (squared: ``spacing2``) from each."""
    ok = np.ones(len(rc), bool)
    for r, c in np.asarray(points).reshape(-1, 2):
        d2 = (rc[:, 0] - r) ** 2 + (rc[:, 1] - c) ** 2
        ok &= (d2 > 0) & (d2 >= spacing2 - 1e-9)
    return ok


def _placed_sets(problem, table, rows) -> np.ndarray:
    """uint32[K, words]: the visible sets of placement ``rows`` (global) cut to the target cells:
    the table's rows, or (streamed) each sensor's built again from its pose."""
    rows = np.asarray(rows, np.int64)
    if table is not None:
        return table[rows]
    pose = pose_of(rows, problem.grid.shape[1], len(problem.sensors) * problem.n_dirs, height=problem.grid.shape[0])
    return sensor_rows(problem, [(problem.models[int(d) // problem.n_dirs], (r, c, int(d) % problem.n_dirs)) for r, c, d in pose])


def _plan(problem, fixed, rows, placed, bound_cells, method, status, seconds) -> Plan:
    h, w = problem.grid.shape
    m, n_dirs = len(problem.sensors), problem.n_dirs
    n_cells = h * w
    target_bits = np_pack_bits(problem.target.reshape(-1))
    sets = np.concatenate([fixed, placed]) if len(fixed) else placed
    seen = np_unpack_bits(sets & target_bits, n_cells).astype(np.int64)  # (n_sensors, cells)
    counts = seen.sum(axis=0)
    n_target = int(problem.target.sum())
    covered = int((counts > 0).sum())
    fixed_cells = int((seen[: len(fixed)].sum(axis=0) > 0).sum()) if len(fixed) else 0
    if fixed_cells + bound_cells < covered:  # a bound below a recounted placement: a bug, not a result
        raise RuntimeError(f"bound {fixed_cells + bound_cells} cells is below the placement's {covered}")
    ub = min(n_target, fixed_cells + bound_cells)
    left = [int(((counts - seen[i]) > 0).sum()) for i in range(len(seen))]
    pose = pose_of(np.asarray(rows, np.int64), w, m * n_dirs, height=h)
    frame = problem.site.frame
    sensors = [_placed(frame, f.model.name, f.pose, n_dirs, True) for f in problem.fixed]
    sensors += [_placed(frame, problem.models[int(p[2]) // n_dirs].name, (p[0], p[1], int(p[2]) % n_dirs), n_dirs, False)
                for p in pose]
    return Plan(sensors=tuple(sensors), n_target=n_target, covered=covered, coverage=covered / n_target,
                overlap=float((counts >= 2).sum()) / covered if covered else 0.0, upper_bound=ub / n_target,
                gap=(ub - covered) / ub if ub else 0.0, proven_optimal=covered == ub,
                robustness_min=min(left) / n_target, robustness_mean=float(np.mean(left)) / n_target,
                method=method, status=status, seconds=seconds)


def _placed(frame, model, pose, n_dirs, fixed) -> PlacedSensor:
    r, c, d = (int(v) for v in pose)
    x, y = frame.centre_of(r, c)
    return PlacedSensor(model=model, r=r, c=c, d=d, x=float(x), y=float(y), yaw_deg=float(frame.yaw_deg(d * 360.0 / n_dirs)),
                        fixed=fixed)
