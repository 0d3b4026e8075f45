"""A controller of one's own (`examples/own_controller.py`, docs/own-controller.md): its
compiled law against the same law in numpy, fused, in Table 3, and out as an FMU."""

import importlib.util
import sys
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from fismc.blocks.controller_io import nominal, split_inputs
from fismc.fmu import export_fmu
from fismc.manipulator import THETA0_PAPER, Manipulator, paper_arm
from fismc.native.build import compiler
from fismc.systems import case, simulate

EXAMPLE = Path(__file__).parent.parent / "examples" / "own_controller.py"


@pytest.fixture(scope="module")
def example():
    spec = importlib.util.spec_from_file_location("own_controller", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    sys.modules["own_controller"] = module
    spec.loader.exec_module(module)
    return module


def test_the_compiled_law_is_the_law(example, rng):
    """tau = M0 U and Fu = F + U, U = -C2 w_e - C1 th_e - Ki z - d_hat - F, from numpy
    (`nominal`: M0 and F of eq. (6) by numpy's solve), with C1 != C2 != Ki per joint."""
    arm = Manipulator(paper_arm())
    C1, C2, Ki = np.arange(1.0, 7.0), np.arange(2.0, 8.0) * 0.7, np.arange(6.0) * 0.3 + 0.1
    block = example.pid_block(arm, C1=C1, C2=C2, Ki=Ki)
    for _ in range(5):
        theta = THETA0_PAPER + 0.1 * rng.standard_normal(6)
        u = np.r_[theta + 0.05 * rng.standard_normal(6), rng.standard_normal(12), theta,
                  rng.standard_normal(12), 0.1, 0.0, 0.02, 0.01, 0.0, 0.0]  # fmt: skip
        z = rng.standard_normal(6)
        inp = split_inputs(u, 6)
        M0, F = nominal(arm, inp)
        U = -C2 * inp.omega_e - C1 * inp.theta_e - Ki * z - inp.d_hat - F
        y = block.output(0.0, z, u)
        tau, Fu, integral = y[:6], y[6:12], y[12:]
        # two solves of M0 (numpy's and CasADi's), each backward stable: cond(M0) eps |.|
        bound = 64 * np.linalg.cond(M0) * np.finfo(float).eps
        np.testing.assert_allclose(tau, M0 @ U, rtol=0, atol=bound * np.abs(M0 @ U).max())
        np.testing.assert_allclose(Fu, F + U, rtol=0, atol=bound * np.abs(F).max())
        np.testing.assert_array_equal(integral, z)
        np.testing.assert_array_equal(block.updfcn(0.0, z, u, block.params), inp.theta_e)


def test_it_runs_fused_and_enters_table_3(example, capsys):
    run = example.main(T=2.0)
    table = capsys.readouterr().out
    assert "| 6 |" in table and "| 5 |" in table and "exported case6.fmu" in table
    assert all(np.isfinite(v) for v in run.table3.as_dict().values() if v is not None)
    generic = simulate(case(example.SPEC, T=2.0), fused=False)
    fused = simulate(case(example.SPEC, T=2.0), fused=True)
    # the same steps on the same expressions, compiled twice: round-off apart, where a wrong
    # law or wiring would be apart by the size of the signals
    np.testing.assert_allclose(fused.outputs, generic.outputs, rtol=0,
                               atol=1e-9 * np.abs(generic.outputs).max())  # fmt: skip


@pytest.mark.skipif(compiler() is None, reason="needs a C compiler")
def test_its_loop_leaves_as_an_fmu_that_runs_without_fismc(example, tmp_path):
    c = case(example.SPEC, T=1.0)
    fmu = export_fmu(c.system, tmp_path / "case6.fmu", x0=c.x0, kind="cs", step=0.01)
    assert validate_fmu(str(fmu)) == []
    result = fmpy.simulate_fmu(str(fmu), stop_time=1.0, step_size=0.01, output=["p[0]"])
    reference = simulate(c, dt=0.01, t_out=0.01)
    ours = reference.outputs[reference.output_labels.index("p[0]")]
    assert result["p[0]"].size == ours.size
    # the FMU's RK4 at 0.01 s is simulate's: round-off apart (a wrong loop: the signal's size)
    assert np.abs(result["p[0]"] - ours).max() < 1e-6 * np.abs(ours).max()
