"""Real sites in metres, and the placement problem on them (``jaxlidar place`` in Python).

* :mod:`~jaxlidar.sites.site_map`: ROS map_server maps and floor-plan images as a :class:`Site`
  (free / occupied / unknown cells) with its :class:`MapFrame` (metres <-> cells); resampling to a
  coarser cell; saving as map_server files.
* :mod:`~jaxlidar.sites.sensors`: real LiDAR models in metres (``PRESETS``, with sources).
* :mod:`~jaxlidar.sites.problem`: the placement problem (models and counts, mount and target
  masks, pre-placed sensors, spacing), in cells.
* :mod:`~jaxlidar.sites.assemble`: the same from a map file, sensor names and rules in metres
  (:func:`site_problem`, what ``jaxlidar place`` reads).
* :mod:`~jaxlidar.sites.visible_sets`: its visible sets, as a dense table or streamed, and the
  memory plan that picks which.
* :mod:`~jaxlidar.sites.solver`: :func:`solve`, a placement that keeps the rules with a proven
  bound, by the methods of :mod:`~jaxlidar.sites.methods`; :mod:`~jaxlidar.sites.bounds` the
  bounds beyond the search's, :mod:`~jaxlidar.sites.plan` the result.
* :mod:`~jaxlidar.sites.learners`: the paper's learners (IQL, DQN) trained on a site's own table.
* :mod:`~jaxlidar.sites.network`: placement by the gain network (:mod:`jaxlidar.gain`).
* :mod:`~jaxlidar.sites.example_sites`: the three example sites and the rules of their plans.
* :mod:`~jaxlidar.sites.plan_files`, :mod:`~jaxlidar.sites.plan_plot`: a plan as plan.yaml,
  plan.json and plan.png.
"""

from jaxlidar.sites.assemble import site_problem
from jaxlidar.sites.methods import METHODS, OBJECTIVES, TABLE_LEARNERS
from jaxlidar.sites.network import VERIFY, check_network, place_by_network
from jaxlidar.sites.plan import PlacedSensor, Plan
from jaxlidar.sites.problem import MAX_N_DIRS, FixedSensor, SiteProblem, make_problem, mount_near_walls
from jaxlidar.sites.site_map import (
    FREE,
    MODES,
    OCCUPIED,
    UNKNOWN,
    MapFrame,
    RosMapMeta,
    Site,
    load_image_map,
    load_ros_map,
    occupancy_classes,
    read_ros_yaml,
    resample,
    save_ros_map,
)
from jaxlidar.sites.solver import solve
from jaxlidar.sites.visible_sets import (
    build_sets,
    build_table,
    check_sets_memory,
    check_site_table,
    fixed_rows,
    mountable_rows,
    residual_cover,
    residual_table,
    sensor_rows,
    sets_bytes,
    site_table_bytes,
    visibility_plan,
)

__all__ = [
    "METHODS",
    "OBJECTIVES",
    "TABLE_LEARNERS",
    "VERIFY",
    "check_network",
    "place_by_network",
    "PlacedSensor",
    "Plan",
    "MAX_N_DIRS",
    "FixedSensor",
    "SiteProblem",
    "make_problem",
    "mount_near_walls",
    "solve",
    "build_sets",
    "build_table",
    "check_sets_memory",
    "check_site_table",
    "fixed_rows",
    "mountable_rows",
    "residual_cover",
    "residual_table",
    "sensor_rows",
    "sets_bytes",
    "site_problem",
    "site_table_bytes",
    "visibility_plan",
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
