"""The package's layers: every import points down (or within its own package), so no
circle runs between packages. The layer order is written once, here."""

import ast
from pathlib import Path

import pytest

import fismc

PACKAGE = Path(fismc.__file__).parent
#: Lowest first: a package may import its own modules and those of the packages before it.
LAYERS = ("model", "native", "_files", "manipulator", "blocks", "systems", "analysis",
          "reproduction", "studies", "fmu", "web", "cli")  # fmt: skip


def _package(path):
    """The layer a module of fismc belongs to (``fismc/systems/x.py`` -> "systems",
    ``fismc/_files.py`` -> "_files")."""
    parts = path.relative_to(PACKAGE).with_suffix("").parts
    return parts[0]


def _imported(path):
    """The fismc packages a module imports, at its top or inside functions, with lines."""
    tree = ast.parse(path.read_text(), filename=str(path))
    here = [fismc.__name__, *path.relative_to(PACKAGE).with_suffix("").parts]
    if here[-1] == "__init__":
        here = here[:-1]
    else:
        here = here[:-1]  # the package the module is in
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[: len(here) - node.level + 1]
                name = ".".join(base + ([node.module] if node.module else []))
                targets = [name] if node.module else [f"{name}.{a.name}" for a in node.names]
            else:
                targets = [node.module or ""]
        elif isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        else:
            continue
        for target in targets:
            parts = target.split(".")
            if parts[0] == "fismc" and len(parts) > 1:
                found.append((parts[1], node.lineno))
    return found


MODULES = sorted(p for p in PACKAGE.rglob("*.py") if _package(p) in LAYERS)


def test_the_layers_name_every_package_of_fismc():
    packages = {_package(p) for p in PACKAGE.rglob("*.py") if p.parent != PACKAGE}
    assert packages <= set(LAYERS), packages - set(LAYERS)


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_every_import_points_down(path):
    own = LAYERS.index(_package(path))
    upward = [f"line {line}: {target}" for target, line in _imported(path)
              if target in LAYERS and LAYERS.index(target) > own]  # fmt: skip
    assert not upward, f"{path.relative_to(PACKAGE)} imports from a higher layer: {upward}"


def test_the_check_sees_an_upward_import_inside_a_function(tmp_path, monkeypatch):
    """The test itself: a lazy import of the FMU package from the simulator, the circle
    this replaced (systems/hybrid.py -> fmu/block.py -> fmu/cosim.py -> systems), is
    found."""
    module = PACKAGE / "systems" / "demo_circle.py"
    source = "def f():\n    from ..fmu.block import FmuEvents\n    return FmuEvents\n"
    monkeypatch.setattr(Path, "read_text", lambda self, *a, **k: source)
    assert _imported(module) == [("fmu", 2)]


#: A module past this many lines says in its docstring why it is not split.
LONG = 420


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_a_long_module_says_why_it_stays_whole(path):
    text = path.read_text()
    if text.count("\n") <= LONG:
        return
    doc = ast.get_docstring(ast.parse(text)) or ""
    assert "lines" in doc and ("stays whole" in doc or "entry point" in doc), (
        f"{path.relative_to(PACKAGE)} has {text.count(chr(10))} lines: split it or say why not "
        "in its docstring")  # fmt: skip
