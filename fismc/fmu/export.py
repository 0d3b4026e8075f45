"""Export a fismc block as an FMI 2.0 Co-Simulation FMU (with pythonfmu).

The FMU holds a generated script whose class derives from `fismc.fmu.slave.BlockSlave`,
and a JSON spec of the block; it runs in a Python that has fismc installed
(pythonfmu embeds the interpreter). After building, the model description is
completed with the units of every variable (``UnitDefinitions``), the initial
unknowns FMI 2.0 asks for, and a default experiment, so that
``fmpy.validation.validate_fmu`` reports nothing.
"""

import io
import json
import tempfile
import uuid
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from pythonfmu.builder import FmuBuilder

from .blocks import build_block
from .slave import SPEC_FILE
from .variables import block_variables

__all__ = ["export_fmu"]

_SCRIPT = '''"""FMU of the fismc block {block!r}: {description}."""

from fismc.fmu.slave import BlockSlave, hold_namespace

hold_namespace(globals())  # balances a release by the PythonFMU binary, see hold_namespace


class {identifier}(BlockSlave):
    """{description}"""
'''


def export_fmu(block, path, kwargs=None, step=0.01, stop_time=300.0):
    """Write block ``block`` as an FMI 2.0 Co-Simulation FMU.

    Parameters
    ----------
    block : str
        One of `fismc.fmu.blocks.EXPORTABLE`: ``"plant"``, ``"observer"``,
        ``"fismc"``, ``"pd"``, ``"pid_smc"`` or ``"case1"`` ... ``"case5"``.
    path : str or Path
        The ``.fmu`` file to write.
    kwargs : dict, optional
        Arguments of the block factory, e.g. ``{"delta": 0.1}`` for the plant
        or ``{"Kp": 10.0}`` for the FISMC (checked as the block checks them).
    step : float
        Default of the FMU's internal RK4 step (parameter ``step``), s.
    stop_time : float
        Stop time of the FMU's default experiment, s.

    Returns
    -------
    Path
    """
    path = Path(path)
    if path.suffix != ".fmu":
        raise ValueError(f"path must end in .fmu, got {path}")
    if not step > 0:
        raise ValueError(f"step must be > 0, got {step}")
    sys, x0, description = build_block(block, kwargs)  # bad arguments fail here, clearly
    identifier = f"fismc_{block}"
    with tempfile.TemporaryDirectory(prefix="fismc_fmu_") as tmp:
        tmp = Path(tmp)
        # a module name of its own: FMUs of one block can run side by side in one process
        script = tmp / f"{identifier}_{uuid.uuid4().hex[:12]}.py"
        script.write_text(
            _SCRIPT.format(block=block, description=description, identifier=identifier)
        )
        spec = tmp / SPEC_FILE
        spec.write_text(json.dumps({"block": block, "kwargs": kwargs or {}, "step": step}))
        path.parent.mkdir(parents=True, exist_ok=True)
        FmuBuilder.build_FMU(script, dest=path, project_files=[spec])
    _complete_model_description(path, block_variables(sys, x0, step), step, stop_time)
    return path


def _complete_model_description(path, variables, step, stop_time):
    with zipfile.ZipFile(path) as fmu:
        members = {name: fmu.read(name) for name in fmu.namelist()}
    root = ET.fromstring(members["modelDescription.xml"])
    units = sorted({v.unit for v in variables})
    unit_defs = ET.Element("UnitDefinitions")
    for unit in units:
        ET.SubElement(unit_defs, "Unit", name=unit)
    position = list(root).index(root.find("CoSimulation")) + 1
    root.insert(position, unit_defs)
    if root.find("DefaultExperiment") is None:
        experiment = ET.Element(
            "DefaultExperiment", startTime="0", stopTime=f"{stop_time:g}", stepSize=f"{step:g}"
        )
        root.insert(list(root).index(root.find("ModelVariables")), experiment)
    scalars = root.find("ModelVariables").findall("ScalarVariable")
    if len(scalars) != len(variables):
        raise RuntimeError(f"{path}: {len(scalars)} FMU variables, {len(variables)} expected")
    for scalar, var in zip(scalars, variables, strict=True):
        if scalar.get("name") != var.name:
            raise RuntimeError(f"{path}: variable {scalar.get('name')} where {var.name} expected")
        scalar.find("Real").set("unit", var.unit)
    structure = root.find("ModelStructure")
    outputs = structure.find("Outputs")
    if outputs is not None:
        initial = ET.SubElement(structure, "InitialUnknowns")
        for unknown in outputs.findall("Unknown"):
            ET.SubElement(initial, "Unknown", index=unknown.get("index"))
    ET.indent(root)
    members["modelDescription.xml"] = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as fmu:
        for name, data in members.items():
            fmu.writestr(name, data)
    path.write_bytes(buffer.getvalue())
