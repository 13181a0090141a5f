"""The three example sites, drawn from rectangles in metres (no third-party map data), and the
placement rules the README places them under (``jaxlidar place``, ``make examples``):

* ``office``       - an office floor, 10 m x 6 m at 5 cm: four rooms off a corridor, doors;
* ``warehouse``    - a warehouse bay, 12 m x 8 m at 10 cm: four rack rows with aisles;
* ``intersection`` - a street intersection, 16 m x 16 m at 10 cm: four blocks, a kiosk, parked vans, poles.

``examples/make_examples.py`` writes them as map_server files; :func:`problem` is a site with
its rules as a :class:`~jaxlidar.sites.problem.SiteProblem` (the registry's site ids make their env).
Outside the outer walls nothing is unknown.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from jaxlidar.sites.site_map import FREE, OCCUPIED, MapFrame, Site


def draw(width_m, height_m, resolution, walls) -> Site:
    """A site of ``width_m`` x ``height_m`` metres whose cells inside any rectangle (x0, y0, x1, y1)
    in metres (map frame, origin at the lower-left corner) are occupied."""
    w, h = round(width_m / resolution), round(height_m / resolution)
    cells = np.full((h, w), FREE, np.uint8)
    for x0, y0, x1, y1 in walls:
        c0, c1 = round(x0 / resolution), max(round(x1 / resolution), round(x0 / resolution) + 1)
        r0, r1 = round(y0 / resolution), max(round(y1 / resolution), round(y0 / resolution) + 1)
        cells[r0:r1, c0:c1] = OCCUPIED
    return Site(cells, MapFrame(resolution))


def border(width_m, height_m, t):
    return [
        (0, 0, width_m, t),
        (0, height_m - t, width_m, height_m),
        (0, 0, t, height_m),
        (width_m - t, 0, width_m, height_m),
    ]


def office() -> Site:
    t = 0.1  # 10 cm walls, two pixels at 5 cm
    walls = border(10.0, 6.0, t)
    walls += [
        (0, 2.5, 4.0, 2.5 + t),
        (5.0, 2.5, 10.0, 2.5 + t),  # corridor, south side, a 1 m opening at 4-5 m
        (0, 3.5, 1.5, 3.5 + t),
        (2.5, 3.5, 6.0, 3.5 + t),
        (7.0, 3.5, 10.0, 3.5 + t),
    ]  # north side, two doors
    walls += [(5.0, 0, 5.0 + t, 2.5), (4.0, 3.5, 4.0 + t, 6.0)]  # room partitions
    walls += [(1.0, 0.8, 2.2, 1.4), (6.5, 0.8, 8.0, 1.4), (7.5, 4.5, 8.7, 5.1)]  # desks and a cabinet
    return draw(10.0, 6.0, 0.05, walls)


def warehouse() -> Site:
    walls = border(12.0, 8.0, 0.2)
    for i in range(4):  # rack rows 8 m long, 0.6 m deep, 1.4 m aisles
        y = 1.4 + i * 1.6
        walls.append((2.0, y, 10.0, y + 0.6))
    walls += [(0.2, 3.6, 0.8, 4.4), (11.2, 0.2, 11.8, 1.0)]  # a pillar by the dock, a charger
    return draw(12.0, 8.0, 0.10, walls)


def intersection() -> Site:
    walls = []
    for x0, y0 in ((0, 0), (10.0, 0), (0, 10.0), (10.0, 10.0)):  # four blocks leave 4 m streets through the centre
        walls.append((x0, y0, x0 + 6.0, y0 + 6.0))
    walls += [(7.4, 7.4, 8.6, 8.6)]  # a kiosk in the middle of the crossing
    walls += [(6.6, 1.0, 7.0, 4.5), (9.0, 11.5, 9.4, 15.0), (1.0, 9.0, 4.5, 9.4), (11.5, 6.6, 15.0, 7.0)]  # parked vans
    walls += [
        (6.2, 6.2, 6.5, 6.5),
        (9.5, 6.2, 9.8, 6.5),
        (6.2, 9.5, 6.5, 9.8),
        (9.5, 9.5, 9.8, 9.8),
    ]  # poles at the corners
    return draw(16.0, 16.0, 0.10, walls)


EXAMPLES = {"office": office, "warehouse": warehouse, "intersection": intersection}


@dataclasses.dataclass(frozen=True)
class Rules:
    """A site's placement rules as ``jaxlidar place`` takes them: sensors ((preset, count), ...),
    cell size in metres (None: the map's), mount within ``near_walls`` metres of a wall, spacing."""

    sensors: tuple[tuple[str, int], ...]
    cell: float | None
    near_walls: float
    min_spacing: float

    def flags(self) -> str:
        """The ``jaxlidar place`` options that say the same."""
        out = [f"--sensor {name}:{n}" for name, n in self.sensors]
        out += [f"--cell {self.cell:g}"] if self.cell is not None else []
        out += [f"--mount near-walls:{self.near_walls:g}"] + (
            [f"--min-spacing {self.min_spacing:g}"] if self.min_spacing else []
        )
        return " ".join(out)


RULES = {
    "office": Rules((("livox-mid70", 2), ("vlp16", 1)), 0.10, 0.3, 1.5),
    "warehouse": Rules((("sick-tim571", 4),), None, 0.3, 0.0),
    "intersection": Rules((("ouster-os1", 1), ("livox-avia", 2)), 0.2, 0.4, 2.0),
}


def problem(name: str, n_dirs: int = 24):
    """The :class:`~jaxlidar.sites.problem.SiteProblem` of example ``name`` under its :data:`RULES`."""
    from jaxlidar.sites import site_map
    from jaxlidar.sites.problem import make_problem, mount_near_walls
    from jaxlidar.sites.sensors import preset

    if name not in EXAMPLES:
        raise ValueError(f"name must be one of {', '.join(EXAMPLES)}, got {name!r}")
    rules = RULES[name]
    site = EXAMPLES[name]()
    if rules.cell is not None:
        site = site_map.resample(site, rules.cell)
    res = site.frame.resolution
    mount = mount_near_walls(site.obstacles(), rules.near_walls / res)
    return make_problem(
        site,
        [(preset(s), n) for s, n in rules.sensors],
        mount=mount,
        min_spacing=rules.min_spacing / res,
        n_dirs=n_dirs,
    )
