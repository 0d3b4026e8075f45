"""Build, compile and call time of an m-link arm's model (eq. 1), m = 2 ... 96.

For each m, a fresh cache folder, then `fismc.manipulator.Manipulator` of an arm of
m equal links (alpha 0.3 rad, a = d = 0.1 m): the CasADi expressions (built by
composite inertias, `fismc.model.dynamics`), their C and its compilation, timed
apart; then ``mass_and_bias`` at 200 distinct random states. It prints each
figure, and the growth exponent between successive m (issue 29: at most 2 for the
build); and the first call of the chain's kinematics (``jacobian_dot``), which compiles
its straight-line code, O(m). Run: ``python benchmarks/scale.py [m ...]``.
"""

import os
import sys
import tempfile
import time
import timeit

import numpy as np

from fismc.manipulator import ArmParameters, Manipulator
from fismc.manipulator.bodies import link_bodies
from fismc.model.dynamics import build_dynamics
from fismc.model.layout import ArmLayout

STATES = 200


def arm(m):
    return ArmParameters(alpha=np.full(m, 0.3), a=np.full(m, 0.1), d=np.full(m, 0.1))


def measure(m):
    params = arm(m)
    bodies = link_bodies(params)
    layout = ArmLayout(m, tuple(map(int, bodies.seg_link)), tuple(map(int, bodies.seg_points)))
    start = time.perf_counter()
    functions = build_dynamics(layout)
    build = time.perf_counter() - start
    operations = sum(fn.n_instructions() for fn in functions.values())
    with tempfile.TemporaryDirectory() as cache:
        os.environ["FISMC_CACHE"] = cache
        start = time.perf_counter()
        manipulator = Manipulator(params)
        total = time.perf_counter() - start
    rng = np.random.default_rng(m)
    states = rng.uniform(-1, 1, (STATES, 2, m))
    u_f, a_f = np.array([0.1, 0, 0]), np.array([0.01, 0, 0])
    calls = iter(states)

    def call():
        q, dq = next(calls)
        manipulator.mass_and_bias(q, dq, u_f, a_f)

    per_call = timeit.timeit(call, number=STATES) / STATES
    with tempfile.TemporaryDirectory() as cache:
        os.environ["FISMC_CACHE"] = cache
        start = time.perf_counter()
        manipulator.jacobian_dot(states[0, 0], states[0, 1])
        chain = time.perf_counter() - start
    return build, total, operations, per_call, chain


def main(ms):
    print(f"{'m':>4} {'operations':>11} {'build s':>8} {'build+compile s':>16} {'call us':>8} "
          f"{'kinematics s':>13}")  # fmt: skip
    rows = []
    for m in ms:
        build, total, operations, per_call, chain = measure(m)
        rows.append((m, operations, build, total))
        print(f"{m:>4} {operations:>11} {build:>8.2f} {total:>16.2f} {per_call * 1e6:>8.1f} "
              f"{chain:>13.2f}", flush=True)  # fmt: skip
    print("growth exponent between successive m (operations, build+compile):")
    for (m0, n0, _, t0), (m1, n1, _, t1) in zip(rows, rows[1:], strict=False):
        ratio = np.log(m1 / m0)
        print(f"  {m0:>3} -> {m1:<3} {np.log(n1 / n0) / ratio:5.2f} {np.log(t1 / t0) / ratio:5.2f}")


if __name__ == "__main__":
    main([int(m) for m in sys.argv[1:]] or [2, 6, 12, 24, 48, 96])
