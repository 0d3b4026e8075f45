"""Metrics of eq. (19) and the engineering figures on synthetic signals."""

import control as ct
import numpy as np
import pytest

from fismc.analysis import control_metrics, sample_indices, table3_metrics

T = np.arange(3001) * 0.1


def response(p_err, d_err=None, tau=None, observer=True):
    """A response with p = p_d + p_err and d_hat = d + d_err (shapes (3, N), (6, N))."""
    n = T.size
    rows = {"p": np.asarray(p_err) + 1.0, "p_d": np.ones((3, n))}
    if d_err is not None:
        rows["d_hat"] = np.asarray(d_err) + 0.5
        rows["d"] = np.full((6, n), 0.5)
    if observer:
        rows["z0"] = np.zeros((6, n))
    rows["tau"] = np.zeros((6, n)) if tau is None else tau
    labels = [f"{k}[{i}]" for k, v in rows.items() for i in range(len(v))]
    return ct.TimeResponseData(
        T, np.vstack(list(rows.values())), output_labels=labels, issiso=False
    )


def test_constant_errors_by_hand():
    p_err = np.outer([0.01, -0.02, 0.02], np.ones(T.size))
    row = table3_metrics(response(p_err, np.full((6, T.size), 0.1)))
    assert (row.E_x, row.E_y, row.E_z) == pytest.approx((0.01, 0.02, 0.02))
    assert row.E_t == pytest.approx(0.03)
    assert row.E_d == pytest.approx(np.sqrt(6 * 0.01))  # over all joints (conventions §2)


def test_only_the_first_3000_samples_count():
    p_err = np.zeros((3, T.size))
    p_err[0, -1] = 100.0  # t = 300 s is sample 3001: not in eq. (19)
    assert table3_metrics(response(p_err, np.zeros((6, T.size)))).E_x == 0.0


def test_sinusoidal_error_has_rms_amplitude_over_sqrt2():
    p_err = np.vstack([0.02 * np.sin(2 * np.pi * T / 10), np.zeros(T.size), np.zeros(T.size)])
    assert table3_metrics(response(p_err, np.zeros((6, T.size)))).E_x == pytest.approx(
        0.02 / np.sqrt(2), rel=1e-9
    )


def test_no_observer_means_no_e_d():
    row = table3_metrics(response(np.zeros((3, T.size)), observer=False))
    assert row.E_d is None


def test_a_response_too_short_is_rejected():
    short = response(np.zeros((3, T.size)), np.zeros((6, T.size)))
    with pytest.raises(ValueError, match="ends at t = 300"):
        table3_metrics(short, n=4000)


def test_torque_figures_by_hand():
    tau = np.zeros((6, T.size))
    tau[0] = 3.0
    tau[1] = np.where(np.arange(T.size) % 2 == 0, 1.0, -1.0)  # switches every sample
    cm = control_metrics(response(np.zeros((3, T.size)), tau=tau))
    assert cm.torque_rms[0] == pytest.approx(3.0) and cm.torque_peak[1] == 1.0
    assert cm.chattering[0] == 0.0
    assert cm.chattering[1] == pytest.approx(2.0 * 3000 / 300.0)


def test_settling_and_peak_of_a_decaying_error():
    p_err = np.vstack([0.1 * np.exp(-T / 5), np.zeros(T.size), np.zeros(T.size)])
    cm = control_metrics(response(p_err), band=0.01)
    assert cm.peak_error == pytest.approx(0.1) and cm.peak_error_time == 0.0
    assert cm.settling_time == pytest.approx(5 * np.log(10), abs=0.1)


def test_settling_time_is_the_first_time_after_which_a_signal_stays_inside():
    from fismc.analysis.metrics import settling_time

    t = np.arange(6.0) + 10.0
    assert settling_time(t, np.array([5, 3, 0.5, 2, 0.1, 0.1]), 1.0) == 14.0
    assert settling_time(t, np.array([5, 3, 0.5, 1.0, 0.1, 0.1]), 1.0) == 14.0  # on the band
    assert settling_time(t, np.zeros(6), 1.0) == 10.0
    assert np.isnan(settling_time(t, np.array([0, 0, 0, 0, 0, 2.0]), 1.0))


def test_control_metrics_of_a_run_that_starts_late_and_peaks_in_the_middle():
    t = np.linspace(5.0, 15.0, 1001)
    bump = 0.5 * np.exp(-((t - 8.0) ** 2))  # peaks at t = 8 s, 0.5 m; below 1 cm from ~10 s
    tau = np.vstack([np.sin(np.pi * t), 2.0 * t])  # chattering 20 N m / 10 s and 2 N m/s
    rows = np.vstack([bump, 0 * t, 0 * t, 0 * t, 0 * t, 0 * t, tau])
    labels = ["p[0]", "p[1]", "p[2]", "p_d[0]", "p_d[1]", "p_d[2]", "tau[0]", "tau[1]"]
    resp = ct.TimeResponseData(t, rows, output_labels=labels, issiso=False)
    cm = control_metrics(resp)  # the default band: 1 cm
    assert cm.band == 0.01
    assert (cm.peak_error, cm.peak_error_time) == (pytest.approx(0.5), pytest.approx(8.0))
    # |bump| < 0.01 once (t - 8)^2 > ln 50: t > 8 + 1.978 s, on the 0.01-s grid
    assert cm.settling_time == pytest.approx(8.0 + np.sqrt(np.log(50.0)), abs=0.011)
    assert cm.chattering == pytest.approx([20.0 / 10.0, 2.0], rel=2e-3)
    assert control_metrics(resp, band=0.6).settling_time == 5.0  # inside from the start
    assert control_metrics(resp, band=0.6).band == 0.6


def _short(times):
    t = np.asarray(times, dtype=float)
    rows = np.vstack([0.003 + 0 * t, 0 * t, 0 * t, 0 * t, 0 * t, 0 * t])
    labels = ["p[0]", "p[1]", "p[2]", "p_d[0]", "p_d[1]", "p_d[2]"]
    return ct.TimeResponseData(t, rows, output_labels=labels, issiso=False)


def test_eq19_edges_one_sample_period_none_and_a_late_start():
    one = table3_metrics(_short([0.0, 0.1]), observer=False)  # exactly one period: N = 1
    assert one.E_x == pytest.approx(0.003) and one.E_t == pytest.approx(0.003)
    with pytest.raises(ValueError, match="it spans 0.05 s; at least one sample period"):
        table3_metrics(_short([0.0, 0.05]), observer=False)
    with pytest.raises(ValueError, match="it spans no samples"):
        table3_metrics(_short([]), observer=False)
    with pytest.raises(ValueError, match="no sample at t = 0 s"):  # eq. (19) samples from t = 0
        table3_metrics(_short(np.arange(50, 151) * 0.1), observer=False)


def test_eq19_reads_only_its_signals_a_nan_elsewhere_is_not_its_business():
    resp = response(np.zeros((3, T.size)), np.zeros((6, T.size)))
    resp.outputs[resp.output_labels.index("tau[2]"), 7] = np.nan
    assert np.isnan(resp.outputs).sum() == 1
    assert table3_metrics(resp).E_t == 0.0


@pytest.mark.parametrize("label", ["p_d[2]", "d_hat[3]", "d[5]"])
def test_eq19_names_a_nan_in_any_signal_it_reads(label):
    resp = response(np.zeros((3, T.size)), np.zeros((6, T.size)))
    resp.outputs[resp.output_labels.index(label), 12] = np.nan  # t = 1.2 s
    with pytest.raises(ValueError, match=rf"{label.replace('[', '.').replace(']', '.')} is nan "
                                         r"at t = 1.2 s"):  # fmt: skip
        table3_metrics(resp)


def test_eq19_samples_at_the_period_it_is_given():
    p_err = np.zeros((3, T.size))
    p_err[0, 1::2] = 1.0  # an error at t = 0.1, 0.3, ...: none at multiples of 0.2 s
    resp = response(p_err, np.zeros((6, T.size)))
    assert table3_metrics(resp, period=0.2).E_x == 0.0
    assert table3_metrics(resp).E_x == pytest.approx(np.sqrt(0.5))


def test_a_short_late_response_says_how_long_it_spans():
    with pytest.raises(ValueError, match="it spans 0.05 s"):
        table3_metrics(_short([0.2, 0.25]), observer=False)


def test_without_an_observer_eq19_ignores_d_but_still_checks_p():
    resp = response(np.zeros((3, T.size)), np.zeros((6, T.size)))
    resp.outputs[resp.output_labels.index("d_hat[0]"), 3] = np.nan
    resp.outputs[resp.output_labels.index("d[1]"), 4] = np.nan
    assert table3_metrics(resp, observer=False).E_d is None
    resp.outputs[resp.output_labels.index("p[0]"), 5] = np.nan
    with pytest.raises(ValueError, match=r"p\[0\] is nan at t = 0.5 s"):
        table3_metrics(resp, observer=False)


def test_sample_indices_takes_the_papers_3000_samples_by_default():
    idx = sample_indices(np.arange(3001) * 0.1)  # 0 ... 300 s: t = 300 s is not one of them
    assert idx.size == 3000 and idx[-1] == 2999


def test_sample_indices_at_its_edges():
    exact = np.array([0.0, 0.1, 0.2])  # ends on the last sample wanted
    assert sample_indices(exact, n=3).tolist() == [0, 1, 2]
    with pytest.raises(ValueError, match=r"ends at t = 0.1 s, before 0.2 s"):
        sample_indices(np.array([0.0, 0.1]), n=3)
    with pytest.raises(ValueError, match=r"has no sample at t = 0.1 s"):
        sample_indices(np.array([0.0, 0.15, 0.2]), n=3)
    # within 1e-6 s of a sample time counts as that sample
    assert sample_indices(np.array([0.0, 0.1 + 5e-7, 0.2]), n=3).tolist() == [0, 1, 2]


def test_signal_rows_carry_no_labels_of_other_outputs():
    # python-control's NamedSignal kept all 102 labels on the rows of tau, so
    # control_metrics(...).torque_rms["d_tau[0]"] silently returned tau[0]'s RMS
    from fismc.analysis import signal
    from fismc.systems import case, simulate

    r = simulate(case(5, T=1.0))
    tau = signal(r, "tau")
    assert type(tau) is np.ndarray
    m = control_metrics(r)
    assert type(m.torque_rms) is np.ndarray
    row = r.output_labels.index("tau[2]")
    assert m.torque_rms[2] == pytest.approx(np.sqrt(np.mean(np.asarray(r.outputs)[row] ** 2)))
    with pytest.raises(IndexError):
        m.torque_rms["d_tau[0]"]
