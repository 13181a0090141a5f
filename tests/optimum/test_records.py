"""run_optimum: one record per (map, K), heuristics run once per (map, K), columns consistent."""

import numpy as np

from jaxlidar.env import EnvConfig, LidarEnv
from jaxlidar.optimum import heuristics, records
from jaxlidar.visibility import SensorConfig
from tests.helpers import random_grid

SENSOR = SensorConfig(n_dirs=8, fov_deg=60.0, max_range=3.0)  # 3 sensors cannot cover these maps


def test_records_run_each_heuristic_once_and_are_consistent(rng, monkeypatch):
    env = LidarEnv(EnvConfig(height=8, width=8, n_agents=1, sensor=SENSOR))
    tables = {}
    for n in (1, 2):
        grid = random_grid(rng, (8, 8), 0.1 * n)
        tables[n] = (grid, np.asarray(env.make_params(grid).table))
    calls = []
    real = heuristics.lazy_greedy

    def counting(table, k, *args, **kwargs):
        calls.append(k)
        return real(table, k, *args, **kwargs)

    monkeypatch.setattr(heuristics, "lazy_greedy", counting)
    done = []
    recs = records.run_optimum(tables, ks=(1, 3), extend_top=2, radius=1, on_record=done.append)
    assert sorted(calls) == [1, 1, 3, 3]  # once per (map, K): the solver reuses it
    assert [(r["n_obstacles"], r["K"]) for r in recs] == [(1, 1), (2, 1), (1, 3), (2, 3)] and done == recs
    for r in recs:
        assert r["greedy"] <= r["greedy_swap"] <= r["coverage"] <= r["upper_bound"] <= 1.0
        assert len(r["best_pose"]) == r["K"]
    skipped = records.run_optimum(tables, ks=(1, 3), extend_top=2, radius=1, skip={(1, 1), (2, 1), (1, 3)})
    assert [(r["n_obstacles"], r["K"]) for r in skipped] == [(2, 3)]
    assert skipped[0]["coverage"] == recs[-1]["coverage"]
