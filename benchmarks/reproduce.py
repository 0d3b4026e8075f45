"""Wall time of ``fismc reproduce`` as a user runs it: after a fresh install, then warm.

In a new, empty cache folder: ``fismc build`` (what an install runs once), then
``fismc reproduce`` once (the first run) and ``--warm`` more times. Each is a process of
its own, as from a shell; for each run it prints the time the command reports (its work)
and the wall time of the whole process (its imports included). Issue 8's targets:
warm <= 5 s, the first run <= 1.5x the warm one. ``--studies`` then times one warm
``fismc reproduce --studies`` (wall and CPU time, after a first one that compiles the
sampled loops), the figure README and ``--help`` quote, each study's time alone,
against issue 24's target of 30 s on 2 cores; and, as this machine's speed that day, a
warm fused run of case 5 in this process, with the studies' time scaled to the speed at
which the README's table was measured (0.079 s for that run).
Run: ``python benchmarks/reproduce.py [--studies]``.
"""

import argparse
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

FISMC = [sys.executable, "-m", "fismc.cli"]


def timed(args, env):
    """``(wall s, stdout)`` of one ``fismc`` command in a process of its own."""
    start = time.perf_counter()
    done = subprocess.run([*FISMC, *args], capture_output=True, text=True, env=env, check=True)
    return time.perf_counter() - start, done.stdout


def reproduce(out, env):
    """``(printed s, wall s)`` of one ``fismc reproduce`` into ``out``."""
    wall, stdout = timed(["reproduce", "--out", str(out), "--force"], env)
    printed = float(re.search(r"figures into .* in ([0-9.]+) s;", stdout).group(1))
    return printed, wall


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--warm", type=int, default=3, help="warm runs after the first")
    parser.add_argument("--studies", action="store_true", help="also time --studies once")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "FISMC_CACHE": str(Path(tmp, "cache"))}
        build, _ = timed(["build"], env)
        first = reproduce(Path(tmp, "out"), env)
        warm = [reproduce(Path(tmp, "out"), env) for _ in range(args.warm)]
        if args.studies:
            # the first compiles each case's sampled loop (fismc build leaves them): not warm
            first_studies, _ = timed(["reproduce", "--studies", "--out", str(Path(tmp, "s0"))],
                                     env)  # fmt: skip
            cpu = resource.getrusage(resource.RUSAGE_CHILDREN)
            studies, _ = timed(["reproduce", "--studies", "--out", str(Path(tmp, "s"))], env)
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            studies_cpu = after.ru_utime + after.ru_stime - cpu.ru_utime - cpu.ru_stime
    best = (min(printed for printed, _ in warm), min(wall for _, wall in warm))
    print(f"fismc build into an empty cache: {build:6.1f} s")
    print("fismc reproduce:                    printed    wall")
    for what, (printed, wall) in [
        ("the first run after it", first),
        *((f"warm run {k}", w) for k, w in enumerate(warm, 1)),
    ]:
        print(f"  {what:32s} {printed:6.2f} s {wall:6.2f} s")
    print(f"warm (best): {best[0]:.2f} s printed, {best[1]:.2f} s wall (target <= 5 s)")
    print(f"first / best warm: {first[0] / best[0]:.2f} printed, {first[1] / best[1]:.2f} wall "
          "(target <= 1.5)")  # fmt: skip
    if args.studies:
        run = case_run()
        print(f"fismc reproduce --studies, the first (compiling the sampled loops): "
              f"{first_studies:.1f} s")  # fmt: skip
        print(f"fismc reproduce --studies, warm: {studies:.1f} s wall, {studies_cpu:.0f} s CPU "
              f"on {os.cpu_count()} cores (target <= 30 s)")  # fmt: skip
        print(f"  this machine today: a warm fused 300-s case 5 in {run:.3f} s; at the "
              f"README's {README_RUN:.3f} s the studies would take "
              f"{studies * README_RUN / run:.1f} s")  # fmt: skip
        for name, wall in each_study().items():
            print(f"  {name:12s} {wall:5.1f} s (in this process, warm)")


#: A warm fused 300-s run of case 5 when the README's table was measured, s.
README_RUN = 0.079


def each_study():
    """``study -> wall s`` of each study of ``--studies`` alone, in this process."""
    from fismc.studies.runner import STUDIES, run_studies

    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in STUDIES:
            start = time.perf_counter()
            run_studies(tmp, jobs=os.cpu_count() or 1, only=[name])
            out[name] = time.perf_counter() - start
    return out


def case_run():
    """The best of five warm fused 300-s runs of case 5, each at its own delta, s."""
    from fismc.systems import case, simulate

    c = case(5)
    simulate(c)
    times = []
    for delta in (0.0, 0.05, 0.1, 0.15, 0.2):
        start = time.perf_counter()
        simulate(c, params={"delta": delta})
        times.append(time.perf_counter() - start)
    return min(times)


if __name__ == "__main__":
    main()
