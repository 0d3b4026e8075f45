"""The C sources of an exported FMU: the model of a block or loop, generated from CasADi.

`fmu_model` turns a fismc block (or a loop of them, reference included) into an
`FmuModel`: its FMI variables in value-reference order, its start values, and
its functions ``rhs(t, x, u, r, p)``, ``out(t, x, u, r, p)`` and the reference's
three (``fismc_reference.h``, the loop the reference block runs too). `model_source`
writes them as ``model.c`` for the FMU's ``sources/``, next to our FMI wrapper (``fmu/c``).
Nothing in the FMU calls Python.
"""

import os
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import casadi as cs
import numpy as np

from ..blocks.declaration import model_of
from ..blocks.parameters import DESCRIPTIONS
from ..blocks.reference import MAX_GRID_POINTS, reference_table
from ..blocks.signals import SIGNALS
from ..model.disturbances import WINDOWS
from ..native.reference import REFERENCE_SOURCE, reference_functions
from ..systems.fused import loop_model
from ..systems.options import SolverOptions

__all__ = ["FmuVariable", "FmuModel", "fmu_model", "model_source", "write_sources", "C_SOURCES",
           "KINDS"]  # fmt: skip

#: Our FMI sources, next to the generated model.c.
C_SOURCES = Path(__file__).parent / "c"
#: The core every build of a model compiles beside its model.c (FMUs, the web page).
CORE_FILES = ("fismc_core.c", "fismc_core.h", "fismc_model.h")
#: The kinds of FMI variables, as ``fmu/c/fismc_model.h`` numbers them (``FISMC_KIND_*``).
KINDS = {"input": 0, "output": 1, "param": 2, "start": 3, "step": 4, "state": 5, "derivative": 6,
         "time": 7}  # fmt: skip


@dataclass(frozen=True)
class FmuVariable:
    """One FMI Float64 (Real) variable; its value reference is its position in the list.

    ``kind`` is a key of `KINDS`; ``index`` is where its value lives (in ``u``,
    ``y``, ``p``, ``x0``, ``x`` or ``dx``); a parameter sets ``count`` entries
    of ``p`` and has the allowed range ``bounds``.
    """

    name: str
    kind: str
    index: int
    unit: str
    description: str
    start: float | None = None
    count: int = 1
    bounds: tuple = (-np.inf, np.inf, True, True)

    @property
    def causality(self):
        return {"input": "input", "output": "output", "state": "local", "derivative": "local",
                "time": "independent"}.get(self.kind, "parameter")  # fmt: skip

    @property
    def variability(self):
        return {"param": "tunable", "start": "fixed", "step": "fixed"}.get(self.kind, "continuous")


@dataclass(frozen=True, eq=False)
class FmuModel:
    """Everything an FMU of one block or loop is generated from."""

    identifier: str
    description: str
    variables: list
    nx: int
    nu: int
    ny: int
    rhs: object
    out: object
    p_start: np.ndarray
    x_start: np.ndarray
    step: float
    reference: object = None
    events: tuple = ()
    dependencies: dict = field(default_factory=dict)

    def of_kind(self, kind):
        return [v for v in self.variables if v.kind == kind]


def _signal(label):
    sig = SIGNALS.get(label.partition("[")[0])
    return (sig.unit, sig.description) if sig else ("1", label)


def _state_unit(label):
    """The unit of a state label (``plant_theta[0]``: the signal ``theta``'s)."""
    base = label.partition("[")[0].split("_")
    for k in range(len(base)):
        sig = SIGNALS.get("_".join(base[k:]))
        if sig is not None:
            return sig.unit
    return "1"


def _tunables(sys, models):
    """``name -> (offset in p, size)`` of the params the models read, in ``p``'s order."""
    offsets, k = {}, 0
    for _, model in models:
        for name, size in model.params:
            if name in offsets:
                raise ValueError(f"parameter {name} is read by two blocks; an FMU needs one")
            offsets[name] = (k, size)
            k += size
    return offsets


def _functions(sys):
    """``(rhs, out, models, reference block or None)`` with the signature ``(t, x, u, r, p)``."""
    model = model_of(sys)
    if model is not None:
        t, x, u, p = model.out.sx_in()
        r = cs.SX.sym("r", 0)
        rhs = model.rhs(t, x, u, p) if model.rhs is not None else cs.SX(0, 1)
        args = [t, x, u, r, p]
        return (cs.Function("rhs", args, [rhs]), cs.Function("out", args, [model.out(t, x, u, p)]),
                [(0, model)], None)  # fmt: skip
    table = reference_table(sys)
    if table is not None:  # a reference on its own: its outputs are r
        t, x, u, p = cs.SX.sym("t"), cs.SX(0, 1), cs.SX(0, 1), cs.SX(0, 1)
        r = cs.SX.sym("r", sys.noutputs)
        args = [t, x, u, r, p]
        return (cs.Function("rhs", args, [cs.SX(0, 1)]), cs.Function("out", args, [r]), [],
                sys)  # fmt: skip
    loop = loop_model(sys)
    if loop.nz:
        raise ValueError(f"{sys.name} is a sampled-data loop; an FMU of it is not supported: "
                         "export its blocks")  # fmt: skip
    references = [sys.syslist[i] for i, _ in loop.timed]
    if len(references) > 1 or any(reference_table(s) is None for s in references):
        names = [s.name for s in references if reference_table(s) is None]
        raise ValueError(f"blocks {names} are Python functions of time; an FMU cannot carry them")
    rhs, out = (_continuous(fn) for fn in (loop.rhs, loop.out))
    return rhs, out, loop.models, references[0] if references else None


def _continuous(fn):
    """A loop's function of ``(t, x, u, r, p, z)`` without its (empty) ``z``."""
    t, x, u, r, p, z = fn.sx_in()
    return cs.Function(fn.name(), [t, x, u, r, p], [fn(t, x, u, r, p, cs.SX(0, 1))])


def _params(sys):
    """The params of a block, or of every block of a loop and the loop's own over them
    (python-control 0.10.1 leaves an interconnection's params empty; later releases merge
    its blocks' in)."""
    merged = {}
    for sub in getattr(sys, "syslist", []):
        merged.update(sub.params)
    return {**merged, **sys.params}


def _events(sys, horizon):
    """Times in (0, horizon] where a paper disturbance set switches on or off."""
    keys = [model_of(s).key for s in getattr(sys, "syslist", [sys]) if model_of(s) is not None]
    times = {t for key in keys if key.startswith("disturbance_")
             for t in WINDOWS[key.rpartition("_")[2]] if 0.0 < t <= horizon}  # fmt: skip
    return tuple(sorted(times))


def fmu_model(sys, x0, identifier, description, step=0.01):
    """The `FmuModel` of a fismc block or loop.

    Parameters
    ----------
    sys : control.NonlinearIOSystem or InterconnectedSystem
        A fismc block, or a loop of them whose only function of time is a
        reference on a `fismc.blocks.CirclePath`.
    x0 : array_like
        Start values of the states.
    identifier, description : str
    step : float
        Default internal RK4 step of co-simulation, s.

    Raises
    ------
    ValueError
        If a block has no compiled model, or two blocks read one parameter.
    """
    rhs, out, models, reference = _functions(sys)
    offsets = _tunables(sys, models)
    ranges = {name: bound for _, model in models for name, bound in model.bounds.items()}
    variables = []
    for i, label in enumerate(sys.input_labels):
        variables.append(FmuVariable(label, "input", i, *_signal(label), start=0.0))
    for i, label in enumerate(sys.output_labels):
        variables.append(FmuVariable(label, "output", i, *_signal(label)))
    for name, value in _params(sys).items():
        if name not in offsets:
            continue  # a structural choice (continuous_sat) or not the model's (z_init)
        offset, size = offsets[name]
        unit, desc = DESCRIPTIONS.get(name, ("1", name))
        bounds = ranges.get(name, (-np.inf, np.inf, True, True))  # the law's own ranges
        arr = np.broadcast_to(np.asarray(value, dtype=float), (size,))
        if np.ndim(value) == 0:
            variables.append(FmuVariable(name, "param", offset, unit, desc, float(value), size,
                                         bounds))  # fmt: skip
        else:
            for j in range(size):
                variables.append(FmuVariable(f"{name}[{j}]", "param", offset + j, unit, desc,
                                             float(arr[j]), 1, bounds))  # fmt: skip
    x0 = np.asarray(x0, dtype=float).reshape(-1)
    units = [_state_unit(label) for label in sys.state_labels]
    for i, label in enumerate(sys.state_labels):
        variables.append(FmuVariable(f"start.{label}", "start", i, units[i],
                                     f"initial value of state {label}", float(x0[i])))  # fmt: skip
    variables.append(FmuVariable("step", "step", 0, "s", "internal fixed RK4 step of "
                                 "co-simulation", float(step)))  # fmt: skip
    for i, label in enumerate(sys.state_labels):
        variables.append(FmuVariable(f"state.{label}", "state", i, units[i], f"state {label}"))
    for i, label in enumerate(sys.state_labels):
        variables.append(FmuVariable(f"der(state.{label})", "derivative", i, f"{units[i]}/s",
                                     f"time derivative of state {label}"))  # fmt: skip
    variables.append(FmuVariable("time", "time", 0, "s", "simulation time"))
    if model_of(sys) is not None:
        p_start = model_of(sys).pack(sys.params)
    elif not models:  # a reference on its own
        p_start = np.zeros(0)
    else:
        p_start = loop_model(sys).pack(sys)
    table = reference_table(reference) if reference is not None else None
    if table is not None and table.setting.circle is None:
        raise ValueError("the reference's path is a Python function; an FMU evaluates only a "
                         "circle_path in C")  # fmt: skip
    horizon = table.horizon if table is not None else np.inf
    return FmuModel(identifier, description, variables, sys.nstates, sys.ninputs, sys.noutputs,
                    rhs, out, p_start, x0, float(step), table, _events(sys, horizon),
                    _dependencies(rhs, out))  # fmt: skip


def _dependencies(rhs, out):
    """``{"out": rows, "rhs": rows}``, a row ``(states, inputs)`` per output or derivative:
    what it reads at the same instant, from the Jacobians' sparsity."""
    deps = {}
    for name, fn in (("out", out), ("rhs", rhs)):
        t, x, u, r, p = fn.sx_in()
        expr = fn(t, x, u, r, p)
        rows = [([], []) for _ in range(expr.shape[0])]
        for which, var in ((0, x), (1, u)):
            if var.numel() == 0:
                continue
            sp = cs.jacobian(expr, var).sparsity()
            for row, col in zip(sp.row(), sp.get_col(), strict=True):
                rows[row][which].append(col)
        deps[name] = [(sorted(states), sorted(inputs)) for states, inputs in rows]
    return deps


def _c_array(ctype, name, values):
    values = list(values) or [0]
    body = ",\n  ".join(", ".join(_c_number(v) for v in values[k : k + 6])
                        for k in range(0, len(values), 6))  # fmt: skip
    return f"const {ctype} {name}[] = {{\n  {body}\n}};\n"


def _c_number(v):
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    v = float(v)
    if np.isinf(v):
        return "HUGE_VAL" if v > 0 else "-HUGE_VAL"
    return f"{v:.17g}"


def _c_string(text):
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


#: The reference's functions of an FMU without one: never called, and no work.
_NO_REFERENCE = [
    f"int fismc_ref_{name}(const double** arg, double** res, long long int* iw, double* w, "
    f"int mem) {{ return 1; }}\n"
    f"int fismc_ref_{name}_work(long long int* a, long long int* r, long long int* i, "
    f"long long int* w) {{ *a = *r = *i = *w = 0; return 0; }}"
    for name in ("pose", "solve", "more")
]


def _nr(table):
    """The reference's outputs, ``theta_d, dtheta_d, ddtheta_d, p_d`` (none without one)."""
    return 0 if table is None else 3 * table.params.m + 3


def model_source(model, token):
    """The text of ``model.c``: the generated functions and the data of ``fismc_model.h``."""
    gen = cs.CodeGenerator("model.c", {"with_header": False, "with_export": False,
                                       "casadi_int": "long long int"})  # fmt: skip
    table = model.reference
    names = {"rhs": model.rhs, "out": model.out}
    if table is not None:
        names.update(zip(("ref_pose", "ref_solve", "ref_more"),
                         reference_functions(table.params.m), strict=True))  # fmt: skip
    for name, fn in names.items():
        gen.add(cs.Function(f"fismc_{name}", fn.sx_in(), cs.cse(fn.call(fn.sx_in()))))
    with tempfile.TemporaryDirectory() as tmp:
        gen.generate(tmp + os.sep)
        code = Path(tmp, "model.c").read_text()
    lines = [
        f"/* The model of the fismc FMU {model.identifier}: {model.description}. */",
        "#include <math.h>",
        "#include <stdlib.h>",
        "#include <string.h>",
        "#if defined(__GNUC__)",
        "#pragma GCC visibility push(hidden) /* only the FMI functions leave the library */",
        "#endif",
        '#include "fismc_model.h"',
        "",
        f"const char fismc_token[] = {_c_string(token)};",
        f"const char fismc_identifier[] = {_c_string(model.identifier)};",
        f"const int fismc_nx = {model.nx}, fismc_nu = {model.nu}, fismc_ny = {model.ny};",
        f"const int fismc_np = {model.p_start.size}, fismc_nr = {_nr(table)};",
        f"const int fismc_nv = {len(model.variables)};",
        f"const double fismc_step_start = {_c_number(model.step)};",
        f"const double fismc_bound = {_c_number(SolverOptions().bound)};",
        _c_array("double", "fismc_p_start", model.p_start),
        _c_array("double", "fismc_x_start", model.x_start),
        "const fismc_variable fismc_variables[] = {",
    ]
    for v in model.variables:
        low, high, low_open, high_open = v.bounds
        bounds = f"{_c_number(low)}, {_c_number(high)}, {int(low_open)}, {int(high_open)}"
        lines.append(f"  {{{_c_string(v.name)}, {KINDS[v.kind]}, {v.index}, {v.count}, {bounds}}},")
    lines.append("};")
    if table is not None:
        lines += [
            f"const int fismc_ref_joints = {table.params.m};",
            f"const int fismc_ref_points = {len(table.seeds)};",
            f"const double fismc_ref_grid = {_c_number(table.grid)};",
            f"const double fismc_ref_horizon = {_c_number(table.horizon)};",
            f"const double fismc_ref_tol = {_c_number(table.setting.tol)};",
            f"const double fismc_ref_floor = {_c_number(table.setting.floor)};",
            _c_array("double", "fismc_ref_circle", table.setting.circle),
            _c_array("double", "fismc_ref_weights", table.setting.weights),
            _c_array("double", "fismc_ref_chain", table.setting.chain),
            f"const int fismc_ref_max_points = {MAX_GRID_POINTS};",
            _c_array("double", "fismc_ref_seeds", table.seeds.reshape(-1)),
            _c_array("double", "fismc_ref_rates", table.rates.reshape(-1)),
        ]
    else:
        lines += ["const int fismc_ref_joints = 0, fismc_ref_points = 0;",
                  "const double fismc_ref_grid = 1, fismc_ref_tol = 1, fismc_ref_floor = 0;",
                  "const double fismc_ref_circle[] = {0}, fismc_ref_weights[] = {0};",
                  "const double fismc_ref_chain[] = {0};",
                  *_NO_REFERENCE,
                  "const double fismc_ref_horizon = HUGE_VAL;",
                  "const int fismc_ref_max_points = 0;",
                  "const double fismc_ref_seeds[] = {0}, fismc_ref_rates[] = {0};"]  # fmt: skip
    lines += [_c_array("double", "fismc_events", model.events),
              f"static const int fismc_n_events = {len(model.events)};",
              "double fismc_next_event(double t) {",
              "  for (int i = 0; i < fismc_n_events; i++)",
              "    if (fismc_events[i] > t + 1e-12) return fismc_events[i];",
              "  return -1.0;",
              "}",
              ""]  # fmt: skip
    return "\n".join(lines) + "\n" + code


def write_sources(model, token, folder):
    """Write ``model.c`` of ``model``, our core (`CORE_FILES`) and the reference's header
    ``fismc_reference.h`` into ``folder``: what every build of the model compiles, an
    FMU's (with its FMI wrapper) and the web page's (`fismc.web`)."""
    folder = Path(folder)
    (folder / "model.c").write_text(model_source(model, token))
    for name in CORE_FILES:
        shutil.copyfile(C_SOURCES / name, folder / name)
    (folder / "fismc_reference.h").write_text(REFERENCE_SOURCE)
