"""Hostile input and faults, round two (issue 29): each probe, refused or reported by name."""

import math
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

import control as ct
import numpy as np
import pytest

from fismc._files import OutputFolder, is_complete
from fismc.analysis import control_metrics
from fismc.blocks import reference_block
from fismc.cli import main
from fismc.fmu import FmuError, fmu_block
from fismc.reproduction.runs import run_cases
from fismc.studies.sampled_data import sampled_data
from fismc.systems import BatchError, SimulationError, case, simulate, simulate_batch

IVP = sys.modules["fismc.systems.paths.ivp"]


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
    monkeypatch.setattr("fismc.reproduction.runs.case", lambda *a, **k: pytest.fail("ran"))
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
    monkeypatch.setattr(IVP, "IVP_MAX_STEPS", 2 * 10**4)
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
    with pytest.raises(ValueError, match=rf"x0\[3\] \(state {re.escape(label)}\) = nan"):
        simulate(c, x0=x0)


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


# --- processes and output folders ------------------------------------------------------------

POOL_SCRIPT = """
import multiprocessing, sys, time
from fismc.systems._workers import worker_pool
pool = worker_pool(2)
futures = [pool.submit(time.sleep, 60) for _ in range(2)]
time.sleep(1.0)
print(" ".join(str(p.pid) for p in multiprocessing.active_children()), flush=True)
time.sleep(60)
"""


def _gone(pid):
    try:
        state = Path(f"/proc/{pid}/status").read_text()
    except FileNotFoundError:
        return True
    return "\nState:\tZ" in state  # a zombie has ended; only its exit status is left


def test_workers_die_with_their_parent_killed_by_sigkill():
    proc = subprocess.Popen([sys.executable, "-c", POOL_SCRIPT], stdout=subprocess.PIPE,
                            text=True)  # fmt: skip
    pids = [int(p) for p in proc.stdout.readline().split()]
    assert len(pids) >= 2 and not any(_gone(p) for p in pids)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and not all(_gone(p) for p in pids):
        time.sleep(0.1)
    assert all(_gone(p) for p in pids)
    assert proc.stdout.read() == ""  # end of file: no worker holds the pipe any more


def test_sigterm_of_reproduce_removes_its_partial_folder(tmp_path):
    out = tmp_path / "D"
    simulate(case(1, T=1.0), method="euler", dt=0.001)  # the libraries built: a quick start
    proc = subprocess.Popen([sys.executable, "-m", "fismc.cli", "reproduce", "--cases", "1",
                             "--horizon", "300", "--solver", "euler", "--dt", "0.001",
                             "--out", str(out)], stderr=subprocess.PIPE, text=True)  # fmt: skip
    deadline = time.monotonic() + 60
    while not list(tmp_path.glob(".D.partial-*")) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert list(tmp_path.glob(".D.partial-*")), "the run never started its folder"
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM and "Traceback" not in err
    assert not list(tmp_path.glob(".D.*")) and not out.exists()


def _dead_pid():
    done = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)  # fmt: skip
    return int(done.stdout)


def _complete(folder):
    with OutputFolder(folder, "test", {"run": "old"}) as partial:
        (partial / "table.csv").write_text("old\n")


def test_a_kill_between_the_two_renames_is_recovered_by_the_next_run(tmp_path):
    target = tmp_path / "D"
    _complete(target)
    dead = _dead_pid()
    target.rename(tmp_path / f".D.replaced-{dead}")  # killed after the first rename
    OutputFolder(target, "test", {})
    assert is_complete(target) and (target / "table.csv").read_text() == "old\n"
    assert not list(tmp_path.glob(".D.*"))


def test_leftovers_of_killed_runs_are_removed_and_a_live_runs_are_kept(tmp_path):
    target = tmp_path / "D"
    _complete(target)
    dead = _dead_pid()
    for name in (f".D.replaced-{dead}", f".D.partial-{dead}-x1y2", f".D.partial-{os.getpid()}-ab"):
        (tmp_path / name).mkdir()
    OutputFolder(target, "test", {})
    assert sorted(p.name for p in tmp_path.glob(".D.*")) == [f".D.partial-{os.getpid()}-ab"]
    assert is_complete(target)


def test_reproduce_into_the_folder_you_are_in_is_refused_before_the_run(tmp_path, capsys,
                                                                         monkeypatch):  # fmt: skip
    monkeypatch.chdir(tmp_path)
    for out in (".", str(tmp_path.parent)):
        with pytest.raises(SystemExit) as info:
            main(["reproduce", "--out", out, "--force"])
        err = capsys.readouterr().err
        assert info.value.code == 2 and "is the folder you are in" in err
    assert not list(tmp_path.parent.glob(".*.partial-*"))


# --- FMUs from elsewhere ---------------------------------------------------------------------


def _rewritten(source, target, change):
    """A copy of the FMU ``source`` with ``change(name, data) -> [(name, data)]``."""
    with zipfile.ZipFile(source) as src, zipfile.ZipFile(target, "w") as dst:
        for info in src.infolist():
            for name, data in change(info.filename, src.read(info)):
                dst.writestr(name, data)
    return target


def _temporary_folders():
    return set(Path(tempfile.gettempdir()).iterdir())


def test_an_fmu_member_with_an_absolute_path_is_refused_and_nothing_is_left(
    tmp_path, oscillator_me_fmu
):
    def absolute(name, data):
        return [(name, data), ("/tmp/fismc-escape.txt", b"x")] if name == "modelDescription.xml" \
            else [(name, data)]  # fmt: skip

    bad = _rewritten(oscillator_me_fmu, tmp_path / "abs.fmu", absolute)
    before = _temporary_folders()
    with pytest.raises(FmuError, match=r"member '/tmp/fismc-escape.txt' lies outside"):
        fmu_block(bad)
    assert _temporary_folders() <= before and not Path("/tmp/fismc-escape.txt").exists()


def test_an_fmu_with_a_bad_crc_is_an_fmu_error(tmp_path, oscillator_me_fmu):
    bad = tmp_path / "crc.fmu"
    data = bytearray(Path(oscillator_me_fmu).read_bytes())
    with zipfile.ZipFile(oscillator_me_fmu) as z:
        info = z.getinfo("modelDescription.xml")
    start = info.header_offset + 30 + len(info.filename) + len(info.extra)
    data[start + info.compress_size // 2] ^= 0xFF  # inside the compressed description
    bad.write_bytes(bytes(data))
    with pytest.raises(FmuError, match="crc.fmu: cannot read modelDescription.xml"):
        fmu_block(bad)


def test_a_huge_model_description_is_refused_before_it_is_parsed(tmp_path, oscillator_me_fmu,
                                                                 monkeypatch):  # fmt: skip
    from fismc.fmu import loading

    monkeypatch.setattr(loading, "MAX_DESCRIPTION_BYTES", 1000)
    with pytest.raises(FmuError, match=r"modelDescription.xml is .* MiB; the limit is"):
        fmu_block(oscillator_me_fmu)


# --- long horizons ---------------------------------------------------------------------------


def test_a_reference_whose_joint_has_wound_a_thousand_radians_still_solves(paper):
    """Issue 29's case(5, T=2e5) failed IK at 52152 s by 1.18e-12 against 1e-12: joint 1
    had turned 1024 rad, and sin, cos of such angles carry 2e-13 of round-off. A circle
    20x faster winds as far in 1630 s; past it, theta_d still gives p_d to that floor."""
    from fismc.blocks import circle_path

    ref = reference_block(paper, path=circle_path(omega=2 * np.pi / 10), horizon=4000.0)
    for t in (1629.75, 3000.3, 3999.9):
        y = ref.output(t, [], [])
        theta, p_d = y[:6], y[-3:]
        assert abs(theta[0]) > 1000
        floor = 16 * np.finfo(float).eps * 10.72 * abs(theta).max()
        assert np.abs(paper.fk(theta)[:3, 3] - p_d).max() < 2 * floor


# --- every command that writes refuses to replace a user's own --------------------------------


@pytest.mark.parametrize(
    ("argv", "name"),
    [
        (["simulate", "--case", "5", "--horizon", "1", "-o"], "mine.csv"),
        (["animate", "--horizon", "1", "-o"], "mine.gif"),
        (["fmu", "export", "observer", "-o"], "mine.fmu"),
        (["ssp", "export", "case5", "-o"], "mine.ssp"),
        (["reproduce", "--cases", "1", "--horizon", "1", "-o"], "mine"),
        (["study", "montecarlo", "--runs", "1", "--horizon", "1", "-o"], "mine"),
    ],
)
def test_every_command_that_writes_refuses_to_replace_a_users_file(argv, name, tmp_path, capsys):
    target = tmp_path / name
    if target.suffix:
        target.write_text("my own\n")
    else:
        target.mkdir()
        (target / "notes.txt").write_text("my own\n")
    with pytest.raises(SystemExit) as info:
        main([*argv, str(target)])
    err = capsys.readouterr().err
    assert info.value.code == 2 and "--force" in err and "Traceback" not in err
    kept = target if target.suffix else target / "notes.txt"
    assert kept.read_text() == "my own\n"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["study", "montecarlo", "--runs", "1000000000"], "runs must be an integer in [1, 1,000,"),
        (["study", "sampled", "--periods", "500"], "periods must be at most horizon - settle"),
        (["study", "sensitivity", "--horizon", "0.5"], "must be a time of at least 1 s"),
        (["study", "settling", "--scales", "1,0"], "--scales"),
    ],
)
def test_study_sizes_out_of_range_are_one_line_before_any_run(argv, message, tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        main([*argv, "-o", str(tmp_path / "D")])
    err = capsys.readouterr().err
    assert info.value.code == 2 and message in err and "Traceback" not in err
    assert not (tmp_path / "D").exists()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["study", "montecarlo", "--runs", "3", "--initial-error", "-1"],
         "initial_error must be >= 0"),
        (["study", "sampled", "--settle", "100"], "settle must be in [0, horizon = 60) s"),
    ],
)  # fmt: skip
def test_values_a_study_refuses_are_one_line_without_a_progress_bar(argv, message, tmp_path,
                                                                   capsys):  # fmt: skip
    with pytest.raises(SystemExit) as info:
        main([*argv, "-o", str(tmp_path / "D")])
    err = capsys.readouterr().err
    assert info.value.code == 2 and len(err.strip().splitlines()) == 1
    assert message in err and "Traceback" not in err
    assert "run/s" not in err  # refused before the bar of any run
    assert not (tmp_path / "D").exists()
