"""A loop of fismc blocks compiled whole: the fused path of `simulate` and `simulate_batch`.

When every block of a continuous loop is a fismc block (its equations are a
`fismc.model.block.BlockModel`, or it is a pure function of time such as the
reference), the loop's ``dx/dt`` and outputs are composed symbolically, in the
order `fismc.systems.evaluation.Evaluator` evaluates them, from the same
expressions the blocks' compiled functions run, and compiled with the
fixed-step integrator (`fismc.native.stepper`). A run then makes one call into
C. The blocks that are functions of time are tabulated at every time the
steps ask for, with the same function the generic path calls. Both paths do
the same floating-point operations, so they agree to the last bit in practice.

Any other loop (a block of your own, an imported FMU, a discrete block) has
no fused form; `fused_loop` says why.
"""

import hashlib
from dataclasses import dataclass

import casadi as cs
import control as ct
import numpy as np

from ..blocks.declaration import model_of, time_function
from ..native.stepper import FusedStepper
from .evaluation import Evaluator, discrete

__all__ = ["LoopModel", "FusedLoop", "fused_loop", "loop_model"]


@dataclass(frozen=True, eq=False)
class LoopModel:
    """A loop's equations as CasADi functions of ``(t, x, u, r, p)``.

    ``u`` are the loop's external inputs, ``r`` the outputs of its blocks that
    are functions of time (`table`), ``p`` every block's params (`pack`).

    Attributes
    ----------
    rhs, out : casadi.Function
        ``-> dx`` and ``-> y`` (the loop's outputs).
    models : list of (index, BlockModel)
        The blocks with equations, by their index in ``sys.syslist``.
    timed : list of (index, slice)
        The blocks that are functions of time, and their entries of ``r``.
    """

    rhs: object
    out: object
    models: list
    timed: list

    @property
    def nr(self):
        return self.rhs.size1_in(3)

    def pack(self, sys, params=None):
        """``p`` of the loop ``sys`` (of this structure): every block's params merged with
        ``params``, then the blocks' distinct fixed numbers (one arm's, shared by the
        blocks of that arm), all from ``sys``'s own blocks."""
        models = [(i, model_of(sys.syslist[i])) for i, _ in self.models]
        parts = [model.pack({**sys.syslist[i].params, **(params or {})})[: -model.fixed.size
                 or None] for i, model in models]  # fmt: skip
        return np.concatenate(parts + _distinct_fixed(models))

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


def _block_table(block, times):
    """``fn(t)`` of a time block at ``times``, and where it failed; kept on the block for
    the next loop that asks for the same times (cases sharing one reference)."""
    tables = block.__dict__.setdefault("_fismc_tables", {})
    key = hashlib.sha1(np.ascontiguousarray(times, dtype=float).tobytes()).hexdigest()
    if key not in tables:
        fn = time_function(block)
        rows, failed = np.zeros((len(times), block.noutputs)), None
        for k, t in enumerate(times):
            try:
                rows[k] = fn(float(t))
            except Exception as exc:  # noqa: BLE001 - handed on with its time
                failed = (k, exc)
                break
        if len(tables) >= 4:
            tables.pop(next(iter(tables)))
        tables[key] = (rows, failed)
    return tables[key]


def _distinct_fixed(models):
    """The distinct fixed vectors of ``models`` (equal ones once), in order of first use."""
    seen = {}
    for _, model in models:
        seen.setdefault(model.fixed.tobytes(), model.fixed)
    return list(seen.values())


def _reason(sys):
    """Why ``sys`` has no fused form, or None."""
    if not isinstance(sys, ct.InterconnectedSystem):
        return "it is not an interconnected system"
    if discrete(sys) or any(discrete(sub) for sub in sys.syslist):
        return "it has discrete-time blocks"
    for sub in sys.syslist:
        if isinstance(sub, ct.InterconnectedSystem):
            return f"block {sub.name!r} is itself an interconnection"
        if model_of(sub) is None and time_function(sub) is None:
            return f"block {sub.name!r} is not a fismc block with compiled equations"
    return None


def _structure_key(sys):
    parts = [repr([(model_of(s).key if model_of(s) else ("time", s.noutputs), s.nstates,
                    s.ninputs, s.noutputs) for s in sys.syslist])]  # fmt: skip
    models = [m for m in map(model_of, sys.syslist) if m is not None]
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
        raise ValueError(f"{sys.name} has no fused form: {reason}")
    ev = Evaluator(sys)
    ev.close()
    if ev.generic:
        raise ValueError(f"{sys.name} has no fused form: its declared feedthrough has a cycle")
    index = {id(n): k for k, n in enumerate(ev.nodes)}
    models, timed, nr = [], [], 0
    for k, sub in enumerate(sys.syslist):
        if model_of(sub) is not None:
            models.append((k, model_of(sub)))
        else:
            timed.append((k, slice(nr, nr + sub.noutputs)))
            nr += sub.noutputs
    fixed = [f.tobytes() for f in _distinct_fixed(models)]
    n_tune = [model.np - model.fixed.size for _, model in models]
    n_fixed = [len(f) // 8 for f in fixed]
    t, x = cs.SX.sym("t"), cs.SX.sym("x", sys.nstates)
    u, r = cs.SX.sym("u", sys.ninputs), cs.SX.sym("r", nr)
    p = cs.SX.sym("p", sum(n_tune) + sum(n_fixed))
    starts = np.cumsum([sum(n_tune)] + n_fixed)
    p_of, k0 = {}, 0
    for (k, model), n in zip(models, n_tune, strict=True):
        j = fixed.index(model.fixed.tobytes())
        p_of[k] = cs.vertcat(p[k0 : k0 + n], p[int(starts[j]) : int(starts[j]) + n_fixed[j]])
        k0 += n
    r_of = dict(timed)
    base = _apply(ev.input_map, [u[i] for i in range(sys.ninputs)]) if sys.ninputs else None
    y = [cs.SX(0.0)] * ev.n_sub_outputs

    def inputs(node):
        got = _apply(node.wiring, y)
        if base is not None:
            rows = range(node.us.start, node.us.stop)
            got = [base[i] + g for i, g in zip(rows, got, strict=True)]
        return cs.vertcat(*got) if got else cs.SX(0, 1)

    for node, mask in ev.live:
        k = index[id(node)]
        if k in r_of:
            values = r[r_of[k]]
        else:
            model = model_of(node.sys)
            values = model.out(t, x[node.xs], inputs(node), p_of[k])
        for j, row in enumerate(range(node.ys.start, node.ys.stop)):
            if mask is None or mask[j]:
                y[row] = values[j]
    u_sub = [inputs(node) for node in ev.nodes]
    dx = []
    for node, u_node in zip(ev.nodes, u_sub, strict=True):
        if node.nstates:
            k = index[id(node)]
            dx.append(model_of(node.sys).rhs(t, x[node.xs], u_node, p_of[k]))
    signals = y + [u_node[i] for u_node in u_sub for i in range(u_node.shape[0])]
    outputs = _apply(ev.output_map, signals)
    args, names = [t, x, u, r, p], ["t", "x", "u", "r", "p"]
    dx = cs.vertcat(*dx) if dx else cs.SX(0, 1)
    rhs = cs.Function("rhs", args, [cs.densify(dx)], names, ["dx"])
    out = cs.Function("out", args, [cs.densify(cs.vertcat(*outputs))], names, ["y"])
    return LoopModel(rhs, out, models, timed)


def _compiled(key, sys):
    model = loop_model(sys)
    t, x, u, r, p = model.rhs.sx_in()
    no_u = [t, x, r, p]  # the fused stepper runs loops without external inputs
    rhs = cs.Function("rhs", no_u, [model.rhs(t, x, cs.SX(0, 1), r, p)])
    out = cs.Function("out", no_u, [model.out(t, x, cs.SX(0, 1), r, p)])  # the stepper CSEs
    stepper = FusedStepper(f"fismc_loop_{key}", rhs, out)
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
        _CACHE[key] = _compiled(key, sys)
    loop = _CACHE[key]
    if loop is None:
        return "no C compiler: the model runs in CasADi's virtual machine"
    return loop


_CACHE = {}
