"""End to end: ``fismc reproduce --cases 1,5`` into a temporary folder, and the claims."""

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from fismc.analysis.lyapunov import lyapunov_summary, lyapunov_trace, v1_fismc
from fismc.cli import main
from fismc.reproduction.claims import claims
from fismc.reproduction.runs import case_run

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_v1_of_hand_set_sliding_variable_and_w():
    s = np.array([[0.5, -1.0], [2.0, 0.0]])  # two joints, two samples
    w = np.array([[0.1, 0.0], [-0.2, 1.0]])
    expected = [
        0.5 * (0.01 + 0.04) + 0.75 * 0.1 * (0.5 ** (4 / 3) + 2 ** (4 / 3)),
        0.5 * 1.0 + 0.75 * 0.1 * 1.0,
    ]
    np.testing.assert_allclose(v1_fismc(s, w, [0.1, 0.1]), expected)


@pytest.mark.slow
def test_v1_of_case_5_decays_after_the_observer_converges(case_response):
    trace = lyapunov_trace(case_response(5), "fismc", Kw=np.full(6, 0.05))
    summary = lyapunov_summary(trace, threshold=1e-3)
    after = trace.time >= summary.T1
    assert np.isfinite(summary.T1) and summary.T1 < 60.0
    assert np.all(trace.V[after] <= summary.V_T1)
    assert trace.V[-1] <= summary.V_T1 / 10


@pytest.mark.slow
def test_reproduce_cases_1_and_5_end_to_end(tmp_path, capsys):
    assert main(["reproduce", "--cases", "1,5", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert "| 1 |" in printed and "| 5 |" in printed
    rows = list(csv.DictReader((tmp_path / "table3.csv").open()))
    assert [r["case"] for r in rows] == ["1", "5"]
    assert float(rows[1]["paper_E_t"]) == 0.0270 and float(rows[1]["E_t"]) > 0
    data = json.loads((tmp_path / "table3.json").read_text())
    assert data[0]["paper_E_d"] == 0.0079 and data[0]["E_d"] > 0
    assert "| case |" in (tmp_path / "table3.md").read_text()
    figures = sorted((tmp_path / "figures").glob("*.png"))
    assert len(figures) == 14  # 13 of Figs. 3-19 need only cases 1 and 5, plus Lyapunov
    for fig in figures:
        data = fig.read_bytes()
        assert data.startswith(PNG_MAGIC) and len(data) > 10_000
    report = (tmp_path / "report.md").read_text()
    for claim in claims({}):  # every claim has a row, checked or not
        assert claim.quote in report
    html = (tmp_path / "report.html").read_text()
    assert html.count("data:image/png;base64,") == 14


@pytest.fixture(scope="module")
def all_runs(case_response):
    return {n: case_run(n, case_response(n)) for n in (1, 2, 3, 4, 5)}


#: Our verdicts (direction, size) on the five 300-s cases at the default solver, from
#: their own starts only (no round-off runs); the numbers behind them are in
#: docs/reproduction.md's claims table.
OUR_VERDICTS = {
    "band_1_2": ("holds", "holds"),  # 0.007 / 0.075 mm in the final phase: inside the band
    "chatter_2_1": ("holds", "does not hold"),  # chatter ratio 20 from 60 s
    "estimation_at_jumps_1": ("holds", "holds"),  # 0.031 after the jumps, 1.5 % elsewhere
    "torque_at_jumps_1": ("holds", "holds"),  # torque rates 4.2x after the jumps
    "no_difference_1_2": ("not stated", "does not hold"),  # 3.5, 3.2, 6.5, 4.6 per axis
    "small_ed_1": ("holds", "holds"),  # 7.9 % of the RMS of d; 0.0081 vs 0.0079
    "faster_5": ("holds", "not stated"),  # (0, 3.4, 3.0) s vs >= 4.7 s
    "band_3_5": ("holds", "holds"),  # <= 0.51 mm
    "smoother_5": ("holds", "does not hold"),  # 1.84x and 1.94x smoother, not 2x
    "lower_et_5": ("holds", "does not hold"),  # lower by 14 and 10 mm, not 3
    # 0.0665, 0.0666, 0.0663 from these starts; a tie with the round-off runs
    "ed_3_largest": ("does not hold", "does not hold"),
    "ed_3_largest_final": ("does not hold", "not stated"),  # ratio 0.98
    "summary_tracking": ("holds", "not stated"),  # E_t 0.0031 below 0.0172, 0.0130
    "summary_rejection": ("holds", "not stated"),  # final RMS 0.020 below 0.346, 0.153 mm
    "summary": ("holds", "not stated"),  # both parts hold
    "ours_band": ("does not hold", "not stated"),  # case 2: 20 mm while set A acts
}


@pytest.mark.slow
def test_claims_on_our_five_cases(all_runs):
    found = {c.key: (c.direction, c.size) for c in claims(all_runs)}
    assert found == OUR_VERDICTS


def test_cli_reports_bad_values_without_a_traceback(capsys):
    with pytest.raises(SystemExit) as info:
        main(["simulate", "--case", "1", "--dt", "1e-300", "--horizon", "1"])
    assert info.value.code == 2
    assert "fismc: error: T = 1 s at dt = 1e-300 s is 1e+300 steps" in capsys.readouterr().err
    with pytest.raises(SystemExit) as info:
        main(["reproduce", "--cases", "1,5,1"])
    assert info.value.code == 2
    assert "cases must each be named once, got '1,5,1'" in capsys.readouterr().err


def test_claims_on_a_run_before_any_disturbance_say_not_checked():
    from fismc.reproduction.runs import run_case

    runs = {1: run_case(1, T=30.0)}  # set A starts at 50 s: d = 0 throughout
    found = {c.key: c for c in claims(runs)}
    assert found["small_ed_1"].direction == "not checked"
    assert "d = 0" in found["small_ed_1"].ours
    assert found["lower_et_5"].direction == "not checked"
    assert found["band_1_2"].ours == "needs cases 1, 2"


def test_reproduce_studies_give_the_report_a_section_each(tmp_path, monkeypatch):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from fismc.studies import runner as studies

    seen = {}

    def fake_studies(out_dir, jobs=1, progress=None, runs=200):
        folder = Path(out_dir) / "studies" / "settling"
        folder.mkdir(parents=True)
        fig, ax = plt.subplots()
        ax.plot([0, 1], [1, 0])
        fig.savefig(folder / "settling.png")
        plt.close(fig)
        (folder / "summary.md").write_text("# Fixed-time settling\n")
        seen["out_dir"] = Path(out_dir)
        return [studies.StudySection("Fixed-time settling", "T_max = 16.34 s.",
                                     folder / "settling.png", folder / "summary.md")]  # fmt: skip

    monkeypatch.setattr(studies, "run_studies", fake_studies)
    out = tmp_path / "out"
    assert (
        main(["reproduce", "--cases", "5", "--horizon", "2", "--studies", "--out", str(out)]) == 0
    )
    assert seen["out_dir"] != out  # written into the partial folder, renamed at the end
    report = (out / "report.md").read_text()
    assert "## Robustness studies beyond the paper" in report
    assert "### Fixed-time settling\n\nT_max = 16.34 s." in report
    assert "![Fixed-time settling](studies/settling/settling.png)" in report
    assert "Details: studies/settling/summary.md." in report
    assert (out / "studies" / "settling" / "summary.md").exists()
    figures = len(list((out / "figures").glob("*.png")))
    assert (out / "report.html").read_text().count("data:image/png;base64,") == figures + 1


def test_figures_are_drawn_as_their_cases_come_in(tmp_path):
    """A figure is drawn once all of its requested cases are in, the Lyapunov figure once
    every case is, in the order of FIGURES whatever the order they came in."""
    from fismc.reproduction.figures import LYAPUNOV, FigureWriter, paper_figures
    from fismc.reproduction.runs import run_cases

    seen = []
    with FigureWriter(tmp_path / "live", [1, 3]) as writer:

        def arrived(run):
            seen.append(run.number)
            writer.add(run.number, run.response, run.trace, run.summary)
            drawn = {p.stem for p in (tmp_path / "live").glob("*.png")}
            if run.number == 1:  # figures of case 1 alone are out; those that need 3 not yet
                assert "fig07_d1-d3_case1" in drawn and "fig04_x_error_cases1-2" in drawn
                assert not {"fig11_x_error_cases3-5", "fig14_d1-d3_case3", LYAPUNOV} & drawn

        runs = run_cases([1, 3], T=2.0, show_progress=False, on_done=arrived)
        live = writer.finish()
    assert seen == [1, 3] and list(runs) == [1, 3]
    with pytest.raises(ValueError, match=r"one of the cases \[1, 3\], got 2"):
        writer.add(2, runs[1].response)
    with pytest.raises(ValueError, match="case 3 has already come in"):
        writer.add(3, runs[3].response)
    names = [p.name for p in live]
    assert names[-1] == f"{LYAPUNOV}.png" and len(names) == 14
    # in two processes and all at once: the same files in the same order
    responses = {n: r.response for n, r in runs.items()}
    traces = {n: r.trace for n, r in runs.items() if r.trace is not None}
    summaries = {n: r.summary for n, r in runs.items() if r.summary is not None}
    pooled = paper_figures(responses, tmp_path / "pool", traces=traces, summaries=summaries,
                           jobs=2)  # fmt: skip
    assert [p.name for p in pooled] == names
