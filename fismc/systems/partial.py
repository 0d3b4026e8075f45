"""Partial fusion: the compiled blocks of a loop run together, around the Python blocks.

A loop with a block whose functions CasADi cannot trace (`fismc.systems.traced`: a
Python ``max``, a branch on a value, a table) has no fused form. Its other blocks
need not pay for it one by one. The schedule of `fismc.systems.evaluation.Evaluator`
is cut at the Python blocks into segments, each maximal run of compiled blocks
(fismc's, and foreign ones traced) one compiled call, and every compiled block's
``dx/dt`` in the last one:

- `SegmentedLoop`: a continuous loop on the fixed-step methods runs in C as a fused
  loop does (`fismc.native.stepper.SegmentedStepper`: RK4, the output sampling, the
  reference tabulated once), and calls the Python blocks back at each stage;
- `PartialEvaluator`: anywhere else (``"ivp"``, a sampled-data loop), the segments
  are called from Python, a drop-in for the `Evaluator` in every solver of
  `fismc.systems.simulate`.

Both do the same floating-point operations as the blocks' own compiled functions
and the generic path's steps, so a run equals the generic path's to the last bit. A
loop of one structure (blocks, wiring) shares one compiled library, built once.
"""

import ctypes
import hashlib

import casadi as cs
import control as ct
import numpy as np

from ..blocks.declaration import time_function
from ..native._binding import NativeFunction
from ..native.build import library
from ..native.stepper import CALLBACK, SegmentedStepper
from .evaluation import Evaluator, discrete
from .fused import LoopModel, _apply, _model, _put, _structure_key, _Symbols, pack_params
from .hybrid import event_blocks

__all__ = ["PartialEvaluator", "SegmentedLoop", "partial_evaluator", "segmented_loop"]


def _plans(ev):
    """The plans `Evaluator` evaluates: the one between samples, and at sampling instants."""
    return [ev._hold] if ev._live is ev._hold or ev._live is None else [ev._hold, ev._live]


def _key(sys, ev):
    """The loop's structure and its plans, by block index: one library per key."""
    plans = [[(ev.nodes.index(n), None if m is None else m.tolist()) for n, m, _ in plan.steps]
             for plan in _plans(ev)]  # fmt: skip
    return hashlib.sha1((_structure_key(sys) + repr(plans)).encode()).hexdigest()[:16]


def _cut(steps, called, index, y_in, outputs):
    """A plan's ``steps`` cut at the blocks ``called`` back into Python (their indices),
    those that read nothing (the reference) first so that they split no run.

    Returns
    -------
    parts : list
        ``("c", y)``: the loop's signals (a list of SX) after a run of compiled blocks,
        from the signals ``y_in`` it starts from; ``("py", k, mask)``: block ``k``'s call.
    trailing : list of SX
        The signals after the run that follows the last call (``y_in`` where none does).
    """
    steps = sorted(steps, key=lambda step: not (step[0].sys.ninputs == 0
                                                and index[id(step[0])] in called))  # fmt: skip
    parts, run = [], None
    for node, mask, _ in steps:
        k = index[id(node)]
        if k in called:
            if run is not None:
                parts.append(("c", run))
            parts.append(("py", k, mask))
            run = None
            continue
        run = [y_in[i] for i in range(y_in.shape[0])] if run is None else run
        _put(run, node, mask, outputs(node, run))
    return parts, run if run is not None else [y_in[i] for i in range(y_in.shape[0])]


def _rates(sys, ev, sym, y, compiled):
    """``dx/dt`` of the ``compiled`` blocks from the signals ``y``, zeros for the others."""
    dx = [cs.SX(0.0)] * sys.nstates
    for k in sorted(compiled):
        node = ev.nodes[k]
        if node.nstates:
            rate = sym.rhs(node, sym.inputs(node, y))
            dx[node.xs] = [rate[i] for i in range(node.nstates)]
    return cs.densify(cs.vertcat(*dx) if dx else cs.SX(0, 1))


def _build(sys, ev, name):
    """The segments of each plan, compiled into the library ``name``, the blocks' models
    (for `pack_params`) and the indices of the compiled blocks; None without a library."""
    models = [(k, _model(sub)) for k, sub in enumerate(sys.syslist) if _model(sub) is not None]
    sym = _Symbols(sys, ev, models)
    compiled = {k for k in sym.model_at if not ev.nodes[k].held}
    called = set(range(len(ev.nodes))) - compiled
    y_in = cs.SX.sym("y", ev.n_sub_outputs)
    args, names = [sym.t, sym.x, sym.u, sym.p, y_in], ["t", "x", "u", "p", "y"]
    fns, plans = [], []
    for j, plan in enumerate(_plans(ev)):
        parts, y = _cut(plan.steps, called, sym.index, y_in, sym.outputs)
        for i, part in enumerate(parts):
            if part[0] == "c":
                out = cs.densify(cs.vertcat(*part[1]))
                parts[i] = ("c", cs.Function(f"{name}_{j}_{i}", args, [out], names, ["y_out"]))
                fns.append(parts[i][1])
        outs = [cs.densify(cs.vertcat(*y)), _rates(sys, ev, sym, y, compiled)]
        fns.append(cs.Function(f"{name}_{j}_tail", args, outs, names, ["y_out", "dx"]))
        plans.append((parts, fns[-1]))
    lib = library(name, fns)
    if lib is None:
        return None
    native = {fn.name(): NativeFunction(fn, lib) for fn in fns}
    # per plan: its steps, ``(True, compiled run, None)`` or ``(False, block k, mask)``,
    # and ``tail(t, x, u, p, y) -> (y, dx)``: the trailing run and every compiled dx/dt
    segments = [([(True, native[p[1].name()].vector, None) if p[0] == "c" else (False, *p[1:])
                  for p in parts], native[tail.name()]) for parts, tail in plans]  # fmt: skip
    return segments, models, sorted(compiled)


_CACHE = {}


def partial_evaluator(sys, params=None):
    """A `PartialEvaluator` of ``sys``, or None where partial fusion does not apply.

    It applies to a continuous or sampled-data interconnection whose declared
    feedthrough leaves no cycle, with at least one compiled block (fismc's, or a
    foreign one traced) and at least one that runs in Python, and no FMU events.
    """
    if not isinstance(sys, ct.InterconnectedSystem) or discrete(sys) or event_blocks(sys):
        return None
    ev = Evaluator(sys, params)
    if ev.generic or not 0 < sum(_model(n.sys) is not None and not n.held
                                 for n in ev.nodes) < len(ev.nodes):  # fmt: skip
        ev.close()
        return None
    key = _key(sys, ev)
    if key not in _CACHE:
        _CACHE[key] = _build(sys, ev, f"fismc_partial_{key}")
    if _CACHE[key] is None:
        ev.close()
        return None
    return PartialEvaluator(ev, *_CACHE[key], params)


class PartialEvaluator(Evaluator):
    """An `Evaluator` whose compiled blocks run in segments (`partial_evaluator`).

    Attributes
    ----------
    compiled : list of str
        The names of the blocks that run in the compiled segments.
    """

    def __init__(self, ev, segments, models, compiled, params=None):  # noqa: D107
        self.__dict__.update(ev.__dict__)  # the schedule and saved params of ``ev``
        self._segments = {}  # id(plan) -> (steps with this loop's nodes, tail)
        for plan, (steps, tail) in zip(_plans(ev), segments, strict=True):
            bound = [(c, step if c else self.nodes[step], mask) for c, step, mask in steps]
            self._segments[id(plan)] = (bound, tail)
        self._models = models
        self.compiled = [self.nodes[k].sys.name for k in compiled]
        self._python_states = [n for k, n in enumerate(self.nodes)
                               if n.nstates and k not in compiled and not n.held]  # fmt: skip
        self._p = pack_params(self.sys, models, params)

    def set_params(self, params):
        super().set_params(params)
        self._p = pack_params(self.sys, self._models, params)

    def evaluate(self, t, x, u, with_outputs=False):
        y_sub, dx = self._run(t, x, u, self._hold)
        base = self.input_map(u) if u.size else None
        for n in self._python_states:
            dx[n.xs] = n.sys._rhs(t, x[n.xs], n.inputs(base, y_sub))
        if not with_outputs:
            return dx, None
        return dx, self.output_map(np.concatenate((y_sub, self._inputs(y_sub, base))))

    def _signals(self, t, x, u, plan):
        y_sub, _ = self._run(t, x, u, plan)
        return y_sub, self._inputs(y_sub, self.input_map(u) if u.size else None)

    def _inputs(self, y_sub, base):
        u_sub = np.empty(self.n_sub_inputs)
        for n in self.nodes:
            u_sub[n.us] = n.inputs(base, y_sub)
        return u_sub

    def _run(self, t, x, u, plan):
        """The signals after ``plan``, and the compiled blocks' ``dx/dt``."""
        steps, tail = self._segments[id(plan)]
        base = self.input_map(u) if u.size else None
        y_sub, p = np.zeros(self.n_sub_outputs), self._p
        for n in self.held_nodes if plan.held else ():
            y_sub[n.ys] = self.held[n.ys]
        for compiled, step, mask in steps:
            if compiled:  # a run of compiled blocks, one call
                y_sub = step(t, x, u, p, y_sub)
                continue
            y = self._out(step, t, x[step.xs], step.inputs(base, y_sub))
            if mask is None:
                y_sub[step.ys] = y
            else:
                y_sub[step.ys][mask] = y[mask]
        y_sub, dx = tail(t, x, u, p, y_sub)
        return y_sub.reshape(-1), dx.reshape(-1)


class _CutModel:
    """What `fismc.systems.simulate` asks of a fused loop's model, for a loop cut at its
    Python blocks: its params (`pack`), its time blocks' table (`table`), no sampling."""

    nz = 0
    table = LoopModel.table

    def __init__(self, models, timed, nr):
        self.models, self.timed, self.nr = models, timed, nr

    def pack(self, sys, params=None):
        return pack_params(sys, self.models, params)

    def period(self, sys):
        return None


class SegmentedLoop:
    """A continuous loop cut at its Python blocks, integrated in C
    (`fismc.native.stepper.SegmentedStepper`), the Python blocks called back at each
    stage. It runs where a `FusedLoop` runs (`fismc.systems.simulate`).

    Attributes
    ----------
    model : _CutModel
    stepper : _Callback
        Its ``run`` runs the stepper with this loop's blocks called back; ``error`` is
        what one of them raised, if one did.
    compiled : list of str
        The blocks in compiled code (the others are called back).
    """

    def __init__(self, sys, segmented, python, nodes):
        self.model = segmented.model
        self.compiled = [s.name for k, s in enumerate(sys.syslist) if k not in python]
        self.stepper = _Callback(segmented, nodes, sys.nstates)


class _Segmented:
    """A loop structure's `SegmentedStepper`, the mask of each Python block's call, the
    number of signals, and its `_CutModel`."""

    def __init__(self, stepper, masks, n_signals, model):
        self.stepper, self.masks, self.n_signals, self.model = stepper, masks, n_signals, model


class _Callback:
    """The callback of one loop's Python blocks, and the stepper it is handed to."""

    def __init__(self, segmented, nodes, nx):
        self._segmented, self._nodes, self._nx, self.error = segmented, nodes, nx, None
        self._views = {}
        self._callback = CALLBACK(self._call)

    def _call(self, j, kind, t, x, y, dx):
        try:
            node, mask = self._nodes[j], self._segmented.masks.get(j)
            x, y = self._view(x, self._nx), self._view(y, self._segmented.n_signals)
            u = node.inputs(None, y)
            if kind == 0:
                out = node.sys._out(t, x[node.xs], u)
                if mask is None:
                    y[node.ys] = out
                else:
                    y[node.ys][mask] = np.asarray(out)[mask]
            else:
                self._view(dx, self._nx)[node.xs] = node.sys._rhs(t, x[node.xs], u)
            return 0
        except BaseException as exc:  # noqa: BLE001 - raised by the caller after the run
            self.error = exc
            return 1

    def _view(self, address, n):
        """The float64 array at ``address``: the stepper's few buffers, kept for a run."""
        view = self._views.get(address)
        if view is None:
            view = np.ctypeslib.as_array((ctypes.c_double * n).from_address(address))
            self._views[address] = view
        return view

    def run(self, *args):
        self.error, self._views = None, {}
        try:
            return self._segmented.stepper.run_with(self._callback, *args)
        finally:
            self._views = {}


_SEGMENTED = {}


def segmented_loop(sys):
    """The `SegmentedLoop` of ``sys``, or None where it does not apply: a continuous loop
    without external inputs, with at least one compiled block (fismc's, or a foreign one
    traced) and at least one Python block, no FMU events and no feedthrough cycle."""
    if not isinstance(sys, ct.InterconnectedSystem) or sys.ninputs or event_blocks(sys):
        return None
    if any(discrete(s) or isinstance(s, ct.InterconnectedSystem) for s in sys.syslist):
        return None
    ev = Evaluator(sys)
    ev.close()
    timed = [k for k, s in enumerate(sys.syslist) if _model(s) is None and time_function(s)]
    python = {k for k, s in enumerate(sys.syslist) if _model(s) is None and k not in timed}
    if ev.generic or not python or len(python) + len(timed) == len(sys.syslist):
        return None
    key = _key(sys, ev)
    if key not in _SEGMENTED:
        _SEGMENTED[key] = _segmented(sys, ev, timed, python, f"fismc_segmented_{key}")
    if _SEGMENTED[key] is None:
        return None
    return SegmentedLoop(sys, _SEGMENTED[key], python, ev.nodes)


def _segmented(sys, ev, timed, python, name):
    models = [(k, _model(sub)) for k, sub in enumerate(sys.syslist) if _model(sub) is not None]
    sym = _Symbols(sys, ev, models)
    spans, nr = {}, 0
    for k in timed:
        spans[k] = slice(nr, nr + sys.syslist[k].noutputs)
        nr += sys.syslist[k].noutputs
    r, y_in = cs.SX.sym("r", nr), cs.SX.sym("y", ev.n_sub_outputs)
    args = [sym.t, sym.x, r, sym.p, y_in]

    def outputs(node, y):
        k = sym.index[id(node)]
        return r[spans[k]] if k in spans else sym.outputs(node, y)

    parts, y = _cut(ev._hold.steps, python, sym.index, y_in, outputs)
    calls = [("segment", cs.Function("segment", args, [cs.densify(cs.vertcat(*part[1]))]))
             if part[0] == "c" else ("python", part[1]) for part in parts]  # fmt: skip
    masks = {part[1]: part[2] for part in parts if part[0] == "py"}
    compiled = [k for k in range(len(ev.nodes)) if k not in python]
    u_sub = [sym.inputs(node, y) for node in ev.nodes]
    loop_y = _apply(ev.output_map, y + [u[i] for u in u_sub for i in range(u.shape[0])])
    column = [_rates(sys, ev, sym, y, compiled), cs.densify(cs.vertcat(*y))]
    tail_rhs = cs.Function("tail_rhs", args, column)
    tail_both = cs.Function("tail_both", args, column + [cs.densify(cs.vertcat(*loop_y))])
    python_states = [k for k in sorted(python) if ev.nodes[k].nstates]
    stepper = SegmentedStepper(name, calls, tail_rhs, tail_both, python_states)
    if not stepper.available:
        return None
    model = _CutModel(models, [(k, spans[k]) for k in timed], nr)
    return _Segmented(stepper, masks, ev.n_sub_outputs, model)
