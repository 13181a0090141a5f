"""The README's layout lists every module, and no source file points at an issue number."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _layout() -> str:
    readme = (ROOT / "README.md").read_text()
    return readme.split("## Layout", 1)[1].split("\n## ", 1)[0]


def test_readme_layout_names_every_module():
    layout = _layout()
    rows = {line.split()[0] for line in layout.splitlines() if line.strip()}  # the first word of each row
    missing = [str(p.relative_to(ROOT / "jaxlidar")) for p in sorted((ROOT / "jaxlidar").rglob("*.py"))
               if p.name != "__init__.py" and p.parent.name != "reference" and p.name not in rows]
    assert not missing, f"README 'Layout' does not mention {missing}"
    for package in ("learners/", "optimum/", "reference/"):
        assert package in layout


def test_sources_do_not_refer_to_issue_numbers():
    # an issue number means nothing to a reader of the code; say what the thing is instead
    hits = [f"{p.relative_to(ROOT)}:{i + 1}" for folder in ("jaxlidar", "experiments", "tests", "notebooks")
            for p in sorted((ROOT / folder).rglob("*")) if p.suffix in (".py", ".ipynb")
            for i, line in enumerate(p.read_text().splitlines()) if re.search(r"\bissue \d", line, re.I) and p.name != "test_docs.py"]
    assert not hits, hits
