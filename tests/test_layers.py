"""The import graph: no cycles, and every import points down a layer (README, "Architecture").

The graph is read from the source with :mod:`ast`, every ``import`` counted wherever it stands
(a lazy import inside a function is still a dependency), so the test needs nothing installed.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("planner", "tracker", "firmware_model", "hil")

#: Bottom to top. A module may import its own package and any package of a lower layer; two
#: packages of one layer are independent of each other.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("hil.errors",),
    ("hil.checks", "hil.angles", "hil.processes"),
    ("hil.registry",),
    ("hil.can",),
    ("planner",),
    ("tracker", "firmware_model"),
    ("hil.world",),
    ("hil.ecus",),
    ("hil.scenario",),
    ("hil.report",),
    ("hil.view",),
    ("hil.sim",),
    ("hil.logs", "hil.sweep"),
    ("hil.export",),
    ("hil.cli",),
    ("hil.__main__",),
)


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def source_modules() -> dict[str, Path]:
    return {
        module_name(path): path for package in PACKAGES for path in (ROOT / package).rglob("*.py")
    }


def imports(path: Path, modules: dict[str, Path]) -> set[str]:
    """Every module ``path`` imports, ours and others' (``from a.b import c`` counts ``a.b.c``
    when that is a module of ours, else ``a.b``)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = (f"{node.module}.{alias.name}" for alias in node.names)
            found.update(n if n in modules else node.module for n in names)
    return found


def ours(targets: set[str]) -> set[str]:
    return {t for t in targets if t.split(".")[0] in PACKAGES}


def layer_of(module: str) -> tuple[int, str]:
    """The layer index and the layer unit (package) ``module`` belongs to."""
    best = None
    for index, units in enumerate(LAYERS):
        for unit in units:
            if (module == unit or module.startswith(unit + ".")) and (
                best is None or len(unit) > len(best[1])
            ):
                best = (index, unit)
    if best is None:
        raise AssertionError(f"{module} is in no layer of LAYERS")
    return best


def upward_imports(graph: dict[str, set[str]]) -> list[str]:
    """Edges that point up a layer, or across to another package of the same layer."""
    wrong = []
    for module, targets in sorted(graph.items()):
        if module == "hil":  # the root package itself, which imports nothing
            continue
        level, unit = layer_of(module)
        for target in sorted(ours(targets)):
            target_level, target_unit = layer_of(target)
            if target_unit != unit and target_level >= level:
                wrong.append(f"{module} -> {target}")
    return wrong


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of ``graph`` (its modules in order, the first repeated), or None."""
    state: dict[str, int] = {}  # 1 = on the current path, 2 = done
    path: list[str] = []

    def visit(module: str) -> list[str] | None:
        state[module] = 1
        path.append(module)
        for target in sorted(ours(graph.get(module, set()))):
            if state.get(target) == 1:
                return [*path[path.index(target) :], target]
            if target not in state and (cycle := visit(target)):
                return cycle
        path.pop()
        state[module] = 2
        return None

    for module in sorted(graph):
        if module not in state and (cycle := visit(module)):
            return cycle
    return None


MODULES = source_modules()
GRAPH = {name: imports(path, MODULES) for name, path in MODULES.items()}


def test_every_module_has_a_layer():
    for module in GRAPH:
        if module != "hil":
            layer_of(module)


def test_imports_point_down_a_layer():
    wrong = upward_imports(GRAPH)
    assert not wrong, "imports that point up or across a layer:\n" + "\n".join(wrong)


def test_the_import_graph_has_no_cycle():
    cycle = find_cycle(GRAPH)
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_the_domain_packages_and_the_world_import_no_can():
    for module, targets in GRAPH.items():
        if module != "hil" and layer_of(module)[1] in (
            "planner",
            "tracker",
            "firmware_model",
            "hil.world",
        ):
            can = {t for t in targets if t.split(".")[0] in ("can", "cantools") or
                   t.startswith("hil.can")}  # fmt: skip
            assert not can, f"{module} imports {sorted(can)}"


def test_the_root_package_imports_nothing():
    assert GRAPH["hil"] == set()


def test_the_checks_find_an_upward_import_and_a_cycle():
    graph = {
        "hil.can.codec": {"hil.errors", "hil.sim.run"},  # up: can -> sim
        "hil.sim.run": {"hil.can.codec"},
        "hil.errors": set(),
    }
    assert upward_imports(graph) == ["hil.can.codec -> hil.sim.run"]
    assert find_cycle(graph) == ["hil.can.codec", "hil.sim.run", "hil.can.codec"]
    assert find_cycle({"hil.sim.run": {"hil.can.codec"}, "hil.can.codec": set()}) is None
    assert upward_imports({"tracker.ekf": {"firmware_model.pid"}}) == [
        "tracker.ekf -> firmware_model.pid"
    ]


def test_test_modules_share_helpers_through_helpers_not_each_other():
    tests = Path(__file__).resolve().parent
    for path in sorted(tests.glob("*.py")):
        modules = imports(path, {})
        assert not {m for m in modules if m.startswith(("test_", "conftest"))}, path.name
