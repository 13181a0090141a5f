"""Solving a site's placement problem (:func:`solve`), with a proven bound.

* ``method="optimum"`` with one model and no spacing: the certified optimiser
  (:func:`~jaxlidar.optimum.certified.max_coverage`), its placement and its bound.
* otherwise a placement that keeps every rule (counts per model, spacing) from greedy followed by
  1-swap within each model (:mod:`jaxlidar.optimum.search`), and a bound that holds under the
  rules: the submodular bound f(OPT) <= f(A) + sum over models m of the k_m largest marginal
  gains of model m's poses given A, minimised over every placement A the search visits (rules
  only remove placements, so the bound ignores spacing); with one model and ``method="optimum"``
  also the optimiser's bound for the problem without spacing, and its placement where it keeps
  the spacing; then, unless that proves the placement optimal, the bounds of
  :mod:`jaxlidar.sites.bounds`. The smallest bound is kept.
* ``method="greedy"``: the greedy placement alone, with the submodular bound.
* on streamed sets (:mod:`jaxlidar.sites.visible_sets`) the same search; ``"optimum"`` then
  bounds by the streamed Lagrangian relaxation in what is left of the time limit. The learners
  and the worst-failure objective need the table.
* ``method="iql"`` / ``"dqn"``: the paper's learner trained on the site's own table
  (:mod:`jaxlidar.sites.learners`, one run of the paper's budget from ``seed``), its placement
  made to keep the rules, with the submodular bound.
* ``method="learned"``: the gain network (:mod:`jaxlidar.sites.network`); the table or the
  streamed sets are still built for the submodular bound.

Coverage, overlap and single-failure robustness of the result are recounted from the visible sets
(:func:`~jaxlidar.sites.plan.make_plan`).
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from jaxlidar.optimum.rows import StreamedRows, TableRows
from jaxlidar.sites.bounds import certified_placement, partition_bound, robust_bound, robust_swap, streamed_bound
from jaxlidar.sites.methods import METHODS, OBJECTIVES, TABLE_LEARNERS
from jaxlidar.sites.network import VERIFY, learned_rows, network_inputs
from jaxlidar.sites.plan import Plan, make_plan
from jaxlidar.sites.problem import SiteProblem
from jaxlidar.sites.visible_sets import (
    build_sets,
    build_table,
    fixed_rows,
    model_configs,
    mountable_rows,
    placed_sets,
    residual_cover,
    residual_table,
    search_of,
    visibility_plan,
)
from jaxlidar.validation import check_int, check_real, check_type
from jaxlidar.visibility import los_sets
from jaxlidar.visibility.bits import n_words, np_pack_bits


def solve(
    problem: SiteProblem,
    method: str = "optimum",
    time_limit: float = 60.0,
    table=None,
    objective: str = "coverage",
    seed: int = 0,
    learner_config=None,
    episode_len: int = 800,
    sets=None,
    network=None,
    verify: int = VERIFY,
) -> Plan:
    """The best placement found for ``problem`` by ``method`` (see the module docstring), with its
    bound. ``table``: :func:`build_table` of this problem if already built, or ``sets``: its
    :func:`build_sets` (the streamed path); neither: whichever :func:`visibility_plan` picks for
    the memory budget. ``objective``:
    "coverage" (default), or "worst-failure" to maximise the coverage left when the worst single
    sensor fails (see :func:`robust_swap`; the plan then also carries a bound on that).
    ``seed``: the learners' run (the other methods are deterministic); ``learner_config`` (an
    IQLConfig / DQNConfig, default the paper's) and ``episode_len`` (T) theirs too. ``network``
    (method "learned"): a TrainedNetwork (default the packaged one), ``verify`` its positions
    checked exactly a step (0: the network alone)."""
    check_type(problem, SiteProblem, "problem")
    seed = check_int(seed, "seed", 0, 2**31 - 1)
    if method == "learned":
        if objective != "coverage":
            raise ValueError(
                f"method 'learned' places for coverage; objective {objective!r} needs --method optimum or greedy"
            )
        network, verify = network_inputs(problem, network, verify)
    if method in TABLE_LEARNERS:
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
        if not (
            isinstance(sets, los_sets.LosSets)
            and sets.shape == (h, w)
            and sets.n_dirs == problem.n_dirs
            and np.array_equal(sets.positions, np.argwhere(problem.mount))
            and np.array_equal(sets.target, np_pack_bits(residual_cover(problem, fixed)[1]))
            and np.array_equal(sets.masks, los_sets.model_masks(problem.grid.shape, model_configs(problem)))
        ):
            raise ValueError(
                "sets must be build_sets(problem): the line-of-sight sets of its mountable cells, cut to its "
                "target cells, with its models' fields of view"
            )
    else:
        h, w = problem.grid.shape
        shape = (h * w * len(problem.sensors) * problem.n_dirs, n_words(h * w))
        table = np.asarray(table)
        if table.shape != shape or table.dtype != np.uint32:
            raise ValueError(f"table must be build_table(problem): uint32{shape}, got {table.dtype}{table.shape}")
    if sets is not None:
        if method in TABLE_LEARNERS or objective != "coverage":
            what = f"method {method!r}" if method in TABLE_LEARNERS else f"objective {objective!r}"
            raise ValueError(f"{what} needs the dense table (build_table), not streamed sets")
        _, targets = residual_cover(problem, fixed)
        residual, search = None, search_of(problem, StreamedRows(sets))
    else:
        residual, targets = residual_table(problem, table, fixed)
        search = search_of(problem, TableRows(residual, mountable_rows(problem)))
    n_res = int(targets.sum())
    exact = (
        residual is not None
        and method == "optimum"
        and len(problem.sensors) == 1
        and problem.k <= n_res * problem.n_dirs
    )
    try:
        rows, bound = search.greedy()
    except ValueError:  # greedy could not keep the spacing: the network may still (its bound is then its own)
        if method != "learned":
            raise
        rows, bound = None, None
    if n_res == 0 or not search.sizes.any():
        status = (
            "the pre-placed sensors cover every target cell"
            if n_res == 0
            else "no mountable pose sees a target cell the pre-placed sensors leave uncovered"
        )
    else:
        placed_by, bound_by, late = "greedy", "submodular", ""
        if method in TABLE_LEARNERS:
            learners.check_memory(problem, method, learner_config)
            found, facts = learners.train(problem, method, residual, targets, seed, learner_config, episode_len)
            label = (
                f"{learners.LABELS[method]}, the best state of its {facts['reading']} (seed {seed}, "
                f"{facts['env_steps']:,} env steps)"
            )
            try:
                rows, replaced = search.keep_rules(found)
                placed_by = label + (
                    f", {replaced} sensor(s) placed again by greedy to keep the rules" if replaced else ""
                )
            except ValueError:  # the sensors it kept leave no room at the spacing: greedy's placement keeps the rules
                placed_by = f"greedy ({label} could not be repaired under the spacing rule)"
            bound = min(bound, search.bound_at(rows))
        if method == "learned":
            rows, placed_by = learned_rows(problem, network, verify, targets, search)
            bound = search.bound_at(rows) if bound is None else min(bound, search.bound_at(rows))
        if method == "optimum":
            rows, swap_bound = search.swap(rows)
            bound, placed_by = min(bound, swap_bound), "greedy + 1-swap under the rules"
        if exact:
            opt_rows, opt_bound, opt_status = certified_placement(problem, residual, targets, time_limit)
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
                cells, how = partition_bound(problem, search, targets, rows, time_limit)
            elif time.perf_counter() - t0 < time_limit:  # in what is left of the time limit
                cells, how, better, found = streamed_bound(
                    search, targets, rows, time_limit - (time.perf_counter() - t0)
                )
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
    worst_failure_bound = None
    if objective == "worst-failure":
        full = table[search.rows]
        rows = search.rows[robust_swap(search, full, fixed, [search.index[int(r)] for r in rows])]
        worst_failure_bound = robust_bound(problem, search, residual, targets, fixed, time_limit, exact)
        status += "; then 1-swap for the worst single failure"
    plan = make_plan(
        problem, fixed, rows, placed_sets(problem, table, rows), bound, method, status, time.perf_counter() - t0
    )
    if worst_failure_bound is None:
        return plan
    ub = min(plan.n_target, worst_failure_bound)
    if ub < round(plan.robustness_min * plan.n_target):
        raise RuntimeError(f"worst-failure bound {ub} cells is below the placement's")
    return dataclasses.replace(plan, objective=objective, robust_upper_bound=ub / plan.n_target)
