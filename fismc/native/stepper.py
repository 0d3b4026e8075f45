"""The fused loop's compiled stepper: generated functions plus ``c/stepper.c`` in one library.

`FusedStepper` compiles ``rhs(t, x, r, p, z) -> dx``, ``out(t, x, r, p, z) -> y`` and
``sample(t, x, r, p) -> (x_next, z)`` of a loop with the fixed-step integrator of
``c/stepper.c`` and runs steps of it from Python through ctypes, which releases the
GIL: runs in several threads proceed in parallel.
"""

import ctypes
from pathlib import Path

import casadi as cs
import numpy as np

from .build import library

__all__ = ["FusedStepper", "STEPPER_SOURCE"]

#: The integrator's C source.
STEPPER_SOURCE = (Path(__file__).parent / "c" / "stepper.c").read_text()

_D = ctypes.POINTER(ctypes.c_double)
_LL = ctypes.c_longlong


class FusedStepper:
    """A loop's functions compiled with the integrator.

    Parameters
    ----------
    name : str
        The library's name (unique per loop structure).
    rhs, out : casadi.Function
        ``(t, x, r, p, z) -> dx`` and ``-> y``, dense; compiled, common subexpressions
        merged, as ``rhs`` and as one function of both (for the sampled steps, where
        they share their work). ``z`` are the held outputs of the discrete blocks.
    sample : casadi.Function
        ``(t, x, r, p) -> (x_next, z)`` at a sampling instant of a sampled-data loop
        (``z`` empty and never called in a continuous loop).

    Attributes
    ----------
    available : bool
        False where no library could be built (no C compiler).
    """

    def __init__(self, name, rhs, out, sample):
        self.nx, self.ny, self.nr = rhs.size1_in(1), out.size1_out(0), rhs.size1_in(2)
        self.nz = rhs.size1_in(4)
        args = rhs.sx_in()
        both = cs.Function(f"{name}_both", args, [rhs(*args), out(*args)])
        rhs = cs.Function(f"{name}_rhs", args, [rhs(*args)])
        sample = cs.Function(f"{name}_sample", sample.sx_in(), sample.call(sample.sx_in()))
        extra = "\n" + "".join(f"#define fused_{part} {name}_{part}\n"
                                f"#define fused_{part}_work {name}_{part}_work\n"
                                for part in ("rhs", "both", "sample"))  # fmt: skip
        extra += f"#define NX {self.nx}\n#define NY {self.ny}\n#define NR {self.nr}\n"
        lib = library(name, [rhs, both, sample], extra + STEPPER_SOURCE,
                      prepare=_common_subexpressions)  # fmt: skip
        self.available = lib is not None
        if lib is not None:
            self._run = lib.fismc_run
            self._run.restype = ctypes.c_int
            self._run.argtypes = [ctypes.c_int, _LL, _LL, _LL, _LL, _LL, ctypes.c_double,
                                  ctypes.c_double, ctypes.c_double, _D, _D, _D, _D, _D, _D, _D,
                                  ctypes.POINTER(_LL)]  # fmt: skip

    def run(self, rk4, k0, k1, n_steps, every, per_sample, t0, h, bound, x, z, p, table, ts,
            xs, ys, info):  # fmt: skip
        """Steps ``k0 <= k < k1`` (see ``c/stepper.c``); ``x``, ``z`` and ``info`` are
        updated (``per_sample``: steps per sampling instant, 0 in a continuous loop).

        ``info`` is a 3-entry int64 array: samples written so far, the index of
        a state that left the bound, the last step. Returns 0, 1 (diverged) or
        2 (a function failed).
        """
        arrays = (x, z, p, table, ts, xs, ys)
        for a in arrays:
            if a.dtype != np.float64 or not a.flags.c_contiguous:
                raise ValueError("the stepper takes C-contiguous float64 arrays")
        if z.size < self.nz:
            raise ValueError(f"z must have {self.nz} entries")
        if info.dtype != np.int64 or info.shape != (3,):
            raise ValueError("info must be 3 int64 entries")
        return self._run(int(rk4), k0, k1, n_steps, every, per_sample, t0, h, bound,
                         *(a.ctypes.data_as(_D) for a in arrays),
                         info.ctypes.data_as(ctypes.POINTER(_LL)))  # fmt: skip


def _common_subexpressions(fn):
    """``fn`` with its common subexpressions computed once (CasADi's ``cse``)."""
    args = fn.sx_in()
    return cs.Function(fn.name(), args, cs.cse(fn.call(args)), fn.name_in(), fn.name_out())
