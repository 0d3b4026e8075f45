"""``fismc study``: the robustness studies (Monte Carlo, sensitivity, settling,
sampled data)."""

import os
import sys

import numpy as np

from ._options import (
    _add_study_arguments,
    _count,
    _numbers,
    _positive,
    _Progress,
    _range_pair,
    _scales,
    _seed,
    _study_folder,
    _wrote,
)


def _study(args):
    from ..studies.montecarlo import montecarlo, write_study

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
    from ..studies.identification import identify
    from ..studies.sensitivity import sensitivity, write_sensitivity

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


def _settling(args):
    from ..studies.settling import settling, write_settling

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
    from ..studies.sampled_data import PERIODS, sampled_data, write_sampled_data
    from ..systems import COMPARED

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


def add_commands(sub):
    """Add this module's commands to the subparsers ``sub``."""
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
