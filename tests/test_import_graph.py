"""No import cycles among the project's modules, and no module importing one of a higher layer (docs/README.md,
"Code layout"), counting imports inside functions (lazy ones) too, and ``from package import module`` as an
import of the package's face (its __init__) as well as of the module; ``if TYPE_CHECKING:`` imports are type
hints only and do not count."""

from __future__ import annotations

import ast
import functools
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("controllers", "sumo_vring")
#: the layers, lowest first: a module may import its own package and the layers below it; the packages of one
#: layer are independent of each other. Any other module of sumo_vring (``sumo_vring.cli``, ``.sweep``,
#: ``.study``, ``.compare``, ...: the commands) is in the top layer.
LAYERS = (
    ("controllers",),                                  # the pure laws
    ("sumo_vring.core",),                              # errors, exit codes, interrupts, output safety
    ("sumo_vring.model",),                             # delay lines, chains, V2X, replay, energy, networks
    ("sumo_vring.scenario",),                          # the scenario door, frozen parameters, validation
    ("sumo_vring.engines", "sumo_vring.analysis"),     # moving the vehicles | the offline analysis
    ("sumo_vring.io",),                                # export, CSV text, figures of a run
    ("sumo_vring.open",),                              # open mode: a user's SUMO scenario
)
FACE = "sumo_vring"   # the package face imports only the start-up guard (core) and belongs to core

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
    assert "sumo_vring.engines.sumo" in graph()["sumo_vring.engines.single"]   # imported inside simulate()


def test_the_walker_sees_imports_through_a_package_face():
    # from sumo_vring.scenario import load_scenario in cli.py: the face sumo_vring.scenario, not only its module
    assert "sumo_vring.scenario" in graph()["sumo_vring.cli"]
    tree = {"p": {"p.a"}, "p.a": {"p.b"}, "p.b": {"p"}}   # p.b doing `from p import c`: p's face imports p.a
    assert find_cycle(tree) == ["p", "p.a", "p.b", "p"]


def test_no_import_cycles():
    cycle = find_cycle(graph())
    assert not cycle, " -> ".join(cycle)


def layer_of(module: str) -> tuple[int, str]:
    """(layer index, the layer package holding ``module``); commands are the top layer."""
    if module == FACE:
        return 1, "sumo_vring.core"
    for i, packages in enumerate(LAYERS):
        for pkg in packages:
            if module == pkg or module.startswith(pkg + "."):
                return i, pkg
    return len(LAYERS), module.split(".")[1] if module.count(".") else module


def layer_violations(g: dict[str, set[str]]) -> list[str]:
    out = []
    for module, deps in sorted(g.items()):
        level, pkg = layer_of(module)
        for dep in sorted(deps):
            dep_level, dep_pkg = layer_of(dep)
            sibling = dep_level == level < len(LAYERS) and dep_pkg != pkg and dep != FACE
            if dep_level > level or sibling:
                out.append(f"{module} (layer {level}) imports {dep} (layer {dep_level})")
    return out


def test_the_layer_check_sees_upward_and_sibling_imports():
    assert layer_of("sumo_vring.model.chain") == (2, "sumo_vring.model")
    assert layer_of("sumo_vring.sweep.grid")[0] == len(LAYERS)
    assert layer_violations({"sumo_vring.model.chain": {"sumo_vring.engines.step"}})
    assert layer_violations({"sumo_vring.analysis.roots": {"sumo_vring.engines.step"}})   # siblings
    assert not layer_violations({"sumo_vring.engines.step": {"sumo_vring.model.chain", "sumo_vring"}})


def test_no_module_imports_a_higher_layer():
    bad = layer_violations(graph())
    assert not bad, "\n".join(bad)


def test_controllers_import_nothing_of_the_simulation():
    g = graph()
    for module, deps in g.items():
        if module.startswith("controllers"):
            assert not any(d.startswith("sumo_vring") for d in deps), (module, deps)
