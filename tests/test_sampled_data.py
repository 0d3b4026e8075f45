"""Digital control: the sensor block, the sampled cases, and the sampled-data study."""

import numpy as np
import pytest

from fismc.analysis import table3_metrics
from fismc.analysis.metrics import signal
from fismc.blocks import fismc_block, sensor_block
from fismc.blocks.declaration import feedthrough
from fismc.cli import main
from fismc.manipulator import Manipulator, paper_arm
from fismc.studies.sampled_data import SampledDataResult, sampled_data, write_sampled_data
from fismc.systems import case, digital_case, discretize, simulate


def test_sensor_noise_has_the_asked_deviation_per_signal_and_repeats_with_its_seed():
    blk = sensor_block(2, 0.01, horizon=100.0, sigma_theta=1e-3, sigma_dtheta=5e-2, seed=4)
    u = np.array([0.1, -0.2, 0.3, 0.4])
    samples = np.array([blk.output(k * 0.01, [], u) for k in range(10001)]) - u
    assert samples[:, :2].std() == pytest.approx(1e-3, rel=0.03)  # 20,000 draws: 1 % error
    assert samples[:, 2:].std() == pytest.approx(5e-2, rel=0.03)
    assert abs(samples.mean(axis=0)).max() < 3e-3
    again = sensor_block(2, 0.01, horizon=100.0, sigma_theta=1e-3, sigma_dtheta=5e-2, seed=4)
    assert np.array_equal(again.output(0.37, [], u), blk.output(0.37, [], u))
    assert not np.array_equal(sensor_block(2, 0.01, 100.0, 1e-3, seed=5).output(0.37, [], u),
                              blk.output(0.37, [], u))  # fmt: skip
    assert blk.output(0.5, [], u, params={"sigma_theta": 0.0, "sigma_dtheta": 0.0}).tolist() == (
        u.tolist()
    )


def test_sensor_refuses_bad_settings_and_reads_past_its_horizon():
    with pytest.raises(ValueError, match=r"sigma_theta must be >= 0, got \[-1.\]"):
        sensor_block(2, 0.01, 1.0, sigma_theta=-1.0)
    with pytest.raises(ValueError, match="sigma_dtheta must be a number"):
        sensor_block(2, 0.01, 1.0, sigma_dtheta="loud")
    # a run-time value goes through the same rule, as for every fismc block
    c = digital_case(3, 0.05, sigma_theta=1e-4, T=1.0)
    with pytest.raises(ValueError, match=r"sigma_theta must be >= 0, got \[-0.1\]"):
        simulate(c, dt=0.05, params={"sigma_theta": -0.1})
    with pytest.raises(ValueError, match="sigma_dtheta must be >= 0"):
        sampled_data(periods=[0.1], sigma_dtheta=-1.0)
    with pytest.raises(ValueError, match="Ts"):
        sensor_block(2, 0.0, 1.0)
    blk = sensor_block(2, 0.01, 1.0)
    with pytest.raises(ValueError, match="outside"):
        blk.output(1.5, [], np.zeros(4))


def test_discretize_keeps_the_direct_feedthrough_of_the_block():
    blk = fismc_block(Manipulator(paper_arm()))
    assert np.array_equal(feedthrough(discretize(blk, 0.01)), feedthrough(blk))


def test_digital_case_holds_the_controller_output_between_samples():
    Ts, dt = 0.05, 0.01
    c = digital_case(5, Ts, T=1.0)
    assert c.system.nstates == case(5, T=1.0).system.nstates
    assert np.array_equal(c.x0, case(5, T=1.0).x0)
    subs = {s.name: s.dt for s in c.system.syslist}
    assert subs["controller"] == subs["observer"] == Ts and subs["plant"] == 0
    r = simulate(c, dt=dt, t_out=dt)
    tau, time = signal(r, "tau"), np.asarray(r.time)
    k = np.floor(time / Ts + 1e-9).astype(int)
    for sample in range(int(1.0 / Ts)):
        held = tau[:, k == sample]
        assert held.shape[1] == 5
        assert np.array_equal(held, np.repeat(held[:, :1], held.shape[1], axis=1))
    assert not np.array_equal(tau[:, k == 1][:, 0], tau[:, k == 2][:, 0])


def test_a_fast_digital_loop_tracks_like_the_continuous_one():
    # measured over 20 s at dt = 0.01: E_t 0.011921 continuous, 0.012071 sampled at 10 ms
    cont = table3_metrics(simulate(case(5, T=20.0), dt=0.01)).E_t
    dig = table3_metrics(simulate(digital_case(5, 0.01, T=20.0), dt=0.01)).E_t
    assert dig == pytest.approx(cont, rel=0.04)
    assert dig != cont


def test_digital_case_with_noise_reads_the_sensor_and_refuses_a_bad_period():
    c = digital_case(3, 0.05, sigma_theta=1e-4, seed=2, T=1.0)
    names = [s.name for s in c.system.syslist]
    assert "sensor" in names
    ctrl = c.system.syslist[names.index("controller")]
    assert "theta_m[0]" in ctrl.input_labels and "theta[0]" not in ctrl.input_labels
    r = simulate(c, dt=0.05)
    noise = signal(r, "theta_m") - signal(r, "theta")
    assert 0 < np.abs(noise).max() < 1e-3
    with pytest.raises(ValueError, match="Ts"):
        digital_case(5, -0.1)


def test_the_band_limit_is_the_shortest_period_that_leaves_it():
    runs = ((0.0, True), (0.01, True), (0.05, False), (0.1, False), (0.02, True))
    rows = [{"controller": "pd", "Ts": Ts, "in_band": ok} for Ts, ok in runs]
    rows += [{"controller": "fismc", "Ts": Ts, "in_band": True} for Ts in (0.0, 0.02, 0.01)]
    r = SampledDataResult(rows, {})
    assert r.limit("pd") == 0.05 and r.limit("fismc") is None
    assert r.finding("pd") == "DO-PD leaves the band at Ts = 50 ms"
    assert r.finding("fismc") == "FISMC stays within the band up to Ts = 20 ms"


def test_sampled_data_study_runs_every_controller_and_writes(tmp_path):
    r = sampled_data(periods=[0.1, 0.05], horizon=3.0, settle=2.0)
    assert [(row["controller"], row["Ts"]) for row in r.rows] == [
        (c, Ts) for c in ("fismc", "pd", "pid_smc") for Ts in (0.0, 0.05, 0.1)]  # fmt: skip
    assert all(row["success"] for row in r.rows)
    assert [row["dt"] for row in r.rows[:3]] == [0.05, 0.05, 0.05]
    summary = write_sampled_data(r, tmp_path)[2].read_text()
    for name in ("fismc", "pd", "pid_smc"):
        assert f"- {r.finding(name)}." in summary  # each controller's line, from its rows
    assert summary.count("| DO-PD |") == 3  # continuous, 50 ms, 100 ms
    with pytest.raises(ValueError, match="periods"):
        sampled_data(periods=[0.0])
    with pytest.raises(ValueError, match="settle"):
        sampled_data(periods=[0.1], horizon=3.0, settle=5.0)


def test_cli_runs_the_sampled_study(tmp_path, capsys):
    out = tmp_path / "s"
    code = main(["study", "sampled", "--periods", "0.1", "--horizon", "2", "--settle", "1",
                 "--jobs", "1", "--noise", "1e-4,0", "--out", str(out)])  # fmt: skip
    assert code == 0
    printed = capsys.readouterr().out.splitlines()
    # each controller's line says what its rows in results.csv say
    import csv

    rows = list(csv.DictReader((out / "results.csv").open()))
    for title, name in (("FISMC", "fismc"), ("DO-PD", "pd"), ("DO-PID-SMC", "pid_smc")):
        (sampled,) = [row for row in rows if row["controller"] == name and float(row["Ts"]) > 0]
        line = next(text for text in printed if text.startswith(f"{title} "))
        assert ("leaves the band at Ts = 100 ms" in line) == (sampled["in_band"] == "False")


def test_ctrl_c_keeps_the_finished_runs_of_the_sampled_study():
    def stop(done, total):
        if done >= 2:
            raise KeyboardInterrupt

    r = sampled_data(periods=[0.1], horizon=2.0, settle=1.0, progress=stop)
    assert r.interrupted and len(r.rows) == 2
