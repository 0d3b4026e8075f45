"""The user's own block beside fismc's: the saturation loop of docs/blocks.md, 300 s.

Prints, measured in this process, each run at its own delta (distinct inputs, so no
cache of a previous run's numbers is timed), as ratios to the fused case 5 at the
same setting (RK4, dt = 0.05 s):
- the saturation traced by CasADi and compiled into the fused loop (issue 39 target:
  <= 3x);
- the saturation kept in Python (it converts its input to floats, so it cannot be
  traced): the other blocks in compiled segments around it (`fismc.systems.partial`;
  target <= 5x), and on the generic path (every block called from Python);
- ``simulate_batch`` of ``--runs`` traced saturation loops on all CPUs against one
  thread.

Run: ``python benchmarks/own_blocks.py [--runs N]``.
"""

import argparse
import importlib.util
import os
import time
from pathlib import Path

import numpy as np

from fismc import blocks
from fismc.manipulator import Manipulator, paper_arm
from fismc.systems import case, initial_state, simulate, simulate_batch

ARM = Manipulator(paper_arm())
T = 300.0
LIMIT = 2.08e4


def clip_in_python(u, low, high):
    """``np.clip`` that CasADi cannot trace (it converts its input to floats)."""
    return np.clip(np.asarray(u, dtype=float), low, high)


def saturation_loop(clip):
    """docs/blocks.md's loop (examples/saturation.py): case 5 with a saturation of its own."""
    example = Path(__file__).parent.parent / "examples" / "saturation.py"
    spec = importlib.util.spec_from_file_location("saturation_example", example)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.saturated_case5(ARM, blocks.reference_block(ARM, horizon=T), LIMIT, clip)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=200)
    runs = parser.parse_args().runs
    deltas = iter(np.linspace(0.0, 0.2, 1000))
    kinds = {"traced": np.clip, "python": clip_in_python}
    for fn in kinds.values():  # build or load the compiled libraries
        loop = saturation_loop(fn)
        simulate(loop, 1.0, x0=initial_state(loop))
    simulate(case(5, T=1.0))

    def best(make, repeat=3, **options):
        """The shortest of ``repeat`` runs, each of a fresh system at a new delta."""
        times = []
        for _ in range(repeat):
            system, x0 = make()
            start = time.perf_counter()
            run = simulate(system, T, x0=x0, params={"delta": float(next(deltas))}, **options)
            times.append(time.perf_counter() - start)
        return min(times), run

    def paper():
        c = case(5, T=T)
        return c.system, c.x0

    def loop_of(kind):
        def make():
            loop = saturation_loop(kinds[kind])
            return loop, initial_state(loop)

        return make

    fused, _ = best(paper)
    traced, run = best(loop_of("traced"))
    partial, partly = best(loop_of("python"))
    generic, _ = best(loop_of("python"), repeat=1, fused=False)
    print(f"case 5, {T:g} s, RK4 dt = 0.05 s, fused: {fused:.3f} s")
    print(f"saturation traced, fused:           {traced:7.3f} s  {traced / fused:5.1f}x  "
          f"(target <= 3x; {run.blocks['saturation']})")  # fmt: skip
    how = f"{partly.blocks['saturation']}, plant {partly.blocks['plant']}"
    print(f"saturation in Python, partly fused: {partial:7.3f} s  {partial / fused:5.1f}x  "
          f"(target <= 5x; {how})")  # fmt: skip
    print(f"saturation in Python, generic path: {generic:7.3f} s  {generic / fused:5.1f}x")

    loop = saturation_loop(np.clip)
    x0 = initial_state(loop)
    params = [{"delta": float(d)} for d in np.random.default_rng(0).uniform(0, 0.2, runs)]
    start = time.perf_counter()
    simulate_batch(loop, 60.0, params=params, x0=x0)
    every = time.perf_counter() - start
    start = time.perf_counter()
    simulate_batch(loop, 60.0, params=[{"delta": p["delta"] + 1e-9} for p in params], x0=x0,
                   workers=1)  # fmt: skip
    one = time.perf_counter() - start
    print(
        f"simulate_batch, {runs} traced saturation loops of 60 s: {every:.2f} s on "
        f"{os.cpu_count()} CPUs, {one:.2f} s on one thread ({one / every:.2f}x)"
    )


if __name__ == "__main__":
    main()
