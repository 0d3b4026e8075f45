"""One-pass evaluation of a python-control system for fixed-step integration.

``InterconnectedSystem._rhs`` resolves the static signals by repeating a pass
over all subsystems until nothing changes (up to n + 1 passes), which costs
several evaluations of every block per call. `Evaluator` finds once which
outputs of which subsystems depend on their input (direct feedthrough) and
schedules the output evaluations so that each is computed from final inputs:
once per block, twice for a block whose state-only outputs are needed before
its other inputs are known (the plant: ``theta`` before ``tau``, ``d`` after).
The numbers are those of ``sys.dynamics`` and ``sys.output`` (tested), only
cheaper.
"""

import control as ct
import numpy as np

__all__ = ["Evaluator"]


def _direct_outputs(sys, t0, x0, rng):
    """Which outputs of ``sys`` change with its input (probed at ``t0, x0``)."""
    if sys.ninputs == 0 or getattr(sys, "outfcn", True) is None:
        return np.zeros(sys.noutputs, dtype=bool)
    u0 = np.zeros(sys.ninputs)
    y0 = sys._out(t0, x0, u0)
    direct = np.zeros(sys.noutputs, dtype=bool)
    for _ in range(2):
        du = 1e-3 * rng.standard_normal(sys.ninputs)
        direct |= sys._out(t0, x0, u0 + du) != y0
    return direct


class _Node:
    """One subsystem of the loop: its slices and where its inputs come from."""

    def __init__(self, sys, xs, us, ys, connect_map):
        self.sys = sys
        self.xs, self.us, self.ys = xs, us, ys
        block = connect_map[us]
        self.cols = np.flatnonzero(np.any(block != 0, axis=0))
        self.gain = np.ascontiguousarray(block[:, self.cols])
        self.nstates = sys.nstates
        # the usual wiring, one unit-gain source per input, is a plain gather
        nnz = (block != 0).sum(axis=1)
        self.gather = None
        if np.all(nnz == 1) and np.all(block[block != 0] == 1.0):
            self.gather = np.argmax(block != 0, axis=1)

    def inputs(self, base, y_sub):
        if self.gather is not None:
            return base[self.us] + y_sub[self.gather] if base is not None else y_sub[self.gather]
        u = self.gain @ y_sub[self.cols]
        return u if base is None else base[self.us] + u


class Evaluator:
    """Evaluate ``dx/dt`` and the outputs of a system with each block called once.

    Parameters
    ----------
    sys : control.InputOutputSystem
        A `NonlinearIOSystem` or an `InterconnectedSystem`.
    params : dict, optional
        Parameter values, as for ``sys.dynamics``.
    t0, x0 : float, array_like, optional
        Where to probe the blocks for direct feedthrough.

    Raises
    ------
    ValueError
        If the static signals form an algebraic loop.
    """

    def __init__(self, sys, params=None, t0=0.0, x0=None):
        self.sys = sys
        sys._update_params(params)
        x0 = np.zeros(sys.nstates) if x0 is None else np.asarray(x0, dtype=float)
        self.interconnected = isinstance(sys, ct.InterconnectedSystem)
        if not self.interconnected:
            return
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
                )
            )
            xi, ui, yi = xi + sub.nstates, ui + sub.ninputs, yi + sub.noutputs
        self.n_sub_inputs, self.n_sub_outputs = ui, yi
        rng = np.random.default_rng(0)
        direct = [_direct_outputs(n.sys, t0, x0[n.xs], rng) for n in nodes]
        self.nodes = nodes
        self.sequence = self._schedule(nodes, direct)
        self.output_map = sys.output_map
        self.input_map = sys.input_map

    @staticmethod
    def _schedule(nodes, direct):
        """Order of output evaluations so that every output is computed from final inputs.

        A block is ready when all the signals it reads are known; then all its
        outputs become known. When no block is ready, a block whose outputs do
        not depend on its input (states only) is evaluated early for those
        outputs, and again later for the rest. No progress means an algebraic loop.
        """
        known = [np.zeros(n.sys.noutputs, dtype=bool) for n in nodes]
        owner = [(k, i) for k, n in enumerate(nodes) for i in range(n.sys.noutputs)]
        sequence = []

        def ready(k):
            return all(known[owner[c][0]][owner[c][1]] for c in nodes[k].cols)

        while not all(kn.all() for kn in known):
            todo = [k for k in range(len(nodes)) if not known[k].all()]
            go = [k for k in todo if ready(k) or not direct[k].any()]
            if go:
                for k in go:
                    sequence.append(nodes[k])
                    known[k][:] = True
                continue
            early = [k for k in todo if not known[k][~direct[k]].all()]
            # prefer a block whose early outputs someone is waiting for
            wanted = {
                owner[c][0]
                for k in todo
                for c in nodes[k].cols
                if not known[owner[c][0]][owner[c][1]] and not direct[owner[c][0]][owner[c][1]]
            }
            early.sort(key=lambda k: k not in wanted)
            if not early:
                stuck = [nodes[k].sys.name for k in todo]
                raise ValueError(f"algebraic loop among {stuck}")
            sequence.append(nodes[early[0]])
            known[early[0]][~direct[early[0]]] = True
        return sequence

    def set_params(self, params):
        """Change the parameter values (merged as ``sys.dynamics`` does)."""
        self.sys._update_params(params)

    def evaluate(self, t, x, u, with_outputs=False):
        """``dx/dt`` and, if asked, the system outputs at ``(t, x, u)``."""
        sys = self.sys
        if not self.interconnected:
            dx = sys._rhs(t, x, u) if sys.nstates else np.zeros(0)
            return (dx, sys._out(t, x, u)) if with_outputs else (dx, None)
        y_sub, u_sub = self._signals(t, x, u)
        dx = np.empty(sys.nstates)
        for n in self.nodes:
            if n.nstates:
                dx[n.xs] = n.sys._rhs(t, x[n.xs], u_sub[n.us])
        if not with_outputs:
            return dx, None
        return dx, self.output_map @ np.concatenate((y_sub, u_sub))

    def outputs(self, t, x, u):
        """The system outputs at ``(t, x, u)``, without the derivatives."""
        if not self.interconnected:
            return self.sys._out(t, x, u)
        y_sub, u_sub = self._signals(t, x, u)
        return self.output_map @ np.concatenate((y_sub, u_sub))

    def _signals(self, t, x, u):
        """Every block's outputs and final inputs, each block's output computed once."""
        base = self.input_map @ u if u.size else None
        y_sub = np.zeros(self.n_sub_outputs)
        # outputs in dependency order (a block without feedthrough ignores its inputs) ...
        for n in self.sequence:
            y_sub[n.ys] = n.sys._out(t, x[n.xs], n.inputs(base, y_sub))
        # ... then every input is final
        u_sub = np.empty(self.n_sub_inputs)
        for n in self.nodes:
            u_sub[n.us] = n.inputs(base, y_sub)
        return y_sub, u_sub
