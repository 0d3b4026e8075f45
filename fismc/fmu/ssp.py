"""Fig. 2 as an SSP 1.0 package: every block its own FMU, wired by signal name.

`export_ssp` writes ``SystemStructure.ssd`` (the blocks as components, the
connections of Fig. 2 from each input to the output of the same name),
``resources/<block>.fmu`` (each block an FMI 2.0 Co-Simulation FMU with its own
compiled model, `export_fmu`) and ``resources/<name>.ssv`` (the loop's tunable
parameters, bound to the system). Any SSP master runs it: fmpy's
(``fmpy.ssp.simulation.simulate_ssp``, which takes the parameter set as an argument)
or ours, `read_ssp` with `fismc.fmu.cosimulate`.

Delay: every connection of an SSP crosses from one FMU to another, so every signal of
Fig. 2 is held over a communication step (`fismc.fmu.cosim`); the loop is the fused
loop only as the step goes to zero, at first order in the step.
"""

import shutil
import tempfile
import uuid
import xml.etree.ElementTree as ET
import zipfile
from copy import copy
from pathlib import Path

import control as ct
import numpy as np

from .block import CoSimFmu, FmuError, names_of, read_fmu
from .cosim import block_states
from .description import _version
from .export import export_fmu

__all__ = ["export_ssp", "read_ssp", "unprefixed", "fmpy_master", "SSP_NS"]

#: The SSP 1.0 namespaces.
SSP_NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
          "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}  # fmt: skip
_FMU_TYPE = "application/x-fmu-sharedlibrary"
for _prefix, _uri in SSP_NS.items():  # the prefixes the written XML uses
    ET.register_namespace(_prefix, _uri)


def _q(prefix, tag):
    return f"{{{SSP_NS[prefix]}}}{tag}"


def _blocks(loop, x0):
    """``(block, its x0)`` of every block of the loop, each carrying the loop's parameters."""
    out = []
    for block, start in zip(loop.syslist, block_states(loop, x0), strict=True):
        block = copy(block)  # the loop's values of the block's parameters, not its defaults
        block.params = {k: loop.params.get(k, v) for k, v in block.params.items()}
        out.append((block, start))
    return out


def _connector(parent, name, kind):
    connector = ET.SubElement(parent, _q("ssd", "Connector"), name=name, kind=kind)
    ET.SubElement(connector, _q("ssc", "Real"))


def _text(value):
    return repr(float(value))


def _system_structure(name, components, connections, stop_time, ssv):
    root = ET.Element(_q("ssd", "SystemStructureDescription"), version="1.0", name=name,
                      generationTool=f"fismc {_version()}")  # fmt: skip
    system = ET.SubElement(root, _q("ssd", "System"), name=name,
                           description="the closed loop of Fig. 2, a block per FMU")  # fmt: skip
    bindings = ET.SubElement(system, _q("ssd", "ParameterBindings"))
    ET.SubElement(bindings, _q("ssd", "ParameterBinding"), source=ssv)
    elements = ET.SubElement(system, _q("ssd", "Elements"))
    for block, model_inputs, model_outputs, params in components:
        component = ET.SubElement(elements, _q("ssd", "Component"), name=block,
                                  type=_FMU_TYPE, source=f"resources/{block}.fmu")  # fmt: skip
        connectors = ET.SubElement(component, _q("ssd", "Connectors"))
        for label in model_inputs:
            _connector(connectors, label, "input")
        for label in model_outputs:
            _connector(connectors, label, "output")
        for label in params:
            _connector(connectors, label, "parameter")
    wires = ET.SubElement(system, _q("ssd", "Connections"))
    for start, signal, end in connections:
        ET.SubElement(wires, _q("ssd", "Connection"), startElement=start, startConnector=signal,
                      endElement=end, endConnector=signal)  # fmt: skip
    ET.SubElement(root, _q("ssd", "DefaultExperiment"), startTime="0", stopTime=_text(stop_time))
    return ET.tostring(root, xml_declaration=True, encoding="UTF-8")


def _parameter_values(name, values):
    root = ET.Element(_q("ssv", "ParameterSet"), version="1.0", name=name)
    parameters = ET.SubElement(root, _q("ssv", "Parameters"))
    for label, value in values:
        parameter = ET.SubElement(parameters, _q("ssv", "Parameter"), name=label)
        ET.SubElement(parameter, _q("ssv", "Real"), value=_text(value))
    return ET.tostring(root, xml_declaration=True, encoding="UTF-8")


def export_ssp(loop, path, x0=None, stop_time=None, step=0.01, name=None):
    """Write a loop of fismc blocks as an SSP 1.0 package of FMI 2.0 Co-Simulation FMUs.

    Parameters
    ----------
    loop : fismc.systems.Case or control.InterconnectedSystem
        A case (``case(5)``) or a loop of fismc blocks whose inputs are all
        wired by name (``closed_loop``); its blocks' names become the components'.
    path : str or Path
        The ``.ssp`` file to write.
    x0 : array_like, optional
        The loop's initial state (a case brings its own; zeros otherwise).
    stop_time : float, optional
        Stop time of the default experiment, s (a case's horizon by default).
    step : float
        Default internal RK4 step of every FMU, s.
    name : str, optional
        The system's name (the loop's by default).

    Returns
    -------
    Path

    Raises
    ------
    ValueError
        If the path does not end in ``.ssp``, or an input of a block is produced by
        no block of the loop (an SSP of Fig. 2 has no outside inputs).

    Examples
    --------
    >>> import tempfile
    >>> from fismc.systems import case
    >>> path = export_ssp(case(5, T=1.0), tempfile.mkdtemp() + '/case5.ssp')  # doctest: +SKIP
    >>> sorted(zipfile.ZipFile(path).namelist())[:2]  # doctest: +SKIP
    ['SystemStructure.ssd', 'resources/case5.ssv']
    """
    path = Path(path)
    if path.suffix != ".ssp":
        raise ValueError(f"path must end in .ssp, got {path}")
    system = getattr(loop, "system", loop)
    if not hasattr(system, "syslist"):
        raise ValueError(f"loop must be a case or a loop of blocks, got {type(loop).__name__}")
    if x0 is None:
        x0 = getattr(loop, "x0", np.zeros(system.nstates))
    x0 = np.asarray(x0, dtype=float).reshape(-1)
    if x0.shape != (system.nstates,):
        raise ValueError(f"x0 must have {system.nstates} entries, got shape {x0.shape}")
    stop_time = float(getattr(loop, "T", 300.0) if stop_time is None else stop_time)
    name = name or system.name
    blocks = _blocks(system, x0)
    producer = {label: b.name for b, _ in blocks for label in b.output_labels}
    connections = []
    for block, _ in blocks:
        for label in block.input_labels:
            if label not in producer:
                raise ValueError(f"input {label!r} of {block.name} is produced by no block "
                                 "of the loop; an SSP of it needs every input wired")  # fmt: skip
            connections.append((producer[label], label, block.name))
    components, values = [], []
    ssv = f"resources/{name}.ssv"
    with tempfile.TemporaryDirectory(prefix="fismc_ssp_") as tmp:
        files = {}
        for block, block_x0 in blocks:
            fmu = export_fmu(block, Path(tmp) / f"{block.name}.fmu", step=step,
                             stop_time=stop_time, fmi="2", kind="cs", x0=block_x0)  # fmt: skip
            files[f"resources/{block.name}.fmu"] = fmu
            params = [v for v in read_fmu(fmu).modelVariables if v.causality == "parameter"
                      and v.variability == "tunable"]  # fmt: skip
            components.append((block.name, block.input_labels, block.output_labels,
                               [v.name for v in params]))  # fmt: skip
            values += [(f"{block.name}.{v.name}", float(v.start)) for v in params]
        ssd = _system_structure(name, components, connections, stop_time, ssv)
        path.parent.mkdir(parents=True, exist_ok=True)
        partial = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}")
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as ssp:
            ssp.writestr("SystemStructure.ssd", ssd)
            ssp.writestr(ssv, _parameter_values(name, values))
            for member, fmu in files.items():
                ssp.write(fmu, member)
        partial.replace(path)
    return path


def read_ssp(path, parameters=None):
    """The components of an SSP 1.0 package, for `fismc.fmu.cosimulate`.

    Every component of the system becomes a `CoSimFmu` named after it, its start
    values set from the system's parameter bindings (then from ``parameters``).
    Signals are named ``element.connector``: an output by its own, an input by the
    output it is connected to, so that `cosimulate` wires the SSD's connections.

    Parameters
    ----------
    path : str or Path
        The ``.ssp`` file.
    parameters : dict, optional
        ``"element.variable" -> value``, over the package's parameter values.

    Returns
    -------
    list of CoSimFmu
        Close them (``close()``) when done; they also close when collected.

    Raises
    ------
    FmuError
        For what this reader does not do (nested systems, connections with a
        transformation or from the system's own connectors, components that are not
        FMUs), an input connected to nothing, or a parameter no component has.

    Examples
    --------
    >>> import tempfile
    >>> from fismc.fmu import cosimulate
    >>> from fismc.systems import case
    >>> ssp = export_ssp(case(5, T=1.0), tempfile.mkdtemp() + '/case5.ssp')  # doctest: +SKIP
    >>> response = cosimulate(read_ssp(ssp), 1.0, 0.01)  # doctest: +SKIP
    >>> 'plant.theta[0]' in response.output_labels  # doctest: +SKIP
    True
    """
    path = Path(path)
    if not zipfile.is_zipfile(path):
        raise FmuError(f"{path} is not an SSP: not a zip archive")
    with zipfile.ZipFile(path) as archive:
        sources, wired, values = _structure(path, archive)
        values.update(parameters or {})
        unknown = sorted(k for k in values if k.partition(".")[0] not in sources)
        if unknown:
            raise FmuError(f"{path}: no component has the parameter {unknown[0]!r}")
        tmp = tempfile.mkdtemp(prefix="fismc_ssp_")
        components = []
        try:
            for element, source in sources.items():
                components.append(_component(path, archive, Path(tmp), element, source,
                                             wired, values))  # fmt: skip
        except BaseException:
            for fmu in components:
                fmu.close()
            raise
        finally:
            shutil.rmtree(tmp, ignore_errors=True)  # each FMU keeps its own extracted copy
    return components


def _structure(path, archive):
    """``(element -> FMU member, (element, input) -> "element.output", parameter values)``."""
    try:
        root = ET.fromstring(archive.read("SystemStructure.ssd"))
    except (KeyError, ET.ParseError) as exc:
        raise FmuError(f"{path}: cannot read SystemStructure.ssd: {exc}") from exc
    system = root.find("ssd:System", SSP_NS)
    if system is None:
        raise FmuError(f"{path}: SystemStructure.ssd has no System")
    values = {}
    for binding in system.findall("ssd:ParameterBindings/ssd:ParameterBinding", SSP_NS):
        values.update(_bound(path, archive, binding))
    sources = {}
    elements = system.find("ssd:Elements", SSP_NS)
    for element in [] if elements is None else elements:
        name = element.get("name")
        if element.tag != _q("ssd", "Component") or element.get("type", _FMU_TYPE) != _FMU_TYPE:
            raise FmuError(f"{path}: element {name!r} is not an FMU component (nested systems "
                           "are not read)")  # fmt: skip
        sources[name] = element.get("source")
    wired = {}
    for c in system.findall("ssd:Connections/ssd:Connection", SSP_NS):
        start, end = c.get("startElement"), c.get("endElement")
        link = f"{start}.{c.get('startConnector')} -> {end}.{c.get('endConnector')}"
        if start is None or end is None:
            raise FmuError(f"{path}: the connection {link} is from or to the system's own "
                           "connectors")  # fmt: skip
        if len(c):
            raise FmuError(f"{path}: the connection {link} has a transformation")
        wired[(end, c.get("endConnector"))] = f"{start}.{c.get('startConnector')}"
    return sources, wired, values


def _component(path, archive, tmp, element, source, wired, values):
    """The `CoSimFmu` of one element, its signals named as `read_ssp` says."""
    fmu_path = tmp / f"{element}.fmu"
    try:
        fmu_path.write_bytes(archive.read(source))
    except KeyError as exc:
        raise FmuError(f"{path}: component {element} has no FMU at {source}") from exc
    start = {k.partition(".")[2]: v for k, v in values.items() if k.partition(".")[0] == element}
    fmu = CoSimFmu(fmu_path, name=element, start_values=start)
    names = names_of(fmu.md)  # the connectors are the FMU's own names
    connector = {label: names.fmu(label) for label in fmu.input_labels}
    missing = [label for label in fmu.input_labels if (element, connector[label]) not in wired]
    if missing:
        fmu.close()
        raise FmuError(f"{path}: input {connector[missing[0]]!r} of {element} is connected "
                       "to nothing")  # fmt: skip
    fmu.input_labels = [wired[(element, connector[label])] for label in fmu.input_labels]
    fmu.output_labels = [f"{element}.{names.fmu(label)}" for label in fmu.output_labels]
    return fmu


def _bound(path, archive, binding):
    """``"element.variable" -> value`` of one parameter binding (its ``.ssv``, or inline)."""
    prefix = binding.get("prefix", "")
    source = binding.get("source")
    if source is not None:
        try:
            sets = [ET.fromstring(archive.read(source))]
        except (KeyError, ET.ParseError) as exc:
            raise FmuError(f"{path}: cannot read the parameter values {source}: {exc}") from exc
    else:
        sets = binding.findall("ssd:ParameterValues/ssv:ParameterSet", SSP_NS)
    out = {}
    for parameter_set in sets:
        for p in parameter_set.findall("ssv:Parameters/ssv:Parameter", SSP_NS):
            real = p.find("ssv:Real", SSP_NS)
            if real is None:
                raise FmuError(f"{path}: parameter {p.get('name')} is not Real")
            out[prefix + p.get("name")] = float(real.get("value"))
    return out


def unprefixed(response):
    """The response of an SSP's co-simulation with its signals named as the blocks name them.

    ``plant.theta[0]`` becomes ``theta[0]`` (each signal of Fig. 2 has one producer), so
    that `fismc.analysis.table3_metrics` and the figures read it as a `simulate` response.

    Parameters
    ----------
    response : control.TimeResponseData
        From `fismc.fmu.cosimulate` of `read_ssp` components.

    Returns
    -------
    control.TimeResponseData

    Raises
    ------
    ValueError
        If two elements produce a signal of the same name.

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> r = ct.TimeResponseData([0.0, 1.0], np.zeros((2, 2)), issiso=False,
    ...                         output_labels=['plant.theta[0]', 'end_effector.p[0]'])
    >>> unprefixed(r).output_labels
    ['theta[0]', 'p[0]']
    """
    labels = [label.partition(".")[2] or label for label in response.output_labels]
    twice = sorted({label for label in labels if labels.count(label) > 1})
    if twice:
        raise ValueError(f"signal {twice[0]!r} is produced by two elements; keep the prefixes")
    return ct.TimeResponseData(response.time, response.outputs, output_labels=labels,
                               issiso=False, sysname=response.sysname,
                               success=response.success, message=response.message)  # fmt: skip


def fmpy_master(path, T, h):
    """fmpy's SSP master (``fmpy.ssp.simulation.simulate_ssp``) on a package of ours.

    fmpy's master takes the parameter values as an argument: the package's own are
    handed to it. It steps every FMU, then copies outputs to inputs (its connectors
    start at 0, so the first step sees zero inputs), and records the values after each
    step under the time before it; the response keeps fmpy's times (add ``h`` for the
    time each value belongs to).

    Parameters
    ----------
    path : str or Path
        An ``.ssp`` written by `export_ssp`.
    T, h : float
        Stop time and communication step, s.

    Returns
    -------
    control.TimeResponseData
        The outputs of every element, named ``element.connector`` as `read_ssp` names them.

    Examples
    --------
    >>> import tempfile
    >>> from fismc.systems import case
    >>> ssp = export_ssp(case(5, T=1.0), tempfile.mkdtemp() + '/case5.ssp')  # doctest: +SKIP
    >>> fmpy_master(ssp, 1.0, 0.01).outputs.shape  # doctest: +SKIP
    (177, 100)
    """
    import fmpy.ssp.ssd as ssd
    from fmpy.ssp.simulation import simulate_ssp

    path = str(path)
    with zipfile.ZipFile(path) as archive:
        _, _, values = _structure(path, archive)
    parameters = ssd.ParameterSet(name="package")
    for name, value in values.items():
        parameters.parameters.append(ssd.Parameter(name=name, type="Real", value=value))
    rows = simulate_ssp(path, stop_time=T, step_size=h, parameter_set=parameters)
    outputs = [f"{e.name}.{c.name}" for e in ssd.read_ssd(path).system.elements
               for c in e.connectors if c.kind == "output"]  # fmt: skip
    return ct.TimeResponseData(rows["time"], np.array([rows[n] for n in outputs]),
                               output_labels=outputs, issiso=False, sysname="fmpy")  # fmt: skip
