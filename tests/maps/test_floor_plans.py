"""Random floor plans: walls where the generator says, rooms reachable from each other, the same
plan for the same seed, and bad arguments refused by name."""

import numpy as np
import pytest
import scipy.ndimage as ndi

from jaxlidar.maps.floor_plans import random_rooms, warehouse_racks


@pytest.mark.parametrize(
    "shape, kw",
    [
        ((40, 60), dict(min_room=10, door=3)),
        ((96, 64), dict(min_room=12, door=4, wall=2)),
        ((30, 30), dict(min_room=20, door=4, max_boxes=0)),
    ],
)
def test_rooms_are_walled_reachable_and_repeat_by_seed(shape, kw):
    for seed in range(6):
        grid = random_rooms(shape, seed, **kw)
        wall = kw.get("wall", 1)
        assert grid.shape == shape and grid.dtype == np.bool_
        assert grid[:wall].all() and grid[-wall:].all() and grid[:, :wall].all() and grid[:, -wall:].all()
        _, n = ndi.label(~grid)  # 4-connected free space
        assert n == 1, (seed, n)
        np.testing.assert_array_equal(grid, random_rooms(shape, seed, **kw))
    if shape != (30, 30):  # 28 cells inside: one room, no box; the same for every seed
        assert any(not np.array_equal(random_rooms(shape, 0, **kw), random_rooms(shape, s, **kw)) for s in range(1, 4))


def test_a_region_too_small_to_divide_is_one_room_and_boxes_keep_off_its_walls():
    grid = random_rooms((25, 25), 0, min_room=12, max_boxes=0)  # 23 inside < 2 x 12 + 1: one room
    inside = np.zeros((25, 25), bool)
    inside[1:-1, 1:-1] = True
    np.testing.assert_array_equal(grid, ~inside)
    boxes = 0
    for seed in range(10):
        boxed = random_rooms((25, 25), seed, min_room=12, max_boxes=3)
        boxes += int(boxed[2:-2, 2:-2].sum())
        assert (
            not boxed[1, 1:-1].any()
            and not boxed[-2, 1:-1].any()
            and not boxed[1:-1, 1].any()
            and not boxed[1:-1, -2].any()
        )
    assert boxes > 0


def test_a_region_with_room_for_exactly_two_rooms_gets_one_wall_with_one_door_off_its_ends():
    # interior 21 x 15: 21 = 2 x 10 + 1 leaves one place for a wall across the rows (row 11), 15 no split across columns
    for seed in range(8):
        grid = random_rooms((23, 17), seed, min_room=10, door=3, max_boxes=0)
        expected = np.ones((23, 17), bool)
        expected[1:11, 1:16] = expected[12:22, 1:16] = False
        gap = np.flatnonzero(~grid[11])
        assert len(gap) == 3 and np.all(np.diff(gap) == 1) and 2 <= gap[0] and gap[-1] <= 14  # a wall stub at each end
        expected[11, gap] = False
        np.testing.assert_array_equal(grid, expected)


@pytest.mark.parametrize(
    "kw, message",
    [
        (dict(shape=(10,), seed=0), r"shape must be \(height, width\)"),
        (dict(shape=(10, 40), seed=0), "height must be >= 22"),
        (dict(shape=(40, 40), seed=-1), r"seed must be in \[0, "),
        (dict(shape=(40, 40), seed=0, door=19), r"door must be in \[1, 18\]"),
        (dict(shape=(40, 40), seed=0, min_room=2), "min_room must be >= 3"),
        (dict(shape=(40, 40), seed=0, wall=0), "wall must be >= 1"),
        (dict(shape=(40, 40), seed=0, max_boxes=-1), "max_boxes must be >= 0"),
    ],
)
def test_bad_arguments_are_refused_by_name(kw, message):
    with pytest.raises(ValueError, match=message):
        random_rooms(**kw)


def test_warehouse_racks_by_hand_and_reachable():
    # 30 x 60: walls 1; racks 2 deep from row 1 + 5 = 6, every 2 + 5 rows while an aisle is left
    # before the far wall: rows 6-7, 13-14, 20-21; columns 1 + 8 = 9 to 60 - 1 - 5 = 54, cut by
    # 4-wide cross aisles after runs of at least 10
    for seed in range(5):
        grid = warehouse_racks((30, 60), seed, rack_depth=2, aisle=5, dock=8, cross_aisle=4, min_run=10, wall=1)
        assert grid[0].all() and grid[-1].all() and grid[:, 0].all() and grid[:, -1].all()
        racks = grid[1:-1, 1:-1]
        rows = np.flatnonzero(racks.any(axis=1)) + 1
        np.testing.assert_array_equal(rows, [6, 7, 13, 14, 20, 21])
        cols = np.flatnonzero(grid[6])
        assert cols[1] == 9 and cols[-2] == 53  # the wall at 0 and 59 aside
        for r in (13, 20):
            np.testing.assert_array_equal(grid[r], grid[6])  # the cross aisles line up
        runs = np.diff(np.flatnonzero(np.diff(np.concatenate([[0], grid[6, 9:54].astype(int), [0]]))))[::2]
        assert runs.min() >= 10 and len(runs) >= 2
        assert not grid[1:-1, 1:9].any()  # the dock
        assert ndi.label(~grid)[1] == 1
        np.testing.assert_array_equal(
            grid, warehouse_racks((30, 60), seed, rack_depth=2, aisle=5, dock=8, cross_aisle=4, min_run=10, wall=1)
        )
    with pytest.raises(ValueError, match="height must be >= 14"):  # two walls, two aisles, one rack
        warehouse_racks((10, 60), 0, rack_depth=2, aisle=5, wall=1)
    with pytest.raises(ValueError, match="cross_aisle must be >= 1"):
        warehouse_racks((30, 60), 0, cross_aisle=0)


def test_many_boxes_never_close_a_pocket():
    # three or more boxes could once touch and enclose free cells (seed 74 of this floor did)
    for seed in range(120):
        grid = random_rooms((32, 11), seed, min_room=9, wall=1, door=1, max_boxes=4)
        assert ndi.label(~grid)[1] == 1, seed
