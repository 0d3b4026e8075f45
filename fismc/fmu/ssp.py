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

At over 400 lines it stays whole: writing an SSP and reading one share the format's
namespaces and the layout of its system description.
"""

import shutil
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from copy import copy
from pathlib import Path

import control as ct
import numpy as np

from .._files import write_file
from ._description import _version
from .co_simulation import CoSimFmu
from .cosim import block_states
from .export import export_fmu
from .loading import FmuError, names_of, read_fmu

__all__ = ["export_ssp", "read_ssp", "SspError", "unprefixed", "fmpy_master", "SSP_NS",
           "MAX_SSP_XML_BYTES"]  # fmt: skip

#: The largest ``.ssd`` or ``.ssv`` `read_ssp` reads, bytes (parsing takes tens of times
#: its size in memory); an FMU inside is bounded as any FMU (`fismc.fmu.loading`).
MAX_SSP_XML_BYTES = 32 * 2**20

#: The SSP 1.0 namespaces.
SSP_NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
          "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}  # fmt: skip
_FMU_TYPE = "application/x-fmu-sharedlibrary"
for _prefix, _uri in SSP_NS.items():  # the prefixes the written XML uses
    ET.register_namespace(_prefix, _uri)


class SspError(FmuError):
    """An SSP package `read_ssp` cannot read or does not support; the message names the
    file, the element and the value.

    Examples
    --------
    >>> issubclass(SspError, FmuError)
    True
    """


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

        def write(partial):
            with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as ssp:
                ssp.writestr("SystemStructure.ssd", ssd)
                ssp.writestr(ssv, _parameter_values(name, values))
                for member, fmu in files.items():
                    ssp.write(fmu, member)

        write_file(path, write)  # whole or not at all; a full disk names the path
    return path


def read_ssp(path, parameters=None):
    """The components of an SSP 1.0 package, for `fismc.fmu.cosimulate`.

    Every component of the system becomes a `CoSimFmu` named after it, its start
    values set from its own parameter bindings, then the system's (which take precedence,
    SSP 1.0 §5), then ``parameters``. An input connected to nothing keeps its start value.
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
    SspError
        For what this reader does not do (nested systems, connections with a
        transformation or from the system's own connectors, components that are not
        FMUs, parameters that are not Real), and for a malformed package: an XML file
        larger than `MAX_SSP_XML_BYTES` or broken, two components of one name, a
        connection to an element or connector that does not exist or without a
        connector, an input wired twice or to nothing, a parameter value that is not a
        finite number, a parameter no component has. Each names the file, the element
        and the value.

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
        raise SspError(f"{path} is not an SSP: not a zip archive")
    with zipfile.ZipFile(path) as archive:
        sources, wired, values = _structure(path, archive)
        values.update(parameters or {})
        unknown = sorted(k for k in values if k.partition(".")[0] not in sources)
        if unknown:
            raise SspError(f"{path}: no component has the parameter {unknown[0]!r}"
                           + ("" if "." in unknown[0] else " (a parameter of the system's own "
                              "connectors, which are not read)"))  # fmt: skip
        tmp = tempfile.mkdtemp(prefix="fismc_ssp_")
        components = []
        try:
            for element, source in sources.items():
                components.append(_component(path, archive, Path(tmp), element, source,
                                             wired, values))  # fmt: skip
            _wire(path, components, wired)
        except BaseException:
            for fmu in components:
                fmu.close()
            raise
        finally:
            shutil.rmtree(tmp, ignore_errors=True)  # each FMU keeps its own extracted copy
    return components


def _xml(path, archive, member, what):
    """The root element of the XML ``member`` of the archive, read within
    `MAX_SSP_XML_BYTES`; an `SspError` naming it if it is missing, too large or broken."""
    try:
        info = archive.getinfo(member)
    except KeyError:
        raise SspError(f"{path}: {what} {member} is not in the package") from None
    with archive.open(info) as f:  # the header's size may lie: read one byte past the bound
        data = f.read(MAX_SSP_XML_BYTES + 1)
    if len(data) > MAX_SSP_XML_BYTES:
        raise SspError(f"{path}: {member} is larger than {MAX_SSP_XML_BYTES / 2**20:.0f} MiB "
                       "(fismc.fmu.ssp.MAX_SSP_XML_BYTES)")  # fmt: skip
    try:
        return ET.fromstring(data)
    except ET.ParseError as exc:
        raise SspError(f"{path}: cannot read {member}: {exc}") from None


def _structure(path, archive):
    """``(element -> FMU member, {(element, input): (connection, "element.output")},
    parameter values)``."""
    root = _xml(path, archive, "SystemStructure.ssd", "the system structure")
    system = root.find("ssd:System", SSP_NS)
    if system is None:
        raise SspError(f"{path}: SystemStructure.ssd has no System")
    values = {}
    for binding in root.iter(_q("ssd", "ParameterBinding")):
        if binding.find("ssd:ParameterMapping", SSP_NS) is not None:
            raise SspError(f"{path}: a parameter binding has a ParameterMapping (.ssm), "
                           "which is not read")  # fmt: skip
    sources = {}
    elements = system.find("ssd:Elements", SSP_NS)
    for element in [] if elements is None else elements:
        name, source = element.get("name"), element.get("source")
        if element.tag != _q("ssd", "Component") or element.get("type", _FMU_TYPE) != _FMU_TYPE:
            raise SspError(f"{path}: element {name!r} is not an FMU component (nested systems "
                           "are not read)")  # fmt: skip
        if not name or not source:
            raise SspError(f"{path}: a component has no {'name' if not name else 'source'} "
                           f"(name {name!r}, source {source!r})")  # fmt: skip
        if name in sources:
            raise SspError(f"{path}: two components are named {name!r}")
        sources[name] = source
        for binding in element.findall("ssd:ParameterBindings/ssd:ParameterBinding", SSP_NS):
            values.update({f"{name}.{k}": v for k, v in _bound(path, archive, binding).items()})
    # the system's bindings over the components' own: the higher level takes precedence
    for binding in system.findall("ssd:ParameterBindings/ssd:ParameterBinding", SSP_NS):
        values.update(_bound(path, archive, binding))
    wired = {}
    for c in system.findall("ssd:Connections/ssd:Connection", SSP_NS):
        ends = [c.get(k) for k in ("startElement", "startConnector", "endElement",
                                   "endConnector")]  # fmt: skip
        start, start_connector, end, end_connector = ends
        link = f"{start}.{start_connector} -> {end}.{end_connector}"
        if start is None or end is None:
            raise SspError(f"{path}: the connection {link} is from or to the system's own "
                           "connectors")  # fmt: skip
        if start_connector is None or end_connector is None:
            raise SspError(f"{path}: the connection {link} names no connector at its "
                           f"{'start' if start_connector is None else 'end'}")  # fmt: skip
        for element in (start, end):
            if element not in sources:
                raise SspError(f"{path}: the connection {link} names the element {element!r}, "
                               "which is not a component of the system")  # fmt: skip
        if len(c):
            raise SspError(f"{path}: the connection {link} has a transformation")
        if (end, end_connector) in wired:
            raise SspError(f"{path}: input {end}.{end_connector} is wired twice: "
                           f"{wired[(end, end_connector)][0]} and {link}")  # fmt: skip
        wired[(end, end_connector)] = (link, f"{start}.{start_connector}")
    return sources, wired, values


def _component(path, archive, tmp, element, source, wired, values):
    """The `CoSimFmu` of one element, its outputs named ``element.connector``."""
    fmu_path = tmp / f"{element}.fmu"
    try:
        info = archive.getinfo(source)
    except KeyError:
        raise SspError(f"{path}: component {element} has no FMU at {source}") from None
    with archive.open(info) as f, open(fmu_path, "wb") as out:
        shutil.copyfileobj(f, out)  # streamed: the FMU's own bounds apply when it is read
    start = {k.partition(".")[2]: v for k, v in values.items() if k.partition(".")[0] == element}
    inputs = [v.name for v in read_fmu(fmu_path).modelVariables if v.causality == "input"]
    connected = [name for name in inputs if (element, name) in wired]  # the rest keep
    # their start values, as the standard has it
    fmu = CoSimFmu(fmu_path, name=element, start_values=start,
                   inputs=None if connected == inputs else connected)  # fmt: skip
    names = names_of(fmu.md)  # the connectors are the FMU's own names
    fmu.output_labels = [f"{element}.{names.fmu(label)}" for label in fmu.output_labels]
    return fmu


def _wire(path, components, wired):
    """Name each input of ``components`` by the output wired to it (``element.connector``),
    so that `cosimulate` follows the SSD's connections; an `SspError` for a connection to
    a connector that no component has."""
    connectors = {fmu.name: [names_of(fmu.md).fmu(label) for label in fmu.input_labels]
                  for fmu in components}  # fmt: skip
    outputs = {label for fmu in components for label in fmu.output_labels}
    for (end, connector), (link, start) in wired.items():
        if connector not in connectors[end]:
            raise SspError(f"{path}: the connection {link} ends at {connector!r}, which is "
                           f"not an input of {end} (its inputs: "
                           f"{', '.join(connectors[end]) or 'none'})")  # fmt: skip
        if start not in outputs:
            element, _, connector = start.partition(".")
            raise SspError(f"{path}: the connection {link} starts at {connector!r}, which "
                           f"is not an output of {element}")  # fmt: skip
    for fmu in components:
        fmu.input_labels = [wired[(fmu.name, c)][1] for c in connectors[fmu.name]]


def _bound(path, archive, binding):
    """``"element.variable" -> value`` of one parameter binding (its ``.ssv``, or inline)."""
    prefix = binding.get("prefix", "")
    source = binding.get("source")
    if source is not None:
        sets, where = [_xml(path, archive, source, "the parameter values")], source
    else:
        sets = binding.findall("ssd:ParameterValues/ssv:ParameterSet", SSP_NS)
        where = "SystemStructure.ssd"
    out = {}
    for parameter_set in sets:
        for p in parameter_set.findall("ssv:Parameters/ssv:Parameter", SSP_NS):
            name = p.get("name")
            if not name:
                raise SspError(f"{path}: {where}: a parameter has no name")
            out[prefix + name] = _value(f"{path}: {where}: parameter {name}", p)
    return out


#: The parameter types `read_ssp` reads: the value's text -> the start value.
_BOOLEAN = {"true": True, "false": False, "1": True, "0": False}
_TYPES = {"Real": float, "Integer": int, "Boolean": _BOOLEAN.__getitem__}


def _value(what, parameter):
    """The start value of an ``ssv:Parameter``; an `SspError` starting with ``what`` for
    a type not read or a value that is not one of its type."""
    typed = [child for child in parameter if child.tag.rpartition("}")[2] in _TYPES]
    if not typed:
        kinds = ", ".join(child.tag.rpartition("}")[2] for child in parameter) or "no value"
        raise SspError(f"{what} is {kinds}: only {', '.join(_TYPES)} parameters are read")
    kind, text = typed[0].tag.rpartition("}")[2], typed[0].get("value")
    try:
        value = _TYPES[kind](text)
    except (TypeError, ValueError, KeyError):
        raise SspError(f"{what} has the value {text!r}, which is not a {kind}") from None
    if kind == "Real" and not np.isfinite(value):
        raise SspError(f"{what} is {text}, not finite")
    return value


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
