"""The import graph: the layers of docs/architecture.md, read from the code itself.

Every import between pbi's packages must go down the layers (:data:`LAYERS`), no module may
take part in an import cycle, nothing above the robot interface may import the simulator
(:mod:`pbi.world`), and imports inside functions are kept for optional dependencies.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "pbi"

#: package -> the packages it may import directly (each may also use what those may use).
LAYERS: dict[str, tuple[str, ...]] = {
    "errors": (),
    "files": ("errors",),
    "data": ("errors",),
    "progress": (),
    "robot": ("errors", "files"),
    "world": ("robot", "data"),
    "symbols": ("robot",),
    "belief": ("robot",),
    "perception": ("robot",),
    "control": ("belief",),
    "motion": ("control",),
    "grasp": ("motion",),
    "reasoning": ("symbols",),
    "learning": ("reasoning",),
    "agent": ("grasp", "perception", "learning"),
    "report": ("agent", "data"),
    "sim": ("agent", "world", "report"),
    "bench": ("sim", "progress"),
    "demo": ("sim",),
    "cli": ("bench", "demo"),
}
#: packages above the robot interface: they see the world only through it
ABOVE_THE_INTERFACE = ("symbols", "belief", "perception", "control", "motion", "grasp",
                       "reasoning", "learning", "agent")
#: third-party packages that are optional extras, imported only where they are used
OPTIONAL = ("robotic", "ray")


def _modules() -> dict[str, Path]:
    out = {}
    for path in ROOT.rglob("*.py"):
        rel = path.relative_to(ROOT.parent).with_suffix("")
        name = ".".join(rel.parts)
        out[name.removesuffix(".__init__")] = path
    return out


MODULES = _modules()


def _resolve(name: str) -> str | None:
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def _imports(module: str) -> list[tuple[str, bool, int]]:
    """(imported name, inside a function, line) for every import in ``module``."""
    path = MODULES[module]
    tree = ast.parse(path.read_text())
    out: list[tuple[str, bool, int]] = []

    def visit(node: ast.AST, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.Import):
                out.extend((a.name, in_function, child.lineno) for a in child.names)
            elif isinstance(child, ast.ImportFrom):
                base = child.module or ""
                if child.level:
                    pkg = module if path.name == "__init__.py" else module.rpartition(".")[0]
                    for _ in range(child.level - 1):
                        pkg = pkg.rpartition(".")[0]
                    base = f"{pkg}.{base}" if base else pkg
                out.extend((f"{base}.{a.name}", in_function, child.lineno)
                           for a in child.names)
            else:
                visit(child, in_function or isinstance(child, (ast.FunctionDef,
                                                              ast.AsyncFunctionDef)))

    visit(tree, False)
    return out


def _edges() -> dict[str, set[str]]:
    edges: dict[str, set[str]] = {m: set() for m in MODULES}
    for m in MODULES:
        for name, _, _ in _imports(m):
            target = _resolve(name) if name.startswith("pbi") else None
            if target and target != m:
                edges[m].add(target)
    return edges


def _package(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "pbi"


def _reachable(package: str) -> set[str]:
    seen: set[str] = set()
    todo = list(LAYERS[package])
    while todo:
        p = todo.pop()
        if p not in seen:
            seen.add(p)
            todo += LAYERS[p]
    return seen


def test_every_package_has_a_layer():
    packages = {_package(m) for m in MODULES} - {"pbi"}
    assert packages <= set(LAYERS), f"packages without a layer: {packages - set(LAYERS)}"


def test_imports_go_down_the_layers():
    wrong = []
    for m, targets in _edges().items():
        pm = _package(m)
        for t in targets:
            pt = _package(t)
            if pm == pt or pt == "pbi" or pm == "pbi":
                continue
            if pt not in _reachable(pm):
                wrong.append(f"{m} -> {t}")
    assert not wrong, "imports that run back up the layers:\n" + "\n".join(sorted(wrong))


def test_nothing_above_the_robot_interface_imports_the_simulator():
    wrong = [f"{m} -> {t}" for m, targets in _edges().items() for t in targets
             if _package(m) in ABOVE_THE_INTERFACE and _package(t) == "world"]
    assert not wrong, "\n".join(sorted(wrong))


def test_no_import_cycles():
    edges = _edges()
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    cycles: list[list[str]] = []

    def strongconnect(v: str) -> None:  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in edges[v]:
            if w not in index:
                strongconnect(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            strongconnect(v)
    assert not cycles, f"import cycles: {cycles}"


@pytest.mark.parametrize("module", sorted(MODULES))
def test_imports_inside_functions_only_for_optional_dependencies(module):
    inner = [(name, line) for name, in_function, line in _imports(module)
             if in_function and name.split(".")[0] not in OPTIONAL]
    assert not inner, f"{MODULES[module]}: imports inside functions: {inner}"


def test_docs_architecture_names_every_module():
    """docs/architecture.md is drawn from the code: its table names every module of pbi."""
    page = (ROOT.parent / "docs" / "architecture.md").read_text()
    rows = {line.split("|")[1].strip().strip("`"): line for line in page.splitlines()
            if line.startswith("| `pbi")}
    missing = []
    for path in sorted(ROOT.rglob("*.py")):
        rel = path.relative_to(ROOT)
        if rel.name == "__init__.py" and len(rel.parts) > 1:
            continue
        package = "pbi" if len(rel.parts) == 1 else f"pbi.{rel.parts[0]}"
        inner = "/".join(rel.parts[1:]) if len(rel.parts) > 1 else rel.name
        row = rows.get(package, "")
        if f"`{rel.name}`" not in row and f"`{inner}`" not in row and rel.name != "__init__.py":
            missing.append(str(rel))
    packages = {f"pbi.{p}" for p in LAYERS if (ROOT / p).is_dir()} | {"pbi"}
    assert set(rows) >= packages, f"packages without a row: {sorted(packages - set(rows))}"
    assert not missing, f"modules docs/architecture.md does not name: {missing}"
