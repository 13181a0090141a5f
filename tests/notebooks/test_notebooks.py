"""Every notebook runs top to bottom (tiny budgets via JAXLIDAR_QUICK=1)."""

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = sorted((Path(__file__).resolve().parents[2] / "notebooks").glob("*.ipynb"))
RESULTS = NOTEBOOKS[0].with_name("02_results.ipynb")  # it reads a results folder


def run_notebook(path, monkeypatch):
    monkeypatch.setenv("JAXLIDAR_QUICK", "1")
    monkeypatch.setenv("PYTHONPATH", str(path.parents[1]))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = nbformat.read(path, as_version=4)
    NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}}).execute()
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.output_type == "error"]
    assert not errors


@pytest.mark.parametrize("path", [p for p in NOTEBOOKS if p != RESULTS], ids=lambda p: p.stem)
def test_notebook_runs(path, monkeypatch):
    run_notebook(path, monkeypatch)


def test_results_notebook_runs_on_the_quick_reproduction(quick_results, monkeypatch):
    """02_results reads a results folder: the session's quick reproduction, as a user's results/."""
    monkeypatch.setenv("JAXLIDAR_RESULTS", str(quick_results))
    run_notebook(RESULTS, monkeypatch)


def test_there_are_four_notebooks():
    assert [p.stem for p in NOTEBOOKS] == ["01_quickstart", "02_results", "03_extend", "04_real_site"]
