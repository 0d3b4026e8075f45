"""What the documentation generates from the code when it builds (``docs/conf.py``): the
API reference from every module's ``__all__``, the table of every block's signals and
parameters, and the gallery's copies of the notebooks of ``examples/``."""

import importlib
import inspect
import pkgutil
import shutil
from pathlib import Path

from sphinx.pycode import ModuleAnalyzer

import fismc

ROOT = Path(__file__).resolve().parents[1]


def private(name):
    """Whether a module is fismc's inside (a part of its name starts with ``_``): not in
    the API reference."""
    return any(part.startswith("_") for part in name.split("."))


def public_modules():
    """Every public module of fismc with an ``__all__``, by name."""
    names = ["fismc"] + [m.name for m in pkgutil.walk_packages(fismc.__path__, "fismc.")]
    modules = {name: importlib.import_module(name) for name in sorted(names) if not private(name)}
    return {name: m for name, m in modules.items() if hasattr(m, "__all__")}


def homes(modules):
    """``{(name, id): module name}``: where each public object is documented, the module
    that defines it (a function's or class's ``__module__``) if that one lists it, else the
    deepest module that does. An object's key is its name and identity (a small int is
    one object under many names)."""
    listed, objects = {}, {}
    for mod_name, mod in modules.items():
        for name in mod.__all__:
            key = _key(mod, name)
            listed.setdefault(key, []).append(mod_name)
            objects[key] = getattr(mod, name)
    found = {}
    for key, where in listed.items():
        obj = objects[key]
        defined = getattr(obj, "__module__", None) if callable(obj) else None
        found[key] = defined if defined in where else max(where, key=lambda m: m.count("."))
    return found


def _key(mod, name):
    return name, id(getattr(mod, name))


def _directive(obj):
    if inspect.isclass(obj):
        return "autoexception" if issubclass(obj, BaseException) else "autoclass"
    return "autofunction" if callable(obj) else "autodata"


def write_api(folder):
    """The API reference: one page per public module, and an index of them."""
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir()
    modules = public_modules()
    where = homes(modules)
    for mod_name, mod in modules.items():
        lines = [mod_name, "=" * len(mod_name), "", f".. automodule:: {mod_name}",
                 "   :no-members:", ""]  # fmt: skip
        elsewhere, undocumented = [], []
        comments = ModuleAnalyzer.for_module(mod_name).find_attr_docs()
        for name in mod.__all__:
            obj = getattr(mod, name)
            home = where[_key(mod, name)]
            if home != mod_name:
                elsewhere.append(f":py:obj:`{name} <{home}.{name}>`")
                continue
            if not callable(obj) and ("", name) not in comments:
                undocumented.append(f"``{name}``")  # a constant without a ``#:`` comment
                continue
            lines.append(f".. {_directive(obj)}:: {mod_name}.{name}")
            if inspect.isclass(obj) and not issubclass(obj, BaseException):
                lines.append("   :members:")
            elif not callable(obj):
                lines.append("   :no-value:")
            lines.append("")
        if undocumented:
            lines += ["Constants: " + ", ".join(undocumented), ""]
        if elsewhere:
            lines += ["Also here, documented where they are defined: " + ", ".join(elsewhere),
                      ""]  # fmt: skip
        (folder / f"{mod_name}.rst").write_text("\n".join(lines))
    toc = "\n".join(f"   {name}" for name in modules)
    (folder / "index.rst").write_text(
        "API reference\n=============\n\nEvery public module, class and function of fismc, "
        "from its docstring.\n\n.. toctree::\n   :maxdepth: 1\n\n" + toc + "\n"
    )


def _signals(labels):
    """``theta[0] ... theta[5]`` as ``theta[6]``, in order."""
    counts = {}
    for label in labels:
        base = label.partition("[")[0]
        counts[base] = counts.get(base, 0) + 1
    return ", ".join(f"`{b}[{n}]`" if n > 1 or b + "[0]" in labels else f"`{b}`"
                     for b, n in counts.items()) or "-"  # fmt: skip


def write_blocks_table(path):
    """Every block of Fig. 2 as its factory builds it for the paper's arm: its signals,
    states and parameters (the page *Blocks, signals and a loop* includes it)."""
    from fismc import blocks
    from fismc.blocks.parameters import DESCRIPTIONS
    from fismc.manipulator import Manipulator, paper_arm

    arm = Manipulator(paper_arm())
    made = [("reference_block(arm)", blocks.reference_block(arm, horizon=1.0)),
            ("plant_block(arm)", blocks.plant_block(arm)),
            ("end_effector_block(arm)", blocks.end_effector_block(arm)),
            ("disturbance_block('B')", blocks.disturbance_block("B", arm.m)),
            ("current_block()", blocks.current_block()),
            ("observer_block(m)", blocks.observer_block(arm.m)),
            ("fismc_block(arm)", blocks.fismc_block(arm)),
            ("pd_block(arm)", blocks.pd_block(arm)),
            ("pid_smc_block(arm)", blocks.pid_smc_block(arm)),
            ("sensor_block(m, Ts, horizon)", blocks.sensor_block(arm.m, 0.01, 1.0))]  # fmt: skip
    rows = ["| block | inputs | outputs | states | parameters |", "|---|---|---|---|---|"]
    for call, sys in made:
        params = ", ".join(f"`{name}`" for name in sys.params) or "-"
        rows.append(f"| `{call}` | {_signals(sys.input_labels)} | "
                    f"{_signals(sys.output_labels)} | {_signals(sys.state_labels)} | "
                    f"{params} |")  # fmt: skip
    legend = ["", "| signal | unit | meaning |", "|---|---|---|"]
    legend += [f"| `{name}` | {sig.unit} | {sig.description} |"
               for name, sig in blocks.SIGNALS.items()]  # fmt: skip
    legend += ["", "| parameter | unit | meaning |", "|---|---|---|"]
    legend += [f"| `{name}` | {unit} | {text} |" for name, (unit, text) in DESCRIPTIONS.items()]
    path.write_text("\n".join(rows + legend) + "\n")


def copy_gallery(folder):
    """The notebooks of ``examples/``, executed when the site builds; their links into
    ``docs/`` made relative to the copy."""
    folder.mkdir(exist_ok=True)
    for notebook in sorted((ROOT / "examples").glob("*.ipynb")):
        text = notebook.read_text().replace("](../docs/", "](../")
        (folder / notebook.name).write_text(text)
