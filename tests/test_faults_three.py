"""Faults, round three (issue 42): the old weak spots, each refused by name."""

import contextlib
from pathlib import Path

import control as ct
import numpy as np
import pytest

from fismc.cli import main
from fismc.manipulator import ArmParameters, Manipulator, paper_arm
from fismc.systems import linearize


def _error(capsys, argv):
    """The one-line error of a command that argparse or main refuses (exit 2)."""
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2
    return capsys.readouterr().err


def test_a_zero_length_arm_is_refused_at_construction_naming_the_joints():
    """a = d = 0 for every link: the tool is the only body, and all three joints turn it
    about one axis (M has rank 1 at every angle); without the tool, M is zero. A PUMA,
    singular at zero (its wrist axes aligned), is not refused: M is checked at angles of
    no special value."""
    every = r"M\(theta\) of this arm is singular at every angle.*joint1, joint2, joint3 turn"
    with pytest.raises(ValueError, match=every):
        Manipulator(ArmParameters(alpha=np.zeros(3), a=np.zeros(3), d=np.zeros(3)))
    with pytest.raises(ValueError, match=r"joint 'joint1' moves no mass or inertia"):
        Manipulator(ArmParameters(alpha=np.zeros(2), a=np.zeros(2), d=np.zeros(2),
                                  tool_length=0.0))  # fmt: skip
    wrist = paper_arm()  # its own zero lengths (a spherical wrist) are fine
    assert np.all(wrist.a[3:] == 0.0) and Manipulator(wrist).m == 6
    from fismc.manipulator import puma560_arm

    puma = Manipulator(puma560_arm())
    assert np.linalg.eigvalsh(puma.mass_matrix(np.zeros(6)))[0] < 1e-12  # singular at zero


def test_a_param_given_twice_is_refused_not_overwritten(tmp_path, capsys):
    err = _error(capsys, ["fmu", "export", "pd", "-o", str(tmp_path / "pd.fmu"), "--param",
                          "C1=1", "--param", "C1=2"])  # fmt: skip
    assert "--param C1 is given twice (1.0 and 2.0): give it once" in err
    assert not (tmp_path / "pd.fmu").exists()


@pytest.mark.parametrize("study", ["montecarlo", "sampled"])
def test_a_negative_seed_names_the_flag(study, tmp_path, capsys):
    extra = ["--runs", "2"] if study == "montecarlo" else []
    err = _error(capsys, ["study", study, *extra, "--seed", "-1", "-o", str(tmp_path / "s")])
    assert "argument --seed: must be an integer >= 0" in err


def test_settling_scales_the_wrong_way_round_are_refused(tmp_path, capsys):
    err = _error(capsys, ["study", "settling", "--scales", "5,1", "-o", str(tmp_path / "s")])
    assert "argument --scales: must be LO,HI with LO <= HI, got '5,1'" in err


def test_a_loop_module_in_the_current_folder_is_found_and_a_missing_one_says_where(
    tmp_path, capsys, monkeypatch
):
    from fismc.cli._options import _loop

    (tmp_path / "mymod.py").write_text("def f():\n    return 'the loop'\n")
    monkeypatch.chdir(tmp_path)
    text, factory = _loop("mymod:f")  # as --loop parses it
    assert text == "mymod:f" and factory() == "the loop"
    err = _error(capsys, ["ssp", "export", "--loop", "nosuchmod:f", "-o", "n.ssp"])
    assert "No module named 'nosuchmod'; looked on Python's path and in the current folder" in err


def test_a_state_space_linearises_and_an_overflow_is_not_blamed_on_a_switch():
    lag = ct.ss([[-1.0, 2.0], [0.0, -3.0]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.5]])
    lin = linearize(lag, [0.1, -0.2], [0.3])  # its own matrices, exactly
    for key in "ABCD":
        np.testing.assert_array_equal(getattr(lin, key), getattr(lag, key))
    assert lin.error_bound == 0.0
    from fismc.systems import case

    c = case(5, T=1.0)
    x = c.x0 + 1e-3 * np.random.default_rng(5).standard_normal(c.x0.size)  # off the switches
    x[[i for i, lbl in enumerate(c.system.state_labels) if lbl.startswith("plant_dtheta")]] = 1e200
    with pytest.raises(ValueError, match="overflows") as info:
        linearize(c, x)
    assert "fractional power" not in str(info.value)


def test_a_model_description_with_another_root_element_is_named(tmp_path, oscillator_me_fmu):
    import zipfile

    from fismc.fmu import FmuError, fmu_block

    bad = tmp_path / "root.fmu"
    with zipfile.ZipFile(oscillator_me_fmu) as src, zipfile.ZipFile(bad, "w") as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "modelDescription.xml":
                data = data.replace(b"<fmiModelDescription", b"<modelDescription").replace(
                    b"</fmiModelDescription>", b"</modelDescription>"
                )
            dst.writestr(info, data)
    with pytest.raises(
        FmuError,
        match=r"root element is <modelDescription>, not "
        r"<fmiModelDescription>",
    ):
        fmu_block(bad)


# --- the cache ------------------------------------------------------------------------------
SMALL = """
import casadi as cs, json, sys
from fismc.native._binding import NativeFunction
from fismc.native.build import library
x = cs.SX.sym("x", 3)
fn = cs.Function("probe_twice", [x], [2 * x + 1])
lib = library("fismc_probe", [fn])
f = NativeFunction(fn, lib)
before = f.vector([1.0, 2.0, 3.0]).tolist()
if len(sys.argv) > 1:  # rewrite the cached library in place, as another program might
    import pathlib
    (cached,) = pathlib.Path(sys.argv[1]).glob("fismc_probe-*.so")
    with open(cached, "r+b") as out:
        out.write(b"\\0" * cached.stat().st_size)
print(json.dumps({"compiled": lib is not None, "before": before,
                  "after": f.vector([1.0, 2.0, 3.0]).tolist()}))
"""


def _small(cache, *args):
    """SMALL run with the cache ``cache``, the kernel extension copied in where it fits
    (it is not what these tests are about, and builds in seconds each time)."""
    import json
    import os
    import shutil
    import subprocess
    import sys

    from fismc.native.build import cache_folder, kernel_module

    kernel_module()  # built (or found) in this process's cache
    Path(cache).mkdir(parents=True, exist_ok=True)
    for built in cache_folder().glob("fismc_kernel-*"):
        if not (Path(cache) / built.name).exists():
            with contextlib.suppress(OSError):
                shutil.copy2(built, Path(cache) / built.name)
    done = subprocess.run([sys.executable, "-c", SMALL, *args], capture_output=True, text=True,
                          env={**os.environ, "FISMC_CACHE": str(cache)})  # fmt: skip
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1]), done.stderr


@pytest.mark.parametrize("which", ["library", "checksum"])
def test_a_folder_where_a_cached_file_belongs_is_removed_and_the_file_rebuilt(which, tmp_path):
    cache = tmp_path / "cache"
    first, _ = _small(cache)
    (library,) = cache.glob("fismc_probe-*.so")
    target = library if which == "library" else library.with_name(library.name + ".sha256")
    target.unlink()
    (target / "inside").mkdir(parents=True)
    again, err = _small(cache)
    assert again == first and again["compiled"]
    assert "is a folder where a cached file belongs: removed, to be rebuilt" in err
    assert "compiling fismc_probe" in err and "(the cached copy was damaged)" in err
    assert target.is_file()
    third, err = _small(cache)  # repaired: the next run compiles nothing
    assert third == first and "compiling" not in err


def test_a_library_rewritten_in_place_does_not_crash_the_process_that_runs_it(tmp_path):
    """The process maps a private copy: zeros written over the cached file change nothing
    it runs (with a hard link it died of SIGBUS); the next process sees the damage by the
    checksum and rebuilds."""
    cache = tmp_path / "cache"
    _small(cache)
    ran, _ = _small(cache, str(cache))
    assert ran["before"] == ran["after"] == [3.0, 5.0, 7.0]
    again, err = _small(cache)
    assert again["compiled"] and "compiling fismc_probe" in err


def test_a_build_that_fails_for_lack_of_room_falls_back_and_says_so(tmp_path, monkeypatch):
    import casadi as cs

    from fismc.native import build

    def no_room(code, target, flags=("-O1",)):
        raise build.BuildError("cc -shared ... failed (1):\nfatal error: No space left on device")

    monkeypatch.setenv("FISMC_CACHE", str(tmp_path / "full"))
    monkeypatch.setattr(build, "_compile", no_room)
    monkeypatch.setattr(build, "_WARNED", [True])  # the warning was shown before
    x = cs.SX.sym("x")
    assert build.library("fismc_room", [cs.Function("room", [x], [x])]) is None
    reason = build.why_not_compiled()
    assert "cannot be written" in reason and "No space left on device" in reason
    assert str(tmp_path / "full") in reason
    monkeypatch.setattr(build, "_compile", lambda *a, **k: (_ for _ in ()).throw(
        build.BuildError("cc failed (1):\nerror: expected ';'")))  # fmt: skip
    with pytest.raises(build.BuildError, match="expected ';'"):  # a real compiler error
        build.library("fismc_room2", [cs.Function("room2", [x], [x])])


# --- a full disk ----------------------------------------------------------------------------
@pytest.fixture
def full_disk(tmp_path):
    """A 2 MiB tmpfs (where this machine lets the tests mount one; skipped otherwise)."""
    import subprocess

    folder = tmp_path / "small"
    folder.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(folder)],
                          capture_output=True, text=True)  # fmt: skip
    if done.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here: {done.stderr.strip()}")
    try:
        yield folder
    finally:
        subprocess.run(["umount", str(folder)], capture_output=True)


@pytest.mark.parametrize(("argv", "name", "left"), [
    (["ssp", "export", "case5", "-o"], "x.ssp", 64),  # KiB left: refused before any work
    (["fmu", "export", "plant", "-o"], "p.fmu", 64),
    (["web", "--scenarios", "5", "--out"], "page", 64),
    (["simulate", "--case", "5", "-o"], "run.csv", 1100),  # the disk fills as it writes
    (["reproduce", "--horizon", "2", "--out"], "rep", 1100),  # five cases: several MB
])  # fmt: skip
def test_a_full_disk_names_the_path_and_leaves_nothing(full_disk, capsys, argv, name, left):
    import shutil

    free = shutil.disk_usage(full_disk).free
    (full_disk / "filler").write_bytes(b"\0" * (free - left * 1024))
    err = _error(capsys, [*argv, str(full_disk / name)])
    assert f"cannot write {full_disk / name}: No space left on device" in err
    assert "MiB free in" in err
    assert sorted(p.name for p in full_disk.iterdir()) == ["filler"]  # no temporary left


@pytest.mark.parametrize("code", ["ENOSPC", "EDQUOT", "EROFS"])
def test_every_disk_error_of_a_file_write_names_the_path(tmp_path, code):
    import errno

    from fismc._files import write_file

    def failing(path):
        path.write_bytes(b"partial")
        raise OSError(getattr(errno, code), "from the file system")

    with pytest.raises(OSError, match=rf"cannot write {tmp_path / 'out.csv'}: ") as info:
        write_file(tmp_path / "out.csv", failing)
    assert info.value.errno == getattr(errno, code)
    assert list(tmp_path.iterdir()) == []


# --- signals --------------------------------------------------------------------------------
def test_ctrl_c_in_a_study_of_a_report_stops_the_rest_and_writes_no_report(tmp_path, monkeypatch):
    """A study that stopped early (its result says interrupted) raises Ctrl-C again: the
    studies after it never start, and the report is not written as complete."""
    from fismc.studies import runner as studies

    started = []

    class Stopped:
        interrupted = True

    monkeypatch.setattr(studies, "montecarlo", lambda *a, **k: Stopped())
    monkeypatch.setattr(studies, "sensitivity", lambda *a, **k: started.append("sensitivity"))
    with pytest.raises(KeyboardInterrupt):
        studies.run_studies(tmp_path, runs=4)
    assert started == [] and not (tmp_path / "studies" / "montecarlo").exists()


@pytest.mark.slow
def test_ctrl_c_of_reproduce_with_studies_ends_it_at_once_with_nothing_that_reads_done(tmp_path):
    """A real SIGINT 3 s into the studies (the Monte Carlo one) ends the command with rc 130
    within seconds, and leaves neither D nor its partial folder."""
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "D"
    proc = subprocess.Popen(
        [sys.executable, "-m", "fismc.cli", "reproduce", "--cases", "5", "--horizon", "2",
         "--studies", "--out", str(out)],
        stderr=subprocess.PIPE, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),  # not a background job's
    )  # fmt: skip
    deadline = time.monotonic() + 120
    err = []
    while time.monotonic() < deadline:  # wait for the studies to start
        line = proc.stderr.readline()
        err.append(line)
        if "montecarlo" in line.lower() or "monte carlo" in line.lower() or not line:
            break
    time.sleep(3.0)
    proc.send_signal(signal.SIGINT)
    start = time.monotonic()
    rest, _ = proc.communicate(timeout=60)
    assert proc.returncode in (130, -signal.SIGINT), "".join(err) + rest
    assert time.monotonic() - start < 20
    assert not out.exists() and not list(tmp_path.glob(".D.*"))


@pytest.mark.slow
def test_sigterm_of_web_mid_compile_ends_zig_and_leaves_no_folder(tmp_path):
    """`fismc web` compiling to WebAssembly (a cache with the native libraries but no
    module): SIGTERM ends it with rc 143, its zig and zig's clang with it, and leaves no
    `.build-*` folder in the cache and no `fismc_web_*` folder in the temporary one."""
    import os
    import shutil
    import signal
    import subprocess
    import sys
    import time

    from fismc.native.build import cache_folder
    from fismc.web import zig

    if zig() is None:
        pytest.skip("no zig: pip install 'fismc[web]'")
    cache, tmp = tmp_path / "cache", tmp_path / "tmp"
    cache.mkdir(), tmp.mkdir()
    for path in cache_folder().iterdir():  # the native libraries, not the web modules
        if path.is_file() and not path.name.startswith("."):
            shutil.copy2(path, cache / path.name)
    env = {**os.environ, "FISMC_CACHE": str(cache), "TMPDIR": str(tmp)}
    proc = subprocess.Popen([sys.executable, "-m", "fismc.cli", "web", "--scenarios", "5",
                             "--out", str(tmp_path / "page")], env=env,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    deadline = time.monotonic() + 240
    while not list((cache / "web").glob(".build-*")) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert list((cache / "web").glob(".build-*")), "zig never started"
    time.sleep(1.0)  # zig at work
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM, err
    time.sleep(0.5)
    alive = subprocess.run(["pgrep", "-f", str(tmp)], capture_output=True, text=True).stdout
    assert alive.strip() == "", f"still running: {alive}"
    assert not list((cache / "web").glob(".build-*")) and not list(tmp.glob("fismc_web_*"))
    assert not (tmp_path / "page").exists() and not list(tmp_path.glob(".page.*"))


COMMANDS = {
    "simulate": ["simulate", "--case", "5", "--solver", "ivp", "-o", "{out}.csv"],
    "reproduce": ["reproduce", "--cases", "5", "--solver", "ivp", "--out", "{out}"],
    "settling": ["study", "settling", "--horizon", "60", "--points", "20", "-o", "{out}"],
    "animate": ["animate", "--case", "5", "--horizon", "60", "-o", "{out}.gif"],
}


@pytest.mark.slow
@pytest.mark.parametrize("sent", ["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("command", list(COMMANDS))
def test_every_long_command_ends_promptly_on_a_signal_with_nothing_left(command, sent, tmp_path):
    """Each long command, 1 s into its work: rc 130 for Ctrl-C (SIGINT), 143 for SIGTERM,
    within 30 s, and neither its output nor a temporary beside it."""
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "out"
    argv = [a.format(out=out) for a in COMMANDS[command]]
    proc = subprocess.Popen(
        [sys.executable, "-m", "fismc.cli", *argv],
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    proc.stderr.readline()  # it has started its work (the first progress or notice)
    time.sleep(1.0)
    assert proc.poll() is None, f"{command} finished before the signal"
    proc.send_signal(getattr(signal, sent))
    start = time.monotonic()
    _, err = proc.communicate(timeout=60)
    expected = 130 if sent == "SIGINT" else 128 + signal.SIGTERM
    assert proc.returncode == expected, err
    assert time.monotonic() - start < 30
    assert sorted(p.name for p in tmp_path.iterdir()) == [], list(tmp_path.iterdir())


def test_a_cache_on_a_full_disk_falls_back_and_a_read_only_one_says_so(full_disk):
    """A cache with 4 KiB left: the build fails for room and the model runs in CasADi's
    virtual machine, the warning naming the folder and the room; `fismc build` into an
    empty read-only cache says it cannot be written, not that there is no compiler."""
    import os
    import shutil
    import subprocess
    import sys

    cache = full_disk / "cache"
    cache.mkdir()
    free = shutil.disk_usage(full_disk).free
    (full_disk / "filler").write_bytes(b"\0" * (free - 4 * 1024))
    ran, err = _small(cache)
    assert not ran["compiled"] and ran["after"] == [3.0, 5.0, 7.0]  # the same numbers
    assert f"the compiled-code cache {cache} cannot be written" in err and "MiB free" in err
    assert not list(cache.rglob(".build-*"))
    (full_disk / "filler").unlink()
    shutil.rmtree(cache)
    cache.mkdir()
    done = subprocess.run(["mount", "-o", "remount,ro", str(full_disk)], capture_output=True)
    if done.returncode != 0:
        pytest.skip("cannot remount the tmpfs read-only here")
    built = subprocess.run([sys.executable, "-m", "fismc.cli", "build", "--cases", "5"],
                           capture_output=True, text=True,
                           env={**os.environ, "FISMC_CACHE": str(cache)})  # fmt: skip
    assert built.returncode != 0
    assert "cannot be written" in built.stderr and "no C compiler" not in built.stderr
