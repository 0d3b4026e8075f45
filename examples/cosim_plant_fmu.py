"""Case 5 with the plant as an FMU, co-simulated with the FISMC + DO as python-control blocks.

Exports the plant (delta = 0.1) as an FMI 2.0 Co-Simulation FMU, runs case 5
through the fixed-step master of `fismc.fmu.cosim` twice -- with the FMU, and
with the python-control plant block in its place (same communication step,
same internal RK4 step) -- and prints Table 3 (eq. 19) of both next to the
default `simulate` run of the whole loop.

Run: ``python examples/cosim_plant_fmu.py [--horizon 300] [--step 0.05]``.
"""

import argparse
import tempfile
from pathlib import Path

from fismc.analysis import table3_metrics
from fismc.fmu import BlockComponent, CoSimFmu, cosimulate, export_fmu, split
from fismc.systems import case, simulate

KEYS = ("E_x", "E_y", "E_z", "E_t", "E_d")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--horizon", type=float, default=60.0, help="simulated time, s")
    parser.add_argument("--step", type=float, default=0.05, help="communication step, s")
    args = parser.parse_args()
    T, h = args.horizon, args.step
    n = int(round(T / 0.1))
    c = case(5, T=T)
    plant, plant_x0, rest, rest_x0 = split(c.system, c.x0, "plant")
    control = BlockComponent(rest, rest_x0, step=h)
    with tempfile.TemporaryDirectory() as tmp:
        path = export_fmu("plant", Path(tmp) / "plant.fmu", {"delta": 0.1}, step=h)
        with CoSimFmu(path) as fmu:
            rows = {
                "master, plant FMU": table3_metrics(
                    cosimulate([control, fmu], T, h, t_out=0.1), n=n
                )
            }
    rows["master, plant block"] = table3_metrics(
        cosimulate([control, BlockComponent(plant, plant_x0, step=h)], T, h, t_out=0.1), n=n
    )
    rows["simulate (default)"] = table3_metrics(simulate(c), n=n)
    print(f"case 5, {T:g} s, communication step {h:g} s\n")
    print(f"{'run':22}" + "".join(f"{k:>10}" for k in KEYS))
    for name, row in rows.items():
        print(f"{name:22}" + "".join(f"{getattr(row, k):10.6f}" for k in KEYS))
    fmu_row, block_row, ref = rows.values()
    diff = max(abs(getattr(fmu_row, k) / getattr(block_row, k) - 1) for k in KEYS)
    off = max(abs(getattr(block_row, k) / getattr(ref, k) - 1) for k in KEYS)
    print(f"\nFMU vs block in the master: largest relative difference {diff:.2e}")
    print(
        f"master vs simulate: largest relative difference {off:.1%} (the zero-order hold "
        f"delays tau and theta by up to {h:g} s)"
    )


if __name__ == "__main__":
    main()
