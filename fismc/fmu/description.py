"""``modelDescription.xml`` of an exported FMU (FMI 2.0), from its `FmuModel`."""

import xml.etree.ElementTree as ET
from importlib.metadata import PackageNotFoundError, version

__all__ = ["model_description", "SOURCE_FILES"]

#: The C files of ``sources/`` an FMI 2.0 FMU compiles.
SOURCE_FILES = ("model.c", "fismc_core.c", "fmi2.c")


def _version():
    try:
        return version("fismc")
    except PackageNotFoundError:
        return "unknown"


def _g(value):
    return f"{value:.17g}"


def model_description(model, token, kinds=("me", "cs"), stop_time=300.0):
    """The FMI 2.0 model description of ``model`` as UTF-8 bytes.

    Parameters
    ----------
    model : fismc.fmu.sources.FmuModel
    token : str
        The GUID, also compiled into the binary.
    kinds : tuple of {"me", "cs"}
    stop_time : float
        Of the default experiment, s (at most the reference's horizon).
    """
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": model.identifier, "guid": token,
        "description": model.description, "generationTool": f"fismc {_version()}",
        "variableNamingConvention": "structured", "numberOfEventIndicators": "0",
    })  # fmt: skip
    common = {"modelIdentifier": model.identifier, "canGetAndSetFMUstate": "true",
              "canSerializeFMUstate": "true", "canNotUseMemoryManagementFunctions": "true"}  # fmt: skip
    for kind in kinds:
        if kind == "me":
            element = ET.SubElement(root, "ModelExchange", common)
        else:
            element = ET.SubElement(root, "CoSimulation", {
                **common, "canHandleVariableCommunicationStepSize": "true",
                "canInterpolateInputs": "false", "maxOutputDerivativeOrder": "0"})  # fmt: skip
        files = ET.SubElement(element, "SourceFiles")
        for name in SOURCE_FILES:
            ET.SubElement(files, "File", name=name)
    units = ET.SubElement(root, "UnitDefinitions")
    for unit in sorted({v.unit for v in model.variables}):
        ET.SubElement(units, "Unit", name=unit)
    categories = ET.SubElement(root, "LogCategories")
    ET.SubElement(categories, "Category", name="logStatusError",
                  description="errors: bad parameters, illegal calls, divergence")  # fmt: skip
    horizon = model.reference.horizon if model.reference is not None else stop_time
    ET.SubElement(root, "DefaultExperiment", startTime="0", stopTime=_g(min(stop_time, horizon)),
                  stepSize=_g(model.step))  # fmt: skip
    variables = ET.SubElement(root, "ModelVariables")
    index = {}  # (kind, index) -> 1-based position
    for k, v in enumerate(model.variables):
        index[(v.kind, v.index)] = k + 1
    for k, v in enumerate(model.variables):
        attrs = {"name": v.name, "valueReference": str(k), "description": v.description,
                 "causality": v.causality, "variability": v.variability}  # fmt: skip
        if v.kind in ("param", "start", "step"):
            attrs["initial"] = "exact"
        elif v.kind in ("output", "state", "derivative"):
            attrs["initial"] = "calculated"
        scalar = ET.SubElement(variables, "ScalarVariable", attrs)
        real = {"unit": v.unit}
        if v.start is not None:
            real["start"] = _g(v.start)
        if v.kind == "derivative":
            real["derivative"] = str(index[("state", v.index)])
        ET.SubElement(scalar, "Real", real)
    structure = ET.SubElement(root, "ModelStructure")

    def deps(states, inputs):
        found = [index[("state", i)] for i in states] + [index[("input", j)] for j in inputs]
        return " ".join(map(str, sorted(found)))

    outputs = model.of_kind("output")
    if outputs:
        element = ET.SubElement(structure, "Outputs")
        for v in outputs:
            ET.SubElement(element, "Unknown", index=str(index[("output", v.index)]),
                          dependencies=deps(*model.dependencies["out"][v.index]))  # fmt: skip
    derivatives = model.of_kind("derivative")
    if derivatives:
        element = ET.SubElement(structure, "Derivatives")
        for v in derivatives:
            ET.SubElement(element, "Unknown", index=str(index[("derivative", v.index)]),
                          dependencies=deps(*model.dependencies["rhs"][v.index]))  # fmt: skip
    unknowns = sorted(index[(v.kind, v.index)] for v in model.variables
                      if v.kind in ("output", "state", "derivative"))  # fmt: skip
    if unknowns:
        element = ET.SubElement(structure, "InitialUnknowns")
        for i in unknowns:
            ET.SubElement(element, "Unknown", index=str(i))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)
