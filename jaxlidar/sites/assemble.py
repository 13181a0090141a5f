"""A site's placement problem from a map file, sensor names and rules in metres: what ``jaxlidar
place`` reads, as library calls (:func:`site_problem` does it all in one).

Every length is in metres and every angle in degrees in the map frame, as in the CLI; the cells
and heading indices of :func:`~jaxlidar.sites.problem.make_problem` are worked out here. Each
helper names, in its errors, the parameter it was given as (``name``): the CLI passes its flags.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from jaxlidar.sites.problem import MAX_N_DIRS, FixedSensor, SiteProblem, make_problem, mount_near_walls
from jaxlidar.sites.sensors import SensorModel, preset
from jaxlidar.sites.site_map import OCCUPIED, Site, load_image_map, load_ros_map, resample
from jaxlidar.validation import check_int, check_real

RULE_KINDS = ("all", "near-walls", "mask")


def sensor_count(spec, name: str = "sensors") -> tuple[SensorModel, int]:
    """(model, count) of a sensor spec: ``"NAME"`` or ``"NAME:COUNT"`` (a preset, ``jaxlidar
    sensors`` lists them), or a (NAME or SensorModel, count) pair."""
    if isinstance(spec, str):
        preset_name, colon, count = spec.partition(":")
        if colon and (not (count.isascii() and count.isdigit()) or int(count) < 1):
            raise ValueError(f"{name} {spec!r}: the count after ':' must be a whole number >= 1")
        return preset(preset_name), int(count) if colon else 1
    if isinstance(spec, tuple) and len(spec) == 2:
        model = spec[0] if isinstance(spec[0], SensorModel) else preset(spec[0])
        return model, check_int(spec[1], f"{name} count of {model.name}", 1)
    raise ValueError(f"{name} must hold 'NAME[:COUNT]' texts or (name, count) pairs, got {spec!r}")


def parse_rule(rule, name: str = "mount", near_walls: bool = True):
    """("all", None) | ("near-walls", metres) | ("mask", Path) | ("cells", bool array) of a mount or
    target rule: "all", "near-walls:D" (metres; mount rules only), "mask:IMAGE", a bool[H, W]
    array of the site's cells, or None (every free cell)."""
    if rule is None or (isinstance(rule, str) and rule == "all"):
        return "all", None
    if isinstance(rule, np.ndarray):
        return "cells", rule
    if isinstance(rule, str):
        kind, _, arg = rule.partition(":")
        if kind == "near-walls" and near_walls:
            try:
                d = float(arg)
            except ValueError:
                d = math.nan
            if not math.isfinite(d) or d < 0:
                raise ValueError(f"{name} {rule!r}: near-walls takes a distance in metres >= 0, e.g. near-walls:0.3")
            return "near-walls", d
        if kind == "mask" and arg:
            return "mask", Path(arg)
    kinds = "'all', 'near-walls:D' (metres) or 'mask:IMAGE'" if near_walls else "'all' or 'mask:IMAGE'"
    raise ValueError(f"{name} must be {kinds}, got {rule!r}")


def load_site(path, *, resolution=None, threshold=None, cell=None, names=None) -> tuple[Site, Site]:
    """(the site on ``cell``-metre cells, the site as read) from a ROS map YAML, or a floor-plan
    image with its ``resolution`` (metres per pixel) and darkness ``threshold`` (default 0.5).
    ``cell`` (metres, default the map's resolution) can only be as coarse as the map or coarser.
    ``names``: {parameter: its name in errors}."""
    names = {"resolution": "resolution", "threshold": "threshold", "cell": "cell", "map": "map"} | (names or {})
    path = Path(path)
    if path.suffix.lower() in (".yaml", ".yml"):
        for key, value in (("resolution", resolution), ("threshold", threshold)):
            if value is not None:
                raise ValueError(
                    f"{names[key]} is for plain image maps; a map YAML gives its own resolution and thresholds"
                )
        read = load_ros_map(path)
    else:
        if resolution is None:
            raise ValueError(
                f"{names['map']} {path} is an image: give its {names['resolution']} (metres per pixel), or a map YAML"
            )
        read = load_image_map(path, resolution, threshold=0.5 if threshold is None else threshold)
    if cell is None:
        return read, read
    if cell < read.frame.resolution * (1 - 1e-9):
        raise ValueError(
            f"{names['cell']} {cell} m is smaller than the map's resolution {read.frame.resolution} m; "
            f"cells can only be as fine as the map"
        )
    return resample(read, cell), read


def rule_mask(rule, site: Site, read: Site, cell=None, *, unknown: str = "opaque", name: str = "mount"):
    """bool[H, W] of a parsed rule (:func:`parse_rule`) on ``site`` (``read``: the site as its map
    file gave it, resampled to ``cell`` metres where given), or None for "all". A mask image has the map image's pixels;
    its dark pixels (darkness > 0.5) mark cells, and a cell is marked if any of its pixels is (the
    resampling rule for walls)."""
    kind, arg = rule
    if kind == "all":
        return None
    if kind == "cells":
        return arg
    if kind == "near-walls":
        return mount_near_walls(site.obstacles(unknown), arg / site.frame.resolution)
    painted = load_image_map(arg, read.frame.resolution, origin=read.frame.origin)
    if painted.shape != read.shape:
        (h, w), (ph, pw) = read.shape, painted.shape
        raise ValueError(
            f"{name} {arg}: the mask image is {pw} x {ph} pixels, the map's {w} x {h}; "
            "draw the mask on a copy of the map image"
        )
    if cell is not None:
        painted = resample(painted, cell)
    return painted.cells == OCCUPIED


def fixed_sensor(
    site: Site, model, x: float, y: float, yaw_deg: float, n_dirs: int = 24, *, unknown="opaque", name="fixed"
) -> FixedSensor:
    """A pre-placed sensor at map-frame (x, y) metres facing ``yaw_deg`` degrees: the cell holding
    the point and the nearest of ``n_dirs`` headings. ValueError (naming ``name``) for a point off
    the map or on a wall or unknown cell (when those are opaque)."""
    model = model if isinstance(model, SensorModel) else preset(model)
    for what, v in (("X", x), ("Y", y), ("YAW", yaw_deg)):
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
            raise ValueError(f"{name}: {what} must be a finite number, got {v!r}")
    try:
        r, c = (int(v) for v in site.cell_of(x, y))
    except ValueError as exc:
        raise ValueError(f"{name}: {exc}") from None
    if site.obstacles(unknown)[r, c]:
        raise ValueError(f"{name}: ({x:g}, {y:g}) m is on a wall or unknown cell")
    d = int(np.round(float(site.frame.heading_deg(yaw_deg)) * n_dirs / 360.0)) % n_dirs
    return FixedSensor(model, (r, c, d))


def site_problem(
    map_path,
    sensors,
    *,
    resolution=None,
    threshold=None,
    cell=None,
    mount="all",
    target="all",
    fixed=(),
    min_spacing: float = 0.0,
    n_dirs: int = 24,
    unknown: str = "opaque",
    names: dict | None = None,
) -> SiteProblem:
    """The placement problem ``jaxlidar place`` solves, from a map file (see :func:`load_site` for
    ``resolution``, ``threshold`` and ``cell``), ``sensors`` ("NAME[:COUNT]" texts or (name,
    count) pairs), ``mount`` / ``target`` rules (:func:`parse_rule`; "near-walls:D" mounts within
    D metres of a wall), pre-placed sensors ``fixed`` as (name, x, y, yaw_deg) in map-frame metres
    and degrees, ``min_spacing`` in metres and ``n_dirs`` headings. Every input is checked before
    anything is computed; ``names`` ({parameter: its name in errors}, "fixed" a name per
    pre-placed sensor) lets a caller's errors say its own names (the CLI's flags)::

        problem = site_problem("office.yaml", ["livox-mid70:2", "vlp16"], cell=0.1, mount="near-walls:0.3",
                               min_spacing=1.5, fixed=[("vlp16", 2.0, 3.5, 90.0)])
        plan = jaxlidar.sites.solve(problem)
    """
    keys = ("min_spacing", "n_dirs", "sensors", "mount", "target", "map", "resolution", "threshold", "cell")
    names = {k: k for k in keys} | (names or {})
    min_spacing = check_real(min_spacing, names["min_spacing"], 0.0, math.inf, high_open=True)
    n_dirs = check_int(n_dirs, names["n_dirs"], 1, MAX_N_DIRS)
    specs = list(sensors) if isinstance(sensors, (list, tuple)) else [sensors]
    models = [sensor_count(s, names["sensors"]) for s in specs]
    rules = [parse_rule(mount, names["mount"]), parse_rule(target, names["target"], near_walls=False)]
    if not isinstance(fixed, (list, tuple)) or not all(isinstance(f, (list, tuple)) and len(f) == 4 for f in fixed):
        raise ValueError(f"fixed must be a list of (name, x, y, yaw_deg), got {fixed!r}")
    fixed_names = names.get("fixed", [f"fixed[{i}]" for i in range(len(fixed))])
    site, read = load_site(map_path, resolution=resolution, threshold=threshold, cell=cell, names=names)
    mount_mask, target_mask = (
        rule_mask(rule, site, read, cell, unknown=unknown, name=names[what])
        for rule, what in zip(rules, ("mount", "target"))
    )
    pre_placed = [
        fixed_sensor(site, m, x, y, yaw, n_dirs, unknown=unknown, name=name)
        for name, (m, x, y, yaw) in zip(fixed_names, fixed)
    ]
    diagonal = math.hypot(*site.shape) * site.frame.resolution
    if min_spacing > diagonal:
        raise ValueError(
            f"{names['min_spacing']} {min_spacing:g} m is longer than the map's diagonal ({diagonal:.2f} m)"
        )
    return make_problem(
        site,
        models,
        mount=mount_mask,
        target=target_mask,
        fixed=pre_placed,
        min_spacing=min_spacing / site.frame.resolution,
        n_dirs=n_dirs,
        unknown=unknown,
    )
