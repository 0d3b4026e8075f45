"""The sensitivity study (derivatives against runs done by hand, the model's own values,
the paper's horizon) and the identification (a fit that recovers what was put in)."""

import dataclasses

import numpy as np
import pytest

from fismc.analysis import table3_metrics
from fismc.analysis.identification import CASES, KEYS, _fit, _runs, identify
from fismc.analysis.sensitivity import SETTINGS, _metrics, sensitivity, write_sensitivity
from fismc.blocks import circle_path, reference_block
from fismc.cli import main
from fismc.manipulator import Manipulator, paper_arm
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
    from fismc.analysis.identification import _table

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

    module, found = sys.modules["fismc.analysis.sensitivity"], sys.modules[identify.__module__]
    monkeypatch.setattr(module, "SETTINGS", {"lag": SETTINGS["lag"], "dt": SETTINGS["dt"]})
    monkeypatch.setattr(found, "identify", lambda horizon, progress, **where: identify(
        horizon, velocities=(0.0,), candidates=("offset",), progress=progress,
        **where))  # fmt: skip
    out = tmp_path / "s"
    assert main(["study", "sensitivity", "--horizon", "3", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "not the paper's 300 s" in text and "best fit of the paper's table: offset" in text
    assert "derivatives.csv, tornado.png, identification.csv, summary.md" in text
