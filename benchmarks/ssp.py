"""Case 5 as an SSP of seven FMUs: E_t against the communication step, and the wall time.

Exports case 5 (300 s) with `fismc.fmu.export_ssp`, co-simulates it with our master
(`read_ssp` + `cosimulate`) at communication steps from 0.1 s to 0.001 s, and prints
E_t of eq. (19) beside the fused loop's (`simulate(case(5))`), with the wall time of
each run. ``--fmpy`` also runs fmpy's SSP master at the steps of 0.01 s and up (its
record, after each step under the time before, taken as fmpy gives it).
Every signal of Fig. 2 crosses between FMUs, so each is held over a step: E_t moves
from the fused loop's value at first order in the step (`fismc.fmu.ssp`).
Run: ``python benchmarks/ssp.py [--fmpy]``.
"""

import argparse
import tempfile
import time
from pathlib import Path

from fismc.analysis import table3_metrics
from fismc.fmu import cosimulate, export_ssp, fmpy_master, read_ssp, unprefixed
from fismc.systems import case, simulate

STEPS = (0.1, 0.05, 0.01, 0.005, 0.001)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmpy", action="store_true", help="also run fmpy's SSP master")
    args = parser.parse_args()
    fused = table3_metrics(simulate(case(5))).E_t
    print(f"fused loop (simulate, rk4 0.01 s): E_t = {fused:.6f} m")
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        path = export_ssp(case(5), Path(tmp) / "case5.ssp")
        print(f"export of the SSP (7 FMUs): {time.perf_counter() - start:.1f} s")
        print("master  step (s)   E_t (m)   E_t - fused (m)   wall (s)")
        for h in STEPS:
            runs = [("fismc", lambda h=h: unprefixed(cosimulate(read_ssp(path), 300.0, h,
                                                                t_out=max(h, 0.1))))]  # fmt: skip
            if args.fmpy and h >= 0.01:
                runs.append(("fmpy", lambda h=h: unprefixed(fmpy_master(path, 300.0, h))))
            for name, run in runs:
                start = time.perf_counter()
                try:
                    E_t = table3_metrics(run()).E_t
                    text = f"{E_t:9.6f}   {E_t - fused:+.2e}"
                except Exception as exc:  # a step too long for the loop: it diverges
                    text = f"failed: {str(exc)[:60]}"
                print(f"{name:6s}  {h:8.3f}   {text}   {time.perf_counter() - start:8.1f}",
                      flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
