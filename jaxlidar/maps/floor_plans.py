"""Random floor plans (NumPy): rooms off rooms by recursive division, with doors and furniture;
warehouse floors of rack rows.

:func:`random_rooms` draws a bool[H, W] occupancy grid (True = wall or furniture), deterministic
by seed, for benchmarks and tests at real sizes (``experiments.bench_sites``: 256 x 256 and
512 x 512 rooms, a 30 m x 20 m office floor at 10 cm). The outer edge is a wall. The interior is
split recursively: a region whose longer side leaves two rooms of at least ``min_room`` cells
and a wall between them is divided across that side by a wall ``wall`` cells thick, with one door
``door`` cells wide at a random place; a new wall never ends against a door of the walls it meets,
so every room stays reachable from every other (the free cells are one 4-connected component).
Each room then gets up to ``max_boxes`` boxes (desks, racks, cabinets), each at least one cell from
its walls and from every other box (a box that would come closer is not placed): no chain of
obstacle cells closes a pocket, so the free cells stay one component.
"""

from __future__ import annotations

import numpy as np

from jaxlidar.validation import check_int


def random_rooms(shape, seed: int, min_room: int = 20, wall: int = 1, door: int = 6, max_boxes: int = 2) -> np.ndarray:
    """bool[H, W]: a random floor plan (see the module docstring); every argument in cells."""
    if not (isinstance(shape, (tuple, list)) and len(shape) == 2):
        raise ValueError(f"shape must be (height, width), got {shape!r}")
    wall = check_int(wall, "wall", 1)
    min_room = check_int(min_room, "min_room", 3)
    door = check_int(door, "door", 1, min_room - 2)  # a door leaves a wall stub at each end of the smallest wall
    max_boxes = check_int(max_boxes, "max_boxes", 0)
    h, w = (check_int(v, name, min_room + 2 * wall) for v, name in zip(shape, ("height", "width")))
    seed = check_int(seed, "seed", 0, 2**63 - 1)
    rng = np.random.default_rng(seed)
    grid = np.zeros((h, w), bool)
    grid[:wall], grid[-wall:], grid[:, :wall], grid[:, -wall:] = True, True, True, True
    rooms = []
    _divide(grid, rng, (wall, wall, h - wall, w - wall), min_room, wall, door, rooms)
    for r0, c0, r1, c1 in rooms:
        for _ in range(int(rng.integers(0, max_boxes + 1))):
            # inside the room, a cell from its walls; up to a third of its sides
            bh, bw = (int(rng.integers(1, max(2, (side - 2) // 3 + 1))) for side in (r1 - r0, c1 - c0))
            if r1 - r0 - 2 < bh or c1 - c0 - 2 < bw:
                continue
            r, c = int(rng.integers(r0 + 1, r1 - 1 - bh + 1)), int(rng.integers(c0 + 1, c1 - 1 - bw + 1))
            if not grid[r - 1 : r + bh + 1, c - 1 : c + bw + 1].any():  # a cell clear of every other box too
                grid[r : r + bh, c : c + bw] = True
    return grid


def _divide(grid, rng, region, min_room, wall, door, rooms) -> None:
    """Split ``region`` (r0, c0, r1, c1: free interior, walls around it) while it leaves two rooms
    of ``min_room``; the undivided regions are appended to ``rooms``."""
    r0, c0, r1, c1 = region
    height, width = r1 - r0, c1 - c0
    options = [axis for axis, side in ((0, height), (1, width)) if side >= 2 * min_room + wall]
    if not options:
        rooms.append(region)
        return
    axis = max(options, key=lambda a: ((height, width)[a], rng.random()))  # across the longer side
    lo, hi = (r0, r1) if axis == 0 else (c0, c1)
    starts = [
        s for s in range(lo + min_room, hi - min_room - wall + 1) if not _meets_a_door(grid, region, axis, s, wall)
    ]
    if not starts:
        rooms.append(region)
        return
    s = starts[int(rng.integers(0, len(starts)))]
    along = (c0, c1) if axis == 0 else (r0, r1)
    gap = int(rng.integers(along[0] + 1, along[1] - 1 - door + 1))  # not at the wall's ends
    if axis == 0:
        grid[s : s + wall, c0:c1] = True
        grid[s : s + wall, gap : gap + door] = False
        halves = ((r0, c0, s, c1), (s + wall, c0, r1, c1))
    else:
        grid[r0:r1, s : s + wall] = True
        grid[gap : gap + door, s : s + wall] = False
        halves = ((r0, c0, r1, s), (r0, s + wall, r1, c1))
    for half in halves:
        _divide(grid, rng, half, min_room, wall, door, rooms)


def _meets_a_door(grid, region, axis, s, wall) -> bool:
    """Would a wall at rows (axis 0) or columns (axis 1) [s, s + wall) of ``region`` end against
    a free cell of the walls bounding it (a door)?"""
    r0, c0, r1, c1 = region
    if axis == 0:
        ends = grid[s : s + wall, c0 - 1], grid[s : s + wall, c1]
    else:
        ends = grid[r0 - 1, s : s + wall], grid[r1, s : s + wall]
    return not all(e.all() for e in ends)


def warehouse_racks(
    shape,
    seed: int,
    rack_depth: int = 10,
    aisle: int = 30,
    dock: int = 80,
    cross_aisle: int = 30,
    min_run: int = 100,
    wall: int = 2,
) -> np.ndarray:
    """bool[H, W]: a random warehouse floor (every argument in cells): outer walls; a dock
    ``dock`` cells deep along the left wall, free of racks; rows of racks ``rack_depth`` deep
    along the width, ``aisle`` apart (the first and last an aisle from the walls), each row cut
    into runs of at least ``min_run`` cells by cross aisles ``cross_aisle`` wide at random
    places, the same places for every row, so the aisles cross. Every free cell is reachable
    (the aisles and the dock connect everything)."""
    if not (isinstance(shape, (tuple, list)) and len(shape) == 2):
        raise ValueError(f"shape must be (height, width), got {shape!r}")
    wall, rack_depth, aisle = (
        check_int(wall, "wall", 1),
        check_int(rack_depth, "rack_depth", 1),
        check_int(aisle, "aisle", 1),
    )
    cross_aisle, min_run, dock = (
        check_int(cross_aisle, "cross_aisle", 1),
        check_int(min_run, "min_run", 1),
        check_int(dock, "dock", 1),
    )
    h = check_int(shape[0], "height", 2 * wall + 2 * aisle + rack_depth)
    w = check_int(shape[1], "width", 2 * wall + dock + min_run + aisle)
    seed = check_int(seed, "seed", 0, 2**63 - 1)
    rng = np.random.default_rng(seed)
    grid = np.zeros((h, w), bool)
    grid[:wall], grid[-wall:], grid[:, :wall], grid[:, -wall:] = True, True, True, True
    c0, c1 = wall + dock, w - wall - aisle  # the racked area's columns
    cuts, c = [], c0 + min_run
    while c + cross_aisle + min_run <= c1:  # cross aisles: after a run of min_run .. 2 min_run cells
        c += int(rng.integers(0, min_run + 1))
        if c + cross_aisle + min_run > c1:
            break
        cuts.append(c)
        c += cross_aisle + min_run
    r = wall + aisle
    while r + rack_depth + aisle <= h - wall:
        grid[r : r + rack_depth, c0:c1] = True
        for c in cuts:
            grid[r : r + rack_depth, c : c + cross_aisle] = False
        r += rack_depth + aisle
    return grid
