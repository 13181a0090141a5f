"""Site placement: every rule against brute force on tiny maps (coverage by the plain-Python ray
caster), the certificate (placement <= optimum <= bound), and the problem's checks."""

import functools
import itertools
import time

import numpy as np
import pytest

from jaxlidar import sites
from jaxlidar.learners import dqn
from jaxlidar.optimum.rows import StreamedRows, TableRows
from jaxlidar.optimum.search import Search
from jaxlidar.reference.visibility import visible_mask
from jaxlidar.sites import (
    FREE,
    OCCUPIED,
    UNKNOWN,
    FixedSensor,
    MapFrame,
    Site,
    bounds,
    make_problem,
    mount_near_walls,
    solve,
    solver,
)
from jaxlidar.sites.sensors import SensorModel
from jaxlidar.sites.visible_sets import search_of
from jaxlidar.visibility import memory

NARROW = SensorModel("narrow", "Narrow", 90.0, 0.9, 0.0)  # 0.9 m = 3 cells of 0.3 m, 4 headings
WIDE = SensorModel("wide", "Wide", 360.0, 0.6, 0.3)  # 2 cells, blind at distance < 1
N_DIRS = 4


def tiny_site(rng, shape=(5, 6)):
    cells = np.where(rng.random(shape) < 0.2, OCCUPIED, FREE).astype(np.uint8)
    cells[rng.random(shape) < 0.05] = UNKNOWN
    cells[0, 0] = FREE
    return Site(cells, MapFrame(0.3, (2.0, -1.0, 0.0)))


_SEEN = {}


def seen(problem, model, pose):
    key = (
        problem.grid.tobytes(),
        problem.target.tobytes(),
        problem.grid.shape,
        problem.site.frame.resolution,
        problem.n_dirs,
        model.name,
        tuple(int(v) for v in pose),
    )
    if key not in _SEEN:
        cfg = model.config(problem.site.frame.resolution, problem.n_dirs)
        _SEEN[key] = (
            visible_mask(problem.grid, pose, cfg.n_dirs, cfg.fov_deg, cfg.max_range, None, cfg.min_range)
            & problem.target
        )
    return _SEEN[key]


def coverage_of(problem, chosen):
    """Exact coverage of [(model, pose)], pre-placed sensors included, by the reference ray caster."""
    masks = [seen(problem, f.model, f.pose) for f in problem.fixed] + [seen(problem, m, p) for m, p in chosen]
    return (np.sum(masks, axis=0) > 0).sum() / problem.target.sum()


def brute_force(problem):
    """The best coverage over every placement that keeps the rules (counts per model, mount cells,
    one sensor per cell, spacing), or None if no placement keeps them."""
    cells = [tuple(int(v) for v in rc) for rc in np.argwhere(problem.mount)]
    poses = [(r, c, d) for r, c in cells for d in range(problem.n_dirs)]
    best = None
    per_model = [list(itertools.combinations(poses, n)) for _, n in problem.sensors]
    for combo in itertools.product(*per_model):
        chosen = [(m, p) for (m, _), group in zip(problem.sensors, combo) for p in group]
        rc = [p[:2] for _, p in chosen] + [tuple(f.pose[:2]) for f in problem.fixed]
        if len(set(rc)) < len(rc):
            continue
        if problem.min_spacing > 0 and any(
            (a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 < problem.min_spacing**2 for a, b in itertools.combinations(rc, 2)
        ):
            continue
        cov = coverage_of(problem, chosen)
        best = cov if best is None else max(best, cov)
    return best


def worst_failure_brute_force(problem):
    """The best worst-single-failure coverage over every placement that keeps the rules."""
    cells = [tuple(int(v) for v in rc) for rc in np.argwhere(problem.mount)]
    poses = [(r, c, d) for r, c in cells for d in range(problem.n_dirs)]
    best = None
    for combo in itertools.product(*[list(itertools.combinations(poses, n)) for _, n in problem.sensors]):
        chosen = [(m, p) for (m, _), group in zip(problem.sensors, combo) for p in group]
        rc = [p[:2] for _, p in chosen] + [tuple(f.pose[:2]) for f in problem.fixed]
        if len(set(rc)) < len(rc) or (
            problem.min_spacing > 0
            and any(
                (a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 < problem.min_spacing**2
                for a, b in itertools.combinations(rc, 2)
            )
        ):
            continue
        masks = [seen(problem, f.model, f.pose) for f in problem.fixed] + [seen(problem, m, p) for m, p in chosen]
        counts = np.sum(masks, axis=0)
        value = min(((counts - m) > 0).sum() for m in masks) / problem.target.sum()
        best = value if best is None else max(best, value)
    return best


def check_plan(problem, plan):
    """The plan keeps the rules and its numbers are the reference's."""
    placed = [s for s in plan.sensors if not s.fixed]
    models = {m.name: m for m in problem.models}
    assert sorted(s.model for s in placed) == sorted(m.name for m, n in problem.sensors for _ in range(n))
    assert all(problem.mount[s.r, s.c] for s in placed)
    rc = [(s.r, s.c) for s in plan.sensors]
    assert len(set(rc)) == len(rc)  # one sensor per cell
    if problem.min_spacing > 0:
        assert all(
            (a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 >= problem.min_spacing**2 for a, b in itertools.combinations(rc, 2)
        )
    chosen = [(models[s.model], (s.r, s.c, s.d)) for s in placed]
    assert plan.coverage == pytest.approx(coverage_of(problem, chosen), abs=1e-12)
    masks = [seen(problem, f.model, f.pose) for f in problem.fixed] + [seen(problem, m, p) for m, p in chosen]
    counts = np.sum(masks, axis=0)
    assert plan.overlap == pytest.approx((counts >= 2).sum() / max(1, (counts > 0).sum()), abs=1e-12)
    left = [((counts - m) > 0).sum() / problem.target.sum() for m in masks]
    assert plan.robustness_min == pytest.approx(min(left)) and plan.robustness_mean == pytest.approx(np.mean(left))


@pytest.mark.parametrize("case", ["mount-target", "fixed", "spacing", "mixed", "mixed-lagrangian", "greedy"])
def test_placement_keeps_the_rules_and_its_bound_holds_against_brute_force(rng, case, monkeypatch):
    lagrangian = []  # the bounds (residual cells) the Lagrangian relaxation returned
    if case == "mixed-lagrangian":  # as if every instance were too large for the MILP
        monkeypatch.setattr(solver, "partition_bound", functools.partial(bounds.partition_bound, max_nonzeros=0))
        bound_of = bounds.lagrangian_bound
        monkeypatch.setattr(
            bounds, "lagrangian_bound", lambda *a, **k: lagrangian.append(bound_of(*a, **k)[0]) or (lagrangian[-1], 0)
        )
    for trial in range(2):
        site = tiny_site(rng)
        free = ~site.obstacles()
        mount = free & (rng.random(free.shape) < 0.3)
        mount[np.argwhere(free)[0][0], np.argwhere(free)[0][1]] = True
        target = free & (rng.random(free.shape) < 0.7)
        target[tuple(np.argwhere(free)[-1])] = True
        kw = dict(mount=mount, target=target, n_dirs=N_DIRS)
        sensors, method = [(NARROW, 2)], "optimum"
        if case == "fixed":
            r, c = np.argwhere(free)[-1]
            kw["fixed"] = [FixedSensor(WIDE, (int(r), int(c), 1))]
        if case == "spacing":
            kw["min_spacing"] = 2.0
        if case.startswith("mixed"):
            sensors = [(NARROW, 1), (WIDE, 1)] if case == "mixed" else [(NARROW, 2), (WIDE, 1)]
        if case == "greedy":
            sensors, method = [(NARROW, 3)], "greedy"
        problem = make_problem(site, sensors, **kw)
        try:
            plan = solve(problem, method, time_limit=10)
        except ValueError as exc:  # spacing can leave no room on a random mount mask: then brute force finds none
            assert "could not fit" in str(exc) and case == "spacing" and brute_force(problem) is None
            continue
        check_plan(problem, plan)
        best = brute_force(problem)
        assert plan.coverage <= best + 1e-12 <= plan.upper_bound + 2e-12, (case, trial, plan.status)
        if plan.proven_optimal:
            assert plan.coverage == pytest.approx(best)
        if case in ("mount-target", "fixed"):  # one model, no spacing: the certified optimiser's exact answer
            assert plan.proven_optimal and "certified optimiser" in plan.status
        if case == "mixed-lagrangian":  # no fixed sensors: residual cells are target cells
            assert lagrangian and lagrangian[-1] >= round(best * problem.target.sum())
            lagrangian.clear()


def test_one_model_without_rules_is_the_paper_s_certified_problem():
    cells = np.zeros((6, 6), np.uint8)
    cells[2:4, 2:4] = OCCUPIED
    site = Site(cells, MapFrame(0.3))
    problem = make_problem(site, [(NARROW, 2)], n_dirs=N_DIRS)
    plan = solve(problem)
    assert plan.proven_optimal and plan.coverage == pytest.approx(brute_force(problem))
    assert plan.n_target == 32 and problem.mount.sum() == 32


def test_pre_placed_sensors_that_cover_everything_leave_nothing_to_add():
    site = Site(np.zeros((1, 3), np.uint8), MapFrame(0.3))
    everything = SensorModel("all", "All", 360.0, None)
    problem = make_problem(site, [(NARROW, 1)], fixed=[FixedSensor(everything, (0, 1, 0))], n_dirs=N_DIRS)
    plan = solve(problem)
    assert plan.coverage == 1.0 and plan.proven_optimal and "cover every target cell" in plan.status
    assert [s.fixed for s in plan.sensors] == [True, False]


def test_plan_poses_in_metres_follow_the_frame():
    cells = np.zeros((3, 4), np.uint8)
    site = Site(cells, MapFrame(0.5, (10.0, 20.0, np.pi / 2)))
    plan = solve(make_problem(site, [(NARROW, 1)], n_dirs=N_DIRS))
    s = plan.sensors[0]
    x, y = site.frame.centre_of(s.r, s.c)
    assert (s.x, s.y) == (float(x), float(y))
    assert s.yaw_deg == pytest.approx((s.d * 90.0 + 90.0) % 360.0)


def test_mount_near_walls_hand_worked():
    grid = np.zeros((5, 5), bool)
    grid[2, 2] = True
    near = mount_near_walls(grid, 1.0)
    assert near.sum() == 4 and near[1, 2] and near[2, 1] and not near[1, 1]  # the diagonal is 1.41 away
    assert mount_near_walls(grid, 1.5).sum() == 8
    assert not mount_near_walls(np.zeros((3, 3), bool), 5.0).any()  # the grid's edge is not a wall


def test_bad_problems_fail_with_one_clear_error():
    site = Site(np.zeros((3, 3), np.uint8), MapFrame(0.3))
    nothing = np.zeros((3, 3), bool)
    cases = [
        (dict(sensors=[]), "sensors must be a non-empty list"),
        (dict(sensors=[(NARROW, 0)]), "count of narrow must be >= 1"),
        (dict(sensors=[(NARROW, 1), (NARROW, 2)]), "sensors lists narrow more than once"),
        (dict(sensors=[("narrow", 1)]), r"sensors must be \(SensorModel, count\) pairs"),
        (dict(sensors=[(NARROW, 1)], mount=nothing), "no mountable cell"),
        (dict(sensors=[(NARROW, 1)], target=nothing), "no target cell"),
        (
            dict(sensors=[(NARROW, 10)]),
            "10 sensors but only 9 mountable cells; place at most 9 \\(one sensor per cell\\)",
        ),
        (dict(sensors=[(NARROW, 1)], mount=np.ones((2, 2), bool)), r"mount must be a bool\[3, 3\] mask"),
        (dict(sensors=[(NARROW, 1)], min_spacing=-1.0), "min_spacing must be in"),
        (dict(sensors=[(NARROW, 1)], fixed=[FixedSensor(NARROW, (0, 0, 9))]), "fixed\\[0\\] pose headings must be in"),
    ]
    for kw, message in cases:
        with pytest.raises(ValueError, match=message):
            make_problem(site, n_dirs=N_DIRS, **kw)
    walled = Site(np.array([[FREE, OCCUPIED]], np.uint8), MapFrame(0.3))
    with pytest.raises(ValueError, match="stands on an obstacle"):
        make_problem(walled, [(NARROW, 1)], fixed=[FixedSensor(NARROW, (0, 1, 0))], n_dirs=N_DIRS)
    with pytest.raises(ValueError, match="the map has no free cell"):
        make_problem(Site(np.full((2, 2), UNKNOWN, np.uint8), MapFrame(0.3)), [(NARROW, 1)])
    with pytest.raises(ValueError, match=r"min_spacing must be in \[0.0, 4.24"):  # longer than the map's diagonal
        make_problem(site, [(NARROW, 2)], min_spacing=5.0, n_dirs=N_DIRS)
    with pytest.raises(ValueError, match=r"n_dirs must be in \[1, 360\]"):
        make_problem(site, [(NARROW, 1)], n_dirs=361)
    crowded = make_problem(site, [(NARROW, 3)], min_spacing=4.0, n_dirs=N_DIRS)  # no two cells of 3 x 3 are 4 apart
    with pytest.raises(ValueError, match="greedy could not fit 3 sensors"):
        solve(crowded)
    problem = make_problem(site, [(NARROW, 1)], n_dirs=N_DIRS)
    with pytest.raises(ValueError, match=r"table must be build_table\(problem\)"):
        solve(problem, table=np.zeros((3, 1), np.uint32))
    other = SensorModel("narrow", "Narrow", 45.0, 0.9)
    with pytest.raises(ValueError, match="unlike the model of that name"):
        make_problem(site, [(NARROW, 1)], fixed=[FixedSensor(other, (0, 0, 0))], n_dirs=N_DIRS)
    with pytest.raises(ValueError, match="two pre-placed sensors share a cell"):
        make_problem(
            site, [(NARROW, 1)], fixed=[FixedSensor(WIDE, (0, 0, 0)), FixedSensor(WIDE, (0, 0, 1))], n_dirs=N_DIRS
        )
    with pytest.raises(ValueError, match="fixed must be a list of FixedSensor"):
        make_problem(site, [(NARROW, 1)], fixed=FixedSensor(WIDE, (0, 0, 0)), n_dirs=N_DIRS)
    with pytest.raises(
        ValueError, match=r"9 sensors but only 8 mountable cells"
    ):  # the pre-placed sensor's cell is taken
        make_problem(site, [(NARROW, 9)], fixed=[FixedSensor(WIDE, (0, 0, 0))], n_dirs=N_DIRS)
    with pytest.raises(ValueError, match="method must be one of optimum, greedy, iql, dqn"):
        solve(make_problem(site, [(NARROW, 1)], n_dirs=N_DIRS), method="qmix")
    with pytest.raises(ValueError, match="learner_config must be an IQLConfig, got DQNConfig"):
        solve(make_problem(site, [(NARROW, 1)], n_dirs=N_DIRS), method="iql", learner_config=dqn.DQNConfig())
    with pytest.raises(ValueError, match="episode_len must be >= 1, got 0"):
        solve(make_problem(site, [(NARROW, 1)], n_dirs=N_DIRS), method="dqn", episode_len=0)
    assert sites.METHODS == ("optimum", "greedy", "iql", "dqn", "learned")
    with pytest.raises(ValueError, match="method 'learned' places for coverage"):
        solve(make_problem(site, [(NARROW, 1)], n_dirs=24), method="learned", objective="worst-failure")


def test_mixed_models_keep_their_counts_where_another_model_would_see_more():
    site = Site(np.zeros((7, 7), np.uint8), MapFrame(0.3))
    mount = np.zeros((7, 7), bool)
    mount[[1, 1, 3, 5, 5, 3], [1, 5, 3, 1, 5, 1]] = True
    problem = make_problem(
        site, [(NARROW, 2), (WIDE, 1)], mount=mount, n_dirs=N_DIRS
    )  # a WIDE sees 12 cells, a NARROW fewer
    plan = solve(problem)
    check_plan(problem, plan)
    assert plan.coverage <= brute_force(problem) + 1e-12 <= plan.upper_bound + 2e-12
    # the per-model MILP proves this placement optimal (the submodular bound alone does not)
    assert plan.proven_optimal and "MILP with a budget per model" in plan.status
    assert not solve(problem, "greedy").proven_optimal


def test_no_mountable_pose_that_sees_a_remaining_target_is_a_result_not_a_crash():
    site = Site(np.zeros((1, 6), np.uint8), MapFrame(0.3))
    mount, target = np.zeros((1, 6), bool), np.zeros((1, 6), bool)
    mount[0, :2], target[0, 5] = True, True  # NARROW reaches 3 cells: the target is out of reach
    plan = solve(make_problem(site, [(NARROW, 2)], mount=mount, target=target, n_dirs=N_DIRS))
    assert plan.coverage == 0.0 and plan.proven_optimal and "no mountable pose sees" in plan.status


def test_the_picture_puts_sensors_on_their_cells_when_the_map_is_turned():
    from jaxlidar.sites import plan_files
    from jaxlidar.sites.plan_plot import site_plan

    site = Site(np.zeros((4, 5), np.uint8), MapFrame(0.5, (1.0, 2.0, 0.7)))
    problem = make_problem(site, [(NARROW, 1)], n_dirs=N_DIRS)
    plan = solve(problem)
    ax = site_plan(site, problem.target, plan_files.visible_sets(problem, plan), plan.sensors, {"narrow": NARROW})
    s = plan.sensors[0]
    (x,), (y,) = ax.lines[0].get_data()
    assert (x, y) == (1.0 + (s.c + 0.5) * 0.5, 2.0 + (s.r + 0.5) * 0.5)


@pytest.mark.parametrize(
    "sensors,fixed",
    [([(NARROW, 2)], False), ([(NARROW, 1), (WIDE, 1)], False), ([(NARROW, 2)], True)],
    ids=["one-model", "mixed", "pre-placed"],
)
def test_worst_failure_objective_and_its_bound_hold_against_brute_force(rng, sensors, fixed):
    site = tiny_site(rng)
    free = ~site.obstacles()
    mount = free & (rng.random(free.shape) < 0.35)
    for r, c in np.argwhere(free)[:2]:
        mount[r, c] = True
    kw = dict(mount=mount, n_dirs=N_DIRS)
    if fixed:
        r, c = np.argwhere(free & ~mount)[0] if (free & ~mount).any() else np.argwhere(free)[-1]
        kw["fixed"] = [FixedSensor(WIDE, (int(r), int(c), 0))]
    problem = make_problem(site, sensors, **kw)
    plain = solve(problem)
    robust = solve(problem, objective="worst-failure")
    check_plan(problem, robust)
    best = worst_failure_brute_force(problem)
    assert robust.objective == "worst-failure" and plain.robust_upper_bound is None
    assert plain.robustness_min <= robust.robustness_min + 1e-12  # the search only moves up from the coverage plan
    assert robust.robustness_min <= best + 1e-12 <= robust.robust_upper_bound + 2e-12
    with pytest.raises(ValueError, match="objective must be one of coverage, worst-failure"):
        solve(problem, objective="robust")


def test_worst_failure_objective_trades_coverage_for_robustness_where_it_can():
    rng = np.random.default_rng(10)  # a map where the coverage plan leaves one sensor carrying a lot alone
    cells = np.where(rng.random((5, 6)) < 0.15, OCCUPIED, FREE).astype(np.uint8)
    problem = make_problem(Site(cells, MapFrame(0.3)), [(NARROW, 3)], n_dirs=N_DIRS)
    plain, robust = solve(problem), solve(problem, objective="worst-failure")
    check_plan(problem, robust)
    assert robust.robustness_min > plain.robustness_min  # 0.577 against 0.462 when written
    assert robust.robustness_min <= robust.robust_upper_bound


def test_the_bound_s_refinement_is_skipped_not_run_out_of_memory(monkeypatch):
    """Its dense steps are not in the table's memory check: where they would not fit the budget
    (here 16 MiB: the 40 x 40 table's 6 copies take 14.6 MiB, its steps 45 MiB), it returns the
    trivial bound instead of building them."""
    rng = np.random.default_rng(3)
    grid = np.where(rng.random((40, 40)) < 0.15, OCCUPIED, FREE).astype(np.uint8)
    problem = make_problem(Site(grid, MapFrame(0.3)), [(NARROW, 2), (WIDE, 2)], n_dirs=N_DIRS)
    table = sites.build_table(problem)
    search = search_of(problem, TableRows(table, sites.mountable_rows(problem)))
    targets = problem.target.reshape(-1)
    rows, _ = search.greedy()
    monkeypatch.setenv("JAXLIDAR_MEMORY_BUDGET_MB", "16")
    cells, how = bounds.partition_bound(problem, search, targets, rows, 5.0)
    assert cells == targets.sum() and "over the memory budget" in how
    monkeypatch.delenv("JAXLIDAR_MEMORY_BUDGET_MB")
    cells, how = bounds.partition_bound(problem, search, targets, rows, 5.0)
    assert search.cells(rows) <= cells < targets.sum() and "over the memory budget" not in how


@pytest.mark.parametrize("case", ["mixed", "fixed-spacing"])
def test_streamed_sets_are_the_table_s_rows_and_their_search_keeps_the_rules_and_a_bound(rng, case):
    """The streamed path (build_sets: one line-of-sight set per mountable cell) against the
    table: the same rows bit for bit and the same gains, so the same greedy (and, mixed, 1-swap)
    placements; its Lagrangian bound is checked against brute force."""
    from jaxlidar.visibility.bits import np_popcount

    for trial in range(2):
        site = tiny_site(rng, (6, 7))
        free = ~site.obstacles()
        mount = free & (rng.random(free.shape) < 0.4)
        mount[tuple(np.argwhere(free)[0])] = True
        kw = dict(mount=mount, target=free & (rng.random(free.shape) < 0.8), n_dirs=N_DIRS)
        sensors = [(NARROW, 1), (WIDE, 1)]
        if case == "fixed-spacing":
            kw.update(fixed=[FixedSensor(WIDE, tuple(int(v) for v in np.argwhere(free)[-1]) + (2,))], min_spacing=1.5)
            sensors = [(NARROW, 2)]
        problem = make_problem(site, sensors, **kw)
        table, sets = sites.build_table(problem), sites.build_sets(problem)
        residual, _ = sites.residual_table(problem, table)
        rows = sites.mountable_rows(problem)
        source = StreamedRows(sets)
        np.testing.assert_array_equal(source.sets(np.arange(len(rows))), residual[rows])
        covered = residual[rows[rng.integers(0, len(rows), 2)]].copy()
        covered = covered[0] | covered[1]
        np.testing.assert_array_equal(source.gains(covered), np_popcount(residual[rows] & ~covered))
        best = brute_force(problem)
        for method in ("greedy", "optimum"):
            try:
                dense, streamed = (
                    solve(problem, method, table=table, time_limit=5),
                    solve(problem, method, sets=sets, time_limit=5),
                )
            except ValueError as exc:  # the spacing left no room on this mount mask
                assert "could not fit" in str(exc) and best is None
                break
            check_plan(problem, streamed)
            if "over the LP's support" in streamed.status:  # the streamed path's own search found better
                assert method == "optimum" and streamed.coverage > dense.coverage
            elif method == "greedy" or case == "mixed":  # one model: the table's path runs the certified optimiser
                assert streamed.sensors == dense.sensors
            assert streamed.coverage <= best + 1e-12 <= streamed.upper_bound + 2e-12, (case, trial, streamed.status)
        else:
            assert (
                "Lagrangian relaxation with a budget per model over the streamed sets" in streamed.status
                or streamed.proven_optimal
            )
            hurried = solve(problem, "optimum", sets=sets, time_limit=1e-6)  # no time left after greedy and 1-swap
            assert hurried.proven_optimal or "no Lagrangian bound" in hurried.status
            assert hurried.coverage <= streamed.coverage <= best + 1e-12 <= hurried.upper_bound + 2e-12
            assert hurried.coverage == streamed.coverage or "over the LP's support" in streamed.status
            # time ran out inside the bound itself (counting the placement): the trivial bound, no error
            search = search_of(problem, StreamedRows(sets))
            targets = sites.residual_cover(problem, sites.fixed_rows(problem))[1]
            placed = np.asarray([sites.mountable_rows(problem)[i] for i in range(problem.k)])
            cells, how, rows, found = bounds.streamed_bound(search, targets, placed, 1e-12)
            assert (cells, how, found) == (int(targets.sum()), "trivial (no time left for the Lagrangian bound)", "")
            assert rows is placed


def test_the_chunk_of_positions_swept_at_once_changes_no_placement_coverage_or_bound(rng, monkeypatch):
    """The streamed sets swept a few positions at a time (a chunk of 3, the last one short) and
    all at once give the same placement, coverage, bound and proof, by greedy and by the optimum's
    path (its LP rounds, the support's search and the steps), with mixed models and a target.
    (The sets' own runs are compared chunk by chunk in tests/optimum/test_streamed.py.)"""

    for _ in range(2):
        site = tiny_site(rng, (7, 8))
        free = ~site.obstacles()
        mount = free & (rng.random(free.shape) < 0.5)
        mount[tuple(np.argwhere(free)[0])] = True
        problem = make_problem(
            site, [(NARROW, 2), (WIDE, 1)], mount=mount, target=free & (rng.random(free.shape) < 0.8), n_dirs=N_DIRS
        )
        whole = sites.build_sets(problem)
        with monkeypatch.context() as patch:
            patch.setattr(memory, "LOS_SETS_CHUNK_BYTES", 4 * whole.words * 3)
            chunked = sites.build_sets(problem)
        assert len(whole.positions) > 3  # so that the chunks are several
        for method in ("greedy", "optimum"):
            a, b = (
                solve(problem, method, sets=whole, time_limit=20),
                solve(problem, method, sets=chunked, time_limit=20),
            )
            assert (a.sensors, a.coverage, a.upper_bound, a.proven_optimal) == (
                b.sensors,
                b.coverage,
                b.upper_bound,
                b.proven_optimal,
            )


def keeps_rules_by_hand(problem, rows, search):
    """Counts per model, mount cells, one sensor per cell and the spacing (pre-placed sensors
    included), from the rows' cells, written apart from the search's own check."""
    idx = [search.index[int(r)] for r in rows]
    rc = [tuple(int(v) for v in search.rc[i]) for i in idx] + [tuple(int(v) for v in f.pose[:2]) for f in problem.fixed]
    counts = np.bincount(search.model[idx], minlength=len(problem.sensors))
    return (
        list(counts) == [n for _, n in problem.sensors]
        and all(problem.mount[r, c] for r, c in rc[: len(idx)])
        and len(set(rc)) == len(rc)
        and all(
            (a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 >= problem.min_spacing**2 for a, b in itertools.combinations(rc, 2)
        )
    )


@pytest.mark.parametrize("case", ["mixed", "spacing", "fixed-spacing"])
def test_the_placement_from_the_lp_s_support_keeps_the_rules_and_never_loses_coverage(rng, case):
    """_support_placement over a random half of the poses as the "support", from a random
    placement made to keep the rules: the rules kept (checked by hand), coverage (the reference
    ray caster's) never below the start's nor above brute force's optimum, the bound it returns
    never below that optimum, and a result line exactly when it raised the coverage."""
    from jaxlidar.visibility.bits import np_unpack_bits

    moved = 0
    for _ in range(4):
        site = tiny_site(rng, (6, 7))
        free = ~site.obstacles()
        mount = free & (rng.random(free.shape) < 0.5)
        mount[tuple(np.argwhere(free)[0])] = True
        sensors, kw = ([(NARROW, 1), (WIDE, 1)], {}) if case == "mixed" else ([(NARROW, 3)], dict(min_spacing=1.5))
        if case == "fixed-spacing":
            sensors, kw["fixed"] = (
                [(NARROW, 2)],
                [FixedSensor(WIDE, tuple(int(v) for v in np.argwhere(free)[-1]) + (2,))],
            )
        problem = make_problem(site, sensors, mount=mount, n_dirs=N_DIRS, **kw)
        sets = sites.build_sets(problem)
        search = search_of(problem, StreamedRows(sets))
        targets = sites.residual_cover(problem, sites.fixed_rows(problem))[1]
        picks = [
            int(rng.choice(np.flatnonzero(search.model == m))) for m, (_, n) in enumerate(sensors) for _ in range(n)
        ]
        try:
            start = search.keep_rules(search.rows[picks])[0]
        except ValueError:  # no room at the spacing for a placement: nothing to search
            continue
        support = rng.permutation(len(search.rows))[: len(search.rows) // 2]

        def cells_of(p):
            return np.flatnonzero(np_unpack_bits(search.source.sets([p])[0], targets.shape[0]))

        def chosen(rows):
            out = []
            for r in rows:
                i = search.index[int(r)]
                out.append(
                    (
                        problem.sensors[search.model[i]][0],
                        tuple(int(v) for v in search.rc[i]) + (int(r) % search.n_dirs,),
                    )
                )
            return out

        rows, cells, bound, found = bounds._support_placement(
            search, cells_of, targets, start, search.cells(start), support, time.perf_counter() + 10
        )
        assert cells == search.cells(rows)
        best, n_target = brute_force(problem), problem.target.sum()
        assert keeps_rules_by_hand(problem, start, search) and keeps_rules_by_hand(problem, rows, search)
        assert coverage_of(problem, chosen(start)) <= coverage_of(problem, chosen(rows)) <= best + 1e-12
        fixed_cells = n_target - targets.sum()  # no target cell is left to the pre-placed sensors' sight
        assert search.cells(rows) + fixed_cells == round(coverage_of(problem, chosen(rows)) * n_target)
        assert bound + fixed_cells >= round(best * n_target)
        assert bool(found) == (search.cells(rows) > search.cells(start))
        moved += bool(found)
    assert moved  # a random start leaves room to improve at least once


def test_solve_takes_the_support_s_placement_where_it_is_better(rng, monkeypatch):
    """Through solve on the streamed path, greedy and 1-swap made to return a random placement
    that keeps the rules: the plan's placement is the support search's where it raised the
    coverage, its numbers the reference's (check_plan), its bound never below brute force's."""
    seen_better = 0
    real_swap = Search.swap
    for trial in range(4):
        site = tiny_site(rng, (6, 7))
        free = ~site.obstacles()
        mount = free & (rng.random(free.shape) < 0.5)
        mount[tuple(np.argwhere(free)[0])] = True
        problem = make_problem(site, [(NARROW, 2)], mount=mount, n_dirs=N_DIRS)
        sets = sites.build_sets(problem)
        draw = np.random.default_rng(trial)

        def poor_greedy(self, quota=None, start=()):
            idx = draw.permutation(len(self.rows))
            picks = []
            for i in idx:
                if len(picks) < self.k and self.far(self.rc[picks]).take(i):
                    picks.append(int(i))
            return self.rows[picks], int(self.source.gains(self.empty_cover()).sum())

        monkeypatch.setattr(Search, "greedy", poor_greedy)
        monkeypatch.setattr(
            Search,
            "swap",
            lambda self, rows, max_rounds=100, deadline=np.inf: (
                (np.asarray(rows), 10**9)
                if max_rounds == 100 and deadline == np.inf
                else real_swap(self, rows, max_rounds, deadline)
            ),
        )
        plan = solve(problem, "optimum", sets=sets, time_limit=10)
        monkeypatch.undo()
        check_plan(problem, plan)
        best = brute_force(problem)
        assert plan.coverage <= best + 1e-12 <= plan.upper_bound + 2e-12
        if "over the LP's support" in plan.status:
            seen_better += 1
            assert "cells" in plan.status.split("over the LP's support")[1]
    assert seen_better  # a random start leaves the support search room at least once


def test_visibility_plan_streams_where_the_table_would_not_fit_and_refuses_what_needs_the_table(monkeypatch):
    from jaxlidar.visibility import memory_budget

    site = Site(np.full((40, 40), FREE, np.uint8), MapFrame(0.3))  # the table 7.7 MB with its copies, the sets 1.5 MB
    problem = make_problem(site, [(NARROW, 2)], n_dirs=N_DIRS)
    table = 6 * sites.site_table_bytes(problem)
    assert sites.visibility_plan(problem) == ("table", table)
    with memory_budget(table - 1):
        kind, need = sites.visibility_plan(problem)
        assert kind == "streamed" and need == sites.sets_bytes(problem) < table
        with pytest.raises(ValueError, match="--method iql needs the site's dense table"):
            sites.visibility_plan(problem, "iql")
        with pytest.raises(ValueError, match="--objective worst-failure needs the site's dense table"):
            sites.visibility_plan(problem, objective="worst-failure")
        plan = solve(problem, "greedy")  # neither given: streamed, as the plan says
        assert plan.status.startswith("placement: greedy") and plan.coverage > 0
    with memory_budget(sites.sets_bytes(problem) - 1):
        with pytest.raises(ValueError, match="even streamed"):
            sites.visibility_plan(problem)
        with pytest.raises(
            ValueError, match="even streamed"
        ):  # built directly: refused before allocating, not a MemoryError
            sites.build_sets(problem)
    with pytest.raises(ValueError, match="give table or sets, not both"):
        solve(problem, table=sites.build_table(problem), sets=sites.build_sets(problem))
    foreign = [
        make_problem(site, [(NARROW, 2)], n_dirs=8),
        make_problem(site, [(WIDE, 2)], n_dirs=N_DIRS),  # other headings, model
        make_problem(site, [(NARROW, 2)], n_dirs=N_DIRS, target=np.eye(40, dtype=bool)),  # another target
        make_problem(site, [(NARROW, 2)], n_dirs=N_DIRS, fixed=[FixedSensor(WIDE, (5, 5, 0))]),
    ]  # a pre-placed sensor's cut
    for other in foreign:  # sets of another problem would count (and bound) the wrong sets
        with pytest.raises(ValueError, match=r"sets must be build_sets\(problem\)"):
            solve(problem, sets=sites.build_sets(other))
    with (
        pytest.raises(ValueError, match="--objective worst-failure needs the site's dense table"),
        memory_budget(table - 1),
    ):
        sites.visibility_plan(problem, "greedy", "worst-failure")


def test_the_streamed_memory_plan_covers_what_the_build_and_the_search_take():
    """sets_bytes is what visibility_plan checks against the budget: it must cover the peak of
    build_sets and of a search over the sets (NumPy's allocations, traced)."""
    import tracemalloc

    from jaxlidar.visibility import geometry

    grid = np.zeros((40, 48), bool)
    grid[10:30, 20] = grid[25, 5:40] = True
    site = Site(np.where(grid, OCCUPIED, FREE).astype(np.uint8), MapFrame(0.3))
    for sensors, n_dirs, mount in [
        ([(NARROW, 2), (WIDE, 1)], 24, None),
        ([(NARROW, 1)], 360, mount_near_walls(grid, 1.0)),
    ]:
        problem = make_problem(site, sensors, n_dirs=n_dirs, mount=mount)
        solve(
            problem, "greedy", sets=sites.build_sets(problem)
        )  # Numba's kernels loaded: their compile is not the data's
        geometry.heading_masks.cache_clear()
        tracemalloc.start()
        solve(problem, "greedy", sets=sites.build_sets(problem))
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert peak <= sites.sets_bytes(problem) <= 4 * peak, (n_dirs, peak, sites.sets_bytes(problem))


@pytest.mark.parametrize("spacing", [0.0, 5**0.5])  # sqrt(5): cells (0, 0) and (1, 2) keep it, to the last ulp
def test_the_gain_network_checking_every_mountable_cell_is_greedy_under_every_rule(rng, spacing):
    """method "learned" with verify = every mountable cell: the network only orders the candidates,
    so the plan is greedy's, with a target mask, a pre-placed sensor and the spacing; whatever the
    weights (an untrained network of the problem's headings and field of view)."""
    import jax

    from jaxlidar import gain
    from jaxlidar.visibility import SensorConfig

    config = gain.GainNetConfig(widths=(4, 8), n_dirs=N_DIRS)
    network = gain.TrainedNetwork(
        net_params=gain.init_net(jax.random.key(1), config),
        config=config,
        sensor=SensorConfig(n_dirs=N_DIRS, fov_deg=NARROW.fov_deg),
        meta={},
    )
    for _ in range(3):
        site = tiny_site(rng, (6, 7))
        free = ~site.obstacles()
        target = free & (rng.random(free.shape) < 0.7)
        r, c = np.argwhere(free)[0]
        problem = make_problem(
            site,
            [(NARROW, 2)],
            target=target,
            fixed=[FixedSensor(WIDE, (int(r), int(c), 0))],
            min_spacing=spacing,
            n_dirs=N_DIRS,
        )
        learned = solve(problem, "learned", network=network, verify=int(problem.mount.sum()))
        greedy = solve(problem, "greedy")
        assert [(s.r, s.c, s.d) for s in learned.sensors] == [(s.r, s.c, s.d) for s in greedy.sensors]
        assert learned.covered == greedy.covered and learned.method == "learned"
        assert learned.coverage == pytest.approx(
            coverage_of(problem, [(NARROW, (s.r, s.c, s.d)) for s in learned.sensors if not s.fixed]), abs=1e-12
        )
