"""The life of an FMU from another tool: its archive checked and read (`read_fmu`), extracted,
loaded and instantiated (FMI 2.0 and 3.0 alike), its calls checked and its log kept, its
errors named (`FmuError`), and its instance freed.
"""

import collections
import shutil
import tempfile
import xml.etree.ElementTree as ET
import zipfile
import zlib
from ctypes import POINTER, c_double
from pathlib import Path

import fmpy
import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import (
    FMU2Model,
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.fmi3 import FMU3Model, FMU3Slave

from ._signals import NameMap, Signals, refuse_unsupported, size

__all__ = ["FmuError", "read_fmu", "names_of"]


class FmuError(RuntimeError):
    """An FMU could not be read, instantiated or stepped; the message names file and call.

    Examples
    --------
    >>> import tempfile
    >>> bad = tempfile.mkdtemp() + '/bad.fmu'
    >>> _ = open(bad, 'w').write('not a zip')
    >>> try:
    ...     read_fmu(bad)
    ... except FmuError as exc:
    ...     print(str(exc).endswith('is not an FMU: not a zip archive'))
    ...
    True
    """


#: The FMI versions that come in, with the folder of their Linux binary.
VERSIONS = {"2.0": "linux64", "3.0": "x86_64-linux"}


def read_fmu(path):
    """The model description of an FMI 2.0 or 3.0 FMU, with clear errors for bad files.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    fmpy.model_description.ModelDescription

    Raises
    ------
    FileNotFoundError, FmuError

    Examples
    --------
    >>> import tempfile
    >>> from fismc.fmu import export_fmu
    >>> md = read_fmu(export_fmu('observer', tempfile.mkdtemp() + '/observer.fmu'))
    >>> md.fmiVersion, md.modelName
    ('2.0', 'fismc_observer')
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no FMU at {path}")
    if not zipfile.is_zipfile(path):
        raise FmuError(f"{path} is not an FMU: not a zip archive")
    try:
        with zipfile.ZipFile(path) as fmu:
            _check_members(path, fmu.infolist())
            root = ET.fromstring(fmu.read("modelDescription.xml"))
    except (KeyError, ET.ParseError, zipfile.BadZipFile, zlib.error) as exc:
        raise FmuError(f"{path}: cannot read modelDescription.xml: {exc}") from exc
    if root.tag != "fmiModelDescription":
        raise FmuError(f"{path}: modelDescription.xml's root element is <{root.tag}>, not "
                       "<fmiModelDescription>: not an FMI model description")  # fmt: skip
    version = root.get("fmiVersion")
    if version not in VERSIONS:
        raise FmuError(f"{path}: FMI version {version} is not supported (FMI 2.0 and 3.0)")
    try:
        return read_model_description(str(path), validate=False)
    except Exception as exc:
        raise FmuError(f"{path}: cannot read modelDescription.xml: {exc}") from exc


def names_of(md):
    """The `NameMap` of a model description's variables (the same for every call)."""
    return NameMap(v.name for v in md.modelVariables)


def _named(md, path, names):
    """The FMU's variables of these names (the FMU's or their signal names); an `FmuError`
    names the first missing one."""
    by_name = {v.name: v for v in md.modelVariables}
    mapped = names_of(md)
    missing = [n for n in names if mapped.fmu(n) not in by_name]
    if missing:
        raise FmuError(f"{path}: no variable named {missing[0]!r}")
    return [by_name[mapped.fmu(n)] for n in names]


def _signals(path, md, variables, what, keyword):
    """`Signals` of ``variables``; a String, Binary or Clock one is an `FmuError` that says
    how to leave it out (the ``keyword`` argument)."""
    message = refuse_unsupported(path, variables, what)
    if message:
        raise FmuError(f"{message}; list the others with {keyword}=[...]")
    return Signals(variables, md.fmiVersion, names_of(md))


def _chosen(path, md, names, causality, keyword):
    """The variables a block reads or writes: the FMU's of ``causality`` by default, or
    those named; a named input must be an input or a tunable parameter."""
    if names is None:
        variables = [v for v in md.modelVariables if v.causality == causality]
    else:
        variables = _named(md, path, list(names))
    if causality == "input":
        fixed = [v.name for v in variables if v.causality != "input" and v.variability != "tunable"]
        if fixed:
            raise FmuError(f"{path}: {fixed[0]} cannot change during a run: only inputs and "
                           "tunable parameters can be inputs")  # fmt: skip
    return _signals(path, md, variables, causality, keyword)


def _failure(path):
    """The ``fail`` callback of `Signals`: an `FmuError` that names the file, the FMI
    function, the variable and what the FMU logged."""

    def fail(function, variable, exc, call):
        if isinstance(variable, list):  # no one variable can be named: all that were asked
            asked = ", ".join(f"{v.name!r} ({v.valueReference})" for v in variable)
            which = f" asking for {asked}; none can be named alone"
        else:
            which = f" for {variable.name!r} (valueReference {variable.valueReference})"
        return FmuError(f"{path}: {function} failed{which}: {exc}{_logged(call)}")

    return fail


#: The largest ``modelDescription.xml`` read (parsing takes tens of times its size in
#: memory), and the most an FMU may extract to, bytes.
MAX_DESCRIPTION_BYTES = 32 * 2**20


MAX_EXTRACTED_BYTES = 4 * 2**30


def _check_members(path, members):
    """`FmuError` for an archive that must not be extracted: a member outside the FMU's
    folder, a description or a whole too large to unpack."""
    for info in members:
        parts = Path(info.filename).parts
        if info.filename.startswith(("/", "\\")) or ".." in parts or ":" in info.filename:
            raise FmuError(f"{path}: member {info.filename!r} lies outside the FMU's folder")
        if info.filename == "modelDescription.xml" and info.file_size > MAX_DESCRIPTION_BYTES:
            raise FmuError(f"{path}: modelDescription.xml is {info.file_size / 2**20:.0f} MiB; "
                           f"the limit is {MAX_DESCRIPTION_BYTES / 2**20:.0f} MiB "
                           "(fismc.fmu.block.MAX_DESCRIPTION_BYTES)")  # fmt: skip
    total = sum(info.file_size for info in members)
    if total > MAX_EXTRACTED_BYTES:
        raise FmuError(f"{path}: unpacks to {total / 2**30:.1f} GiB; the limit is "
                       f"{MAX_EXTRACTED_BYTES / 2**30:.0f} GiB "
                       "(fismc.fmu.block.MAX_EXTRACTED_BYTES)")  # fmt: skip


def _load(path, md, kind, name):
    """Extract the FMU and load its binary as an ``FMU2Model`` or ``FMU2Slave``.

    A missing binary or one that does not load is an `FmuError` that names it;
    the extracted files are removed then.
    """
    interface = md.modelExchange if kind == "me" else md.coSimulation
    unzipdir = tempfile.mkdtemp(prefix="fismc-fmu-")
    try:
        extract(str(path), unzipdir=unzipdir)
    except (zipfile.BadZipFile, zlib.error, OSError, ValueError) as exc:  # e.g. a member's CRC
        shutil.rmtree(unzipdir, ignore_errors=True)
        raise FmuError(f"{path}: cannot extract it: {exc}") from exc
    folder = VERSIONS[md.fmiVersion]
    binary = Path(unzipdir, "binaries", folder, interface.modelIdentifier + ".so")
    try:
        if not binary.is_file():
            raise FmuError(
                f"{path}: no binary for this platform (binaries/{folder}/{binary.name} is "
                "missing); build it from its sources/, e.g. with fmpy.build.build_platform_binary"
            )
        v3 = md.fmiVersion == "3.0"
        cls = (FMU3Model if v3 else FMU2Model) if kind == "me" else (FMU3Slave if v3 else FMU2Slave)
        try:
            fmu = cls(guid=md.guid, unzipDirectory=unzipdir,
                      modelIdentifier=interface.modelIdentifier, instanceName=name)  # fmt: skip
        except Exception as exc:
            raise FmuError(f"{path}: cannot load binaries/{folder}/{binary.name}: {exc}") from exc
    except BaseException:
        shutil.rmtree(unzipdir, ignore_errors=True)
        raise
    return fmu, unzipdir


#: The most recent messages of an FMU that an `FmuError` quotes.
LOGGED = 8


def _listen(fmu):
    """Callbacks whose logger keeps the FMU's messages (``fmu.fismc_log``) for `FmuError`."""
    fmu.fismc_log = log = collections.deque(maxlen=LOGGED)

    def logger(env, name, status, category, message):
        log.append((message or b"").decode("utf-8", "replace"))

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
    # not fmpy's addLoggerProxy: its target is global to the process, and would outlive us;
    # a message with printf arguments is kept as its format text
    fmu.fismc_callbacks = (callbacks, logger)  # alive as long as the instance
    return callbacks


def _logged(fn):
    """``"; the FMU logged: ..."`` for the FMU a bound method belongs to, or ""."""
    log = getattr(getattr(fn, "__self__", None), "fismc_log", None)
    if not log:
        return ""
    text = " | ".join(log)
    log.clear()
    return f"; the FMU logged: {text}"


def _listen3(fmu):
    """The FMI 3.0 logger that keeps the FMU's messages for `FmuError`."""
    fmu.fismc_log = log = collections.deque(maxlen=LOGGED)

    def logger(env, status, category, message):
        log.append((message or b"").decode("utf-8", "replace"))

    return logger


def _v3(fmu):
    return isinstance(fmu, FMU3Model | FMU3Slave)


def _instantiate(path, fmu, unzipdir):
    """``fmi*Instantiate``; on failure the library is unloaded and the files removed."""
    try:
        if _v3(fmu):
            _call(path, "fmi3Instantiate", fmu.instantiate, logMessage=_listen3(fmu))
        else:
            _call(path, "fmi2Instantiate", fmu.instantiate, False, _listen(fmu))
    except FmuError:
        try:
            fmu.freeLibrary()
        finally:
            shutil.rmtree(unzipdir, ignore_errors=True)
        raise


def _initialize(path, fmu, md, start_values, t0):
    """Start values, then initialization at ``t0``, in either FMI version."""
    if _v3(fmu):
        _apply_start_values(fmu, md, path, start_values)
        _call(path, "fmi3EnterInitializationMode", fmu.enterInitializationMode, None, t0)
        _call(path, "fmi3ExitInitializationMode", fmu.exitInitializationMode)
        return
    _call(path, "fmi2SetupExperiment", fmu.setupExperiment, None, t0)
    _apply_start_values(fmu, md, path, start_values)
    _call(path, "fmi2EnterInitializationMode", fmu.enterInitializationMode)
    _call(path, "fmi2ExitInitializationMode", fmu.exitInitializationMode)


def _call(path, what, fn, *args, **kwargs):
    try:
        return fn(*args, **kwargs)
    except Exception as exc:
        raise FmuError(f"{path}: {what} failed: {exc}{_logged(fn)}") from exc


def _apply_start_values(fmu, md, path, start_values):
    """Start values by name; an array's value is all its entries, row-major."""
    if not start_values:
        return
    signals = _signals(path, md, _named(md, path, list(start_values)), "start value",
                       "start_values")  # fmt: skip
    values = [np.ravel(np.asarray(v, dtype=float)) for v in start_values.values()]
    for variable, value in zip(signals.variables, values, strict=True):
        if value.size != size(variable):
            raise FmuError(f"{path}: the start value of {variable.name} needs {size(variable)} "
                           f"entries, got {value.size}")  # fmt: skip
    signals.set(fmu, np.concatenate(values), _failure(path))


def _interfaces(path, md):
    """An `FmuError` for an FMU that offers neither Model Exchange nor Co-Simulation."""
    if md.modelExchange is None and md.coSimulation is None:
        if getattr(md, "scheduledExecution", None) is not None:
            raise FmuError(f"{path}: the FMU offers only Scheduled Execution (FMI 3.0), "
                           "which fismc does not support: it needs Model Exchange or "
                           "Co-Simulation")  # fmt: skip
        raise FmuError(f"{path}: the FMU offers neither Model Exchange nor Co-Simulation")


def _renamed(names, variables, md):
    """``{FMU name: signal name}`` of the block's signals and states that python-control
    could not take as they are (`fismc.fmu._signals.NameMap`)."""
    used = {v.name for v in variables} | {d.variable.derivative.name for d in md.derivatives}
    return {k: v for k, v in names.renamed().items() if k in used}


def _repr_names(text, renamed):
    """A block's repr, with its renamed signals (FMU name -> signal name) after it."""
    if not renamed:
        return text
    pairs = ", ".join(f"{k!r} -> {v!r}" for k, v in renamed.items())
    return f"{text}\nFMU names: {pairs}"


def _ptr(array):
    return array.ctypes.data_as(POINTER(c_double))


def _release(fmu, unzipdir):
    try:
        try:
            fmu.terminate()
        except Exception:  # noqa: BLE001, S110 - an instance in error may refuse it; free it
            pass
        fmu.freeInstance()
        fmu.freeLibrary()
    finally:
        shutil.rmtree(unzipdir, ignore_errors=True)
