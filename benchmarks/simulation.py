"""Wall time of the paper's 300-s case 5, fused and generic, and of a batch of runs.

Prints, measured in this process on this machine:
- case 5 over 300 s at the default setting (RK4, dt = 0.05 s) on the fused path, cold
  (its reference tabulated) and warm (the table kept), and on the generic path, cold
  and warm likewise (issue 8 targets: <= 0.1 s fused, <= 1.0 s generic);
- ``simulate(case(5))`` on a fresh case (its reference's IK tabulated in the call, in
  compiled code) against the fused rerun of a case whose table is kept, each run at its
  own delta (issue 24 target: <= 2x);
- a 60-s digital case 5 (controller and observer sampled every 0.1 s, fused) against
  its continuous twin, each at its own delta (issue 24 target: <= 3x);
- ``simulate_batch`` of ``--runs`` runs of 60 s of case 5 with delta drawn in [0, 0.2]
  and a random current, on all CPUs and on one thread (target: 1,000 runs <= 10 s).

Run: ``python benchmarks/simulation.py [--runs N]``.
"""

import argparse
import time

import numpy as np

from fismc.systems import case, digital_case, simulate, simulate_batch


def timed(fn):
    start = time.perf_counter()
    out = fn()
    return time.perf_counter() - start, out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=1000)
    runs = parser.parse_args().runs
    simulate(case(5, T=1.0))  # build or load the compiled loop
    c = case(5)
    cold, _ = timed(lambda: simulate(c))
    warm = min(timed(lambda: simulate(c))[0] for _ in range(3))
    fresh = case(5)  # a reference of its own: its IK is solved in the run
    generic_cold, _ = timed(lambda: simulate(fresh, fused=False))
    generic = min(timed(lambda: simulate(fresh, fused=False))[0] for _ in range(2))
    print("case 5, 300 s, RK4 dt = 0.05 s:")
    print(f"  fused, reference tabulated in the run: {cold:7.3f} s")
    print(f"  fused, table kept (warm):              {warm:7.3f} s   (target <= 0.1 s)")
    print(f"  generic path, reference solved in the run: {generic_cold:7.3f} s")
    print(f"  generic path, reference kept (warm):   {generic:7.3f} s   (target <= 1.0 s)")
    print(f"  generic / fused warm: {generic / warm:.1f}x")

    deltas = iter(np.linspace(0.0, 0.2, 40))

    def at_a_new_delta(system, **options):
        return lambda: simulate(system, params={"delta": float(next(deltas))}, **options)

    fresh = min(timed(lambda: simulate(case(5), params={"delta": float(next(deltas))}))[0]
                for _ in range(3))  # fmt: skip
    rerun = min(timed(at_a_new_delta(c))[0] for _ in range(3))
    print(
        f"  fresh case, IK tabulated in the call:  {fresh:7.3f} s, {fresh / rerun:.2f}x the "
        f"fused rerun ({rerun:.3f} s; target <= 2x)"
    )
    sampled, twin = digital_case(5, 0.1, T=60.0), case(5, T=60.0)
    simulate(sampled), simulate(twin)  # compile, and tabulate each one's reference
    digital = min(timed(at_a_new_delta(sampled))[0] for _ in range(3))
    continuous = min(timed(at_a_new_delta(twin))[0] for _ in range(3))
    print(
        f"60 s of case 5 sampled every 0.1 s (fused): {digital:7.3f} s, "
        f"{digital / continuous:.2f}x its continuous twin ({continuous:.3f} s; target <= 3x)"
    )

    rng = np.random.default_rng(12)
    params = [
        {"delta": float(rng.uniform(0.0, 0.2)),
         "current_velocity": rng.uniform(-0.2, 0.2, 3).tolist(),
         "current_acceleration": rng.uniform(-0.02, 0.02, 3).tolist()}
        for _ in range(runs)
    ]  # fmt: skip
    batch = case(5, T=60.0)
    table, _ = timed(lambda: simulate_batch(batch, params=params[:1]))
    wall, out = timed(lambda: simulate_batch(batch, params=params))
    one, _ = timed(lambda: simulate_batch(batch, params=params[: max(1, runs // 10)], workers=1))
    one *= runs / max(1, runs // 10)
    failed = sum(not r.success for r in out)
    print(f"simulate_batch, {runs} runs x 60 s of case 5 (delta in [0, 0.2], random current):")
    print(f"  the first call (tabulates the reference): {table:7.3f} s")
    print(f"  all CPUs: {wall:7.2f} s   (target for 1,000 runs: <= 10 s), {failed} failed")
    print(f"  one thread (from a tenth of the runs): {one:7.2f} s, speed-up {one / wall:.2f}x")


if __name__ == "__main__":
    main()
