"""experiments.iql_scale's greedy + 1-swap on streamed sets is the table's (the same picks,
ties and swaps), and its bad arguments are refused before any compute."""

import numpy as np
import pytest

from experiments import iql_scale
from jaxlidar.optimum import streamed
from jaxlidar.optimum.heuristics import greedy_then_swap
from jaxlidar.visibility import SensorConfig, visibility_table
from tests.helpers import random_grid


def test_greedy_and_swap_on_streamed_sets_cover_what_the_table_s_do(rng):
    cfg = SensorConfig(n_dirs=8, fov_deg=90.0)
    for trial, k in enumerate([1, 2, 3, 4, 2, 3]):  # one shape: one compile of the table's search
        grid = random_grid(rng, (8, 9), 0.2)
        table = np.asarray(visibility_table(grid, cfg))
        sets = streamed.build(grid, cfg, np.argwhere(~grid))
        assert iql_scale.streamed_greedy_swap(sets, k) == int(greedy_then_swap(table, k).swap.covered), (trial, k)


def test_bad_sides_are_refused_before_any_compute():
    with pytest.raises(ValueError, match=r"--sides must be in \[4, 512\]"):
        iql_scale.main(["--visibility", "runs", "--sides", "600"])
    with pytest.raises(ValueError, match=r"--sides must be in \[4, 200\]"):
        iql_scale.main(["--sides", "256"])
