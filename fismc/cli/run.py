"""``fismc simulate`` (one case's full response), ``fismc animate`` (it in 3-D) and
``fismc web`` (the classroom page)."""

import sys
from pathlib import Path

import numpy as np

from ._options import (
    _add_arm_arguments,
    _add_solver_arguments,
    _arm,
    _case,
    _count,
    _positive,
    _Progress,
    _scenarios,
    _solver_options,
    _wrote,
)


def _simulate(args):
    from .._files import check_output_file, write_file
    from ..systems import simulate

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
    from .._files import check_output_file, write_file
    from ..manipulator import Manipulator, paper_arm
    from ..reproduction.animation import WRITERS, animate, check_writer, save_animation
    from ..systems import arm_case, simulate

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
    from .._files import OutputFolder
    from ..web import INSTALL_HINT, build_site, zig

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


def add_commands(sub):
    """Add this module's commands to the subparsers ``sub``."""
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
