"""The fixed-time settling study: the bound from the gains, checked by plain time integration."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fismc.analysis.growth import growth
from fismc.blocks import TABLE2
from fismc.cli import main
from fismc.studies.fixed_time import _sliding_time, reaching_time, settling_bound, sliding_bound
from fismc.studies.settling import VELOCITY_UNIT, SettlingResult, _surface, settling
from fismc.systems import CONTROLLERS, CaseSpec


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


def test_the_study_starts_with_velocity_errors_and_bounds_each_start_by_its_own_s0():
    r = settling(scales=[1e-3, 2.0], horizon=10.0)
    assert isinstance(r, SettlingResult)
    assert [row["controller"] for row in r.rows] == ["fismc"] * 2 + ["pd"] * 2 + ["pid_smc"] * 2
    assert [row["initial_error"] for row in r.rows[:2]] == pytest.approx([1e-3 * 0.05, 2 * 0.05])
    # omega_e(0) = k V_0 (1, -1, ...): s(0) spans the scales, the reaching bound with it
    assert [row["s0"] for row in r.rows[:2]] == pytest.approx([1e-3 * VELOCITY_UNIT,
                                                              2 * VELOCITY_UNIT])  # fmt: skip
    for row in r.rows[:2]:
        own = settling_bound(TABLE2[5], row["s0"] * np.resize([1.0, -1.0], 6))
        assert row["T_max"] == pytest.approx(own.total, rel=1e-12)
        assert row["reach_bound"] == pytest.approx(own.reaching, rel=1e-12)
    assert r.rows[1]["reach_bound"] == pytest.approx(r.rows[0]["reach_bound"] * 2000 ** (1 / 3))
    assert r.bound.total == r.rows[1]["T_max"]
    fismc, pid = r.times("fismc"), r.times("pid_smc")
    assert np.all(fismc <= [row["T_max"] for row in r.rows[:2]]) and np.all(fismc < pid)
    assert np.all(r.times("fismc", "layer_time") <= [row["reach_bound"] for row in r.rows[:2]])
    assert 3.0 < fismc[0] < 4.0 and pid[1] > pid[0]
    assert "below it at every start" in r.verdict() and "cannot show" in r.verdict()


@pytest.mark.slow
def test_the_verdict_calls_a_linear_controller_asymptotic():
    """DO-PD with neither disturbance nor uncertainty: a linear error dynamics (a double
    pole at -2/s) reaches the band in a time that grows as the log of the start; the
    bounded law and the power are rejected."""
    spec = CaseSpec(3, CONTROLLERS["pd"], lambda t: np.zeros(6), 0.0, observer=False)
    r = settling(horizon=20.0, controllers={"linear PD": spec})
    g = r.growths("linear PD")["settling"]
    assert g.kind == "asymptotic" and not g.fit("log").rejected
    assert g.fit("power").rejected and g.fit("saturating").rejected
    assert "linear PD" in r.verdict() and "only the log law fits (asymptotic)" in r.verdict()


READ = 0.1  # the times are read off samples every 0.1 s


def _read(times):
    return np.round(np.asarray(times) / READ) * READ


@pytest.mark.parametrize(
    ("law", "scales", "kind"),
    [  # a law bounded at 13.3 s that levels off within the runs: not finite-time
     (lambda k: 3.3 + 10 * (1 - np.exp(-k / 10)), np.logspace(-3, 1, 9), "fixed-time"),
     (lambda k: 3.3 + 10 * (1 - np.exp(-k / 10)), np.logspace(-3, 3, 13), "fixed-time"),
     (lambda k: 1.0 + 3.0 * k ** (1 / 3), np.logspace(-3, 1, 9), "finite-time"),  # eq. (14)
     (lambda k: 1.0 + 3.0 * k ** (1 / 3), np.logspace(-3, 3, 13), "finite-time"),
     (lambda k: 2.0 * np.log(k / 1e-4), np.logspace(-3, 1, 9), "asymptotic"),  # exponential
     (lambda k: 2.0 * np.log(k / 1e-4), np.logspace(-3, 3, 13), "asymptotic"),
     # a rise of a few steps of 0.1 s: a bounded law and a power both fit
     (lambda k: 3.3 + 0.6 * (1 - np.exp(-k / 3)), np.logspace(-3, 1, 9),
      "consistent with both"),
     # three starts above the floor: too few to fit a three-number law
     (lambda k: np.where(k < 1, 3.0, 3.0 + np.log(k + 1)), np.logspace(-3, 1, 9),
      "undetermined")],
)  # fmt: skip
def test_the_classifier_names_a_kind_only_where_the_others_are_rejected(law, scales, kind):
    g = growth(scales, _read(law(scales)), READ)
    assert g.kind == kind, g.reason
    if kind in ("fixed-time", "finite-time", "asymptotic"):
        alive = {f.name for f in g.fits if not f.rejected}
        assert alive == {{"fixed-time": "saturating", "finite-time": "power",
                          "asymptotic": "log"}[kind]}  # fmt: skip


def test_a_run_that_never_settles_has_no_law_and_a_fit_recovers_its_law():
    k = np.logspace(-3, 1, 9)
    assert growth(k, np.r_[np.full(8, 1.0), np.nan]).kind == "none"
    # unread times of eq. (14)'s law: the power's exponent and scale come back
    g = growth(k, 1.0 + 3.0 * k ** (1 / 3), 1e-6)
    a, b, q = g.fit("power").values
    assert (a, b, q) == pytest.approx((1.0, 3.0, 1 / 3), rel=0.02)


def test_each_phase_is_timed_and_bounded_on_its_own():
    """The sliding phase is the settling time less the reaching time, bounded by Lemma
    1's T_s; on the FISMC's runs the reaching phase is too short to classify."""
    r = settling(scales=[1e-3, 1e-2, 0.1, 1.0, 3.0, 10.0], horizon=15.0,
                 controllers={"fismc": 5})  # fmt: skip
    T_s = sliding_bound(*(TABLE2[5][n] for n in ("C1", "C2", "alpha2", "varpi2")))
    for row in r.rows:
        assert row["sliding_time"] == pytest.approx(row["settle_time"] - row["layer_time"])
        assert row["slide_bound"] == pytest.approx(T_s) and row["sliding_time"] <= T_s
    assert r.growths("fismc")["reaching"].kind == "undetermined"
    assert "reaching phase" in r.verdict() and "sliding phase" in r.verdict()
    assert "Lemma 1's T_s = 13.39 s" in r.verdict()


def test_cli_writes_the_settling_study(tmp_path, capsys):
    out = tmp_path / "s"
    assert main(["study", "settling", "--points", "2", "--horizon", "6", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir() if p.suffix != ".json") == [
        "results.csv", "settling.png", "summary.md"]  # fmt: skip
    out_text = capsys.readouterr().out
    assert "T_max" in out_text and "results.csv, settling.png, summary.md" in out_text
    with pytest.raises(SystemExit):
        main(["study", "settling", "--scales", "1", "--out", str(tmp_path / "t")])
    assert "2 numbers > 0" in capsys.readouterr().err
