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


#: The reference by task, as python-control's is: ``(title, package, names)``, the names
#: of the package's ``__all__`` under that title (None: all of them). Every name of these
#: packages' ``__all__`` is under exactly one title (`grouped` refuses the build otherwise).
TASKS = (
    ("Building an arm", "fismc.manipulator", None),
    ("Blocks of Fig. 2", "fismc.blocks", None),
    ("Loops and cases", "fismc.systems", (
        "closed_loop", "no_observer_block", "PAPER_BLOCKS", "rename", "interconnect",
        "SampledDataSystem", "discretize", "digital_case", "case", "arm_case", "Case", "CASES",
        "CaseSpec", "ControllerSpec", "CONTROLLERS", "COMPARED", "case_title",
        "controller_gains", "initial_state", "offset_start", "JOINT_ERROR_UNIT", "arm_gains",
        "scaled_gains")),
    ("Simulation", "fismc.systems", (
        "simulate", "SolverOptions", "SimulationError", "METHODS", "simulate_batch",
        "BatchError", "BatchInterrupted", "fused_loop", "Evaluator", "PRIVATE_API")),
    ("Linearisation", "fismc.systems", ("linearize",)),
    ("FMI and SSP", "fismc.fmu", None),
    ("Metrics", "fismc.analysis", None),
    ("Reproducing the paper: runs, claims, report", "fismc.reproduction", None),
    ("Studies", "fismc.studies", None),
    ("The classroom", "fismc.web", None),
)  # fmt: skip


def grouped():
    """``[(title, [(name, object, package)])]`` of `TASKS`; a `ValueError` names a public
    name of those packages under no title or under two, or a title's name that is not
    public."""
    seen, out = {}, []
    for title, package, names in TASKS:
        mod = importlib.import_module(package)
        names = mod.__all__ if names is None else names
        for name in names:
            if name not in mod.__all__:
                raise ValueError(f"{package}.{name} (under {title!r}) is not in its __all__")
            seen.setdefault((package, name), []).append(title)
        out.append((title, [(name, getattr(mod, name), package) for name in names]))
    for package in dict.fromkeys(p for _, p, _ in TASKS):
        for name in importlib.import_module(package).__all__:
            titles = seen.get((package, name), [])
            if len(titles) != 1:
                raise ValueError(f"{package}.{name} is under {len(titles)} titles of "
                                 f"docs/apigen.py's TASKS {titles}: give it one")  # fmt: skip
    return out


def _summary(obj, home, name):
    """The first paragraph of an object's docstring, or of a constant's ``#:`` comment in
    the module that defines it."""
    if callable(obj):
        doc = inspect.getdoc(obj) or ""
    else:
        doc = "\n".join(ModuleAnalyzer.for_module(home).find_attr_docs().get(("", name), []))
    return " ".join(doc.split("\n\n")[0].split())


def write_api(folder):
    """The API reference: an index by task (`TASKS`), each name with its one-line summary,
    and one page per public module."""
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
    index = ["API reference", "=============", "",
             "The names a user calls, by task, each with its one-line summary; every public "
             "module has its page below, from its docstring.", ""]  # fmt: skip
    for title, entries in grouped():
        index += [title, "-" * len(title), ""]
        for name, obj, package in entries:
            home = where[(name, id(obj))]
            summary = _summary(obj, home, name)
            index.append(f"- :py:obj:`{package}.{name} <{home}.{name}>`"
                         + (f" -- {summary}" if summary else ""))  # fmt: skip
        index.append("")
    toc = "\n".join(f"   {name}" for name in modules)
    index += ["Every public module", "-------------------", "", ".. toctree::",
              "   :maxdepth: 1", "", toc, ""]  # fmt: skip
    (folder / "index.rst").write_text("\n".join(index))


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
