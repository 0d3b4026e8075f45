"""Time per evaluation of ``M, H`` of eq. (1) for the paper's arm, next to Pinocchio.

Prints our time (rigid body + buoyancy + strip-theory hydrodynamics with 8 Gauss
points per segment) from the public Python API, the compiled call alone, and
Pinocchio's ``crba`` + ``nonLinearEffects`` on the same rigid body, each at the
same 2000 distinct random states (a repeated state would time a cache, not the
work), in this process, and the ratios (issue 8 targets: <= 2x Pinocchio, the
compiled call <= 1.5 us). Run: ``python benchmarks/plant.py``.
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
    Manipulator,
    paper_arm,
)
from fismc.native.binding import NativeFunction  # noqa: E402
from fismc.native.build import _flags, library  # noqa: E402

STATES = 2000


def best_of(fn, states, repeat=7):
    """Best time per state over ``repeat`` passes through all ``states``."""

    def one_pass():
        for q, dq in states:
            fn(q, dq)

    return min(timeit.repeat(one_pass, number=1, repeat=repeat)) / len(states)


def raw_call(native, states, u_f, a_f, repeat=7):
    """Time of the C function alone through its cffi pointer: each state's inputs sit in
    buffers of their own, so a call only passes pointers."""
    from fismc.native.binding import _FFI, _address

    c = native._c
    res, iw, w = native._pointers[1:]
    args = []
    for q, dq in states:
        inputs = [np.ascontiguousarray(v, dtype=float) for v in (q, dq, u_f, a_f)]
        inputs.append(native._inputs[4])  # the arm's numbers
        spare = len(native._arg) - len(inputs)
        ptrs = _FFI.new("double*[]", [_address(v) for v in inputs] + [_FFI.NULL] * spare)
        args.append((ptrs, inputs))

    def one_pass():
        for arg, _ in args:
            c(arg, res, iw, w, 0)

    return min(timeit.repeat(one_pass, number=1, repeat=repeat)) / len(states)


def main():
    params = paper_arm(n_gauss=8)
    arm = Manipulator(params)
    model = build(params)
    data = model.createData()
    rng = np.random.default_rng(8)
    states = [(rng.uniform(-np.pi, np.pi, 6), rng.uniform(-1.0, 1.0, 6)) for _ in range(STATES)]
    u_f, a_f = CURRENT_VELOCITY, CURRENT_ACCELERATION
    compiled = arm._native["mass_bias"]
    arm.mass_and_bias(*states[0], u_f, a_f)  # build or load the compiled model

    ours = best_of(lambda q, dq: arm.mass_and_bias(q, dq, u_f, a_f), states)
    call = best_of(lambda q, dq: compiled(q, dq, u_f, a_f), states)
    raw = raw_call(compiled, states, u_f, a_f) if compiled.compiled else float("nan")
    # the same function built as the simulation libraries are (-O1, no x86-64-v3)
    plain_lib = library("fismc_dynamics_bench_plain", [compiled.fn])
    plain = NativeFunction(compiled.fn, plain_lib, {"arm": compiled._inputs[4]})
    raw_plain = raw_call(plain, states, u_f, a_f) if plain.compiled else float("nan")
    pino = best_of(
        lambda q, dq: (pin.crba(model, data, q), pin.nonLinearEffects(model, data, q, dq)), states
    )
    where = "compiled C" if compiled.compiled else "CasADi virtual machine (no compiler)"
    print(f"{STATES} distinct random states; the model runs in {where}")
    print(
        f"fismc M, H (rigid + buoyancy + hydro, {arm.bodies.pt_w.size} strip points): "
        f"{ours * 1e6:7.2f} us  (Manipulator.mass_and_bias)"
    )
    print(f"  of which the compiled function through cffi:          {call * 1e6:7.2f} us")
    print(f"  the bare cffi call, inputs already in its buffers:    {raw * 1e6:7.2f} us"
          f"  (target <= 1.5; flags {' '.join(_flags(True))})")  # fmt: skip
    print(f"  the same, built -O1 as the simulation libraries:      {raw_plain * 1e6:7.2f} us")
    print(f"pinocchio crba + nonLinearEffects (rigid only):        {pino * 1e6:7.2f} us")
    print(f"ratio fismc / pinocchio: {ours / pino:.2f}  (target <= 2)")


if __name__ == "__main__":
    main()
