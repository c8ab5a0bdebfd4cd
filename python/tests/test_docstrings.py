"""Every public function of the numerical packages documents its interface in numpydoc sections
(issue 14): "Parameters" when it takes arguments, naming each of them, and "Returns" (or "Yields")
when it returns something, where shapes and units are written. Public: a name without a leading
underscore defined at the top of a module of the package itself (not imported), in every module
that ``pkgutil`` finds under it. The source is read with ``ast`` only, so nothing is run or loaded
but the packages' ``__init__`` (to find their paths).

The same holds for the methods of the public classes defined at the top of those modules: every
method written in the class body whose name has no leading underscore (static and class methods
included; a dataclass's generated methods are not in the source, so not checked), and ``__init__``
when it takes arguments besides ``self``, whose Parameters section may be either in its own
docstring or in the class's (both are numpydoc). Other dunders (``__call__``, ``__enter__``,
``__exit__``, ``__len__``, ``__str__``, ``__post_init__``) are not checked. A property must have a
Returns section, whatever its body; property setters and deleters are not checked (the property's
docstring documents the attribute)."""

from __future__ import annotations

import ast
import importlib
import pkgutil
import re
from pathlib import Path

import pytest

PACKAGES = ("quetzal.kinematics", "quetzal.attitude", "quetzal.sim", "quetzal.calib", "quetzal.link")


def modules():
    """(dotted name, source path) of every module of PACKAGES, command-line modules left out."""
    for name in PACKAGES:
        spec = importlib.util.find_spec(name)
        yield name, Path(spec.origin)
        if spec.submodule_search_locations is None:
            continue
        for info in pkgutil.walk_packages(spec.submodule_search_locations, prefix=f"{name}."):
            if "cli" in info.name.split(".")[-1]:
                continue
            sub = importlib.util.find_spec(info.name)
            yield info.name, Path(sub.origin)


def public_functions():
    for module, path in modules():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node in tree.body:
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and not node.name.startswith("_"):
                yield f"{module}.{node.name}", node


def _decorator_names(func) -> set[str]:
    """The last dotted part of each decorator: ``property``, ``setter``, ``classmethod``..."""
    names = set()
    for deco in func.decorator_list:
        target = deco.func if isinstance(deco, ast.Call) else deco
        if isinstance(target, ast.Attribute):
            names.add(target.attr)
        elif isinstance(target, ast.Name):
            names.add(target.id)
    return names


def _checked_methods(tree: ast.Module):
    """(class node, method node) of the methods checked in the public classes at the top of ``tree``."""
    for cls in tree.body:
        if not isinstance(cls, ast.ClassDef) or cls.name.startswith("_"):
            continue
        for node in cls.body:
            if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            if _decorator_names(node) & {"setter", "deleter"}:
                continue
            if node.name == "__init__":
                if not _arguments(node):
                    continue
            elif node.name.startswith("_"):
                continue
            yield cls, node


def public_methods():
    """(dotted name, (class node, method node)) of the checked methods of every public class."""
    for module, path in modules():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for cls, node in _checked_methods(tree):
            yield f"{module}.{cls.name}.{node.name}", (cls, node)


def _own_nodes(func: ast.AST):
    """The nodes of ``func``'s body, not descending into nested functions, lambdas or classes."""
    stack = list(func.body)
    while stack:
        node = stack.pop()
        yield node
        if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda, ast.ClassDef)):
            stack.extend(ast.iter_child_nodes(node))


def _yields(func) -> bool:
    return any(isinstance(n, (ast.Yield, ast.YieldFrom)) for n in _own_nodes(func))


def _returns_something(func) -> bool:
    return any(isinstance(n, ast.Return) and n.value is not None
               and not (isinstance(n.value, ast.Constant) and n.value.value is None)
               for n in _own_nodes(func))


def _arguments(func) -> list[str]:
    a = func.args
    names = [x.arg for x in (*a.posonlyargs, *a.args, *a.kwonlyargs)]
    if a.vararg:
        names.append(a.vararg.arg)
    if a.kwarg:
        names.append(a.kwarg.arg)
    return [n for n in names if n not in ("self", "cls")]


def _section(doc: str, title: str) -> str | None:
    """The body of numpydoc section ``title`` of ``doc``, or None when there is none."""
    lines = doc.splitlines()
    for i in range(len(lines) - 1):
        if lines[i].strip() == title and lines[i + 1].strip() == "-" * len(title):
            body = []
            for j in range(i + 2, len(lines)):
                if j + 1 < len(lines) and lines[j].strip() and re.fullmatch(r"-{3,}", lines[j + 1].strip()):
                    break
                body.append(lines[j])
            return "\n".join(body)
    return None


def _documented_names(section: str) -> set[str]:
    """Names of the entries of a Parameters section: its unindented lines, before any " : "."""
    names = set()
    for line in section.splitlines():
        if line.strip() and not line[0].isspace():
            for name in line.split(" : ")[0].split(","):
                names.add(name.strip().lstrip("*"))
    return names


FUNCTIONS = dict(public_functions())
METHODS = dict(public_methods())


def test_the_list_is_not_empty():
    # A rename or a broken walk would otherwise pass every check below.
    assert {"quetzal.kinematics.dcm", "quetzal.attitude.estimate", "quetzal.sim.runner.run",
            "quetzal.calib.gyro.calibrate", "quetzal.link.open_link", "quetzal.calib.noise_allan.allan_deviation",
            "quetzal.link.commands.motor_test", "quetzal.sim.schema.section"} <= set(FUNCTIONS)
    assert len(FUNCTIONS) > 150


def test_command_line_modules_are_not_walked():
    assert not [name for name in FUNCTIONS if ".cli" in name]


def _problems(func, doc: str, params_doc: str | None = None) -> list[str]:
    """What ``func``'s docstring ``doc`` lacks; its Parameters may come from ``params_doc`` instead."""
    problems = []
    arguments = _arguments(func)
    if arguments:
        params = _section(doc, "Parameters")
        if params is None and params_doc is not None:
            params = _section(params_doc, "Parameters")
        if params is None:
            problems.append("no Parameters section")
        else:
            undocumented = [a for a in arguments if a not in _documented_names(params)]
            if undocumented:
                problems.append(f"Parameters does not name {', '.join(undocumented)}")
    if _yields(func):
        if _section(doc, "Yields") is None and _section(doc, "Returns") is None:
            problems.append("no Yields section")
    elif (_returns_something(func) or "property" in _decorator_names(func)) and _section(doc, "Returns") is None:
        problems.append("no Returns section")
    return problems


@pytest.mark.parametrize("name", sorted(FUNCTIONS))
def test_public_function_has_numpydoc_sections(name):
    func = FUNCTIONS[name]
    problems = _problems(func, ast.get_docstring(func) or "")
    assert not problems, f"{name}: its docstring has {'; '.join(problems)} (numpydoc)"


def test_the_method_list_is_not_empty():
    assert {"quetzal.link.connection.Link.send", "quetzal.link.connection.Link.__init__",
            "quetzal.link.params.ParamClient.get", "quetzal.sim.log.Log.load", "quetzal.sim.budget.Cost.steps",
            "quetzal.calib.params.Chain.counts_to_reading"} <= set(METHODS)
    assert len(METHODS) > 40
    assert not [name for name in METHODS if name.split(".")[-1].startswith("_") and not name.endswith(".__init__")]


def _method_problems(cls, func) -> list[str]:
    params_doc = (ast.get_docstring(cls) or "") if func.name == "__init__" else None
    return _problems(func, ast.get_docstring(func) or "", params_doc)


def test_the_method_rules():
    # The checker itself, on a made-up module: which methods it takes and what it asks of them.
    tree = ast.parse('''
class A:
    """Parameters
    ----------
    x : int
        A number.
    """
    def __init__(self, x): pass
    def __enter__(self): return self
    def _private(self): return 1
    @property
    def bare(self): pass
    @bare.setter
    def bare(self, value): pass
    def value(self, n): return n
class B:
    def __init__(self): pass
    def __init_subclass__(cls, y): pass
class _C:
    def f(self, z): return z
''')
    found = {f"{cls.name}.{func.name}": _method_problems(cls, func) for cls, func in _checked_methods(tree)}
    assert found == {"A.__init__": [], "A.bare": ["no Returns section"],
                     "A.value": ["no Parameters section", "no Returns section"]}


@pytest.mark.parametrize("name", sorted(METHODS))
def test_public_method_has_numpydoc_sections(name):
    problems = _method_problems(*METHODS[name])
    assert not problems, f"{name}: its docstring has {'; '.join(problems)} (numpydoc)"
