"""``modelDescription.xml`` (FMI 2.0 or 3.0) and ``buildDescription.xml`` of an exported FMU,
from its `FmuModel`."""

import xml.etree.ElementTree as ET
from importlib.metadata import PackageNotFoundError, version

__all__ = ["model_description", "build_description", "source_files"]


def source_files(fmi):
    """The C files of ``sources/`` an FMU of FMI version ``fmi`` ("2" or "3") compiles."""
    return ("model.c", "fismc_core.c", f"fmi{fmi}.c")


def _initial(v):
    if v.kind in ("param", "start", "step"):
        return {"initial": "exact"}
    if v.kind in ("output", "state", "derivative"):
        return {"initial": "calculated"}
    return {}


def _values(v, ref):
    """A variable's unit, start and the state it is the derivative of (``ref``: (kind,
    index) -> the number the version refers to a variable by)."""
    out = {} if v.kind == "time" else {"unit": v.unit}
    if v.start is not None:
        out["start"] = _g(v.start)
    if v.kind == "derivative":
        out["derivative"] = str(ref[("state", v.index)])
    return out


def _dependencies(ref, states, inputs):
    """The ``dependencies`` attribute: the states and inputs an unknown reads."""
    found = [ref[("state", i)] for i in states] + [ref[("input", j)] for j in inputs]
    return " ".join(map(str, sorted(found)))


def _head(model, fmi_version, token_name, token):
    return ET.Element("fmiModelDescription", {
        "fmiVersion": fmi_version, "modelName": model.identifier, token_name: token,
        "description": model.description, "generationTool": f"fismc {_version()}",
        "variableNamingConvention": "structured",
    })  # fmt: skip


def _common(root, model, stop_time):
    units = ET.SubElement(root, "UnitDefinitions")
    for unit in sorted({v.unit for v in model.variables}):
        ET.SubElement(units, "Unit", name=unit)
    categories = ET.SubElement(root, "LogCategories")
    ET.SubElement(categories, "Category", name="logStatusError",
                  description="errors: bad parameters, illegal calls, divergence")  # fmt: skip
    horizon = model.reference.horizon if model.reference is not None else stop_time
    ET.SubElement(root, "DefaultExperiment", startTime="0", stopTime=_g(min(stop_time, horizon)),
                  stepSize=_g(model.step))  # fmt: skip


def _fmi3(model, token, kinds, stop_time):
    root = _head(model, "3.0", "instantiationToken", token)
    common = {"modelIdentifier": model.identifier, "canGetAndSetFMUState": "true",
              "canSerializeFMUState": "true"}  # fmt: skip
    for kind in kinds:
        if kind == "me":
            ET.SubElement(root, "ModelExchange", {**common, "needsCompletedIntegratorStep": "true"})
        else:
            ET.SubElement(root, "CoSimulation", {
                **common, "canHandleVariableCommunicationStepSize": "true",
                "hasEventMode": "true"})  # fmt: skip
    _common(root, model, stop_time)
    variables = ET.SubElement(root, "ModelVariables")
    vr = {(v.kind, v.index): k for k, v in enumerate(model.variables)}
    for k, v in enumerate(model.variables):
        attrs = {"name": v.name, "valueReference": str(k), "description": v.description,
                 "causality": v.causality, "variability": v.variability, **_initial(v)}  # fmt: skip
        ET.SubElement(variables, "Float64", {**attrs, **_values(v, vr)})
    structure = ET.SubElement(root, "ModelStructure")

    def deps(states, inputs):
        return _dependencies(vr, states, inputs)

    for v in model.of_kind("output"):
        ET.SubElement(structure, "Output", valueReference=str(vr[("output", v.index)]),
                      dependencies=deps(*model.dependencies["out"][v.index]))  # fmt: skip
    for v in model.of_kind("derivative"):
        ET.SubElement(structure, "ContinuousStateDerivative",
                      valueReference=str(vr[("derivative", v.index)]),
                      dependencies=deps(*model.dependencies["rhs"][v.index]))  # fmt: skip
    for k, v in enumerate(model.variables):
        if v.kind in ("output", "state", "derivative"):
            ET.SubElement(structure, "InitialUnknown", valueReference=str(k))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def build_description(model):
    """``sources/buildDescription.xml`` of an FMI 3.0 FMU, as UTF-8 bytes."""
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    config = ET.SubElement(root, "BuildConfiguration", modelIdentifier=model.identifier)
    files = ET.SubElement(config, "SourceFileSet", language="C99")
    for name in source_files("3"):
        ET.SubElement(files, "SourceFile", name=name)
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def _version():
    try:
        return version("fismc")
    except PackageNotFoundError:
        return "unknown"


def _g(value):
    return f"{value:.17g}"


def model_description(model, token, kinds=("me", "cs"), stop_time=300.0, fmi="2"):
    """The model description of ``model`` as UTF-8 bytes.

    Parameters
    ----------
    model : fismc.fmu._sources.FmuModel
    token : str
        The GUID, also compiled into the binary.
    kinds : tuple of {"me", "cs"}
    stop_time : float
        Of the default experiment, s (at most the reference's horizon).
    fmi : {"2", "3"}
    """
    if fmi == "3":
        return _fmi3(model, token, kinds, stop_time)
    root = _head(model, "2.0", "guid", token)
    root.set("numberOfEventIndicators", "0")
    common = {
        "modelIdentifier": model.identifier,
        "canGetAndSetFMUstate": "true",
        "canSerializeFMUstate": "true",
        "canNotUseMemoryManagementFunctions": "true",
    }
    for kind in kinds:
        if kind == "me":
            element = ET.SubElement(root, "ModelExchange", common)
        else:
            element = ET.SubElement(root, "CoSimulation", {
                **common, "canHandleVariableCommunicationStepSize": "true",
                "canInterpolateInputs": "false", "maxOutputDerivativeOrder": "0"})  # fmt: skip
        files = ET.SubElement(element, "SourceFiles")
        for name in source_files("2"):
            ET.SubElement(files, "File", name=name)
    _common(root, model, stop_time)
    variables = ET.SubElement(root, "ModelVariables")
    index = {}  # (kind, index) -> 1-based position
    for k, v in enumerate(model.variables):
        index[(v.kind, v.index)] = k + 1
    for k, v in enumerate(model.variables):
        attrs = {"name": v.name, "valueReference": str(k), "description": v.description,
                 "causality": v.causality, "variability": v.variability}  # fmt: skip
        attrs.update(_initial(v))
        scalar = ET.SubElement(variables, "ScalarVariable", attrs)
        ET.SubElement(scalar, "Real", _values(v, index))
    structure = ET.SubElement(root, "ModelStructure")

    for tag, kind, function in (("Outputs", "output", "out"), ("Derivatives", "derivative", "rhs")):
        unknowns = model.of_kind(kind)
        if unknowns:
            element = ET.SubElement(structure, tag)
            for v in unknowns:
                states, inputs = model.dependencies[function][v.index]
                ET.SubElement(element, "Unknown", index=str(index[(kind, v.index)]),
                              dependencies=_dependencies(index, states, inputs))  # fmt: skip
    unknowns = sorted(index[(v.kind, v.index)] for v in model.variables
                      if v.kind in ("output", "state", "derivative"))  # fmt: skip
    if unknowns:
        element = ET.SubElement(structure, "InitialUnknowns")
        for i in unknowns:
            ET.SubElement(element, "Unknown", index=str(i))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)
