"""Convergence of the Table 3 metrics (eq. 19) of cases 1 and 5 with the solver step.

For Euler and RK4 and dt from the paper's 0.1 s down, prints E_x..E_d of each
run, its largest relative difference from the finest RK4 run, and the wall time
of each 300 s case. The default setting of `fismc.systems.SolverOptions` is
chosen from this table (within 2 % of the converged values).
Run: ``python benchmarks/convergence.py [--quick]``.
"""

import argparse
import time
from concurrent.futures import ProcessPoolExecutor

from fismc.analysis import table3_metrics
from fismc.systems import SolverOptions, case, simulate

STEPS = {"rk4": (0.1, 0.05, 0.025, 0.01, 0.005), "euler": (0.1, 0.05, 0.01, 0.005, 0.0025)}
KEYS = ("E_x", "E_y", "E_z", "E_t", "E_d")


def run(job):
    number, method, dt, T = job
    c = case(number, T=T)
    start = time.perf_counter()
    try:
        row = table3_metrics(simulate(c, method=method, dt=dt), n=int(round(T / 0.1)))
        values = row.as_dict()
    except Exception as exc:  # a step too coarse may diverge: show it, keep going
        values = {"error": f"{type(exc).__name__}: {exc}"[:60]}
    return job, values, time.perf_counter() - start


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="100 s instead of 300 s")
    args = parser.parse_args()
    T = 100.0 if args.quick else 300.0
    jobs = [(n, m, dt, T) for n in (1, 5) for m in STEPS for dt in STEPS[m]]
    with ProcessPoolExecutor(max_workers=2) as pool:
        results = {job: (vals, wall) for job, vals, wall in pool.map(run, jobs)}
    default = SolverOptions()
    print(f"horizon {T:g} s; default: {default.method} dt = {default.dt} s")
    for n in (1, 5):
        ref, _ = results[(n, "rk4", STEPS["rk4"][-1], T)]
        print(f"\ncase {n}  (reference: rk4 dt = {STEPS['rk4'][-1]})")
        print(
            f"{'method':6} {'dt':>7} "
            + " ".join(f"{k:>9}" for k in KEYS)
            + "  max rel.diff  wall s"
        )
        for m in STEPS:
            for dt in STEPS[m]:
                vals, wall = results[(n, m, dt, T)]
                if "error" in vals:
                    print(f"{m:6} {dt:7.4f} {vals['error']}")
                    continue
                diff = max(abs(vals[k] / ref[k] - 1) for k in KEYS)
                cells = " ".join(f"{vals[k]:9.6f}" for k in KEYS)
                print(f"{m:6} {dt:7.4f} {cells}  {100 * diff:10.2f} %  {wall:6.1f}")
    _, _, wall = run((5, default.method, default.dt, T))
    print(
        f"\ncase 5 at the default setting, alone on one core: {wall:.1f} s wall for {T:g} s "
        "(target <= 10 s for 300 s)"
    )


if __name__ == "__main__":
    main()
