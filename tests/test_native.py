"""The compiled model: golden numbers, the cache, the fallback without a compiler.

``tests/data/golden_mass_bias.npz`` holds M and H of eq. (1) at 20 random states
of two arms (the paper's and a 3-link chain), computed by the numba kernels
this model replaced (fismc 0.1.0, before the CasADi port).
"""

import os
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
        # measured: 5e-16 relative to the largest entry
        np.testing.assert_allclose(terms.M, M, rtol=0, atol=1e-12 * np.abs(M).max())
        np.testing.assert_allclose(terms.H, H, rtol=0, atol=1e-12 * np.abs(H).max())
        M_hot, H_hot = arm.mass_and_bias(*state)  # one congruence of the summed inertias
        np.testing.assert_allclose(M_hot, terms.M, rtol=0, atol=1e-14 * np.abs(M).max())
        np.testing.assert_array_equal(M_hot, M_hot.T)
        np.testing.assert_allclose(H_hot, terms.H, rtol=1e-14, atol=1e-12)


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
    libraries = list(cache.glob("*.so"))
    assert len(libraries) == 1 and not list(cache.glob(".build-*"))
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
    assert len(list(cache.glob("*.so"))) == 1 and not list(cache.glob(".build-*"))


def test_a_corrupt_or_foreign_library_is_rebuilt_not_trusted(built, tmp_path):
    cache, first, _ = built
    copy = tmp_path / "cache"
    copy.mkdir()
    (library,) = cache.glob("*.so")
    (copy / library.name).write_bytes(b"\x7fELF not a library")
    done = run_two_links(copy)
    assert "compiling" in done.stderr and result(done)["M"] == first["M"]
    # a library that loads but carries another key is not trusted either
    other = copy / library.name
    subprocess.run(["cc", "-shared", "-fPIC", "-o", str(other), "-x", "c", "-"],
                   input="int unrelated(void) { return 1; }\n", text=True, check=True)  # fmt: skip
    done = run_two_links(copy)
    assert "compiling" in done.stderr and result(done)["M"] == first["M"]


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
    from fismc.native.binding import NativeFunction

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
