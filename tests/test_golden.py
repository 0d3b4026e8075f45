"""Table 3 pinned: a regression guard on the whole loop (``tests/data/golden_table3.json``).

The numbers are fismc's own runs at the default solver (rk4, dt = 0.05 s), not the
paper's; they move only with a change of the model or the solver, and an update
must give its reason in the commit. Measured spread between runs and processes:
bit-identical (tests/test_hostile.py); across the numba -> CasADi change of M, H:
<= 5.5e-9 relative; across the CasADi port of every block and of the inverse kinematics
(which now iterates past its 1e-12 tolerance to round-off): <= 8.5e-7 at 300 s (case 1),
<= 7e-9 for the others, and 5.8e-6 on the 20-s E_x of case 1 (a 1.3e-5 m error, moved by
7e-11 m), where the observer's sign amplifies round-off most. Renewed when the reference
moved into one compiled loop (``fismc/native/c/reference.h``, issue 24): its Hermite
seed is now ``s * s * s`` (was ``s**3``) and the Newton polish stops once the pose error is
below 1e-12, so theta_d moved within that tolerance; Table 3 moved by <= 1.3e-7 relative
(E_d of case 1 over 300 s), 3.7e-8 for case 2 (no observer; the 20-s E_z).

Why the pin cannot be tighter than the arithmetic: the observer of cases 1, 3, 4 and 5
starts with its error at zero, where the sign terms of eq. (8) take the sign of
round-off. A start moved by 1e-14 moves their Table 3 by up to 1e-2 relative, that of
case 2 (no observer) by ~2e-12 (``benchmarks/roundoff.py``). So these numbers hold for
this model's arithmetic only: a change of it (a sum associated otherwise, another
compiler) may move them by as much, and the pin must then be renewed with its reason.
"""

import json
from pathlib import Path

import pytest

from fismc.analysis import table3_metrics
from fismc.systems import case, simulate

GOLDEN = json.loads((Path(__file__).parent / "data" / "golden_table3.json").read_text())


def assert_row(row, expected):
    for key, value in expected.items():
        if value is None:
            assert getattr(row, key) is None, key
        else:
            assert getattr(row, key) == pytest.approx(value, rel=1e-6), key


@pytest.mark.parametrize("number", [1, 2, 3, 4, 5])
def test_a_20_s_run_of_every_case_is_pinned(number):
    assert_row(table3_metrics(simulate(case(number, T=20.0))), GOLDEN["20"][str(number)])


@pytest.mark.slow
@pytest.mark.parametrize("number", [1, 2, 3, 4, 5])
def test_table_3_of_every_case_is_pinned(number, case_response):
    assert_row(table3_metrics(case_response(number)), GOLDEN["300"][str(number)])
