"""FMUs from other tools as blocks: Model Exchange as a python-control system,
Co-Simulation as a component stepped by the master of `fismc.fmu.cosim`.

FMI 2.0 and 3.0 FMUs come in alike (`_Calls` hides the difference). The FMU is
extracted and instantiated once (FMPy's lifecycle); the instance is freed when the
block is garbage-collected or the component is closed.
"""

import collections
import shutil
import tempfile
import warnings
import weakref
import xml.etree.ElementTree as ET
import zipfile
import zlib
from ctypes import POINTER, c_double
from pathlib import Path

import control as ct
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

from .cosim import DISCARDED, checked_inputs, checked_step

__all__ = ["FmuError", "FmuSystem", "fmu_block", "CoSimFmu", "read_fmu"]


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
    version = root.get("fmiVersion")
    if version not in VERSIONS:
        raise FmuError(f"{path}: FMI version {version} is not supported (FMI 2.0 and 3.0)")
    try:
        return read_model_description(str(path), validate=False)
    except Exception as exc:
        raise FmuError(f"{path}: cannot read modelDescription.xml: {exc}") from exc


class _Variables(list):
    """FMU variables with their value references, listed once for the calls of every step."""

    def __init__(self, variables):
        super().__init__(variables)
        self.refs = [v.valueReference for v in self]


def _warn_dropped(md, path):
    """Warn of the inputs and outputs that are not Real: they are left out."""
    real = ("Real", "Float64")
    dropped = [f"{v.name} ({v.type})" for v in md.modelVariables
               if v.causality in ("input", "output") and v.type not in real]  # fmt: skip
    if dropped:
        warnings.warn(f"{path}: only Real signals come in; left out: {', '.join(dropped)}",
                      RuntimeWarning, stacklevel=3)  # fmt: skip


def _real_variables(md, causality):
    """The FMU's real variables of one causality ("input", "output")."""
    return _Variables(v for v in md.modelVariables
                      if v.causality == causality and v.type in ("Real", "Float64"))  # fmt: skip


def _named(md, path, names):
    """The FMU's variables of these names; an `FmuError` names the first missing one."""
    by_name = {v.name: v for v in md.modelVariables}
    missing = [n for n in names if n not in by_name]
    if missing:
        raise FmuError(f"{path}: no variable named {missing[0]!r}")
    return _Variables(by_name[n] for n in names)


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


def _get_real(path, fmu, variables):
    """``fmi2GetReal`` (``fmi3GetFloat64``) of ``variables``; a failure names the variable."""
    if _v3(fmu):
        return np.array(_by_variable(path, "fmi3GetFloat64", variables, fmu.getFloat64))
    return np.array(_by_variable(path, "fmi2GetReal", variables, fmu.getReal))


def _set_real(path, fmu, variables, values):
    """``fmi2SetReal`` (``fmi3SetFloat64``); a failure names the variable that caused it."""
    values = [float(v) for v in values]
    if _v3(fmu):
        _by_variable(path, "fmi3SetFloat64", variables, fmu.setFloat64, values)
    else:
        _by_variable(path, "fmi2SetReal", variables, fmu.setReal, values)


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


def _by_variable(path, what, variables, call, values=None):
    """``call(refs[, values])`` at once; if it fails, again one variable at a time to
    name the first one the FMU refuses."""
    refs = variables.refs
    try:
        return call(refs) if values is None else call(refs, values)
    except Exception as exc:
        for k, v in enumerate(variables):
            try:
                call([refs[k]]) if values is None else call([refs[k]], [values[k]])
            except Exception:
                raise FmuError(
                    f"{path}: {what} failed for {v.name!r} (valueReference {refs[k]}): {exc}"
                    f"{_logged(call)}"
                ) from exc
        raise FmuError(f"{path}: {what} failed: {exc}{_logged(call)}") from exc


def _call(path, what, fn, *args, **kwargs):
    try:
        return fn(*args, **kwargs)
    except Exception as exc:
        raise FmuError(f"{path}: {what} failed: {exc}{_logged(fn)}") from exc


def _apply_start_values(fmu, md, path, start_values):
    if not start_values:
        return
    variables = _named(md, path, list(start_values))
    _set_real(path, fmu, variables, start_values.values())


def fmu_block(path, kind="auto", name=None, start_values=None):
    """Turn an FMU into a block.

    Parameters
    ----------
    path : str or Path
        An FMI 2.0 FMU.
    kind : {"auto", "me", "cs"}
        Model Exchange (a continuous `NonlinearIOSystem`) or Co-Simulation (a
        `CoSimFmu` for `fismc.fmu.cosim.cosimulate`); "auto" takes Model
        Exchange when the FMU offers it.
    name : str, optional
        Block name (default: the FMU's model name).
    start_values : dict, optional
        Variable name -> start value, applied before initialization.

    Returns
    -------
    control.NonlinearIOSystem or CoSimFmu
        A Model-Exchange block has the FMU's continuous states as states (its
        initial state is ``block.x0``), its real inputs and outputs as signals.

    Raises
    ------
    FileNotFoundError, FmuError
        For a missing or corrupt file, another FMI version, a kind the FMU does
        not offer, a variable it does not have, or a failing FMI call.

    Examples
    --------
    >>> import tempfile
    >>> from fismc.fmu import export_fmu
    >>> plant = fmu_block(export_fmu('plant', tempfile.mkdtemp() + '/plant.fmu'))
    >>> plant.nstates, plant.input_labels[0], plant.x0[:2].round(4)
    (12, 'tau[0]', array([ 0.    , -0.3113]))
    """
    md = read_fmu(path)
    if kind not in ("auto", "me", "cs"):
        raise ValueError(f"kind must be 'auto', 'me' or 'cs', got {kind!r}")
    if kind == "auto":
        kind = "me" if md.modelExchange is not None else "cs"
    if kind == "me":
        if md.modelExchange is None:
            raise FmuError(f"{path}: the FMU has no Model Exchange interface")
        return _model_exchange_block(Path(path), md, name, start_values)
    if md.coSimulation is None:
        raise FmuError(f"{path}: the FMU has no Co-Simulation interface")
    return CoSimFmu(path, name=name, start_values=start_values)


def _model_exchange_block(path, md, name, start_values):
    if md.numberOfEventIndicators:
        raise FmuError(
            f"{path}: FMUs with event indicators are not supported as continuous "
            f"blocks ({md.numberOfEventIndicators} indicators)"
        )
    nx = md.numberOfContinuousStates
    _warn_dropped(md, path)
    discrete = [v.name for v in _real_variables(md, "input") if v.variability == "discrete"]
    if discrete:
        raise FmuError(
            f"{path}: discrete inputs ({', '.join(discrete)}) can change only at events, "
            "which a continuous block has not; import it as co-simulation (kind='cs')"
        )
    inputs = _real_variables(md, "input")
    outputs = _real_variables(md, "output")
    states = [d.variable.derivative for d in md.derivatives]
    fmu, unzipdir = _load(path, md, "me", name or md.modelName)
    _instantiate(path, fmu, unzipdir)
    _initialize(path, fmu, md, start_values, 0.0)
    v = "fmi3" if _v3(fmu) else "fmi2"
    update = fmu.updateDiscreteStates if _v3(fmu) else fmu.newDiscreteStates
    while True:
        status = _call(path, f"{v}{'UpdateDiscreteStates' if _v3(fmu) else 'NewDiscreteStates'}",
                       update)  # fmt: skip
        if not status[0]:  # new discrete states needed
            break
    if status[4]:  # a time event ahead: a continuous block would step over it
        _release(fmu, unzipdir)
        raise FmuError(
            f"{path}: the FMU has a time event at t = {status[5]:g} s, which a continuous "
            "block cannot stop at; import it as co-simulation (kind='cs')"
        )
    _call(path, f"{v}EnterContinuousTimeMode", fmu.enterContinuousTimeMode)
    x0 = np.zeros(nx)
    if nx:
        _call(path, f"{v}GetContinuousStates", fmu.getContinuousStates, _ptr(x0), nx)
    derivatives = fmu.getContinuousStateDerivatives if _v3(fmu) else fmu.getDerivatives

    def load(t, x, u):
        fmu.setTime(t)
        if nx:
            fmu.setContinuousStates(_ptr(np.ascontiguousarray(x, dtype=float)), nx)
        if inputs:
            _set_real(path, fmu, inputs, u)

    def dynamics(t, x, u, params):
        load(t, x, u)
        dx = np.zeros(nx)
        _call(path, f"{v}GetDerivatives", derivatives, _ptr(dx), nx)
        return dx

    def output(t, x, u, params):
        load(t, x, u)
        return _get_real(path, fmu, outputs)

    sys = FmuSystem(
        dynamics if nx else None,
        output,
        name=name or md.modelName,
        inputs=[v.name for v in inputs],
        outputs=[v.name for v in outputs],
        states=[s.name for s in states] if nx else None,
    )
    sys.x0 = x0
    sys.fmu_source = (str(path), name, dict(start_values or {}))
    weakref.finalize(sys, _release, fmu, unzipdir)
    return sys


class FmuSystem(ct.NonlinearIOSystem):
    """A Model-Exchange FMU as a continuous block (`fmu_block`). It pickles as its path,
    name and start values, so a process pool rebuilds it from the file."""

    def __reduce__(self):
        path, name, start_values = self.fmu_source
        return _rebuilt, (path, name, start_values)

    def __copy__(self):  # a copy in this process shares the instance (python-control copies)
        new = object.__new__(type(self))
        new.__dict__.update(self.__dict__)
        return new

    def __deepcopy__(self, memo):
        return self.__copy__()


def _rebuilt(path, name, start_values):
    return fmu_block(path, kind="me", name=name, start_values=start_values)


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


class CoSimFmu:
    """A Co-Simulation FMU as a component of the master (`fismc.fmu.cosim`).

    Extract and instantiate once, ``reset`` per run, ``close`` (or a ``with``
    block) at the end, as FMPy's efficient loops do.

    Parameters
    ----------
    path : str or Path
    name : str, optional
    start_values : dict, optional
        Variable name -> value, applied at every `reset`.

    Examples
    --------
    >>> import tempfile
    >>> from fismc.fmu import export_fmu
    >>> path = export_fmu('pd', tempfile.mkdtemp() + '/pd.fmu', kind='cs')
    >>> fmu = CoSimFmu(path)
    >>> fmu.reset()
    >>> len(fmu.input_labels), len(fmu.output_labels)
    (42, 12)
    >>> fmu.close()
    """

    def __init__(self, path, name=None, start_values=None):
        self.path = Path(path)
        md = read_fmu(self.path)
        if md.coSimulation is None:
            raise FmuError(f"{self.path}: the FMU has no Co-Simulation interface")
        self.md = md
        self.name = name or md.modelName
        self.start_values = dict(start_values or {})
        _named(md, self.path, list(self.start_values))  # names checked now
        _warn_dropped(md, self.path)
        inputs, outputs = _real_variables(md, "input"), _real_variables(md, "output")
        self.input_labels = [v.name for v in inputs]
        self.output_labels = [v.name for v in outputs]
        self._inputs = inputs
        self._outputs = outputs
        self._fmu, self._unzipdir = _load(self.path, md, "cs", self.name)
        _instantiate(self.path, self._fmu, self._unzipdir)
        self._finalizer = weakref.finalize(self, _release, self._fmu, self._unzipdir)
        self._fresh = True

    def _open(self):
        if not self._finalizer.alive:
            raise FmuError(f"{self.path}: the FMU {self.name} is closed")
        return self._fmu

    def reset(self, t0=0.0):
        """Back to the start: reset, start values, initialization at ``t0``."""
        fmu, path = self._open(), self.path
        if not self._fresh:
            _call(path, "fmiReset", fmu.reset)
        self._fresh = False
        _initialize(path, fmu, self.md, self.start_values, t0)

    def set_inputs(self, u):
        fmu = self._open()
        u = checked_inputs(self.name, u, len(self._inputs))
        if self._inputs:
            _set_real(self.path, fmu, self._inputs, u)

    def outputs(self):
        return _get_real(self.path, self._open(), self._outputs)

    def do_step(self, t, h):
        """One communication step; `fismc.fmu.cosim.DISCARDED` if the FMU discards it."""
        fmu = self._open()
        checked_step(self.name, h)
        try:
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        except Exception as exc:
            if getattr(exc, "status", None) == 2:  # fmi2Discard / fmi3Discard
                return DISCARDED
            raise FmuError(
                f"{self.path}: fmi2DoStep at t = {t:g} s (step {h:g} s) failed: {exc}"
                f"{_logged(fmu.doStep)}"
            ) from exc

    def close(self):
        """Terminate and free the instance, remove the extracted files."""
        self._finalizer()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
