"""Compile, ahead of the first run, every library the paper's cases use."""

import time
from concurrent.futures import ThreadPoolExecutor

from .cases import CASES, case
from .fused import FusedLoop, fused_loop

__all__ = ["prebuild"]


def prebuild(numbers=None, workers=2, progress=None):
    """Build (or load) the compiled model of the paper's cases: every block and every loop.

    A case's sampled-data loop (`fismc.systems.digital_case`, one library for every period) is
    built on its first use instead: the studies use them, about 12 s each once.

    `fismc build` runs it once after installing, so that the first run compiles
    nothing; without it each library is built on its first use instead.

    Parameters
    ----------
    numbers : list of int, optional
        Cases (all five by default).
    workers : int
        Cases built at once (the compiler runs in its own processes).
    progress : callable, optional
        ``progress(done, total)`` after each case.

    Returns
    -------
    dict
        case number -> seconds spent on it (0 where everything was cached).
    """
    numbers = list(CASES) if numbers is None else list(numbers)

    def one(n):
        start = time.perf_counter()
        loop = fused_loop(case(n, T=1.0).system)
        if not isinstance(loop, FusedLoop):
            raise RuntimeError(f"case {n} has no compiled loop: {loop}")
        return n, time.perf_counter() - start

    spent = {}
    with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
        for n, seconds in pool.map(one, numbers):
            spent[n] = seconds
            if progress is not None:
                progress(len(spent), len(numbers))
    return spent
