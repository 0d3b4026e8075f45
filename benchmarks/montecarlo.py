"""Wall time of `fismc study montecarlo`'s engine: 1,000 runs x 60 s of case 5, locally and on a
2-worker Dask LocalCluster (processes), measured in this process one after the other
(issue 12's targets: <= 15 s locally; Dask <= 1.3x local). Checks that both give the same
``results.csv``. Run: ``python benchmarks/montecarlo.py [--runs N]``.
"""

import argparse
import tempfile
import time
from pathlib import Path

from fismc.studies.montecarlo import montecarlo


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=1000)
    runs = parser.parse_args().runs
    montecarlo(2, horizon=60.0)  # the compiled loop and the reference table, once
    timings, files = {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        for scheduler in ("local", "dask"):
            start = time.perf_counter()
            result = montecarlo(runs, horizon=60.0, seed=1, scheduler=scheduler)
            timings[scheduler] = time.perf_counter() - start
            path = Path(tmp) / f"{scheduler}.csv"
            result.write_csv(path)
            files[scheduler] = path.read_bytes()
    print(f"{runs} runs x 60 s of case 5:")
    print(f"  local (simulate_batch on 2 threads): {timings['local']:6.2f} s   (target <= 15 s)")
    print(f"  Dask LocalCluster, 2 worker processes: {timings['dask']:6.2f} s  "
          f"({timings['dask'] / timings['local']:.2f}x local; target <= 1.3x)")  # fmt: skip
    print(f"  results.csv identical: {files['local'] == files['dask']}")


if __name__ == "__main__":
    main()
