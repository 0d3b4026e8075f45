"""Command line: ``fismc reproduce``, ``build``, ``simulate``, ``animate``, ``study``, ``web``,
``fmu``, ``ssp``."""

import argparse
import importlib
import os
import signal
import sys
import threading
import time
from pathlib import Path

import numpy as np

__all__ = ["main"]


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
    from .systems import SolverOptions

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


def _reproduce(args):
    from ._files import OutputFolder
    from .reproduction.figures import FigureWriter
    from .reproduction.report import markdown_table3, write_report, write_tables
    from .reproduction.runs import run_cases

    options = _solver_options(args)
    out = Path(args.out)
    settings = {"cases": args.cases, "horizon": args.horizon, "solver": vars(options)}
    folder = OutputFolder(out, "reproduce", settings, force=args.force)  # checked before work
    print(
        f"fismc reproduce: cases {args.cases}, {options.method} dt = {options.dt} s, "
        f"{args.horizon:g} s each -> {out}/",
        file=sys.stderr,
    )
    start = time.perf_counter()
    with folder as partial, FigureWriter(partial / "figures", args.cases, svg=args.svg,
                                         jobs=os.cpu_count() or 1) as drawer:  # fmt: skip
        # renamed to out/ only once everything is written; each case's figures are drawn
        # while the next cases run
        def draw(run):
            drawer.add(run.number, run.response, run.trace, run.summary)

        runs = run_cases(args.cases, options, T=args.horizon, jobs=args.jobs, on_done=draw,
                         roundoff=args.roundoff)  # fmt: skip
        written = write_tables(runs, partial)
        print("  drawing figures", file=sys.stderr)
        figures = drawer.finish()
        studies = []
        if args.studies:
            from .studies.runner import run_studies

            bars = {}

            def progress(name, done, total):
                if name not in bars:
                    for bar in bars.values():
                        bar.close()
                    bars[name] = _Progress(desc=f"  study: {name}")
                bars[name](done, total)

            studies = run_studies(partial, jobs=os.cpu_count() or 1, progress=progress)
            for bar in bars.values():
                bar.close()
        wall = time.perf_counter() - start
        written += write_report(runs, partial, options, figures, wall_total=wall, studies=studies)
    print(markdown_table3(runs))
    print(
        f"\nwrote {len(written)} files and {len(figures)} figures into {out}/ "
        f"in {wall:.1f} s; open {out / 'report.html'}"
    )
    if studies:
        print("studies: " + ", ".join(f"{out / 'studies' / s.summary.parent.name}/"
                                      for s in studies))  # fmt: skip
    return 0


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
    from .manipulator import from_urdf

    arm = from_urdf(args.arm, tip=args.tip, q_start=args.q_start)
    if arm.m != 6:
        print(f"{args.arm}: {arm.m} joints; the paper's disturbance sets have 6, so the case "
              "runs without one", file=sys.stderr)  # fmt: skip
    return arm


def _case(args, number, **options):
    """Case ``number`` on the paper's arm, or on ``--arm``'s (`fismc.systems.arm_case`)."""
    from .systems import arm_case, case

    arm = _arm(args)
    return case(number, **options) if arm is None else arm_case(number, arm, **options)


def _simulate(args):
    from ._files import check_output_file, write_file
    from .systems import simulate

    out = check_output_file(args.out or f"case{args.case}.csv", (".csv", ".npz"), args.force)
    options = _solver_options(args)
    c = _case(args, args.case, T=args.horizon)
    print(f"{c.title}: {options.method} dt = {options.dt} s", file=sys.stderr)
    r = simulate(c, options=options)

    def write(path):
        if out.suffix == ".npz":
            np.savez_compressed(
                path,
                time=r.time,
                outputs=r.outputs,
                states=r.states,
                output_labels=np.array(r.output_labels),
                state_labels=np.array(r.state_labels),
            )
        else:
            header = ",".join(["time", *r.output_labels, *r.state_labels])
            data = np.vstack([r.time, r.outputs, r.states]).T
            np.savetxt(path, data, delimiter=",", header=header, comments="")

    write_file(out, write)
    print(f"wrote {out} ({r.time.size} samples, {r.noutputs} outputs, {r.nstates} states)")
    return 0


def _animate(args):
    from ._files import check_output_file, write_file
    from .manipulator import Manipulator, paper_arm
    from .reproduction.animation import WRITERS, animate, check_writer, save_animation
    from .systems import arm_case, simulate

    out = check_output_file(args.out, tuple(WRITERS), args.force)
    check_writer(out)
    arm = _arm(args) or Manipulator(paper_arm())
    c = arm_case(args.case, arm, T=args.horizon)
    print(f"{c.title}: {args.horizon:g} s, {args.frames} frames", file=sys.stderr)
    anim = animate(simulate(c), arm, frames=args.frames, title=c.title)
    with _Progress(unit="frame") as progress:
        write_file(out, lambda path: save_animation(anim, path, progress=progress))
    print(f"wrote {out}")
    return 0


def _web(args):
    from ._files import OutputFolder
    from .web import INSTALL_HINT, build_site, zig

    if zig() is None:
        raise RuntimeError(INSTALL_HINT)
    arm = _arm(args)
    settings = {"scenarios": args.scenarios, "arm": None if args.arm is None else str(args.arm)}
    with OutputFolder(Path(args.out), "web", settings, force=args.force) as folder:
        with _Progress(unit="model", desc="compiling to WebAssembly") as progress:
            build_site(folder, args.scenarios, progress=progress, arm=arm)
        paths = sorted(p for p in folder.iterdir())
    print(f"{_wrote(args.out, paths)}\nopen {Path(args.out) / 'index.html'} in a browser "
          "(it needs no server and no network)")  # fmt: skip
    return 0


def _scenarios(text):
    from .web import SCENARIOS

    keys = [part.strip() for part in text.split(",") if part.strip()]
    bad = [k for k in keys if k not in SCENARIOS]
    if bad or not keys:
        raise argparse.ArgumentTypeError(f"scenarios must be among {','.join(SCENARIOS)}, "
                                         f"got {text!r}")  # fmt: skip
    return keys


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


def _exported(args, suffix):
    """``(what to export, x0, the output path)`` of an export command, checked first."""
    from ._files import check_output_file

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


def _fmu_export(args):
    from .fmu import export_fmu

    block, x0, out = _exported(args, ".fmu")
    if args.loop is not None and (args.param or args.arm is not None):
        raise ValueError("--param and --arm set a named block's; a --loop brings its own")
    path = export_fmu(block, out, _params(args.param) or None, step=args.step, fmi=args.fmi,
                      kind=args.kind, x0=x0, arm=_arm(args))  # fmt: skip
    print(f"wrote {path}")
    return 0


def _ssp_export(args):
    from .fmu import export_ssp

    loop, x0, out = _exported(args, ".ssp")
    if args.loop is None:
        loop = _case(args, int(loop.removeprefix("case")), T=args.horizon)
    elif args.horizon is not None or args.arm is not None:
        raise ValueError("--horizon and --arm set a named case's; a --loop brings its own")
    path = export_ssp(loop, out, x0=x0, step=args.step)
    print(f"wrote {path}")
    return 0


def _range_pair(text):
    try:
        lo, hi = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be LO,HI, got {text!r}") from None
    if not (np.isfinite(lo) and np.isfinite(hi) and lo <= hi):
        raise argparse.ArgumentTypeError(f"must be LO,HI with LO <= HI, got {text!r}")
    return lo, hi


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


def _study_folder(args):
    """The `OutputFolder` of a study: ``--out``, checked before any work, its settings the
    command's arguments."""
    from ._files import OutputFolder
    from .systems.cluster import check_scheduler

    check_scheduler(args.scheduler, args.address)  # before any work: --address needs dask
    settings = {k: v for k, v in vars(args).items() if k not in ("run", "command")}
    return OutputFolder(Path(args.out), "study", settings, force=args.force)


def _study(args):
    from .studies.montecarlo import montecarlo, write_study

    folder = _study_folder(args)
    progress = _Progress()

    result = montecarlo(args.runs, args.horizon, args.case, args.delta, args.current,
                        args.amplitude, args.initial_error, args.seed, args.scheduler,
                        args.address, progress=progress,
                        only=None if args.only is None else [args.only])  # fmt: skip
    progress.close()
    if result.interrupted and not result.rows:
        print(f"stopped by Ctrl-C before any run finished: nothing written to {args.out}/",
              file=sys.stderr)  # fmt: skip
        return 130
    command = ["fismc", *sys.argv[1:]] if sys.argv[1:2] == ["study"] else ["fismc", "study"]
    with folder as partial:
        paths = write_study(result, partial, command)
    state = "stopped by Ctrl-C: the finished " if result.interrupted else ""
    print(f"{state}{len(result.rows)} runs; {_wrote(args.out, paths)}")
    return 130 if result.interrupted else 0


def _sensitivity(args):
    from .studies.identification import identify
    from .studies.sensitivity import sensitivity, write_sensitivity

    folder = _study_folder(args)
    print(f"sensitivity of case {args.case} over {args.horizon:g} s, then the fit of the "
          "paper's table", file=sys.stderr)  # fmt: skip
    with _Progress() as progress:
        result = sensitivity(args.case, args.horizon, progress=progress,
                             scheduler=args.scheduler, address=args.address)  # fmt: skip
    with _Progress(unit="set of runs") as progress:
        fit = identify(args.horizon, progress=progress, scheduler=args.scheduler,
                       address=args.address)  # fmt: skip
    with folder as partial:
        paths = write_sensitivity(result, partial, fit)
    reach = [n for n in result.ranking() if result.reaches(n)]
    print(f"E_z {result.base['E_z']:.4g} m over {args.horizon:g} s (the paper's {result.target:.4g}"
          f" m over 300 s); ranked by E_z: {', '.join(result.ranking())}; reaching the paper's "
          f"E_z: {', '.join(reach) or 'none'}. {result.caveat()}".rstrip())  # fmt: skip
    steps = "; ".join(f"{t.big}: {t}" for t in fit.steps)
    print(f"the paper's table: the data support {fit.chosen.name}, RMS log residual "
          f"{fit.chosen.rms:.3f} (as specified: {fit.fit(()).rms:.3f}; lowest: "
          f"{fit.fits[0].name}, {fit.fits[0].rms:.3f}); forward selection: {steps}")  # fmt: skip
    print(_wrote(args.out, paths))
    return 0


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


def _settling(args):
    from .studies.settling import settling, write_settling

    folder = _study_folder(args)
    lo, hi = args.scales
    scales = np.logspace(np.log10(lo), np.log10(hi), args.points)
    print(f"fismc study settling: {args.points} scales x 3 controllers, {args.horizon:g} s each",
          file=sys.stderr)  # fmt: skip
    with _Progress(unit="controller") as progress:
        result = settling(scales, args.horizon, args.band, progress=progress,
                          scheduler=args.scheduler, address=args.address)  # fmt: skip
    with folder as partial:
        paths = write_settling(result, partial)
    print(f"{result.verdict()}\n{_wrote(args.out, paths)}")
    return 0


def _sampled(args):
    from .studies.sampled_data import PERIODS, sampled_data, write_sampled_data
    from .systems import COMPARED

    periods = args.periods or list(PERIODS)
    folder = _study_folder(args)
    with _Progress() as progress:
        result = sampled_data(periods, args.horizon, *args.noise, seed=args.seed,
                              settle=args.settle, jobs=args.jobs or os.cpu_count() or 1,
                              progress=progress, scheduler=args.scheduler,
                              address=args.address)  # fmt: skip
    with folder as partial:
        paths = write_sampled_data(result, partial)
    state = "stopped by Ctrl-C: the finished runs; " if result.interrupted else ""
    print("\n".join(result.finding(name) for name in COMPARED)
          + f"\n{state}{_wrote(args.out, paths)}")  # fmt: skip
    return 130 if result.interrupted else 0


def _build(args):
    from .native.build import cache_folder
    from .systems.prebuild import prebuild

    start = time.perf_counter()
    with _Progress(unit="case") as progress:
        spent = prebuild(args.cases, progress=progress)
    print(
        f"fismc build: the compiled model of cases {sorted(spent)} is in {cache_folder()} "
        f"({time.perf_counter() - start:.1f} s)"
    )
    return 0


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


def _add_cases_argument(parser):
    parser.add_argument(
        "--cases",
        type=_cases,
        default=[1, 2, 3, 4, 5],
        help="comma-separated case numbers (default 1,2,3,4,5)",
    )


def build_parser():
    parser = argparse.ArgumentParser(
        prog="fismc",
        description="Fractional integral sliding mode control (FISMC) with a disturbance "
        "observer for an underwater manipulator: reproduce the paper, simulate a case, run "
        "robustness studies, export FMUs.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    rep = sub.add_parser(
        "reproduce",
        help="run the paper's cases and write Table 3, figures and a report",
        description="Run the paper's cases, print Table 3 beside the paper's "
        "and write it as Markdown, CSV and JSON, Figs. 3-19, the Lyapunov traces and a "
        "report (Markdown and HTML) into DIR.",
    )
    rep.add_argument(
        "-o",
        "--out",
        default="out",
        metavar="DIR",
        help="output folder (default out), written whole: a temporary sibling folder is "
        "renamed into place at the end, with a manifest.json",
    )
    _add_cases_argument(rep)
    rep.add_argument(
        "--jobs",
        type=_count,
        default=None,
        help="parallel processes (default 1: in this process, fastest on the fused path)",
    )
    rep.add_argument(
        "--force",
        action="store_true",
        help="replace DIR even if it is a non-empty folder that fismc did not write",
    )
    rep.add_argument("--svg", action="store_true", help="also write SVG figures")
    rep.add_argument(
        "--roundoff",
        type=_draws,
        default=4,
        metavar="N",
        help="runs of each case from starts moved by 1e-14 (default 4; 0 for none): a "
        "claim whose verdict they change is reported as a tie",
    )
    rep.add_argument(
        "--studies",
        action="store_true",
        help="also run the robustness studies (Monte Carlo, sensitivity, settling, "
        "sampled-data; about 45 s on 2 cores) into DIR/studies/ and report them",
    )
    _add_solver_arguments(rep)
    rep.set_defaults(run=_reproduce)

    bld = sub.add_parser(
        "build",
        help="compile the model of the paper's cases now (run once after installing)",
        description="Generate and compile the C of every block and loop of the paper's cases "
        "into the cache ($FISMC_CACHE, else ~/.cache/fismc), so that no later run compiles.",
    )
    _add_cases_argument(bld)
    bld.set_defaults(run=_build)

    study = sub.add_parser(
        "study",
        help="robustness studies beyond the paper",
        description="Studies beyond the paper's five runs.",
    )
    studies = study.add_subparsers(dest="study", required=True)
    mc = studies.add_parser(
        "montecarlo",
        help="one case over many drawn plants, currents and starts",
        description="Run one case N times with delta, the current's speed (random heading), "
        "the disturbance scale and the start's joint angles drawn per run from the seed; "
        "write results.csv (one row per run), figures.png and summary.md. The same seed "
        "gives the same results.csv whatever the scheduler.",
    )
    mc.add_argument("--runs", type=_count, required=True)
    _add_study_arguments(mc, horizon=60.0)
    mc.add_argument("--delta", type=_range_pair, default=(0.0, 0.2), help="LO,HI (0,0.2)")
    mc.add_argument("--current", type=_range_pair, default=(0.0, 0.2),
                    help="speed LO,HI in m/s (0,0.2)")  # fmt: skip
    mc.add_argument("--amplitude", type=_range_pair, default=(1.0, 1.0),
                    help="disturbance scale LO,HI (1,1: the paper's)")  # fmt: skip
    mc.add_argument("--initial-error", type=float, default=0.0,
                    help="start offsets up to SCALE x 0.05 rad per joint (default 0)")  # fmt: skip
    mc.add_argument("--seed", type=_seed, default=0)
    mc.add_argument("--only", type=int, default=None, help="rerun just this run index")
    mc.set_defaults(run=_study)
    sens = studies.add_parser(
        "sensitivity",
        help="Table 3's sensitivity to the model's settings, and what reproduces the paper's",
        description="Derivatives of E_x, E_y, E_z, E_t with respect to the tube radius and "
        "wall (not published), C_D and C_M (published, Sec. 4), an initial joint velocity, "
        "the solver step and a lag of the target (not published), each about the model's "
        "value; a tornado chart; a scan of each that tests whether it could bring our E_z to "
        "the paper's (over the paper's 300 s unless --horizon says otherwise); then a "
        "least-squares fit of candidate settings, alone and in pairs, to the paper's whole "
        "Table 3. The model's defaults stay as specified.",
    )
    _add_study_arguments(sens, horizon=300.0, minimum=1.0)  # analysis.identification.MIN_HORIZON
    sens.set_defaults(run=_sensitivity)
    sett = studies.add_parser(
        "settling",
        help="fixed-time settling: the bound of Lemma 1 / Theorem 1 against the initial error",
        description="Compute the FISMC's settling-time bound T_max from its gains (Lemma 1, "
        "Theorem 1), then start FISMC (case 5), DO-PD (case 3) and DO-PID-SMC (case 4) with "
        "joint errors scaled over decades and measure when |s| stays in the boundary layer "
        "and when the end-effector error stays below the band; write results.csv, "
        "settling.png and summary.md with the verdict.",
    )
    _add_study_arguments(sett, horizon=60.0, case=False)
    sett.add_argument("--scales", type=_scales, default=(1e-3, 10.0),
                      metavar="LO,HI",
                      help="initial joint errors, x 0.05 rad (1e-3,10)")  # fmt: skip
    sett.add_argument("--points", type=_count, default=9, help="scales, log-spaced (default 9)")
    sett.add_argument("--band", type=_positive, default=0.01, help="settled error, m (0.01)")
    sett.set_defaults(run=_settling)
    samp = studies.add_parser(
        "sampled",
        help="the controllers and the observer run digitally, every Ts",
        description="Run FISMC (case 5), DO-PD (case 3) and DO-PID-SMC (case 4) with the "
        "controller and the observer sampled every Ts behind a zero-order hold, optionally "
        "with Gaussian noise on theta and dtheta, and the continuous loop; write E_t and the "
        "largest error after the start against Ts (results.csv, sampled.png, summary.md) and "
        "the Ts at which each leaves the +-0.01 m band.",
    )
    _add_study_arguments(samp, horizon=60.0, case=False)
    samp.add_argument("--periods", type=_numbers, default=None, metavar="TS,...",
                      help="sample periods, s (default 1, 2, 5, 10, 20, 50, 100 ms)")  # fmt: skip
    samp.add_argument("--noise", type=lambda t: _numbers(t, count=2, strict=False),
                      default=(0.0, 0.0), metavar="SIGMA_THETA,SIGMA_DTHETA",
                      help="measurement noise, rad and rad/s (default 0,0)")  # fmt: skip
    samp.add_argument("--seed", type=_seed, default=0, help="of the noise")
    samp.add_argument("--settle", type=float, default=10.0,
                      help="check the band from this time on, s (default 10)")  # fmt: skip
    samp.add_argument("--jobs", type=_count, default=None,
                      help="processes (default: one per core)")  # fmt: skip
    samp.set_defaults(run=_sampled)

    sim = sub.add_parser(
        "simulate",
        help="run one case and save its full response",
        description="Run one of the paper's cases and save every output and state "
        "(CSV with a header row, or NPZ) for your own analysis.",
    )
    sim.add_argument("--case", type=int, choices=range(1, 6), required=True)
    sim.add_argument(
        "-o", "--out", default=None, metavar="FILE", help="FILE.csv or FILE.npz (default caseN.csv)"
    )
    sim.add_argument("--force", action="store_true", help="replace FILE if it exists")
    _add_solver_arguments(sim)
    _add_arm_arguments(sim)
    sim.set_defaults(run=_simulate)

    ani = sub.add_parser(
        "animate",
        help="animate one case in 3-D (GIF, MP4 or HTML)",
        description="Run one of the paper's cases and animate the arm: links as tubes, the "
        "target path, the end-effector trace, the time and the current's direction.",
    )
    ani.add_argument("--case", type=int, choices=range(1, 6), required=True)
    ani.add_argument(
        "--horizon", type=_positive, default=60.0, help="simulated time in s (default 60)"
    )
    ani.add_argument(
        "-o",
        "--out",
        required=True,
        metavar="FILE",
        help="FILE.gif, FILE.mp4 (needs ffmpeg) or FILE.html",
    )
    ani.add_argument("--frames", type=_count, default=120, help="number of frames (default 120)")
    ani.add_argument("--force", action="store_true", help="replace FILE if it exists")
    _add_arm_arguments(ani)
    ani.set_defaults(run=_animate)

    web = sub.add_parser(
        "web",
        help="write the classroom page: the model in WebAssembly, no install, no network",
        description="Write a static folder (index.html, its script, the model compiled to "
        "WebAssembly) that runs the paper's cases in a browser, from file:// or any static "
        "host: sliders for the gains, delta, the current and the observer's L, plots, the "
        "arm in 3-D and Table 3 beside the paper's. Needs zig: pip install 'fismc[web]'.",
    )
    web.add_argument("-o", "--out", required=True, metavar="FOLDER", help="the page's folder")
    web.add_argument("--scenarios", type=_scenarios, default=None, metavar="KEYS",
                     help="the scenarios to include, e.g. 5,3 (default all: 1,2,3,4,5 and "
                     "the controllers fismc,pd,pid_smc,no_do)")  # fmt: skip
    web.add_argument("--force", action="store_true",
                     help="replace FOLDER, not empty and not fismc's")  # fmt: skip
    _add_arm_arguments(web)
    web.set_defaults(run=_web)

    from .fmu.blocks import EXPORTABLE

    fmu = sub.add_parser(
        "fmu",
        help="FMI: export blocks and cases as FMUs that run in any FMI tool",
        description="Export fismc blocks and cases as FMI 2.0 or 3.0 FMUs (Model Exchange and "
        "Co-Simulation) that carry their own compiled model: no Python inside.",
    )
    fmu_sub = fmu.add_subparsers(dest="fmu_command", required=True)
    exp = fmu_sub.add_parser(
        "export",
        help="write a block or a case's closed loop as an FMU",
        description="Write a block or case (" + ", ".join(EXPORTABLE) + ") as an FMU whose "
        "variables carry the block's signal and parameter names.",
    )
    exp.add_argument("block", nargs="?", choices=sorted(EXPORTABLE), metavar="BLOCK",
                     help="one of " + ", ".join(EXPORTABLE))  # fmt: skip
    _add_export_arguments(exp, "FILE.fmu")
    exp.add_argument(
        "--param",
        type=_param,
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="block argument, e.g. delta=0.1 or Kp=10 (repeatable; a,b,c for a vector)",
    )
    exp.add_argument(
        "--step",
        type=_positive,
        default=0.01,
        help="default internal RK4 step of the FMU in s (default 0.01)",
    )
    exp.add_argument("--fmi", choices=("2", "3"), default="2", help="FMI version (default 2)")
    _add_arm_arguments(exp)
    exp.add_argument(
        "--kind",
        choices=("both", "me", "cs"),
        default="both",
        help="Model Exchange, Co-Simulation or both in one FMU (default both)",
    )
    exp.set_defaults(run=_fmu_export)

    ssp = sub.add_parser(
        "ssp",
        help="SSP: Fig. 2 as a system of FMUs, one per block",
        description="Export a case's loop as an SSP 1.0 package: every block an FMI 2.0 "
        "Co-Simulation FMU, the connections of Fig. 2 by signal name, the parameters in an "
        ".ssv. fmpy's SSP master and fismc.fmu.read_ssp run it.",
    )
    ssp_sub = ssp.add_subparsers(dest="ssp_command", required=True)
    sexp = ssp_sub.add_parser(
        "export",
        help="write a case's loop as an SSP of FMUs",
        description="Write case1 ... case5 (or --loop) as an SSP 1.0 package.",
    )
    cases = [f"case{n}" for n in range(1, 6)]
    sexp.add_argument("block", nargs="?", choices=cases, metavar="CASE",
                      help="one of " + ", ".join(cases))  # fmt: skip
    _add_export_arguments(sexp, "FILE.ssp")
    sexp.add_argument("--horizon", type=_positive, default=None,
                      help="the case's horizon and stop time, s (default 300)")  # fmt: skip
    sexp.add_argument("--step", type=_positive, default=0.01,
                      help="default internal RK4 step of the FMUs in s (default 0.01)")  # fmt: skip
    _add_arm_arguments(sexp)
    sexp.set_defaults(run=_ssp_export)
    return parser


def _add_export_arguments(parser, file):
    parser.add_argument("-o", "--out", "--output", dest="out", required=True, metavar=file)
    parser.add_argument("--force", action="store_true", help=f"replace {file} if it exists")
    parser.add_argument("--loop", type=_loop, default=None, metavar="MODULE:FUNCTION",
                        help="export the case or loop that MODULE.FUNCTION() returns "
                        "instead of a named one")  # fmt: skip


def _terminated(signum, frame):
    """SIGTERM: remove the outputs being written and end at once. Raising here instead
    would unwind through whatever C code (CasADi's) the signal interrupted; the worker
    processes end with this one (`fismc.systems.workers`)."""
    from ._files import remove_unfinished

    remove_unfinished()
    os._exit(128 + signum)


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminated) if main_thread else None
    try:
        return args.run(args)
    except (ValueError, RuntimeError, OSError) as exc:  # bad values, diverged runs, FMU errors
        parser.exit(2, f"fismc: error: {exc}\n")
    except KeyboardInterrupt:  # what was being written is gone with its context managers
        print("fismc: stopped by Ctrl-C", file=sys.stderr)
        return 130
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
