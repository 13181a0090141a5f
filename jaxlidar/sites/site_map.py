"""Real sites: ROS occupancy-grid maps and floor-plan images, in metres, as the grids jaxlidar plans on.

A :class:`Site` is a three-valued cell map (``FREE``, ``OCCUPIED``, ``UNKNOWN``) with a
:class:`MapFrame` that says where each cell is in metres. Conventions (README, "Real sites"):

* **Rows run up.** Row 0 is the map's bottom row, as in a ROS ``nav_msgs/OccupancyGrid``: image
  row ``j`` (counted from the top, as files store it) is grid row ``H - 1 - j``. With rows along
  +y and columns along +x, the env's bearing ``atan2(r' - r, c' - c)`` is the map frame's angle,
  counter-clockwise from +x, so heading ``d`` points at yaw ``d * 360 / n_dirs`` degrees plus the
  origin's yaw.
* **Cells in metres.** ``origin = (x, y, yaw)`` is the pose of the lower-left corner of cell
  (0, 0) (map_server's "lower-left pixel"); cell (r, c) is the square of side ``resolution`` whose
  centre is ``origin + R(yaw) @ ((c + 0.5), (r + 0.5)) * resolution``. :class:`MapFrame` is the
  one place that converts.
* **Unknown cells** (neither free nor occupied by the thresholds) are by default opaque, not
  mountable and not area to cover: :meth:`Site.obstacles` marks them as obstacles, so the exact
  visibility and the coverage denominator (free cells) treat them as walls.
  ``Site.obstacles(unknown="free")`` makes them free instead.

ROS maps follow map_server's loader (``image_loader.cpp``) on the pixels SDL_image gives it:
grey (one channel), RGB, RGBA, grey+alpha (which SDL_image expands to RGBA) and palette images
(whose palette *index* map_server averages, not the colour; so do we). The pixel's channels are
averaged (the alpha channel is left out of the average, except in trinary mode, where map_server
averages every channel), ``negate``
replaces the average ``a`` by ``255 - a``, and the occupancy ``p = (255 - a) / 255`` is occupied
if ``p > occupied_thresh``, free if ``p < free_thresh``, unknown otherwise. In ``scale`` mode
map_server gives the in-between pixels a graded value (1-98) instead of -1; for placement they
are neither free nor occupied, so they are ``UNKNOWN`` here too, and trinary and scale differ only
in the average. ``raw`` mode stores the average itself as the cell value (0-100 = occupancy in
percent, 255 = unknown): here ``p = value / 100`` through the same thresholds, and values above
100 are unknown.
"""

from __future__ import annotations

import dataclasses
import math
import os
import warnings
from pathlib import Path

import numpy as np

from jaxlidar.io import atomic_write_bytes, atomic_write_text
from jaxlidar.validation import check_bool, check_real, check_type

FREE, OCCUPIED, UNKNOWN = 0, 1, 2  # the values of Site.cells
MODES = ("trinary", "scale", "raw")
REQUIRED_YAML_KEYS = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")
# What map_saver writes (and save_ros_map writes): free 254, occupied 0, unknown 205, with these
# thresholds, so that a saved map loads back to the same cells.
SAVE_PIXELS = {FREE: 254, OCCUPIED: 0, UNKNOWN: 205}
SAVE_OCCUPIED_THRESH, SAVE_FREE_THRESH = 0.65, 0.196
_EPS = 1e-9  # tolerance (in pixels) for cell boundaries that are whole numbers up to rounding
# Bounds that keep every coordinate finite and exact enough: a kilometre per cell, and origins
# within a billion metres (UTM northings reach 1e7 m) and a million radians.
MAX_RESOLUTION_M, MAX_ORIGIN_M, MAX_YAW_RAD = 1e3, 1e9, 1e6


@dataclasses.dataclass(frozen=True)
class MapFrame:
    """Where the cells are: ``resolution`` metres per cell (> 0) and ``origin = (x, y, yaw)``,
    the pose of the lower-left corner of cell (0, 0) in the map frame (metres, radians)."""

    resolution: float
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self):
        object.__setattr__(
            self, "resolution", check_real(self.resolution, "resolution", 0.0, MAX_RESOLUTION_M, low_open=True)
        )
        origin = _check_origin(self.origin, "origin")
        object.__setattr__(self, "origin", origin)

    def centre_of(self, r, c) -> tuple[np.ndarray, np.ndarray]:
        """(x, y) in metres of the centres of cells (r, c) (arrays or numbers)."""
        return self._to_map(
            (np.asarray(c, np.float64) + 0.5) * self.resolution, (np.asarray(r, np.float64) + 0.5) * self.resolution
        )

    def cell_of(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """int64 (r, c) of the cells that contain the map-frame points (x, y) (a point on a
        boundary belongs to the cell above / to the right). Not range-checked: a point off the
        map gives a row or column outside [0, H) or [0, W) (see :meth:`Site.cell_of`)."""
        r, c = self._local_cell(x, y)
        return r.astype(np.int64), c.astype(np.int64)

    def _local_cell(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """float64 (row, column) indices (floored) of map-frame points, before any integer cast."""
        x0, y0, yaw = self.origin
        with np.errstate(all="ignore"):
            dx, dy = np.asarray(x, np.float64) - x0, np.asarray(y, np.float64) - y0
            cos, sin = math.cos(yaw), math.sin(yaw)
            u, v = cos * dx + sin * dy, -sin * dx + cos * dy  # R(-yaw) @ (dx, dy)
            return np.floor(v / self.resolution), np.floor(u / self.resolution)

    def yaw_deg(self, heading_deg):
        """Map-frame yaw in degrees, in [0, 360), of a sensor whose grid heading is ``heading_deg``
        (the env's ``d * 360 / n_dirs``)."""
        return (np.asarray(heading_deg, np.float64) + math.degrees(self.origin[2])) % 360.0

    def heading_deg(self, yaw_deg):
        """Grid heading in degrees, in [0, 360), of a map-frame yaw in degrees (inverse of :meth:`yaw_deg`)."""
        return (np.asarray(yaw_deg, np.float64) - math.degrees(self.origin[2])) % 360.0

    def _to_map(self, u, v):
        x0, y0, yaw = self.origin
        cos, sin = math.cos(yaw), math.sin(yaw)
        return x0 + cos * u - sin * v, y0 + sin * u + cos * v


@dataclasses.dataclass(frozen=True, eq=False)
class Site:
    """A site map: ``cells`` uint8[H, W] of FREE / OCCUPIED / UNKNOWN (row 0 = the bottom row, the
    map frame's lowest y) and its :class:`MapFrame`."""

    cells: np.ndarray
    frame: MapFrame

    def __post_init__(self):
        cells = np.asarray(self.cells)
        if cells.ndim != 2 or cells.shape[0] < 1 or cells.shape[1] < 1:
            raise ValueError(f"cells must be a 2-D array (H, W) with H, W >= 1, got shape {cells.shape}")
        if not np.issubdtype(cells.dtype, np.integer) or cells.dtype == np.bool_:
            raise ValueError(
                f"cells must be integers (FREE={FREE}, OCCUPIED={OCCUPIED}, UNKNOWN={UNKNOWN}), got dtype {cells.dtype}"
            )
        bad = ~np.isin(cells, (FREE, OCCUPIED, UNKNOWN))
        if bad.any():
            raise ValueError(
                f"cells must hold only FREE={FREE}, OCCUPIED={OCCUPIED} or UNKNOWN={UNKNOWN}, got "
                f"{np.unique(cells[bad])[:5].tolist()}"
            )
        check_type(self.frame, MapFrame, "frame")
        cells = cells.astype(np.uint8)
        cells.setflags(write=False)
        object.__setattr__(self, "cells", cells)

    @property
    def shape(self) -> tuple[int, int]:
        return self.cells.shape

    def obstacles(self, unknown: str = "opaque") -> np.ndarray:
        """bool[H, W], True where a sensor can neither stand nor see through: the grid the env,
        the visibility table and the optimiser take. ``unknown="opaque"`` (default) counts unknown
        cells as obstacles (not mountable, not covered, blocking); ``"free"`` as free space."""
        if unknown not in ("opaque", "free"):
            raise ValueError(f"unknown must be 'opaque' or 'free', got {unknown!r}")
        return (self.cells == OCCUPIED) | ((self.cells == UNKNOWN) if unknown == "opaque" else False)

    def cell_of(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """(r, c) of the cells holding the map-frame points (x, y): ValueError if one is off the map."""
        h, w = self.shape
        rf, cf = self.frame._local_cell(x, y)
        off = ~((rf >= 0) & (rf < h) & (cf >= 0) & (cf < w))  # NaN and huge values too, before any cast
        r, c = np.where(off, 0, rf).astype(np.int64), np.where(off, 0, cf).astype(np.int64)
        if np.any(off):
            i = int(np.flatnonzero(np.ravel(off))[0])
            px, py = np.ravel(np.broadcast_to(x, np.shape(off)))[i], np.ravel(np.broadcast_to(y, np.shape(off)))[i]
            raise ValueError(f"point (x={px}, y={py}) m is off the map ({h} x {w} cells of {self.frame.resolution} m)")
        return r, c

    def counts(self) -> dict:
        """Number of cells of each kind: {"free", "occupied", "unknown"}."""
        return {
            name: int(np.count_nonzero(self.cells == v))
            for name, v in (("free", FREE), ("occupied", OCCUPIED), ("unknown", UNKNOWN))
        }


# ---------------------------------------------------------------- reading pixels


def _check_origin(origin, name: str) -> tuple[float, float, float]:
    if isinstance(origin, (str, bytes)) or not hasattr(origin, "__len__") or len(origin) != 3:
        raise ValueError(f"{name} must be [x, y, yaw] (metres, metres, radians), got {origin!r}")
    limits = (MAX_ORIGIN_M, MAX_ORIGIN_M, MAX_YAW_RAD)
    return tuple(check_real(_number(v), f"{name}[{i}]", -lim, lim) for i, (v, lim) in enumerate(zip(origin, limits)))


def _number(value):
    """A YAML scalar as a number where it is one: PyYAML (YAML 1.1) reads 5e-1 and 1e3 as strings,
    which map_server's yaml-cpp reads as numbers."""
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return value
    return value


def _read_pixels(path: Path, name: str) -> tuple[np.ndarray, bool]:
    """uint8[H, W, C] of an 8-bit image file (as stored: row 0 at the top) and whether its last
    channel is alpha, as map_server's SDL_image hands them over: grey+alpha becomes RGBA (grey
    three times), a palette image gives its palette indices (map_server averages the index, not
    the colour). 1-bit images are refused (map_server would read their indices 0 and 1: all black)."""
    from PIL import Image, UnidentifiedImageError

    if not path.is_file():
        raise ValueError(f"{name} {path} {'is a folder' if path.is_dir() else 'does not exist'}")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            with Image.open(path) as img:
                img.load()
                mode = img.mode
                if mode == "LA":
                    img = img.convert("RGBA")
                elif mode not in ("L", "P", "RGB", "RGBA"):
                    raise ValueError(
                        f"{name} {path} has pixel mode {mode}; 8-bit grey, grey+alpha, palette, RGB or RGBA "
                        f"images are read (as map_server reads them); convert it to 8-bit grey"
                    )
                arr = np.asarray(img, np.uint8)  # a palette image: its indices
                has_alpha = img.mode == "RGBA"
    except (Image.DecompressionBombError, Image.DecompressionBombWarning) as exc:
        raise ValueError(f"{name} {path} has too many pixels for a site map ({exc})") from None
    except (UnidentifiedImageError, OSError, SyntaxError) as exc:
        raise ValueError(f"{name} {path} is not a readable image: {exc}") from None
    if arr.ndim == 2:
        arr = arr[:, :, None]
    if arr.shape[0] < 1 or arr.shape[1] < 1:
        raise ValueError(f"{name} {path} has no pixels")
    return arr, has_alpha


def occupancy_classes(
    pixels: np.ndarray, has_alpha: bool, *, mode: str, negate: bool, occupied_thresh: float, free_thresh: float
) -> np.ndarray:
    """uint8[H, W] FREE / OCCUPIED / UNKNOWN of uint8[H, W, C] pixels by map_server's rule (module
    docstring), in the pixels' own row order."""
    pixels = np.asarray(pixels)
    n_channels = pixels.shape[2]
    avg_channels = n_channels if (mode == "trinary" or not has_alpha) else n_channels - 1
    avg = pixels[:, :, :avg_channels].astype(np.int64).sum(axis=2) / float(avg_channels)
    if negate:
        avg = 255.0 - avg
    if mode == "raw":
        value = avg.astype(np.int64)  # map_server stores the average in an integer cell value
        p = value / 100.0
        known = value <= 100
    else:
        p = (255.0 - avg) / 255.0
        known = np.ones(p.shape, bool)
    out = np.full(p.shape, UNKNOWN, np.uint8)
    out[known & (p < free_thresh)] = FREE
    out[known & (p > occupied_thresh)] = OCCUPIED
    return out


# ---------------------------------------------------------------- ROS maps


@dataclasses.dataclass(frozen=True)
class RosMapMeta:
    """The fields of a map_server YAML file, validated (``image`` resolved against the YAML's folder)."""

    image: Path
    resolution: float
    origin: tuple[float, float, float]
    negate: bool
    occupied_thresh: float
    free_thresh: float
    mode: str = "trinary"


def read_ros_yaml(path) -> RosMapMeta:
    """The metadata of a map_server YAML file. Every problem is a ValueError naming the file and the field."""
    import yaml

    path = _path(path, "map YAML path")
    if not path.is_file():
        raise ValueError(f"map YAML {path} {'is a folder' if path.is_dir() else 'does not exist'}")
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise ValueError(f"map YAML {path} is not valid YAML: {str(exc).splitlines()[0]}") from None
    except OSError as exc:
        raise ValueError(f"map YAML {path} cannot be read: {exc.strerror or exc}") from None
    if not isinstance(doc, dict):
        raise ValueError(
            f"map YAML {path} must be a mapping of fields ({', '.join(REQUIRED_YAML_KEYS)}), got {type(doc).__name__}"
        )
    missing = [k for k in REQUIRED_YAML_KEYS if k not in doc]
    if missing:
        raise ValueError(
            f"map YAML {path} lacks {', '.join(missing)} (map_server needs {', '.join(REQUIRED_YAML_KEYS)})"
        )
    try:
        image = doc["image"]
        if not isinstance(image, str) or not image:
            raise ValueError(f"image must be a file name, got {image!r}")
        resolution = check_real(_number(doc["resolution"]), "resolution", 0.0, MAX_RESOLUTION_M, low_open=True)
        origin = _check_origin(doc["origin"], "origin")
        negate = doc["negate"]
        if isinstance(negate, (bool, np.bool_)) or negate in (0, 1):
            negate = bool(negate)
        else:
            raise ValueError(f"negate must be 0 or 1, got {negate!r}")
        occupied = check_real(_number(doc["occupied_thresh"]), "occupied_thresh", 0.0, 1.0)
        free = check_real(_number(doc["free_thresh"]), "free_thresh", 0.0, 1.0)
        if free > occupied:
            raise ValueError(
                f"free_thresh must be <= occupied_thresh, got free_thresh {free} > occupied_thresh {occupied}"
            )
        mode = doc.get("mode", "trinary")
        if mode not in MODES:
            raise ValueError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
    except ValueError as exc:
        raise ValueError(f"map YAML {path}: {exc}") from None
    image_path = Path(image) if Path(image).is_absolute() else path.parent / image
    return RosMapMeta(image_path, resolution, origin, negate, occupied, free, mode)


def load_ros_map(path) -> Site:
    """A ROS map_server map (its YAML file, which names the PGM/PNG image) as a :class:`Site`."""
    meta = read_ros_yaml(path)
    pixels, has_alpha = _read_pixels(meta.image, f"the map image named in {path}:")
    classes = occupancy_classes(
        pixels,
        has_alpha,
        mode=meta.mode,
        negate=meta.negate,
        occupied_thresh=meta.occupied_thresh,
        free_thresh=meta.free_thresh,
    )
    return Site(classes[::-1], MapFrame(meta.resolution, meta.origin))


def load_image_map(path, resolution, *, threshold: float = 0.5, negate: bool = False, origin=(0.0, 0.0, 0.0)) -> Site:
    """A floor-plan image (PNG, JPG, PGM, ...) as a :class:`Site` of ``resolution`` m/pixel:
    darkness ``p = (255 - mean of the colour channels) / 255`` (``negate``: ``p = mean / 255``) above
    ``threshold`` is a wall, the rest free; fully transparent pixels are unknown. The image's top
    row is the site's highest y, as in a ROS map."""
    path = _path(path, "image path")
    threshold = check_real(threshold, "threshold", 0.0, 1.0, low_open=True, high_open=True)
    negate = check_bool(negate, "negate")
    frame = MapFrame(resolution, origin)
    pixels, has_alpha = _read_pixels(path, "image")
    classes = occupancy_classes(
        pixels, has_alpha, mode="scale", negate=negate, occupied_thresh=threshold, free_thresh=threshold
    )
    classes[classes == UNKNOWN] = FREE  # p == threshold exactly: not darker than it
    if has_alpha:
        classes[pixels[:, :, -1] == 0] = UNKNOWN
    return Site(classes[::-1], frame)


def save_ros_map(path, site: Site) -> None:
    """Write ``site`` as map_server files: the YAML at ``path`` (``.yaml``/``.yml``) and an 8-bit
    PGM beside it with the same stem (free 254, occupied 0, unknown 205, trinary, as map_saver
    writes), each atomically, the image first. :func:`load_ros_map` reads back the same cells and frame."""
    import yaml

    path = _path(path, "map YAML path")
    if path.suffix.lower() not in (".yaml", ".yml"):
        raise ValueError(f"map YAML path must end in .yaml or .yml, got {path.name!r}")
    check_type(site, Site, "site")
    image = path.with_suffix(".pgm")
    lut = np.zeros(3, np.uint8)
    for v, px in SAVE_PIXELS.items():
        lut[v] = px
    pixels = lut[site.cells[::-1]]
    h, w = site.shape
    atomic_write_bytes(image, f"P5\n{w} {h}\n255\n".encode() + pixels.tobytes())
    doc = dict(
        image=image.name,
        mode="trinary",
        resolution=site.frame.resolution,
        origin=list(site.frame.origin),
        negate=0,
        occupied_thresh=SAVE_OCCUPIED_THRESH,
        free_thresh=SAVE_FREE_THRESH,
    )
    atomic_write_text(path, yaml.safe_dump(doc, sort_keys=False, default_flow_style=None))


def _path(path, name: str) -> Path:
    if not isinstance(path, (str, os.PathLike)):
        raise ValueError(f"{name} must be a str or path, got {type(path).__name__}")
    return Path(path)


# ---------------------------------------------------------------- resampling


def resample(site: Site, cell_size) -> Site:
    """``site`` on cells of ``cell_size`` metres (>= its resolution), with the same origin. An
    output cell is OCCUPIED if any input cell overlapping it (with positive area) is occupied, so
    thin walls survive; FREE only if every overlapping input cell is free; UNKNOWN otherwise.
    Only whole output cells are kept (``floor(extent / cell_size)`` per axis): a strip narrower
    than one output cell at the top and right edges is dropped rather than guessed."""
    check_type(site, Site, "site")
    res = site.frame.resolution
    cell_size = check_real(cell_size, "cell_size", 0.0, math.inf, low_open=True, high_open=True)
    if cell_size < res * (1 - 1e-9):
        raise ValueError(
            f"cell_size must be >= the map's resolution {res} m (resampling only coarsens), got {cell_size}"
        )
    f = cell_size / res  # output cell side in input cells
    if abs(f - round(f)) < 1e-9 * f:
        f = float(round(f))
    if any(math.floor(n / f + _EPS) < 1 for n in site.shape):
        h, w = site.shape
        raise ValueError(f"cell_size {cell_size} m is larger than the map ({w * res:g} m x {h * res:g} m)")
    occ = _box_counts(site.cells == OCCUPIED, f)
    free = _box_counts(site.cells == FREE, f)
    area = _box_counts(np.ones(site.shape, bool), f)
    out = np.full(occ.shape, UNKNOWN, np.uint8)
    out[free == area] = FREE
    out[occ > 0] = OCCUPIED
    return Site(out, MapFrame(cell_size, site.frame.origin))


def _spans(n: int, f: float) -> tuple[np.ndarray, np.ndarray]:
    """Input index ranges [lo, hi) overlapping the whole output cells j = 0.. of side ``f`` inputs."""
    j = np.arange(math.floor(n / f + _EPS), dtype=np.float64)
    lo = np.floor(j * f + _EPS).astype(np.int64)
    hi = np.minimum(np.ceil((j + 1) * f - _EPS).astype(np.int64), n)
    return lo, hi


def _box_counts(mask: np.ndarray, f: float) -> np.ndarray:
    """int64[H', W']: number of True input cells overlapping each output cell (2-D prefix sums)."""
    (rlo, rhi), (clo, chi) = _spans(mask.shape[0], f), _spans(mask.shape[1], f)
    s = np.zeros((mask.shape[0] + 1, mask.shape[1] + 1), np.int64)
    s[1:, 1:] = mask.astype(np.int64).cumsum(0).cumsum(1)
    return s[rhi][:, chi] - s[rlo][:, chi] - s[rhi][:, clo] + s[rlo][:, clo]
