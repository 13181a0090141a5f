"""Helpers the tests share (fixtures live in conftest.py)."""

import json
from pathlib import Path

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


def sweep_records(path):
    """A sweep's JSONL records without their wall times, sorted by (map, K, seed)."""
    rows = [json.loads(line) for line in Path(path).read_text().splitlines()]
    for r in rows:
        r.pop("wall_s")
    return sorted(rows, key=lambda r: (r["map"], r["K"], r["seed"]))


def iql_sweep_args(map_file, out, chunk):
    """The sweep arguments of the ``iql_sweep`` fixture's runs (12: K = 1, 2 x 6 seeds), chunked."""
    return [
        "--method",
        "iql",
        "--maps",
        f"file:{map_file}",
        "--ks",
        "1",
        "2",
        "--seeds",
        "6",
        "--chunk",
        str(chunk),
        "--episodes",
        "2",
        "--episode-len",
        "10",
        "--out",
        str(out),
    ]
