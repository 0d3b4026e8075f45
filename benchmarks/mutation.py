"""Mutation score of the fast test suite: hand-made mutants (model, C) and mutmut's (Python).

Hand-made: each mutant changes one sign, exponent, constant or swapped gain of the model,
the control laws or the C integrators (mutmut cannot mutate the generated C, and a
mutant of the symbolic model recompiles it). For each, the package is copied to a
temporary folder, the mutant applied, and ``pytest -x -m "not slow"`` run against the
copy (it shadows the installed package through PYTHONPATH).

mutmut: every mutant mutmut makes of `MUTMUT_MODULES` (pure-Python numerics that feed the
model its numbers or read its results: eq. (19), the link bodies), in a copy of the
repository, each run against the fast tests that reach the mutated function (but the
one that starts a Dask cluster: under mutmut's forked runners it hangs until mutmut's
timeout). Lines that only raise (error messages) are not mutated: the tests check a
message's parameter name and range, not its every word.

A mutant is killed when a test fails. Prints one line per hand mutant, mutmut's
survivors, and last ``killed K of N (P %)`` (issue 11's target: >= 90 % with the fast
suite). Run: ``python benchmarks/mutation.py [--jobs 2] [--only hand|mutmut]`` (needs
``pip install -e ".[mutation]"``); it takes an hour or more.
"""

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: (file, original text, mutated text, what it breaks)
MUTANTS = [
    ("fismc/model/observer.py", "L ** (1 / 3)", "L ** (1 / 2)", "observer: L^(1/3) -> L^(1/2)"),
    ("fismc/model/observer.py", "cs.sign(z2 - v1)", "cs.sign(v1 - z2)", "observer: sign flipped"),
    ("fismc/model/controllers.py", "alpha2 / (2.0 - alpha2)", "alpha2 / (2.0 + alpha2)",
     "FISMC: alpha1 of eq. (4)"),
    ("fismc/model/controllers.py", "sat_power(s, 2 / 3, p", "sat_power(s, 1 / 3, p",
     "FISMC: [s^(2/3)] -> [s^(1/3)]"),
    ("fismc/model/controllers.py", '-p["Kw"] * sat_power', 'p["Kw"] * sat_power',
     "FISMC: sign of dw/dt"),
    ("fismc/model/controllers.py", 'p["C2"] * e["theta_e"] + p["C1"] * x',
     'p["C1"] * e["theta_e"] + p["C2"] * x', "PID-SMC: C1 <-> C2 in s"),
    ("fismc/model/controllers.py", 'None, -p["C2"] * e["omega_e"] - p["C1"] * e["theta_e"]',
     'None, -p["C1"] * e["omega_e"] - p["C2"] * e["theta_e"]', "PD: C1 <-> C2"),
    ("fismc/model/controllers.py", "C2 * cs.sign(w) * (cs.fabs(w) ** alpha2",
     "C1 * cs.sign(w) * (cs.fabs(w) ** alpha2", "FISMC: C2 -> C1 on omega_e"),
    ("fismc/model/plant.py", "/ (1.0 + delta) - H0", "/ (1.0 - delta) - H0",
     "plant: (1 + delta) -> (1 - delta)"),
    ("fismc/model/plant.py", "d = (d_tau - delta *", "d = (d_tau + delta *",
     "plant: sign in the felt disturbance d"),
    ("fismc/model/dynamics.py", "- c_am * _normal(e, A0)", "+ c_am * _normal(e, A0)",
     "fluid: added-mass sign"),
    ("fismc/model/dynamics.py", "c_drag, c_fk, c_am = 0.5 *", "c_drag, c_fk, c_am = 1.0 *",
     "fluid: drag coefficient 1/2 -> 1"),
    ("fismc/model/dynamics.py", 'cs.vertcat(0, 0, -p["buoyancy"][i])',
     'cs.vertcat(0, 0, p["buoyancy"][i])', "buoyancy sign"),
    ("fismc/model/disturbances.py", "0.8 * cs.sin(0.15 * t),", "0.8 * cs.sin(0.2 * t),",
     "set B: a frequency"),
    ("fismc/model/switching.py", "inner = cs.tanh(s) /", "inner = s /", "sat: tanh(s) -> s"),
    ("fismc/model/linalg.py", "acc = acc - L[k][i] * x[k]", "acc = acc - L[i][k] * x[k]",
     "Cholesky back substitution: L^T -> L"),
    ("fismc/model/kinematics.py", "cs.vertcat(a, -sa * d, ca * d)",
     "cs.vertcat(a, sa * d, ca * d)", "D-H origin: sign of -sin(alpha) d"),
    ("fismc/native/c/stepper.c", "2.0 * k3v[i] + k4v[i]", "1.0 * k3v[i] + k4v[i]",
     "fused RK4 (C): a stage weight"),
    ("fismc/fmu/c/fismc_core.c", "2.0 * k3[i] + k4[i]", "1.0 * k3[i] + k4[i]",
     "FMU RK4 (C): a stage weight"),
    ("fismc/fmu/c/fismc_core.c", "h10 = s * s * s - 2 * s * s + s",
     "h10 = s * s * s - 2 * s * s - s", "FMU reference (C): a Hermite seed weight"),
    ("fismc/blocks/reference.py", "s**3 - 2 * s**2 + s,", "s**3 - 2 * s**2 - s,",
     "reference: a Hermite seed weight"),
    ("fismc/native/c/kernel.c", "PyBUF_F_CONTIGUOUS | PyBUF_FORMAT | (output",
     "PyBUF_ANY_CONTIGUOUS | PyBUF_FORMAT | (output",
     "call kernel (C): a matrix in row order read as if in column order"),
    ("fismc/native/c/kernel.c", "view->len != size * 8", "view->len < size * 8",
     "call kernel (C): a longer array than the input accepted"),
]  # fmt: skip


#: What a copy of the repository needs for the fast suite to pass in it.
COPIED = ("fismc", "tests", "examples", "docs", "benchmarks", ".ci", "pyproject.toml", "README.md")


def _copy(to):
    for name in COPIED:
        if (ROOT / name).is_dir():
            shutil.copytree(ROOT / name, to / name, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy(ROOT / name, to / name)


def run(mutant, timeout):
    """``(what, verdict, wall)`` of the fast suite on a copy with ``mutant`` applied
    (``None``: the copy as it is, which must pass)."""
    path, old, new, what = mutant or (None, None, None, "no mutant (the copy must pass)")
    with tempfile.TemporaryDirectory(prefix="fismc_mutant_") as tmp:
        copy = Path(tmp)
        _copy(copy)
        if path is not None:
            target = copy / path
            text = target.read_text()
            if text.count(old) != 1:
                return what, "not applied (the text is not there once)", 0.0
            target.write_text(text.replace(old, new))
        env = {**os.environ, "PYTHONPATH": str(copy),
               "FISMC_CACHE": os.environ.get("FISMC_CACHE", str(Path(tmp) / "cache"))}  # fmt: skip
        start = time.perf_counter()
        try:
            done = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-n", "0", "-m",
                                   "not slow", "-p", "no:cacheprovider", "tests", "fismc"],
                                  cwd=copy, env=env, capture_output=True, text=True,
                                  timeout=timeout)  # fmt: skip
        except subprocess.TimeoutExpired:
            return what, "killed (timeout)", time.perf_counter() - start
        wall = time.perf_counter() - start
        if done.returncode == 0:
            return what, "SURVIVED", wall
        failed = [ln for ln in done.stdout.splitlines() if ln.startswith("FAILED")]
        return what, f"killed by {failed[0][7:].split(' - ')[0] if failed else 'an error'}", wall


#: The modules mutmut mutates.
MUTMUT_MODULES = ("fismc/analysis/metrics.py", "fismc/manipulator/bodies.py")

_MUTMUT_CONFIG = rf"""
[tool.mutmut]
source_paths = ["fismc/"]
only_mutate = {list(MUTMUT_MODULES)!r}
also_copy = ["fismc/native/c/", "fismc/fmu/c/", "examples/", "docs/", "benchmarks/", ".ci/",
             "README.md"]
do_not_mutate_patterns = ['^\s*raise ', '^\s*f?"[^"]*"\)?$']
pytest_add_cli_args = ["-m", "not slow", "-p", "no:cacheprovider", "-x", "-q", "-n", "0",
                       "--deselect",
                       "tests/test_montecarlo.py::test_dask_workers_give_the_same_csv"]
pytest_add_cli_args_test_selection = ["tests/"]
"""


def run_mutmut(jobs):
    """mutmut's mutants of `MUTMUT_MODULES`: ``{name: status}``."""
    with tempfile.TemporaryDirectory(prefix="fismc_mutmut_") as tmp:
        copy = Path(tmp)
        _copy(copy)
        with open(copy / "pyproject.toml", "a") as f:
            f.write(_MUTMUT_CONFIG)
        subprocess.run(["mutmut", "run", "--max-children", str(jobs)], cwd=copy,
                       capture_output=True, text=True)  # fmt: skip
        listed = subprocess.run(["mutmut", "results", "--all", "true"], cwd=copy,
                                capture_output=True, text=True).stdout  # fmt: skip
    found = (line.strip().rpartition(": ") for line in listed.splitlines() if ": " in line)
    return {name: status for name, _, status in found}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--timeout", type=float, default=900.0)
    parser.add_argument("--only", choices=("hand", "mutmut"), default=None)
    args = parser.parse_args()
    killed = total = 0
    if args.only != "mutmut":
        clean = run(None, args.timeout)
        if clean[1] != "SURVIVED":
            sys.exit(f"the fast suite fails on an unmutated copy ({clean[1]}): fix that first")
        with ThreadPoolExecutor(args.jobs) as pool:
            results = list(pool.map(lambda m: run(m, args.timeout), MUTANTS))
        for what, verdict, wall in results:
            print(f"{wall:7.1f} s  {what:45s}  {verdict}")
        applied = [r for r in results if not r[1].startswith("not applied")]
        killed += sum(r[1].startswith("killed") for r in applied)
        total += len(applied)
        print(f"hand-made: {killed} of {total} killed")
    if args.only != "hand":
        statuses = run_mutmut(args.jobs)
        caught = [n for n, s in statuses.items() if s in ("killed", "timeout", "segfault")]
        for name, status in sorted(statuses.items()):
            if name not in caught:
                print(f"  mutmut {status:10s} {name}")
        print(f"mutmut ({', '.join(MUTMUT_MODULES)}): {len(caught)} of {len(statuses)} killed")
        killed, total = killed + len(caught), total + len(statuses)
    print(f"killed {killed} of {total} ({100 * killed / max(1, total):.0f} %)")


if __name__ == "__main__":
    main()
