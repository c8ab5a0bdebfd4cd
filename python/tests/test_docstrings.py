"""Every public function of the numerical packages documents its interface in numpydoc sections
(issue 14): "Parameters" when it takes arguments and "Returns" when it returns something, where
shapes and units are written. Public: the package's ``__all__``, or else the names without a
leading underscore defined in the module itself."""

from __future__ import annotations

import ast
import importlib
import inspect
import textwrap

import pytest

MODULES = ("quetzal.kinematics", "quetzal.attitude", "quetzal.sim", "quetzal.calib", "quetzal.link")


def public_functions():
    for name in MODULES:
        module = importlib.import_module(name)
        names = getattr(module, "__all__", None)
        if names is None:
            names = [n for n, v in vars(module).items()
                     if not n.startswith("_") and getattr(v, "__module__", None) == name]
        for attr in names:
            obj = getattr(module, attr)
            if inspect.isfunction(obj):
                yield f"{name}.{attr}", obj


def _returns_something(func) -> bool:
    annotation = inspect.signature(func).return_annotation
    if annotation is not inspect.Signature.empty:
        return annotation not in (None, "None", "NoReturn")
    tree = ast.parse(textwrap.dedent(inspect.getsource(func)))
    return any(isinstance(n, ast.Return) and n.value is not None or isinstance(n, (ast.Yield, ast.YieldFrom))
               for n in ast.walk(tree))


def _section(doc: str, title: str) -> bool:
    return f"\n{title}\n{'-' * len(title)}\n" in f"\n{doc}\n"


FUNCTIONS = dict(public_functions())


def test_the_list_is_not_empty():
    # A rename that empties an __all__ would otherwise pass every check below.
    assert {"quetzal.kinematics.dcm", "quetzal.attitude.estimate", "quetzal.sim.run", "quetzal.calib.calibrate",
            "quetzal.link.open_link"} <= set(FUNCTIONS)


@pytest.mark.parametrize("name", sorted(FUNCTIONS))
def test_public_function_has_numpydoc_sections(name):
    func = FUNCTIONS[name]
    doc = inspect.getdoc(func) or ""
    missing = []
    if inspect.signature(func).parameters and not _section(doc, "Parameters"):
        missing.append("Parameters")
    if _returns_something(func) and not _section(doc, "Returns"):
        missing.append("Returns")
    assert not missing, f"{name}: its docstring has no {' or '.join(missing)} section (numpydoc)"
