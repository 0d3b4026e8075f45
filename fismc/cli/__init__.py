"""Command line: ``fismc reproduce``, ``build``, ``simulate``, ``animate``, ``study``, ``web``,
``fmu``, ``ssp``; one module per group of commands."""

import argparse
import os
import signal
import sys
import threading

from . import fmi, reproduce, run, study

__all__ = ["main"]


def build_parser():
    """The parser of every command."""
    parser = argparse.ArgumentParser(
        prog="fismc",
        description="Fractional integral sliding mode control (FISMC) with a disturbance "
        "observer for an underwater manipulator: reproduce the paper, simulate a case, run "
        "robustness studies, export FMUs.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for group in (reproduce, study, run, fmi):
        group.add_commands(sub)
    return parser


def _terminated(signum, frame):
    """SIGTERM: remove the outputs being written and end at once. Raising here instead
    would unwind through whatever C code (CasADi's) the signal interrupted; the worker
    processes end with this one (`fismc.systems._workers`)."""
    from .._files import remove_unfinished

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
