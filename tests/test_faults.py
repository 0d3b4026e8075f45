"""Hostile input and faults, round two (issue 29): each probe, refused or reported by name."""

import math
import sys

import control as ct
import numpy as np
import pytest

from fismc.analysis import control_metrics
from fismc.analysis.reproduction import run_cases
from fismc.analysis.sampled_data import sampled_data
from fismc.cli import main
from fismc.systems import BatchError, SimulationError, case, simulate, simulate_batch

SIMULATE = sys.modules["fismc.systems.simulate"]


# --- horizons ------------------------------------------------------------------------------


def test_a_horizon_shorter_than_a_step_still_gives_its_two_samples():
    r = simulate(case(5, T=5), T=0.02)
    assert r.success and np.array_equal(r.time, [0.0, 0.02])


def test_a_sub_sample_simulate_from_the_command_line_writes_both_samples(tmp_path):
    out = tmp_path / "s.csv"
    assert main(["simulate", "--case", "5", "--horizon", "0.02", "--out", str(out)]) == 0
    rows = out.read_text().splitlines()
    assert len(rows) == 3 and rows[-1].startswith("2.0000")


def test_a_reproduction_shorter_than_one_metric_sample_is_refused_before_any_run(monkeypatch):
    monkeypatch.setattr("fismc.analysis.reproduction.case", lambda *a, **k: pytest.fail("ran"))
    with pytest.raises(
        ValueError,
        match=r"T must be at least one sample period of Table 3's "
        r"metrics \(0.1 s\), got 1e-09 s",
    ):
        run_cases([1], T=1e-9)


def test_reproduce_on_a_nanosecond_horizon_is_one_line_of_error(tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        main(["reproduce", "--horizon", "1e-9", "--out", str(tmp_path / "D")])
    err = capsys.readouterr().err
    assert info.value.code == 2 and "Traceback" not in err and "IndexError" not in err
    assert "at least one sample period" in err and not (tmp_path / "D").exists()


# --- ivp: divergence and stalls -------------------------------------------------------------


def test_ivp_stops_a_diverging_state_at_the_bound_like_rk4():
    unstable = ct.nlsys(lambda t, x, u, p: x, None, states=1, outputs=1, inputs=0)
    with pytest.raises(SimulationError, match=r"diverged at t = 4.605\d s: state x\[0\]") as e:
        simulate(unstable, 10.0, x0=[1.0], bound=100.0, method="ivp")
    # x = e^t meets the bound at ln 100 = 4.6052 s, located on solve_ivp's dense output
    # (rtol 1e-6: the crossing is located to about 1e-6 s)
    assert e.value.time == pytest.approx(math.log(100.0), abs=1e-5)
    assert e.value.signal == "x[0]" and e.value.response.time[-1] <= e.value.time


def test_ivp_on_a_chattering_stiff_loop_stops_with_a_message_instead_of_grinding(monkeypatch):
    monkeypatch.setattr(SIMULATE, "IVP_MAX_STEPS", 10**5)
    with pytest.raises(
        SimulationError,
        match=r"stalled at t = .* solve_ivp's steps fell to "
        r".*IVP_MAX_STEPS.*method='rk4'",
    ) as e:
        simulate(case(5, T=5), method="ivp", params={"delta": -0.999})
    assert e.value.time < 5.0 and e.value.response.time.size >= 1


def test_a_nan_in_x0_is_named_at_the_start_not_blamed_on_a_state_later():
    c = case(5, T=2)
    x0 = np.array(c.x0, dtype=float)
    x0[3] = np.nan
    label = c.system.state_labels[3]
    with pytest.raises(ValueError, match=rf"x0\[3\] \(state {re_escape(label)}\) = nan"):
        simulate(c, x0=x0)


def re_escape(text):
    import re

    return re.escape(text)


# --- metrics --------------------------------------------------------------------------------


def test_control_metrics_label_each_torque_array_with_its_own_signals():
    r = simulate(case(5, T=2.0))
    m = control_metrics(r)
    taus = [lbl for lbl in r.output_labels if lbl.startswith("tau[")]
    assert m.labels == tuple(taus)
    rows = [r.output_labels.index(lbl) for lbl in taus]
    rms = np.sqrt(np.mean(r.outputs[rows] ** 2, axis=1))  # computed here, by index
    for i, lbl in enumerate(taus):
        assert m[lbl]["rms"] == pytest.approx(rms[i], rel=1e-15)
    with pytest.raises(KeyError, match=r"'d_tau\[0\]' is not a torque signal.*tau\[0\]"):
        m["d_tau[0]"]


def test_control_metrics_of_a_one_sample_response_is_refused_by_name():
    r = simulate(case(5, T=2.0))
    one = ct.TimeResponseData(r.time[:1], r.outputs[:, :1], output_labels=r.output_labels,
                              issiso=False)  # fmt: skip
    with pytest.raises(
        ValueError, match="control_metrics needs a response of at least 2 samples, got 1"
    ):
        control_metrics(one)


# --- batches --------------------------------------------------------------------------------


def test_a_batch_too_large_for_memory_is_refused_before_its_first_run(monkeypatch):
    monkeypatch.setattr("fismc.systems.batch._simulate_fused", lambda *a, **k: pytest.fail())
    with pytest.raises(
        ValueError,
        match=r"the 100000 responses of .* GiB; the limit is 4 GiB"
        r".*fewer runs per batch",
    ):
        simulate_batch(case(5), params=[{}] * 100000)


def test_a_batch_whose_run_fails_keeps_the_runs_that_finished(monkeypatch):
    from fismc.systems import batch

    real = batch._simulate_fused

    def fails_third(*args, **kwargs):
        if args[6] is params[2]:  # the run's params
            raise MemoryError("no room")
        return real(*args, **kwargs)

    params = [{"delta": 0.01 * k} for k in range(5)]
    monkeypatch.setattr(batch, "_simulate_fused", fails_third)
    with pytest.raises(BatchError, match=r"run 2 of 5 failed: MemoryError: no room") as e:
        simulate_batch(case(5, T=1.0), params=params, workers=1)
    kept = e.value.responses
    assert e.value.run == 2 and kept[2] is None and kept[0] is not None and kept[1] is not None
    alone = simulate(case(5, T=1.0), params=params[1])
    np.testing.assert_array_equal(kept[1].outputs, alone.outputs)


# --- studies --------------------------------------------------------------------------------


def test_a_sample_period_longer_than_the_run_is_refused_before_any_run():
    with pytest.raises(ValueError, match=r"periods must be at most horizon - settle = 40 s"):
        sampled_data(periods=[500.0], horizon=60.0, settle=20.0)
