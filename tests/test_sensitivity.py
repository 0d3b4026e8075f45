"""The sensitivity study (derivatives against runs done by hand, the model's own values,
the paper's horizon) and the identification (a fit that recovers what was put in)."""

import dataclasses

import numpy as np
import pytest

from fismc.analysis import table3_metrics
from fismc.blocks import circle_path, reference_block
from fismc.cli import main
from fismc.manipulator import Manipulator, paper_arm
from fismc.studies.identification import CASES, KEYS, _fit, _runs, identify
from fismc.studies.sensitivity import SETTINGS, _metrics, sensitivity, write_sensitivity
from fismc.systems import SolverOptions, case, simulate


def test_a_derivative_is_the_central_difference_of_two_runs_done_by_hand():
    r = sensitivity(5, horizon=10.0, settings=["wall", "lag"])
    low, high = SETTINGS["wall"].step_values
    runs = [
        _metrics(
            simulate(case(5, arm=Manipulator(dataclasses.replace(paper_arm(), wall=w)), T=10.0))
        )  # fmt: skip
        for w in (low, high)
    ]
    expected = (runs[1]["E_z"] - runs[0]["E_z"]) / (high - low)
    assert r.derivatives["wall"]["E_z"] == pytest.approx(expected, rel=1e-12)
    assert r.derivatives["wall"]["E_z"] != 0  # the arm's numbers reach the compiled loop
    # the target's lag: a horizontal circle, so z does not care, x and y do
    assert r.derivatives["lag"]["E_z"] == 0 and r.derivatives["lag"]["E_x"] > 0


def test_every_setting_is_read_from_the_model_and_labelled_as_the_paper_gives_it():
    arm = paper_arm()
    assert SETTINGS["C_D"].ours == arm.C_D == 1.05 and SETTINGS["C_M"].ours == arm.C_M == 0.8
    assert SETTINGS["radius"].ours == arm.radius and SETTINGS["wall"].ours == arm.wall
    assert SETTINGS["dt"].ours == SolverOptions().dt and SETTINGS["initial_velocity"].ours == 0
    published = {n for n, s in SETTINGS.items() if s.published}
    assert published == {"C_D", "C_M"}  # Sec. 4 gives them; the rest it does not
    for name, s in SETTINGS.items():  # the difference straddles the model's value
        low, high = s.step_values
        assert low <= s.ours <= high and low < high, name
    assert max(SETTINGS["initial_velocity"].scan) >= 1.0


def test_a_shorter_horizon_says_it_is_compared_with_the_papers_300_s(tmp_path):
    r = sensitivity(5, horizon=5.0, settings=["C_D", "dt"])
    assert set(r.ranking()) >= {"C_D", "dt"} and r.target == pytest.approx(0.0231)
    assert not r.comparable and "not the paper's 300 s" in r.caveat()
    names = [p.name for p in write_sensitivity(r, tmp_path)]
    assert names == ["derivatives.csv", "tornado.png", "summary.md"]
    summary = (tmp_path / "summary.md").read_text()
    assert "reaches the paper's" in summary and "not the paper's 300 s" in summary
    assert "| C_D (1) | 1.05 | Sec. 4 |" in summary and "| dt (s) | 0.05 | no |" in summary
    with pytest.raises(ValueError, match="settings must be among"):
        sensitivity(5, horizon=1.0, settings=["viscosity"])


@pytest.fixture(scope="module")
def short_runs():
    reference = reference_block(Manipulator(paper_arm()), horizon=10.0)
    runs = _runs(10.0, (0.0, 0.5), False, reference, None)
    return {(v, False): cases for v, cases in runs.items()}


def test_the_model_as_specified_gives_table_3_of_its_own_runs(short_runs):
    """The identification's table, from p and the circle, against eq. (19) of
    `table3_metrics` on plain runs of each case."""
    path = circle_path()
    own = np.array([[getattr(table3_metrics(simulate(case(n, T=10.0))), k) for k in KEYS]
                    for n in CASES])  # fmt: skip
    fit = _fit((), short_runs, own, path)
    np.testing.assert_allclose(fit.table, own, rtol=1e-12)
    assert fit.rms < 1e-12 and fit.values["velocity"] == 0.0


def test_the_fit_recovers_an_offset_and_a_velocity_put_into_the_target(short_runs):
    path = circle_path()
    offset = np.array([0.012, -0.004, 0.02])
    from fismc.studies.identification import _table

    target = _table(short_runs[(0.5, False)], path, offset, 0.0)
    fit = _fit(("velocity", "offset"), short_runs, target, path)
    assert fit.values["velocity"] == 0.5
    np.testing.assert_allclose(fit.values["offset"], offset, atol=1e-6)
    assert fit.rms < 1e-6
    alone = _fit(("offset",), short_runs, target, path)  # without the velocity: worse
    assert alone.rms > 10 * fit.rms and alone.values["velocity"] == 0.0


def test_identify_ranks_every_candidate_and_refuses_bad_input(tmp_path):
    r = identify(horizon=5.0, velocities=(0.0, 0.5), candidates=("velocity", "lag"))
    assert [f.rms for f in r.fits] == sorted(f.rms for f in r.fits)
    assert {f.name for f in r.fits} == {"as specified", "velocity", "lag", "velocity + lag"}
    assert r.fit(("velocity", "lag")).rms <= min(r.fit(("velocity",)).rms, r.fit(("lag",)).rms)
    with pytest.raises(ValueError, match="candidates must be among"):
        identify(horizon=5.0, candidates=("viscosity",))
    with pytest.raises(ValueError, match="velocities must be finite values >= 0"):
        identify(horizon=5.0, velocities=(-1.0,))
    result = sensitivity(5, horizon=5.0, settings=["lag"])
    paths = write_sensitivity(result, tmp_path, r)
    assert [p.name for p in paths] == ["derivatives.csv", "tornado.png", "identification.csv",
                                       "summary.md"]  # fmt: skip
    summary = (tmp_path / "summary.md").read_text()
    assert "Which settings reproduce the paper's table?" in summary
    assert "defaults stay as the conventions specify them" in summary


def test_cli_study_sensitivity_lists_what_it_wrote(tmp_path, capsys, monkeypatch):
    import sys

    module, found = sys.modules["fismc.studies.sensitivity"], sys.modules[identify.__module__]
    monkeypatch.setattr(module, "SETTINGS", {"lag": SETTINGS["lag"], "dt": SETTINGS["dt"]})
    monkeypatch.setattr(found, "identify", lambda horizon, progress, **where: identify(
        horizon, velocities=(0.0,), candidates=("offset",), progress=progress,
        **where))  # fmt: skip
    out = tmp_path / "s"
    assert main(["study", "sensitivity", "--horizon", "3", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "not the paper's 300 s" in text and "the data support offset" in text
    assert "derivatives.csv, tornado.png, identification.csv, summary.md" in text


# --- model selection: each setting must earn its place -------------------------------------


def _planted(offset, lag, noise=0.0, seed=0, horizon=10.0):
    """E_x ... E_t of cases 1-5 from plain runs, the measured point moved by ``offset``
    and the target taken ``lag`` s late, worked out here from the circle's formula
    (r = 10 m about (0.72, 0, 1) m at pi/160 rad/s); ``noise`` a relative error per cell."""
    rows = []
    for n in CASES:
        r = simulate(case(n, T=horizon))
        keep = np.isclose(np.mod(r.time + 1e-9, 0.1), 0.0, atol=1e-6)
        t = r.time[keep][: int(round(horizon / 0.1))]  # eq. (19): t = 0, 0.1, ...
        p = r.outputs[[r.output_labels.index(f"p[{i}]") for i in range(3)]][:, keep][:, : t.size]
        w = np.pi / 160 * (t - lag)
        target = np.vstack((0.72 + 10 * np.cos(w), 10 * np.sin(w), np.ones_like(w)))
        E = np.sqrt(np.mean((p + np.reshape(offset, (3, 1)) - target) ** 2, axis=1))
        rows.append([*E, np.linalg.norm(E)])
    table = np.array(rows)
    rng = np.random.default_rng(seed)
    return table * np.exp(noise * rng.standard_normal(table.shape))


def test_a_planted_offset_and_lag_are_recovered_with_the_lags_sign():
    offset, lag = np.array([0.008, -0.005, 0.015]), 0.4
    r = identify(horizon=10.0, velocities=(0.0,), candidates=("offset", "lag"),
                 paper=_planted(offset, lag))  # fmt: skip
    assert r.chosen.name == "offset + lag"
    np.testing.assert_allclose(r.chosen.values["offset"], offset, atol=1e-6)
    assert r.chosen.values["lag"] == pytest.approx(lag, abs=1e-5)  # p_d(t - L), not t + L
    assert [t.big for t in r.steps][:2] in (["offset", "offset + lag"], ["lag", "offset + lag"])
    for name, value in zip(("offset[0]", "offset[1]", "offset[2]", "lag"), [*offset, lag],
                           strict=True):  # fmt: skip
        low, high = r.chosen.intervals[name]
        assert low <= value <= high and high - low < 1e-3, name


def test_a_lag_that_is_not_there_is_not_reported():
    """An offset planted with 2 % noise per cell: adding a lag lowers the RSS a little
    (it always can), but the F-test does not support it, and the chosen model is the
    offset alone, whose intervals hold the planted values."""
    offset = np.array([0.012, 0.006, 0.022])
    r = identify(horizon=10.0, velocities=(0.0,), candidates=("offset", "lag"),
                 paper=_planted(offset, 0.0, noise=0.02, seed=3))  # fmt: skip
    assert r.fit(("offset", "lag")).rss <= r.fit(("offset",)).rss
    assert r.chosen.name == "offset"
    (lag_test,) = [t for t in r.tests(r.fit(("offset", "lag"))) if t.small == "offset"]
    assert not lag_test.supported and lag_test.df1 == 1 and lag_test.df2 == 11
    assert r.steps[-1].big == "offset + lag" and not r.steps[-1].supported
    for i in range(3):
        low, high = r.chosen.intervals[f"offset[{i}]"]
        assert low <= offset[i] <= high


def test_the_f_test_is_the_nested_models_and_its_p_value_is_fishers():
    from scipy import stats

    from fismc.studies.selection import Fit, f_test

    def fit(settings, rss):
        residual = np.zeros((5, 4))
        residual[:, :3] = np.sqrt(rss / 15)
        residual[:, 3] = 9.0  # E_t is not fitted: it must not count
        return Fit(settings, {}, residual, residual)

    t = f_test(fit(("offset",), 0.0475**2 * 15), fit(("offset", "lag"), 0.0460**2 * 15))
    F = (0.0475**2 - 0.0460**2) * 15 / (0.0460**2 * 15 / 11)
    assert (t.df1, t.df2) == (1, 11) and t.F == pytest.approx(F, rel=1e-12)
    assert t.p == pytest.approx(1 - stats.f.cdf(F, 1, 11), rel=1e-9) and not t.supported
    assert f_test(fit((), 1.0), fit(("lag",), 2.0)).F == 0.0  # no better: F = 0, p = 1
    with pytest.raises(ValueError, match="does not extend"):
        f_test(fit(("lag",), 1.0), fit(("offset",), 1.0))
