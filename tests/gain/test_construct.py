"""The gain network on a real site: placement under the site's rules (mount cells, target cells,
pre-placed sensors, minimum spacing) against a plain-Python greedy on the reference caster's
table, the packaged network format (round trip, refusals) and the network in the repository."""

import dataclasses

import jax
import numpy as np
import pytest

from jaxlidar import checkpoint, gain, maps
from jaxlidar.optimum.heuristics import lazy_greedy
from jaxlidar.reference import visibility as ref_vis
from jaxlidar.visibility import SensorConfig, visibility_table
from jaxlidar.visibility.bits import np_pack_bits
from tests.helpers import random_grid

SENSOR = SensorConfig(n_dirs=8, fov_deg=90.0, max_range=4.5, min_range=1.0)
TINY = gain.GainNetConfig(widths=(4, 8), n_dirs=8, batch=4, steps=40, log_every=20, lr=3e-3)


def _site(rng, grid, spacing):
    """Random rules on ``grid``: mount and target cells, one pre-placed sensor, the spacing."""
    free = ~grid
    mount = free & (rng.random(grid.shape) < 0.6)
    target = free & (rng.random(grid.shape) < 0.7)
    fixed = tuple(int(v) for v in np.argwhere(free)[rng.integers(free.sum())]) + (int(rng.integers(SENSOR.n_dirs)),)
    return mount, target, fixed, spacing


def _reference_greedy(grid, mount, target, fixed, spacing, k):
    """Greedy under the site's rules on the reference caster's table, in plain Python: each step
    the largest gain over the target cells left (lowest pose index on ties) among the mountable
    cells that are none of the sensors' cells and at least ``spacing`` from each."""
    h, w = grid.shape
    table = ref_vis.visibility_table(grid, SENSOR.n_dirs, SENSOR.fov_deg, SENSOR.max_range, SENSOR.min_range)
    row = lambda r, c, d: table[(r * w + c) * SENSOR.n_dirs + d] & target.reshape(-1)  # noqa: E731
    covered = row(*fixed).copy()
    taken, poses = [fixed[:2]], []
    for _ in range(k):
        best = None
        for r in range(h):
            for c in range(w):
                if not mount[r, c] or any(
                    (r - a) ** 2 + (c - b) ** 2 == 0 or (r - a) ** 2 + (c - b) ** 2 < spacing**2 - 1e-9
                    for a, b in taken
                ):
                    continue
                for d in range(SENSOR.n_dirs):
                    gain = int((row(r, c, d) & ~covered).sum())
                    if best is None or gain > best[0]:
                        best = (gain, (r, c, d))
        poses.append(best[1])
        covered |= row(*best[1])
        taken.append(best[1][:2])
    return poses, int(covered.sum())


@pytest.mark.parametrize("spacing", [0.0, 2.5])
def test_checking_every_mountable_cell_is_greedy_under_the_rules(rng, spacing):
    """Checked exactly at every mountable cell, the network only orders the candidates: the picks
    are the rule-keeping greedy's, on the sensor's ranges, whatever the weights."""
    params = gain.init_net(jax.random.key(0), TINY)
    grid = random_grid(rng, (9, 10), 0.2)
    mount, target, fixed, spacing = _site(rng, grid, spacing)
    h, w = grid.shape
    fixed_row = np.asarray(visibility_table(grid, SENSOR))[(fixed[0] * w + fixed[1]) * SENSOR.n_dirs + fixed[2]]
    rules = gain.SiteRules(
        mount=mount, target=target, fixed_cover=fixed_row, fixed_rc=np.array([fixed[:2]]), min_spacing=spacing
    )
    placed = gain.place(params, TINY, grid, 3, SENSOR, verify=int(mount.sum()), site=rules)
    poses, cells = _reference_greedy(grid, mount, target, fixed, spacing, 3)
    assert [tuple(p) for p in placed.poses.tolist()] == poses
    fixed_cells = int(
        (
            ref_vis.visibility_table(grid, SENSOR.n_dirs, SENSOR.fov_deg, SENSOR.max_range, SENSOR.min_range)[
                (fixed[0] * w + fixed[1]) * SENSOR.n_dirs + fixed[2]
            ]
            & target.reshape(-1)
        ).sum()
    )
    assert placed.covered == cells - fixed_cells  # what the placed sensors add


def test_the_network_alone_takes_its_best_allowed_score_given_what_counts(rng):
    """verify=0 under rules: every pick is the best-scored pose of a cell the rules allow, the
    network shown the cells that add nothing (covered, or outside the target) as covered; scores
    recomputed apart by the training path's convolutions."""
    params = gain.init_net(jax.random.key(5), TINY)
    grid = random_grid(rng, (10, 9), 0.2)
    mount, target, fixed, spacing = _site(rng, grid, 2.0)
    h, w = grid.shape
    table = ref_vis.visibility_table(grid, SENSOR.n_dirs, SENSOR.fov_deg, SENSOR.max_range, SENSOR.min_range)
    row = lambda p: table[(p[0] * w + p[1]) * SENSOR.n_dirs + p[2]] & target.reshape(-1)  # noqa: E731
    rules = gain.SiteRules(
        mount=mount,
        target=target,
        fixed_cover=np_pack_bits(row(fixed)),
        fixed_rc=np.array([fixed[:2]]),
        min_spacing=spacing,
    )
    placed = gain.place(params, TINY, grid, 3, SENSOR, verify=0, site=rules)
    covered, taken = row(fixed).copy(), [fixed[:2]]
    for pose in placed.poses:
        dead = (covered | ~target.reshape(-1)).reshape(h, w)
        s = np.asarray(gain.scores(params, TINY, grid, dead))
        allowed = np.array(
            [
                [mount[r, c] and all(0 < (r - a) ** 2 + (c - b) ** 2 >= spacing**2 for a, b in taken) for c in range(w)]
                for r in range(h)
            ]
        )
        s = np.where(allowed[..., None], s, -np.inf)
        assert tuple(pose) == np.unravel_index(int(np.argmax(s)), s.shape)
        covered |= row(pose)
        taken.append(tuple(pose[:2]))


def test_site_rules_that_do_not_fit_are_refused(rng):
    params = gain.init_net(jax.random.key(0), TINY)
    grid = np.zeros((6, 7), bool)
    ok = dict(
        mount=~grid, target=~grid, fixed_cover=np.zeros(2, np.uint32), fixed_rc=np.zeros((0, 2), int), min_spacing=0.0
    )
    for bad, name in [
        (dict(mount=np.ones((6, 6), bool)), "site.mount"),
        (dict(target=np.ones((6, 7))), "site.target"),
        (dict(fixed_cover=np.zeros(3, np.uint32)), "site.fixed_cover"),
        (dict(fixed_rc=np.array([[6, 0]])), "site.fixed_rc"),
        (dict(min_spacing=-1.0), "site.min_spacing"),
        (dict(mount=np.zeros((6, 7), bool)), "no cell may hold"),
    ]:
        with pytest.raises(ValueError, match=name):
            gain.place(params, TINY, grid, 1, SENSOR, site=gain.SiteRules(**(ok | bad)))
    crowded = gain.SiteRules(**(ok | dict(min_spacing=10.0)))
    with pytest.raises(ValueError, match="could not fit 2 sensors: after 1"):
        gain.place(params, TINY, grid, 2, SENSOR, site=crowded)
    with pytest.raises(ValueError, match="k must be in"):  # one sensor per cell on a site
        gain.place(params, TINY, grid, 43, SENSOR, site=gain.SiteRules(**ok))


def test_a_packaged_network_round_trips_and_bad_files_are_refused(tmp_path):
    params = gain.init_net(jax.random.key(3), TINY)
    path = tmp_path / "net.npz"
    gain.save_network(path, params, TINY, SENSOR, dict(trained_by="a test"))
    net = gain.load_network(path)
    assert net.config == TINY and net.sensor == SENSOR and net.meta["trained_by"] == "a test"
    for a, b in zip(jax.tree.leaves(params), jax.tree.leaves(net.net_params)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    # the digest is the network's, not the file's: another file (another record) of it, the same;
    # one weight changed, or another sensor, another
    gain.save_network(tmp_path / "copy.npz", params, TINY, SENSOR, dict(trained_by="someone else"))
    assert gain.digest(gain.load_network(tmp_path / "copy.npz")) == gain.digest(net)
    leaves, tree = jax.tree_util.tree_flatten(params)
    leaves[0] = np.asarray(leaves[0]).copy()
    leaves[0].flat[0] += 1e-3
    nudged = jax.tree_util.tree_unflatten(tree, leaves)
    assert gain.digest(dataclasses.replace(net, net_params=nudged)) != gain.digest(net)
    assert gain.digest(dataclasses.replace(net, sensor=SensorConfig(max_range=10.0))) != gain.digest(net)
    with pytest.raises(ValueError, match="does not exist"):
        gain.load_network(tmp_path / "none.npz")
    checkpoint.save(tmp_path / "plain.npz", params, dict(config="tiny"))  # a checkpoint, not a packaged network
    with pytest.raises(ValueError, match="not a packaged gain network.*kind"):
        gain.load_network(tmp_path / "plain.npz")
    other = gain.init_net(jax.random.key(3), dataclasses.replace(TINY, widths=(4, 4)))
    meta = checkpoint.read_meta(path)
    checkpoint.save(tmp_path / "mismatch.npz", other, meta)  # weights of another config than its meta says
    with pytest.raises(ValueError, match="not a packaged gain network.*leaf"):
        gain.load_network(tmp_path / "mismatch.npz")
    checkpoint.save(tmp_path / "nan.npz", jax.tree.map(lambda x: x * np.nan, params), meta)
    with pytest.raises(ValueError, match="not finite"):
        gain.load_network(tmp_path / "nan.npz")
    (tmp_path / "cut.npz").write_bytes(path.read_bytes()[:100])
    with pytest.raises(ValueError, match="not a packaged gain network"):
        gain.load_network(tmp_path / "cut.npz")
    with pytest.raises(ValueError, match="config"):
        gain.save_network(path, params, None, SENSOR)
    with pytest.raises(ValueError, match="is a folder"):
        gain.load_network(tmp_path)
    foreign = [
        ([1, 2], "not a JSON object"),
        (dict(meta, config="tiny"), "no config record"),
        (
            dict(meta, sensor=dataclasses.asdict(dataclasses.replace(SENSOR, n_dirs=4))),
            "scores 8 headings, its sensor has 4",
        ),
        (dict(meta, config=dict(meta["config"], widths=[100_000, 100_000])), "claims a network of widths"),
    ]
    for i, (bad_meta, message) in enumerate(foreign):
        checkpoint.save(tmp_path / f"foreign{i}.npz", params, bad_meta)
        with pytest.raises(ValueError, match=message):
            gain.load_network(tmp_path / f"foreign{i}.npz")


def test_the_network_in_the_repository_loads_and_places_near_greedy():
    """jaxlidar/data/gain_net.npz, what `jaxlidar place --method learned` uses on a fresh clone:
    the default experiment's settings, the paper's sensor, and on paper map 4 the network alone
    within 10% of static greedy at K = 3 (it measured 97% of the optimum there: a broken network,
    or a network the code no longer reads the way it was trained, falls far short)."""
    net = gain.load_network()
    assert net.config == gain.GainNetConfig(steps=4000, log_every=100) and net.sensor == SensorConfig()
    assert net.meta["trained_by"] == "python -m experiments.learned" and net.meta["settings"]["train_maps"] == 300
    grid = maps.paper_map(4)
    _, cells, _ = lazy_greedy(np.asarray(visibility_table(grid, SensorConfig())), 3)
    placed = gain.place(net.net_params, net.config, grid, 3, SensorConfig(), verify=0)
    assert placed.covered >= 0.9 * cells, (placed.covered, cells)
