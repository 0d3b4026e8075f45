"""Worker processes that die with the process that started them.

A `concurrent.futures.ProcessPoolExecutor`'s workers outlive a parent killed by
SIGKILL: they wait on their queue, reparented to PID 1, holding the parent's stdout
(so ``fismc reproduce | cat`` never ends). `worker_pool`'s workers ask Linux to kill
them when their parent dies (``PR_SET_PDEATHSIG``) and, everywhere, watch their
parent's PID twice a second and exit when it changes.
"""

import ctypes
import os
import signal
import sys
import threading
from concurrent.futures import ProcessPoolExecutor

__all__ = ["worker_pool"]

_PR_SET_PDEATHSIG = 1


def _die_with(parent):
    """A worker's initializer: end this process when ``parent`` is no longer its parent."""
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
        except (OSError, AttributeError):
            pass

    def watch():
        while os.getppid() == parent:
            threading.Event().wait(0.5)
        os._exit(1)

    threading.Thread(target=watch, name="fismc-parent-watch", daemon=True).start()


def worker_pool(jobs):
    """A `ProcessPoolExecutor` of ``jobs`` workers that die with this process.

    Parameters
    ----------
    jobs : int

    Returns
    -------
    concurrent.futures.ProcessPoolExecutor

    Examples
    --------
    >>> with worker_pool(1) as pool:
    ...     pool.submit(abs, -3).result()
    3
    """
    return ProcessPoolExecutor(jobs, initializer=_die_with, initargs=(os.getpid(),))
