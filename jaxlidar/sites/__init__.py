"""Real sites in metres, and the placement problem on them (``jaxlidar place`` in Python).

* :mod:`~jaxlidar.sites.site_map`: ROS map_server maps and floor-plan images as a :class:`Site`
  (free / occupied / unknown cells) with its :class:`MapFrame` (metres <-> cells); resampling to a
  coarser cell; saving as map_server files.
* :mod:`~jaxlidar.sites.sensors`: real LiDAR models in metres (``PRESETS``, with sources).
* :mod:`~jaxlidar.sites.placement`: the placement problem (models and counts, mount and target
  masks, pre-placed sensors, spacing) and its solution with a proven bound.
* :mod:`~jaxlidar.sites.learners`: the paper's learners (IQL, DQN) trained on a site's own table.
* :mod:`~jaxlidar.sites.example_sites`: the three example sites and the rules of their plans.
* :mod:`~jaxlidar.sites.plan_files`, :mod:`~jaxlidar.sites.plan_plot`: a plan as plan.yaml,
  plan.json and plan.png.
"""

from jaxlidar.sites.site_map import (
    FREE,
    MODES,
    MapFrame,
    OCCUPIED,
    RosMapMeta,
    Site,
    UNKNOWN,
    load_image_map,
    load_ros_map,
    occupancy_classes,
    read_ros_yaml,
    resample,
    save_ros_map,
)

__all__ = [
    "FREE",
    "MODES",
    "MapFrame",
    "OCCUPIED",
    "RosMapMeta",
    "Site",
    "UNKNOWN",
    "load_image_map",
    "load_ros_map",
    "occupancy_classes",
    "read_ros_yaml",
    "resample",
    "save_ros_map",
]
