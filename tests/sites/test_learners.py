"""The paper's learners on a site (jaxlidar.sites.learners, sites.solve's "iql" / "dqn"):
the env over the site's table against the reference ray caster, plans that keep the rules and
whose numbers the reference recounts, and the repair of placements that break them."""

import jax.numpy as jnp
import numpy as np
import pytest

from jaxlidar import sites
from jaxlidar.sites import FREE, OCCUPIED, FixedSensor, MapFrame, Site, learners, make_problem, network, solve
from tests.sites.test_placement import N_DIRS, NARROW, WIDE, brute_force, check_plan, coverage_of, seen, tiny_site


def residual_of(problem):
    return sites.residual_table(problem, sites.build_table(problem))


def test_the_site_env_counts_what_the_reference_sees_for_mixed_models_and_pre_placed_sensors(rng):
    site = tiny_site(rng, (6, 7))
    free = ~site.obstacles()
    mount = free & (rng.random(free.shape) < 0.6)
    mount[tuple(np.argwhere(free)[0])] = mount[tuple(np.argwhere(free)[1])] = mount[tuple(np.argwhere(free)[2])] = True
    target = free & (rng.random(free.shape) < 0.8)
    target[tuple(np.argwhere(free)[-1])] = True
    r, c = np.argwhere(free & ~mount)[0] if (free & ~mount).any() else np.argwhere(free)[-1]
    problem = make_problem(
        site,
        [(NARROW, 2), (WIDE, 1)],
        mount=mount,
        target=target,
        n_dirs=N_DIRS,
        fixed=[FixedSensor(WIDE, (int(r), int(c), 0))],
    )
    env, params = learners.site_env(problem, *residual_of(problem))
    assert env.config.n_models == 2 and np.asarray(params.agent_model).tolist() == [0, 0, 1]
    cells = np.argwhere(problem.mount)
    fixed_seen = seen(problem, WIDE, (int(r), int(c), 0))
    left = problem.target & ~fixed_seen
    for _ in range(10):
        pick = cells[rng.choice(len(cells), 3, replace=False)]
        pose = np.concatenate([pick, rng.integers(0, N_DIRS, (3, 1))], axis=1)
        state = env.state_from_pose(jnp.asarray(pose, jnp.int32), params)
        masks = [seen(problem, m, p) & left for m, p in zip((NARROW, NARROW, WIDE), pose)]
        counts = np.sum(masks, axis=0)
        assert float(state.coverage) == pytest.approx((counts > 0).sum() / left.sum(), abs=1e-6)
        assert float(state.overlap) == pytest.approx((counts >= 2).sum() / max(1, (counts > 0).sum()), abs=1e-6)
        # and the plan's count of the same sensors, pre-placed one included, is the reference's
        chosen = [(m, tuple(p)) for m, p in zip((NARROW, NARROW, WIDE), pose)]
        covered = coverage_of(problem, chosen) * problem.target.sum()
        assert covered == pytest.approx(fixed_seen[problem.target].sum() + (counts > 0).sum())


@pytest.mark.e2e
@pytest.mark.parametrize("method", ["iql", "dqn"])
def test_learned_plans_keep_the_rules_recount_exactly_and_repeat_by_seed(rng, method):
    site = tiny_site(rng, (5, 6))
    free = ~site.obstacles()
    mount = free & (rng.random(free.shape) < 0.4)
    mount[np.unravel_index(np.flatnonzero(free)[::4], free.shape)] = True  # room for three at the spacing
    problem = make_problem(site, [(NARROW, 2), (WIDE, 1)], mount=mount, n_dirs=N_DIRS, min_spacing=1.5)
    plan = solve(problem, method, seed=3)
    check_plan(problem, plan)  # counts per model, mount cells, one per cell, spacing; coverage by the reference
    assert (
        plan.method == method
        and f"{method.upper()}, the best state of its" in plan.status
        and "seed 3, 40,000 env steps" in plan.status
    )
    assert plan.coverage <= brute_force(problem) + 1e-12 <= plan.upper_bound + 2e-12
    if method == "iql":
        again = solve(problem, method, seed=3)
        assert [(s.model, s.r, s.c, s.d) for s in again.sensors] == [(s.model, s.r, s.c, s.d) for s in plan.sensors]


def corridor_plan(monkeypatch, length, learned_poses):
    """(problem, plan) of three NARROWs 2 cells apart in an open 1 x ``length`` corridor, placed
    by "iql" whose training is patched to return ``learned_poses``; the plan keeps the rules."""
    site = Site(np.full((1, length), FREE, np.uint8), MapFrame(0.3))
    problem = make_problem(site, [(NARROW, 3)], n_dirs=N_DIRS, min_spacing=2.0)
    rows = network.pose_index(np.array(learned_poses), length, N_DIRS, height=1)
    monkeypatch.setattr(learners, "train", lambda *a: (rows, {"reading": "training", "env_steps": 1, "seed": 0}))
    plan = solve(problem, "iql")
    check_plan(problem, plan)
    return problem, plan


def test_a_learned_placement_that_breaks_the_rules_is_repaired_keeping_the_largest(monkeypatch):
    """By hand: an open 1 x 9 corridor, 0.3 m cells, a NARROW (90 degrees, 3 cells) facing east
    sees its own cell and the 3 east of it, facing north or south its own cell only; spacing 2
    cells. The learner's (patched) placement: sensor 0 at column 0 facing east (4 cells), sensor 1
    on the same cell facing west (its own cell), sensor 2 at column 1 facing east (4 cells, one cell
    from sensor 0). Kept: sensor 0 (of the two that see 4, the first); sensor 2 (too close) and
    sensor 1 (same cell) are placed again: greedy at >= 2 cells from column 0 adds 4 cells at
    column 4 facing east (the first of the poses that add 4), then, at >= 2 from columns 0 and
    4, 1 cell (column 8) at column 6 facing east: all 9 cells."""
    problem, plan = corridor_plan(monkeypatch, 9, [[0, 0, 0], [0, 0, 2], [0, 1, 0]])
    assert "2 sensor(s) placed again by greedy to keep the rules" in plan.status
    assert [(s.c, s.d) for s in plan.sensors] == [(0, 0), (4, 0), (6, 0)] and plan.covered == 9


def test_a_placement_that_cannot_be_repaired_under_the_spacing_falls_back_to_greedy_s(monkeypatch):
    """A 1 x 5 corridor, 2 cells apart, 3 sensors: the learner's (patched) cells 1, 3 and 1 keep
    1 and 3, and no cell is 2 from both; greedy's placement (which keeps the rules) is the plan."""
    problem, plan = corridor_plan(monkeypatch, 5, [[0, 1, 0], [0, 3, 2], [0, 1, 2]])
    assert plan.status.startswith(
        "placement: greedy (IQL, the best state of its training (seed 0, 1 env steps) could not be repaired"
    )
    assert sorted(s.c for s in plan.sensors) == [0, 2, 4]


def test_learned_methods_refuse_a_site_over_the_memory_budget_before_training(monkeypatch):
    cells = np.zeros((8, 8), np.uint8)
    cells[3, 2:6] = OCCUPIED
    problem = make_problem(Site(cells, MapFrame(0.3)), [(NARROW, 2)], n_dirs=N_DIRS)
    monkeypatch.setattr(learners, "train", lambda *a: pytest.fail("trained over the budget"))
    from jaxlidar.visibility import memory_budget

    need = learners.learner_bytes(problem, "dqn")
    assert need > learners.learner_bytes(problem, "iql") > sites.site_table_bytes(problem)
    with (
        memory_budget(need - 1),
        pytest.raises(ValueError, match="--method dqn on this site needs about .* over the memory budget"),
    ):
        solve(problem, "dqn")
    with pytest.raises(ValueError, match=r"seed must be in \[0, 2147483647\]"):
        solve(problem, "iql", seed=-1)
