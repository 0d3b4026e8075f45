"""Small FMUs of our own with events and every kind of signal, FMI 2.0 and 3.0, Model
Exchange and Co-Simulation, built from ``tests/fmus/hybrid`` with the machine's gcc.

Every model is one C file over ``model.h``; ``fmi2.c`` and ``fmi3.c`` give it the FMI API
and the description below its ``modelDescription.xml``. A variable is ``(name, vr, type,
causality, variability, start, extra)``, its type as FMI 3.0 names it (Float64, Int32,
Boolean, UInt64, String); ``extra`` holds ``derivative`` (the state's vr), ``dims`` (FMI 3.0
array dimensions: an int, or ``("valueReference", vr)`` of a structural parameter) and ``initial``.
"""

import shutil
import subprocess
import uuid
import zipfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

import fmpy

HERE = Path(__file__).parent / "fmus" / "hybrid"

R, INT, B = "Float64", "Int32", "Boolean"
N = ("valueReference", 0)  # an array dimension given by the structural parameter n
MODELS = {
    "bouncing_ball": dict(
        nz=1,
        variables=[
            ("h", 0, R, "output", "continuous", 1.0, {"initial": "exact"}),
            ("der(h)", 1, R, "local", "continuous", None, {"derivative": 0}),
            ("v", 2, R, "output", "continuous", 0.0, {"initial": "exact"}),
            ("der(v)", 3, R, "local", "continuous", None, {"derivative": 2}),
            ("g", 4, R, "parameter", "fixed", 9.81, {}),
            ("e", 5, R, "parameter", "tunable", 0.5, {}),
            ("v_min", 6, R, "parameter", "fixed", 0.1, {}),
            ("speed", 7, R, "local", "continuous", None, {}),
            ("bounces", 8, INT, "output", "discrete", None, {}),
            ("resting", 9, B, "output", "discrete", None, {}),
        ],
        indicator=("z", 10),
    ),
    "stair": dict(
        variables=[
            ("counter", 0, INT, "output", "discrete", None, {}),
            ("stop", 1, R, "parameter", "fixed", 9.0, {}),
        ],
    ),
    "feedthrough": dict(
        variables=[
            ("u_c", 0, R, "input", "continuous", 0.0, {}),
            ("u_d", 1, R, "input", "discrete", 0.0, {}),
            ("p", 2, R, "parameter", "tunable", 2.0, {}),
            ("y_c", 3, R, "output", "continuous", None, {}),
            ("y_d", 4, R, "output", "discrete", None, {}),
            ("x", 5, R, "output", "continuous", 0.0, {"initial": "exact"}),
            ("der(x)", 6, R, "local", "continuous", None, {"derivative": 5}),
            ("twice_x", 7, R, "local", "continuous", None, {}),
            ("k", 8, INT, "input", "discrete", 0, {}),
            ("y_k", 9, INT, "output", "discrete", None, {}),
            ("b", 10, B, "input", "discrete", False, {}),
            ("y_b", 11, B, "output", "discrete", None, {}),
        ],
    ),
    "chatter": dict(
        nz=1,
        variables=[
            ("x", 0, R, "local", "continuous", 1.0, {"initial": "exact"}),
            ("der(x)", 1, R, "local", "continuous", None, {"derivative": 0}),
            ("y", 2, R, "output", "continuous", None, {}),
            ("nan_at", 3, R, "parameter", "fixed", 1e300, {}),
            ("nan_derivative_at", 4, R, "parameter", "fixed", 1e300, {}),
            ("nan_output_at", 5, R, "parameter", "fixed", 1e300, {}),
            ("s", 6, INT, "output", "discrete", None, {}),
        ],
        indicator=("z", 7),
    ),
    "robertson": dict(
        nz=1,
        variables=[
            ("y1", 0, R, "output", "continuous", 1.0, {"initial": "exact"}),
            ("y2", 1, R, "output", "continuous", 0.0, {"initial": "exact"}),
            ("y3", 2, R, "output", "continuous", 0.0, {"initial": "exact"}),
            ("der(y1)", 3, R, "local", "continuous", None, {"derivative": 0}),
            ("der(y2)", 4, R, "local", "continuous", None, {"derivative": 1}),
            ("der(y3)", 5, R, "local", "continuous", None, {"derivative": 2}),
            ("k1", 6, R, "parameter", "fixed", 0.04, {}),
            ("k2", 7, R, "parameter", "fixed", 3e7, {}),
            ("k3", 8, R, "parameter", "fixed", 1e4, {}),
            ("level", 9, R, "parameter", "fixed", 0.9, {}),
            ("crossings", 10, INT, "output", "discrete", None, {}),
            ("converted", 11, B, "output", "discrete", None, {}),
        ],
        indicator=("z", 12),
    ),
    "modes": dict(
        variables=[
            ("gain", 0, R, "input", "discrete", 2.5, {}),
            ("y", 1, R, "output", "discrete", None, {}),
            ("x", 2, R, "output", "continuous", 0.0, {"initial": "exact"}),
            ("mode", 3, INT, "input", "discrete", 1, {}),
            ("on", 4, B, "input", "discrete", True, {}),
            ("der(x)", 5, R, "local", "continuous", None, {"derivative": 2}),
        ],
    ),
    "state_space": dict(
        versions=("3.0",),
        variables=[
            ("n", 0, "UInt64", "structuralParameter", "fixed", 3, {}),
            ("A", 1, R, "parameter", "tunable", "-1 0.5 0 0 -2 1 0.2 0 -3", {"dims": [N, N]}),
            ("B", 2, R, "parameter", "tunable", "1 0 0 2 0.5 -1", {"dims": [N, 2]}),
            ("C", 3, R, "parameter", "tunable", "1 0 0 0 1 1", {"dims": [2, N]}),
            ("x", 4, R, "local", "continuous", "1 -0.5 0.25", {"dims": [N], "initial": "exact"}),
            ("der(x)", 5, R, "local", "continuous", None, {"dims": [N], "derivative": 4}),
            ("u", 6, R, "input", "continuous", "0 0", {"dims": [2]}),
            ("y", 7, R, "output", "continuous", None, {"dims": [2]}),
        ],
    ),
}

_INTERFACES = {"me": "ModelExchange", "cs": "CoSimulation", "se": "ScheduledExecution"}
_FMI2_TYPE = {R: "Real", INT: "Integer", B: "Boolean", "String": "String"}


def _start(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


def _initial(causality, variability, start, extra):
    if "initial" in extra:
        return extra["initial"]
    if causality in ("output", "local") and start is None:
        return "calculated"
    return None


def _attributes(name, vr, causality, variability, start, extra):
    attrs = (f'name={quoteattr(name)} valueReference="{vr}" causality="{causality}" '
             f'variability="{variability}"')  # fmt: skip
    initial = _initial(causality, variability, start, extra)
    return attrs + (f' initial="{initial}"' if initial else "")


def _initially_unknown(variable):
    _, _, _, causality, _, _, extra = variable
    return (causality == "output" or "derivative" in extra) and extra.get("initial") != "exact"


def _fmi2(name, spec, kinds, token, model_name):
    rows, index = [], {}
    for k, (vname, vr, typ, causality, variability, start, extra) in enumerate(spec["variables"]):
        index[vr] = k + 1
        attrs = _attributes(vname, vr, causality, variability, start, extra)
        inner = ""
        if "derivative" in extra:
            inner += f' derivative="{index[extra["derivative"]]}"'
        if start is not None:
            inner += f' start="{_start(start)}"'
        rows.append(f"<ScalarVariable {attrs}><{_FMI2_TYPE[typ]}{inner}/></ScalarVariable>")
    variables = spec["variables"]
    outputs = [index[v[1]] for v in variables if v[3] == "output"]
    derivatives = [index[v[1]] for v in variables if "derivative" in v[6]]
    initial = [index[v[1]] for v in variables if _initially_unknown(v)]
    structure = "".join(
        f"<{tag}>{''.join(f'<Unknown index={quoteattr(str(i))}/>' for i in items)}</{tag}>"
        for tag, items in (("Outputs", outputs), ("Derivatives", derivatives),
                           ("InitialUnknowns", initial))
        if items
    )  # fmt: skip
    interfaces = "".join(f'<{_INTERFACES[k]} modelIdentifier="{name}"/>' for k in kinds)
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        f'<fmiModelDescription fmiVersion="2.0" modelName={quoteattr(model_name)} guid="{token}" '
        f'generationTool="fismc tests" numberOfEventIndicators="{spec.get("nz", 0)}" '
        f'variableNamingConvention="structured">{interfaces}<ModelVariables>'
        f"{''.join(rows)}</ModelVariables><ModelStructure>{structure}</ModelStructure>"
        "</fmiModelDescription>"
    )


def _fmi3(name, spec, kinds, token, model_name):
    rows = []
    variables = [("time", 99, R, "independent", "continuous", None, {}), *spec["variables"]]
    if "indicator" in spec:
        zname, zvr = spec["indicator"]
        variables.append((zname, zvr, R, "local", "continuous", None, {}))
    for vname, vr, typ, causality, variability, start, extra in variables:
        attrs = _attributes(vname, vr, causality, variability, start, extra)
        if "derivative" in extra:
            attrs += f' derivative="{extra["derivative"]}"'
        if start is not None:
            attrs += f' start="{_start(start)}"'
        dims = "".join(
            f'<Dimension valueReference="{d[1]}"/>'
            if isinstance(d, tuple)
            else f'<Dimension start="{d}"/>'
            for d in extra.get("dims", [])
        )
        rows.append(f"<{typ} {attrs}>{dims}</{typ}>" if dims else f"<{typ} {attrs}/>")
    structure = "".join(f'<Output valueReference="{v[1]}"/>' for v in variables if v[3] == "output")
    structure += "".join(
        f'<ContinuousStateDerivative valueReference="{v[1]}"/>'
        for v in variables
        if "derivative" in v[6]
    )
    structure += "".join(
        f'<InitialUnknown valueReference="{v[1]}"/>' for v in variables if _initially_unknown(v)
    )
    if "indicator" in spec:
        structure += f'<EventIndicator valueReference="{spec["indicator"][1]}"/>'
    extra = {"me": ' needsCompletedIntegratorStep="true"', "cs": ' hasEventMode="true"', "se": ""}
    interfaces = "".join(f'<{_INTERFACES[k]} modelIdentifier="{name}"{extra[k]}/>' for k in kinds)
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        f'<fmiModelDescription fmiVersion="3.0" modelName={quoteattr(model_name)} '
        f'instantiationToken="{token}" '
        f'generationTool="fismc tests" variableNamingConvention="structured">{interfaces}'
        f"<ModelVariables>{''.join(rows)}</ModelVariables>"
        f"<ModelStructure>{structure}</ModelStructure></fmiModelDescription>"
    )


def build(name, version, folder, kinds=("me", "cs"), extra_variables=(), model_name=None,
          renames=None, starts=None):  # fmt: skip
    """Build the FMU ``name`` for FMI ``version`` ("2.0" or "3.0") in ``folder``; returns
    its path. ``extra_variables`` go into the description only (e.g. a String input, which
    an importer must refuse before any call). ``model_name`` is the description's
    ``modelName`` (a Modelica library path, say; the C identifier stays ``name``),
    ``renames`` gives variables other names, as other tools write them (``{"u_c":
    "Input.TLiquid"}``), and ``starts`` other start values (``{"k": 1}``)."""
    if shutil.which("gcc") is None:
        raise RuntimeError("gcc is needed to build the test FMUs")
    spec = dict(MODELS[name])
    renames, starts = dict(renames or {}), dict(starts or {})
    spec["variables"] = [
        (renames.get(v[0], v[0]), v[1], v[2], v[3], v[4], starts.get(v[0], v[5]), v[6])
        for v in [*spec["variables"], *extra_variables]
    ]
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    v = version[0]
    lib = folder / f"{name}{v}.so"
    include = Path(fmpy.__file__).parent / "c-code"
    subprocess.run(["gcc", "-shared", "-fPIC", "-O2", f"-I{include}", str(HERE / f"fmi{v}.c"),
                    str(HERE / f"{name}.c"), "-o", str(lib), "-lm"], check=True)  # fmt: skip
    token = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"fismc-tests/{name}/{version}")) + "}"
    xml = (_fmi2 if v == "2" else _fmi3)(name, spec, kinds, token, model_name or name)
    platform = "linux64" if v == "2" else "x86_64-linux"
    suffix = "".join(kinds) + (
        "_" + "_".join(e[0] for e in extra_variables) if extra_variables else ""
    ) + ("_" + uuid.uuid5(uuid.NAMESPACE_URL, repr((model_name, renames, starts))).hex[:8]
         if model_name or renames or starts else "")  # fmt: skip
    fmu = folder / f"{name}_fmi{v}_{suffix}.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", xml)
        z.write(lib, f"binaries/{platform}/{name}.so")
    return fmu
