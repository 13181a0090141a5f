"""The protocol shards seeds over devices when there are several; the records must not change.

The test process has two CPU devices (conftest.py); the subprocess runs the same on one."""

import json
import os
import subprocess
import sys
from pathlib import Path

import jax
import numpy as np
import pytest

from jaxlidar import protocol
from jaxlidar.learners import iql
from jaxlidar.visibility import visibility_table

ROOT = Path(__file__).resolve().parents[1]


def small_tables():
    """The protocol's input on three small maps (the property does not need 60 x 60)."""
    grids = {n: np.zeros((12, 12), bool) for n in (1, 2, 4)}
    for n, g in grids.items():
        g[3:3 + n, 4:9] = True
    return {n: (g, visibility_table(g)) for n, g in grids.items()}


SNIPPET = """
import json, sys
from jaxlidar import protocol
from jaxlidar.learners import iql
from tests.test_protocol import small_tables
recs = protocol.run_iql(small_tables(), ks=(2,), n_seeds=3, config=iql.IQLConfig(n_episodes=2), episode_len=10)
print(json.dumps([{k: v for k, v in r.items() if k not in ("compile_s", "run_s")} for r in recs]))
"""


def test_run_iql_on_two_devices_equals_one_device():
    assert jax.device_count() == 2
    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=1", JAX_PLATFORMS="cpu")
    proc = subprocess.run([sys.executable, "-c", SNIPPET], cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    single = json.loads(proc.stdout.strip().splitlines()[-1])
    here = protocol.run_iql(small_tables(), ks=(2,), n_seeds=3, config=iql.IQLConfig(n_episodes=2), episode_len=10)
    here = json.loads(json.dumps([{k: v for k, v in r.items() if k not in ("compile_s", "run_s")} for r in here]))
    assert len(single) == 3 * 3 and single == here  # here: 3 seeds padded to 4 over 2 devices, then cut back


def test_fixed_maps_must_share_one_shape():
    tables = {1: (np.zeros((6, 6), bool), None), 2: (np.zeros((6, 7), bool), None)}
    with pytest.raises(ValueError, match="one shape"):
        protocol.run_iql(tables, ks=(1,), n_seeds=1)
