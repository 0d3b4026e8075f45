"""Time per evaluation of ``M, H`` of eq. (1) for the paper's arm, next to Pinocchio.

Prints our time (rigid body + buoyancy + strip-theory hydrodynamics with 8 Gauss
points per segment) from the public Python API, the same compiled function called
from Python with its outputs already allocated, and alone in a C loop (a harness
this script compiles, timing with ``clock_gettime``); and Pinocchio's ``crba`` +
``nonLinearEffects`` on the same rigid body. Each runs at the same 2000 distinct
random states (a repeated state would time a cache, not the work), in this process,
and the ratios are printed (issue 8 targets: <= 2x Pinocchio, the compiled call
<= 1.5 us). Run: ``python benchmarks/plant.py``.
"""

import ctypes
import sys
import tempfile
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
from fismc.manipulator.model import _compiled  # noqa: E402
from fismc.model.layout import arm_layout  # noqa: E402
from fismc.native.build import _compile, _flags, library  # noqa: E402

STATES = 2000

#: Calls a CasADi function at each of n states (q, dq rows of 12), best of `repeat` passes.
HARNESS = r"""
#include <time.h>
typedef int (*fn_t)(const double**, double**, long long*, double*, int);
double best_ns(void* f, long long n, const double* states, const double** fixed,
               double* M, double* H, long long* iw, double* w, int repeat) {
  const double* arg[64] = {0};
  double* res[64] = {M, H};
  double best = 1e300;
  for (int i = 2; i < 5; i++) arg[i] = fixed[i - 2];
  for (int r = 0; r < repeat; r++) {
    struct timespec a, b;
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (long long k = 0; k < n; k++) {
      arg[0] = states + 12 * k;
      arg[1] = states + 12 * k + 6;
      ((fn_t)f)(arg, res, iw, w, 0);
    }
    clock_gettime(CLOCK_MONOTONIC, &b);
    double ns = (b.tv_sec - a.tv_sec) * 1e9 + (b.tv_nsec - a.tv_nsec);
    if (ns < best) best = ns;
  }
  return best / n;
}
"""


def best_of(fn, states, repeat=7):
    """Best time per state over ``repeat`` passes through all ``states``."""

    def one_pass():
        for q, dq in states:
            fn(q, dq)

    return min(timeit.repeat(one_pass, number=1, repeat=repeat)) / len(states)


def c_loop(harness, lib, native, states, u_f, a_f, arm_vector, repeat=51):
    """Seconds per call of ``native``'s C function in the harness's loop over ``states``,
    and its ``M, H`` at the last state."""
    c = getattr(lib, native.name)
    sizes = [ctypes.c_longlong() for _ in range(4)]
    getattr(lib, f"{native.name}_work")(*(ctypes.byref(v) for v in sizes))
    iw = np.zeros(max(sizes[2].value, 1), dtype=np.int64)
    w = np.zeros(max(sizes[3].value, 1))
    flat = np.ascontiguousarray(np.concatenate([np.concatenate(s) for s in states]))
    fixed = [np.ascontiguousarray(v, dtype=float) for v in (u_f, a_f, arm_vector)]
    pointers = (ctypes.c_void_p * 3)(*(v.ctypes.data for v in fixed))
    M, H = np.zeros(36), np.zeros(6)
    run = harness.best_ns
    run.restype = ctypes.c_double
    run.argtypes = [ctypes.c_void_p, ctypes.c_longlong] + [ctypes.c_void_p] * 6 + [ctypes.c_int]
    address = ctypes.cast(c, ctypes.c_void_p).value
    data = (flat, pointers, M, H, iw, w)
    ptrs = [ctypes.addressof(v) if isinstance(v, ctypes.Array) else v.ctypes.data for v in data]
    return run(address, len(states), *ptrs, repeat) * 1e-9, M.reshape(6, 6, order="F"), H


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
    layout, arm_vector = arm_layout(arm)

    ours = best_of(lambda q, dq: arm.mass_and_bias(q, dq, u_f, a_f), states)
    M, H = np.empty((6, 6), order="F"), np.empty((6, 1), order="F")
    kernel = compiled._kernel
    call = best_of(lambda q, dq: kernel(q, dq, u_f, a_f, M, H), states) if kernel else np.nan
    pino = best_of(
        lambda q, dq: (pin.crba(model, data, q), pin.nonLinearEffects(model, data, q, dq)), states
    )
    where = "compiled C" if compiled.compiled else "CasADi virtual machine (no compiler)"
    print(f"{STATES} distinct random states; the model runs in {where}")
    print(
        f"fismc M, H (rigid + buoyancy + hydro, {arm.bodies.pt_w.size} strip points): "
        f"{ours * 1e6:7.2f} us  (Manipulator.mass_and_bias)"
    )
    print(f"  the compiled function called from Python, outputs given: {call * 1e6:7.2f} us")
    if compiled.compiled:
        fast_lib = _compiled(layout)[1]  # the library the public API calls
        plain_lib = library("fismc_dynamics_bench_plain", [compiled.fn])
        with tempfile.TemporaryDirectory() as tmp:
            target = Path(tmp, "harness.so")
            _compile(HARNESS, target, ("-O2",))
            harness = ctypes.CDLL(str(target))
            loop, *last = c_loop(harness, fast_lib, compiled, states, u_f, a_f, arm_vector)
            plain, *_ = c_loop(harness, plain_lib, compiled, states, u_f, a_f, arm_vector)
        for got, want in zip(last, arm.mass_and_bias(*states[-1], u_f, a_f), strict=True):
            np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-9)  # the loop did the work
        print(f"  the compiled function alone, in a C loop:               {loop * 1e6:7.2f} us"
              f"  (target <= 1.5; flags {' '.join(_flags(True))})")  # fmt: skip
        print(f"  the same, built -O1 as the simulation libraries:        {plain * 1e6:7.2f} us")
    print(f"pinocchio crba + nonLinearEffects (rigid only):            {pino * 1e6:7.2f} us")
    print(f"ratio fismc / pinocchio: {ours / pino:.2f}  (target <= 2)")


if __name__ == "__main__":
    main()
