"""A loop of fismc blocks compiled whole: the fused path of `simulate` and `simulate_batch`.

When every block of a continuous loop is a fismc block (its equations are a
`fismc.model.block.BlockModel`, or it is a pure function of time such as the
reference), the loop's ``dx/dt`` and outputs are composed symbolically, in the
order `fismc.systems.evaluation.Evaluator` evaluates them, from the same
expressions the blocks' compiled functions run, and compiled with the
fixed-step integrator (`fismc.native.stepper`). A run then makes one call into
C. The blocks that are functions of time are tabulated at every time the
steps ask for, with the same compiled code the generic path calls (the reference's
in one call, `fismc.native.reference`). Both paths do
the same floating-point operations, so they agree to the last bit in practice.

A block of your own (a ``ct.nlsys`` of Python functions) joins the fused loop
where CasADi can trace its functions (`fismc.systems.traced`): it is then
compiled with the rest. Any other loop (a block whose functions cannot be
traced, an imported FMU, a discrete block of Python functions) has no fused
form; `fused_loop` says why, and `block_paths` says how each block of a run
was evaluated.

At over 400 lines it stays whole: the loop's model built from its blocks and the
`FusedLoop` that runs it share that model's layout of states, inputs and parameters.
"""

import functools
import hashlib
import threading
from dataclasses import dataclass

import casadi as cs
import control as ct
import numpy as np

from ..blocks.declaration import discretized, model_of, time_function, time_table
from ..model.block import BlockModel
from ..native.build import why_not_compiled
from ..native.stepper import FusedStepper
from ._stepping import euler_step, rk4_step
from .evaluation import Evaluator, discrete
from .traced import traced_model

__all__ = ["LoopModel", "FusedLoop", "block_paths", "fused_loop", "loop_model"]


@dataclass(frozen=True, eq=False)
class LoopModel:
    """A loop's equations as CasADi functions of ``(t, x, u, r, p, z)``.

    ``u`` are the loop's external inputs, ``r`` the outputs of its blocks that
    are functions of time (`table`), ``p`` every block's params (`pack`), ``z`` the
    held outputs of its discrete blocks (a sampled-data loop; else empty).

    Attributes
    ----------
    rhs, out : casadi.Function
        ``-> dx`` and ``-> y`` (the loop's outputs); the discrete blocks' states
        do not move between samples.
    sample : casadi.Function
        ``(t, x, r, p) -> (x_next, z)`` at a sampling instant: the discrete blocks'
        outputs, and ``x`` with their states moved to ``x[k+1]``
        (`fismc.systems.discretize`).
    models : list of (index, BlockModel)
        The blocks with equations, by their index in ``sys.syslist`` (a discrete
        block's are those of the continuous block it was made from).
    timed : list of (index, slice)
        The blocks that are functions of time, and their entries of ``r``.
    """

    rhs: object
    out: object
    sample: object
    models: list
    timed: list

    @property
    def nz(self):
        return self.rhs.size1_in(5)

    def period(self, sys):
        """The sample period of the discrete blocks of ``sys`` (of this structure), or None;
        it is ``p``'s last entry (`pack`), so one library serves every period."""
        return _period(sys) if self.nz else None

    @property
    def nr(self):
        return self.rhs.size1_in(3)

    def pack(self, sys, params=None):
        """``p`` of the loop ``sys`` (of this structure): every block's params merged with
        ``params``, then the blocks' distinct fixed numbers (one arm's, shared by the
        blocks of that arm), all from ``sys``'s own blocks."""
        period = [np.array([self.period(sys)])] if self.nz else []
        return np.concatenate([pack_params(sys, self.models, params)] + period)

    def table(self, sys, times):
        """The time blocks' outputs at ``times`` (1-D), one row per time.

        Returns
        -------
        rows : ndarray, shape (len(times), nr)
        failed : (int, Exception) or None
            The first time index where a block raised, and what; the rows
            before it are filled.
        """
        rows = np.zeros((len(times), self.nr))
        failed = None
        for i, span in self.timed:
            block_rows, block_failed = _block_table(sys.syslist[i], times)
            rows[:, span] = block_rows
            if block_failed is not None and (failed is None or block_failed[0] < failed[0]):
                failed = block_failed
        return rows, failed


@dataclass(frozen=True, eq=False)
class FusedLoop:
    """A loop compiled whole with its integrator.

    Attributes
    ----------
    model : LoopModel
    stepper : fismc.native.stepper.FusedStepper
    """

    model: LoopModel
    stepper: object


_TABLES_LOCK = threading.Lock()


def _block_table(block, times):
    """``fn(t)`` of a time block at ``times``, and where it failed; kept on the block for
    the next loop that asks for the same times (cases sharing one reference). Threads that
    ask at once wait for one computation."""
    key = hashlib.sha1(np.ascontiguousarray(times, dtype=float).tobytes()).hexdigest()
    with _TABLES_LOCK:
        tables = block.__dict__.setdefault("_fismc_tables", {})
        if key not in tables:
            if len(tables) >= 4:
                tables.pop(next(iter(tables)))
            tables[key] = time_table(block)(times)
        return tables[key]


def _distinct_fixed(models):
    """The distinct fixed vectors of ``models`` (equal ones once), in order of first use."""
    seen = {}
    for _, model in models:
        seen.setdefault(model.fixed.tobytes(), model.fixed)
    return list(seen.values())


def _period(sys):
    """The sample period of a sampled-data loop's discrete blocks (one for all)."""
    return next(float(s.dt) for s in sys.syslist if discrete(s))


def _model(sub):
    """The `BlockModel` of a block, or of the continuous block a discrete one was made from
    (`fismc.systems.discretize`): fismc's own, or a foreign block's traced one; or None."""
    block = _source(sub)
    model = model_of(block)
    if model is None and time_function(block) is None:
        traced = traced_model(block)
        model = traced if isinstance(traced, BlockModel) else None
    return model


def _source(sub):
    """The block whose equations ``sub`` runs: itself, or the continuous block it was
    discretised from."""
    made = discretized(sub)
    return made.source if made is not None else sub


def _ours(sub):
    return model_of(_source(sub)) is not None or time_function(sub) is not None


def block_paths(sys, compiled):
    """How each block of ``sys`` is evaluated in a run.

    Parameters
    ----------
    sys : control.InputOutputSystem
    compiled : bool or collection of str
        True: the loop ran fused; else the names of the blocks that ran in compiled
        segments (`fismc.systems.partial`), none on the generic path.

    Returns
    -------
    dict
        Block name -> ``"fused"`` (fismc's equations, in the loop's compiled code),
        ``"traced"`` (a foreign block's functions traced by CasADi, `fismc.systems.traced`,
        and compiled with them), ``"compiled"`` (its own compiled functions, called
        from Python one block at a time) or ``"python"`` (its Python functions).

    Examples
    --------
    >>> from fismc.systems import case
    >>> paths = block_paths(case(5, T=1.0).system, True)
    >>> paths["plant"], paths["reference"]
    ('fused', 'fused')
    >>> block_paths(case(5, T=1.0).system, ())["plant"]
    'compiled'
    """
    subs = sys.syslist if isinstance(sys, ct.InterconnectedSystem) else [sys]
    paths = {}
    for sub in subs:
        if compiled is True or sub.name in compiled:
            paths[sub.name] = "fused" if _ours(sub) else "traced"
        else:
            ours = model_of(_source(sub)) is not None or time_function(sub) is not None
            paths[sub.name] = "compiled" if ours else "python"
    return paths


def _reason(sys):
    """Why ``sys`` has no fused form, or None."""
    if not isinstance(sys, ct.InterconnectedSystem):
        return "it is not an interconnected system"
    if discrete(sys):
        return "it is a discrete-time system"
    for sub in sys.syslist:
        if isinstance(sub, ct.InterconnectedSystem):
            return f"block {sub.name!r} is itself an interconnection"
        if _model(sub) is None and time_function(sub) is None:
            why = traced_model(_source(sub))
            return f"block {sub.name!r} is not a fismc block, and cannot be compiled: {why}"
    return None


def _structure_key(sys):
    parts = [repr([(_model(s).key if _model(s) else ("time", s.noutputs), discrete(s),
                    discretized(s) and discretized(s).method, s.nstates, s.ninputs, s.noutputs)
                   for s in sys.syslist])]  # fmt: skip
    models = [m for m in map(_model, sys.syslist) if m is not None]
    fixed = [f.tobytes() for f in _distinct_fixed([(None, m) for m in models])]
    parts.append(repr([fixed.index(m.fixed.tobytes()) for m in models]))  # who shares an arm
    digest = hashlib.sha1("|".join(parts).encode())
    for matrix in (sys.connect_map, sys.input_map, sys.output_map):
        digest.update(np.ascontiguousarray(matrix, dtype=float).tobytes())
    return digest.hexdigest()[:16]


def _apply(wiring, y):
    """``wiring`` (`evaluation._Linear`) on a list of SX entries."""
    if wiring.gather is not None:
        return [y[j] for j in wiring.gather]
    return [sum((g * y[j] for j, g in zip(cols, gains, strict=True)), cs.SX(0.0))
            for cols, gains in wiring.rows]  # fmt: skip


def loop_model(sys):
    """The `LoopModel` of a loop of fismc blocks.

    Raises
    ------
    ValueError
        If the loop has no fused form (the message says why).
    """
    reason = _reason(sys)
    if reason is not None:
        raise _NoFusedForm(sys.name, reason)
    ev = Evaluator(sys)
    ev.close()
    if ev.generic:
        raise _NoFusedForm(sys.name, "its declared feedthrough has a cycle (an algebraic loop)")
    models, timed, held, nr, nz = [], [], {}, 0, 0
    for k, sub in enumerate(sys.syslist):
        if _model(sub) is not None:
            models.append((k, _model(sub)))
            if discrete(sub):
                held[k] = slice(nz, nz + sub.noutputs)
                nz += sub.noutputs
        else:
            timed.append((k, slice(nr, nr + sub.noutputs)))
            nr += sub.noutputs
    if held and ev.live is None:
        raise _NoFusedForm(sys.name, "its discrete blocks form an algebraic loop at the "
                           "sampling instants")  # fmt: skip
    sym = _Symbols(sys, ev, models, bool(nz))
    t, x, u, p = sym.t, sym.x, sym.u, sym.p
    r, z = cs.SX.sym("r", nr), cs.SX.sym("z", nz)
    r_of, model_at, p_of, index = dict(timed), sym.model_at, sym.p_of, sym.index

    def signals(plan, holding):
        """Every block's outputs and inputs, in the order of ``plan``; with ``holding``,
        the discrete blocks' outputs are ``z``."""
        y = [cs.SX(0.0)] * ev.n_sub_outputs
        if holding:
            for k, zs in held.items():
                y[ev.nodes[k].ys] = [z[i] for i in range(zs.start, zs.stop)]
        for node, mask in plan:
            k = index[id(node)]
            _put(y, node, mask, r[r_of[k]] if k in r_of else sym.outputs(node, y))
        return y, [sym.inputs(node, y) for node in ev.nodes]

    y, u_sub = signals(ev.hold, True)
    dx = []
    for node, u_node in zip(ev.nodes, u_sub, strict=True):
        k = index[id(node)]
        if node.nstates:
            dx.append(cs.SX.zeros(node.nstates) if k in held else
                      model_at[k].rhs(t, x[node.xs], u_node, p_of[k]))  # fmt: skip
    outputs = _apply(ev.output_map, y + [u_node[i] for u_node in u_sub
                                         for i in range(u_node.shape[0])])  # fmt: skip
    args, names = [t, x, u, r, p, z], ["t", "x", "u", "r", "p", "z"]
    dx = cs.vertcat(*dx) if dx else cs.SX(0, 1)
    rhs = cs.Function("rhs", args, [cs.densify(dx)], names, ["dx"])
    out = cs.Function("out", args, [cs.densify(cs.vertcat(*outputs))], names, ["y"])
    return LoopModel(rhs, out, _sample(ev, index, held, model_at, p_of, signals, (t, x, u, r, p)),
                     models, timed)  # fmt: skip


def _put(y, node, mask, values):
    """Write a block's output ``values`` into the loop's signals ``y`` (a list), the
    entries of ``mask`` only where one is given (`Evaluator`'s schedule)."""
    for j, row in enumerate(range(node.ys.start, node.ys.stop)):
        if mask is None or mask[j]:
            y[row] = values[j]


class _Symbols:
    """The symbols of a loop's functions, ``t, x, u`` and ``p`` (every block's params, then
    their distinct fixed numbers, then ``extra`` entries), and each block's share of ``p``.

    ``models`` are ``(index in sys.syslist, BlockModel)``; `pack_params` packs ``p``.
    """

    def __init__(self, sys, ev, models, extra=0):
        self.ev, self.index = ev, {id(n): k for k, n in enumerate(ev.nodes)}
        self.model_at = dict(models)
        fixed = [f.tobytes() for f in _distinct_fixed(models)]
        n_tune = [model.np - model.fixed.size for _, model in models]
        n_fixed = [len(f) // 8 for f in fixed]
        self.t, self.x = cs.SX.sym("t"), cs.SX.sym("x", sys.nstates)
        self.u = cs.SX.sym("u", sys.ninputs)
        self.p = p = cs.SX.sym("p", sum(n_tune) + sum(n_fixed) + extra)
        starts = np.cumsum([sum(n_tune)] + n_fixed)
        self.p_of, k0 = {}, 0
        for (k, model), n in zip(models, n_tune, strict=True):
            j = fixed.index(model.fixed.tobytes())
            self.p_of[k] = cs.vertcat(_entries(p, k0, n), _entries(p, int(starts[j]), n_fixed[j]))
            k0 += n
        u = self.u
        self.base = _apply(ev.input_map, [u[i] for i in range(u.shape[0])]) if u.shape[0] else None

    def inputs(self, node, y):
        """A block's inputs from the signals ``y`` (a list) and the loop's inputs."""
        got = _apply(node.wiring, y)
        if self.base is not None:
            rows = range(node.us.start, node.us.stop)
            got = [self.base[i] + g for i, g in zip(rows, got, strict=True)]
        return cs.vertcat(*got) if got else cs.SX(0, 1)

    def outputs(self, node, y):
        k = self.index[id(node)]
        return self.model_at[k].out(self.t, self.x[node.xs], self.inputs(node, y), self.p_of[k])

    def rhs(self, node, u_node):
        k = self.index[id(node)]
        return self.model_at[k].rhs(self.t, self.x[node.xs], u_node, self.p_of[k])


def _entries(p, start, n):
    """``p[start : start + n]`` as a column (a slice of a 1x1 SX can come out a row)."""
    return p[start : start + n] if n else cs.SX(0, 1)


def pack_params(sys, models, params=None):
    """``p`` of `_Symbols` for the loop ``sys``: the params of the blocks ``models`` (by
    index in ``sys.syslist``) merged with ``params``, then their distinct fixed numbers
    (one arm's, shared by the blocks of that arm), all from ``sys``'s own blocks."""
    models = [(i, _model(sys.syslist[i])) for i, _ in models]
    parts = [model.pack({**sys.syslist[i].params, **(params or {})})[: -model.fixed.size
             or None] for i, model in models]  # fmt: skip
    return np.concatenate(parts + _distinct_fixed(models))


def _sample(ev, index, held, model_at, p_of, signals, symbols):
    """``sample(t, x, u, r, p) -> (x_next, z)`` (`LoopModel.sample`), as the generic path
    samples (`fismc.systems.evaluation.Evaluator.sample`): every block live, then each
    discrete block's map, one step of its method over the period with its input held."""
    t, x, u, r, p = symbols
    x_next, z = [x[i] for i in range(x.shape[0])], []
    if held:
        y, u_sub = signals(ev.live, False)
        for k in sorted(held, key=lambda k: held[k].start):
            node, made = ev.nodes[k], discretized(ev.nodes[k].sys)
            z += y[node.ys]
            if node.nstates and made is None:  # a traced discrete block: its own map
                x_k = model_at[k].rhs(t, x[node.xs], u_sub[index[id(node)]], p_of[k])
                x_next[node.xs] = [x_k[i] for i in range(node.nstates)]
            elif node.nstates:
                step = rk4_step if made.method == "rk4" else euler_step
                f = functools.partial(_held_rhs, model_at[k], u_sub[index[id(node)]], p_of[k])
                x_k = step(f, t, x[node.xs], p[p.shape[0] - 1])
                x_next[node.xs] = [x_k[i] for i in range(node.nstates)]
    args, names = [t, x, u, r, p], ["t", "x", "u", "r", "p"]
    return cs.Function("sample", args, [cs.densify(cs.vertcat(*x_next)) if x_next else
                                        cs.SX(0, 1), cs.densify(cs.vertcat(*z)) if z else
                                        cs.SX(0, 1)], names, ["x_next", "z"])  # fmt: skip


def _held_rhs(model, u, p, t, x):
    """``dx/dt`` of a block's equations with its input held."""
    return model.rhs(t, x, u, p)


def _compiled(key, sys):
    model = loop_model(sys)
    t, x, u, r, p, z = model.rhs.sx_in()
    no_u = [t, x, r, p, z]  # the fused stepper runs loops without external inputs
    rhs = cs.Function("rhs", no_u, [model.rhs(t, x, cs.SX(0, 1), r, p, z)])
    out = cs.Function("out", no_u, [model.out(t, x, cs.SX(0, 1), r, p, z)])  # the stepper CSEs
    sample = cs.Function("sample", [t, x, r, p], model.sample(t, x, cs.SX(0, 1), r, p))
    stepper = FusedStepper(f"fismc_loop_{key}", rhs, out, sample)
    return FusedLoop(model, stepper) if stepper.available else None


def fused_loop(sys):
    """The compiled form of ``sys``, or the reason it has none (a str).

    Loops of one structure (blocks, wiring) share one compiled library and
    one `FusedLoop`; their numbers come in through `FusedLoop.pack`.

    Parameters
    ----------
    sys : control.InputOutputSystem

    Returns
    -------
    FusedLoop or str

    Examples
    --------
    >>> import control as ct
    >>> from fismc.systems import case
    >>> type(fused_loop(case(5, T=1.0).system)).__name__
    'FusedLoop'
    >>> fused_loop(ct.ss(-1, 1, 1, 0))
    'it is not an interconnected system'
    """
    reason = _reason(sys)
    if reason is None and sys.ninputs:
        reason = "it has external inputs"
    if reason is not None:
        return reason
    key = _structure_key(sys)
    if key not in _CACHE:
        try:
            _CACHE[key] = _compiled(key, sys)
        except _NoFusedForm as exc:
            _CACHE[key] = exc.reason
    loop = _CACHE[key]
    if loop is None:
        return why_not_compiled()
    return loop


class _NoFusedForm(ValueError):
    """`loop_model`'s refusal of a loop, with the reason alone."""

    def __init__(self, name, reason):
        super().__init__(f"{name} has no fused form: {reason}")
        self.reason = reason


_CACHE = {}
