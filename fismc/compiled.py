"""The numba decorator every compiled kernel of fismc uses: nopython, cached on disk."""

import numba

__all__ = ["jit"]

#: Compiled, cached on disk (the first run of a fresh install compiles, later runs load).
jit = numba.njit(cache=True)
