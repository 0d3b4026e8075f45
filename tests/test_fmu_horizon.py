"""The time span of an exported FMU: its reference tabulated to the stop time it is given,
a margin past it for variable-step solvers, and a clear error beyond."""

import ctypes as C

import fmpy
import numpy as np
import pytest

from fismc.fmu import export_fmu
from fismc.manipulator import Manipulator, paper_arm
from fismc.native.build import compiler
from fismc.systems import case

from .fmi_host import ERROR, OK, Host, unpack

pytestmark = pytest.mark.skipif(compiler() is None, reason="needs a C compiler")

T_EXPORT = 3.0


def _reference(T):
    return next(b for b in case(5, T=T).system.syslist if b.name == "reference")


@pytest.fixture(scope="module")
def reference_fmu(tmp_path_factory):
    """The reference block of case 5 over 3 s, alone, as an FMI 2 Co-Simulation FMU."""
    folder = tmp_path_factory.mktemp("horizon")
    fmu = export_fmu(_reference(T_EXPORT), folder / "reference.fmu", kind="cs",
                     stop_time=T_EXPORT)  # fmt: skip
    return unpack(fmu, folder / "reference")


def _run(h, stop, until, step=0.5):
    """Initialize (with a stop time if ``stop``), step to ``until``; theta_d at every point."""
    h.instantiate()
    defined = stop is not None
    status = h("SetupExperiment", False, C.c_double(0), C.c_double(0), defined,
               C.c_double(stop or 0.0))  # fmt: skip
    assert status == OK, h.messages
    assert h("EnterInitializationMode") == OK and h("ExitInitializationMode") == OK
    times, rows = [], []
    for k in range(int(round(until / step))):
        if h("DoStep", C.c_double(k * step), C.c_double(step), True) != OK:
            break
        times.append((k + 1) * step)
        rows.append([h.real(f"theta_d[{i}]")[1] for i in range(6)])
    return np.array(times), np.array(rows)


def test_a_defined_stop_time_past_the_export_is_tabulated_on_the_same_branch(reference_fmu):
    h = Host(*reference_fmu, "cs")
    times, got = _run(h, stop=8.0, until=8.0)
    assert times[-1] == 8.0, h.messages
    # the block tabulated over 8 s in Python: both solve the IK to a pose error below tol on
    # the same branch, so they differ by at most 2 tol / sigma_min(J) (first order in tol)
    longer = _reference(8.0)
    arm, tol = Manipulator(paper_arm()), 1e-12
    for t, row in zip(times, got, strict=True):
        expected = longer.output(t, [], [])[:6]
        sigma = np.linalg.svd(arm.jacobian(expected), compute_uv=False).min()
        bound = 2 * tol / sigma + 8 * np.finfo(float).eps * np.abs(expected).max()
        assert np.abs(row - expected).max() <= bound, (t, np.abs(row - expected).max(), bound)
    h.free()


def test_without_a_stop_time_the_margin_is_kept_and_a_time_past_it_is_named(reference_fmu):
    h = Host(*reference_fmu, "cs")
    margin = max(1.0, 0.01 * T_EXPORT)  # the documented margin
    times, _ = _run(h, stop=None, until=T_EXPORT + margin + 0.5)
    assert times[-1] == T_EXPORT + margin  # a solver that runs just past T still succeeds
    said = h.messages[-1][1]
    assert f"outside its horizon [0, {T_EXPORT + margin:g}] s" in said
    assert f"the exported horizon, {T_EXPORT:g} s, and a margin of {margin:g} s" in said
    h.free()


def test_a_defined_stop_time_is_kept_with_the_same_margin(reference_fmu):
    h = Host(*reference_fmu, "cs")
    times, _ = _run(h, stop=1.0, until=3.0)
    assert times[-1] == 2.0  # 1 s and its margin of 1 s
    assert "the stop time, 1 s, and a margin of 1 s" in h.messages[-1][1]
    h.free()


@pytest.mark.parametrize("stop", [np.nan, np.inf, -1.0])
def test_a_stop_time_that_is_not_a_time_is_refused(stop, reference_fmu):
    h = Host(*reference_fmu, "cs")
    h.instantiate()
    status = h("SetupExperiment", False, C.c_double(0), C.c_double(0), True, C.c_double(stop))
    assert status == ERROR
    said = h.messages[-1][1]
    assert "stopTime" in said, said
    h.free()


@pytest.mark.parametrize("fmi", ["2", "3"])
def test_cvode_finishes_a_case_at_its_stop_time(fmi, tmp_path):
    """CVode evaluates the derivatives just past its last output time: the margin is there
    for that (it failed at t = 2.0026 s for a stop time of 2 s without it)."""
    fmu = export_fmu(case(5, T=1.0).system, tmp_path / "case5.fmu", fmi=fmi, kind="me",
                     x0=case(5, T=1.0).x0)  # fmt: skip
    result = fmpy.simulate_fmu(str(fmu), fmi_type="ModelExchange", solver="CVode",
                               stop_time=1.0, output_interval=0.05, output=["p[0]"])  # fmt: skip
    assert result["time"][-1] == pytest.approx(1.0)
