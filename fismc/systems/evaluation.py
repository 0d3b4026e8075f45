"""One-pass evaluation of a python-control system for fixed-step integration.

``InterconnectedSystem._rhs`` resolves the static signals by repeating a pass
over all subsystems until nothing changes (up to n + 1 passes), which costs
several evaluations of every block per call. `Evaluator` schedules, once, the
output evaluations from the blocks' declared direct feedthrough
(`fismc.blocks.declaration.feedthrough`, per output and input pair; nothing is
probed): an output is computed once all the signals it reads are known, so each
block runs once, or twice where some of its outputs are needed before the rest
of its inputs are known (the plant: ``theta`` before ``tau``, ``d`` after).
Where the declared structure leaves a cycle (a block that declares nothing is
assumed to feed through), python-control's own evaluation is used, so a loop
is never refused for an assumption.

Discrete-time blocks inside a continuous loop (a sampled-data loop, see
`fismc.systems.interconnect`) are evaluated at their sampling instants
(`Evaluator.sample`) and their outputs held in between (zero-order hold).

It uses python-control's private evaluation API (``_rhs``, ``_out``,
``_update_params``, ``connect_map``); `PRIVATE_API` lists it and a test checks
it on the installed version.

At over 400 lines it stays whole: the schedule of a loop's blocks, the plans that
evaluate it and the python-control internals it stands in for are one mechanism.
"""

import contextlib

import control as ct
import numpy as np

from ..blocks.declaration import feedthrough, owned, subsystems, time_function, time_table

__all__ = ["Evaluator", "PRIVATE_API", "discrete", "owned_params", "shared_period", "update_params"]

#: python-control's private names this module relies on, by class.
PRIVATE_API = {
    ct.NonlinearIOSystem: ("_rhs", "_out", "_update_params", "_current_params"),
    ct.InterconnectedSystem: ("connect_map", "input_map", "output_map", "syslist"),
}


def discrete(sys):
    """Whether ``sys`` is a discrete-time system (``dt > 0`` or ``dt = True``)."""
    return sys.dt is not None and sys.dt != 0


def shared_period(subs):
    """The one sample period of the discrete systems among ``subs``, or None.

    Raises
    ------
    ValueError
        If discrete systems have different periods, or one among continuous
        systems has no period (``dt = True``).
    """
    periods = {sub.name: sub.dt for sub in subs if discrete(sub)}
    if not periods:
        return None
    distinct = set(periods.values())
    if len(distinct) > 1:
        listed = ", ".join(f"{name}: dt = {dt}" for name, dt in periods.items())
        raise ValueError(f"discrete blocks must share one sample period, got {listed}")
    (period,) = distinct
    mixed = any(not discrete(sub) and sub.dt == 0 for sub in subs)
    if period is True and mixed:
        names = ", ".join(periods)
        raise ValueError(f"discrete blocks in a continuous loop need a sample period: {names}")
    return period


class _Linear:
    """``matrix @ v`` over each row's nonzero entries only, so that a NaN in ``v``
    reaches only the rows that read it (``0 * nan`` is nan); a plain gather where
    every row takes one entry with gain 1, as wiring by name does."""

    def __init__(self, matrix):
        matrix = np.asarray(matrix, dtype=float)
        self.n = matrix.shape[0]
        nonzero = matrix != 0
        self.gather = None
        if self.n == 0:
            self.gather = np.zeros(0, dtype=int)
        elif np.all(nonzero.sum(axis=1) == 1) and np.all(matrix[nonzero] == 1.0):
            self.gather = np.argmax(nonzero, axis=1)
        self.rows = [(np.flatnonzero(row), matrix[i, row]) for i, row in enumerate(nonzero)]

    def __call__(self, v):
        if self.gather is not None:
            return v[self.gather]
        out = np.zeros(self.n)
        for i, (cols, gains) in enumerate(self.rows):
            if cols.size:
                out[i] = gains @ v[cols]
        return out


class _Node:
    """One subsystem of the loop: its slices and where its inputs come from."""

    def __init__(self, sys, xs, us, ys, connect_map, held):
        self.sys = sys
        self.xs, self.us, self.ys = xs, us, ys
        self.held = held  # a discrete block in a continuous loop: held between samples
        block = connect_map[us]
        self.nstates = sys.nstates
        self.reads = block != 0  # own inputs <- loop signals
        self.wiring = _Linear(block)

    def inputs(self, base, y_sub):
        u = self.wiring(y_sub)
        return u if base is None else base[self.us] + u


def _schedule(nodes, n_signals, hold):
    """Output evaluations ``(node, mask)`` in an order where each reads only known signals.

    ``mask`` says which of the node's outputs that evaluation provides (None:
    all of them). With ``hold``, held (discrete) blocks are sources, filled in
    beforehand.
    Returns None if the declared structure leaves a cycle.
    """
    needs = []  # per node, per output: the loop signals it reads
    for n in nodes:
        through = np.zeros_like(feedthrough(n.sys)) if (hold and n.held) else feedthrough(n.sys)
        needs.append((through.astype(int) @ n.reads.astype(int)) > 0)
    known = np.zeros(n_signals, dtype=bool)
    for n in nodes:
        if hold and n.held:
            known[n.ys] = True
    sequence = []
    while not known.all():
        computable = [(~known[n.ys]) & ~(needs[k] & ~known).any(axis=1)
                      for k, n in enumerate(nodes)]  # fmt: skip
        done = [k for k, n in enumerate(nodes)
                if (~known[n.ys]).any() and computable[k][~known[n.ys]].all()]  # fmt: skip
        if done:
            for k in done:
                sequence.append((nodes[k], None))
                known[nodes[k].ys] = True
            continue
        partial = [k for k in range(len(nodes)) if computable[k].any()]
        if not partial:
            return None
        # prefer the block whose early outputs someone is waiting for
        waiting = np.zeros(n_signals, dtype=bool)
        for k, n in enumerate(nodes):
            waiting |= needs[k][~known[n.ys]].any(axis=0)
        partial.sort(key=lambda k: not (computable[k] & waiting[nodes[k].ys]).any())
        k = partial[0]
        sequence.append((nodes[k], computable[k].copy()))
        known[nodes[k].ys] |= computable[k]
    return sequence


class _Plan:
    """A schedule of `_schedule`, and for each of its evaluations whether the node's inputs
    are final there (every signal it reads is known by then): those are gathered once, and
    only the other nodes' inputs (``late``) are gathered after the pass.

    ``held``: the held (discrete) blocks' outputs are known from the start.
    """

    def __init__(self, sequence, nodes, n_signals, held):
        self.held = bool(held)
        known = np.zeros(n_signals, dtype=bool)
        for n in held:
            known[n.ys] = True
        done, self.steps = set(), []
        for n, mask in sequence:
            final = id(n) not in done and bool(known[n.reads.any(axis=0)].all())
            if final:
                done.add(id(n))
            self.steps.append((n, mask, final))
            known[n.ys] |= True if mask is None else mask
        self.late = [n for n in nodes if id(n) not in done]


def update_params(sys, params):
    """python-control's parameter update, with fismc's blocks keeping their own values.

    python-control hands every block of an interconnection the loop's params merged by
    name, so a foreign block's ``L`` would become the observer's ``L``. fismc's blocks
    (`fismc.blocks.declaration.owned`) get their own values and the run's ``params``,
    as the fused path gives them; other blocks get python-control's merge.

    Parameters
    ----------
    sys : control.InputOutputSystem
    params : dict or None
        The values of this run, for every block that declares them.

    Examples
    --------
    >>> from fismc.systems import case
    >>> loop = case(5, T=1.0).system
    >>> update_params(loop, {"delta": 0.3})
    >>> loop.syslist[5].name, loop.syslist[5]._current_params["delta"]
    ('plant', 0.3)
    """
    sys._update_params(params)
    _own(sys, params)


def _own(sys, params):
    for block in subsystems(sys)[1:]:
        if owned(block) and not isinstance(block, ct.InterconnectedSystem):
            block._update_params(params)


@contextlib.contextmanager
def owned_params(sys):
    """Within it, python-control's own parameter updates of ``sys`` (the ones
    ``ct.input_output_response`` makes) leave fismc's blocks their values, as
    `update_params` does.

    Parameters
    ----------
    sys : control.InputOutputSystem

    Examples
    --------
    >>> import control as ct
    >>> from fismc.systems import case
    >>> loop = case(5, T=1.0).system
    >>> with owned_params(loop):
    ...     loop._update_params({"delta": 0.2})
    >>> loop.syslist[5]._current_params["delta"]
    0.2
    """
    method = sys._update_params

    def update(params, *args, **kwargs):
        method(params, *args, **kwargs)
        _own(sys, params)

    sys._update_params = update
    try:
        yield
    finally:
        del sys._update_params


class Evaluator:
    """Evaluate ``dx/dt`` and the outputs of a system with each block called once.

    Parameters
    ----------
    sys : control.InputOutputSystem
        A `NonlinearIOSystem` or an `InterconnectedSystem`, continuous or
        discrete, or a sampled-data loop of `fismc.systems.interconnect`.
    params : dict, optional
        Parameter values, as for ``sys.dynamics``; `close` (or leaving a
        ``with`` block) puts the systems' own values back.

    Attributes
    ----------
    period : float or None
        Sample period of the discrete blocks of a sampled-data loop.

    Examples
    --------
    >>> from fismc.systems import case
    >>> c = case(5, T=1.0)
    >>> with Evaluator(c.system) as ev:
    ...     dx, y = ev.evaluate(0.0, c.x0, np.zeros(0), with_outputs=True)
    ...
    >>> dx.shape, y.shape
    ((42,), (102,))
    """

    def __init__(self, sys, params=None):
        self.sys = sys
        self._saved = [
            (s, s._current_params) for s in subsystems(sys) if hasattr(s, "_update_params")
        ]
        update_params(sys, params)
        self.interconnected = isinstance(sys, ct.InterconnectedSystem)
        self.period = None
        self.generic = not self.interconnected
        if self.generic:
            return
        period = shared_period(sys.syslist)
        mixed = period is not None and any(sub.dt == 0 for sub in sys.syslist)
        self.period = period if mixed else None
        nodes = []
        xi = ui = yi = 0
        for sub in sys.syslist:
            nodes.append(
                _Node(
                    sub,
                    slice(xi, xi + sub.nstates),
                    slice(ui, ui + sub.ninputs),
                    slice(yi, yi + sub.noutputs),
                    sys.connect_map,
                    held=mixed and discrete(sub),
                )
            )
            xi, ui, yi = xi + sub.nstates, ui + sub.ninputs, yi + sub.noutputs
        self.nodes = nodes
        self.n_sub_inputs, self.n_sub_outputs = ui, yi
        self.live = _schedule(nodes, yi, hold=False)
        self.hold = _schedule(nodes, yi, hold=True) if mixed else self.live
        if mixed and self.hold is None:
            raise ValueError(
                "the continuous blocks of this sampled-data loop form an algebraic loop "
                "(by their declared feedthrough)"
            )
        if self.hold is None:
            self.generic = True  # a cycle by the declarations: python-control resolves it
        self.held_nodes = [n for n in nodes if n.held]
        self._live = None if self.live is None else _Plan(self.live, nodes, yi, ())
        self._hold = _Plan(self.hold, nodes, yi, self.held_nodes) if mixed else self._live
        self.held = np.zeros(yi)
        self.output_map = _Linear(sys.output_map)
        self.input_map = _Linear(sys.input_map)
        self._tables = {}  # id(node) -> (time -> row index, rows, (time, failure)): `prefetch`

    def prefetch(self, times):
        """Tabulate the blocks that are functions of time (the reference) at ``times``, the
        times a run will evaluate the loop at, in one call each (their IK at many times
        at once); an evaluation at another time calls the block as before."""
        if self.generic:
            return
        times = np.unique(np.asarray(times, dtype=float))  # in order: a failure cuts once
        for n in self.nodes:
            if time_function(n.sys) is not None:
                rows, failed = time_table(n.sys)(times)
                kept = times if failed is None else times[: failed[0]]
                stop = None if failed is None else (times[failed[0]], failed[1])
                self._tables[id(n)] = ({float(t): i for i, t in enumerate(kept)}, rows, stop)

    def _out(self, n, t, x, u):
        """A block's outputs: from its `prefetch` table where it has ``t``; from the time
        the table failed at on (a path wrong between two times of the run, which a time
        asked on its own cannot show), its failure."""
        table = self._tables.get(id(n))
        if table is not None:
            i = table[0].get(t)
            if i is not None:
                return table[1][i]
            if table[2] is not None and t >= table[2][0]:
                raise table[2][1]
        return n.sys._out(t, x, u)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        """Put back the parameter values the systems had before this evaluator."""
        for s, current in self._saved:
            s._current_params = current

    def set_params(self, params):
        """Change the parameter values (merged as `update_params` merges them)."""
        update_params(self.sys, params)

    def evaluate(self, t, x, u, with_outputs=False):
        """``dx/dt`` (``x[k+1]`` for a discrete system) and, if asked, the outputs.

        In a sampled-data loop the discrete blocks' states do not move
        (their rate is 0) and their outputs are the held ones.
        """
        sys = self.sys
        if self.generic:
            dx = sys._rhs(t, x, u) if sys.nstates else np.zeros(0)
            return (dx, sys._out(t, x, u)) if with_outputs else (dx, None)
        y_sub, u_sub = self._signals(t, x, u, self._hold)
        dx = np.zeros(sys.nstates)
        for n in self.nodes:
            if n.nstates and not n.held:
                dx[n.xs] = n.sys._rhs(t, x[n.xs], u_sub[n.us])
        if not with_outputs:
            return dx, None
        return dx, self.output_map(np.concatenate((y_sub, u_sub)))

    def outputs(self, t, x, u):
        """The system outputs at ``(t, x, u)``, without the derivatives."""
        if self.generic:
            return self.sys._out(t, x, u)
        return self.output_map(np.concatenate(self._signals(t, x, u, self._hold)))

    def sample(self, t, x, u):
        """At a sampling instant: hold the discrete blocks' outputs, return their next states.

        Returns
        -------
        ndarray
            ``x`` with the discrete blocks' states replaced by ``x[k+1]``.
        """
        if self.live is not None:
            y_sub, u_sub = self._signals(t, x, u, self._live)
        else:
            y_sub, u_sub = self._settle(t, x, u)
        x_next = np.array(x, dtype=float)
        for n in self.held_nodes:
            self.held[n.ys] = y_sub[n.ys]
            if n.nstates:
                x_next[n.xs] = n.sys._rhs(t, x[n.xs], u_sub[n.us])
        return x_next

    def _settle(self, t, x, u):
        """Where the declarations leave a cycle through a discrete block at a sampling
        instant: pass over the loop until the discrete outputs stop changing, as
        python-control resolves its static signals."""
        for _ in range(len(self.nodes) + 1):
            y_sub, u_sub = self._signals(t, x, u, self._hold)
            new = self.held.copy()
            for n in self.held_nodes:
                new[n.ys] = n.sys._out(t, x[n.xs], u_sub[n.us])
            if np.array_equal(new, self.held):
                return y_sub, u_sub
            self.held = new
        raise RuntimeError(f"algebraic loop through the discrete blocks at t = {t:g} s")

    def _signals(self, t, x, u, plan):
        """Every block's outputs and final inputs, each block's output computed once."""
        base = self.input_map(u) if u.size else None
        y_sub = np.zeros(self.n_sub_outputs)
        for n in self.held_nodes if plan.held else ():
            y_sub[n.ys] = self.held[n.ys]
        u_sub = np.empty(self.n_sub_inputs)
        # outputs in dependency order (an output is computed from known signals only) ...
        for n, mask, final in plan.steps:
            u_n = n.inputs(base, y_sub)
            if final:
                u_sub[n.us] = u_n
            y = self._out(n, t, x[n.xs], u_n)
            if mask is None:
                y_sub[n.ys] = y
            else:
                y_sub[n.ys][mask] = y[mask]
        # ... then every input is final
        for n in plan.late:
            u_sub[n.us] = n.inputs(base, y_sub)
        return y_sub, u_sub
