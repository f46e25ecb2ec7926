"""The Python packages are layers, as the C++ libraries are (ctest layering.*): a module imports
only from its own package or from packages below it, and no modules import each other in a
circle. Imports inside functions (lazy ones, kept out of `--help`) count as much as any other.

    geometry ← runtime ← path ← sim ← segmentation ← planning ← exam ← bench ← study ← cli

runtime: processes, the LCM client, the command phases every workflow uses, lapse recovery,
arguments; sim: the simulated world, the oracle path and every ground truth; bench: every
benchmark; study: benchmarks as Ray studies of tasks, on top. robdvt._core (C++) and robdvt_lcm (generated) sit below them all."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).parents[2] / "python" / "robdvt"
LAYERS = ("geometry", "runtime", "path", "sim", "segmentation", "planning", "exam", "bench",
          "study", "cli")
BELOW_ALL = ("_core", "__init__")


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules() -> dict[str, Path]:
    return {module_name(path): path for path in sorted(PACKAGE.rglob("*.py"))}


def imports_of(path: Path, known: set[str]) -> set[str]:
    """The robdvt modules `path` imports, anywhere in it (`from robdvt.x import y` counts as
    robdvt.x.y when that is a module)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
            found.update(f"{node.module}.{alias.name}" for alias in node.names)
    return {name for name in found if name in known}


def layer_of(module: str) -> tuple[int, str]:
    """(layer index, package) of a robdvt module; robdvt and robdvt._core are below everything."""
    parts = module.split(".")
    top = parts[1] if len(parts) > 1 else "__init__"
    if top in BELOW_ALL:
        return -1, top
    assert top in LAYERS, f"{module}: package '{top}' is in no layer: add it to LAYERS"
    return LAYERS.index(top), top


def import_graph() -> dict[str, set[str]]:
    known = set(modules())
    return {name: imports_of(path, known) - {name} for name, path in modules().items()}


def back_arrows(graph: dict[str, set[str]]) -> list[str]:
    arrows = []
    for source, targets in graph.items():
        source_layer, source_package = layer_of(source)
        for target in targets:
            target_layer, target_package = layer_of(target)
            if target_layer > source_layer:
                arrows.append(f"{source} ({source_package}) imports {target} ({target_package}), "
                              "a higher layer")
    return sorted(arrows)


def circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every strongly connected set of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for target in graph.get(node, ()):
            if target not in index:
                visit(target)
                low[node] = min(low[node], low[target])
            elif target in on_stack:
                low[node] = min(low[node], index[target])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def test_no_module_imports_from_a_higher_layer():
    assert back_arrows(import_graph()) == []


def test_no_modules_import_each_other_in_a_circle():
    assert circles(import_graph()) == []


def test_the_checks_find_a_back_arrow_and_a_circle():
    graph = {"robdvt.runtime.phases": {"robdvt.exam.exam"},
             "robdvt.exam.exam": {"robdvt.runtime.phases"},
             "robdvt.sim.oracle": {"robdvt.path.fit"}, "robdvt.path.fit": set()}
    arrow = "robdvt.runtime.phases (runtime) imports robdvt.exam.exam (exam), a higher layer"
    assert back_arrows(graph) == [arrow]
    assert circles(graph) == [["robdvt.exam.exam", "robdvt.runtime.phases"]]
