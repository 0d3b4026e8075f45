"""The sensitivity study: derivatives of Table 3 against runs done by hand, and the E_z scans."""

import dataclasses

import pytest

from fismc.analysis.sensitivity import SETTINGS, _metrics, sensitivity, write_sensitivity
from fismc.manipulator import Manipulator, paper_arm
from fismc.systems import case, simulate


def test_a_derivative_is_the_central_difference_of_two_runs_done_by_hand():
    r = sensitivity(5, horizon=10.0, settings=["wall", "lag"])
    low, high = SETTINGS["wall"][3]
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


def test_the_study_writes_its_tables_and_chart_and_refuses_unknown_settings(tmp_path):
    r = sensitivity(5, horizon=5.0, settings=["C_D", "dt"])
    assert set(r.ranking()) >= {"C_D", "dt"} and r.target == pytest.approx(0.0231)
    names = [p.name for p in write_sensitivity(r, tmp_path)]
    assert names == ["derivatives.csv", "tornado.png", "summary.md"]
    assert "reaches the paper's" in (tmp_path / "summary.md").read_text()
    with pytest.raises(ValueError, match="settings must be among"):
        sensitivity(5, horizon=1.0, settings=["viscosity"])
