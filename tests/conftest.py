import os
import shutil
import tempfile
from pathlib import Path

# One XLA CPU device per core, before anything imports jax: the sharded paths (protocol, sweep)
# then run here as `make reproduce` runs them, whatever order the test modules are collected in.
if "xla_force_host_platform_device_count" not in os.environ.get("XLA_FLAGS", ""):
    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=2").strip()
# The compiler settings of the experiments (LLVM level 1), so that the tests check the programs
# `make reproduce` runs; subprocesses and notebook kernels inherit them through the environment.
import experiments.xla_flags  # noqa: E402,F401
from tests import suite_xla_flags  # noqa: E402

# XLA's legacy CPU emitters: the same numbers, a third less compile time (see suite_xla_flags.py);
# inherited by the workers, notebook kernels and subprocess tests like the flags above
if (
    os.environ.get("JAXLIDAR_TEST_XLA_EMITTERS", "legacy") != "default"
    and "xla_cpu_use_fusion_emitters" not in os.environ["XLA_FLAGS"]
):
    os.environ["XLA_FLAGS"] += " " + suite_xla_flags.FLAG

# JAX's persistent compilation cache, set before anything imports jax and inherited by the xdist
# workers, the notebook kernels and the subprocess tests: a program one of them compiled (the sweep
# CLI's, a notebook's) is loaded, not compiled again, by the others, and by the next run of the
# suite. It is kept in the checkout (.pytest_cache/jaxlidar-xla: gitignored, `make clean` removes
# it) and held under CACHE_MAX_BYTES, least recently used out first. Never needed for a result (a
# hit returns the executable the same compile would make; the key holds the program, the XLA flags
# and the jaxlib version, so an edit recompiles only the programs it changed). A fresh clone, CI's,
# starts cold. JAXLIDAR_TEST_XLA_CACHE=off runs without it, =fresh in a temporary folder removed
# at the end, =DIR in DIR.
CACHE_MAX_BYTES = 2 * 2**30
_OWN_CACHE = (
    os.environ.get("JAXLIDAR_TEST_XLA_CACHE") == "fresh"
)  # this process makes the folder (the workers inherit its path)
if _OWN_CACHE:
    os.environ["JAXLIDAR_TEST_XLA_CACHE"] = tempfile.mkdtemp(prefix="jaxlidar-test-xla-cache-")
elif "JAXLIDAR_TEST_XLA_CACHE" not in os.environ:
    os.environ["JAXLIDAR_TEST_XLA_CACHE"] = str(
        Path(__file__).resolve().parent.parent / ".pytest_cache" / "jaxlidar-xla"
    )
if os.environ["JAXLIDAR_TEST_XLA_CACHE"] != "off":
    # JAX's default threshold (programs that took >= 1 s to compile): the small ones are compiled
    # again faster than they are worth storing (a threshold of 0 measured no faster)
    os.environ["JAX_COMPILATION_CACHE_DIR"] = os.environ["JAXLIDAR_TEST_XLA_CACHE"]
    os.environ.setdefault("JAX_COMPILATION_CACHE_MAX_SIZE", str(CACHE_MAX_BYTES))
# the scripts' and notebooks' own cache (jaxlidar.cli.compile_cache) is this run's, or off: never the
# user's folder
os.environ["JAXLIDAR_CACHE"] = (
    "0" if os.environ["JAXLIDAR_TEST_XLA_CACHE"] == "off" else os.environ["JAXLIDAR_TEST_XLA_CACHE"]
)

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


@pytest.fixture(scope="session")
def iql_sweep(tmp_path_factory):
    """An uninterrupted IQL sweep on a 10 x 10 file map, in this process (2 devices, one chunk of
    6 runs per K): (map file, its records), the reference of the sweep's kill and device-count
    tests and of the launcher's."""
    from experiments import sweep
    from jaxlidar.maps import save_map
    from tests.helpers import iql_sweep_args, sweep_records

    folder = tmp_path_factory.mktemp("iql_sweep")
    grid = np.zeros((10, 10), bool)
    grid[3:6, 4:7] = True
    map_file = folder / "room.txt"
    save_map(map_file, grid)
    sweep.main(iql_sweep_args(map_file, folder / "clean.jsonl", chunk=6))
    clean = sweep_records(folder / "clean.jsonl")
    assert len(clean) == 12 and len({(r["K"], r["seed"]) for r in clean}) == 12
    return map_file, clean


# Expensive fixtures shared by several tests, by the xdist group their tests run in: under
# `make test` (pytest-xdist, --dist loadgroup) a group runs on one worker, so each fixture is
# computed once per run, not once per worker. Without xdist the marks do nothing.
SHARED_FIXTURES = {
    "quick_results": "quick_reproduction",
    "golden": "golden_runs",
    "iql_sweep": "sweeps",
    "finished_greedy": "sweeps",
}


# the folders whose tests run a script, a notebook or several processes end to end: the e2e tier,
# left out of `make check` (other e2e tests carry the mark themselves)
E2E_FOLDERS = ("experiments", "notebooks")
TESTS = Path(__file__).resolve().parent
SHARED_SCRIPT_RUNS = ("quick_results", "iql_sweep", "finished_greedy")  # fixtures that run a script


def pytest_collection_modifyitems(config, items):
    for item in items:
        in_e2e_folder = Path(item.fspath).resolve().relative_to(TESTS).parts[0] in E2E_FOLDERS
        if in_e2e_folder or set(getattr(item, "fixturenames", ())) & set(SHARED_SCRIPT_RUNS):
            item.add_marker(pytest.mark.e2e)
        groups = {SHARED_FIXTURES[f] for f in getattr(item, "fixturenames", ()) if f in SHARED_FIXTURES}
        if len(groups) > 1:
            raise pytest.UsageError(f"{item.nodeid} uses fixtures of two xdist groups {sorted(groups)}: merge them")
        if groups:
            item.add_marker(pytest.mark.xdist_group(groups.pop()))


def pytest_unconfigure(config):
    if _OWN_CACHE:
        shutil.rmtree(os.environ["JAXLIDAR_TEST_XLA_CACHE"], ignore_errors=True)
