"""Wall time of the case-5 FMU over 300 s in fmpy, next to `simulate` (fused) in this process.

Exports case 5 as an FMI 2.0 FMU (RK4 step 0.05 s, as `simulate`'s default), runs it in
fmpy as co-simulation at a 0.1 s communication step, and prints both wall times and the
largest difference of the end-effector position (issue 9's target: <= 1 s).
Run: ``python benchmarks/fmu.py``.
"""

import tempfile
import time
from pathlib import Path

import fmpy
import numpy as np

from fismc.fmu import export_fmu
from fismc.systems import case, simulate


def main():
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        path = export_fmu("case5", Path(tmp) / "case5.fmu", step=0.05)
        exported = time.perf_counter() - start
        labels = ["p[0]", "p[1]", "p[2]"]
        start = time.perf_counter()
        result = fmpy.simulate_fmu(str(path), stop_time=300.0, step_size=0.1,
                                   output_interval=0.1, output=labels)  # fmt: skip
        fmu_wall = time.perf_counter() - start
    c = case(5)
    simulate(c)  # the reference table, once
    start = time.perf_counter()
    reference = simulate(c)
    ours = time.perf_counter() - start
    rows = [reference.output_labels.index(n) for n in labels]
    diff = np.abs(np.array([result[n] for n in labels]) - reference.outputs[rows]).max()
    print(f"export of case 5 (generate and compile): {exported:6.2f} s")
    print(f"case 5, 300 s, CS FMU in fmpy (0.1 s communication step): {fmu_wall:6.3f} s"
          "  (target <= 1 s)")  # fmt: skip
    print(f"case 5, 300 s, simulate on the fused path:              {ours:6.3f} s")
    print(f"largest difference of p between them: {diff:.2e} m")


if __name__ == "__main__":
    main()
