"""``fismc reproduce`` (the paper's cases, Table 3, figures, the report) and
``fismc build`` (their model compiled once)."""

import os
import sys
import time
from pathlib import Path

from ._options import (
    _add_cases_argument,
    _add_solver_arguments,
    _count,
    _draws,
    _Progress,
    _solver_options,
)


def _reproduce(args):
    from .._files import OutputFolder
    from ..reproduction.figures import FigureWriter
    from ..reproduction.report import markdown_table3, write_report, write_tables
    from ..reproduction.runs import run_cases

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
            from ..studies.runner import run_studies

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


def _build(args):
    from ..native.build import cache_folder
    from ..systems._prebuild import prebuild

    start = time.perf_counter()
    with _Progress(unit="case") as progress:
        spent = prebuild(args.cases, progress=progress)
    print(
        f"fismc build: the compiled model of cases {sorted(spent)} is in {cache_folder()} "
        f"({time.perf_counter() - start:.1f} s)"
    )
    return 0


def add_commands(sub):
    """Add this module's commands to the subparsers ``sub``."""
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
