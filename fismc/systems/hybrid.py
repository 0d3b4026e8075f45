"""Events of Model-Exchange FMU blocks inside `simulate`'s loops: fixed-step, and
variable-step for stiff models (`VariableStepRun`, ``method="ivp"``).

Any loop that `simulate` takes can hold FMU blocks with events (`fismc.fmu.FmuSystem`
with ``fmu_events``). The loop is integrated with the same RK4 (or Euler) steps of
``dt`` as without them, and at the end of every step:

- a **state event**: an event indicator that changed sign over the step (``z > 0``
  against ``z <= 0``) is located by bisection on the step's length, each trial a
  step of that length from the step's start, to `EVENT_TOLERANCE`; the loop stops
  there, the FMU handles the event, and the step goes on from the event;
- a **time event** (the FMU's next event time) cuts the step at it;
- a **step event**: ``completedIntegratorStep`` asks for one;
- an **input event**: a discrete input of an FMU changed; it is set in event mode only.

An event is handled by the FMU (event mode, the event iteration, back to continuous
time), and the continuous states it re-initializes replace the loop's. Every event is
listed in ``response.events`` (`fismc.fmu.FmuEvent`). An FMU that asks to stop ends
the run there: the response keeps a last sample at that time, with ``success`` True
and a message that says who asked and when.

Events no fixed-step loop can pass end the run with a `SimulationError` that keeps what
was computed: **chattering** (an indicator that each event sends back over zero, the
time advancing by the event tolerance) and **Zeno** accumulation (events ever closer,
as a ball that bounces without a rest), both seen as `MAX_CLOSE_EVENTS` events of one
FMU in a row each less than `MIN_EVENT_ADVANCE` steps after the last; and an event
indicator that is NaN or infinite. The message names the FMU, the indicator, the time
and the count.

A stiff FMU (rates decades apart, as chemistry or a stiff spring) makes the fixed step
diverge; ``method="ivp", ivp_method="BDF"`` (or "Radau") runs the loop with SciPy's
implicit solvers instead, the events found on each accepted step as above
(`VariableStepRun`). SciPy's solvers are chosen over SUNDIALS' CVode, which fmpy ships,
because they need no further dependency, give a dense output to locate events on and are
public API; CVode is reached only through fmpy's internals.

At over 400 lines it stays whole: locating an event, handling it and the chattering
and Zeno guards share one run's state, for the fixed and the variable step alike.
"""

import collections
import math

import numpy as np

from ._stepping import euler_step, rk4_step

__all__ = ["EVENT_TOLERANCE", "MAX_EVENTS_AT_ONE_TIME", "MAX_CLOSE_EVENTS", "MIN_EVENT_ADVANCE",
           "IVP_SOLVERS", "FmuEvent", "event_blocks", "EventRun", "VariableStepRun"]  # fmt: skip


class FmuEvent(collections.namedtuple("FmuEvent", "time block kind indicator")):
    """One event of a Model-Exchange FMU block in a run (``response.events``).

    The simulator records it; the FMU importer (`fismc.fmu.FmuEvents`) offers the events
    it is driven by, and `fismc.fmu` exports this record under the same name.

    ``kind`` is "state" (an event indicator changed sign; ``indicator`` is its index),
    "time" (the FMU's next event time), "step" (``completedIntegratorStep`` asked for
    it), "input" (a discrete input changed) or "stop" (the FMU asked to stop there).

    Attributes
    ----------
    time : float
        s.
    block : str
        The FMU block's name.
    kind : str
    indicator : int or None

    Examples
    --------
    >>> event = FmuEvent(0.4515, 'ball', 'state', 0)
    >>> event.kind, event.indicator
    ('state', 0)
    """


#: The width, s, to which a state event is located within a step.
EVENT_TOLERANCE = 1e-10

#: The most rounds of events at one instant (an event that changes a discrete input of
#: another FMU is one more round) before the loop is said not to settle.
MAX_EVENTS_AT_ONE_TIME = 100

#: Events of one FMU in a row, each less than `MIN_EVENT_ADVANCE` steps after the last,
#: that end a run as chattering or Zeno.
MAX_CLOSE_EVENTS = 50

#: The advance, in steps of ``dt``, below which an event counts as close to the last.
MIN_EVENT_ADVANCE = 1e-6


def event_blocks(sys):
    """``(name, events, states)`` of every FMU block with events in ``sys``: its name, its
    `fismc.fmu.FmuEvents` and the slice of its states in the loop's state."""
    found = []

    def walk(system, offset):
        events = getattr(system, "fmu_events", None)
        if events is not None:
            found.append((system.name, events, slice(offset, offset + system.nstates)))
        for sub in getattr(system, "syslist", ()):
            walk(sub, offset)
            offset += sub.nstates

    walk(sys, 0)
    return found


def _regions(z):
    return z > 0


def _crossed(z0, z1):
    """Whether any indicator of any FMU changed its region from ``z0`` to ``z1``."""
    return any(np.any(_regions(a) != _regions(b)) for a, b in zip(z0, z1, strict=True))


class EventRun:
    """One run of a loop with FMU events, sample by sample into a `_Recorder`.

    ``t`` is where the run is (for the message of a failure); ``events`` the list of
    `fismc.fmu.FmuEvent` so far.
    """

    def __init__(self, ev, blocks, rec, u_of, options, per_sample):
        self.ev, self.blocks, self.rec, self.u_of = ev, blocks, rec, u_of
        self.h, self.per_sample = options.dt, per_sample
        self.step = rk4_step if options.method == "rk4" else euler_step
        self.t, self.events = None, []
        self.loaded = None  # the time the FMUs were last loaded at
        self.pace = {}  # block -> (time of its last event, events close in a row, since)

    def _f(self, s, y):
        return self.ev.evaluate(s, y, self.u_of(s))[0]

    def _at(self, t, x):
        """Evaluate the loop at ``(t, x)``, which loads every FMU there."""
        u = self.u_of(t)
        self.loaded = t
        dx, y = self.ev.evaluate(t, x, u, with_outputs=True)
        return dx, y, u

    def _indicators(self):
        """The indicators of every FMU at the point last loaded; a NaN or infinite one is
        an error that names it."""
        out = []
        for name, events, _ in self.blocks:
            z = events.indicators()
            bad = np.flatnonzero(~np.isfinite(z))
            if bad.size:
                i = int(bad[0])
                raise RuntimeError(f"{name}: event indicator {i} is {z[i]} at t = "
                                   f"{self.loaded:.9g} s")  # fmt: skip
            out.append(z)
        return out

    def _paced(self, b, t, due):
        """Count block ``b``'s event at ``t``; chattering or Zeno (module) is an error."""
        name = self.blocks[b][0]
        last, close, since = self.pace.get(b, (-math.inf, 0, t))
        if t - last < MIN_EVENT_ADVANCE * self.h:
            close += 1
        else:
            close, since = 0, t
        self.pace[b] = (t, close, since)
        if close + 1 >= MAX_CLOSE_EVENTS:
            which = sorted({i for _, kind, i in due if kind == "state"})
            what = f"indicator {which[0]}" if which else f"its {due[0][1]} events"
            raise RuntimeError(
                f"{name} chatters or its events accumulate (Zeno) at t = {t:.9g} s: "
                f"{close + 1} events ({what}) in {t - since:.3g} s, each less than "
                f"{MIN_EVENT_ADVANCE * self.h:.3g} s after the last "
                "(fismc.systems.hybrid.MAX_CLOSE_EVENTS); no run passes it"
            )

    def _next_time(self, t, eps):
        """The FMUs' next time event; an error naming one that asks for a time more than
        ``eps`` before ``t``."""
        next_time = min((events.next_time for _, events, _ in self.blocks), default=math.inf)
        if next_time < t - eps:
            late = next(name for name, events, _ in self.blocks if events.next_time == next_time)
            raise RuntimeError(f"{late} asks for a time event at t = {next_time:g} s, "
                               f"before the time reached ({t:g} s)")  # fmt: skip
        return next_time

    def _record(self, t, name, kind, indicator=None):
        self.events.append(FmuEvent(float(t), name, kind, indicator))

    def _handle(self, t, x, due):
        """Handle the events ``due`` (``(block index, kind, indicator)``) at ``t``; returns
        the loop's state afterwards and the name of a block that asks to stop, or None."""
        x = x.copy()
        for b in dict.fromkeys(d[0] for d in due):  # each FMU once, in the loop's order
            name, events, states = self.blocks[b]
            for _, kind, indicator in (d for d in due if d[0] == b):
                self._record(t, name, kind, indicator)
            self._paced(b, t, [d for d in due if d[0] == b])
            after, stop = events.handle(t)
            if events.nx:
                x[states] = after
            if stop:
                self._record(t, name, "stop")
                return x, name
        return x, None

    def _settle(self, t, x, due, evaluated):
        """Handle ``due`` and every input event it brings at ``t``, from the loop
        ``evaluated`` there (``(dx, y, u)``); returns ``(x, dx, y, u, stopped)`` at ``t``
        afterwards."""
        dx, y, u = evaluated
        for _ in range(MAX_EVENTS_AT_ONE_TIME):
            due = due + [(b, "input", None) for b, (_, events, _) in enumerate(self.blocks)
                         if events.input_changed() and (b, "input", None) not in due]  # fmt: skip
            if not due:
                return x, dx, y, u, None
            x, stopped = self._handle(t, x, due)
            dx, y, u = self._at(t, x)
            if stopped:
                return x, dx, y, u, stopped
            due = []
        raise RuntimeError(f"the events at t = {t:g} s do not settle after "
                           f"{MAX_EVENTS_AT_ONE_TIME} rounds "
                           "(fismc.systems.hybrid.MAX_EVENTS_AT_ONE_TIME)")  # fmt: skip

    def _locate(self, t, dt, state_at, z0):
        """The first time in ``(t, t + dt]`` where an indicator leaves its region, the state
        ``d`` after ``t`` being ``state_at(d)``: ``(t_e, x_e, due, evaluated)``, the FMUs
        loaded at ``t_e``."""
        regions0 = [_regions(z) for z in z0]
        lo, hi = 0.0, dt
        while hi - lo > EVENT_TOLERANCE:
            mid = 0.5 * (lo + hi)
            self._at(t + mid, state_at(mid))
            lo, hi = (lo, mid) if _crossed(z0, self._indicators()) else (mid, hi)
        x_e = state_at(hi)
        evaluated = self._at(t + hi, x_e)
        due = [(b, "state", int(i))
               for b, (z, r) in enumerate(zip(self._indicators(), regions0, strict=True))
               for i in np.flatnonzero(_regions(z) != r)]  # fmt: skip
        return t + hi, x_e, due, evaluated

    def _stopped(self, t, y, x, u, name):
        self.rec.add(t, y, x, u)
        return f"{name} asked to stop at t = {t:g} s"

    def through(self, times, sample, index, x0, progress):
        """Run over the integration times (`simulate`'s ``_integration_times``); returns
        the message of a stop request, or None."""
        blocks, h = self.blocks, self.h
        t = self.t = times[0]
        for _, events, _ in blocks:
            events.start(t)
        x = np.array(x0, dtype=float)
        x, dx, y, u, stopped = self._settle(t, x, [], self._at(t, x))
        if stopped:
            return self._stopped(t, y, x, u, stopped)
        report = max(1, times.size // 100)
        z0 = None  # the indicators at (t, x), when still valid
        for j, t_grid in enumerate(times):
            k = index[j]
            after = None
            if self.per_sample and k >= 0 and k % self.per_sample == 0:
                after = self.ev.sample(t, x, u)  # holds the discrete outputs; x[k+1]
                dx, y, u = self._at(t, x)  # the loop with them, as the generic path
                z0 = None
            if sample[j]:
                self.rec.add(t_grid, y, x, u)
            if j == times.size - 1:
                return None
            if after is not None:
                x = after  # the discrete states only: dx, and the FMUs, stay as they are
            target = times[j + 1]
            whole = k >= 0 and index[j + 1] == k + 1
            eps = 1e-9 * h
            while t < target - eps:
                dt = h if whole and t == t_grid else target - t
                next_time = self._next_time(t, eps)
                timed = next_time <= t + dt + eps
                if timed:
                    dt = max(next_time - t, 0.0)
                if z0 is None:
                    z0 = self._indicators()
                x1 = self.step(self._f, t, x, dt, dx)
                t1 = max(next_time, t) if timed else target
                evaluated = self._at(t1, x1)
                z1 = self._indicators()
                if _crossed(z0, z1):

                    def state_at(d, t=t, x=x, dx=dx):
                        return self.step(self._f, t, x, d, dx)

                    t, x, due, evaluated = self._locate(t, dt, state_at, z0)
                    z1 = None
                else:
                    t, x, due = t1, x1, []
                    for b, (_, events, _) in enumerate(blocks):
                        enter, stop = events.completed_step()
                        if stop:
                            self.t = t
                            self._record(t, blocks[b][0], "stop")
                            _, y, u = evaluated
                            return self._stopped(t, y, x, u, blocks[b][0])
                        if enter:
                            due.append((b, "step", None))
                        if timed and abs(events.next_time - t) <= eps:
                            due.append((b, "time", None))
                self.t = t
                handled = len(self.events)
                x, dx, y, u, stopped = self._settle(t, x, due, evaluated)
                if stopped:
                    return self._stopped(t, y, x, u, stopped)
                z0 = z1 if len(self.events) == handled else None  # the next step's start
                self.rec.check(t, x)
            t = target
            if progress is not None and j % report == 0:
                progress(t, times[-1])
        return None


#: The `scipy.integrate` solvers a loop with FMU events can take (``ivp_method``).
IVP_SOLVERS = ("BDF", "Radau", "LSODA", "RK45", "RK23", "DOP853")


class VariableStepRun(EventRun):
    """A run of a loop with FMU events by a variable-step `scipy.integrate` solver
    (``method="ivp"``; ``ivp_method`` "BDF" or "Radau" for stiff models), as CVode runs an
    FMU in fmpy: the solver steps freely up to the next time event (or the end), each
    accepted step is checked for state, step and input events, a state event is located
    on the step's dense output to `EVENT_TOLERANCE`, and the solver starts afresh after
    every event. Samples come from the dense output; one at an event's time, or at a
    step's end, shows the loop after its events."""

    def __init__(self, ev, blocks, rec, u_of, options, max_steps):
        super().__init__(ev, blocks, rec, u_of, options, 0)
        if options.ivp_method not in IVP_SOLVERS:
            raise ValueError(f"ivp_method must be one of {IVP_SOLVERS} for a loop with FMU "
                             f"events, got {options.ivp_method!r}")  # fmt: skip
        import scipy.integrate

        self.solver = getattr(scipy.integrate, options.ivp_method)
        self.tolerances = {"rtol": options.ivp_rtol, "atol": options.ivp_atol}
        self.max_steps = max_steps

    def _record_until(self, grid, i, until, dense):
        """Record the samples ``grid[i:]`` before ``until`` from ``dense``; the next
        index. The FMUs are left loaded at the last sample (reload before going on)."""
        while i < grid.size and grid[i] < until and not _same(grid[i], until):
            x = dense(grid[i])
            _, y, u = self._at(grid[i], x)
            self.rec.add(grid[i], y, x, u)
            i += 1
        return i

    def through(self, grid, x0, progress):
        """Run over the output times ``grid``; returns the message of a stop request, or
        None."""
        blocks, t_end = self.blocks, grid[-1]
        t = self.t = grid[0]
        for _, events, _ in blocks:
            events.start(t)
        x = np.array(x0, dtype=float)
        x, _, y, u, stopped = self._settle(t, x, [], self._at(t, x))
        self.sampled, self.steps = 0, 0
        while not stopped:
            if self.sampled < grid.size and _same(grid[self.sampled], t):
                self.rec.add(t, y, x, u)
                self.sampled += 1
            if t >= t_end:
                return None
            next_time = self._next_time(t, 1e-12 * max(1.0, abs(t)))
            bound = min(max(next_time, t), t_end)
            if bound > t:
                t, x, due, evaluated, stopped = self._solve(t, x, bound, grid, progress)
            else:
                due, evaluated, stopped = [], self._at(t, x), None
            if stopped:
                return self._stopped(t, evaluated[1], x, evaluated[2], stopped)
            due += [(b, "time", None) for b, (_, events, _) in enumerate(blocks)
                    if _same(events.next_time, t)]  # fmt: skip
            x, _, y, u, stopped = self._settle(t, x, due, evaluated)
        return self._stopped(t, y, x, u, stopped)

    def _solve(self, t, x, bound, grid, progress):
        """Steps of the solver from ``(t, x)`` towards ``bound`` until an event is due, an
        input changed or ``bound`` is reached; records the samples on the way. Returns
        ``(t, x, due, evaluated, stopped)`` there (`_settle`'s arguments, and the name of
        an FMU that asks to stop in ``completedIntegratorStep``)."""
        z0 = self._indicators()  # at (t, x): the solver loads the FMUs elsewhere
        solver = self.solver(self._f, t, x, bound, max_step=self.h, **self.tolerances)
        name = self.solver.__name__
        due = []
        while not due:
            t_prev = solver.t
            message = solver.step()
            self.steps += 1
            if solver.status == "failed":
                raise RuntimeError(f"{name} failed at t = {solver.t:.9g} s: {message}")
            if self.steps > self.max_steps:
                raise RuntimeError(
                    f"{name} took {self.max_steps:.0e} steps to t = {solver.t:.9g} s (the "
                    f"step there {solver.step_size:.2g} s): the loop is stiffer than the "
                    "solver, or chatters"
                )
            dense = solver.dense_output()
            evaluated = self._at(solver.t, solver.y)
            z1 = self._indicators()
            if _crossed(z0, z1):
                t, x, due, evaluated = self._locate(
                    t_prev, solver.t - t_prev, lambda d, s=t_prev, f=dense: f(s + d), z0
                )
            else:
                t, x, z0 = solver.t, solver.y.copy(), z1
            before = self.sampled
            self.sampled = self._record_until(grid, before, t, dense)
            if self.sampled > before:
                evaluated = self._at(t, x)  # the FMUs back at the step's end
            self.t = t
            # the step ends at the event, if one came (as fmpy's CVode loop has it)
            for b, (block, events, _) in enumerate(self.blocks):
                enter, stop = events.completed_step()
                if stop:
                    self._record(t, block, "stop")
                    return t, x, due, evaluated, block
                if enter:
                    due.append((b, "step", None))
            self.rec.check(t, x)
            if solver.status == "finished" or any(e.input_changed() for _, e, _ in self.blocks):
                break
            if progress is not None and self.steps % 100 == 0:
                progress(t, grid[-1])
        return t, x, due, evaluated, None


def _same(a, b):
    """Whether two times are one (to 1e-12 relative)."""
    return abs(a - b) <= 1e-12 * max(1.0, abs(b))
