"""Partial fusion: the compiled blocks of a loop run together, around the Python blocks.

A loop with a block whose functions CasADi cannot trace (`fismc.systems.traced`: a
Python ``max``, a branch on a value, an FMU) has no fused form. Its other blocks
need not pay for it one by one: `PartialEvaluator` evaluates the schedule of
`fismc.systems.evaluation.Evaluator` in segments, each maximal run of compiled
blocks (fismc's, and foreign ones traced) one compiled call, the Python blocks
(and the blocks that are functions of time, such as the reference) between them,
and every compiled block's ``dx/dt`` in the last call. It is a drop-in for the
`Evaluator` in every solver of `fismc.systems.simulate` (fixed step, ``"ivp"``,
sampled data): the segments do the same floating-point operations as the blocks'
own compiled functions, so the run equals the generic path's to the last bit.

A loop of one structure (blocks, wiring) shares one compiled library of
segments, built once.
"""

import hashlib

import casadi as cs
import control as ct
import numpy as np

from ..native.binding import NativeFunction
from ..native.build import library
from .evaluation import Evaluator, discrete
from .fused import _model, _put, _structure_key, _Symbols, pack_params
from .hybrid import event_blocks

__all__ = ["PartialEvaluator", "partial_evaluator"]


class _Segments:
    """One plan of `Evaluator` (its ``(node, mask, final)`` steps) cut into compiled runs
    and Python steps.

    Attributes
    ----------
    parts : list
        ``("c", fn)``, ``fn(t, x, u, p, y) -> y``: a run of compiled blocks, their outputs
        written into the signals ``y``; or ``("py", k, mask)``: block ``k`` of the loop,
        called from Python (its outputs of ``mask``, all where None).
    tail : NativeFunction
        ``(t, x, u, p, y) -> (y, dx)``: the trailing compiled run, if any, and every
        compiled block's ``dx/dt`` (zeros for the other blocks' states).
    """

    def __init__(self, parts, tail):
        self.parts, self.tail = parts, tail


def _plans(ev):
    """The plans `Evaluator` evaluates: the one between samples, and at sampling instants."""
    return [ev._hold] if ev._live is ev._hold or ev._live is None else [ev._hold, ev._live]


def _key(sys, ev):
    """The loop's structure and its plans, by block index: one library per key."""
    plans = [[(ev.nodes.index(n), None if m is None else m.tolist()) for n, m, _ in plan.steps]
             for plan in _plans(ev)]  # fmt: skip
    return hashlib.sha1((_structure_key(sys) + repr(plans)).encode()).hexdigest()[:16]


def _build(sys, ev, name):
    """The `_Segments` of each plan, compiled into the library ``name``, the blocks' models
    (for `pack_params`) and the indices of the compiled blocks; None without a library."""
    models = [(k, _model(sub)) for k, sub in enumerate(sys.syslist) if _model(sub) is not None]
    sym = _Symbols(sys, ev, models)
    compiled = {k for k in sym.model_at if not ev.nodes[k].held}
    y_in = cs.SX.sym("y", ev.n_sub_outputs)
    args, names = [sym.t, sym.x, sym.u, sym.p, y_in], ["t", "x", "u", "p", "y"]

    def run_of(steps):
        y = [y_in[r] for r in range(ev.n_sub_outputs)]
        for node, mask in steps:
            _put(y, node, mask, sym.outputs(node, y))
        return y

    fns, plans = [], []
    for j, plan in enumerate(_plans(ev)):
        parts = []
        # the Python blocks that read nothing (the reference) first: they split no run
        steps = sorted(
            plan.steps,
            key=lambda step: (
                not (step[0].sys.ninputs == 0 and sym.index[id(step[0])] not in compiled)
            ),
        )
        for node, mask, _ in steps:
            k = sym.index[id(node)]
            if k not in compiled:
                parts.append(("py", k, mask))
            elif parts and parts[-1][0] == "c":
                parts[-1][1].append((node, mask))
            else:
                parts.append(("c", [(node, mask)]))
        trailing = parts.pop()[1] if parts and parts[-1][0] == "c" else []
        for i, part in enumerate(parts):
            if part[0] == "c":
                y = cs.densify(cs.vertcat(*run_of(part[1])))
                parts[i] = ("c", cs.Function(f"{name}_{j}_{i}", args, [y], names, ["y_out"]))
                fns.append(parts[i][1])
        y, dx = run_of(trailing), [cs.SX(0.0)] * sys.nstates
        for k in sorted(compiled):
            node = ev.nodes[k]
            if node.nstates:
                rate = sym.rhs(node, sym.inputs(node, y))
                dx[node.xs] = [rate[i] for i in range(node.nstates)]
        outs = [cs.densify(cs.vertcat(*y)), cs.densify(cs.vertcat(*dx) if dx else cs.SX(0, 1))]
        fns.append(cs.Function(f"{name}_{j}_tail", args, outs, names, ["y_out", "dx"]))
        plans.append((parts, fns[-1]))
    lib = library(name, fns)
    if lib is None:
        return None
    native = {fn.name(): NativeFunction(fn, lib) for fn in fns}
    segments = [_Segments([(p[0], native[p[1].name()]) if p[0] == "c" else p for p in parts],
                          native[tail.name()]) for parts, tail in plans]  # fmt: skip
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
        self._segments = {id(plan): (
            [(True, part[1].vector, None) if part[0] == "c" else (False, self.nodes[part[1]],
             part[2]) for part in seg.parts], seg.tail)
            for plan, seg in zip(_plans(ev), segments, strict=True)}  # fmt: skip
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
