"""What a block declares beyond its python-control system: direct feedthrough and ownership.

A fixed-step simulator must know which outputs of a block depend on which of
its inputs at the same instant (direct feedthrough), to evaluate the blocks of
a loop in an order where every input is final. It is declared, never guessed:

- a block made by `declare_feedthrough` (every fismc block) says which output
  signals read which input signals;
- a ``StateSpace`` system feeds input ``j`` through to output ``i`` where
  ``D[i, j] != 0``;
- a system with no inputs, or whose outputs are its states, has none;
- any other system is assumed to feed every input through to every output.

`feedthrough` gives the matrix for any system, an interconnected one included
(the paths through its blocks). fismc's own blocks are also marked as
`owned` (they know every param they read), and a block declares the allowed
ranges of its params (`bounds_of`: its law's, `fismc.model.block.BlockModel.bounds`).
"""

from dataclasses import dataclass, field

import control as ct
import numpy as np
from scipy.linalg import block_diag

__all__ = [
    "Discretized",
    "declare_discretized",
    "discretized",
    "time_table",
    "declare_feedthrough",
    "feedthrough",
    "owned",
    "own",
    "bounds_of",
    "declare_horizon",
    "horizon",
    "subsystems",
    "declare_model",
    "model_of",
    "declare_time_function",
    "time_function",
]

_FEEDTHROUGH = "fismc_feedthrough"
_OWNED = "fismc_owned"
_HORIZON = "fismc_horizon"
_MODEL = "fismc_model"
_TIME_FUNCTION = "fismc_time_function"
_DISCRETIZED = "fismc_discretized"
_BOUNDS = "fismc_bounds"


def _base(label):
    return label.partition("[")[0]


def declare_feedthrough(sys, depends):
    """Declare which outputs of ``sys`` depend on which of its inputs; returns ``sys``.

    Parameters
    ----------
    sys : control.InputOutputSystem
    depends : bool, array_like or dict
        ``True`` (every output reads every input), ``False`` (none does), a
        boolean matrix of shape (noutputs, ninputs), or a dict from output
        names to the input names they read; a name may be a signal's base
        name (``"tau"`` for ``tau[0]``, ``tau[1]``, ...). Outputs not in the
        dict read no input.

    Examples
    --------
    >>> import control as ct
    >>> blk = ct.nlsys(lambda t, x, u, p: u[:1], lambda t, x, u, p: [x[0], x[0] + u[1]],
    ...                states=1, inputs=["a", "b"], outputs=["x", "y"])
    >>> feedthrough(declare_feedthrough(blk, {"y": ["b"]})).astype(int)
    array([[0, 0],
           [0, 1]])
    """
    shape = (sys.noutputs, sys.ninputs)
    if isinstance(depends, dict):
        matrix = np.zeros(shape, dtype=bool)
        for out, ins in depends.items():
            rows = [i for i, lbl in enumerate(sys.output_labels) if out in (lbl, _base(lbl))]
            if not rows:
                raise ValueError(f"{sys.name} has no output {out!r}")
            cols = []
            for name in ins:
                found = [j for j, lbl in enumerate(sys.input_labels) if name in (lbl, _base(lbl))]
                if not found:
                    raise ValueError(f"{sys.name} has no input {name!r}")
                cols += found
            matrix[np.ix_(rows, cols)] = True
    else:
        matrix = np.broadcast_to(np.asarray(depends, dtype=bool), shape).copy()
    setattr(sys, _FEEDTHROUGH, matrix)
    return sys


def own(sys, depends, bounds=None):
    """Mark ``sys`` as a fismc block (it knows every param it reads), declare its
    feedthrough and, where it has no `BlockModel`, the ranges of its params (`bounds_of`)."""
    setattr(sys, _OWNED, True)
    if bounds is not None:
        setattr(sys, _BOUNDS, dict(bounds))
    return declare_feedthrough(sys, depends)


def bounds_of(sys):
    """The allowed ranges of the params of ``sys``: name -> ``(low, high, low excluded,
    high excluded)``, as its law declares them (`fismc.model.block.BlockModel.bounds`,
    or `own`'s ``bounds``); empty for a block that declares none (a user's own)."""
    declared = getattr(sys, _BOUNDS, None)
    if declared is not None:
        return declared
    model = model_of(sys)
    return model.bounds if model is not None else {}


def owned(sys):
    """Whether ``sys`` is one of fismc's blocks."""
    return bool(getattr(sys, _OWNED, False))


def declare_model(sys, model):
    """Declare the `fismc.model.block.BlockModel` whose compiled functions ``sys`` calls."""
    setattr(sys, _MODEL, model)
    return sys


def model_of(sys):
    """The `BlockModel` of a fismc block, or None."""
    return getattr(sys, _MODEL, None)


def declare_time_function(sys, fn, table=None):
    """Declare that ``sys`` (no inputs, no states) outputs ``fn(t)``, a pure function of
    time, so a fused loop may tabulate it; ``table(times) -> (rows, failed)`` does that
    for many times at once (`time_table`)."""
    setattr(sys, _TIME_FUNCTION, (fn, table))
    return sys


def time_function(sys):
    """``fn(t)`` of a block declared by `declare_time_function`, or None."""
    declared = getattr(sys, _TIME_FUNCTION, None)
    return None if declared is None else declared[0]


def time_table(sys):
    """``table(times) -> (rows, failed)`` of a block declared by `declare_time_function`:
    its outputs at ``times``, one row each, and ``(index, exception)`` of the first time
    it failed at (the rows before it filled), or None. Where the block declared no table,
    ``fn(t)`` at each time in turn."""
    fn, table = getattr(sys, _TIME_FUNCTION)
    if table is not None:
        return table

    def each(times):
        rows = np.zeros((len(times), sys.noutputs))
        for k, t in enumerate(times):
            try:
                rows[k] = fn(float(t))
            except Exception as exc:  # noqa: BLE001 - handed on with its time
                return rows, (k, exc)
        return rows, None

    return each


@dataclass(frozen=True)
class Discretized:
    """What a discrete block was made from (`fismc.systems.discretize`).

    Attributes
    ----------
    source : control.NonlinearIOSystem
        The continuous block.
    dt : float
        The sample period, s: one step of ``method`` per sample, the input held.
    method : str
        ``"rk4"`` or ``"euler"``.
    """

    source: object = field(compare=False, repr=False)
    dt: float
    method: str


def declare_discretized(sys, source, dt, method):
    """Declare that the discrete ``sys`` steps ``source`` once per sample (`Discretized`),
    so that a fused loop may compile its map from ``source``'s equations."""
    setattr(sys, _DISCRETIZED, Discretized(source, float(dt), method))
    return sys


def discretized(sys):
    """The `Discretized` of a block made by `fismc.systems.discretize`, or None."""
    return getattr(sys, _DISCRETIZED, None)


def declare_horizon(sys, T):
    """Declare that ``sys`` is valid for ``0 <= t <= T`` only (a tabulated reference)."""
    setattr(sys, _HORIZON, float(T))
    return sys


def subsystems(sys):
    """``sys`` and every system inside it, nested interconnections included, outermost first.

    Parameters
    ----------
    sys : control.InputOutputSystem

    Returns
    -------
    list of control.InputOutputSystem
    """
    out = [sys]
    for sub in getattr(sys, "syslist", ()):
        out += subsystems(sub)
    return out


def horizon(sys):
    """The last time ``sys`` and every block inside it are valid for, s (inf if unbounded).

    Parameters
    ----------
    sys : control.InputOutputSystem

    Returns
    -------
    float
    """
    return min(getattr(s, _HORIZON, np.inf) for s in subsystems(sys))


def feedthrough(sys):
    """Boolean matrix (noutputs, ninputs): output ``i`` reads input ``j`` at the same instant.

    Examples
    --------
    >>> import control as ct
    >>> feedthrough(ct.ss([[-1]], [[1, 0]], [[1], [2]], [[0, 3], [0, 0]])).astype(int)
    array([[0, 1],
           [0, 0]])
    """
    declared = getattr(sys, _FEEDTHROUGH, None)
    shape = (sys.noutputs, sys.ninputs)
    if declared is not None and declared.shape == shape:
        return declared
    if sys.ninputs == 0:
        return np.zeros(shape, dtype=bool)
    if isinstance(sys, ct.StateSpace):
        return np.asarray(sys.D) != 0
    if isinstance(sys, ct.InterconnectedSystem):
        return _paths(sys)
    if getattr(sys, "outfcn", True) is None:  # outputs are the states
        return np.zeros(shape, dtype=bool)
    return np.ones(shape, dtype=bool)


def _paths(sys):
    """Feedthrough of an interconnection: the paths from its inputs through its blocks."""
    through = block_diag(*(feedthrough(sub) for sub in sys.syslist)) != 0  # outputs <- inputs
    wired = np.asarray(sys.connect_map) != 0  # block inputs <- block outputs
    reached = np.asarray(sys.input_map) != 0  # block inputs <- system inputs
    while True:
        more = reached | ((wired.astype(int) @ through.astype(int) @ reached.astype(int)) > 0)
        if np.array_equal(more, reached):
            break
        reached = more
    out = np.asarray(sys.output_map) != 0  # system outputs <- (block outputs, block inputs)
    via = np.vstack([(through.astype(int) @ reached.astype(int)) > 0, reached])
    return (out.astype(int) @ via.astype(int)) > 0
