"""Maps: bool[H, W] obstacle grids (True = obstacle) for the env and the optimisers.

* :mod:`~jaxlidar.maps.grids`: the paper's three evaluation maps (calibrated to its Figs. 1-2),
  random rectangle maps in JAX, the zero-shot protocol's train and test distributions, and map
  files (``.txt`` / ``.map`` / ``.npy``).
* :mod:`~jaxlidar.maps.floor_plans`: random floor plans (rooms with doors and furniture,
  warehouse racks), the larger sites of the learned-placement and scaling studies.

Real sites in metres (ROS maps, floor-plan images) are :mod:`jaxlidar.sites`.
"""

from jaxlidar.maps.grids import (
    PAPER_OBSTACLE_COUNTS,
    PAPER_SIZE,
    ZERO_SHOT_DISTRIBUTIONS,
    RandomMapSpec,
    load_map,
    map_from_text,
    map_to_text,
    paper_map,
    paper_test_spec,
    paper_train_spec,
    random_map,
    random_maps,
    save_map,
    zero_shot_map,
    zero_shot_maps,
)

__all__ = [
    "PAPER_OBSTACLE_COUNTS",
    "PAPER_SIZE",
    "RandomMapSpec",
    "ZERO_SHOT_DISTRIBUTIONS",
    "load_map",
    "map_from_text",
    "map_to_text",
    "paper_map",
    "paper_test_spec",
    "paper_train_spec",
    "random_map",
    "random_maps",
    "save_map",
    "zero_shot_map",
    "zero_shot_maps",
]
