"""Strip-theory hydrodynamics and buoyancy (conventions §3) on analytic one-link cases."""

import numpy as np
import pytest

from fismc.manipulator import ArmParameters, Manipulator

RHO, CD, CM, R_OUT = 1025.9, 1.05, 0.8, 0.1
AREA, DIAM = np.pi * R_OUT**2, 2 * R_OUT
STILL = np.zeros(3)


def one_link(alpha0=0.0, length=2.0, **changes):
    """1-DOF arm whose tool tube is the link, lying along x_1."""
    return Manipulator(
        ArmParameters(
            alpha=[alpha0],
            a=[0.0],
            d=[0.0],
            tool_length=length,
            tool_axis=[1.0, 0.0, 0.0],
            **changes,
        )
    )


@pytest.mark.parametrize("omega", [-1.3, 0.4, 2.0])
def test_drag_torque_of_a_spinning_horizontal_link(omega):
    ell = 2.0
    arm = one_link(length=ell)
    tau_h = arm.terms([0.3], [omega], STILL, STILL).tau_h
    expected = 0.5 * RHO * CD * DIAM * omega * abs(omega) * ell**4 / 4
    np.testing.assert_allclose(tau_h, [expected], rtol=1e-12)


def test_added_inertia_about_the_joint():
    ell = 2.0
    arm = one_link(length=ell)
    np.testing.assert_allclose(arm.terms([0.7], [0.0]).M_am, [[RHO * CM * AREA * ell**3 / 3]])


@pytest.mark.parametrize("phi", [0.0, 0.4, -1.1, 2.5])
def test_buoyancy_torque_of_a_tilted_link(phi):
    ell = 1.5
    arm = one_link(alpha0=np.pi / 2, length=ell)  # horizontal joint axis: link tilts by phi
    B = arm.terms([phi], [0.0]).B
    # eq. (1) puts B on the left: the torque buoyancy exerts is -B
    np.testing.assert_allclose(-B, [RHO * 9.81 * AREA * ell * (ell / 2) * np.cos(phi)], rtol=1e-12)


def test_uniform_current_on_a_link_at_rest():
    ell = 2.0
    arm = one_link(length=ell)
    u, a = np.array([0.0, 0.3, 0.0]), np.array([0.0, 0.02, 0.0])
    tau_h = arm.terms([0.0], [0.0], u, a).tau_h  # link along x, flow along y
    drag = 0.5 * RHO * CD * DIAM * 0.3**2 * ell**2 / 2
    inertia = RHO * AREA * (1 + CM) * 0.02 * ell**2 / 2
    np.testing.assert_allclose(tau_h, [-(drag + inertia)], rtol=1e-12)


def test_flow_along_the_axis_exerts_nothing():
    arm = one_link()
    tau_h = arm.terms([0.0], [0.0], np.array([0.5, 0, 0]), np.array([0.1, 0, 0])).tau_h
    np.testing.assert_allclose(tau_h, [0.0], atol=1e-12)


def test_no_water_means_no_fluid_terms():
    arm = one_link(rho_w=0.0)
    t = arm.terms([0.2], [1.0], np.array([0.1, 0.2, 0.0]), np.array([0.0, 0.1, 0.0]))
    assert t.tau_h[0] == 0.0 and t.B[0] == 0.0 and t.M_am[0, 0] == 0.0


def test_total_inertia_with_added_mass_stays_positive_definite(paper, rng):
    for _ in range(5):
        t = paper.terms(rng.uniform(-np.pi, np.pi, 6), np.zeros(6))
        np.testing.assert_allclose(t.M_am, t.M_am.T, atol=1e-9)
        assert np.linalg.eigvalsh(t.M_am).min() > -1e-9
        assert np.linalg.eigvalsh(t.M).min() > 0


def _dh_points(params, bodies, q):
    """Strip-point positions (n, 3) and axes (n, 3) from the D-H table, written here.

    ``T_{i-1,i} = RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(theta_i) TransZ(d_i)`` (conventions §3).
    """

    def rot_x(t):
        c, s = np.cos(t), np.sin(t)
        return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])

    def rot_z(t):
        c, s = np.cos(t), np.sin(t)
        return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])

    def trans(x, z):
        T = np.eye(4)
        T[0, 3], T[2, 3] = x, z
        return T

    T, frames = np.eye(4), []
    for i in range(len(q)):
        T = T @ rot_x(params.alpha[i]) @ trans(params.a[i], 0) @ rot_z(q[i]) @ trans(0, params.d[i])
        frames.append(T)
    pos = np.array([frames[i][:3, :3] @ r + frames[i][:3, 3]
                    for i, r in zip(bodies.pt_link, bodies.pt_r, strict=True)])  # fmt: skip
    axes = np.array([frames[i][:3, :3] @ e for i, e in zip(bodies.pt_link, bodies.pt_axis,
                                                           strict=True)])  # fmt: skip
    return pos, axes


def _fluid_torque(arm, q, dq, ddq, u_f, a_f):
    """Joint torques the fluid exerts, by strip theory on finite differences of the kinematics.

    Each strip point's velocity and acceleration along ``q(t) = q + dq t + ddq t²/2``
    and its Jacobian come from central differences of `_dh_points`; the forces of
    conventions §3 are summed with ``J^T`` here, independently of the model's recursion.
    """
    p, b = arm.params, arm.bodies
    rho, area, diam = p.rho_w, np.pi * p.radius**2, 2 * p.radius

    def path(t):
        return _dh_points(p, b, q + dq * t + 0.5 * ddq * t**2)[0]

    h = 1e-4
    here, axes = _dh_points(p, b, q)
    vel = (path(h) - path(-h)) / (2 * h)
    acc = (path(h) - 2 * here + path(-h)) / h**2
    jac = np.empty((len(b.pt_w), 3, len(q)))
    for j in range(len(q)):
        step = np.zeros(len(q))
        step[j] = 1e-6
        jac[:, :, j] = (_dh_points(p, b, q + step)[0] - _dh_points(p, b, q - step)[0]) / 2e-6
    torque = np.zeros(len(q))
    for k, w in enumerate(b.pt_w):
        P = np.eye(3) - np.outer(axes[k], axes[k])
        u_n = P @ (u_f - vel[k])
        force = (
            0.5 * rho * p.C_D * diam * np.linalg.norm(u_n) * u_n
            + rho * area * (1 + p.C_M) * P @ a_f
            - rho * p.C_M * area * P @ acc[k]
        )
        torque += w * jac[k].T @ force
    return torque


def _oracle_error_bound(arm, dq, ddq, u_f, a_f, h=1e-4, step=1e-6):
    """A priori bound on the finite-difference error of `_fluid_torque`, N m.

    Every strip point lies within ``R`` (the sum of |a_i|, |d_i| and the tool) of every
    joint origin, so each k-th partial derivative of its position in the joint angles, a
    nested cross product of unit axes with that lever, is at most ``R`` per unit of
    ``sum |u_i|`` of each direction. Along ``q(t) = q + dq t + ddq t²/2`` (no third
    derivative) Faà di Bruno gives ``|x'''| <= R (s³ + 3 s r)`` and
    ``|x''''| <= R (s⁴ + 6 s² r + 3 r²)``, with ``s = sum |q'|`` over ``|t| <= h`` and
    ``r = sum |ddq|``. A position is the product of 4m matrices of 4 x 4: it is off by at
    most ``e = 16 m eps R``. So the central differences are off by at most
    ``4 e / h² + h² |x''''| / 12`` in the acceleration, ``e / h + h² |x'''| / 6`` in the
    velocity and ``e / step + step² R / 6`` in each Jacobian entry. The forces of
    conventions §3 carry them with ``|d f_D / d v| <= rho C_D D |u_n|`` and the added
    mass ``rho C_M A``, and the torque sums them over the strips with ``|J| <= R sqrt(m)``.
    """
    p, b = arm.params, arm.bodies
    m = len(dq)
    lever = np.sum(np.abs(p.a)) + np.sum(np.abs(p.d)) + p.tool_length
    rate, r = np.sum(np.abs(dq)) + h * np.sum(np.abs(ddq)), np.sum(np.abs(ddq))
    x3 = lever * (rate**3 + 3 * rate * r)
    x4 = lever * (rate**4 + 6 * rate**2 * r + 3 * r**2)
    e = 16 * m * np.finfo(float).eps * lever
    d_acc = 4 * e / h**2 + h**2 * x4 / 12
    d_vel = e / h + h**2 * x3 / 6
    d_jac = e / step + step**2 * lever / 6
    rho, area, diam = p.rho_w, np.pi * p.radius**2, 2 * p.radius
    flow = np.linalg.norm(u_f) + lever * rate  # |u_n| <= |u_f| + |v|
    force = (0.5 * rho * p.C_D * diam * flow**2 + rho * area * (1 + p.C_M) * np.linalg.norm(a_f)
             + rho * p.C_M * area * lever * (rate**2 + r))  # fmt: skip
    d_force = rho * p.C_D * diam * flow * d_vel + rho * p.C_M * area * d_acc
    return np.sum(b.pt_w) * (lever * np.sqrt(m) * d_force + np.sqrt(3 * m) * d_jac * force)


THREE_LINKS = dict(alpha=[0.0, np.pi / 2, 0.3], a=[0.0, 0.4, 1.1], d=[0.3, 0.2, -0.1],
                   tool_axis=[0.0, 0.0, 1.0], tool_length=0.5)  # fmt: skip


@pytest.mark.parametrize(
    ("fluid", "current"),
    [
        ({}, True),  # every term at once
        ({"C_D": 0.0}, False),  # the added-mass reaction alone, velocity part included
        ({"C_M": 0.0}, True),  # drag and Froude-Krylov alone
    ],
    ids=["all", "added-mass", "drag"],
)
def test_three_link_hydrodynamics_against_strip_theory_by_hand(fluid, current):
    arm = Manipulator(ArmParameters(**THREE_LINKS, **fluid))
    rng = np.random.default_rng(31)
    q, dq, ddq = rng.uniform(-2, 2, 3), rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)
    u_f = np.array([0.3, -0.2, 0.1]) if current else STILL
    a_f = np.array([0.02, 0.05, -0.03]) if current else STILL
    terms = arm.terms(q, dq, u_f, a_f)
    # eq. (1) keeps the fluid on the left: tau_h + M_am ddq is minus what the fluid exerts
    ours = terms.tau_h + terms.M_am @ ddq
    expected = -_fluid_torque(arm, q, dq, ddq, u_f, a_f)
    scale = np.abs(expected).max()
    assert scale > 1.0  # a live check: N m, not round-off
    # the oracle's finite differences are off by at most the bound, far below the 0.34 N m
    # by which a flipped sign of the added-mass velocity part alone moves a torque
    bound = _oracle_error_bound(arm, dq, ddq, u_f, a_f)
    assert bound < 0.34 / 10
    np.testing.assert_allclose(ours, expected, rtol=0, atol=bound)
