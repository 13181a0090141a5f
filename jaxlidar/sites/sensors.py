"""Real LiDAR models in metres, and their :class:`~jaxlidar.visibility.SensorConfig` on a site's cells.

A :class:`SensorModel` is what a datasheet gives: horizontal field of view, maximum range and
minimum range (blind zone) in metres. :meth:`SensorModel.config` converts it to cells for a site's
resolution. The grid is 2-D, so only the horizontal field of view matters; a 360-degree model sees
the same whatever its heading (its rotation actions change nothing).

Ranges depend on the target's reflectivity; the presets take the datasheet's figure at 10%
reflectivity where it gives one (dark walls and people, the conservative case), else its nominal
range. Each preset's docstring line names its source; a figure the source does not state is marked
"assumed" and should be checked against the unit's own datasheet before an installation is planned
on it. Pass your own ``SensorModel(...)`` for any other sensor.

The paper's sensor is ``SensorConfig()`` (70.4 degrees, unlimited range, no blind zone): the
``livox-mid70`` preset is the same field of view with the datasheet's ranges.
"""

from __future__ import annotations

import dataclasses
import math

from jaxlidar.validation import check_int, check_real
from jaxlidar.visibility import SensorConfig


@dataclasses.dataclass(frozen=True)
class SensorModel:
    """A LiDAR as its datasheet describes it: ``fov_deg`` horizontal field of view in (0, 360],
    ``max_range_m`` (> 0, or None for unlimited) and ``min_range_m`` (>= 0, the blind zone) in
    metres, a short ``name`` (the command line's) and ``label``, and the ``source`` of the figures."""

    name: str
    label: str
    fov_deg: float
    max_range_m: float | None
    min_range_m: float = 0.0
    source: str = ""

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name or any(ch in self.name for ch in " :,"):
            raise ValueError(f"name must be a non-empty word without spaces, ':' or ',', got {self.name!r}")
        object.__setattr__(self, "fov_deg", check_real(self.fov_deg, "fov_deg", 0.0, 360.0, low_open=True))
        if self.max_range_m is not None:
            object.__setattr__(
                self,
                "max_range_m",
                check_real(self.max_range_m, "max_range_m", 0.0, math.inf, low_open=True, high_open=True),
            )
        object.__setattr__(
            self, "min_range_m", check_real(self.min_range_m, "min_range_m", 0.0, math.inf, high_open=True)
        )
        if self.max_range_m is not None and self.min_range_m >= self.max_range_m:
            raise ValueError(f"min_range_m must be < max_range_m, got {self.min_range_m} >= {self.max_range_m}")

    @property
    def rotates(self) -> bool:
        """False for 360-degree models: every heading sees the same cells."""
        return self.fov_deg < 360.0

    def config(self, resolution: float, n_dirs: int = 24) -> SensorConfig:
        """The model on cells of ``resolution`` metres with ``n_dirs`` headings: ranges become
        ``metres / resolution`` cells (distances between cell centres, as :mod:`jaxlidar.visibility`
        measures them)."""
        resolution = check_real(resolution, "resolution", 0.0, math.inf, low_open=True, high_open=True)
        n_dirs = check_int(n_dirs, "n_dirs", 1)
        max_range = None if self.max_range_m is None else self.max_range_m / resolution
        return SensorConfig(
            n_dirs=n_dirs, fov_deg=self.fov_deg, max_range=max_range, min_range=self.min_range_m / resolution
        )


_LIVOX_WIKI = (
    "Livox wiki, Point Cloud Characteristics (github.com/Livox-SDK/livox_wiki_en, "
    "source/introduction/Point_Cloud_Characteristics_and_Coordinate_System .rst)"
)

PRESETS: dict[str, SensorModel] = {
    m.name: m
    for m in (
        SensorModel(
            "livox-mid70",
            "Livox Mid-70",
            70.4,
            90.0,
            0.05,
            "Livox Mid-70 specifications (livoxtech.com/mid-70/specs): 70.4 deg circular FOV, 90 m @ 10% "
            "reflectivity, minimal detection range 0.05 m; the paper's sensor (Sec. III-A)",
        ),
        SensorModel(
            "livox-mid40",
            "Livox Mid-40",
            38.4,
            90.0,
            0.0,
            f"{_LIVOX_WIKI}: 38.4 deg circular FOV, 90 m @ 10% reflectivity (100 klx); blind zone not stated "
            "there: assumed 0",
        ),
        SensorModel(
            "livox-avia",
            "Livox Avia",
            70.4,
            190.0,
            0.0,
            "Livox Avia specifications (livoxtech.com/avia/specs): 70.4 deg horizontal FOV (x 77.2 deg non-repetitive, "
            "4.5 deg repetitive), 190 m @ 10% reflectivity; blind zone assumed 0",
        ),
        SensorModel(
            "vlp16",
            "Velodyne VLP-16",
            360.0,
            100.0,
            1.0,
            "Velodyne VLP-16 User Manual (63-9243), as quoted at github.com/ros-drivers/velodyne/issues/60: "
            '"range from 1m to 100m"; 360 deg horizontal FOV',
        ),
        SensorModel(
            "ouster-os1",
            "Ouster OS1",
            360.0,
            40.0,
            0.8,
            'Ouster OS1 datasheet (850 nm, 16/64/128 beams): "0.8 m - 40 m @ 10% reflective lambertian target, '
            '100 klx sunlight", 360 deg horizontal FOV',
        ),
        SensorModel(
            "sick-tim571",
            "SICK TiM571",
            270.0,
            25.0,
            0.05,
            'SICK sick_scan README (github.com/SICKAG/sick_scan): TiM571 "max. range: 25m", driver default '
            "angles -135..+135 deg (270 deg); minimum range 0.05 m assumed from the TiM5xx operating range",
        ),
        SensorModel(
            "hokuyo-utm30lx",
            "Hokuyo UTM-30LX",
            270.0,
            30.0,
            0.1,
            'Hokuyo SCIP 2.0 specification (C-42-03320B): UTM-30LX detection range 270.25 deg; "0.1 to 30 m" '
            "as given for the UTM-30LX-EW (MathWorks File Exchange 42584); 270 deg used",
        ),
    )
}


def preset(name: str) -> SensorModel:
    """The preset called ``name`` (see :data:`PRESETS`); ValueError listing them otherwise."""
    if name not in PRESETS:
        raise ValueError(f"unknown sensor {name!r}; presets: {', '.join(PRESETS)}")
    return PRESETS[name]


def describe_presets() -> str:
    """One line per preset (name, FOV, range), as ``jaxlidar sensors`` prints them."""
    lines = []
    for m in PRESETS.values():
        reach = "unlimited" if m.max_range_m is None else f"{m.max_range_m:g} m"
        lines.append(f"{m.name:16s} {m.label:18s} FOV {m.fov_deg:6.1f} deg  range {m.min_range_m:g}-{reach}")
    return "\n".join(lines)
