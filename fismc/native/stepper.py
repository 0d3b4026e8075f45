"""The fused loop's compiled stepper: generated functions plus ``c/stepper.c`` in one library.

`FusedStepper` compiles ``rhs(t, x, r, p, z) -> dx``, ``out(t, x, r, p, z) -> y`` and
``sample(t, x, r, p) -> (x_next, z)`` of a loop with the fixed-step integrator of
``c/stepper.c`` and runs steps of it from Python through ctypes, which releases the
GIL: runs in several threads proceed in parallel.
"""

import ctypes
import threading
from pathlib import Path

import casadi as cs
import numpy as np

from .build import library

__all__ = ["CALLBACK", "FusedStepper", "SegmentedStepper", "STEPPER_SOURCE"]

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
        self._bind(library(name, [rhs, both, sample], extra + STEPPER_SOURCE,
                           prepare=_common_subexpressions))  # fmt: skip

    def _bind(self, lib):
        """Take ``fismc_run`` of ``lib`` (None: no compiler, ``available`` False)."""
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


#: ``callback(block, kind, t, x, y, dx) -> int``: a Python block's outputs written into
#: the signals ``y`` (kind 0), or its ``dx/dt`` into ``dx`` (kind 1); nonzero if it failed.
CALLBACK = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_int, ctypes.c_int, ctypes.c_double,
                            ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p)  # fmt: skip


class SegmentedStepper(FusedStepper):
    """The fused loop's integrator over a loop cut at blocks that run in Python.

    The loop's signals ``y`` (every block's outputs) go through ``calls`` in order:
    ``("segment", fn)``, ``fn(t, x, r, p, y) -> y``, a run of compiled blocks; or
    ``("python", j)``, block ``j`` called back into Python (`CALLBACK`, kind 0). Then
    ``tail_rhs(t, x, r, p, y) -> (dx, y)`` (or ``tail_both``, which gives the loop's
    outputs as well) and, for the Python blocks with states (``python_states``), their
    ``dx/dt`` (kind 1). The integrator of ``c/stepper.c`` runs these in place of a fused
    loop's ``rhs`` and ``both``.

    Parameters
    ----------
    name : str
    calls : list
    tail_rhs, tail_both : casadi.Function
    python_states : list of int
    """

    def __init__(self, name, calls, tail_rhs, tail_both, python_states):  # noqa: D107
        self.nx, self.nr = tail_rhs.size1_in(1), tail_rhs.size1_in(2)
        self.ny, self.nz, ny_sub = tail_both.size1_out(2), 0, tail_rhs.size1_in(4)
        functions = [fn for kind, fn in calls if kind == "segment"] + [tail_rhs, tail_both]
        functions = [cs.Function(f"{name}_{k}", fn.sx_in(), fn.call(fn.sx_in()))
                     for k, fn in enumerate(functions)]  # fmt: skip
        names = iter(fn.name() for fn in functions)
        steps = []
        for kind, what in calls:
            if kind == "segment":
                steps.append(f"  a[4] = y; r[0] = spare; if ({next(names)}(a, r, iw, w, 0)) "
                             "return 1; swap = y; y = spare; spare = swap;")  # fmt: skip
            else:
                steps.append(f"  if (fismc_cb({what}, 0, *arg[0], arg[1], y, 0)) return 1;")
        rhs_name, both_name = next(names), next(names)
        after = "".join(f"  if (fismc_cb({j}, 1, *arg[0], arg[1], y, res[0])) return 1;\n"
                        for j in python_states)  # fmt: skip
        work = "".join(f"  {fn.name()}_work(&a, &r, &i, &v); if (a > *sz_arg) *sz_arg = a; "
                       "if (r > *sz_res) *sz_res = r; if (i > *sz_iw) *sz_iw = i; "
                       "if (v > *sz_w) *sz_w = v;\n" for fn in functions)  # fmt: skip
        glue = f"""
typedef int (*fismc_callback)(int, int, double, const double*, double*, double*);
static fismc_callback fismc_cb = 0;
CASADI_SYMBOL_EXPORT void fismc_set_callback(fismc_callback cb) {{ fismc_cb = cb; }}
static int {name}_chain(const casadi_real** arg, casadi_real** res, casadi_int* iw,
                        casadi_real* w, int both) {{
  casadi_real ya[{max(ny_sub, 1)}], yb[{max(ny_sub, 1)}];
  casadi_real *y = ya, *spare = yb, *swap;
  for (int k = 0; k < {ny_sub}; k++) ya[k] = 0.0;
  const casadi_real* a[5] = {{arg[0], arg[1], arg[2], arg[3], y}};
  casadi_real* r[3];
  (void)swap;
{chr(10).join(steps)}
  a[4] = y; r[0] = res[0]; r[1] = spare; r[2] = both ? res[1] : 0;
  if ((both ? {both_name}(a, r, iw, w, 0) : {rhs_name}(a, r, iw, w, 0))) return 1;
  y = spare;
{after}  return 0;
}}
static int {name}_glue_work(casadi_int* sz_arg, casadi_int* sz_res, casadi_int* sz_iw,
                            casadi_int* sz_w) {{
  casadi_int a, r, i, v;
  *sz_arg = 5; *sz_res = 3; *sz_iw = 0; *sz_w = 0;
{work}  return 0;
}}
static int {name}_glue_rhs(const casadi_real** arg, casadi_real** res, casadi_int* iw,
                           casadi_real* w, int mem) {{ return {name}_chain(arg, res, iw, w, 0); }}
static int {name}_glue_both(const casadi_real** arg, casadi_real** res, casadi_int* iw,
                            casadi_real* w, int mem) {{ return {name}_chain(arg, res, iw, w, 1); }}
static int {name}_glue_sample(const casadi_real** arg, casadi_real** res, casadi_int* iw,
                              casadi_real* w, int mem) {{ return 0; }}
"""
        extra = glue + "".join(f"#define fused_{part} {name}_glue_{part}\n"
                               f"#define fused_{part}_work {name}_glue_work\n"
                               for part in ("rhs", "both", "sample"))  # fmt: skip
        extra += f"#define NX {self.nx}\n#define NY {self.ny}\n#define NR {self.nr}\n"
        lib = library(name, functions, extra + STEPPER_SOURCE, prepare=_common_subexpressions)
        self._bind(lib)
        self._lock = threading.Lock()
        if lib is not None:
            self._set = lib.fismc_set_callback
            self._set.argtypes = [CALLBACK]
            self._set.restype = None

    def run_with(self, callback, *args):
        """`FusedStepper.run` with ``callback`` (a `CALLBACK`) for the Python blocks; runs of
        one library take turns (the callback is the library's)."""
        with self._lock:
            self._set(callback)
            try:
                return self.run(*args)
            finally:
                self._set(CALLBACK())
