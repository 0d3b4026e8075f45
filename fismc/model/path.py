"""The paper's target path as a CasADi expression, and the layout of a pose on a path.

A reference reads its path at a time ``t`` as one vector, the pose: ``p_d`` (3, m), ``R_d``
(9, its columns one after another, as CasADi stores a 3 x 3 matrix), the twist
``[v_d; w_d]`` (6) and its rate ``[a_d; dw_d]`` (6). `build_circle_pose` gives it for the
horizontal circle of Sec. 4 (conventions §4), with the circle's numbers as an input, so
that one compiled function serves every circle.
"""

import casadi as cs

__all__ = ["POSE", "CIRCLE", "build_circle_pose"]

#: Entries of a pose: position, rotation (column order), twist, its rate.
POSE = 24
#: Entries of a circle's numbers: radius, centre (3), omega, rotation (9, column order).
CIRCLE = 14


def build_circle_pose():
    """``(t, circle) -> pose`` of the circle ``p_d(t) = (r cos(omega t) + c_x,
    r sin(omega t) + c_y, c_z)`` at the constant rotation ``R`` (Sec. 4): velocity
    ``r omega (-sin, cos, 0)``, acceleration ``-r omega² (cos, sin, 0)``, no angular rate."""
    t, circle = cs.SX.sym("t"), cs.SX.sym("circle", CIRCLE)
    r, c, w, R = circle[0], circle[1:4], circle[4], circle[5:14]
    cos, sin = cs.cos(w * t), cs.sin(w * t)
    position = cs.vertcat(c[0] + r * cos, c[1] + r * sin, c[2] + r * 0.0)
    velocity = cs.vertcat(r * w * -sin, r * w * cos, 0.0)
    acceleration = cs.vertcat(-r * w**2 * cos, -r * w**2 * sin, 0.0)
    zeros = cs.SX.zeros(3, 1)
    pose = cs.vertcat(position, R, velocity, zeros, acceleration, zeros)
    return cs.Function("fismc_circle_pose", [t, circle], [pose], ["t", "circle"], ["pose"])
