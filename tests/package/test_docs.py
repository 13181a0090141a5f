"""The README's layout names every folder of the package, each folder's docstring names its
modules, and no source file points at an issue number."""

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "jaxlidar"


def _layout() -> str:
    readme = (ROOT / "README.md").read_text()
    return readme.split("## Layout", 1)[1].split("\n## ", 1)[0]


def test_readme_layout_names_every_folder_and_fits_a_screen():
    layout = _layout()
    folders = sorted(p.parent.name for p in PACKAGE.glob("*/__init__.py"))
    missing = [f for f in folders if f"  {f}/" not in layout]
    assert not missing, f"README 'Layout' does not name {missing}"
    assert len(layout.strip().splitlines()) <= 45


def test_every_module_is_named_in_its_folder_s_docstring():
    missing = []
    for init in sorted(PACKAGE.glob("*/__init__.py")):
        if init.parent.name == "reference":
            continue
        doc = ast.get_docstring(ast.parse(init.read_text())) or ""
        for module in sorted(init.parent.glob("*.py")):
            if module.name != "__init__.py" and f"jaxlidar.{init.parent.name}.{module.stem}" not in doc:
                missing.append(f"{init.parent.name}/{module.name}")
    assert not missing, f"not named in their folder's __init__ docstring: {missing}"


def test_sources_do_not_refer_to_issue_numbers():
    # an issue number means nothing to a reader of the code; say what the thing is instead
    hits = [
        f"{p.relative_to(ROOT)}:{i + 1}"
        for folder in ("jaxlidar", "experiments", "tests", "notebooks")
        for p in sorted((ROOT / folder).rglob("*"))
        if p.suffix in (".py", ".ipynb")
        for i, line in enumerate(p.read_text().splitlines())
        if re.search(r"\bissue \d", line, re.I) and p.name != "test_docs.py"
    ]
    assert not hits, hits
