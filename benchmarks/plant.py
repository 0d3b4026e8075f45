"""Time per evaluation of ``M, H`` of eq. (1) for the paper's arm, next to Pinocchio.

Prints our time (rigid body + buoyancy + strip-theory hydrodynamics with 8 Gauss
points per segment) and Pinocchio's ``crba`` + ``nonLinearEffects`` on the same
rigid body, both through their Python entry points, in this process, and the
ratio (target: <= 10). Run: ``python benchmarks/plant.py``.
"""

import sys
import timeit
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import pinocchio as pin  # noqa: E402
from pinocchio_oracle import build  # noqa: E402

from fismc.manipulator import (  # noqa: E402
    CURRENT_ACCELERATION,
    CURRENT_VELOCITY,
    THETA0_PAPER,
    Manipulator,
    paper_arm,
)


def best_of(fn, number=20000, repeat=7):
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


def main():
    params = paper_arm(n_gauss=8)
    arm = Manipulator(params)
    model = build(params)
    data = model.createData()
    q = THETA0_PAPER + 0.1
    dq = np.full(6, 0.2)
    u_f, a_f = CURRENT_VELOCITY, CURRENT_ACCELERATION
    arm.mass_and_bias(q, dq, u_f, a_f)  # compile / load the cache

    ours = best_of(lambda: arm.mass_and_bias(q, dq, u_f, a_f))
    pino = best_of(lambda: (pin.crba(model, data, q), pin.nonLinearEffects(model, data, q, dq)))
    print(
        f"fismc M, H (rigid + buoyancy + hydro, {arm.bodies.pt_w.size} strip points): "
        f"{ours * 1e6:7.2f} us"
    )
    print(f"pinocchio crba + nonLinearEffects (rigid only):        {pino * 1e6:7.2f} us")
    print(f"ratio fismc / pinocchio: {ours / pino:.2f}  (target <= 10)")


if __name__ == "__main__":
    main()
