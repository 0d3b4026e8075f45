"""A controller of your own, compiled like the paper's: it runs fused, leaves as an FMU and
enters Table 3 beside the paper's cases.

The law is a DO-PD with an integral of the error, ``U = -C2 w_e - C1 th_e - Ki z - d_hat
- F``, ``z' = th_e``: a CasADi expression (`controller_model`) compiled into a block
(`compiled_controller`) that reads the signals every fismc controller reads.
Run: ``python examples/own_controller.py [HORIZON_S]`` (default 60 s).
"""

import sys
import tempfile
from pathlib import Path

from fismc.blocks.controller_io import ERRORS_AND_ESTIMATE, compiled_controller, gains
from fismc.fmu import export_fmu
from fismc.model.controllers import controller_model
from fismc.reproduction.report import markdown_table3
from fismc.reproduction.runs import case_run
from fismc.systems import CaseSpec, ControllerSpec, case, simulate


def pid_model(arm):
    """The law as CasADi: state ``z`` (the integral of theta_e), extra output ``z``."""

    def law(x, e, p, F):
        U = -p["C2"] * e["omega_e"] - p["C1"] * e["theta_e"] - p["Ki"] * x - e["d_hat"] - F
        return e["theta_e"], U, (x,)

    return controller_model("do_pid", arm, [("C1", arm.m), ("C2", arm.m), ("Ki", arm.m)],
                            arm.m, law)  # fmt: skip


def pid_block(arm, C1=4.0, C2=4.0, Ki=1.0, name="controller"):
    """The block: ``tau`` and ``Fu`` first, then ``integral`` (its state)."""
    params = gains(arm.m, C1=C1, C2=C2, Ki=Ki)
    reads = {"Fu": ERRORS_AND_ESTIMATE, "integral": ()}  # the state is read at no instant
    return compiled_controller(pid_model(arm), arm.m, name, ("integral",), ("integral",),
                               params, reads)  # fmt: skip


#: Case 6: the paper's case 5 (delta = 0.1, set B, with the observer), our controller.
SPEC = CaseSpec(6, ControllerSpec("do_pid", "DO-PID", pid_block, {6: {"Ki": 1.0}}), "B", 0.1)


def main(T=60.0):
    c = case(SPEC, T=T)
    response = simulate(c, fused=True)  # compiled whole, as the paper's cases
    run = case_run(SPEC, response)
    print(markdown_table3({5: case_run(5, simulate(case(5, T=T))), 6: run}))
    with tempfile.TemporaryDirectory() as tmp:
        fmu = export_fmu(c.system, Path(tmp) / "case6.fmu", x0=c.x0, kind="cs")
        print(f"exported {fmu.name}: {fmu.stat().st_size} bytes, no Python inside")
    return run


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 60.0)
