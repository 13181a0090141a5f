"""Visibility: JAX paths against the plain-Python reference, exactly, plus hand-worked cases."""

import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxlidar import visibility
from jaxlidar.reference import visibility as ref
from jaxlidar.visibility import SensorConfig, pose_index, pose_masks, pose_of, table, visibility_table, visible_mask
from jaxlidar.visibility.bits import np_unpack_bits
from tests.helpers import random_grid

CONFIGS = [
    SensorConfig(n_dirs=8, fov_deg=90.0),
    SensorConfig(
        n_dirs=24, fov_deg=70.4, max_range=3.5, min_range=np.sqrt(2.0)
    ),  # a blind zone, boundary on a diagonal
    SensorConfig(n_dirs=5, fov_deg=360.0, max_range=np.sqrt(5.0)),
]


def ref_table(grid, cfg):
    return ref.visibility_table(grid, cfg.n_dirs, cfg.fov_deg, cfg.max_range, cfg.min_range)


@pytest.mark.parametrize("cfg", CONFIGS, ids=lambda c: f"{c.n_dirs}dirs-{c.fov_deg}-{c.max_range}-{c.min_range:g}")
def test_table_equals_reference_on_random_maps(rng, cfg):
    build = jax.jit(visibility_table, static_argnums=1)
    for shape in [(6, 7), (7, 5)]:
        for _ in range(6):
            grid = random_grid(rng, shape, density=rng.uniform(0.1, 0.45))
            got = np_unpack_bits(np.asarray(build(grid, cfg)), shape[0] * shape[1])
            np.testing.assert_array_equal(got, ref_table(grid, cfg))


@pytest.mark.parametrize("cfg", CONFIGS, ids=lambda c: f"{c.n_dirs}dirs-{c.fov_deg}-{c.max_range}-{c.min_range:g}")
def test_the_table_does_not_depend_on_how_many_source_rows_a_step_builds(rng, cfg):
    grid = random_grid(rng, (6, 8), density=0.3)
    expected = ref_table(grid, cfg)
    for rows in (1, 2, 3, 6):  # every divisor of H = 6
        np.testing.assert_array_equal(
            np_unpack_bits(np.asarray(table._table(jnp.asarray(grid), cfg, rows)), 48), expected
        )
    assert visibility.table_rows_per_chunk((60, 60), SensorConfig()) == 60  # the paper maps: one step
    assert visibility.table_rows_per_chunk((128, 128), SensorConfig()) == 4  # 128 x 128: 32 steps of 4 rows
    assert visibility.table_rows_per_chunk((127, 127), SensorConfig()) == 1  # a prime side: a row at a time


def test_on_the_fly_equals_reference_and_table(rng):
    cfg = SensorConfig(n_dirs=12, fov_deg=100.0)
    f = jax.jit(visible_mask, static_argnums=2)
    for _ in range(3):
        grid = random_grid(rng, (9, 8), 0.25)
        table = np.asarray(visibility_table(grid, cfg))
        for _ in range(15):
            pose = (int(rng.integers(9)), int(rng.integers(8)), int(rng.integers(12)))
            got = np.asarray(f(grid, jnp.array(pose), cfg))
            np.testing.assert_array_equal(got, ref.visible_mask(grid, pose, 12, 100.0))
            np.testing.assert_array_equal(pose_masks(table, [pose], (9, 8))[0], got)


def test_vmap_over_poses_and_grids_equals_loop(rng):
    cfg = SensorConfig(n_dirs=6, fov_deg=120.0)
    grids = np.stack([random_grid(rng, (6, 6), 0.3) for _ in range(4)])
    poses = np.stack([rng.integers(0, [6, 6, 6]) for _ in range(4)]).astype(np.int32)
    batched = jax.jit(jax.vmap(visible_mask, in_axes=(0, 0, None)), static_argnums=2)(grids, poses, cfg)
    for g, p, b in zip(grids, poses, np.asarray(batched)):
        np.testing.assert_array_equal(b, np.asarray(visible_mask(g, p, cfg)))
    tables = jax.vmap(visibility_table, in_axes=(0, None))(grids, cfg)
    for g, t in zip(grids, np.asarray(tables)):
        np.testing.assert_array_equal(t, np.asarray(visibility_table(g, cfg)))


def test_jit_equals_no_jit(rng):
    cfg = SensorConfig(n_dirs=4, fov_deg=180.0)
    grid = random_grid(rng, (3, 5), 0.3)  # small: without jit every op of the builder runs (and compiles) alone
    with jax.disable_jit():
        slow = np.asarray(visibility_table(grid, cfg))
    fast = np.asarray(jax.jit(visibility_table, static_argnums=1)(grid, cfg))
    np.testing.assert_array_equal(slow, fast)


def test_table_compiles_once_for_many_maps(rng):
    cfg = SensorConfig(n_dirs=4, fov_deg=90.0)

    @jax.jit
    @chex.assert_max_traces(n=1)
    def build(grid):
        return visibility_table(grid, cfg)

    for _ in range(3):
        build(random_grid(rng, (5, 5), 0.3))


def test_line_of_sight_is_symmetric(rng):
    cfg = SensorConfig(n_dirs=1, fov_deg=360.0)
    for _ in range(3):
        grid = random_grid(rng, (7, 7), 0.35)
        vis = np_unpack_bits(np.asarray(visibility_table(grid, cfg)), 49)  # (49 poses, 49 cells)
        np.testing.assert_array_equal(vis, vis.T)


def test_table_layout_and_size():
    grid = np.zeros((60, 60), bool)
    table = visibility_table(grid, SensorConfig())
    assert table.shape == (60 * 60 * 24, 113) and table.dtype == jnp.uint32
    assert table.nbytes == 86400 * 113 * 4  # about 39 MB
    # Pose (r, c, d) is row (r * W + c) * n_dirs + d; cell k is bit k % 32 of word k // 32.
    row = np.asarray(table[(10 * 60 + 20) * 24 + 0])
    own = 10 * 60 + 20
    assert (row[own // 32] >> (own % 32)) & 1
    mask = np_unpack_bits(row, 3600).reshape(60, 60)
    assert mask[10, 59] and not mask[10, 0] and not mask[30, 20]


# ---------------------------------------------------------------- hand-worked cases


def vis(grid, pose, n_dirs=1, fov=360.0, max_range=None, min_range=0.0):
    cfg = SensorConfig(n_dirs=n_dirs, fov_deg=fov, max_range=max_range, min_range=min_range)
    pose = tuple(pose) + (0,) * (3 - len(pose))  # (r, c) means heading 0
    return np.asarray(visible_mask(np.asarray(grid, bool), jnp.array(pose), cfg))


def test_shadow_behind_a_wall():
    g = np.zeros((5, 7), bool)
    g[1:4, 3] = True  # a wall in column 3, rows 1-3
    m = vis(g, (2, 0))
    assert not m[2, 4:].any()  # straight behind the wall
    assert not m[1, 4] and not m[3, 4]  # the segment crosses the wall's interior
    # (2,0)->(0,6): at column 3 the row coordinate is exactly 1.0, inside cell (1, 3): blocked.
    # (2,0)->(0,4): reaches column 3 at row 0.5, having crossed the interior of (1, 3): blocked.
    assert not m[0, 6] and not m[0, 4]
    assert m[0, 2] and m[4, 2]  # targets in front of the wall
    assert m[:, :3].all()  # in front of the wall everything is seen
    assert not m[1:4, 3].any()  # obstacle cells are never visible


def test_segment_through_obstacle_centre_row_blocks():
    g = np.zeros((5, 7), bool)
    g[1, 3] = True
    # (2, 0) -> (0, 6) passes through (1, 3) exactly: the centre of the obstacle.
    assert not vis(g, (2, 0))[0, 6]
    g2 = np.zeros((5, 7), bool)
    g2[2, 3] = True
    assert vis(g2, (2, 0))[0, 6]


def test_corner_grazing_does_not_block():
    g = np.array([[0, 1], [1, 0]], bool)  # obstacles touch the diagonal only at (0.5, 0.5)
    assert vis(g, (0, 0))[1, 1]
    assert vis(g, (1, 1))[0, 0]


def test_edge_midpoint_crossing_blocks():
    # (0,0)->(2,1) passes the point (1, 0.5) between (1,0) and (1,1): it enters both interiors.
    for blocked_cell in [(1, 0), (1, 1)]:
        g = np.zeros((3, 2), bool)
        g[blocked_cell] = True
        assert not vis(g, (0, 0))[2, 1]


def test_fov_boundary_is_inclusive():
    g = np.zeros((5, 5), bool)
    m = vis(g, (2, 2, 0), n_dirs=4, fov=90.0)  # heading 0 = +column, +-45 degrees
    assert m[1, 3] and m[3, 3]  # bearings exactly +-45 degrees
    assert m[2, 4] and m[2, 3]
    assert not m[0, 3] and not m[4, 3]  # bearings +-63.4 degrees
    assert not m[2, 1]  # behind
    m = vis(g, (2, 2, 1), n_dirs=4, fov=90.0)  # heading 1 = 90 degrees = +row (downwards)
    assert m[3, 3] and m[3, 1] and m[4, 2] and not m[1, 2]
    # A tiny field of view still sees along its axis, and the own cell.
    m = vis(g, (2, 2, 0), n_dirs=4, fov=1e-6)
    assert m[2, 2:].all() and m.sum() == 3


def test_range_boundary_is_inclusive():
    g = np.zeros((7, 7), bool)
    m = vis(g, (0, 0), max_range=5.0)
    assert m[3, 4] and m[4, 3] and m[5, 0] and m[0, 5]  # distance exactly 5
    assert not m[4, 4] and not m[6, 0]
    m = vis(g, (0, 0), max_range=np.sqrt(2.0))
    assert m[1, 1] and not m[2, 0] and m.sum() == 4


def test_blind_zone_hides_near_cells_and_the_own_cell():
    g = np.zeros((5, 5), bool)
    m = vis(g, (2, 2), min_range=2.0)
    assert not m[1:4, 1:4].any()  # the own cell (distance 0), 1 and sqrt(2) away: blind
    assert m[0, 2] and m[2, 4] and m.sum() == 16  # distance exactly 2 is seen
    m = vis(g, (2, 2), min_range=1.0, max_range=1.0 + 1e-9)
    assert m.sum() == 4 and not m[2, 2]  # only the four neighbours at distance 1
    m = vis(g, (2, 2), min_range=np.sqrt(2.0))  # in floats sqrt(2)**2 > 2: the diagonal is still exactly at the limit
    assert m[1, 1] and m[3, 3] and not m[1, 2] and m.sum() == 20


def test_own_cell_and_obstacle_pose():
    g = np.zeros((3, 3), bool)
    g[0, 0] = True
    m = vis(g, (1, 1, 0), n_dirs=4, fov=1e-6, max_range=0.5)
    assert m[1, 1] and m.sum() == 1
    assert vis(g, (0, 0)).sum() == 0  # a pose on an obstacle sees nothing


def test_bad_sensor_config():
    with pytest.raises(ValueError, match="n_dirs"):
        SensorConfig(n_dirs=0)
    with pytest.raises(ValueError, match="fov_deg"):
        SensorConfig(fov_deg=0.0)
    with pytest.raises(ValueError, match="fov_deg"):
        SensorConfig(fov_deg=360.5)
    with pytest.raises(ValueError, match="max_range"):
        SensorConfig(max_range=0.0)
    with pytest.raises(ValueError, match="max_range"):
        SensorConfig(max_range=-1.0)
    with pytest.raises(ValueError, match=r"min_range must be in \[0.0, inf\)"):
        SensorConfig(min_range=-0.5)
    with pytest.raises(ValueError, match="min_range must be < max_range"):
        SensorConfig(min_range=3.0, max_range=3.0)


def test_bad_grid_and_pose():
    with pytest.raises(ValueError, match="2-D"):
        visibility_table(np.zeros((3,), bool))
    with pytest.raises(ValueError, match="bool"):
        visibility_table(np.zeros((3, 3), np.int32))
    with pytest.raises(ValueError, match="no free cell"):
        visibility_table(np.ones((3, 3), bool))
    with pytest.raises(ValueError, match="pose row"):
        visible_mask(np.zeros((3, 3), bool), jnp.array([3, 0, 0]))
    with pytest.raises(ValueError, match="pose heading"):
        visible_mask(np.zeros((3, 3), bool), jnp.array([0, 0, 24]))
    with pytest.raises(ValueError, match="shape"):
        visible_mask(np.zeros((3, 3), bool), jnp.array([0, 0]))


def test_one_table_builder_compiles_once_per_shape(rng, caplog):
    # env.make_params, the protocol and direct calls all go through one compiled builder
    from jaxlidar.env import EnvConfig, LidarEnv
    from jaxlidar.paper.protocol import zero_shot_maps

    cfg = SensorConfig(n_dirs=3, fov_deg=75.0)  # a sensor no other test uses: nothing cached yet
    env = LidarEnv(EnvConfig(height=60, width=60, n_agents=1, sensor=cfg))
    with jax.log_compiles(), caplog.at_level("WARNING"):
        env.make_params(random_grid(rng, (60, 60), 0.2))
        zero_shot_maps("test", 1, 1, cfg)
        visibility_table(random_grid(rng, (60, 60), 0.3), cfg)
    compiles = [r.getMessage() for r in caplog.records if "Compiling" in r.getMessage() and "table" in r.getMessage()]
    assert len(compiles) == 1, compiles


def test_pose_codec_round_trips_on_host_and_device():
    idx = np.arange(6 * 7 * 8)
    rcd = pose_of(idx, 7, 8, height=6)
    assert (
        rcd.dtype == np.int32 and ((rcd[:, 0] * 7 + rcd[:, 1]) * 8 + rcd[:, 2] == idx).all()
    )  # by hand, not by the codec
    np.testing.assert_array_equal(pose_index(rcd, 7, 8, height=6), idx)
    dev = pose_of(jnp.asarray(idx), 7, 8, height=6)
    assert isinstance(dev, jax.Array) and dev.dtype == jnp.int32
    np.testing.assert_array_equal(np.asarray(jax.jit(lambda i: pose_of(i, 7, 8, height=6))(jnp.asarray(idx))), rcd)


def test_pose_masks_and_table_n_dirs_check_their_input(rng):
    cfg = SensorConfig(n_dirs=4, fov_deg=90.0)
    grid = random_grid(rng, (5, 6), 0.2)
    table = np.asarray(visibility_table(grid, cfg))
    masks = pose_masks(table, [(1, 2, 3), (0, 0, 0)], grid.shape)
    assert masks.shape == (2, 5, 6)
    np.testing.assert_array_equal(masks[0], ref.visible_mask(grid, (1, 2, 3), 4, 90.0))
    with pytest.raises(ValueError, match=r"pose rows must be in \[0, 4\], got \[5\]"):
        pose_masks(table, [(5, 0, 0)], grid.shape)  # row 5 is off a 5-row grid: no silent clamp
    with pytest.raises(ValueError, match="pose must be integers"):
        pose_masks(table, [(1.5, 0, 0)], grid.shape)  # was: truncated to row 1
    with pytest.raises(ValueError, match="pose must be integers"):
        visible_mask(grid, np.array([1.5, 1.5, 0.5]), cfg)
    with pytest.raises(ValueError, match="table must have shape"):
        pose_masks(table[:-1], [(0, 0, 0)], grid.shape)


def test_a_table_that_would_not_fit_the_memory_budget_is_refused_before_the_build(monkeypatch):
    monkeypatch.setenv("JAXLIDAR_MEMORY_BUDGET_MB", "4096")
    # 155 (one source row a step: 5 rows would pass the chunk's 512 MiB): 2 x (24025 x 24 x 751 words x 4 B) + 2 x
    # (309 x 309 x 155 x 5 words x 4 B) + 155^3 x 36 B = 4,190,254,500 <= 4096 MiB = 4,294,967,296;
    # 156 (3 rows a step): 4,569,333,600
    for side in (156, 300):
        with pytest.raises(
            ValueError,
            match=f"a {side} x {side} map needs about .* GiB to build, over the memory budget "
            r"of 4.0 GiB .*maps up to about 155 x 155 cells fit",
        ):
            visibility_table(np.zeros((side, side), bool))
    monkeypatch.setenv("JAXLIDAR_MEMORY_BUDGET_MB", "lots")
    with pytest.raises(ValueError, match="JAXLIDAR_MEMORY_BUDGET_MB must be a whole number"):
        visibility_table(np.zeros((4, 4), bool))
    with pytest.raises(ValueError, match="sensor config must be a SensorConfig, got dict"):
        visibility_table(np.zeros((4, 4), bool), {"n_dirs": 4})


def test_a_memory_budget_in_force_beats_the_environment_and_ends_with_its_block(monkeypatch):
    from jaxlidar.visibility import memory_budget, memory_budget_bytes

    monkeypatch.setenv("JAXLIDAR_MEMORY_BUDGET_MB", "4096")
    with memory_budget(2**20):
        assert memory_budget_bytes() == 2**20
        with pytest.raises(ValueError, match="over the memory budget of 0.0 GiB"):
            visibility_table(np.zeros((40, 40), bool))  # 7.7 MB of table
    assert memory_budget_bytes() == 4096 * 2**20
    with pytest.raises(ValueError, match="memory budget"):
        with memory_budget(0):
            pass


def test_pose_of_checks_concrete_indices():
    np.testing.assert_array_equal(pose_of(np.array([7]), 2, 4, height=1), [[0, 1, 3]])
    with pytest.raises(ValueError, match=r"index must be in \[0, 7\]"):
        pose_of(np.array([8]), 2, 4, height=1)
    with pytest.raises(ValueError, match=r"index must be in \[0, 7\]"):
        pose_of(np.array([-1]), 2, 4, height=1)
    with pytest.raises(ValueError, match="index must be integers"):
        pose_of(np.array([1.5]), 2, 4, height=1)
    with pytest.raises(ValueError, match="width must be >= 1"):
        pose_index(np.array([0, 0, 0]), 0, 4, height=1)


def test_rows_of_chosen_positions_equal_the_table_s(rng):
    from jaxlidar.visibility import visibility_rows

    cfg = SensorConfig(n_dirs=8, fov_deg=100.0, max_range=5.0, min_range=1.0)
    grid = random_grid(rng, (7, 9), 0.25)
    table = np.asarray(visibility_table(grid, cfg))
    positions = np.array([[0, 0], [6, 8], [3, 4], [3, 4], [1, 7]])
    rows = visibility_rows(grid, cfg, positions, chunk=2)  # 3 chunks, the last padded
    idx = np.concatenate([pose_index(np.c_[np.repeat(positions, 8, axis=0), np.tile(np.arange(8), 5)], 9, 8, height=7)])
    np.testing.assert_array_equal(rows, table[idx])
    many = np.argwhere(np.ones(grid.shape, bool))[rng.permutation(63)[:12]]  # >= 63 / 8 positions: from the whole table
    rows = visibility_rows(grid, cfg, many).reshape(12, 8, 2)
    np.testing.assert_array_equal(
        visibility_rows(grid, cfg, many.astype(np.uint64)).reshape(12, 8, 2), rows
    )  # was: float indices
    expected = ref_table(grid, cfg).reshape(7, 9, 8, 63)[many[:, 0], many[:, 1]]
    np.testing.assert_array_equal(np_unpack_bits(rows.reshape(96, 2), 63).reshape(12, 8, 63), expected)
    assert visibility_rows(grid, cfg, np.zeros((0, 2), int)).shape == (0, 2)  # 63 cells: 2 words
    with pytest.raises(ValueError, match="positions rows must be in"):
        visibility_rows(grid, cfg, [[7, 0]])


# ---------------------------------------------------------------- the beam model

BEAMS = [
    SensorConfig(n_dirs=8, fov_deg=90.0, beam_step_deg=5.0),
    SensorConfig(n_dirs=4, fov_deg=360.0, beam_step_deg=7.5, max_range=4.0, min_range=1.0),
]


@pytest.mark.parametrize("cfg", BEAMS, ids=lambda c: f"{c.n_dirs}dirs-{c.fov_deg}-step{c.beam_step_deg}")
def test_beam_table_equals_the_reference_s_cell_by_cell_clipping(rng, cfg):
    for _ in range(2):
        grid = random_grid(rng, (6, 7), 0.25)
        got = np_unpack_bits(np.asarray(visibility_table(grid, cfg)), 42)
        want = np.stack(
            [
                ref.beam_visible_mask(
                    grid, (r, c, d), cfg.n_dirs, cfg.fov_deg, cfg.beam_step_deg, cfg.max_range, cfg.min_range
                ).reshape(-1)
                for r in range(6)
                for c in range(7)
                for d in range(cfg.n_dirs)
            ]
        )
        np.testing.assert_array_equal(got, want)
    from jaxlidar.visibility import visibility_rows

    np.testing.assert_array_equal(
        visibility_rows(grid, cfg, [[2, 3]]),
        np.asarray(visibility_table(grid, cfg))[
            pose_index(np.array([[2, 3, d] for d in range(cfg.n_dirs)]), 7, cfg.n_dirs, height=6)
        ],
    )
    np.testing.assert_array_equal(
        np.asarray(visible_mask(grid, jnp.array([2, 3, 1]), cfg)).reshape(-1), got[(2 * 7 + 3) * cfg.n_dirs + 1]
    )


def test_beams_see_along_themselves_and_cross_corners_diagonally():
    g = np.zeros((5, 5), bool)
    cross = vis_beams(g, 90.0)  # four beams: the row and the column through the sensor
    assert cross.sum() == 9 and cross[2].all() and cross[:, 2].all()
    star = vis_beams(g, 45.0)  # diagonal beams pass exactly through corners: only the diagonal cells
    assert star.sum() == 17 and star[0, 0] and star[4, 4] and not star[0, 1]
    g[1, 1] = True
    assert not vis_beams(g, 45.0)[0, 0]  # behind the obstacle on the diagonal


def vis_beams(grid, step):
    return np.asarray(
        visible_mask(grid, jnp.array([2, 2, 0]), SensorConfig(n_dirs=1, fov_deg=360.0, beam_step_deg=step))
    )


def test_bad_beam_steps_are_refused():
    with pytest.raises(ValueError, match=r"beam_step_deg must divide the heading step 360 / n_dirs = 15 degrees"):
        SensorConfig(beam_step_deg=0.7)
    with pytest.raises(ValueError, match=r"beam_step_deg must be in \(0.0, 15.0\]"):
        SensorConfig(beam_step_deg=30.0)
    with pytest.raises(ValueError, match="into at most 1500 beams"):
        SensorConfig(beam_step_deg=0.001)
    # a step so small that the beam count overflows a float (hypothesis found it)
    with pytest.raises(ValueError, match="into at most 1500 beams"):
        SensorConfig(beam_step_deg=2.225073858507e-311)
    assert SensorConfig(beam_step_deg=0.01).beam_step_deg == 0.01  # 1,500 beams a heading: the most allowed
