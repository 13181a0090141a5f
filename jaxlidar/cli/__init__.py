"""The command line: ``jaxlidar place`` and ``jaxlidar sensors`` (:mod:`~jaxlidar.cli.commands`),
and the contract every command and script keeps (:mod:`~jaxlidar.cli.contract`): bad input is one
line on stderr and exit status 2, before any compute. :mod:`~jaxlidar.cli.compile_cache` keeps
compiled programs between runs.
"""

from jaxlidar.cli.contract import Parser, check_unique, finite_float, run
from jaxlidar.io import check_output_dir, check_output_file

__all__ = [
    "Parser",
    "check_output_dir",
    "check_output_file",
    "check_unique",
    "finite_float",
    "run",
]
