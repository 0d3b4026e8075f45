"""The arguments several commands share, how each is parsed and checked (a bad value
exits with a one-line error naming it), and the progress and file listing they print."""

import argparse
import importlib
import sys
from pathlib import Path

import numpy as np


def _cases(text):
    try:
        numbers = [int(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"cases must be like 1,3,5, got {text!r}") from None
    bad = [n for n in numbers if n not in range(1, 6)]
    if bad or not numbers:
        raise argparse.ArgumentTypeError(f"cases must be numbers 1-5, got {text!r}")
    if len(set(numbers)) != len(numbers):
        raise argparse.ArgumentTypeError(f"cases must each be named once, got {text!r}")
    return numbers


def _parsed(text, kind, ok, requirement):
    """``kind(text)`` if it passes ``ok``, else an argparse error that says what is wanted."""
    try:
        value = kind(text)
    except ValueError:
        noun = "a whole number" if kind is int else "a number"
        raise argparse.ArgumentTypeError(f"must be {noun}, got {text!r}") from None
    if not ok(value):
        raise argparse.ArgumentTypeError(f"must be {requirement}, got {value:g}")
    return value


def _positive(text):
    return _parsed(text, float, lambda v: np.isfinite(v) and v > 0, "a finite number > 0")


def _count(text):
    return _parsed(text, int, lambda v: v >= 1, "at least 1")


def _draws(text):
    return _parsed(text, int, lambda v: v >= 0, "0 or more")


def _solver_options(args):
    from ..systems import SolverOptions

    dt = 0.1 if args.paper_step else args.dt
    return SolverOptions(method=args.solver, **({} if dt is None else {"dt": dt}))


def _add_solver_arguments(p):
    p.add_argument(
        "--solver",
        choices=("rk4", "euler", "ivp"),
        default="rk4",
        help="integrator (default rk4, fixed step)",
    )
    p.add_argument(
        "--dt",
        type=_positive,
        default=None,
        help="integration step in s (default 0.05: Table 3 within 0.8 %% of its converged "
        "values, benchmarks/convergence.py)",
    )
    p.add_argument(
        "--paper-step",
        action="store_true",
        help="use the paper's 0.1 s step instead (Table 3 within 2.9 %%)",
    )
    p.add_argument(
        "--horizon",
        type=_positive,
        default=300.0,
        help="simulated time in s (default 300, the paper's)",
    )


def _add_arm_arguments(parser):
    group = parser.add_argument_group("your own arm (instead of the paper's)")
    group.add_argument("--arm", type=Path, default=None, metavar="FILE.urdf",
                       help="a serial arm from its URDF, in sea water "
                       "(fismc.manipulator.from_urdf); a case runs its controller, gains, "
                       "observer and delta on it, with the paper's disturbance set only where "
                       "the arm has 6 joints")  # fmt: skip
    group.add_argument("--tip", default=None, metavar="LINK",
                       help="the URDF's end-effector link (default: its one leaf)")  # fmt: skip
    group.add_argument(
        "--q-start",
        type=_angles,
        default=None,
        metavar="A,B,...",
        help="the arm's start angles, rad (default: zero, within the limits)",
    )


def _angles(text):
    try:
        return [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"angles in rad, comma-separated, got {text!r}") from None


def _arm(args):
    """The Manipulator of ``--arm`` (None: the paper's), the URDF options checked."""
    if args.arm is None:
        if args.tip is not None or args.q_start is not None:
            raise ValueError("--tip and --q-start go with --arm FILE.urdf")
        return None
    from ..manipulator import from_urdf

    arm = from_urdf(args.arm, tip=args.tip, q_start=args.q_start)
    if arm.m != 6:
        print(f"{args.arm}: {arm.m} joints; the paper's disturbance sets have 6, so the case "
              "runs without one", file=sys.stderr)  # fmt: skip
    return arm


def _case(args, number, **options):
    """Case ``number`` on the paper's arm, or on ``--arm``'s (`fismc.systems.arm_case`)."""
    from ..systems import arm_case, case

    arm = _arm(args)
    return case(number, **options) if arm is None else arm_case(number, arm, **options)


def _param(text):
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"--param takes name=value, got {text!r}")
    try:
        parsed = [float(v) for v in value.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--param {name}: numbers expected, got {value!r}"
        ) from None
    return name, parsed[0] if len(parsed) == 1 else parsed


def _params(pairs):
    """The ``--param`` pairs as a dict; a name given twice is refused, not overwritten."""
    params = {}
    for name, value in pairs:
        if name in params:
            raise ValueError(f"--param {name} is given twice ({params[name]} and {value}): "
                             "give it once")  # fmt: skip
        params[name] = value
    return params


def _seed(text):
    return _parsed(text, int, lambda v: v >= 0, "an integer >= 0 (numpy's seeds)")


def _scales(text):
    lo, hi = _numbers(text, count=2)
    if lo > hi:
        raise argparse.ArgumentTypeError(f"must be LO,HI with LO <= HI, got {text!r}")
    return lo, hi


def _range_pair(text):
    try:
        lo, hi = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be LO,HI, got {text!r}") from None
    if not (np.isfinite(lo) and np.isfinite(hi) and lo <= hi):
        raise argparse.ArgumentTypeError(f"must be LO,HI with LO <= HI, got {text!r}")
    return lo, hi


def _numbers(text, count=None, low=0.0, strict=True):
    """A comma-separated list of finite numbers above ``low`` (or at least, not ``strict``)."""
    try:
        values = [float(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be comma-separated numbers, got {text!r}") from None
    ok = all(np.isfinite(v) and (v > low if strict else v >= low) for v in values)
    if not values or not ok or (count is not None and len(values) != count):
        what = f"{count} numbers" if count else "numbers"
        raise argparse.ArgumentTypeError(
            f"must be {what} {'>' if strict else '>='} {low:g}, comma-separated, got {text!r}"
        )
    return values


class _Progress:
    """``progress(done, total)`` on a tqdm bar on stderr (``options``: tqdm's), shown from
    the first report: a refusal before any work prints no bar. Closed by ``with``."""

    def __init__(self, unit="run", **options):
        self.unit, self.options, self.bar = unit, options, None

    def __call__(self, done, total):
        if self.bar is None:
            from tqdm import tqdm

            tqdm.monitor_interval = 0  # no monitor thread: local Dask workers can be forked
            self.bar = tqdm(total=total, unit=self.unit, file=sys.stderr, **self.options)
        if self.bar.total != total:
            self.bar.total = total
        self.bar.update(done - self.bar.n)

    def close(self):
        if self.bar is not None:
            self.bar.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _wrote(out, paths):
    """The final line of a command: what it wrote, by name, under ``out``."""
    return f"wrote {out}/: {', '.join(Path(p).name for p in paths)}"


def _add_cases_argument(parser):
    parser.add_argument(
        "--cases",
        type=_cases,
        default=[1, 2, 3, 4, 5],
        help="comma-separated case numbers (default 1,2,3,4,5)",
    )


def _add_study_arguments(parser, horizon, case=True, minimum=None):
    """What every study takes: the case (if it runs one), the horizon of a run (at least
    ``minimum`` s), the output folder, where its runs go."""
    if case:
        parser.add_argument("--case", type=int, choices=range(1, 6), default=5)

    def at_least(text):
        return _parsed(text, float, lambda v: np.isfinite(v) and v >= minimum,
                       f"a time of at least {minimum:g} s")  # fmt: skip

    parser.add_argument("--horizon", type=_positive if minimum is None else at_least,
                        default=horizon,
                        help=f"s (default {horizon:g})")  # fmt: skip
    parser.add_argument("-o", "--out", required=True, metavar="DIR")
    parser.add_argument("--force", action="store_true", help="replace DIR")
    parser.add_argument("--scheduler", choices=("local", "dask"), default="local",
                        help="run here, or on Dask workers (the same results)")  # fmt: skip
    parser.add_argument("--address", default=None,
                        help="a Dask scheduler, tcp://HOST:PORT (with --scheduler dask; "
                        "a LocalCluster without it)")  # fmt: skip


def _study_folder(args):
    """The `OutputFolder` of a study: ``--out``, checked before any work, its settings the
    command's arguments."""
    from .._files import OutputFolder
    from ..systems.cluster import check_scheduler

    check_scheduler(args.scheduler, args.address)  # before any work: --address needs dask
    settings = {k: v for k, v in vars(args).items() if k not in ("run", "command")}
    return OutputFolder(Path(args.out), "study", settings, force=args.force)


def _import(module):
    """``module`` imported from Python's path, or else from the current folder (where a
    user's ``mymod.py`` is: a console script's path does not hold it)."""
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        here = Path.cwd()
        if exc.name != module.partition(".")[0] or not (
            (here / f"{exc.name}.py").is_file() or (here / exc.name).is_dir()
        ):
            raise ModuleNotFoundError(f"{exc}; looked on Python's path and in the current "
                                      f"folder {here}") from None  # fmt: skip
        sys.path.insert(0, str(here))
        try:
            return importlib.import_module(module)
        finally:
            sys.path.remove(str(here))


def _loop(text):
    """``module:function`` -> ``(text, the function)``; it is called by the command."""
    module, sep, function = text.partition(":")
    if not (sep and module and function):
        raise argparse.ArgumentTypeError(f"--loop takes module:function, got {text!r}")
    try:
        factory = getattr(_import(module), function)
    except ImportError as exc:
        raise argparse.ArgumentTypeError(f"--loop: cannot import {module}: {exc}") from None
    except AttributeError:
        raise argparse.ArgumentTypeError(f"--loop: {module} has no {function}") from None
    if not callable(factory):
        raise argparse.ArgumentTypeError(f"--loop: {text} is not a function")
    return text, factory


def _add_export_arguments(parser, file):
    parser.add_argument("-o", "--out", "--output", dest="out", required=True, metavar=file)
    parser.add_argument("--force", action="store_true", help=f"replace {file} if it exists")
    parser.add_argument("--loop", type=_loop, default=None, metavar="MODULE:FUNCTION",
                        help="export the case or loop that MODULE.FUNCTION() returns "
                        "instead of a named one")  # fmt: skip


def _exported(args, suffix):
    """``(what to export, x0, the output path)`` of an export command, checked first."""
    from .._files import check_output_file

    if (args.block is None) == (args.loop is None):
        raise ValueError("give either a name or --loop module:function")
    out = check_output_file(args.out, (suffix,), args.force)
    if args.loop is None:
        return args.block, None, out
    text, factory = args.loop
    loop = factory()
    system = getattr(loop, "system", loop)
    if not hasattr(system, "syslist"):
        raise ValueError(f"--loop: {text}() returned a {type(loop).__name__}, not a case or "
                         "a loop of fismc blocks (fismc.systems.case, closed_loop)")  # fmt: skip
    return (loop if suffix == ".ssp" else system), getattr(loop, "x0", None), out


def _scenarios(text):
    from ..web import SCENARIOS

    keys = [part.strip() for part in text.split(",") if part.strip()]
    bad = [k for k in keys if k not in SCENARIOS]
    if bad or not keys:
        raise argparse.ArgumentTypeError(f"scenarios must be among {','.join(SCENARIOS)}, "
                                         f"got {text!r}")  # fmt: skip
    return keys
