"""Write the three example sites as ROS map_server files (YAML + PGM) into examples/:

* office.yaml      - an office floor, 10 m x 6 m at 5 cm: four rooms off a corridor, doors;
* warehouse.yaml   - a warehouse bay, 12 m x 8 m at 10 cm: four rack rows with aisles;
* intersection.yaml - a street intersection, 16 m x 16 m at 10 cm: four blocks, a kiosk, parked vans, poles.

    python -m examples.make_examples     # from the repository root; rewrites the files

The sites are drawn by :mod:`jaxlidar.sites.example_sites` from rectangles in metres (no third-party
map data); the images follow map_saver's values (free 254, occupied 0).
"""

from __future__ import annotations

import sys
from pathlib import Path

from jaxlidar.sites import save_ros_map
from jaxlidar.sites.example_sites import EXAMPLES

HERE = Path(__file__).resolve().parent


def main(argv=None) -> None:
    for name, make in EXAMPLES.items():
        save_ros_map(HERE / f"{name}.yaml", make())
        print(f"wrote {HERE / name}.yaml and .pgm")


if __name__ == "__main__":
    main(sys.argv[1:])
