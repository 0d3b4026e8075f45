"""Hostile input and faults: refused early by name, never a crash, nothing lost or mixed."""

import json
import re
import signal
import subprocess
import sys
import time

import control as ct
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fismc import blocks
from fismc._files import MANIFEST, OutputFolder, is_complete
from fismc.analysis import table3_metrics
from fismc.blocks import PathPoint, circle_path, reference_block
from fismc.cli import main
from fismc.manipulator.inverse_kinematics import IKError
from fismc.systems import SimulationError, case, simulate

# --- the model and the blocks -------------------------------------------------------------


@pytest.mark.parametrize("argument", ["theta", "dtheta", "u_f"])
def test_nan_into_the_model_is_refused_by_name(paper, argument):
    values = {"theta": np.zeros(6), "dtheta": np.zeros(6), "u_f": np.array([0.1, 0.0, 0.0])}
    values[argument] = values[argument].copy()
    values[argument][1] = np.nan
    with pytest.raises(ValueError, match=rf"{argument} must be finite, got {argument}\[1\] = nan"):
        paper.terms(values["theta"], values["dtheta"], values["u_f"])


def still(position):
    return lambda t: PathPoint(np.asarray(position, float), np.zeros(3), np.zeros(3))


def test_a_path_of_lists_works_and_a_short_position_is_named(paper):
    ref = reference_block(paper, path=lambda t: PathPoint([10.72, 0, 1], [0, 0, 0], [0, 0, 0]),
                          horizon=2.0)  # fmt: skip
    np.testing.assert_allclose(ref.output(1.0, [], [])[-3:], [10.72, 0, 1])
    with pytest.raises(ValueError, match=r"path\(0\).position must have shape \(3,\), got \(2,\)"):
        reference_block(paper, path=still([10.72, 0.0]), horizon=2.0)


def test_a_path_whose_velocity_is_not_its_derivative_is_refused_with_the_time(paper):
    # moving at 0.01 m/s along -x, but declared at rest: the reference would track 0.2 m off
    moving = lambda t: PathPoint(np.array([10.72 - 0.01 * t, 0, 1]), np.zeros(3), np.zeros(3))  # noqa: E731
    with pytest.raises(ValueError, match=r"velocity differs .* worst at t = 0 s: .*\(mismatch "
                       r"0\.01\)"):  # fmt: skip
        reference_block(paper, path=moving, horizon=2.0)


@pytest.mark.parametrize("window", [(12.0, 18.0), (1.0, 9.0)])
def test_a_path_wrong_between_the_old_checks_is_refused_with_its_worst_time(window, paper):
    """Derivatives were checked at t = 0 and every 10 s: a velocity doubled in between ran
    silently (case 5 over 30 s tracked at E_t 0.066 m instead of 0.0098). Every grid time is
    checked now."""
    circle = circle_path()
    lo, hi = window

    def doubled(t):
        pt = circle(t)
        fast = lo <= t <= hi
        return PathPoint(pt.position, 2 * pt.velocity if fast else pt.velocity, pt.acceleration,
                         pt.rotation, pt.angular_velocity, pt.angular_acceleration)  # fmt: skip

    with pytest.raises(ValueError, match="velocity differs from its central difference") as err:
        reference_block(paper, path=doubled, horizon=30.0)
    found = re.search(r"at (\d+) of 121 times, worst at t = (\S+) s", str(err.value))
    count, worst = found.groups()
    assert int(count) == round((hi - lo) / 0.25) + 1  # every grid time of the window
    assert lo <= float(worst) <= hi


def test_past_the_reference_horizon_is_refused_up_front_and_by_the_block():
    c = case(5, T=2.0)
    with pytest.raises(ValueError, match=r"T = 3 s is past the horizon .* 2 s.*case\(n, T=3\)"):
        simulate(c, T=3.0)
    reference = [s for s in c.system.syslist if s.name == "reference"][0]
    with pytest.raises(IKError, match="outside its horizon"):
        reference.output(2.5, [], [])


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: case(5, T=0), "T must be a finite time > 0 in s, got 0"),
        (lambda: case(5, T=float("inf")), "T must be a finite time > 0"),
        (lambda: case(5, T=1e9), r"needs 4e\+09 IK points; the limit is 1e\+06"),
        (lambda: case(True), "case number must be one of .*, got True"),
        (lambda: simulate(case(1, T=1.0), dt=1e-300), r"1e\+300 steps; the limit is 1e\+08"),
        (lambda: blocks.observer_block(6, lambda0=[1, 2, 3]), "lambda0 must be a number or have 6"),
        (lambda: blocks.observer_block(6, z_init=[0, 1]), "z_init must be a number or have 18"),
    ],
)
def test_bad_arguments_name_themselves(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_observer_coefficients_per_joint(paper):
    per_joint = blocks.observer_block(2, lambda0=[3.0, 2.0])
    z = np.array([0.5, 0.5, 0.0, 0.0, 0.0, 0.0])
    dz = per_joint.dynamics(0.0, z, np.zeros(6))
    # v0 = -lambda0 L^(1/3) sig(z0 - omega_e, 2/3) + z1, per joint
    expected = [-lam * 0.1 ** (1 / 3) * 0.5 ** (2 / 3) for lam in (3.0, 2.0)]
    np.testing.assert_allclose(dz[:2], expected, rtol=1e-12)


def test_a_nan_reaches_only_the_outputs_that_read_it():
    clean = ct.nlsys(lambda t, x, u, p: -x, None, inputs=0, outputs="a", states=1, name="clean")
    broken = ct.nlsys(None, lambda t, x, u, p: [np.nan], inputs=0, outputs="b", name="broken")
    loop = ct.interconnect([clean, broken], inputs=0, outputs=["a", "b"])
    resp = simulate(loop, 1.0, x0=[1.0])
    assert np.all(np.isfinite(resp.outputs[0])) and np.all(np.isnan(resp.outputs[1]))


def test_eq_19_names_a_non_finite_signal_and_a_too_short_response(case_response_short):
    r = case_response_short
    y = r.outputs.copy()
    y[r.output_labels.index("p[1]"), 12] = np.nan
    bad = ct.TimeResponseData(r.time, y, output_labels=r.output_labels, issiso=False)
    with pytest.raises(ValueError, match=r"p\[1\] is nan at t = 1.2 s"):
        table3_metrics(bad)
    one = ct.TimeResponseData(r.time[:1], r.outputs[:, :1], output_labels=r.output_labels,
                              issiso=False)  # fmt: skip
    with pytest.raises(ValueError, match="too short for eq. \\(19\\)"):
        table3_metrics(one)


@pytest.fixture(scope="module")
def case_response_short():
    return simulate(case(5, T=2.0))


# --- parameter validation, by property ------------------------------------------------------

values = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-5, 5),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=8),
    st.text(max_size=3),
    st.none(),
)
FACTORIES = {
    "fismc": (blocks.fismc_block, ("C1", "C2", "Kp", "Kw", "eps", "alpha2", "varpi2")),
    "pd": (blocks.pd_block, ("C1", "C2")),
    "pid_smc": (blocks.pid_smc_block, ("C1", "C2", "sigma", "eps")),
    "plant": (blocks.plant_block, ("delta",)),
    "observer": (lambda arm, **kw: blocks.observer_block(arm.m, **kw),
                 ("lambda0", "lambda1", "lambda2", "L", "z_init")),
    "current": (lambda arm, **kw: blocks.current_block(**kw), ("velocity", "acceleration")),
    "reference": (lambda arm, **kw: reference_block(arm, horizon=1.0, **kw), ("q_start",)),
}  # fmt: skip


@settings(
    max_examples=60,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(factory=st.sampled_from(sorted(FACTORIES)), data=st.data())
def test_block_factories_take_a_valid_value_or_name_the_bad_one(paper, factory, data):
    make, names = FACTORIES[factory]
    name = data.draw(st.sampled_from(names))
    value = data.draw(values)
    try:
        block = make(paper, **{name: value})
    except ValueError as exc:
        assert name in str(exc)
        return
    assert isinstance(block, ct.NonlinearIOSystem)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(name=st.sampled_from(["Kp", "C1", "delta", "L", "lambda0", "z_init", "kp"]), value=values)
def test_simulate_takes_a_valid_parameter_or_names_the_bad_one(name, value):
    c = case_for_properties()
    try:
        resp = simulate(c, params={name: value})
    except SimulationError as exc:  # a finite, in-range but absurd gain: the run diverges
        assert "at t = " in str(exc) and exc.response is not None
        return
    except ValueError as exc:
        assert name in str(exc)
        return
    assert resp.success and np.all(np.isfinite(resp.states))


_CASE = []


def case_for_properties():
    if not _CASE:
        _CASE.append(case(5, T=0.1))
    return _CASE[0]


# --- the command line: every argument before any work ----------------------------------------


@pytest.fixture
def no_simulation(monkeypatch):
    import fismc.reproduction.runs  # bound to the real simulate before the patch
    import fismc.systems

    def refuse(*args, **kwargs):
        raise AssertionError("simulate was called before the arguments were checked")

    monkeypatch.setattr(fismc.systems, "simulate", refuse)
    monkeypatch.setattr("fismc.reproduction.runs.run_cases", refuse)


def run_cli(argv, capsys):
    with pytest.raises(SystemExit) as info:
        main(argv)
    err = capsys.readouterr().err
    assert info.value.code == 2 and "Traceback" not in err
    return err.strip().splitlines()[-1]


def test_simulate_out_is_checked_before_the_run(tmp_path, capsys, no_simulation):
    (tmp_path / "taken.csv").write_text("mine\n")
    (tmp_path / "folder.csv").mkdir()
    cases = {
        str(tmp_path / "x.txt"): "must end in .csv or .npz",
        str(tmp_path / "taken.csv"): "exists; pass --force",
        str(tmp_path / "folder.csv"): "is a folder",
        "/proc/fismc/x.csv": "cannot write into /proc/",
    }
    for out, message in cases.items():
        assert message in run_cli(["simulate", "--case", "1", "--out", out], capsys)
    assert (tmp_path / "taken.csv").read_text() == "mine\n"


def test_reproduce_arguments_are_checked_before_the_run(tmp_path, capsys, no_simulation):
    assert "must be at least 1, got -3" in run_cli(["reproduce", "--jobs", "-3"], capsys)
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "report.md").write_text("my notes\n")
    line = run_cli(["reproduce", "--out", str(foreign)], capsys)
    assert "not empty and was not written by fismc" in line and "--force" in line
    assert (foreign / "report.md").read_text() == "my notes\n"


def test_fmu_export_of_an_unknown_argument_is_one_line(tmp_path, capsys):
    line = run_cli(["fmu", "export", "plant", "-o", str(tmp_path / "p.fmu"), "--param",
                    "nosuch=1"], capsys)  # fmt: skip
    assert line == "fismc: error: plant has no argument 'nosuch'; it takes delta"


def test_reproduce_on_a_short_horizon_and_its_manifest(tmp_path):
    out = tmp_path / "short"
    assert main(["reproduce", "--cases", "1", "--horizon", "10", "--out", str(out)]) == 0
    assert is_complete(out)
    manifest = json.loads((out / MANIFEST).read_text())
    assert manifest["command"] == "reproduce" and manifest["settings"]["horizon"] == 10.0
    assert "table3.json" in manifest["files"] and "report.html" in manifest["files"]
    assert any(name.startswith("figures/") for name in manifest["files"])
    # a folder fismc wrote is replaced whole, and nothing is left beside it
    assert main(["reproduce", "--cases", "1", "--horizon", "5", "--out", str(out)]) == 0
    assert json.loads((out / MANIFEST).read_text())["settings"]["horizon"] == 5.0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["short"]


# --- nothing lost, nothing mixed ---------------------------------------------------------------


def test_a_failing_run_leaves_the_folder_as_it_was(tmp_path):
    out = tmp_path / "out"
    with OutputFolder(out, "test", {"run": 1}) as folder:
        (folder / "a.txt").write_text("first\n")
    with pytest.raises(RuntimeError), OutputFolder(out, "test", {"run": 2}) as folder:
        (folder / "a.txt").write_text("second, half written")
        raise RuntimeError("killed")
    assert (out / "a.txt").read_text() == "first\n" and is_complete(out)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


@pytest.mark.parametrize("umask", [0o022, 0o077, 0o002])
def test_folders_and_files_are_made_with_the_umasks_mode(umask, tmp_path):
    """mkdtemp and mkstemp make 0700 and 0600 whatever the umask; the published folder and
    file get what mkdir and open would give them."""
    import os
    import stat

    from fismc._files import write_file

    old = os.umask(umask)
    try:
        with OutputFolder(tmp_path / "out", "test", {}) as folder:
            (folder / "a.txt").write_text("x")
        write_file(tmp_path / "b.txt", lambda tmp: tmp.write_text("y"))
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "out").stat().st_mode) == 0o777 & ~umask
    assert stat.S_IMODE((tmp_path / "b.txt").stat().st_mode) == 0o666 & ~umask


KILLED_RUN = """
import sys, time
from fismc._files import OutputFolder
with OutputFolder(sys.argv[1], "killed", {}) as folder:
    for k in range(200):
        (folder / f"part{k}.txt").write_text("x" * 10000)
        time.sleep(0.002)
"""


@pytest.mark.parametrize("delay", [0.05, 0.2, 0.35, 0.5])
def test_a_run_killed_at_any_point_never_leaves_a_folder_that_passes_for_complete(tmp_path, delay):
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-c", KILLED_RUN, str(out)])
    time.sleep(delay)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    # either nothing, or the whole thing
    assert not out.exists() or (is_complete(out) and len(list(out.iterdir())) == 201)


def test_the_same_inputs_give_bit_identical_results_in_one_process_and_across(tmp_path):
    first = simulate(case(5, T=3.0))
    again = simulate(case(5, T=3.0))
    assert np.array_equal(first.outputs, again.outputs)
    code = (
        "import sys, numpy as np; from fismc.systems import case, simulate; "
        "np.save(sys.argv[1], simulate(case(5, T=3.0)).outputs)"
    )
    path = tmp_path / "other_process.npy"
    subprocess.run([sys.executable, "-c", code, str(path)], check=True)
    assert np.array_equal(np.load(path), first.outputs)


def test_two_reproduce_runs_write_byte_identical_tables(tmp_path):
    for name in ("a", "b"):
        argv = ["reproduce", "--cases", "1,5", "--horizon", "5", "--out", str(tmp_path / name)]
        assert main(argv) == 0
    for table in ("table3.json", "table3.csv", "table3.md"):
        assert (tmp_path / "a" / table).read_bytes() == (tmp_path / "b" / table).read_bytes()
