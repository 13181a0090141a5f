"""Random floor plans: walls where the generator says, rooms reachable from each other, the same
plan for the same seed, and bad arguments refused by name."""

import numpy as np
import pytest
import scipy.ndimage as ndi

from jaxlidar.floor_plans import random_rooms


@pytest.mark.parametrize("shape, kw", [((40, 60), dict(min_room=10, door=3)), ((96, 64), dict(min_room=12, door=4, wall=2)),
                                       ((30, 30), dict(min_room=20, door=4, max_boxes=0))])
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
        assert not boxed[1, 1:-1].any() and not boxed[-2, 1:-1].any() and not boxed[1:-1, 1].any() and not boxed[1:-1, -2].any()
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


@pytest.mark.parametrize("kw, message", [
    (dict(shape=(10,), seed=0), r"shape must be \(height, width\)"),
    (dict(shape=(10, 40), seed=0), "height must be >= 22"),
    (dict(shape=(40, 40), seed=-1), r"seed must be in \[0, "),
    (dict(shape=(40, 40), seed=0, door=19), r"door must be in \[1, 18\]"),
    (dict(shape=(40, 40), seed=0, min_room=2), "min_room must be >= 3"),
    (dict(shape=(40, 40), seed=0, wall=0), "wall must be >= 1"),
    (dict(shape=(40, 40), seed=0, max_boxes=-1), "max_boxes must be >= 0"),
])
def test_bad_arguments_are_refused_by_name(kw, message):
    with pytest.raises(ValueError, match=message):
        random_rooms(**kw)
