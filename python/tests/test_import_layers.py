"""The package's layers point one way (issue 14): no import cycle between the modules of
python/quetzal, and nothing outside ``quetzal.cli`` imports ``quetzal.cli``.

The graph is read from the source with ``ast``, not by importing: every ``import`` and
``from ... import`` at any depth (inside functions too, where a cycle hides best, since Python
only trips on one that runs at import time), relative imports resolved, and
``importlib.import_module("quetzal....")`` with a literal name. An edge goes to the most specific
module named: ``from quetzal.calib import gyro`` is an edge to ``quetzal.calib.gyro``,
``from quetzal.calib import calibrate`` one to the package ``quetzal.calib``. Importing a
submodule also runs its package's ``__init__``; that implicit edge is left out, as import linters
do, or every package that re-exports its submodules would be a cycle by construction.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "quetzal"
sys.path.insert(0, str(PACKAGE.parents[1] / "tools"))
import call_graph  # noqa: E402


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _target(name: str, known: set[str]) -> str | None:
    """The longest prefix of the dotted ``name`` that is one of our modules (None: not ours)."""
    parts = name.split(".")
    for n in range(len(parts), 0, -1):
        candidate = ".".join(parts[:n])
        if candidate in known:
            return candidate
    return None


def imports_of(name: str, path: Path, known: set[str]) -> list[tuple[str, int]]:
    """(imported module, line) for every import of one of our modules in the file of ``name``."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base_parts = package.split(".")
                base_parts = base_parts[:len(base_parts) - (node.level - 1)]
                base = ".".join(base_parts + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            # ``from a import b``: b may be a submodule (then that is the edge) or a name in a.
            names = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in known else base for alias in node.names]
        elif (isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant)
              and isinstance(node.args[0].value, str)
              and (getattr(node.func, "attr", None) or getattr(node.func, "id", None)) == "import_module"):
            names = [node.args[0].value]
        for imported in names:
            target = _target(imported, known)
            if target is not None and target != name:
                found.append((target, node.lineno))
    return found


def import_graph() -> dict[str, dict[str, int]]:
    """{module: {imported module: first line}} over every module of python/quetzal."""
    mods = modules()
    known = set(mods)
    graph: dict[str, dict[str, int]] = {}
    for name, path in mods.items():
        edges: dict[str, int] = {}
        for target, line in imports_of(name, path, known):
            edges.setdefault(target, line)
        graph[name] = edges
    return graph


def components(graph: dict[str, dict[str, int]]) -> list[list[str]]:
    """The strongly connected components of more than one module, each sorted: the sets of modules
    that reach each other through imports (tools/call_graph.py's, which the firmware's check uses)."""
    return call_graph.cycles(graph)


def cycles(graph: dict[str, dict[str, int]]) -> list[list[str]]:
    """One shortest cycle (modules, the first repeated last) per component of :func:`components`."""
    return [_cycle_in(graph, set(c), c[0]) for c in components(graph)]


def _cycle_in(graph, component: set[str], start: str) -> list[str]:
    """A shortest path from ``start`` back to itself inside one strongly connected component."""
    previous = {start: None}
    frontier = [start]
    while frontier:
        following = []
        for node in frontier:
            for child in sorted(graph[node]):
                if child == start:
                    path = [node]
                    while previous[path[-1]] is not None:
                        path.append(previous[path[-1]])
                    return [start] + path[::-1][1:] + [start]
                if child in component and child not in previous:
                    previous[child] = node
                    following.append(child)
        frontier = following
    raise AssertionError(f"{start} is in no cycle")  # a component of two or more always has one


def _describe(graph, cycle: list[str]) -> str:
    return " -> ".join(f"{a} (line {graph[a][b]})" for a, b in zip(cycle, cycle[1:])) + f" -> {cycle[-1]}"


def test_the_graph_sees_the_package():
    graph = import_graph()
    assert "quetzal.cli" in graph and "quetzal.sim.runner" in graph
    # Imports inside functions count: the command modules import the packages only in run().
    assert any(t.startswith("quetzal.sim") for t in graph["quetzal.cli.sim"])


def test_the_cycle_finder_reports_a_cycle():
    graph = {"a": {"b": 1}, "b": {"c": 2}, "c": {"a": 3, "d": 4}, "d": {}}
    assert cycles(graph) == [["a", "b", "c", "a"]]
    assert cycles({"a": {"b": 1}, "b": {}}) == []


def test_no_import_cycles():
    graph = import_graph()
    report = [f"{len(c)} modules import each other: {', '.join(c)}\n"
              f"  e.g. {_describe(graph, _cycle_in(graph, set(c), c[0]))}" for c in components(graph)]
    assert not report, "import cycles in python/quetzal:\n" + "\n".join(report)


def test_nothing_outside_cli_imports_cli():
    graph = import_graph()
    wrong = [f"{src} imports {dst} (line {line})" for src, edges in sorted(graph.items())
             if src != "quetzal.cli" and not src.startswith("quetzal.cli.")
             for dst, line in edges.items() if dst == "quetzal.cli" or dst.startswith("quetzal.cli.")]
    assert not wrong, "the cli package is the top layer; these modules import it:\n" + "\n".join(wrong)


def test_every_subcommand_lives_in_cli():
    """One place for the subcommand registry: a module that adds a subcommand (a top-level
    ``register``) is in quetzal/cli/."""
    outside = []
    for name, path in modules().items():
        if name == "quetzal.cli" or name.startswith("quetzal.cli."):
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        if any(isinstance(n, ast.FunctionDef) and n.name == "register" for n in tree.body):
            outside.append(name)
    assert not outside, f"subcommand modules outside quetzal.cli: {outside}"


def test_the_registry_lists_every_command_module():
    """A command module that is not in COMMANDS (or the calibrate group's WHATS) would be dead code."""
    from quetzal.cli import COMMANDS, calibrate

    listed = {m.__name__ for m in (*COMMANDS, *calibrate.WHATS)}
    defined = {name for name, path in modules().items() if name.startswith("quetzal.cli.")
               and any(isinstance(n, ast.FunctionDef) and n.name == "register"
                       for n in ast.parse(path.read_text(encoding="utf-8")).body)}
    assert defined == listed
