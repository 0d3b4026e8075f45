"""``fismc fmu export`` and ``fismc ssp export``: blocks and cases as FMUs and SSPs."""

from ._options import (
    _add_arm_arguments,
    _add_export_arguments,
    _arm,
    _case,
    _exported,
    _param,
    _params,
    _positive,
)


def _fmu_export(args):
    from ..fmu import export_fmu

    block, x0, out = _exported(args, ".fmu")
    if args.loop is not None and (args.param or args.arm is not None):
        raise ValueError("--param and --arm set a named block's; a --loop brings its own")
    path = export_fmu(block, out, _params(args.param) or None, step=args.step, fmi=args.fmi,
                      kind=args.kind, x0=x0, arm=_arm(args))  # fmt: skip
    print(f"wrote {path}")
    return 0


def _ssp_export(args):
    from ..fmu import export_ssp

    loop, x0, out = _exported(args, ".ssp")
    if args.loop is None:
        loop = _case(args, int(loop.removeprefix("case")), T=args.horizon)
    elif args.horizon is not None or args.arm is not None:
        raise ValueError("--horizon and --arm set a named case's; a --loop brings its own")
    path = export_ssp(loop, out, x0=x0, step=args.step)
    print(f"wrote {path}")
    return 0


def add_commands(sub):
    """Add this module's commands to the subparsers ``sub``."""
    from ..fmu.blocks import EXPORTABLE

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
