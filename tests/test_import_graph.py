"""No import cycles among the project's modules, counting imports inside functions (lazy ones) too, and
``from package import module`` as an import of the package's face (its __init__) as well as of the module;
``if TYPE_CHECKING:`` imports are type hints only and do not count."""

from __future__ import annotations

import ast
import functools
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("controllers", "sumo_vring")


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skip.update(id(n) for child in node.body for n in ast.walk(child))
    return skip


def imports_of(path: Path, modules: set[str]) -> set[str]:
    """Project modules imported anywhere in ``path`` (a package import counts as its __init__)."""
    tree = ast.parse(path.read_text())
    skip = _type_checking_nodes(tree)
    me = module_name(path)
    package = me if path.name == "__init__.py" else me.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1] + ([base] if base else []))
            names = [f"{base}.{a.name}" for a in node.names]
            # ``from pkg import sub`` runs pkg/__init__ (the package's face) too, and that face imports its
            # modules: from inside the package it is a cycle through the face, so it counts as an edge to it
            names.append(base)
        for name in names:
            while name and name not in modules:
                name = name.rpartition(".")[0]
            if name and name != me:
                out.add(name)
    return out


@functools.lru_cache(maxsize=1)
def graph() -> dict[str, set[str]]:
    """module -> the project modules it imports (computed once per session: the tree does not change)."""
    files = [p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")]
    modules = {module_name(p) for p in files}
    return {module_name(p): imports_of(p, modules) for p in files}


def find_cycle(g: dict[str, set[str]]) -> list[str]:
    """One cycle as a list of modules (empty if none), by depth-first search."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> list[str]:
        state[m] = 1
        stack.append(m)
        for dep in sorted(g.get(m, ())):
            if state.get(dep) == 1:
                return stack[stack.index(dep):] + [dep]
            if dep not in state:
                found = visit(dep)
                if found:
                    return found
        stack.pop()
        state[m] = 2
        return []

    for m in sorted(g):
        if m not in state:
            found = visit(m)
            if found:
                return found
    return []


def test_the_walker_sees_lazy_imports_and_cycles():
    g = {"a": {"b"}, "b": {"c"}, "c": {"a"}}
    assert find_cycle(g) == ["a", "b", "c", "a"]
    assert "sumo_vring.engines.sumo" in graph()["sumo_vring.loop"]   # imported inside simulate()


def test_the_walker_sees_imports_through_a_package_face():
    # from sumo_vring.scenario import load_scenario in cli.py: the face sumo_vring.scenario, not only its module
    assert "sumo_vring.scenario" in graph()["sumo_vring.cli"]
    tree = {"p": {"p.a"}, "p.a": {"p.b"}, "p.b": {"p"}}   # p.b doing `from p import c`: p's face imports p.a
    assert find_cycle(tree) == ["p", "p.a", "p.b", "p"]


def test_no_import_cycles():
    cycle = find_cycle(graph())
    assert not cycle, " -> ".join(cycle)


def test_controllers_import_nothing_of_the_simulation():
    g = graph()
    for module, deps in g.items():
        if module.startswith("controllers"):
            assert not any(d.startswith("sumo_vring") for d in deps), (module, deps)
