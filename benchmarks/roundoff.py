"""How far Table 3 moves when the start moves by round-off: why it cannot be pinned to 1e-9.

For each case, runs the 300-s loop (rk4, dt = 0.05 s) from its own start and from
``--draws`` starts moved by ``--size`` (1e-14 by default) times a standard normal
draw in every state (seeded; `fismc.reproduction.runs.roundoff_runs`, the envelope
the claims' ties are judged by), and prints the largest relative change of
E_x, E_y, E_z, E_t over the draws. A change of the arithmetic (another association of
a sum, another compiler) moves the loop by as much as such a start does.

Issue 8 asked for Table 3 equal to the numba-era numbers within 1e-9. The cases
with the observer (1, 3, 4, 5) start with its error at zero, where the sign terms of
eq. (8) take the sign of round-off: the first step then goes one way or the other,
and the metrics follow. Case 2, without the observer, moves by about as much as its
start. Run: ``python benchmarks/roundoff.py [--draws N] [--size S]``.
"""

import argparse

from fismc.analysis import table3_metrics
from fismc.reproduction.runs import roundoff_runs
from fismc.systems import case, simulate

KEYS = ("E_x", "E_y", "E_z", "E_t")


def largest_change(row, base):
    """The largest relative change of E_x ... E_t from ``base`` to ``row``."""
    return max(abs(getattr(row, k) - getattr(base, k)) / abs(getattr(base, k)) for k in KEYS)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--draws", type=int, default=6)
    parser.add_argument("--size", type=float, default=1e-14)
    args = parser.parse_args()
    print(f"case 1-5, 300 s, rk4 dt = 0.05 s; every state of the start moved by "
          f"{args.size:g} x N(0, 1), {args.draws} draws")  # fmt: skip
    print("case  observer  largest relative change of E_x..E_t over the draws (min - max)")
    for number in range(1, 6):
        c = case(number)
        base = table3_metrics(simulate(c))
        changes = [largest_change(table3_metrics(r), base)
                   for r in roundoff_runs(c, None, args.draws, args.size)]  # fmt: skip
        observer = "yes" if base.E_d is not None else "no"
        print(f"{number:4d}  {observer:8s}  {min(changes):.1e} - {max(changes):.1e}")


if __name__ == "__main__":
    main()
