"""Helpers the tests share (fixtures live in conftest.py)."""

import numpy as np


def random_grid(rng, shape, density=0.3):
    """A random obstacle grid with at least one free cell."""
    g = rng.random(shape) < density
    if g.all():
        g[0, 0] = False
    return g


def grid_and_table(rng, shape, density, sensor):
    """(a random grid, its visibility table as NumPy uint32 rows), for the optimisers' tests."""
    from jaxlidar.env import EnvConfig, LidarEnv

    grid = random_grid(rng, shape, density)
    env = LidarEnv(EnvConfig(height=shape[0], width=shape[1], sensor=sensor))
    return grid, np.asarray(env.make_params(grid).table)
