"""A block's equations as CasADi functions of ``(t, x, u, p)``, with ``p`` packed from its params.

Every fismc block of Fig. 2 is one `BlockModel`: ``dx = rhs(t, x, u, p)`` and
``y = out(t, x, u, p)``. The vector ``p`` holds the block's python-control
params in the order of `BlockModel.params` (each broadcast to its size, a
bool as 0 or 1), then any fixed numbers of the block (the arm's parameter
vector), so that one compiled function serves every value of them. The
python-control block calls the compiled functions; the fused loop
(`fismc.systems.fused`) calls the same expressions inside one function.
"""

from dataclasses import dataclass, field

import casadi as cs
import numpy as np

__all__ = ["BlockModel", "block_model", "zero_model"]


@dataclass(frozen=True, eq=False)
class BlockModel:
    """The equations of one block.

    Attributes
    ----------
    key : str
        Names the block's structure (kind, joints, strip points): one
        compiled library per key.
    nx, nu, ny : int
        States, inputs and outputs.
    params : tuple of (str, int)
        The python-control params in ``p``, with their sizes.
    fixed : ndarray
        Numbers after the params in ``p`` (e.g. the arm's), not tunable at run time.
    rhs : casadi.Function or None
        ``(t, x, u, p) -> dx`` (None for a static block).
    out : casadi.Function
        ``(t, x, u, p) -> y``.
    bounds : dict
        The allowed ranges of the law's params, name -> ``(low, high, low excluded,
        high excluded)`` (`fismc.model.ranges`); a param without one is not checked.
    """

    key: str
    nx: int
    nu: int
    ny: int
    params: tuple
    fixed: np.ndarray
    rhs: object
    out: object
    bounds: dict = field(default_factory=dict)

    @property
    def np(self):
        return sum(size for _, size in self.params) + self.fixed.size

    def pack(self, values):
        """``p`` from a dict of param values (scalars broadcast to their size, arrays of
        that size in row order)."""
        parts = [_entries(values[name], size) for name, size in self.params]
        return np.concatenate(parts + [self.fixed])

    def functions(self):
        """The CasADi functions, ``rhs`` first where there is one."""
        return [f for f in (self.rhs, self.out) if f is not None]


def _entries(value, size):
    """A param's ``size`` entries: a scalar broadcast, an array of that size in row order."""
    arr = np.asarray(value, dtype=float)
    return arr.reshape(-1) if arr.size == size else np.broadcast_to(arr, (size,)).reshape(-1)


_FUNCTIONS = {}


def block_model(key, nx, nu, params, fixed, law, bounds=None):
    """A `BlockModel` from ``law(t, x, u, p) -> (dx or None, y)``.

    The functions are built once per ``key``: blocks of one structure share them.

    Parameters
    ----------
    key : str
        Must name everything ``law`` depends on but ``p``.
    nx, nu : int
    params : sequence of (str, int)
    fixed : array_like
        Numbers appended to ``p``; ``law`` sees them as ``p["fixed"]``.
    law : callable
        Gets SX symbols ``t``, ``x``, ``u`` and a dict ``p`` of name -> SX
        column of the param's size; returns SX columns.
    bounds : dict, optional
        The allowed ranges of the params (`BlockModel.bounds`); default none.
    """
    fixed = np.asarray(fixed, dtype=float).reshape(-1)
    params = tuple((name, int(size)) for name, size in params)
    if key not in _FUNCTIONS:
        _FUNCTIONS[key] = _functions(key, nx, nu, params, fixed.size, law)
    rhs, out = _FUNCTIONS[key]
    return BlockModel(key, nx, nu, out.size1_out(0), params, fixed, rhs, out, dict(bounds or {}))


def _functions(key, nx, nu, params, n_fixed, law):
    t, x, u = cs.SX.sym("t"), cs.SX.sym("x", nx), cs.SX.sym("u", nu)
    p = cs.SX.sym("p", sum(size for _, size in params) + n_fixed)
    named, k = {}, 0
    for name, size in params:
        named[name] = p[k : k + size]
        k += size
    named["fixed"] = p[k:]
    dx, y = law(t, x, u, named)
    args, names = [t, x, u, p], ["t", "x", "u", "p"]
    out = cs.Function(f"{key}_out", args, [cs.densify(y)], names, ["y"])
    rhs = None if dx is None else cs.Function(f"{key}_rhs", args, [cs.densify(dx)], names, ["dx"])
    return rhs, out


def zero_model(n):
    """`BlockModel` of a block with ``n`` outputs that are always 0 (no inputs, no states)."""
    return block_model(f"zeros_{n}", 0, 0, [], [], lambda t, x, u, p: (None, cs.SX.zeros(n)))
