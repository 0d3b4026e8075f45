"""FMUs from other tools as blocks: Model Exchange as a python-control system,
Co-Simulation as a component stepped by the master of `fismc.fmu.cosim`.

FMI 2.0 and 3.0 FMUs come in alike (`_Calls` hides the difference). The FMU is
extracted and instantiated once (FMPy's lifecycle); the instance is freed when the
block is garbage-collected or the component is closed.
"""

import collections
import math
import shutil
import tempfile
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

from ..systems.hybrid import FmuEvent
from .cosim import Stop, checked_inputs, checked_step, checked_time
from .signals import REAL, NameMap, Signals, block_name, flat_labels, refuse_unsupported, size

__all__ = ["FmuError", "FmuSystem", "FmuEvent", "FmuEvents", "fmu_block", "CoSimFmu", "read_fmu"]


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


def fmu_block(path, kind="auto", name=None, start_values=None, outputs=None, inputs=None):
    """Turn an FMU into a block.

    Parameters
    ----------
    path : str or Path
        An FMI 2.0 or 3.0 FMU.
    kind : {"auto", "me", "cs"}
        Model Exchange (a `FmuSystem` for `fismc.systems.simulate`) or Co-Simulation (a
        `CoSimFmu` for `fismc.fmu.cosim.cosimulate`); "auto" takes Model Exchange when
        the FMU offers it.
    name : str, optional
        Block name (default: the FMU's model name).
    start_values : dict, optional
        Variable name -> start value (all entries of an array, row-major), applied
        before initialization.
    outputs : list of str, optional
        The variables the block records as its outputs, of any causality (outputs,
        locals, parameters), as fmpy's ``output=``; the FMU's outputs by default.
    inputs : list of str, optional
        The variables the block sets: inputs, or tunable parameters (which then change
        during a run); the FMU's inputs by default.

    Returns
    -------
    FmuSystem or CoSimFmu
        Signals of every numeric type and FMI 3.0 arrays come in as floats
        (`fismc.fmu.signals`). A Model-Exchange block has the FMU's continuous
        states as states (its initial state is ``block.x0``); its events are handled
        by `fismc.systems.simulate` (`FmuSystem`).

    Raises
    ------
    FileNotFoundError, FmuError
        For a missing or corrupt file, another FMI version, a kind the FMU does
        not offer, a variable it does not have, a String signal, or a failing FMI call.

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
    _interfaces(path, md)
    if kind == "auto":
        kind = "me" if md.modelExchange is not None else "cs"
    if kind == "me":
        if md.modelExchange is None:
            raise FmuError(f"{path}: the FMU has no Model Exchange interface")
        return _model_exchange_block(Path(path), md, name, start_values, outputs, inputs)
    return CoSimFmu(path, name=name, start_values=start_values, outputs=outputs, inputs=inputs)


#: The most event iterations (``fmi2NewDiscreteStates`` / ``fmi3UpdateDiscreteStates``
#: calls) at one event instant before the FMU is said not to settle.
MAX_EVENT_ITERATIONS = 1000


class FmuEvents:
    """The event handling of one Model-Exchange FMU instance, as `fismc.systems.simulate`
    drives it: event indicators, time events, step events, discrete inputs, stops.

    Discrete inputs (and tunable parameters given as inputs) are set only in event
    mode: the block holds the value they had at the last event, and a change of the
    signal at a step's end is an event of kind "input" there.
    """

    def __init__(self, path, fmu, md, start_values, discrete):
        self.path, self.fmu, self.md = path, fmu, md
        self.start_values = start_values
        self.discrete = discrete  # Signals of the discrete inputs
        self.v = "fmi3" if _v3(fmu) else "fmi2"
        self.nx = md.numberOfContinuousStates
        self.nz = md.numberOfEventIndicators
        # fmpy reads FMI 2.0's completedIntegratorStepNotNeeded into this, negated
        self.needs_step = bool(md.modelExchange.needsCompletedIntegratorStep)
        self.pending = discrete.starts()  # the discrete inputs last loaded: at first, the
        # description's start values (an enumeration's 0 may be no legal value)
        self.applied = None  # and those set at the last event
        self.next_time = math.inf
        self.fresh = True

    @property
    def active(self):
        """Whether a run must handle this FMU's events (else it is a continuous block)."""
        return bool(self.nz or self.discrete.size or self.needs_step or
                    math.isfinite(self.next_time))  # fmt: skip

    def start(self, t0):
        """Reset (after the first run), start values, initialization at ``t0`` and the
        first event iteration; the continuous states to start from."""
        fmu, path, v = self.fmu, self.path, self.v
        if not self.fresh:
            _call(path, f"{v}Reset", fmu.reset)
        self.fresh = False
        _initialize(path, fmu, self.md, self.start_values, t0)
        if self._iterate(t0):
            raise FmuError(f"{path}: the FMU asked to stop during initialization at t = {t0:g} s")
        _call(path, f"{v}EnterContinuousTimeMode", fmu.enterContinuousTimeMode)
        return self.states()

    def _vector(self, name, n):
        """``fmi*<name>`` of ``n`` values (e.g. "GetContinuousStates") as an array."""
        values = np.zeros(n)
        if n:
            method = name[0].lower() + name[1:]
            _call(self.path, self.v + name, getattr(self.fmu, method), _ptr(values), n)
        return values

    def states(self):
        return self._vector("GetContinuousStates", self.nx)

    def indicators(self):
        """The event indicators at the point last loaded."""
        return self._vector("GetEventIndicators", self.nz)

    def completed_step(self):
        """``(enter event mode, stop)`` after an accepted step (False, False if not needed)."""
        if not self.needs_step:
            return False, False
        return _call(self.path, f"{self.v}CompletedIntegratorStep",
                     self.fmu.completedIntegratorStep)  # fmt: skip

    def input_changed(self):
        return self.discrete.size > 0 and not np.array_equal(self.pending, self.applied)

    def _iterate(self, t):
        """The discrete inputs, then the event iteration; True if the FMU asks to stop.
        Sets `next_time`."""
        fmu, v = self.fmu, self.v
        if self.discrete.size:
            self.discrete.set(fmu, self.pending, _failure(self.path))
        self.applied = self.pending.copy()
        name = "UpdateDiscreteStates" if v == "fmi3" else "NewDiscreteStates"
        update = fmu.updateDiscreteStates if v == "fmi3" else fmu.newDiscreteStates
        for _ in range(MAX_EVENT_ITERATIONS):
            need, stop, _, _, defined, next_time = _call(self.path, v + name, update)
            if stop:
                return True
            if not need:
                self.next_time = next_time if defined else math.inf
                return False
        raise FmuError(f"{self.path}: {v}{name} asks for new discrete states "
                       f"{MAX_EVENT_ITERATIONS} times at t = {t:g} s: the event does not "
                       "settle (fismc.fmu.block.MAX_EVENT_ITERATIONS)")  # fmt: skip

    def handle(self, t):
        """An event at ``t`` (the point last loaded): event mode, the discrete inputs, the
        event iteration, back to continuous time. Returns ``(states, stop)``: the
        continuous states afterwards (re-initialized where the FMU says so) and whether
        it asks to stop."""
        fmu, path, v = self.fmu, self.path, self.v
        _call(path, f"{v}EnterEventMode", fmu.enterEventMode)
        if self._iterate(t):
            return self.states(), True
        _call(path, f"{v}EnterContinuousTimeMode", fmu.enterContinuousTimeMode)
        return self.states(), False


def _model_exchange_block(path, md, name, start_values, outputs, inputs):
    nx = md.numberOfContinuousStates
    into = _chosen(path, md, inputs, "input", "inputs")
    out = _chosen(path, md, outputs, "output", "outputs")
    names = names_of(md)
    continuous = Signals(
        [v for v in into.variables if v.type in REAL and v.variability == "continuous"],
        md.fmiVersion,
        names,
    )
    discrete = Signals(
        [v for v in into.variables if not (v.type in REAL and v.variability == "continuous")],
        md.fmiVersion,
        names,
    )
    states = [lbl for d in md.derivatives for lbl in flat_labels(d.variable.derivative, names)]
    if len(states) != nx:
        raise FmuError(f"{path}: {len(states)} state derivatives for {nx} continuous states")
    name = name or block_name(md.modelName)
    fmu, unzipdir = _load(path, md, "me", name)
    _instantiate(path, fmu, unzipdir)
    events = FmuEvents(path, fmu, md, dict(start_values or {}), discrete)
    try:
        x0 = events.start(0.0)
    except BaseException:
        _release(fmu, unzipdir)
        raise
    derivatives = fmu.getContinuousStateDerivatives if _v3(fmu) else fmu.getDerivatives
    derivatives_call = "fmi3GetContinuousStateDerivatives" if _v3(fmu) else "fmi2GetDerivatives"
    fail = _failure(path)
    n_continuous = continuous.size

    def load(t, x, u):
        fmu.setTime(t)
        if nx:
            fmu.setContinuousStates(_ptr(np.ascontiguousarray(x, dtype=float)), nx)
        if n_continuous:
            continuous.set(fmu, u[:n_continuous], fail)
        if discrete.size:
            events.pending = np.asarray(u[n_continuous:], dtype=float).copy()

    def dynamics(t, x, u, params):
        load(t, x, u)
        dx = np.zeros(nx)
        _call(path, derivatives_call, derivatives, _ptr(dx), nx)
        return _finite(dx, states, "the derivative of", derivatives_call, t)

    def output(t, x, u, params):
        load(t, x, u)
        return _finite(out.get(fmu, fail), out.labels, "output", "its outputs", t)

    def _finite(values, labels, what, call, t):
        """``values``, or an `FmuError` naming the first NaN or infinite one."""
        if not np.all(np.isfinite(values)):
            i = int(np.flatnonzero(~np.isfinite(values))[0])
            raise FmuError(f"{path}: {call} gave {what} {labels[i]} = {values[i]} at "
                           f"t = {t:.9g} s")  # fmt: skip
        return values

    sys = FmuSystem(
        dynamics if nx else None,
        output,
        name=name,
        inputs=continuous.labels + discrete.labels,
        outputs=out.labels,
        states=states if nx else None,
    )
    sys.x0 = x0
    sys.u0 = np.concatenate((continuous.starts(), discrete.starts()))
    sys.fmu_names = _renamed(names, [*into.variables, *out.variables], md)
    sys.fmu_events = events if events.active else None
    sys.fmu_source = (str(path), name, dict(start_values or {}), outputs, inputs)
    weakref.finalize(sys, _release, fmu, unzipdir)
    return sys


class FmuSystem(ct.NonlinearIOSystem):
    """A Model-Exchange FMU as a block (`fmu_block`).

    Its inputs are the FMU's continuous inputs, then its discrete ones; ``u0`` holds their
    start values from the description, which `fismc.systems.simulate` gives the block
    where no inputs are given (a discrete input's 0 may be no legal value). A block whose
    FMU has events (``fmu_events``: event indicators, time events, step events or
    discrete inputs) runs with them in `fismc.systems.simulate` (fixed-step methods):
    a sign change of an indicator within a step is located by bisection to
    `fismc.systems.hybrid.EVENT_TOLERANCE`, the step is cut at time events, and every
    event is listed in ``response.events``. python-control's own solvers would step
    over them. The block pickles as its path, name, start values, outputs and inputs,
    so a process pool rebuilds it from the file.

    Examples
    --------
    >>> import tempfile
    >>> from fismc.fmu import export_fmu
    >>> from fismc.systems import simulate
    >>> case1 = fmu_block(export_fmu('case1', tempfile.mkdtemp() + '/case1.fmu'), kind='me')
    >>> case1.fmu_events.next_time  # disturbance set A switches on at 50 s
    50.0
    >>> simulate(case1, 51.0, x0=case1.x0).events
    [FmuEvent(time=50.0, block='fismc_case1', kind='time', indicator=None)]
    """

    def __reduce__(self):
        return _rebuilt, self.fmu_source

    def __repr__(self):
        return _repr_names(super().__repr__(), self.fmu_names)

    def __str__(self):
        return _repr_names(super().__str__(), self.fmu_names)

    def __copy__(self):  # a copy in this process shares the instance (python-control copies)
        new = object.__new__(type(self))
        new.__dict__.update(self.__dict__)
        return new

    def __deepcopy__(self, memo):
        return self.__copy__()


def _renamed(names, variables, md):
    """``{FMU name: signal name}`` of the block's signals and states that python-control
    could not take as they are (`fismc.fmu.signals.NameMap`)."""
    used = {v.name for v in variables} | {d.variable.derivative.name for d in md.derivatives}
    return {k: v for k, v in names.renamed().items() if k in used}


def _repr_names(text, renamed):
    """A block's repr, with its renamed signals (FMU name -> signal name) after it."""
    if not renamed:
        return text
    pairs = ", ".join(f"{k!r} -> {v!r}" for k, v in renamed.items())
    return f"{text}\nFMU names: {pairs}"


def _rebuilt(path, name, start_values, outputs=None, inputs=None):
    return fmu_block(path, kind="me", name=name, start_values=start_values, outputs=outputs,
                     inputs=inputs)  # fmt: skip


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
    outputs, inputs : list of str, optional
        As for `fmu_block`: recorded variables of any causality; inputs and tunable
        parameters to set at every communication point (e.g. from a `TableComponent`).

    Attributes
    ----------
    held_inputs : list of str
        The inputs that are discrete or tunable: a table should hold them between rows,
        as fmpy does (``TableComponent(table, hold=fmu.held_inputs)``).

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

    def __init__(self, path, name=None, start_values=None, outputs=None, inputs=None):
        self.path = Path(path)
        md = read_fmu(self.path)
        _interfaces(self.path, md)
        if md.coSimulation is None:
            raise FmuError(f"{self.path}: the FMU has no Co-Simulation interface")
        self.md = md
        self.name = name or block_name(md.modelName)
        self.start_values = dict(start_values or {})
        _named(md, self.path, list(self.start_values))  # names checked now
        self._inputs = _chosen(self.path, md, inputs, "input", "inputs")
        self._outputs = _chosen(self.path, md, outputs, "output", "outputs")
        self.input_labels, self.output_labels = self._inputs.labels, self._outputs.labels
        names = names_of(md)
        self.held_inputs = [lbl for v in self._inputs.variables
                            if v.variability != "continuous" or v.type not in REAL
                            for lbl in flat_labels(v, names)]  # fmt: skip
        self.fmu_names = _renamed(names, [*self._inputs.variables, *self._outputs.variables], md)
        self._v = "fmi3" if md.fmiVersion == "3.0" else "fmi2"
        self._fail = _failure(self.path)
        self._fmu, self._unzipdir = _load(self.path, md, "cs", self.name)
        _instantiate(self.path, self._fmu, self._unzipdir)
        self._finalizer = weakref.finalize(self, _release, self._fmu, self._unzipdir)
        self._fresh = True

    def __repr__(self):
        return _repr_names(f"CoSimFmu({str(self.path)!r}, name={self.name!r})", self.fmu_names)

    def _open(self):
        if not self._finalizer.alive:
            raise FmuError(f"{self.path}: the FMU {self.name} is closed")
        return self._fmu

    def reset(self, t0=0.0):
        """Back to the start: reset, start values, initialization at ``t0``."""
        t0 = checked_time(self.name, t0)
        fmu, path = self._open(), self.path
        if not self._fresh:
            _call(path, f"{self._v}Reset", fmu.reset)
        self._fresh = False
        _initialize(path, fmu, self.md, self.start_values, t0)

    def set_inputs(self, u):
        fmu = self._open()
        u = checked_inputs(self.name, u, self._inputs.size)
        if self._inputs.size:
            self._inputs.set(fmu, u, self._fail)

    def outputs(self):
        return self._outputs.get(self._open(), self._fail)

    def do_step(self, t, h):
        """One communication step: None, or a `fismc.fmu.cosim.Stop` where the FMU ends
        the run (an FMI 3.0 ``terminateSimulation``; an FMI 2.0 Discard, a regular end
        where ``fmi2Terminated`` says it stopped itself)."""
        fmu = self._open()
        checked_step(self.name, h)
        call = f"{self._v}DoStep"
        try:
            result = fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        except Exception as exc:
            if getattr(exc, "status", None) == 2:  # fmi2Discard / fmi3Discard
                return self._discarded(t, h)
            raise FmuError(f"{self.path}: {call} at t = {t:g} s (step {h:g} s) failed: {exc}"
                           f"{_logged(fmu.doStep)}") from exc  # fmt: skip
        if self._v == "fmi3" and result[1]:  # terminateSimulation
            return Stop(result[3], True, f"{self.name} asked to stop at t = {result[3]:g} s "
                        f"(terminateSimulation from {call}){_logged(fmu.doStep)}")  # fmt: skip
        return None

    def _discarded(self, t, h):
        fmu, call = self._fmu, f"{self._v}DoStep"
        logged = _logged(fmu.doStep)
        if self._v == "fmi2":
            from fmpy.fmi2 import fmi2LastSuccessfulTime, fmi2Terminated

            try:
                if fmu.getBooleanStatus(fmi2Terminated):
                    stopped = fmu.getRealStatus(fmi2LastSuccessfulTime)
                    return Stop(stopped, True, f"{self.name} asked to stop at t = {stopped:g} s "
                                f"({call} discarded the step from t = {t:g} s with "
                                f"fmi2Terminated){logged}")  # fmt: skip
            except Exception:  # noqa: BLE001, S110 - the status is optional in FMI 2.0
                pass
        return Stop(t, False, f"{self.name} discarded the step from t = {t:g} s "
                    f"({call}, step {h:g} s): the run ends there{logged}")  # fmt: skip

    def close(self):
        """Terminate and free the instance, remove the extracted files."""
        self._finalizer()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
