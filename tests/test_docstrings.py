"""Every public callable documents every parameter, numpydoc style (as python-control checks),
and shows itself in an example.

A public callable is one listed in the ``__all__`` of a fismc package or module;
its docstring needs a ``Parameters`` section naming each parameter of its
signature (``*args`` and ``**kwargs`` by their own names); a dataclass may
document its fields as ``Attributes`` instead. Every one needs an ``Examples``
section, which the doctests run.
"""

import importlib
import inspect
import re

import pytest

PACKAGES = [
    "fismc.blocks",
    "fismc.systems",
    "fismc.analysis",
    "fismc.reproduction.claims",
    "fismc.reproduction.animation",
    "fismc._files",
    "fismc.reproduction.report",
    "fismc.reproduction.runs",
    "fismc.manipulator",
    "fismc.fmu",
]


def public_callables():
    seen = {}
    for name in PACKAGES:
        module = importlib.import_module(name)
        for attr in getattr(module, "__all__", ()):
            obj = getattr(module, attr)
            if inspect.isfunction(obj) or inspect.isclass(obj):
                seen.setdefault(f"{obj.__module__}.{obj.__qualname__}", obj)
    return sorted(seen.items())


def documented(doc):
    """Parameter names of a numpydoc ``Parameters`` section."""
    match = re.search(r"Parameters\n\s*-+\n(.*?)(?:\n\s*\n\s*[A-Z][a-z]+\n\s*-+\n|\Z)", doc, re.S)
    if not match:
        return set()
    names = set()
    for line in match.group(1).splitlines():
        if line.strip() and not line[0].isspace():  # "name : type", "a, b : type" or "**kw"
            names |= {n.strip().lstrip("*") for n in line.split(":")[0].split(",")}
    return names


def signature_names(obj):
    if inspect.isclass(obj) and not obj.__init__.__qualname__.startswith(obj.__name__):
        return []  # an inherited constructor (exceptions, python-control's classes)
    target = obj.__init__ if inspect.isclass(obj) else obj
    try:
        params = inspect.signature(target).parameters
    except (TypeError, ValueError):
        return []
    return [n for n in params if n not in ("self", "cls")]


CALLABLES = public_callables()


@pytest.mark.parametrize(("name", "obj"), CALLABLES, ids=[n for n, _ in CALLABLES])
def test_every_public_parameter_is_documented(name, obj):
    if inspect.isclass(obj) and obj.__init__ is object.__init__:
        return
    doc = inspect.getdoc(obj) or ""
    assert doc, f"{name} has no docstring"
    wanted = signature_names(obj)
    if inspect.isclass(obj) and "Attributes" in doc and not documented(doc):
        return  # a dataclass documents its fields as Attributes
    missing = [n for n in wanted if n not in documented(doc)]
    assert not missing, f"{name}: undocumented parameters {missing}"


@pytest.mark.parametrize(("name", "obj"), CALLABLES, ids=[n for n, _ in CALLABLES])
def test_every_public_callable_has_an_example(name, obj):
    doc = inspect.getdoc(obj) or ""
    section = re.search(r"^Examples\n-+\n", doc, re.M)
    assert section and ">>> " in doc[section.end() :], f"{name} has no Examples section"


def test_importing_the_package_or_writing_a_study_leaves_the_matplotlib_backend_alone():
    import subprocess
    import sys

    code = ("import matplotlib, tempfile; matplotlib.use('svg'); import fismc, fismc.analysis, "
            "fismc.systems, fismc.fmu, fismc.reproduction; from fismc.studies import montecarlo, "
            "write_study; "
            "write_study(montecarlo(2, horizon=1.0), tempfile.mkdtemp(), ['fismc']); "
            "print(matplotlib.get_backend())")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "svg"  # a notebook keeps its inline backend
