"""The protocol shards seeds over devices when there are several; the records must not change.

The test process has two CPU devices (conftest.py); the subprocess runs the same on one."""

import json
import os
import subprocess
import sys
from pathlib import Path

from jaxlidar import protocol
from jaxlidar.learners import iql

ROOT = Path(__file__).resolve().parents[1]
SNIPPET = """
import json, sys
from jaxlidar import protocol
from jaxlidar.learners import iql
tables = protocol.paper_tables()
recs = protocol.run_iql(tables, ks=(1, 2), n_seeds=3, config=iql.IQLConfig(n_episodes=2), episode_len=10)
print(json.dumps([{k: v for k, v in r.items() if k not in ("compile_s", "run_s")} for r in recs]))
"""


def test_run_iql_on_two_devices_equals_one_device():
    import jax

    assert jax.device_count() == 2
    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=1", JAX_PLATFORMS="cpu")
    proc = subprocess.run([sys.executable, "-c", SNIPPET], cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    single = json.loads(proc.stdout.strip().splitlines()[-1])
    here = protocol.run_iql(protocol.paper_tables(), ks=(1, 2), n_seeds=3, config=iql.IQLConfig(n_episodes=2), episode_len=10)
    here = json.loads(json.dumps([{k: v for k, v in r.items() if k not in ("compile_s", "run_s")} for r in here]))
    assert len(single) == 3 * 2 * 3 and single == here  # here: 3 seeds padded to 4 over 2 devices, then cut back
