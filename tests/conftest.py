import os

# One XLA CPU device per core, before anything imports jax: the sharded paths (protocol, sweep)
# then run here as `make reproduce` runs them, whatever order the test modules are collected in.
if "xla_force_host_platform_device_count" not in os.environ.get("XLA_FLAGS", ""):
    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=2").strip()
# The compiler settings of the experiments (LLVM level 1), so that the tests check the programs
# `make reproduce` runs; subprocesses and notebook kernels inherit them through the environment.
import experiments.xla_flags  # noqa: E402,F401

import numpy as np  # noqa: E402
import pytest  # noqa: E402


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture(scope="session")
def quick_results(tmp_path_factory):
    """``make reproduce QUICK=1`` once per test session: its output folder (read by the
    reproduction test and by the results notebook, as a user's results/ would be)."""
    from experiments import reproduce

    out = tmp_path_factory.mktemp("quick") / "results"
    reproduce.main(["--quick", "--out", str(out)])
    return out
