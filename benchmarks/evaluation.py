"""Time per right-hand-side evaluation of a case's closed loop: ours vs python-control.

``InterconnectedSystem._rhs`` resolves the static signals by repeated passes;
`fismc.systems.Evaluator` schedules each block once (twice for the plant). Prints
both times for case 5, measured in this process, their ratio, and the wall time
of one 300 s case at the default setting.
Run: ``python benchmarks/evaluation.py``.
"""

import time
import timeit

import numpy as np

from fismc.systems import Evaluator, case, simulate


def main():
    c = case(5)
    ev = Evaluator(c.system)
    none = np.zeros(0)
    # distinct times and states, so that no cache inside the blocks is hit between calls
    run = simulate(c, T=50.0, t_out=0.05)
    points = [(float(t), np.array(x)) for t, x in zip(run.time, run.states.T, strict=True)]
    c.system._update_params(None)

    def per_call(fn, repeat=5):
        return min(
            timeit.repeat(lambda: [fn(t, x, none) for t, x in points], number=1, repeat=repeat)
        ) / len(points)

    ours = per_call(ev.evaluate)
    theirs = per_call(c.system._rhs, repeat=2)
    print(f"python-control InterconnectedSystem._rhs: {theirs * 1e6:8.1f} us per call")
    print(f"fismc Evaluator.evaluate:                 {ours * 1e6:8.1f} us per call")
    print(f"ratio: {theirs / ours:.1f}x faster")
    start = time.perf_counter()
    simulate(c)
    print(
        f"case 5, 300 s at the default setting (RK4, dt = 0.05 s): "
        f"{time.perf_counter() - start:.1f} s wall (target <= 10 s)"
    )


if __name__ == "__main__":
    main()
