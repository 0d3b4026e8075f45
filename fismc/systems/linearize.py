"""Linearisation of blocks and loops: exact where their equations are CasADi's, central
differences where a block is Python, combined by the chain rule.

A fismc block, a foreign block that CasADi can trace (`fismc.systems.traced`) and a
loop of them are differentiated exactly (CasADi's Jacobians of their expressions).
A loop with a block that stays in Python is linearised block by block at the loop's
operating point: each compiled block exactly, each Python block by central
differences with an error estimate (``error_bound`` of the result), and the
interconnection by the chain rule, its algebraic part solved exactly.

The switching laws (``sign``, ``|.|``, the fractional powers of eqs. (4), (8), (10),
a clip, the boundary layer's comparison) are not differentiable where their
argument is 0. A point is refused there, and also where the argument is 0 to
within round-off of the signals it reads: ``|a| <= NONSMOOTH_RTOL * S``, with ``S``
the largest magnitude of those signals (every entry of each, e.g. all of
``dtheta_d``). A velocity that the inverse kinematics gives as 6e-19 rad/s beside
others of 0.1 rad/s is such a zero: the slope there, of order ``|a|^(-1/3)``, says
nothing about the loop a step away.
"""

import casadi as cs
import control as ct
import numpy as np

from ..blocks.declaration import time_function
from ._run_params import check_run_params
from .evaluation import Evaluator, discrete
from .fused import _model, _NoFusedForm, loop_model

__all__ = ["NONSMOOTH_RTOL", "linearize"]

#: An argument of a switching law within this fraction of the scale of the signals it
#: reads counts as 0 (module docstring).
NONSMOOTH_RTOL = 1e-9


def linearize(sys, x0, u0=None, params=None, t=0.0, name=None):
    """The linearisation of ``sys`` at ``(t, x0, u0)`` as a ``control.StateSpace``.

    ``A = df/dx``, ``B = df/du``, ``C = dg/dx``, ``D = dg/du``. For a fismc block, a
    traced foreign block or a loop of them they are exact: CasADi differentiates the
    expressions, where ``ct.linearize`` takes finite differences. A loop with blocks
    that stay in Python is linearised by the chain rule over its blocks, those blocks
    by central differences (module docstring). The loop's blocks that are functions
    of time (the reference) enter as their values at ``t``.

    Parameters
    ----------
    sys : control.NonlinearIOSystem or InterconnectedSystem or Case
        A block, or a continuous loop of blocks.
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
        With the system's state, input and output labels, and ``error_bound``: the
        largest estimated error of the central differences of the Python blocks'
        Jacobians (0.0 where every block was differentiated exactly).

    Raises
    ------
    ValueError
        For a sampled-data loop, a loop whose declared feedthrough has a cycle, a
        point on a switching law (its argument 0 or within round-off of 0: the
        message names the law and the signals), or a derivative that is not finite.

    Examples
    --------
    >>> import numpy as np
    >>> from fismc.blocks import plant_block
    >>> from fismc.manipulator import Manipulator, paper_arm, THETA0_PAPER
    >>> arm = Manipulator(paper_arm())
    >>> u0 = np.r_[arm.terms(THETA0_PAPER, np.zeros(6)).H, np.zeros(6), 0.1, 0, 0, 0.01, 0, 0]
    >>> lin = linearize(plant_block(arm), np.r_[THETA0_PAPER, np.zeros(6)], u0)
    >>> lin.A.shape, bool(np.allclose(lin.A[:6, 6:], np.eye(6))), lin.error_bound
    ((12, 12), True, 0.0)
    """
    if hasattr(sys, "system"):  # a Case
        sys = sys.system
    check_run_params(sys, params)
    x0 = _vector(x0, sys.nstates, "x0")
    u0 = np.zeros(sys.ninputs) if u0 is None else _vector(u0, sys.ninputs, "u0")
    exact = _exact(sys, params, t)
    if isinstance(sys, ct.StateSpace):
        values, error = _matrices(sys), 0.0
    elif exact is not None:
        values, error = _jacobians(sys, *exact, x0, u0, t), 0.0
    elif isinstance(sys, ct.InterconnectedSystem):
        values, error = _chain_rule(sys, x0, u0, params, t)
    else:
        with Evaluator(sys, params):
            values, error = _differences(sys, x0, u0, t)
    _check_finite(sys, values, np.concatenate((x0, u0)))
    A = values["A"].reshape(sys.nstates, sys.nstates)
    B = values["B"].reshape(sys.nstates, sys.ninputs)
    lin = ct.ss(A, B, values["C"], values["D"], name=name or f"{sys.name}$linearized",
                states=sys.state_labels, inputs=sys.input_labels,
                outputs=sys.output_labels)  # fmt: skip
    lin.error_bound = float(error)
    return lin


def _exact(sys, params, t):
    """``(functions, their inputs after x and u, the labels of their vector inputs)`` of a
    system CasADi can differentiate whole, or None."""
    if isinstance(sys, ct.StateSpace):
        return None
    model = _model(sys) if not isinstance(sys, ct.InterconnectedSystem) else None
    if model is not None:
        if discrete(sys):
            raise ValueError(f"{sys.name} is a discrete-time block: linearize the "
                             "continuous block it was made from")  # fmt: skip
        after = [model.pack({**sys.params, **(params or {})})]  # the inputs after x, u
        return [model.rhs, model.out], after, {"x": sys.state_labels, "u": sys.input_labels}
    if not isinstance(sys, ct.InterconnectedSystem):
        return None
    try:
        loop = loop_model(sys)
    except _NoFusedForm:
        return None
    if loop.nz:
        raise ValueError(f"{sys.name} is a sampled-data loop: linearize its continuous "
                         "blocks, or the loop before it is sampled")  # fmt: skip
    rows, failed = loop.table(sys, np.array([float(t)]))
    if failed is not None:
        raise failed[1]
    timed = [lbl for i, _ in loop.timed for lbl in sys.syslist[i].output_labels]
    labels = {"x": sys.state_labels, "u": sys.input_labels, "r": timed}
    return [loop.rhs, loop.out], [rows[0], loop.pack(sys, params), np.zeros(0)], labels


def _jacobians(sys, fns, after, labels, x0, u0, t):
    """``{"A", "B", "C", "D"}`` of ``fns`` (``f`` and ``g`` of ``(t, x, u, *after)``),
    refused at a switching point (`_switching`)."""
    values = {}
    for what, fn in zip(("f", "g"), fns, strict=True):
        if fn is None:  # a static block
            values["A"], values["B"] = np.zeros((0, 0)), np.zeros((0, sys.ninputs))
            continue
        args = [float(t), x0, u0, *after]
        _switching(sys, fn, args, labels)
        sym = fn.sx_in()
        expr = fn(*sym)
        jac = cs.Function("jacobians", sym, [cs.jacobian(expr, sym[1]), cs.jacobian(expr, sym[2])])
        Jx, Ju = (np.array(cs.DM(v)) for v in jac(*args))
        values["A" if what == "f" else "C"], values["B" if what == "f" else "D"] = Jx, Ju
    return values


def _switching(sys, fn, args, labels):
    """A `ValueError` where a fractional power ``|a|^p``, ``0 < p < 1``, of ``fn`` whose
    base depends on the state or the inputs has ``a`` = 0, or 0 to within round-off of
    the signals it reads: its slope, ``p |a|^(p-1)``, is infinite or meaningless there.

    (``sign``, ``|.|`` and the comparisons of ``sat`` have finite one-sided slopes, and
    sit inside products that vanish with their argument, ``sign(s) |s|^p``; the powers
    are where a Jacobian blows up.)
    """
    sym = fn.sx_in()
    ins = fn.instructions_sx()
    cases = []
    for k in range(fn.n_instructions()):
        if fn.instruction_id(k) in (cs.OP_CONSTPOW, cs.OP_POW):
            node = ins[k]
            if cs.depends_on(node.dep(0), cs.vertcat(sym[1], sym[2])):
                cases.append(node)
    if not cases:
        return
    value = cs.Function("powers", sym, [cs.vertcat(*(cs.vertcat(n.dep(0), n.dep(1))
                                                      for n in cases))])  # fmt: skip
    got = np.array(cs.DM(value(*args))).reshape(-1, 2)
    given = dict(zip(fn.name_in(), args, strict=True))
    for node, (a, power) in zip(cases, got, strict=True):
        if not 0.0 < power < 1.0:
            continue
        signals = _signals_read(node.dep(0), labels)
        scale = max((np.max(np.abs(_entries(given, labels, base)), initial=0.0)
                     for base in signals), default=0.0)  # fmt: skip
        if abs(a) <= NONSMOOTH_RTOL * scale:
            near = "0" if a == 0 else (f"{a:.3g}, within round-off of 0 (<= {NONSMOOTH_RTOL:g} "
                                       f"x {scale:.3g}, the scale of those signals)")  # fmt: skip
            raise ValueError(
                f"{sys.name} cannot be linearised here: the base of the fractional power "
                f"|.|^{power:.4g} (a switching law's, as [x^p] = sign(x) |x|^p) is {near}; it "
                f"reads {', '.join(sorted(signals))}. Its slope is infinite where the base is "
                "0: linearise at a point off the switch (e.g. away from zero tracking errors, "
                "sliding surfaces and observer errors)"
            )


def _signals_read(arg, labels):
    """The base names of the signals (``theta`` of ``theta[2]``) an expression reads."""
    bases = set()
    for s in cs.symvar(arg):
        vector, _, index = s.name().rpartition("_")
        if vector in labels and index.isdigit():
            bases.add(labels[vector][int(index)].partition("[")[0])
    return bases


def _entries(given, labels, base):
    """Every entry of the signal ``base`` among the function's inputs."""
    return np.array([float(np.ravel(given[v])[i]) for v, names in labels.items()
                     for i, lbl in enumerate(names) if lbl.partition("[")[0] == base])  # fmt: skip


def _differences(sys, x0, u0, t):
    """``{"A", "B", "C", "D"}`` of a Python block by central differences, and the largest
    estimated error: the difference from the step twice as long (the error of a central
    difference is of order h^2: a third of that difference) plus the round-off,
    ``eps |f| / h``."""
    n = sys.nstates + sys.ninputs
    point = np.concatenate((x0, u0))

    def f(v):
        x, u = v[: sys.nstates], v[sys.nstates :]
        dx = np.asarray(sys._rhs(t, x, u), dtype=float) if sys.nstates else np.zeros(0)
        return np.concatenate((dx, np.asarray(sys._out(t, x, u), dtype=float).ravel()))

    f0 = f(point)
    J, error = np.zeros((f0.size, n)), 0.0
    for j in range(n):
        h = np.finfo(float).eps ** (1 / 3) * max(1.0, abs(point[j]))
        step = np.zeros(n)
        step[j] = h
        one = (f(point + step) - f(point - step)) / (2 * h)
        two = (f(point + 2 * step) - f(point - 2 * step)) / (4 * h)
        J[:, j] = one
        roundoff = np.finfo(float).eps * np.max(np.abs(f0), initial=0.0) / h
        error = max(error, float(np.max(np.abs(one - two), initial=0.0)) / 3 + roundoff)
    nx = sys.nstates
    return {"A": J[:nx, :nx], "B": J[:nx, nx:], "C": J[nx:, :nx], "D": J[nx:, nx:]}, error


def _chain_rule(sys, x0, u0, params, t):
    """The loop's matrices from its blocks' at the loop's operating point: ``Y = C x +
    D U``, ``U = M Y + N u`` (``M``, ``N`` the connect and input maps), so ``Y = S (C x + D
    N u)`` with ``S = (I - D M)^-1``, and ``dx = A x + B U``, ``y = P [Y; U]``."""
    with Evaluator(sys, params) as ev:
        if ev.generic:
            raise ValueError(f"{sys.name}: its declared feedthrough has a cycle (an algebraic "
                             "loop); linearise its blocks")  # fmt: skip
        if ev.period is not None:
            raise ValueError(f"{sys.name} is a sampled-data loop: linearize its continuous "
                             "blocks, or the loop before it is sampled")  # fmt: skip
        y_sub, u_sub = ev._signals(float(t), x0, u0, ev._hold)
        parts, error = [], 0.0
        for node in ev.nodes:
            sub, xk, uk = node.sys, x0[node.xs], u_sub[node.us]
            if time_function(sub) is not None:
                parts.append({"A": np.zeros((0, 0)), "B": np.zeros((0, 0)),
                              "C": np.zeros((sub.noutputs, 0)),
                              "D": np.zeros((sub.noutputs, 0))})  # fmt: skip
                continue
            exact = _exact(sub, params, t)
            if isinstance(sub, ct.StateSpace):
                values = _matrices(sub)
            elif exact is not None:
                values = _jacobians(sub, *exact, xk, uk, t)
            else:
                values, err = _differences(sub, xk, uk, t)
                error = max(error, err)
            values["A"] = values["A"].reshape(sub.nstates, sub.nstates)
            values["B"] = values["B"].reshape(sub.nstates, sub.ninputs)
            values["C"] = values["C"].reshape(sub.noutputs, sub.nstates)
            values["D"] = values["D"].reshape(sub.noutputs, sub.ninputs)
            parts.append(values)
    A, B, C, D = (_block_diagonal([p[k] for p in parts]) for k in "ABCD")
    M, N = np.asarray(sys.connect_map, float), np.asarray(sys.input_map, float)
    P = np.asarray(sys.output_map, float)
    P_y, P_u = P[:, : M.shape[1]], P[:, M.shape[1] :]
    S = np.linalg.inv(np.eye(M.shape[1]) - D @ M)
    Y_x, Y_u = S @ C, S @ D @ N  # Y = Y_x x + Y_u u
    U_x, U_u = M @ Y_x, M @ Y_u + N  # U = U_x x + U_u u
    return {"A": A + B @ U_x, "B": B @ U_u, "C": P_y @ Y_x + P_u @ U_x,
            "D": P_y @ Y_u + P_u @ U_u}, error  # fmt: skip


def _matrices(sys):
    """A continuous ``StateSpace``'s own matrices: its linearisation everywhere."""
    if not sys.isctime():
        raise ValueError(f"{sys.name} is a discrete-time system: it is its own linearisation")
    return {k: np.array(getattr(sys, k), dtype=float) for k in "ABCD"}


def _block_diagonal(matrices):
    rows, cols = sum(m.shape[0] for m in matrices), sum(m.shape[1] for m in matrices)
    out, i, j = np.zeros((rows, cols)), 0, 0
    for m in matrices:
        out[i : i + m.shape[0], j : j + m.shape[1]] = m
        i, j = i + m.shape[0], j + m.shape[1]
    return out


def _check_finite(sys, values, point):
    rows = {"A": sys.state_labels, "B": sys.state_labels, "C": sys.output_labels,
            "D": sys.output_labels}  # fmt: skip
    columns = {"A": sys.state_labels, "B": sys.input_labels, "C": sys.state_labels,
               "D": sys.input_labels}  # fmt: skip
    for key, value in values.items():
        if not np.all(np.isfinite(value)):
            i, j = np.argwhere(~np.isfinite(np.atleast_2d(value)))[0]
            of = f"the derivative of state {rows[key][i]}" if key in "AB" else rows[key][i]
            largest = float(np.max(np.abs(point), initial=0.0))
            why = (
                f"it overflows (the point's largest entry is {largest:.3g}; products of "
                "such numbers exceed 1.8e308)"
                if largest > 1e100
                else "a fractional power or sign is not differentiable where its argument is 0"
            )
            raise ValueError(f"{key}[{i}, {j}], d({of})/d({columns[key][j]}), is not finite at "
                             f"this point: {why}")  # fmt: skip


def _vector(value, n, what):
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (n,):
        raise ValueError(f"{what} must have {n} entries, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} must be finite")
    return arr
