"""Arms of many links: the model loops over links, so its code does not grow with m."""

import casadi as cs
import numpy as np
import pytest

from fismc.manipulator import ArmParameters, Manipulator
from fismc.model import dynamics
from fismc.model.layout import arm_layout
from fismc.native import build as native_build

from .pinocchio_oracle import build, rigid_terms


def long_arm(m, seed=7):
    """An m-link arm with unequal D-H columns, so that a swapped link shows."""
    rng = np.random.default_rng(seed)
    return ArmParameters(alpha=rng.uniform(-1.2, 1.2, m), a=rng.uniform(0.05, 0.3, m),
                         d=rng.uniform(-0.2, 0.2, m))  # fmt: skip


@pytest.mark.parametrize("m", [dynamics.UNROLLED_JOINTS + 1, 40])
def test_a_looped_arm_matches_pinocchio(m, rng):
    params = long_arm(m)
    arm = Manipulator(params)
    assert arm._native["terms"].fn.is_a("MXFunction")  # the looped build
    oracle = build(params)
    for _ in range(3):
        q, dq = rng.uniform(-np.pi, np.pi, m), rng.uniform(-1.0, 1.0, m)
        M, cdq, G = rigid_terms(oracle, q, dq)
        ours = arm.terms(q, dq)
        np.testing.assert_allclose(ours.M_rb, M, rtol=1e-9, atol=1e-9 * np.abs(M).max())
        np.testing.assert_allclose(ours.Cdq, cdq, rtol=1e-9, atol=1e-9 * np.abs(cdq).max())
        np.testing.assert_allclose(ours.G, G, rtol=1e-9, atol=1e-9 * np.abs(G).max())


def test_compiled_loops_agree_with_the_unrolled_model(monkeypatch, rng):
    """The C of the loops (fluid and buoyancy included) against the same model unrolled
    into straight-line SX and run in CasADi's virtual machine: the same operations in
    the same order, so the bound is a few units of round-off per term."""
    arm = Manipulator(long_arm(dynamics.UNROLLED_JOINTS + 2))
    layout, vector = arm_layout(arm)
    monkeypatch.setattr(dynamics, "UNROLLED_JOINTS", layout.m)
    unrolled = dynamics.build_dynamics(layout)["terms"]
    assert unrolled.is_a("SXFunction")
    for _ in range(3):
        q, dq = rng.uniform(-np.pi, np.pi, layout.m), rng.uniform(-1.0, 1.0, layout.m)
        u_f, a_f = rng.uniform(-0.5, 0.5, 3), rng.uniform(-0.1, 0.1, 3)
        ours = arm.terms(q, dq, u_f, a_f)
        theirs = unrolled(q, dq, u_f, a_f, vector)
        for name, want in zip(["M_rb", "M_am", "Cdq", "G", "B", "tau_h"], theirs, strict=True):
            want = np.asarray(want).reshape(np.shape(getattr(ours, name)))
            scale = np.abs(want).max()
            np.testing.assert_allclose(getattr(ours, name), want, rtol=0, atol=1e-13 * scale,
                                       err_msg=name)  # fmt: skip


def test_the_model_code_does_not_grow_with_the_number_of_links():
    sizes = {}
    for m in (20, 80, 300):
        layout = arm_layout(_bare(long_arm(m)))[0]
        sizes[m] = {k: f.n_instructions() for k, f in dynamics.build_dynamics(layout).items()}
    assert sizes[20] == sizes[80] == sizes[300]


def _bare(params):
    """An object with the ``params`` and ``bodies`` `arm_layout` reads, without compiling."""
    from fismc.manipulator.bodies import link_bodies

    class Arm:
        pass

    arm = Arm()
    arm.params, arm.bodies = params, link_bodies(params)
    return arm


def test_the_three_hundred_link_arm_of_issue_29_builds_and_matches_pinocchio(rng):
    params = ArmParameters(alpha=np.full(300, 0.3), a=np.full(300, 0.1), d=np.full(300, 0.1))
    arm = Manipulator(params)
    q, dq = rng.uniform(-1, 1, 300), rng.uniform(-0.1, 0.1, 300)
    M = arm.mass_matrix(q)
    assert np.array_equal(M, M.T)
    assert np.linalg.eigvalsh(M).min() > 0
    M_rb, cdq, G = rigid_terms(build(params), q, dq)
    ours = arm.terms(q, dq)
    np.testing.assert_allclose(ours.M_rb, M_rb, rtol=1e-9, atol=1e-9 * np.abs(M_rb).max())
    np.testing.assert_allclose(ours.Cdq, cdq, rtol=1e-9, atol=1e-9 * np.abs(cdq).max())
    np.testing.assert_allclose(ours.G, G, rtol=1e-9, atol=1e-9 * np.abs(G).max())


def test_large_straight_line_code_is_announced_before_it_is_compiled(monkeypatch, tmp_path):
    monkeypatch.setenv("FISMC_CACHE", str(tmp_path))
    monkeypatch.setattr(native_build, "LARGE_CODE", 5)
    x = cs.SX.sym("x", 4)
    fn = cs.Function("f", [x], [cs.sin(x) * cs.cos(x) + x**3])
    with pytest.warns(RuntimeWarning, match=r"fismc_cost_probe is \d+ operations of straight-line"):
        native_build.library("fismc_cost_probe", [fn])


def test_an_arm_without_tubes_has_no_fluid_torque():
    from fismc.model.layout import ArmLayout

    layout = ArmLayout(3, (), ())
    fn = dynamics.build_dynamics(layout)["terms"]
    rng = np.random.default_rng(3)
    arm = rng.uniform(0.1, 1.0, layout.size)
    q, dq = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)
    tau_h = [np.asarray(fn(q, dq, u_f, [0.0, 0.0, 0.1], arm)[5]) for u_f in ([0.0] * 3, [1.0] * 3)]
    assert np.array_equal(tau_h[0], np.zeros((3, 1))) and np.array_equal(tau_h[1], tau_h[0])
