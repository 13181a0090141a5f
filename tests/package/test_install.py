"""The core install is lean: jaxlidar place and every module outside the paper's analysis and the
multi-agent adapters import without the optional extras' packages."""

import subprocess
import sys
from pathlib import Path

import pytest

tomllib = pytest.importorskip("tomllib")  # Python 3.11 and newer

ROOT = Path(__file__).resolve().parents[2]
EXTRAS_ONLY = ("rliable", "arch", "pandas", "pettingzoo", "gymnasium", "jaxmarl")

BLOCKED_IMPORTS = """
import importlib, pkgutil, sys

class Blocker:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in {blocked!r}:
            raise ImportError(f"{{name}} is an optional extra's")

sys.meta_path.insert(0, Blocker())
import jaxlidar
for info in pkgutil.walk_packages(jaxlidar.__path__, "jaxlidar."):
    if not info.name.startswith(("jaxlidar.paper", "jaxlidar.wrappers")):
        importlib.import_module(info.name)
from jaxlidar.cli.commands import main
main(["sensors"])
"""


def test_the_core_dependencies_leave_the_extras_out():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    core = {d.split(">")[0].split("<")[0].split("=")[0].strip() for d in project["dependencies"]}
    assert not core & set(EXTRAS_ONLY), core & set(EXTRAS_ONLY)
    extras = project["optional-dependencies"]
    assert {"paper", "marl", "dev"} <= set(extras)
    assert "jaxlidar[paper,marl]" in extras["dev"]


def test_place_and_the_core_modules_import_without_the_extras():
    code = BLOCKED_IMPORTS.format(blocked=EXTRAS_ONLY)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "livox-mid70" in done.stdout


def test_the_command_line_loads_no_jax_before_it_has_work():
    """`jaxlidar --help` and a bad flag's one-line error come before JAX, Numba and SciPy load."""
    code = "import sys, jaxlidar.cli.commands; print(sorted({'jax', 'numba', 'scipy'} & set(sys.modules)))"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert done.returncode == 0 and done.stdout.strip() == "[]", (done.stdout, done.stderr[-2000:])
