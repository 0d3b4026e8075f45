"""Case 5 under actuator saturation: what each torque limit does over the paper's 300 s.

The saturation example of docs/blocks.md puts a symmetric clip between the FISMC and the plant.
This script runs the same loop for several limits and prints, for each, how long the
commanded torque exceeded it, the largest end-effector error once the start is over
(t >= 20 s), E_t of eq. (19) and how the run ended.
Run: ``python examples/saturation.py [--limits 2.5e4,2.08e4,...]``.
"""

import argparse

import control as ct
import numpy as np

from fismc import blocks
from fismc.analysis import signal, table3_metrics
from fismc.manipulator import Manipulator, paper_arm
from fismc.systems import SimulationError, closed_loop, initial_state, rename, simulate

LIMITS = (2.5e4, 2.08e4, 2.07e4, 2.06e4, 2.05e4, 2.0e4)


def saturated_case5(arm, reference, limit, clip=np.clip):
    """Case 5 with ``tau = clip(tau_cmd, -limit, limit)`` on every joint."""
    saturation = ct.nlsys(
        None,
        lambda t, x, u, p: clip(u, -limit, limit),
        name="saturation",
        inputs=[f"tau_cmd[{i}]" for i in range(arm.m)],
        outputs=[f"tau[{i}]" for i in range(arm.m)],
    )
    controller = blocks.fismc_block(arm, **blocks.TABLE2[5])
    return closed_loop(
        reference=reference,
        plant=blocks.plant_block(arm, delta=0.1),
        controller=rename(controller, outputs={"tau": "tau_cmd"}),
        observer=blocks.observer_block(arm.m, L=0.1),
        disturbance=blocks.disturbance_block("B"),
        current=blocks.current_block(),
        end_effector=blocks.end_effector_block(arm),
        extra=[saturation],
    )


def summary(response, limit):
    """``(seconds clipped, largest error from 20 s on in m, E_t or None)`` of a response."""
    clipped = np.any(np.abs(signal(response, "tau_cmd")) > limit, axis=0)
    error = np.linalg.norm(signal(response, "p") - signal(response, "p_d"), axis=0)
    t_out = response.time[1] - response.time[0]
    e_t = table3_metrics(response).E_t if response.time[-1] >= 300.0 - 1e-9 else None
    return clipped.sum() * t_out, error[response.time >= 20.0].max(), e_t


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--limits",
        type=lambda text: [float(v) for v in text.split(",")],
        default=LIMITS,
        help="torque limits in N m, comma-separated",
    )
    args = parser.parse_args()
    arm = Manipulator(paper_arm())
    reference = blocks.reference_block(arm)
    print("limit N m   clipped s   error from 20 s, mm   E_t m     outcome")
    for limit in args.limits:
        loop = saturated_case5(arm, reference, limit)
        try:
            response, outcome = simulate(loop, 300.0, x0=initial_state(loop)), "tracks"
        except SimulationError as error:
            response, outcome = error.response, f"diverges at t = {error.time:.1f} s"
        seconds, largest, e_t = summary(response, limit)
        e_t = f"{e_t:.4f}" if e_t is not None else "-"
        print(f"{limit:9.4g}   {seconds:9.1f}   {largest * 1e3:19.2f}   {e_t:7s}   {outcome}")


if __name__ == "__main__":
    main()
