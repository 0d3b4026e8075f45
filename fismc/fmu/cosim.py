"""A fixed-step co-simulation master for python-control blocks and Co-Simulation FMUs.

At every communication point ``t_k = k h`` the master reads the components'
outputs, hands every input the output of the same name, and repeats this
until the values agree (the components with direct feedthrough answer at
once). Then every component advances over ``[t_k, t_k + h]`` on its own: an
FMU by ``fmi2DoStep`` (``fmi3DoStep``), a python-control block (`BlockComponent`) by RK4
substeps with its inputs held.

Delay: every signal that crosses from one component to another is sampled at
``t_k`` and held constant over the step (a zero-order hold), so it reaches the
other side up to one communication step ``h`` late (``h / 2`` on average). Signals
inside one component (e.g. a `group` of python-control blocks) are not delayed.

At over 400 lines it stays whole: the master's step, its two kinds of component and
the checks of what they return are one protocol.
"""

import collections

import control as ct
import numpy as np

from ..systems._stepping import advance
from ..systems.evaluation import Evaluator
from ..systems.response import MAX_STEPS, SimulationError

__all__ = [
    "BlockComponent",
    "Stop",
    "TableComponent",
    "block_states",
    "group",
    "split",
    "cosimulate",
]


class BlockComponent:
    """A python-control system as a master component, integrated with held inputs.

    Parameters
    ----------
    sys : control.NonlinearIOSystem or InterconnectedSystem
    x0 : array_like, optional
        Initial state (zeros by default).
    step : float
        Largest RK4 substep, s.
    params : dict, optional

    Examples
    --------
    >>> import control as ct
    >>> lag = ct.ss(-1, 1, 1, 0, inputs='u', outputs='y', name='lag')
    >>> lag = BlockComponent(lag, step=0.01)
    >>> lag.reset()
    >>> lag.set_inputs([1.0])
    >>> lag.do_step(0.0, 1.0)
    >>> lag.outputs().round(4)  # 1 - exp(-1)
    array([0.6321])
    """

    def __init__(self, sys, x0=None, step=0.05, params=None):
        if not step > 0:
            raise ValueError(f"step must be > 0, got {step}")
        self.sys, self.name, self.step = sys, sys.name, step
        self.x0 = np.zeros(sys.nstates) if x0 is None else np.asarray(x0, dtype=float).copy()
        if self.x0.shape != (sys.nstates,):
            raise ValueError(f"x0 of {sys.name} must have {sys.nstates} entries")
        self.input_labels, self.output_labels = list(sys.input_labels), list(sys.output_labels)
        self.evaluator = Evaluator(sys, params)
        self.reset()

    def reset(self, t0=0.0):
        self.t = checked_time(self.name, t0)
        self.x, self.u = self.x0.copy(), np.zeros(self.sys.ninputs)

    def set_inputs(self, u):
        self.u = checked_inputs(self.name, u, self.sys.ninputs)

    def outputs(self):
        return self.evaluator.outputs(self.t, self.x, self.u)

    def do_step(self, t, h):
        checked_step(self.name, h)
        self.x = advance(self.evaluator, t, self.x, self.u, h, self.step)
        self.t = t + h


class TableComponent:
    """Signals from a table of time rows, as a master component: the inputs of the
    cross-check suite's ``_in.csv`` and fmpy's ``input=``.

    Parameters
    ----------
    table : numpy structured array
        Its first field is time (non-decreasing), each other field a signal, as
        ``fmpy.util.read_csv(path)`` returns it. A time given twice is a step: from
        that time on, the second row holds.
    hold : list of str, optional
        Signals held at the last row's value between rows (discrete inputs, tunable
        parameters: `fismc.fmu.CoSimFmu.held_inputs`); the others are interpolated
        linearly. Before the first row and after the last, the end rows hold.
    name : str

    Examples
    --------
    >>> import numpy as np
    >>> rows = np.array([(0.0, 0.0, 1.0), (1.0, 2.0, 1.0), (1.0, 2.0, 5.0)],
    ...                 dtype=[('time', float), ('u', float), ('p', float)])
    >>> table = TableComponent(rows, hold=['p'])
    >>> table.reset(0.5)
    >>> table.outputs()
    array([1., 1.])
    >>> table.do_step(0.5, 0.5)
    >>> table.outputs()  # at t = 1 s, after the step of p
    array([2., 5.])
    """

    def __init__(self, table, hold=(), name="table"):
        names = getattr(getattr(table, "dtype", None), "names", None)
        if not names or len(names) < 2:
            raise ValueError("table must be a structured array: time, then at least one signal")
        self.time = np.asarray(table[names[0]], dtype=float)
        if self.time.size == 0 or not np.all(np.isfinite(self.time)):
            raise ValueError("table: the times must be finite, and there must be a row")
        if np.any(np.diff(self.time) < 0):
            k = int(np.flatnonzero(np.diff(self.time) < 0)[0])
            raise ValueError(f"table: the times must not decrease; row {k + 1} "
                             f"({self.time[k + 1]:g} s) comes after "
                             f"{self.time[k]:g} s")  # fmt: skip
        self.name, self.input_labels, self.output_labels = name, [], list(names[1:])
        unknown = [lbl for lbl in hold if lbl not in self.output_labels]
        if unknown:
            raise ValueError(f"hold: the table has no signal {unknown[0]!r}")
        columns = []
        for n in names[1:]:
            try:
                column = np.asarray(table[n], dtype=float)
            except (TypeError, ValueError) as exc:
                raise ValueError(f"table: signal {n!r} is not numbers ({exc})") from None
            bad = np.flatnonzero(~np.isfinite(column))
            if bad.size:
                k = int(bad[0])
                raise ValueError(f"table: signal {n!r} is {column[k]} in row {k} "
                                 f"({self.time[k]:g} s); every value must be finite")  # fmt: skip
            columns.append(column)
        self.values = np.column_stack(columns)
        self.held = np.array([lbl in hold for lbl in self.output_labels])
        self.reset()

    def reset(self, t0=0.0):
        self.t = checked_time(self.name, t0)

    def set_inputs(self, u):
        checked_inputs(self.name, u, 0)

    def outputs(self):
        t, time, values = self.t, self.time, self.values
        i = int(np.searchsorted(time, t, side="right")) - 1  # the last row at or before t
        if i < 0:
            return values[0].copy()
        row = values[i].copy()
        if i + 1 < time.size and time[i + 1] > time[i]:
            w = (t - time[i]) / (time[i + 1] - time[i])
            row[~self.held] += w * (values[i + 1, ~self.held] - row[~self.held])
        return row

    def do_step(self, t, h):
        checked_step(self.name, h)
        self.t = checked_time(self.name, t) + h


def checked_inputs(name, u, n):
    """``u`` as a float vector of ``n`` entries, or a `ValueError` naming the component."""
    u = np.asarray(u, dtype=float).reshape(-1)
    if u.shape != (n,):
        raise ValueError(f"{name} takes {n} inputs, got {u.size}")
    return u


def checked_time(name, t):
    """``t`` as a float, or a `ValueError` naming the component unless it is finite."""
    if not np.isfinite(t):
        raise ValueError(f"the time of {name} must be finite, got {t}")
    return float(t)


def checked_step(name, h):
    """A `ValueError` naming the component unless the step ``h`` is finite and > 0."""
    if not (np.isfinite(h) and h > 0):
        raise ValueError(f"the communication step of {name} must be finite and > 0, got {h}")


def group(blocks, name="group"):
    """Interconnect python-control blocks by signal name into one component system.

    Inputs that no block produces become the group's inputs; every output of
    every block is an output of the group.

    Parameters
    ----------
    blocks : list of control.InputOutputSystem
    name : str

    Returns
    -------
    control.InterconnectedSystem

    Examples
    --------
    >>> import control as ct
    >>> a = ct.nlsys(None, lambda t, x, u, p: 2 * u, inputs='u', outputs='v', name='a')
    >>> b = ct.nlsys(None, lambda t, x, u, p: u + 1, inputs='v', outputs='y', name='b')
    >>> g = group([a, b])
    >>> g.input_labels, g.output_labels
    (['u'], ['v', 'y'])
    """
    produced = {lbl for b in blocks for lbl in b.output_labels}
    inputs = list(
        dict.fromkeys(lbl for b in blocks for lbl in b.input_labels if lbl not in produced)
    )
    outputs = list(dict.fromkeys(lbl for b in blocks for lbl in b.output_labels))
    outlist = []
    for lbl in outputs:
        owner = next(b for b in blocks if lbl in b.output_labels)
        outlist.append(f"{owner.name}.{lbl}")
    return ct.interconnect(blocks, inputs=inputs, outlist=outlist, outputs=outputs, name=name)


def block_states(loop, x0):
    """The loop's state ``x0`` cut into its blocks' states, in the order of ``syslist``.

    Parameters
    ----------
    loop : control.InterconnectedSystem
    x0 : array_like

    Returns
    -------
    list of ndarray

    Examples
    --------
    >>> from fismc.systems import case
    >>> c = case(5, T=1.0)
    >>> [x.size for x in block_states(c.system, c.x0)]
    [0, 0, 0, 18, 12, 12, 0]
    """
    offsets = np.cumsum([0] + [s.nstates for s in loop.syslist])
    x0 = np.asarray(x0, dtype=float)
    return [x0[offsets[i] : offsets[i + 1]] for i in range(len(loop.syslist))]


def split(loop, x0, name):
    """Take one block out of a closed loop, to run it as a separate component.

    Parameters
    ----------
    loop : control.InterconnectedSystem
        E.g. ``case(5).system``.
    x0 : array_like
        The loop's initial state.
    name : str
        The block to take out, e.g. ``"plant"``.

    Returns
    -------
    block, block_x0, rest, rest_x0
        The block and its initial state; the `group` of the other blocks and theirs.

    Examples
    --------
    >>> from fismc.systems import case
    >>> c = case(5, T=1.0)
    >>> plant, plant_x0, rest, rest_x0 = split(c.system, c.x0, 'plant')
    >>> plant.name, plant_x0.size + rest_x0.size == c.x0.size
    ('plant', True)
    """
    names = [s.name for s in loop.syslist]
    if name not in names:
        raise ValueError(f"the loop has no block {name!r}; it has {names}")
    starts = block_states(loop, x0)
    k = names.index(name)
    others = [s for i, s in enumerate(loop.syslist) if i != k]
    rest_x0 = np.concatenate([starts[i] for i in range(len(names)) if i != k])
    return loop.syslist[k], starts[k], group(others, f"{loop.name}_without_{name}"), rest_x0


def _wiring(components):
    source = {}
    for c, comp in enumerate(components):
        for i, lbl in enumerate(comp.output_labels):
            if lbl in source:
                other = components[source[lbl][0]].name
                raise ValueError(f"output {lbl!r} is produced by both {other} and {comp.name}")
            source[lbl] = (c, i)
    wiring = []
    for comp in components:
        missing = [lbl for lbl in comp.input_labels if lbl not in source]
        if missing:
            raise ValueError(f"input {missing[0]!r} of {comp.name} is connected to no output")
        wiring.append([source[lbl] for lbl in comp.input_labels])
    return wiring


class Stop(collections.namedtuple("Stop", "time success message")):
    """What a component's ``do_step`` returns where it ends the run at ``time``: a regular
    stop (``success``, e.g. FMI 3.0's ``terminateSimulation``) or a discarded step.

    Attributes
    ----------
    time : float
        Where the component stopped, s: the run's last sample is taken there.
    success : bool
    message : str

    Examples
    --------
    >>> class Timer(BlockComponent):  # a component that stops itself after 0.25 s
    ...     def do_step(self, t, h):
    ...         super().do_step(t, h)
    ...         if t + h > 0.25:
    ...             return Stop(0.25, True, 'the timer ran out at 0.25 s')
    >>> import control as ct
    >>> lag = ct.ss(-1, 1, 1, 0, inputs='u', outputs='y', name='lag')
    >>> one = ct.nlsys(None, lambda t, x, u, p: [1.0], inputs=0, outputs='u', name='one')
    >>> r = cosimulate([Timer(lag, step=0.01), BlockComponent(one)], 1.0, 0.1)
    >>> r.success, r.message, float(r.time[-1])
    (True, 'the timer ran out at 0.25 s', 0.25)
    """


def cosimulate(components, T, h, t_out=None, progress=None):
    """Co-simulate components at the communication step ``h``.

    Parameters
    ----------
    components : list
        `BlockComponent` and `fismc.fmu.block.CoSimFmu` objects; inputs are
        wired to the outputs of the same name.
    T, h : float
        Final time and communication step, s.
    t_out : float, optional
        Output sampling, a multiple of ``h`` (default ``h``).
    progress : callable, optional
        ``progress(t, T)``, about every 1 % of the run.

    Returns
    -------
    control.TimeResponseData
        Every component's outputs at the sampled communication points.

        A component that ends the run (a `Stop` from ``do_step``: an FMU that asks to
        stop, or discards a step) ends it there: the response comes back with a last
        sample at the FMU's time, ``success`` as the FMU says (True for a stop request,
        False for a discarded step) and a message that says who, when and why.

    Raises
    ------
    SimulationError
        If a component fails: the time, the component (``signal``) and the
        response up to the last communication point are on the exception.

    Examples
    --------
    >>> import control as ct
    >>> lag = ct.ss(-1, 1, 1, 0, inputs='u', outputs='y', name='lag')
    >>> one = ct.nlsys(None, lambda t, x, u, p: [1.0], inputs=0, outputs='u', name='one')
    >>> r = cosimulate([BlockComponent(lag, step=0.01), BlockComponent(one)], 1.0, 0.1)
    >>> round(float(r.outputs[0, -1]), 2)  # 1 - exp(-1): u = 1 is there from t = 0
    0.63
    """
    for what, value in (("T", T), ("h", h)):
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"{what} must be a finite time > 0 in s, got {value}")
    if T / h > MAX_STEPS:
        raise ValueError(f"T / h = {T / h:.3g} communication steps; the limit is {MAX_STEPS:.3g}")
    t_out = h if t_out is None else t_out
    every = int(round(t_out / h))
    if every < 1 or abs(every * h - t_out) > 1e-9 * t_out:
        raise ValueError(f"t_out = {t_out} must be a multiple of h = {h}")
    wiring = _wiring(components)
    values = [np.zeros(len(c.output_labels)) for c in components]
    for comp in components:
        comp.reset(0.0)
    n_steps = int(round(T / h))
    times, rows = [], []
    report = max(1, n_steps // 100)
    labels = [lbl for c in components for lbl in c.output_labels]

    def response(message=None, success=None):
        return ct.TimeResponseData(
            np.array(times),
            np.array(rows).T.reshape(len(labels), len(times)),
            output_labels=labels,
            issiso=False,
            sysname="cosimulation",
            success=message is None if success is None else success,
            message=message,
        )

    t, current = 0.0, "the master"
    try:
        for k in range(n_steps + 1):
            t = k * h
            current = "the output exchange"
            _exchange(components, wiring, values)
            if k % every == 0 or k == n_steps:
                times.append(t)
                rows.append(np.concatenate(values))
            if k == n_steps:
                break
            for comp in components:
                current = comp.name
                stop = comp.do_step(t, h)
                if stop is not None:
                    if stop.time > times[-1]:  # the last sample, at the FMU's time
                        current = "the output exchange"
                        _exchange(components, wiring, values)
                        times.append(stop.time)
                        rows.append(np.concatenate(values))
                    return response(stop.message, stop.success)
            if progress is not None and k % report == 0:
                progress(t, T)
    except Exception as exc:
        msg = f"co-simulation stopped at t = {t:g} s in {current}: {type(exc).__name__}: {exc}"
        raise SimulationError(msg, t, current, response(msg)) from exc
    return response()


def _exchange(components, wiring, values):
    """Resolve the outputs at one communication point (at most n + 1 passes).

    A component is read again only if its inputs changed since its last read here.
    """
    read_with = [None] * len(components)
    for _ in range(len(components) + 1):
        changed = False
        for c, (comp, sources) in enumerate(zip(components, wiring, strict=True)):
            u = np.array([values[s][i] for s, i in sources])
            if read_with[c] is not None and np.array_equal(u, read_with[c]):
                continue
            comp.set_inputs(u)
            read_with[c] = u
            try:
                y = comp.outputs()
            except Exception as exc:
                raise RuntimeError(f"{comp.name} failed to give its outputs: {exc}") from exc
            if not np.array_equal(y, values[c]):
                values[c] = y
                changed = True
        if not changed:
            return
    raise RuntimeError("the outputs at a communication point do not settle: algebraic loop")
