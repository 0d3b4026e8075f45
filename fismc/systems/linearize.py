"""Exact linearisation of fismc blocks and loops, from the Jacobians of their CasADi model."""

import casadi as cs
import control as ct
import numpy as np

from ..blocks.declaration import model_of
from .fused import loop_model
from .run_params import check_run_params

__all__ = ["linearize"]


def linearize(sys, x0, u0=None, params=None, t=0.0, name=None):
    """The linearisation of ``sys`` at ``(t, x0, u0)`` as a ``control.StateSpace``.

    ``A = df/dx``, ``B = df/du``, ``C = dg/dx``, ``D = dg/du`` are exact: CasADi
    differentiates the block's (or the loop's) own expressions, where
    ``ct.linearize`` takes finite differences. The loop's blocks that are
    functions of time (the reference) enter as their values at ``t``.

    Parameters
    ----------
    sys : control.NonlinearIOSystem or InterconnectedSystem or Case
        A fismc block, or a loop of them (see `fismc.systems.fused`).
    x0 : array_like
        The state to linearise at.
    u0 : array_like, optional
        The inputs (zeros by default).
    params : dict, optional
        Parameter values to override.
    t : float
        The time (the disturbances and the reference depend on it).
    name : str, optional
        Of the result; ``sys.name + "$linearized"`` as python-control names it.

    Returns
    -------
    control.StateSpace
        With the system's state, input and output labels.

    Raises
    ------
    ValueError
        For a system without a CasADi model (use ``ct.linearize`` for it), or
        a point where a derivative is not finite (the fractional powers and
        ``sign`` of the control laws are not differentiable where their
        argument is 0).

    Examples
    --------
    >>> import numpy as np
    >>> from fismc.blocks import plant_block
    >>> from fismc.manipulator import Manipulator, paper_arm, THETA0_PAPER
    >>> arm = Manipulator(paper_arm())
    >>> u0 = np.r_[arm.terms(THETA0_PAPER, np.zeros(6)).H, np.zeros(6), 0.1, 0, 0, 0.01, 0, 0]
    >>> lin = linearize(plant_block(arm), np.r_[THETA0_PAPER, np.zeros(6)], u0)
    >>> lin.A.shape, bool(np.allclose(lin.A[:6, 6:], np.eye(6)))
    ((12, 12), True)
    """
    if hasattr(sys, "system"):  # a Case
        sys = sys.system
    check_run_params(sys, params)
    x0 = _vector(x0, sys.nstates, "x0")
    u0 = np.zeros(sys.ninputs) if u0 is None else _vector(u0, sys.ninputs, "u0")
    model = model_of(sys)
    if model is not None:
        fns = [model.rhs, model.out]
        after = [model.pack({**sys.params, **(params or {})})]  # the inputs after x, u
    else:
        loop = loop_model(sys)
        if loop.nz:
            raise ValueError(f"{sys.name} is a sampled-data loop: linearize its continuous "
                             "blocks, or the loop before it is sampled")  # fmt: skip
        fns = [loop.rhs, loop.out]
        rows, failed = loop.table(sys, np.array([float(t)]))
        if failed is not None:
            raise failed[1]
        after = [rows[0], loop.pack(sys, params), np.zeros(0)]  # r, p and no held z
    values = {}
    for what, fn in zip(("f", "g"), fns, strict=True):
        if fn is None:  # a static block
            values["A"], values["B"] = np.zeros((0, 0)), np.zeros((0, sys.ninputs))
            continue
        sym = fn.sx_in()
        expr = fn(*sym)
        x, u = sym[1], sym[2]
        jac = cs.Function("jacobians", sym, [cs.jacobian(expr, x), cs.jacobian(expr, u)])
        args = [float(t), x0, u0, *after]
        Jx, Ju = (np.array(cs.DM(v)) for v in jac(*args))
        values["A" if what == "f" else "C"], values["B" if what == "f" else "D"] = Jx, Ju
    rows = {"A": sys.state_labels, "B": sys.state_labels, "C": sys.output_labels,
            "D": sys.output_labels}  # fmt: skip
    columns = {"A": sys.state_labels, "B": sys.input_labels, "C": sys.state_labels,
               "D": sys.input_labels}  # fmt: skip
    for key, value in values.items():
        if not np.all(np.isfinite(value)):
            i, j = np.argwhere(~np.isfinite(value))[0]
            of = f"the derivative of state {rows[key][i]}" if key in "AB" else rows[key][i]
            raise ValueError(
                f"{key}[{i}, {j}], d({of})/d({columns[key][j]}), is not finite at this point: "
                "a fractional power or sign is not differentiable where its argument is 0"
            )
    A, B = values["A"].reshape(sys.nstates, sys.nstates), values["B"].reshape(sys.nstates, -1)
    return ct.ss(A, B, values["C"], values["D"], name=name or f"{sys.name}$linearized",
                 states=sys.state_labels, inputs=sys.input_labels,
                 outputs=sys.output_labels)  # fmt: skip


def _vector(value, n, what):
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (n,):
        raise ValueError(f"{what} must have {n} entries, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} must be finite")
    return arr
