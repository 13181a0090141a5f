"""The package's import graph: no cycles, and the data path runs straight down (every import,
at module level, inside a function or under TYPE_CHECKING, is an edge)."""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[2] / "jaxlidar"

# each part of the package and its floor: a module may import its own part and the parts of a
# lower floor, never one of its own floor or above
FLOORS = {
    "validation": 0,
    "fp": 0,
    "io": 0,
    "checkpoint": 1,
    "reference": 0,
    "visibility": 2,
    "maps": 3,
    "env": 3,
    "optimum": 4,
    "learners": 4,
    "gain": 4,
    "sites": 5,
    "paper": 5,
    "registry": 6,
    "cli": 7,
    "wrappers": 7,
}


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def imports_of(path: Path, known: set[str]) -> set[str]:
    """The jaxlidar modules ``path`` imports (a ``from X import name`` of a submodule is that submodule)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.split(".")[0] == "jaxlidar"}
        elif (
            isinstance(node, ast.ImportFrom)
            and node.module
            and node.module.split(".")[0] == "jaxlidar"
            and not node.level
        ):
            subs = {f"{node.module}.{a.name}" for a in node.names} & known
            out |= subs or {node.module}
            if len(subs) < len(node.names):
                out.add(node.module)
    return out


def part(module: str) -> str:
    return module.split(".")[1] if module.count(".") else ""


def graph() -> dict[str, set[str]]:
    mods = modules()
    known = set(mods)
    edges = {}
    for name, path in mods.items():
        targets = imports_of(path, known)
        for t in list(targets):  # importing a module runs its packages' __init__ (unless it is inside them)
            pieces = t.split(".")
            for i in range(2, len(pieces)):
                parent = ".".join(pieces[:i])
                if not name.startswith(parent + ".") and name != parent:
                    targets.add(parent)
        edges[name] = {t for t in targets if t in known and t != name}
    return edges


def test_every_part_has_a_floor():
    parts = {part(m) for m in modules()} - {""}
    assert parts == set(FLOORS), (
        f"parts without a floor: {sorted(parts - set(FLOORS))}, floors of no part: {sorted(set(FLOORS) - parts)}"
    )


def test_the_import_graph_has_no_cycle():
    edges = graph()
    state, stack, cycles = {}, [], []

    def visit(m):
        state[m] = "open"
        stack.append(m)
        for t in sorted(edges[m]):
            if state.get(t) == "open":
                cycles.append(stack[stack.index(t) :] + [t])
            elif t not in state:
                visit(t)
        stack.pop()
        state[m] = "done"

    for m in sorted(edges):
        if m not in state:
            visit(m)
    assert not cycles, "import cycles: " + "; ".join(" -> ".join(c) for c in cycles)


def test_no_import_runs_up_or_across_a_floor():
    bad = []
    for m, targets in graph().items():
        for t in targets:
            a, b = part(m), part(t)
            if a and b and a != b and FLOORS[b] >= FLOORS[a]:
                bad.append(f"{m} -> {t}")
    assert not bad, "imports up or across: " + ", ".join(sorted(bad))


def test_the_package_root_imports_nothing_eagerly():
    tree = ast.parse((PACKAGE / "__init__.py").read_text())
    top = [n for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom))]
    assert not top, "jaxlidar/__init__.py imports at module level"


def test_the_graph_sees_a_forbidden_edge(tmp_path, monkeypatch):
    """The checks can fail: an env module that imports the optimiser is caught."""
    fake = tmp_path / "jaxlidar"
    (fake / "env").mkdir(parents=True)
    (fake / "optimum").mkdir()
    for f in ("__init__.py", "env/__init__.py", "optimum/__init__.py", "optimum/certified.py"):
        (fake / f).write_text("")
    (fake / "env" / "environment.py").write_text("from jaxlidar.optimum import certified\n")
    monkeypatch.setattr(__import__(__name__, fromlist=["PACKAGE"]), "PACKAGE", fake)
    edges = graph()
    assert edges["jaxlidar.env.environment"] == {"jaxlidar.optimum.certified", "jaxlidar.optimum"}
