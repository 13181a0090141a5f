"""The protocol shards seeds over devices when there are several; the records must not change.

The test process has two CPU devices (conftest.py): the same runs on one of them and on both."""

import jax
import numpy as np
import pytest

from jaxlidar.learners import iql
from jaxlidar.paper import protocol
from jaxlidar.visibility import visibility_table


def small_tables():
    """The protocol's input on three small maps (the property does not need 60 x 60)."""
    grids = {n: np.zeros((12, 12), bool) for n in (1, 2, 4)}
    for n, g in grids.items():
        g[3 : 3 + n, 4:9] = True
    return {n: (g, visibility_table(g)) for n, g in grids.items()}


@pytest.mark.e2e
def test_run_iql_on_two_devices_equals_one_device_and_in_chunks_of_maps():
    assert jax.device_count() == 2
    tables = small_tables()

    def run(devices):
        recs = protocol.run_iql(
            tables, ks=(2,), n_seeds=3, config=iql.IQLConfig(n_episodes=2), episode_len=10, devices=devices
        )
        return [{k: v for k, v in r.items() if k not in ("compile_s", "run_s")} for r in recs]

    single, both = run(jax.devices()[:1]), run(None)  # both: 3 seeds padded to 4 over 2 devices, then cut back
    assert len(single) == 3 * 3 and single == both
    with pytest.raises(ValueError, match="devices must be a non-empty list"):
        run([])

    # many maps in chunks (the maps sharded over the devices, the last chunk padded): map m, seed s
    # has the key it has among the fixed maps, so the same records
    def per_map(chunk, devices):
        recs = protocol.run_iql_per_map(
            [tables[n][0] for n in (1, 2, 4)],
            ks=(2,),
            n_seeds=3,
            config=iql.IQLConfig(n_episodes=2),
            episode_len=10,
            chunk=chunk,
            devices=devices,
        )
        assert len({r["compile_s"] for r in recs}) == 1  # one program for every chunk
        assert all(r["table_s"] > 0 for r in recs)
        return [
            dict(
                {k: v for k, v in r.items() if k not in ("map", "compile_s", "run_s", "table_s")},
                n_obstacles=(1, 2, 4)[r["map"]],
            )
            for r in recs
        ]

    assert per_map(2, None) == single  # chunks [1, 2] and [4, 4 (padding)] over 2 devices
    assert per_map(1, jax.devices()[:1]) == single
    with pytest.raises(ValueError, match="grids must hold"):
        protocol.run_iql_per_map([], ks=(1,))
    with pytest.raises(ValueError, match="chunk"):
        protocol.run_iql_per_map([tables[1][0]], ks=(1,), chunk=0)
    with pytest.raises(ValueError, match="one shape"):
        protocol.run_iql_per_map([tables[1][0], np.zeros((6, 7), bool)], ks=(1,))


def test_fixed_maps_must_share_one_shape():
    tables = {1: (np.zeros((6, 6), bool), None), 2: (np.zeros((6, 7), bool), None)}
    with pytest.raises(ValueError, match="one shape"):
        protocol.run_iql(tables, ks=(1,), n_seeds=1)
