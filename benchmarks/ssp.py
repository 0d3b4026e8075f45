"""Case 5 as an SSP of seven FMUs: E_t against the communication step, and the wall time.

Exports case 5 (300 s) with `fismc.fmu.export_ssp`, co-simulates it with our master
(`read_ssp` + `cosimulate`) at communication steps from 0.1 s to 0.001 s, and prints
E_t of eq. (19) beside the fused loop's (`simulate(case(5))`), with the wall time of
each run. ``--fmpy`` also runs fmpy's SSP master at the steps of 0.01 s and up.

E_t here samples t = 0.1, 0.2, ..., 300 s (Table 3 samples 0, ..., 299.9 s): fmpy's
master records the values after each step under the time before it, and its first
record holds the outputs after a step from zero inputs (its connectors start at 0), so
each of its values is taken at the time it belongs to, and none at t = 0.
Every signal of Fig. 2 crosses between FMUs, so each is held over a step: E_t moves
from the fused loop's value at first order in the step (`fismc.fmu.ssp`).
Run: ``python benchmarks/ssp.py [--fmpy]``.
"""

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from fismc.fmu import cosimulate, export_ssp, fmpy_master, read_ssp, unprefixed
from fismc.systems import case, simulate

STEPS = (0.1, 0.05, 0.01, 0.005, 0.001)
SAMPLES = 0.1 * np.arange(1, 3001)


def _E_t(response, shift=0.0):
    """E_t of eq. (19) over `SAMPLES`, the response's times moved by ``shift``."""
    time, outputs = np.asarray(response.time) + shift, np.asarray(response.outputs)

    def at(name):
        rows = [response.output_labels.index(f"{name}[{i}]") for i in range(3)]
        return np.array([np.interp(SAMPLES, time, outputs[r]) for r in rows])

    return float(np.sqrt(np.sum(np.mean((at("p") - at("p_d")) ** 2, axis=1))))


def _ours(path, h):
    response = cosimulate(read_ssp(path), 300.0, h, t_out=max(h, 0.1))
    return _E_t(unprefixed(response))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmpy", action="store_true", help="also run fmpy's SSP master")
    args = parser.parse_args()
    fused = _E_t(simulate(case(5), t_out=0.1))
    print(f"fused loop, simulate(case(5)): E_t = {fused:.6f} m")
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        path = export_ssp(case(5), Path(tmp) / "case5.ssp")
        print(f"export of the SSP (7 FMUs): {time.perf_counter() - start:.1f} s")
        print("master  step (s)   E_t (m)   E_t - fused (m)   wall (s)")
        for h in STEPS:
            runs = [("fismc", lambda h=h: _ours(path, h))]
            if args.fmpy and h >= 0.01:
                runs.append(("fmpy", lambda h=h: _E_t(unprefixed(fmpy_master(path, 300.0, h)), h)))
            for name, run in runs:
                start = time.perf_counter()
                try:
                    E_t = run()
                    text = f"{E_t:9.6f}   {E_t - fused:+.2e}"
                except Exception as exc:  # a step too long for the loop: it diverges
                    text = f"failed: {str(exc)[:60]}"
                print(f"{name:6s}  {h:8.3f}   {text}   {time.perf_counter() - start:8.1f}",
                      flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
