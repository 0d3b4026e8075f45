"""The paper's disturbance sets A and B and the constant current, as CasADi expressions
(Sec. 4, conventions §5)."""

import casadi as cs

from .block import block_model
from .ranges import paper_bounds

__all__ = ["SETS", "WINDOWS", "set_expression", "disturbance_model", "current_model"]

#: Time windows of the paper's disturbance sets, s (conventions §5).
WINDOWS = {"A": (50.0, 150.0), "B": (0.0, 300.0)}


def _set_a(t):
    return cs.vertcat(
        0.1 * cs.sin(0.15 * t) + 0.03,
        0.1 * cs.cos(0.2 * t),
        0.1 * cs.sin(0.2 * t) + 0.01,
        0.1 * cs.cos(0.2 * t),
        0.1 * cs.sin(0.15 * t) + 0.02,
        0.1 * cs.cos(0.15 * t),
    )


def _set_b(t):
    return cs.vertcat(
        0.8 * cs.sin(0.15 * t),
        0.1 * cs.cos(0.2 * t),
        0.1 * cs.sin(0.2 * t),
        0.5 * cs.cos(0.2 * t),
        0.1 * cs.sin(0.2 * t),
        cs.cos(0.15 * t),
    )


#: The sets without their windows, rad/s² (6 joints).
SETS = {"A": _set_a, "B": _set_b}


def set_expression(name, t):
    """Set ``name`` at ``t`` inside its window, zeros outside."""
    start, stop = WINDOWS[name]
    return cs.if_else(cs.logic_and(t >= start, t <= stop), SETS[name](t), cs.SX.zeros(6))


def disturbance_model(name):
    """`BlockModel` of set ``name`` times the param ``amplitude`` (1: the paper's)."""

    def law(t, x, u, p):
        return None, p["amplitude"] * set_expression(name, t)

    return block_model(f"disturbance_{name}", 0, 0, [("amplitude", 1)], [], law,
                       paper_bounds(["amplitude"]))  # fmt: skip


def current_model():
    """`BlockModel` of a constant current: params ``current_velocity`` (m/s) and
    ``current_acceleration`` (m/s²), base frame; outputs ``u_f, a_f``."""

    def law(t, x, u, p):
        return None, cs.vertcat(p["current_velocity"], p["current_acceleration"])

    params = [("current_velocity", 3), ("current_acceleration", 3)]
    return block_model("current", 0, 0, params, [], law, paper_bounds(dict(params)))
