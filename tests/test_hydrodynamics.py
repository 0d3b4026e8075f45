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
    # finite differences of h = 1e-4 s: measured <= 4.4e-8 of the largest torque (5.6-32 N m);
    # a flipped sign of the added-mass velocity part alone moves a torque by 0.34 N m
    np.testing.assert_allclose(ours, expected, rtol=0, atol=1e-7 * scale)
