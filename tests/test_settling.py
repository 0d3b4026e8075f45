"""The fixed-time settling study: the bound from the gains, checked by plain time integration."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fismc.analysis.settling import (
    SettlingResult,
    _sliding_time,
    _surface,
    reaching_time,
    settling,
    settling_bound,
    sliding_bound,
)
from fismc.blocks import TABLE2
from fismc.cli import main


def _sig(x, p):
    return np.sign(x) * np.abs(x) ** p


def _plain_time(rhs, y0, radius, atol):
    """Time until ``radius(y) < 1`` integrating in t itself (no change of coordinates)."""

    def inside(t, y):
        return radius(y) - 1.0

    inside.terminal = True
    sol = solve_ivp(rhs, (0.0, 200.0), y0, events=inside, rtol=1e-11, atol=atol, method="LSODA")
    assert sol.status == 1, sol.message
    return sol.t_events[0][0]


def test_reaching_time_matches_a_plain_integration_of_eq14_with_unequal_gains():
    Kp, Kw, s0 = 3.0, 0.7, 2.0  # a swap of Kp and Kw changes the time 3x

    def eq14(t, y):
        s, w = y
        return [-Kp * _sig(s, 2 / 3) + w, -Kw * _sig(s, 1 / 3)]

    # homogeneous radius (weights 3, 2): the time left from radius r is about r x 1 s
    r = 1e-7
    plain = _plain_time(eq14, [s0, 0.0], lambda y: (abs(y[0]) ** (2 / 3) + abs(y[1])) ** 0.5 / r,
                        atol=1e-30)  # fmt: skip
    assert reaching_time(Kp, Kw, s0) == pytest.approx(plain, rel=1e-5)
    assert abs(reaching_time(Kw, Kp, s0) - plain) > 0.5


def test_reaching_time_scales_as_the_cube_root_of_s0():
    t1 = reaching_time(10.0, 0.05)
    for s0 in (1e-3, 0.02, 27.0):
        assert reaching_time(10.0, 0.05, s0) == pytest.approx(t1 * s0 ** (1 / 3), rel=1e-6)
        assert reaching_time(10.0, 0.05, -s0) == pytest.approx(t1 * s0 ** (1 / 3), rel=1e-6)


def test_sliding_time_matches_a_plain_integration_of_eq5_with_unequal_gains():
    C1, C2, a2, v2 = 3.0, 5.0, 0.8, 1.2  # C1 != C2, exponents other than Table 2's
    a1, v1 = a2 / (2 - a2), v2 / (2 - v2)

    def eq5(t, y):
        th, w = y
        return [w, -C2 * (_sig(w, a2) + _sig(w, v2)) - C1 * (_sig(th, a1) + _sig(th, v1))]

    # near 0 the time left from radius r is about r^(1 - a2) x 1 s: 1e-8 of it at r = 1e-40
    r = 1e-40
    plain = _plain_time(eq5, [2.0, -1.0], lambda y: (abs(y[0]) ** (1 / (2 - a2)) + abs(y[1])) / r,
                        atol=1e-60)  # fmt: skip
    assert _sliding_time((C1, C2, a2, v2), 2.0, -1.0) == pytest.approx(plain, rel=1e-4)
    assert abs(_sliding_time((C2, C1, a2, v2), 2.0, -1.0) - plain) > 1e-2  # the swap shows


def test_sliding_bound_bounds_the_time_from_states_far_and_near():
    gains = (4.0, 4.0, 7 / 8, 9 / 8)
    bound = sliding_bound(*gains)
    rng = np.random.default_rng(3)
    for radius in (1e-3, 1.0, 1e3, 1e8):
        for phi in rng.uniform(0, 2 * np.pi, 3):
            assert _sliding_time(gains, radius * np.cos(phi), radius * np.sin(phi)) <= bound
    # the supremum is approached from far away: 1e12 out is within 1 % of it
    assert _sliding_time(gains, 1e12, 0.0) == pytest.approx(bound, rel=1e-2)
    # measured for the Table 2 gains: 13.39 s (fixed by the gains, not typed in fismc)
    assert bound == pytest.approx(13.3855, abs=1e-3)


def test_sliding_bound_refuses_exponents_outside_lemma_1():
    with pytest.raises(ValueError, match="alpha2"):
        sliding_bound(4.0, 4.0, 1.1, 1.2)
    with pytest.raises(ValueError, match="C1"):
        sliding_bound(-1.0, 4.0, 0.8, 1.2)


def test_settling_bound_takes_the_worst_joint_of_per_joint_gains():
    gains = {**TABLE2[5], "C1": [4.0, 1.0], "C2": [4.0, 2.0], "Kp": [10.0, 5.0], "Kw": [0.05, 0.2]}
    s0 = [0.01, 0.03]
    b = settling_bound(gains, s0)
    joint1 = reaching_time(5.0, 0.2) * 0.03 ** (1 / 3) + sliding_bound(1.0, 2.0, 0.875, 1.125)
    joint0 = reaching_time(10.0, 0.05) * 0.01 ** (1 / 3) + sliding_bound(4.0, 4.0, 0.875, 1.125)
    assert b.total == pytest.approx(max(joint0, joint1), rel=1e-12)
    assert b.total == pytest.approx(b.reaching + b.sliding, rel=1e-12)


class _Response:
    def __init__(self, time, outputs, labels):
        self.time, self.outputs, self.output_labels = time, outputs, labels


def test_the_pd_surface_is_eq18_computed_from_the_run():
    t = np.linspace(0.0, 2.0, 2001)
    labels = ["theta[0]", "theta_d[0]", "dtheta[0]", "dtheta_d[0]"]
    outputs = np.vstack([t, 0 * t, 1.0 + 0 * t, 0 * t])  # theta_e = t, omega_e = 1
    s = _surface(_Response(t, outputs, labels), "pd", {"C1": [2.0], "C2": [3.0]})
    assert s[0] == pytest.approx(1.0 + 3.0 * t + t**2, abs=1e-9)  # 1 + C2 t + C1 t^2 / 2


def test_the_study_uses_the_bound_of_its_own_start_and_measures_each_controller():
    r = settling(scales=[1e-3, 2.0], horizon=10.0)
    assert isinstance(r, SettlingResult)
    assert [row["controller"] for row in r.rows] == ["fismc"] * 2 + ["pd"] * 2 + ["pid_smc"] * 2
    assert [row["initial_error"] for row in r.rows[:2]] == pytest.approx([1e-3 * 0.05, 2 * 0.05])
    from fismc.blocks import reference_block
    from fismc.manipulator import Manipulator, paper_arm

    ref = reference_block(Manipulator(paper_arm()), horizon=1.0)
    dtheta_d0 = ref.output(0.0, [], [])[6:12]
    assert r.bound == settling_bound(TABLE2[5], -dtheta_d0)
    # measured: the FISMC settles in 3.4 s at both scales, the PID-SMC in 5.8 and 7.2 s
    fismc, pid = r.times("fismc"), r.times("pid_smc")
    assert np.all(fismc <= r.bound.total) and np.all(fismc < pid)
    assert 3.0 < fismc[0] < 4.0 and pid[1] > pid[0]
    assert "stays bounded" in r.verdict()


def test_cli_writes_the_settling_study(tmp_path, capsys):
    out = tmp_path / "s"
    assert main(["study", "settling", "--points", "2", "--horizon", "6", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir() if p.suffix != ".json") == [
        "results.csv", "settling.png", "summary.md"]  # fmt: skip
    assert "T_max" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["study", "settling", "--scales", "1", "--out", str(tmp_path / "t")])
    assert "2 numbers > 0" in capsys.readouterr().err
