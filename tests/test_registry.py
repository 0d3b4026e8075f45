"""Cases and controllers as data: the paper's registry, and a controller of one's own."""

import numpy as np
import pytest

from fismc.blocks.controller_io import (
    ERRORS_AND_ESTIMATE,
    compiled_controller,
    controller_system,
    gains,
    nominal,
    split_inputs,
)
from fismc.model.controllers import controller_model
from fismc.reproduction.report import markdown_table3, table3_rows
from fismc.reproduction.runs import case_run
from fismc.systems import CASES, CONTROLLERS, CaseSpec, ControllerSpec, case, simulate


def test_the_registry_holds_spec_5():
    assert [CASES[n].controller.name for n in CASES] == ["fismc", "fismc", "pd", "pid_smc", "fismc"]
    assert [CASES[n].disturbance for n in CASES] == ["A", "A", "B", "B", "B"]
    assert [CASES[n].delta for n in CASES] == [0.0, 0.0, 0.1, 0.1, 0.1]
    assert [CASES[n].observer for n in CASES] == [True, False, True, True, True]
    assert CASES[4].gains["sigma"] == pytest.approx(0.5)  # max_i(k_wi k_pi) of case 5
    assert CASES[1].gains["Kp"] == 5.0 and CASES[5].gains["Kp"] == 10.0
    assert CONTROLLERS["pd"].lyapunov is None and CONTROLLERS["fismc"].lyapunov == "fismc"


def proportional_block(arm, k=5.0, name="controller"):
    """A toy law, U = -k (e_theta + e_omega) - d_hat - F_omega, defined in this file alone."""
    m = arm.m
    params = gains(m, C1=k)

    def output(t, x, u, p):
        inp = split_inputs(u, m)
        M0, F = nominal(arm, inp)
        U = -p["C1"] * (inp.theta_e + inp.omega_e) - inp.d_hat - F
        return np.concatenate((M0 @ U, F + U))

    return controller_system(arm, name, None, output, (), (), params, {"Fu": ERRORS_AND_ESTIMATE})


TOY = ControllerSpec("toy", "DO-P (toy)", proportional_block, gains={6: {"k": 3.0}})


def test_a_controller_of_ones_own_runs_as_a_case_and_in_the_tables():
    spec = CaseSpec(6, TOY, "B", 0.1, horizon=5.0)
    c = case(spec)
    assert c.title == "Case 6: DO-P (toy) with DO, delta = 0.1, disturbance set B" and c.T == 5.0
    response = simulate(c)
    run = case_run(spec, response)
    assert run.trace is None and run.table3.E_t > 0
    rows = table3_rows({6: run})
    assert rows[0]["case"] == 6 and rows[0]["paper_E_t"] is None
    assert "| 6 |" in markdown_table3({6: run}) and "—" in markdown_table3({6: run})
    # the gains reached the block: a stiffer toy tracks better
    stiffer = CaseSpec(6, ControllerSpec("toy", "DO-P", proportional_block, {6: {"k": 12.0}}),
                       "B", 0.1, horizon=5.0)  # fmt: skip
    assert case_run(stiffer, simulate(case(stiffer))).table3.E_t < run.table3.E_t


def compiled_proportional_block(arm, k=5.0, name="controller"):
    """The same toy law as CasADi expressions: it compiles, fuses and leaves as an FMU."""

    def law(x, e, p, F):
        return None, -p["C1"] * (e["theta_e"] + e["omega_e"]) - e["d_hat"] - F, ()

    model = controller_model("toy_p", arm, [("C1", arm.m)], 0, law)
    reads = {"Fu": ERRORS_AND_ESTIMATE}
    return compiled_controller(model, arm.m, name, (), (), gains(arm.m, C1=k), reads)


def test_a_compiled_controller_of_ones_own_runs_fused_and_leaves_as_an_fmu(tmp_path):
    import fmpy
    from fmpy.validation import validate_fmu

    from fismc.fmu import export_fmu
    from fismc.systems import fused_loop
    from fismc.systems.fused import FusedLoop

    spec = CaseSpec(6, ControllerSpec("toy", "DO-P", compiled_proportional_block, {6: {"k": 3.0}}),
                    "B", 0.1, horizon=2.0)  # fmt: skip
    c = case(spec)
    assert isinstance(fused_loop(c.system), FusedLoop)
    python = case(CaseSpec(6, TOY, "B", 0.1, horizon=2.0))
    fused = simulate(c)
    run = case_run(spec, fused)
    assert table3_rows({6: run})[0]["case"] == 6 and "| 6 |" in markdown_table3({6: run})
    # the same law in Python (numpy's solve) and in C (Cholesky): equal to round-off
    np.testing.assert_allclose(fused.outputs, simulate(python).outputs, rtol=1e-9, atol=1e-9)
    path = export_fmu(c.system, tmp_path / "toy.fmu", x0=c.x0, step=0.05)  # simulate's dt
    assert validate_fmu(str(path)) == []
    result = fmpy.simulate_fmu(str(path), stop_time=2.0, step_size=0.05, output_interval=0.1,
                               output=["p[0]", "tau[1]"])  # fmt: skip
    for label in ("p[0]", "tau[1]"):
        row = fused.output_labels.index(label)
        scale = np.abs(fused.outputs[row]).max()
        np.testing.assert_allclose(result[label], fused.outputs[row], rtol=0, atol=1e-12 * scale)
