"""The Monte Carlo study: draws by seed, the same rows whatever the chunking or scheduler."""

from pathlib import Path

import numpy as np
import pytest

from fismc.studies.montecarlo import COLUMNS, draw, montecarlo, write_study
from fismc.systems import case, simulate


def test_a_run_is_its_own_simulate_with_its_drawn_inputs():
    result = montecarlo(3, horizon=3.0, seed=11, initial_error=1.0)
    row = result.rows[2]
    drawn, params, offset = draw(2, 11, (0.0, 0.2), (0.0, 0.2), (1.0, 1.0), 1.0)
    assert {k: row[k] for k in drawn} == drawn
    c = case(5, T=3.0)
    x0 = c.x0.copy()
    x0[[i for i, lbl in enumerate(c.system.state_labels) if lbl.startswith("plant_theta[")]] += (
        offset
    )
    from fismc.analysis import table3_metrics

    alone = table3_metrics(simulate(c, params=params, x0=x0))
    assert row["E_t"] == alone.E_t and row["E_d"] == alone.E_d  # the same C, bit for bit
    assert 0 < np.abs(offset).max() <= 0.05


def csv_lines(result, tmp_path, name):
    result.write_csv(tmp_path / name)
    return (tmp_path / name).read_text().splitlines()


def test_the_same_seed_gives_the_same_csv_whatever_the_chunks_and_with_only(tmp_path):
    a = montecarlo(7, horizon=2.0, seed=3, chunk=50)
    b = montecarlo(7, horizon=2.0, seed=3, chunk=2)
    assert csv_lines(a, tmp_path, "a.csv") == csv_lines(b, tmp_path, "b.csv")
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()
    assert csv_lines(a, tmp_path, "a.csv")[0] == ",".join(COLUMNS)
    alone = montecarlo(7, horizon=2.0, seed=3, only=[5])
    assert csv_lines(alone, tmp_path, "c.csv")[1] == csv_lines(a, tmp_path, "a.csv")[6]
    other = montecarlo(7, horizon=2.0, seed=4)
    assert other.rows[0]["delta"] != a.rows[0]["delta"]


def test_dask_workers_give_the_same_csv(tmp_path):
    pytest.importorskip("dask.distributed")
    local = montecarlo(4, horizon=2.0, seed=9, chunk=2)
    on_dask = montecarlo(4, horizon=2.0, seed=9, chunk=2, scheduler="dask")
    local.write_csv(tmp_path / "local.csv")
    on_dask.write_csv(tmp_path / "dask.csv")
    assert (tmp_path / "local.csv").read_bytes() == (tmp_path / "dask.csv").read_bytes()


def test_ctrl_c_keeps_the_finished_runs(tmp_path):
    def stop(done, total):
        if done >= 2:
            raise KeyboardInterrupt

    result = montecarlo(6, horizon=1.0, chunk=2, progress=stop)
    assert result.interrupted and [r["run"] for r in result.rows] == [0, 1]
    paths = write_study(result, tmp_path, ["fismc", "study", "montecarlo", "--out", "x"])
    summary = paths[-1].read_text()
    assert "stopped early" in summary and "--only" in summary and "--out x_run" in summary


def test_a_billion_runs_are_refused_before_any_memory_is_taken():
    with pytest.raises(
        ValueError,
        match=r"runs must be an integer in \[1, 1,000,000\] "
        r"\(MAX_RUNS.*got 1000000000",
    ):
        montecarlo(10**9)


def test_ctrl_c_in_the_first_chunk_keeps_its_finished_runs(monkeypatch):
    """Ctrl-C while the first `simulate_batch` runs: the runs it finished are rows."""
    from fismc.systems import batch

    real = batch._simulate_fused
    calls = []

    def interrupted_after_two(*args, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(batch, "_simulate_fused", interrupted_after_two)
    monkeypatch.setattr(batch.os, "cpu_count", lambda: 1)  # one thread: runs in order
    result = montecarlo(6, horizon=1.0, chunk=6)
    kept = [r["run"] for r in result.rows]
    # the runs finished before the batch was stopped are kept; the interrupted one is not
    assert result.interrupted and kept[:2] == [0, 1] and 2 not in kept and len(kept) < 6
    assert all(r["success"] for r in result.rows)


def test_bad_study_arguments_name_what_is_wrong():
    with pytest.raises(ValueError, match=r"runs must be an integer in \[1, 1,000,000\]"):
        montecarlo(0)
    with pytest.raises(ValueError, match="delta must be a range LO,HI with LO <= HI"):
        montecarlo(1, delta=(0.3, 0.1))
    with pytest.raises(ValueError, match="delta must be > -1"):
        montecarlo(1, delta=(-1.5, 0.0))
    with pytest.raises(ValueError, match="only must hold run indices in \\[0, 3\\)"):
        montecarlo(3, only=[3])
    with pytest.raises(ValueError, match="scheduler must be 'local' or 'dask'"):
        montecarlo(1, scheduler="slurm")


def test_the_worst_run_command_of_the_summary_reproduces_its_row(tmp_path, monkeypatch):
    import shlex
    import sys

    from fismc.cli import main

    out = tmp_path / "mc"
    argv = ["study", "montecarlo", "--runs", "5", "--horizon", "2", "--seed", "6",
            "--initial-error", "1", "--out", str(out)]  # fmt: skip
    monkeypatch.setattr(sys, "argv", ["fismc", *argv])
    assert main(argv) == 0
    summary = (out / "summary.md").read_text()
    command = shlex.split(summary.split("```")[1].strip())
    assert command[:3] == ["fismc", "study", "montecarlo"] and "--only" in command
    monkeypatch.setattr(sys, "argv", command)
    assert main(command[1:]) == 0
    rerun_out = Path(command[command.index("--out") + 1])
    original = (out / "results.csv").read_text().splitlines()
    alone = rerun_out.joinpath("results.csv").read_text().splitlines()
    k = int(command[command.index("--only") + 1])
    assert len(alone) == 2 and alone[1] == original[1 + k]
    # it is the worst: the largest E_t of the study
    e_t = [float(line.split(",")[COLUMNS.index("E_t")]) for line in original[1:]]
    assert k == int(np.argmax(e_t))
    # the rerun's own summary names the same command: one --only, one _run suffix
    again = shlex.split((rerun_out / "summary.md").read_text().split("```")[1].strip())
    assert again == command and command.count("--only") == 1
    assert command[command.index("--out") + 1] == f"{out}_run{k}"


def test_different_runs_draw_different_inputs_and_one_run_the_same():
    ranges = ((0.0, 0.2), (0.0, 0.2), (0.5, 1.5), 1.0)
    drawn = [draw(k, 6, *ranges) for k in range(20)]
    for name in ("delta", "current_speed", "current_heading", "amplitude"):
        values = [row[name] for row, _, _ in drawn]
        assert len(set(values)) == len(values), name  # a generator shared by runs repeats
    offsets = np.array([offset for _, _, offset in drawn])
    assert np.unique(offsets, axis=0).shape[0] == len(drawn)
    assert np.all(offsets[:, :1] != offsets[:, 1:])  # and joints draw apart within a run
    for k in (0, 7, 19):
        row, params, offset = draw(k, 6, *ranges)
        assert row == drawn[k][0] and params == drawn[k][1]
        np.testing.assert_array_equal(offset, drawn[k][2])
    other = draw(7, 5, *ranges)[0]  # another seed, other inputs
    assert all(other[name] != drawn[7][0][name] for name in ("delta", "current_speed"))


def test_local_dask_workers_are_forked_only_from_a_single_thread_outside_jupyter(monkeypatch):
    import sys
    import threading

    from fismc.systems.cluster import start_method as _start_method

    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.delitem(sys.modules, "ipykernel", raising=False)
    with monkeypatch.context() as alone:  # as the CLI is: one thread (pytest-xdist has more)
        alone.setattr(threading, "active_count", lambda: 1)
        assert _start_method() == "fork"
    stop = threading.Event()
    helper = threading.Thread(target=stop.wait)
    helper.start()
    try:
        assert _start_method() == "spawn"  # a second thread may hold a lock across the fork
    finally:
        stop.set()
        helper.join()
    monkeypatch.setitem(sys.modules, "ipykernel", object())
    assert _start_method() == "spawn"
    monkeypatch.delitem(sys.modules, "ipykernel")
    monkeypatch.setattr(sys, "platform", "darwin")
    assert _start_method() == "spawn"
