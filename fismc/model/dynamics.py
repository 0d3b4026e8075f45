"""Eq. (1) as CasADi expressions: rigid body, gravity, buoyancy and strip-theory fluid.

``M(theta) ddtheta + C(theta, dtheta) dtheta + G(theta) + B(theta) + tau_h = tau``
(eq. 1 without ``tau_d``), every term on the left-hand side (the torques the
joints must supply), with conventions §3's model: the kinematics of a serial chain
(`fismc.model.kinematics`: modified D-H of Table 1, or a URDF's joints);
``M`` the rigid-body plus added-mass inertia; ``tau_h`` the drag, the
Froude-Krylov plus added-mass force of the current's acceleration and the
velocity-product part of the added-mass reaction, ``tau_h = -sum_s J_v(s)^T f(s) w_s``.

The model is a recursion over the links, each step a small function of one link:
the frames, velocities and accelerations outwards (`_forward`), each link's
wrenches (`_link_wrenches`) and each tube segment's fluid wrench (`_segment_wrench`),
their projection on the joints inwards (`_projection`), and ``M`` by composite
inertias (`_composite`, Featherstone's CRBA). The steps are chained by CasADi's
``mapaccum`` and ``map``, so the generated C loops over the links: its size, and
the time to compile it, do not grow with the number of joints. Arms of up to
`UNROLLED_JOINTS` joints get the loops unrolled into straight-line code, which runs
fastest. Evaluating the model is O(m^2) (the entries of ``M``), and so are the index
tables of its C; its code is O(1).

The arm's numbers (the chain, link bodies, strip points, fluid) are one
parameter vector (`fismc.model.layout`), so a compiled function serves every
arm of the same structure: the number of joints and which link each strip
point belongs to.
"""

import functools

import casadi as cs
import numpy as np

from .kinematics import CHAIN, frame_step
from .layout import ArmLayout

__all__ = ["build_dynamics", "mass_and_bias", "UNROLLED_JOINTS"]

#: Arms of up to this many joints get straight-line code; larger ones keep the loops
#: over links (the code of an unrolled arm grows as m^2: 20 s of compilation at m = 12).
UNROLLED_JOINTS = 12

#: The kinematic state of a link: R (column by column), o, omega, v, alpha, a (dq'' = 0).
_STATE = 24


def _unpack(x):
    """``R, o, w, v, al, ac`` of a link's kinematic state."""
    R = cs.reshape(x[:9], 3, 3)
    return (R, *(x[9 + 3 * k : 12 + 3 * k] for k in range(5)))


def _row_major(v, n):
    """The n x n matrix of ``v``'s entries in row-major order (`fismc.model.layout`)."""
    return cs.reshape(v, n, n).T


def _normal(e, u):
    """``(I - e e^T) u``: the part of ``u`` normal to the tube axis ``e``."""
    return u - cs.dot(e, u) * e


def _forward():
    """One link outwards: ``(x_prev, origin, q, dq) -> x``, velocities and accelerations
    with ``ddq = 0``; ``origin`` the joint's fixed transform (`CHAIN` numbers)."""
    x, origin = cs.SX.sym("x", _STATE), cs.SX.sym("origin", CHAIN)
    q, dq = cs.SX.sym("q"), cs.SX.sym("dq")
    R_prev, o_prev, w, v, al, ac = _unpack(x)
    R, o = frame_step(R_prev, o_prev, origin, q)
    step = o - o_prev
    v = v + cs.cross(w, step)
    ac = ac + cs.cross(al, step) + cs.cross(w, cs.cross(w, step))
    spin = dq * R[:, 2]
    al = al + cs.cross(w, spin)
    w = w + spin
    return cs.Function("forward", [x, origin, q, dq], [cs.vertcat(cs.vec(R), o, w, v, al, ac)])


#: A link's own numbers, in this order: mass, com (3), inertia (9, row-major),
#: buoyancy, cob (3).
_LINK_FIELDS = ("mass", "com", "inertia", "buoyancy", "cob")


def _link_wrenches():
    """The wrenches (force; moment about the base origin) the joints must supply for one
    link: ``(x, link, g) -> (coriolis, gravity, buoyancy)``, 6 rows each."""
    x, link, g = cs.SX.sym("x", _STATE), cs.SX.sym("link", 17), cs.SX.sym("g")
    R, o, w, _, al, ac = _unpack(x)
    mass, com, inertia = link[0], link[1:4], _row_major(link[4:13], 3)
    buoyancy, cob = link[13], link[14:17]
    c = R @ com
    f_in = mass * (ac + cs.cross(al, c) + cs.cross(w, cs.cross(w, c)))
    inertia = R @ inertia @ R.T
    n_in = inertia @ al + cs.cross(w, inertia @ w)
    f_grav = cs.vertcat(0, 0, mass * g)
    f_buoy = cs.vertcat(0, 0, -buoyancy)
    out = cs.vertcat(
        f_in, n_in + cs.cross(o + c, f_in),
        f_grav, cs.cross(o + c, f_grav),
        f_buoy, cs.cross(o + R @ cob, f_buoy),
    )  # fmt: skip
    return cs.Function("link_wrenches", [x, link, g], [out])


def _segment_wrench(count):
    """Strip theory on one segment of ``count`` points: ``(x, seg, u_f, a_f) -> (force;
    moment)`` the joints must supply, ``seg = (start, axis, s (count), w (count), c_drag,
    c_fk, c_am)``: per unit length, the drag ``c_drag |u_n| u_n`` (``½ rho_w C_D D``), the
    current's acceleration ``c_fk P a_f`` (``rho_w A (1 + C_M)``) and the added-mass
    reaction ``-c_am P a`` (``rho_w C_M A``). An axis of zero makes ``P = I``: a body
    without a direction (a sphere), its sums weighted to one.

    A point at ``r0 + s e`` moves with ``V0 + s V1`` and accelerates with ``A0 + s A1``;
    its normal relative flow is ``u_n = N0 - s N1``, so ``|u_n|^2 = |N0|^2 - 2 s N0.N1 +
    s^2 |N1|^2`` and the sums over the points of ``w |u_n| u_n`` and ``s w |u_n| u_n``
    are ``N0, N1`` times sums of scalars: the per-point work is one speed.
    """
    x, seg = cs.SX.sym("x", _STATE), cs.SX.sym("seg", 9 + 2 * count)
    u_f, a_f = cs.SX.sym("u_f", 3), cs.SX.sym("a_f", 3)
    R, o, wi, vi, ali, aci = _unpack(x)
    c_drag, c_fk, c_am = seg[6 + 2 * count], seg[7 + 2 * count], seg[8 + 2 * count]
    r0, e = R @ seg[:3], R @ seg[3:6]
    V0, V1 = vi + cs.cross(wi, r0), cs.cross(wi, e)
    A0 = aci + cs.cross(ali, r0) + cs.cross(wi, cs.cross(wi, r0))
    A1 = cs.cross(ali, e) + cs.cross(wi, cs.cross(wi, e))
    N0, N1 = _normal(e, u_f - V0), _normal(e, V1)
    nn0, n01, nn1 = cs.dot(N0, N0), 2 * cs.dot(N0, N1), cs.dot(N1, N1)
    # f(s) = w (c_drag |u_n| u_n + G - s H1): Froude-Krylov and added mass
    G, H1 = c_fk * _normal(e, a_f) - c_am * _normal(e, A0), c_am * _normal(e, A1)
    a0 = a1 = a2 = w0 = w1 = w2 = 0  # sums of w |u_n| s^j and of w s^j, j = 0, 1, 2
    for k in range(count):
        s, w = seg[6 + k], seg[6 + count + k]
        s2 = nn0 - s * (n01 - s * nn1)
        speed = cs.if_else(s2 > 0, cs.sqrt(s2), 0)  # finite Jacobians at zero relative flow
        a, ws = w * speed, w * s
        a0, a1, a2 = a0 + a, a1 + a * s, a2 + a * s * s
        w0, w1, w2 = w0 + w, w1 + ws, w2 + ws * s
    drag, drag_s = a0 * N0 - a1 * N1, a1 * N0 - a2 * N1
    force = c_drag * drag + w0 * G - w1 * H1  # sum of f(s)
    force_s = c_drag * drag_s + w1 * G - w2 * H1  # sum of s f(s)
    moment = cs.cross(o + r0, force) + cs.cross(e, force_s)
    return cs.Function("segment_wrench", [x, seg, u_f, a_f], [-cs.vertcat(force, moment)])


def _projection(k):
    """One joint inwards, for ``k`` sets of link wrenches: ``(sums, x, wrenches) ->
    (sums + wrenches, tau)``, ``tau_j = z_j . (n_sum - o_j x f_sum)``."""
    start, x, wrench = cs.SX.sym("sums", 6 * k), cs.SX.sym("x", _STATE), cs.SX.sym("wr", 6 * k)
    R, o = _unpack(x)[:2]
    sums = start + wrench
    tau = [cs.dot(R[:, 2], sums[6 * i + 3 : 6 * i + 6] - cs.cross(o, sums[6 * i : 6 * i + 3]))
           for i in range(k)]  # fmt: skip
    return cs.Function("projection", [start, x, wrench], [sums, cs.vertcat(*tau)])


def _composite():
    """One link inwards for ``M``: ``(C_next, spatial, x, r) -> (C, (f; n))``.

    ``C`` is the composite spatial inertia of link ``k`` and the links outboard, about
    the joint's origin ``o_k`` in world axes: the link's own (rotated) plus ``C_next``
    moved from ``o_{k+1}`` by ``r = o_{k+1} - o_k``; ``(f; n) = C (0; z_k)`` is the wrench
    of a unit acceleration of joint ``k``. A reference point on the joint keeps the
    products short (about the base origin, ``M`` of a distal joint would be the
    difference of two terms of order ``m |o|^2``).
    """
    outboard, spatial = cs.SX.sym("C_next", 36), cs.SX.sym("spatial", 36)
    x, r = cs.SX.sym("x", _STATE), cs.SX.sym("r", 3)
    R = _unpack(x)[0]
    C = _rotated(_row_major(spatial, 6), R) + _moved(cs.reshape(outboard, 6, 6), r)
    z = R[:, 2]
    return cs.Function("composite", [outboard, spatial, x, r],
                       [cs.vec(C), cs.vertcat(C[:3, 3:] @ z, C[3:, 3:] @ z)])  # fmt: skip


def _mass_entry():
    """``M_jk = z_j . (n_k + (o_k - o_j) x f_k)`` for ``j <= k``: ``(z_j, o_j, o_k, fn_k)``."""
    z, o_j, o_k, fn = (cs.SX.sym(n, k) for n, k in (("z", 3), ("o_j", 3), ("o_k", 3), ("fn", 6)))
    entry = cs.dot(z, fn[3:] + cs.cross(o_k - o_j, fn[:3]))
    return cs.Function("mass_entry", [z, o_j, o_k, fn], [entry])


def _rotated(spatial, R):
    """A spatial inertia (linear, angular) in a frame's axes, in world axes: ``R I R^T``
    by 3 x 3 blocks, the symmetric ones by their upper triangles."""
    A, B, C = spatial[:3, :3], spatial[:3, 3:], spatial[3:, 3:]
    A, B, C = _symmetric(R, A), R @ B @ R.T, _symmetric(R, C)
    return cs.vertcat(cs.horzcat(A, B), cs.horzcat(B.T, C))


def _moved(spatial, r):
    """A spatial inertia about a point ``r`` from ``o``, about ``o`` (same axes):
    ``X^T I X`` with ``X = [[I, -[r]x], [0, I]]``; by 3 x 3 blocks ``[[A, B], [., C]]``
    and ``P = [r]x A``, ``Q = [r]x B``: ``[[A, B + P^T], [., C + Q + Q^T - P [r]x]]``."""
    A, B, C = spatial[:3, :3], spatial[:3, 3:], spatial[3:, 3:]
    rx = cs.skew(r)
    P, Q = rx @ A, rx @ B
    corner = C + Q + Q.T - P @ rx
    corner = _upper(lambda i, j: corner[i, j])
    top = B + P.T
    return cs.vertcat(cs.horzcat(A, top), cs.horzcat(top.T, corner))


def _upper(entry):
    """The symmetric 3 x 3 matrix of ``entry(i, j)`` for ``i <= j``."""
    out = cs.SX.zeros(3, 3)
    for i in range(3):
        for j in range(i, 3):
            out[i, j] = out[j, i] = entry(i, j)
    return out


def _symmetric(R, A):
    """``R A R^T`` of a symmetric ``A``, by its upper triangle."""
    RA = R @ A
    return _upper(lambda i, j: cs.dot(RA[i, :].T, R[j, :].T))


class _Arm:
    """The recursion over one structure's links on symbolic (MX) arguments."""

    def __init__(self, layout, arm, q, dq, u_f, a_f):
        self.m, self.layout, self.arm = layout.m, layout, arm
        self.g = arm[layout.index("g")]
        x0 = cs.DM.zeros(_STATE)
        x0[:9] = cs.vec(cs.DM.eye(3))
        self.X = _forward().mapaccum(self.m)(x0, self.columns("origin"), q.T, dq.T)
        self.u_f, self.a_f = u_f, a_f
        self.reverse = list(range(self.m - 1, -1, -1))

    def columns(self, *names):
        """The per-link (or per-segment) fields ``names`` of the arm, one column each."""
        table = self.layout.columns(names)
        return cs.reshape(self.arm[table.T.reshape(-1).tolist()], *table.shape)

    def wrenches(self):
        """Coriolis, gravity, buoyancy and fluid wrenches per link, 24 x m."""
        rigid = _link_wrenches().map(self.m)(self.X, self.columns(*_LINK_FIELDS), self.g)
        if not self.layout.seg_link:  # an arm of bare joints: no tube, no fluid
            return cs.vertcat(rigid, cs.DM.zeros(6, self.m))
        count = self.layout.points_per_segment
        segs = _segment_wrench(count).map(len(self.layout.seg_link))
        per_seg = segs(self.X[:, list(self.layout.seg_link)],
                       self.columns("seg_start", "seg_axis", "pt_s", "pt_w", "seg_coef"),
                       self.u_f, self.a_f)  # fmt: skip
        owner = np.zeros((len(self.layout.seg_link), self.m))
        owner[np.arange(owner.shape[0]), list(self.layout.seg_link)] = 1.0
        return cs.vertcat(rigid, per_seg @ cs.sparsify(cs.DM(owner)))

    def project(self, wrenches):
        """Joint torques of link wrenches (6k x m): k x m."""
        k = wrenches.shape[0] // 6
        _, tau = _projection(k).mapaccum(self.m)(
            cs.DM.zeros(6 * k), self.X[:, self.reverse], wrenches[:, self.reverse]
        )
        return tau[:, self.reverse]

    def mass(self, spatial):
        """``M`` of per-link spatial inertias (36 x m, row-major each)."""
        m, rev = self.m, self.reverse
        origins = self.X[9:12, :]
        steps = cs.horzcat(origins[:, 1:] - origins[:, :-1], cs.DM.zeros(3, 1))
        _, FN = _composite().mapaccum(m)(cs.DM.zeros(36), spatial[:, rev], self.X[:, rev],
                                         steps[:, rev])  # fmt: skip
        FN = FN[:, rev]
        j, k = np.triu_indices(m)  # every pair j <= k
        entries = _mass_entry().map(j.size)(self.X[6:9, list(j)], origins[:, list(j)],
                                            origins[:, list(k)], FN[:, list(k)])  # fmt: skip
        pair = np.zeros((m, m), dtype=int)
        pair[j, k] = pair[k, j] = np.arange(j.size)
        return cs.reshape(entries[pair.T.reshape(-1).tolist()], m, m)


def build_dynamics(layout):
    """The CasADi functions of eq. (1) for arms of ``layout``'s structure.

    Parameters
    ----------
    layout : ArmLayout

    Returns
    -------
    dict of casadi.Function
        ``"terms"``: ``(q, dq, u_f, a_f, arm) -> (M_rb, M_am, C_dq, G, B, tau_h)``;
        ``"mass_bias"``: ``-> (M, H)`` with ``M = M_rb + M_am`` and
        ``H = C_dq + G + B + tau_h``; ``"mass"``: ``(q, arm) -> M``. Straight-line
        SX functions up to `UNROLLED_JOINTS` joints, loops over the links above.

    Examples
    --------
    >>> from fismc.model.layout import ArmLayout
    >>> f = build_dynamics(ArmLayout(2, (0, 1), (4, 4)))
    >>> f["mass_bias"].name_out(), f["mass"].is_a("SXFunction")
    (['M', 'H'], True)
    """
    if not isinstance(layout, ArmLayout):
        raise TypeError(f"layout must be an ArmLayout, got {type(layout).__name__}")
    m = layout.m
    q, dq = cs.MX.sym("q", m), cs.MX.sym("dq", m)
    u_f, a_f = cs.MX.sym("u_f", 3), cs.MX.sym("a_f", 3)
    arm = cs.MX.sym("arm", layout.size)
    A = _Arm(layout, arm, q, dq, u_f, a_f)
    wrenches = A.wrenches()
    C_dq, G, B, tau_h = (A.project(wrenches)[i, :].T for i in range(4))
    rb, am = A.columns("spatial_rb"), A.columns("spatial_am")
    args, names = [q, dq, u_f, a_f, arm], ["q", "dq", "u_f", "a_f", "arm"]
    summed = sum(wrenches[6 * i : 6 * i + 6, :] for i in range(4))
    M = A.mass(rb + am)
    H = A.project(summed).T
    functions = {
        "terms": cs.Function("fismc_terms", args, [A.mass(rb), A.mass(am), C_dq, G, B, tau_h],
                             names, ["M_rb", "M_am", "C_dq", "G", "B", "tau_h"]),
        "mass_bias": cs.Function("fismc_mass_bias", args, [M, H], names, ["M", "H"]),
        "mass": cs.Function("fismc_mass", [q, arm], [_Arm(layout, arm, q, 0 * q, u_f, a_f).mass(
            rb + am)], ["q", "arm"], ["M"]),
    }  # fmt: skip
    if m <= UNROLLED_JOINTS:
        functions = {name: fn.expand() for name, fn in functions.items()}
    return functions


def mass_and_bias(layout, arm, q, dq, u_f, a_f):
    """``M = M_rb + M_am`` and ``H = C dq + G + B + tau_h`` of eq. (1), as SX.

    ``M`` sums the rigid and added-mass spatial inertias of each link first,
    one congruence per link instead of two.
    """
    return _mass_bias(layout)(q, dq, u_f, a_f, arm)


@functools.cache
def _mass_bias(layout):
    return build_dynamics(layout)["mass_bias"]
