"""The compiled model: golden numbers, the cache, the fallback without a compiler.

``tests/data/golden_mass_bias.npz`` holds M and H of eq. (1) at 20 random states
of two arms (the paper's and a 3-link chain), computed by the numba kernels
this model replaced (fismc 0.1.0, before the CasADi port).
"""

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from fismc.manipulator import ArmParameters, Manipulator, paper_arm

GOLDEN = Path(__file__).parent / "data" / "golden_mass_bias.npz"


def chain3():
    return ArmParameters(alpha=[0.0, np.pi / 2, 0.4], a=[0.0, 0.3, 1.2], d=[0.4, 0.1, -0.2],
                         tool_axis=[1.0, 0.0, 0.0], tool_length=0.4)  # fmt: skip


@pytest.mark.parametrize(("name", "params"), [("paper", paper_arm), ("chain3", chain3)])
def test_the_model_matches_the_golden_numbers_of_the_kernels_it_replaced(name, params):
    data = np.load(GOLDEN)
    arm = Manipulator(params())
    for k in range(20):
        state = [data[f"{name}_{key}"][k] for key in ("theta", "dtheta", "u_f", "a_f")]
        terms = arm.terms(*state)
        M, H = data[f"{name}_M"][k], data[f"{name}_H"][k]
        # the same sums in another order: round-off of at most n eps of the summed sizes,
        # n ~ 9e3 operations in the generated M, H: 2e-12 of the largest entry
        np.testing.assert_allclose(terms.M, M, rtol=0, atol=2e-12 * np.abs(M).max())
        np.testing.assert_allclose(terms.H, H, rtol=0, atol=2e-12 * np.abs(H).max())
        M_hot, H_hot = arm.mass_and_bias(*state)  # one congruence of the summed inertias
        np.testing.assert_allclose(M_hot, terms.M, rtol=0, atol=1e-14 * np.abs(M).max())
        np.testing.assert_array_equal(M_hot, M_hot.T)
        # contracted multiply-adds: a few eps of the largest term per entry
        np.testing.assert_allclose(H_hot, terms.H, rtol=0, atol=1e-14 * np.abs(H).max())


# --- the cache and the build, in fresh processes --------------------------------------------

TWO_LINKS = """
import json, sys, warnings
import numpy as np
from fismc.manipulator import ArmParameters, Manipulator
warnings.simplefilter("always")
with warnings.catch_warnings(record=True) as caught:
    arm = Manipulator(ArmParameters(alpha=[0.0, 1.2], a=[0.0, 0.7], d=[0.3, 0.1],
                                    tool_axis=[1.0, 0.0, 0.0], tool_length=0.3))
    t = arm.terms([0.3, -0.4], [0.2, 0.5], [0.1, 0.0, 0.0], [0.0, 0.01, 0.0])
    again = Manipulator(arm.params).terms([0.3, -0.4], [0.2, 0.5])
print(json.dumps({"M": t.M.tolist(), "H": t.H.tolist(),
                  "compiled": arm._native["terms"].compiled,
                  "warnings": [str(w.message) for w in caught]}))
"""


def run_two_links(cache, **env):
    environment = {**os.environ, "FISMC_CACHE": str(cache), **env}
    done = subprocess.run([sys.executable, "-c", TWO_LINKS], capture_output=True, text=True,
                          env=environment)  # fmt: skip
    return done


def result(done):
    import json

    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    cache = tmp_path_factory.mktemp("cache")
    done = run_two_links(cache)
    return cache, result(done), done.stderr


def test_a_new_structure_is_built_once_with_a_message_and_then_loaded(built, tmp_path):
    cache, first, stderr = built
    assert first["compiled"] and first["warnings"] == []
    assert stderr.count("fismc: compiling fismc_dynamics_") == 1
    assert stderr.count("fismc: compiling fismc_kernel") == 1
    assert len(list(cache.glob("fismc_dynamics_*.so"))) == 1
    assert len(list(cache.glob("fismc_kernel-*.so"))) == 1 and not list(cache.glob(".build-*"))
    again = run_two_links(cache)
    assert "compiling" not in again.stderr and result(again)["M"] == first["M"]


def test_without_a_compiler_the_virtual_machine_gives_the_same_numbers_and_warns_once(
    built, tmp_path
):
    _, compiled, _ = built
    empty = tmp_path / "no_cc"
    empty.mkdir()
    done = run_two_links(tmp_path / "fresh", PATH=str(empty), CC="")
    vm = result(done)
    assert not vm["compiled"]
    assert len(vm["warnings"]) == 1 and "no C compiler found" in vm["warnings"][0]
    np.testing.assert_allclose(vm["M"], compiled["M"], rtol=1e-14, atol=1e-12)
    np.testing.assert_allclose(vm["H"], compiled["H"], rtol=1e-14, atol=1e-12)


def test_two_processes_building_at_once_leave_one_good_library(tmp_path):
    cache = tmp_path / "cache"
    environment = {**os.environ, "FISMC_CACHE": str(cache)}
    procs = [subprocess.Popen([sys.executable, "-c", TWO_LINKS], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, env=environment)
             for _ in range(2)]  # fmt: skip
    outputs = [p.communicate() for p in procs]
    assert [p.returncode for p in procs] == [0, 0], outputs
    import json

    first, second = (json.loads(out.strip().splitlines()[-1]) for out, _ in outputs)
    assert first["M"] == second["M"] and first["compiled"] and second["compiled"]
    assert len(list(cache.glob("fismc_dynamics_*.so"))) == 1
    assert len(list(cache.glob("fismc_kernel-*.so"))) == 1 and not list(cache.glob(".build-*"))


def test_a_corrupt_or_foreign_library_is_rebuilt_not_trusted(built, tmp_path):
    cache, first, _ = built
    copy = tmp_path / "cache"
    copy.mkdir()
    (library,) = cache.glob("fismc_dynamics_*.so")
    (kernel,) = cache.glob("fismc_kernel-*.so")
    for path in (library, kernel):
        (copy / path.name).write_bytes(b"\x7fELF not a library")
    done = run_two_links(copy)
    assert "compiling fismc_dynamics" in done.stderr and "compiling fismc_kernel" in done.stderr
    assert result(done)["M"] == first["M"]
    # a library that loads but carries another key is not trusted either
    other = copy / library.name
    subprocess.run(["cc", "-shared", "-fPIC", "-o", str(other), "-x", "c", "-"],
                   input="int unrelated(void) { return 1; }\n", text=True, check=True)  # fmt: skip
    done = run_two_links(copy)
    assert "compiling" in done.stderr and result(done)["M"] == first["M"]
    # the same for the extension: a good module that carries another key
    import sysconfig

    from fismc.native.build import _KERNEL_SOURCE

    (kernel,) = copy.glob("fismc_kernel-*.so")
    subprocess.run(["cc", "-shared", "-fPIC", f"-I{sysconfig.get_paths()['include']}",
                    '-DFISMC_KERNEL_KEY="foreign"', "-o", str(kernel), str(_KERNEL_SOURCE)],
                   check=True)  # fmt: skip
    done = run_two_links(copy)
    assert "compiling fismc_kernel" in done.stderr and result(done)["M"] == first["M"]


def _damaged_copy(cache, tmp_path, damage):
    """A copy of the built cache with ``damage(bytes) -> bytes`` done to both libraries."""
    copy = tmp_path / "cache"
    shutil.copytree(cache, copy)
    for path in [*copy.glob("fismc_dynamics_*.so"), *copy.glob("fismc_kernel-*.so")]:
        path.write_bytes(damage(path.read_bytes()))
    return copy


def test_a_truncated_library_is_rebuilt_never_loaded(built, tmp_path):
    cache, first, _ = built
    copy = _damaged_copy(cache, tmp_path, lambda data: data[: len(data) // 2])
    done = run_two_links(copy)  # loading half a library is a bus error: this returns at all
    assert "compiling fismc_dynamics" in done.stderr and "compiling fismc_kernel" in done.stderr
    assert result(done)["M"] == first["M"]


def test_one_flipped_bit_in_a_library_is_caught_by_its_checksum(built, tmp_path):
    cache, first, _ = built

    def flip(data):  # a bit in the middle of the file: code or constants, either way caught
        data = bytearray(data)
        data[len(data) // 2] ^= 0x10
        return bytes(data)

    done = run_two_links(_damaged_copy(cache, tmp_path, flip))
    assert "compiling fismc_dynamics" in done.stderr and "compiling fismc_kernel" in done.stderr
    assert result(done)["M"] == first["M"]


def test_a_read_only_cache_with_everything_built_is_used(built, monkeypatch):
    """Nothing may be written in the cache: the loader's own name is a private copy."""
    from fismc.native import build as native_build

    cache, _, _ = built
    (library,) = cache.glob("fismc_dynamics_*.so")
    name, key = library.stem.rsplit("-", 1)

    def read_only(*args, **kwargs):
        if str(cache) in str(args[-1]):
            raise OSError(30, "Read-only file system", str(args[-1]))
        return real_copy(*args, **kwargs)

    real_copy = shutil.copyfile
    monkeypatch.setattr(native_build.os, "link", read_only)
    monkeypatch.setattr(native_build.shutil, "copyfile", read_only)
    before = sorted(p.name for p in cache.iterdir())
    assert native_build._load(library, name, key) is not None
    assert sorted(p.name for p in cache.iterdir()) == before


def test_an_unwritable_cache_falls_back_to_the_virtual_machine_naming_it(built, tmp_path):
    _, compiled, _ = built
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    cache = blocker / "cache"  # cannot be created: its parent is a file
    vm = result(run_two_links(cache))
    assert not vm["compiled"] and len(vm["warnings"]) == 1
    assert str(cache) in vm["warnings"][0] and "FISMC_CACHE" in vm["warnings"][0]
    np.testing.assert_allclose(vm["M"], compiled["M"], rtol=1e-14, atol=1e-12)
    np.testing.assert_allclose(vm["H"], compiled["H"], rtol=1e-14, atol=1e-12)


def test_without_python_headers_the_virtual_machine_gives_the_same_numbers_and_warns_once(
    built, tmp_path
):
    _, compiled, _ = built
    script = (
        "import sysconfig\n"
        "paths = sysconfig.get_paths\n"
        "sysconfig.get_paths = lambda *a, **k: {**paths(*a, **k), 'include': '/nowhere'}\n"
    ) + TWO_LINKS
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          env={**os.environ, "FISMC_CACHE": str(tmp_path)})  # fmt: skip
    vm = result(done)
    assert not vm["compiled"] and len(vm["warnings"]) == 1
    assert "no Python.h in /nowhere" in vm["warnings"][0]
    np.testing.assert_allclose(vm["M"], compiled["M"], rtol=1e-14, atol=1e-12)
    np.testing.assert_allclose(vm["H"], compiled["H"], rtol=1e-14, atol=1e-12)


def test_a_failing_compiler_is_named_with_the_end_of_its_output(tmp_path):
    fake = tmp_path / "brokencc"
    fake.write_text(
        textwrap.dedent("""\
        #!/bin/sh
        echo "first line of noise" >&2
        echo "fatal error: out of disk space" >&2
        exit 3
    """)
    )
    fake.chmod(0o755)
    done = run_two_links(tmp_path / "cache", CC=str(fake))
    assert done.returncode != 0
    assert "BuildError" in done.stderr and f"{fake} -O1 -shared" in done.stderr
    assert "failed (3)" in done.stderr and "fatal error: out of disk space" in done.stderr


A_CASE = """
import json, warnings
warnings.simplefilter("always")
from fismc.systems import case, fused_loop, simulate
with warnings.catch_warnings(record=True) as caught:
    c = case(5, T=1.0)
    run = simulate(c)
fused = not isinstance(fused_loop(c.system), str)
print(json.dumps({"y": run.outputs[:, -1].tolist(), "fused": fused,
                  "warnings": [str(w.message) for w in caught]}))
"""


def test_without_a_compiler_a_case_runs_on_the_generic_path_with_the_same_numbers(tmp_path):
    """The loop has no fused form there (no library); the blocks run in CasADi's VM."""
    empty = tmp_path / "no_cc"
    empty.mkdir()
    runs = []
    for env in ({}, {"PATH": str(empty), "CC": "", "FISMC_CACHE": str(tmp_path / "fresh")}):
        environment = {**os.environ, **env}  # compiled: the libraries `fismc build` made
        done = subprocess.run([sys.executable, "-c", A_CASE], capture_output=True, text=True,
                              env=environment)  # fmt: skip
        runs.append(result(done))
    compiled, vm = runs
    assert compiled["fused"] and not vm["fused"]
    assert len(vm["warnings"]) == 1 and "no C compiler found" in vm["warnings"][0]
    np.testing.assert_allclose(vm["y"], compiled["y"], rtol=1e-12, atol=1e-12)


def test_a_fast_library_is_its_own_cache_file_and_gives_the_same_numbers(tmp_path, monkeypatch):
    import casadi as cs

    from fismc.native import build
    from fismc.native._binding import NativeFunction

    monkeypatch.setenv("FISMC_CACHE", str(tmp_path))
    x = cs.SX.sym("x", 3)
    fn = cs.Function("fast_probe", [x], [cs.sin(x[0]) * x[1] + x[2] * x[0] - cs.sqrt(x[1])])
    plain, fast = build.library("fast_probe", [fn]), build.library("fast_probe", [fn], fast=True)
    assert plain is not None and fast is not None
    files = sorted(p.name for p in tmp_path.glob("fast_probe-*.so"))
    assert len(files) == (2 if build._flags(True) != build._flags(False) else 1)
    v = np.array([0.3, 2.0, -1.5])
    a, b = NativeFunction(fn, plain)(v)[0], NativeFunction(fn, fast)(v)[0]
    assert b == pytest.approx(a, rel=1e-14)  # contracted multiply-adds: the last bits only


def test_fast_builds_only_where_the_cpu_has_x86_64_v3(monkeypatch):
    from fismc.native import build

    assert build._flags(False) == ("-O1",)
    monkeypatch.setattr(build.platform, "machine", lambda: "arm64")
    assert build._flags.__wrapped__(True) == ("-O1",)
    monkeypatch.setattr(build.platform, "machine", lambda: "x86_64")
    monkeypatch.setattr(build.Path, "read_text", lambda self: "flags : sse sse2 avx")
    assert build._flags.__wrapped__(True) == ("-O1",)


# --- the call: inputs read in place, or converted ------------------------------------------


@pytest.fixture(scope="module")
def product():
    """``(A x + b, A^T)`` for a 2 x 3 matrix ``A``, compiled, and the same in CasADi's VM."""
    import casadi as cs

    from fismc.native._binding import NativeFunction
    from fismc.native.build import library

    A, x, b = cs.SX.sym("A", 2, 3), cs.SX.sym("x", 3), cs.SX.sym("b")
    fn = cs.Function("probe_product", [A, x, b], [A @ x + b, A.T])
    return NativeFunction(fn, library("probe_product", [fn])), NativeFunction(fn)


def test_a_call_reads_rows_columns_lists_and_other_dtypes_alike(product):
    compiled, vm = product
    assert compiled.compiled and not vm.compiled
    A = np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 7.0]])
    x = np.array([0.5, -1.0, 2.0])
    expect = (A @ x + 0.25).reshape(2, 1)
    for f in (compiled, vm):
        for args in ((A, x, 0.25), (np.asfortranarray(A), x, np.float32(0.25)),
                     (A.tolist(), x.astype(np.float32), np.array([0.25])),
                     (A.astype(int) + 0.0, x[::1], 0.25)):  # fmt: skip
            y, At = f(*args)
            np.testing.assert_array_equal(y, expect)
            np.testing.assert_array_equal(At, A.T)
        np.testing.assert_array_equal(f.vector(A, x, 0.25), expect.ravel())
    # a strided view is converted, not read with the wrong stride
    wide = np.zeros(6)
    wide[::2] = x
    np.testing.assert_array_equal(compiled(A, wide[::2], 0.25)[0], expect)
    # the input is read, not written; a read-only one is read in place
    before = x.copy()
    compiled(A, x, 0.25)
    np.testing.assert_array_equal(x, before)
    frozen = x.copy()
    frozen.flags.writeable = False
    np.testing.assert_array_equal(compiled(A, frozen, 0.25)[0], expect)


def test_a_call_with_the_wrong_inputs_says_which(product):
    compiled, _ = product
    A, x = np.ones((2, 3)), np.ones(3)
    with pytest.raises(ValueError, match="input 1 must have 3 values, got 4"):
        compiled(A, np.ones(4), 0.0)
    with pytest.raises(TypeError, match="probe_product takes 3 inputs, got 2"):
        compiled(A, x)
    with pytest.raises(ValueError, match="could not convert|must be"):
        compiled(A, ["a", "b", "c"], 0.0)


def test_calls_from_several_threads_take_turns(product):
    from concurrent.futures import ThreadPoolExecutor

    compiled, _ = product
    rng = np.random.default_rng(3)
    inputs = [(rng.normal(size=(2, 3)), rng.normal(size=3), float(rng.normal())) for _ in range(64)]

    def work(args):
        A, x, b = args
        return [compiled(A, x, b)[0] for _ in range(200)]

    alone = [compiled(*args)[0] for args in inputs]
    with ThreadPoolExecutor(4) as pool:
        for expect, outs in zip(alone, pool.map(work, inputs), strict=True):
            for y in outs:
                np.testing.assert_array_equal(y, expect)


def test_a_preparation_runs_only_when_a_library_is_compiled(tmp_path, monkeypatch):
    import casadi as cs

    from fismc.native import build
    from fismc.native._binding import NativeFunction

    monkeypatch.setenv("FISMC_CACHE", str(tmp_path))
    x = cs.SX.sym("x", 2)
    fn = cs.Function("prepared_probe", [x], [cs.sin(x[0]) * x[1] + cs.sin(x[0])])
    calls = []

    def prepare(f):
        calls.append(f.name())
        args = f.sx_in()
        return cs.Function(f.name(), args, cs.cse(f.call(args)))

    first = build.library("prepared_probe", [fn], prepare=prepare)
    again = build.library("prepared_probe", [fn], prepare=prepare)
    assert calls == ["prepared_probe"] and first is not None and again is not None
    assert NativeFunction(fn, again)([0.5, 2.0])[0] == pytest.approx(3 * np.sin(0.5), rel=1e-15)
