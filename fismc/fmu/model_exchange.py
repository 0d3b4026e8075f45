"""A Model-Exchange FMU as a python-control system (`FmuSystem`), and its events as
`fismc.systems.simulate` drives them (`FmuEvents`: indicators, time events, step events,
discrete inputs, stops).
"""

import math
import weakref
from pathlib import Path

import control as ct
import numpy as np

from ._signals import REAL, Signals, block_name, flat_labels
from .loading import (
    FmuError,
    _call,
    _chosen,
    _failure,
    _initialize,
    _instantiate,
    _load,
    _ptr,
    _release,
    _renamed,
    _repr_names,
    _v3,
    names_of,
    read_fmu,
)

__all__ = ["FmuEvents", "FmuSystem"]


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
    >>> from fismc.fmu import export_fmu, fmu_block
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


def _rebuilt(path, name, start_values, outputs=None, inputs=None):
    """The block again from its file (unpickling: an FMU instance does not pickle)."""
    return _model_exchange_block(Path(path), read_fmu(path), name, start_values, outputs,
                                 inputs)  # fmt: skip
