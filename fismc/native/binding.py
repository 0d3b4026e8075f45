"""Call a compiled CasADi function from Python through cffi, on flat float64 buffers.

CasADi's own Python call costs 40-50 µs of overhead (DESIGN.md); a generated C
function takes ``const double** arg, double** res, long long* iw, double* w``.
`NativeFunction` allocates every buffer once and keeps the pointer arrays, so
a call copies the inputs in, calls the C function and returns the outputs.
The library is loaded by ctypes (`fismc.native.build`); the functions are
called through cffi pointers to them, which cost about 0.3 µs less per call
than ctypes. Where no library could be built, the same object calls the
CasADi function.
"""

import ctypes
import functools
import threading

import casadi as cs
import numpy as np
from cffi import FFI

from .build import library

__all__ = ["NativeFunction", "block_functions"]

_FFI = FFI()
_FUNCTION = "int(*)(const double**, double**, long long*, double*, int)"


def _address(array, kind="double*"):
    """A cffi pointer to the data of a numpy array (the array must outlive it)."""
    return _FFI.cast(kind, array.ctypes.data)


class NativeFunction:
    """A CasADi function, called in compiled code where a library exists.

    Parameters
    ----------
    fn : casadi.Function
        With dense outputs.
    lib : ctypes.CDLL or None
        The library that holds ``fn`` compiled; None: CasADi's virtual machine.
    fixed : dict, optional
        Input name -> value set once (e.g. the arm's parameter vector); calls
        then take the other inputs, in order.

    Calling it returns the outputs as 2-D float arrays of their CasADi shapes
    (a vector is a column), new each call. Calls from several threads take
    turns on its buffers.
    """

    def __init__(self, fn, lib=None, fixed=None):
        self.fn = fn
        self.name = fn.name()
        self.in_shapes = [(fn.size1_in(i), fn.size2_in(i)) for i in range(fn.n_in())]
        self.out_shapes = [(fn.size1_out(i), fn.size2_out(i)) for i in range(fn.n_out())]
        for i in range(fn.n_out()):
            if fn.nnz_out(i) != fn.numel_out(i):
                raise ValueError(f"{self.name}: output {i} must be dense")
        fixed = dict(fixed or {})
        names = fn.name_in()
        self._fixed = {names.index(k): np.ravel(np.asarray(v, dtype=float), order="F")
                       for k, v in fixed.items()}  # fmt: skip
        self._free = [i for i in range(fn.n_in()) if i not in self._fixed]
        self._c = None if lib is None else self._bind(lib)
        self._lock = threading.Lock()

    def _bind(self, lib):
        c = getattr(lib, self.name)
        work = getattr(lib, f"{self.name}_work")
        sizes = [ctypes.c_longlong() for _ in range(4)]
        work(*(ctypes.byref(s) for s in sizes))
        n_arg, n_res, n_iw, n_w = (int(s.value) for s in sizes)
        self._inputs = [np.zeros(r * k) for r, k in self.in_shapes]
        for i, value in self._fixed.items():
            self._inputs[i][:] = value
        self._outputs = [np.zeros(int(np.prod(shape))) for shape in self.out_shapes]
        # per free input, its buffer and whether it is a matrix (copied in column order);
        # per output, a view of its CasADi shape
        self._targets = [(self._inputs[i], self.in_shapes[i][1] > 1) for i in self._free]
        self._views = [o.reshape(shape, order="F") for o, shape in
                       zip(self._outputs, self.out_shapes, strict=True)]  # fmt: skip
        self._iw = np.zeros(max(n_iw, 1), dtype=np.int64)
        self._w = np.zeros(max(n_w, 1))
        # CasADi may use the pointer slots past the inputs and outputs as work space
        args = [_address(a) for a in self._inputs]
        results = [_address(o) for o in self._outputs]
        self._arg = _FFI.new("double*[]", args + [_FFI.NULL] * max(n_arg - len(args), 1))
        self._res = _FFI.new("double*[]", results + [_FFI.NULL] * max(n_res - len(results), 1))
        self._pointers = (self._arg, self._res, _address(self._iw, "long long*"),
                          _address(self._w))  # fmt: skip
        return _FFI.cast(_FUNCTION, ctypes.cast(c, ctypes.c_void_p).value)

    @property
    def compiled(self):
        """Whether calls run in the compiled library (else in CasADi's virtual machine)."""
        return self._c is not None

    def __call__(self, *args):
        with self._lock:
            return self._call(args)

    def _call(self, args):
        if self._c is None:
            full = list(self._fixed.get(i) for i in range(self.fn.n_in()))
            for i, value in zip(self._free, args, strict=True):
                full[i] = value
            out = self.fn(*full)
            out = out if isinstance(out, tuple) else (out,)
            return tuple(np.array(cs.DM(o)).reshape(shape, order="F")
                         for o, shape in zip(out, self.out_shapes, strict=True))  # fmt: skip
        if len(args) != len(self._targets):
            raise TypeError(f"{self.name} takes {len(self._targets)} inputs, got {len(args)}")
        for (buffer, matrix), value in zip(self._targets, args):  # noqa: B905 - checked above
            buffer[:] = np.ravel(value, order="F") if matrix else value
        if self._c(*self._pointers, 0) != 0:
            raise RuntimeError(f"{self.name} failed")
        return tuple([view.copy() for view in self._views])


@functools.cache
def _block_library(key, functions):
    return library(f"fismc_{key}", list(functions))


def block_functions(model):
    """New `NativeFunction` s ``(rhs or None, out)`` of a `fismc.model.block.BlockModel`.

    Each call gives functions with buffers of their own; the library is
    built (or loaded) once per model key.
    """
    functions = tuple(model.functions())
    lib = _block_library(model.key, functions)
    natives = [NativeFunction(fn, lib) for fn in functions]
    return (None, *natives) if model.rhs is None else tuple(natives)
