"""A site's placement problem (:func:`make_problem`): a :class:`~jaxlidar.sites.site_map.Site`,
the sensors to place as (model, count) pairs (K = the sum), and the rules:

* ``mount`` bool[H, W]: cells where a sensor may stand (default every free cell);
* ``target`` bool[H, W]: the cells whose coverage counts; C and O (Eq. 4) are over these cells
  only (default every free cell, the paper's setting);
* ``fixed``: pre-placed sensors, which count toward coverage and overlap and are not moved;
* ``min_spacing``: the least distance between the centres of two sensors' cells (placed ones, and
  placed to pre-placed ones), in cells. Whatever the spacing, one sensor per cell."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import scipy.ndimage as ndi

from jaxlidar.sites.sensors import SensorModel
from jaxlidar.sites.site_map import Site
from jaxlidar.validation import check_int, check_real, check_type
from jaxlidar.visibility import check_pose

MAX_N_DIRS = 360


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


def make_problem(
    site: Site,
    sensors,
    *,
    mount=None,
    target=None,
    fixed=(),
    min_spacing: float = 0.0,
    n_dirs: int = 24,
    unknown: str = "opaque",
) -> SiteProblem:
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
            raise ValueError(
                f"fixed[{i}] is a {f.model.name!r} unlike the model of that name it is placed with; give them "
                "different names"
            )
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
        raise ValueError(
            f"{k} sensors but only {n_mount} mountable cells; place at most {n_mount} (one sensor per cell)"
        )
    diagonal = math.hypot(h, w)
    min_spacing = check_real(
        min_spacing, "min_spacing", 0.0, diagonal
    )  # (cells) beyond the diagonal no two sensors fit
    return SiteProblem(
        site=site,
        grid=grid,
        sensors=sensors,
        mount=mount,
        target=target,
        fixed=fixed,
        min_spacing=min_spacing,
        n_dirs=n_dirs,
    )


def _mask(mask, name, shape) -> np.ndarray:
    arr = np.asarray(mask)
    if arr.shape != shape or arr.dtype != np.bool_:
        raise ValueError(
            f"{name} must be a bool[{shape[0]}, {shape[1]}] mask of the site's cells, got {arr.dtype}{arr.shape}"
        )
    return arr
