"""A foreign block's Python functions traced by CasADi, so that a fused loop compiles it too.

A python-control block of your own (``ct.nlsys(updfcn, outfcn, ...)``) is a pair of
Python functions. Where they are arithmetic and numpy functions that CasADi
overloads (``+``, ``@``, ``np.sin``, ``np.tanh``, ``np.sqrt``; with CasADi >= 3.8
also ``np.clip``, ``np.maximum``, ``np.where``, ``np.abs``; on any version the
`clip` helper here), calling them on CasADi symbols gives their expressions:
`traced_model` makes a `fismc.model.block.BlockModel` of them, and the fused loop
(`fismc.systems.fused`) compiles the block with the rest. A function that
branches on a value (``if u[0] > 0``), calls Python's ``max``, reads a table or
keeps state cannot be traced: the block then keeps the generic path, and
`traced_model` says why.

Tracing is checked, not trusted: the expressions are evaluated against the
Python functions at `PROBES` points of unequal scales (1e-2, 1, 1e5), so that a
numpy function CasADi maps differently, or a limit such as a clip at 2e4,
shows; they must agree to `PROBE_RTOL`. The block's params that are numbers
become entries of ``p``, so one compiled library serves every value of them.
"""

import hashlib
import re
import warnings

import casadi as cs
import control as ct
import numpy as np

from ..blocks.declaration import discretized, model_of, time_function
from ..model.block import BlockModel

__all__ = ["PROBES", "PROBE_RTOL", "clip", "traced_model"]

#: Scales of the random points at which a trace is checked against the Python functions.
PROBES = (1e-2, 1.0, 1e5)
#: Agreement asked of the trace at each point, relative to the largest output there:
#: numpy's and the C library's transcendental functions differ by an ulp or two.
PROBE_RTOL = 1e-12

_TRACED = "_fismc_traced"


def clip(value, low, high):
    """``np.clip`` that CasADi can trace on any version: ``fmin(fmax(value, low), high)``.

    Examples
    --------
    >>> clip(np.array([-3.0, 0.5, 3.0]), -1.0, 1.0).tolist()
    [-1.0, 0.5, 1.0]
    """
    if isinstance(value, (cs.SX, cs.MX)):
        return cs.fmin(cs.fmax(value, low), high)
    return np.clip(value, low, high)


def traced_model(sys):
    """The `BlockModel` of a foreign python-control block traced by CasADi, or why not.

    Parameters
    ----------
    sys : control.InputOutputSystem

    Returns
    -------
    fismc.model.block.BlockModel or str
        The model (cached on ``sys``), or the reason ``sys`` cannot be traced. Of a
        discrete block, ``rhs`` is its map ``x[k+1] = f(t, x[k], u[k])``.

    Examples
    --------
    >>> import control as ct
    >>> sat = ct.nlsys(None, lambda t, x, u, p: clip(u, -2.0, 2.0), inputs=2, outputs=2)
    >>> model = traced_model(sat)
    >>> model.out(0.0, [], [-3.0, 1.0], []).full().ravel().tolist()
    [-2.0, 1.0]
    >>> why = traced_model(ct.nlsys(None, lambda t, x, u, p: [max(u[0], 0.0)], inputs=1,
    ...                             outputs=1))
    >>> why.partition(": ")[2]  # Python's max asks whether u[0] > 0.0: a symbol cannot say
    'RuntimeError: Cannot compute the truth value of a CasADi SXElem symbolic expression.'
    """
    cached = sys.__dict__.get(_TRACED)
    if cached is not None and cached[0] == (sys.updfcn, sys.outfcn):
        return cached[1]
    result = _trace(sys)
    sys.__dict__[_TRACED] = ((sys.updfcn, sys.outfcn), result)
    return result


def _reason(sys):
    if type(sys) is not ct.NonlinearIOSystem:
        return f"it is a {type(sys).__name__}, not a NonlinearIOSystem of Python functions"
    if model_of(sys) is not None or time_function(sys) is not None or discretized(sys):
        return "it is a fismc block"
    if sys.dt is True:
        return "it is a discrete-time block without a sample period"
    for name, value in sys.params.items():
        try:
            np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            return f"its param {name!r} is not a number ({type(value).__name__})"
    return None


def _trace(sys):
    reason = _reason(sys)
    if reason is not None:
        return reason
    params = [(name, np.asarray(value, dtype=float)) for name, value in sys.params.items()]
    t, x, u = cs.SX.sym("t"), cs.SX.sym("x", sys.nstates), cs.SX.sym("u", sys.ninputs)
    p = cs.SX.sym("p", sum(v.size for _, v in params))
    named, k = {}, 0
    for name, value in params:
        flat = p[k : k + value.size]
        k += value.size
        named[name] = (
            flat[0]
            if value.ndim == 0
            else (flat if value.ndim == 1 else cs.reshape(flat, value.shape[1], value.shape[0]).T)
        )
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # CasADi 3.8's notice on numpy functions
            dx = _column(sys.updfcn(t, x, u, named), sys.nstates) if sys.nstates else None
            y = (_column(sys.outfcn(t, x, u, named), sys.noutputs) if sys.outfcn is not None
                 else x)  # fmt: skip
    except Exception as exc:  # noqa: BLE001 - any failure means: not traceable
        return f"its functions cannot be traced by CasADi: {_said(exc)}"
    args, names = [t, x, u, p], ["t", "x", "u", "p"]
    exprs = [(what, cs.densify(e)) for what, e in (("rhs", dx), ("out", y)) if e is not None]
    digest = hashlib.sha1()
    for what, e in exprs:  # the expressions name the structure: one library per structure
        digest.update(cs.Function(what, args, [e]).serialize().encode())
    key = f"traced_{digest.hexdigest()[:16]}"
    fns = {what: cs.Function(f"{key}_{what}", args, [e], names, ["dx" if what == "rhs" else "y"])
           for what, e in exprs}  # fmt: skip
    model = BlockModel(key, sys.nstates, sys.ninputs, sys.noutputs,
                       tuple((name, v.size) for name, v in params), np.zeros(0), fns.get("rhs"),
                       fns["out"])  # fmt: skip
    wrong = _probe(sys, model, params)
    return wrong if wrong is not None else model


def _said(exc):
    """An exception in one line: its type and its message's last line, without CasADi's
    source locations."""
    lines = str(exc).strip().splitlines() or [""]
    return f"{type(exc).__name__}: {re.sub(r'^.*?[.](cpp|hpp):[0-9]+: ', '', lines[-1])}"


def _column(value, n):
    """A function's result as an SX column of ``n`` (a list, an object array of SX, an SX,
    a number), or a `ValueError`."""
    if isinstance(value, cs.SX):
        column = cs.vec(value) if value.size2() != 1 else value
    else:
        entries = list(np.ravel(np.asarray(value, dtype=object)))
        column = cs.vertcat(*[cs.SX(e) if not isinstance(e, cs.SX) else e for e in entries])
    if column.shape != (n, 1):
        raise ValueError(f"returned {column.shape[0]} values for {n}")
    return column


def _probe(sys, model, params):
    """Why the trace differs from the Python functions at the probe points, or None."""
    rng = np.random.default_rng(20261222)
    p = model.pack({name: value for name, value in params})
    for scale in PROBES:
        t = float(rng.uniform(0.0, 10.0))
        x, u = scale * rng.standard_normal(sys.nstates), scale * rng.standard_normal(sys.ninputs)
        pairs = []
        try:
            if model.rhs is not None:
                pairs.append((model.rhs, sys.updfcn(t, x, u, sys.params), "updfcn"))
            if sys.outfcn is not None:
                pairs.append((model.out, sys.outfcn(t, x, u, sys.params), "outfcn"))
        except Exception as exc:  # noqa: BLE001
            return f"its functions raise at a probe point: {_said(exc)}"
        for fn, python, what in pairs:
            traced = np.asarray(fn(t, x, u, p).full(), dtype=float).ravel()
            python = np.asarray(python, dtype=float).ravel()
            tol = PROBE_RTOL * max(1.0, float(np.max(np.abs(python), initial=0.0)))
            same = (np.abs(traced - python) <= tol) | (np.isnan(traced) & np.isnan(python))
            if python.shape != traced.shape or not same.all():
                return (f"its {what} traced by CasADi differs from the Python function at a "
                        f"probe point (scale {scale:g})")  # fmt: skip
    return None
