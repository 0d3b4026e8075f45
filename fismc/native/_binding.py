"""Call a compiled CasADi function from Python on the caller's float64 buffers.

CasADi's own Python call costs 40-50 µs of overhead; a generated C
function takes ``const double** arg, double** res, long long* iw, double* w``.
The library is loaded by ctypes (`fismc.native.build`); each function is called
through a ``Kernel`` of the small extension ``c/kernel.c``, which hands the
function pointers to the caller's own arrays, so that nothing is copied on the
way in. (Through cffi, a call copied its inputs into fixed buffers or paid a
``from_buffer`` per array, about 0.3 µs each: 4.4 µs in all for M, H, against
1.8 µs now.) Where nothing could be compiled, the same object calls the CasADi
function.
"""

import ctypes
import functools
import threading

import casadi as cs
import numpy as np

from .build import kernel_module, library, recipe

__all__ = ["NativeFunction", "block_functions"]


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

    Calling it returns the outputs as new float arrays of their CasADi shapes
    (a vector is a column; a matrix is in column order, as CasADi writes it).
    `vector` returns the first output alone, flat. An input is a number or an
    array; one that is already a contiguous float64 array is read in place.
    Calls from several threads take turns. It pickles as its function and the recipe
    of its library (`fismc.native.build.recipe`): another process loads the library
    from its cache, or builds it once, so that blocks travel to Dask workers.

    Examples
    --------
    >>> import casadi as cs
    >>> x = cs.SX.sym("x", 2)
    >>> f = NativeFunction(cs.Function("f", [x], [2 * x]))
    >>> f([1.0, 2.0])[0].ravel().tolist(), f.vector([1.0, 2.0]).tolist()
    ([2.0, 4.0], [2.0, 4.0])
    """

    def __init__(self, fn, lib=None, fixed=None):
        self.fn = fn
        self._recipe = recipe(lib)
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
        self._size = int(np.prod(self.out_shapes[0]))
        self._rest = self.out_shapes[1:]  # the outputs `vector` allocates but does not return
        module = None if lib is None else kernel_module()
        self._kernel = None if module is None else self._bind(lib, module)
        self._lock = threading.Lock()

    def __reduce__(self):
        fixed = {self.fn.name_in(i): v for i, v in self._fixed.items()}
        return _restored, (self.fn, self._recipe, fixed)

    def _bind(self, lib, module):
        c = getattr(lib, self.name)
        work = getattr(lib, f"{self.name}_work")
        sizes = [ctypes.c_longlong() for _ in range(4)]
        work(*(ctypes.byref(s) for s in sizes))
        n_arg, n_res, n_iw, n_w = (int(s.value) for s in sizes)
        return module.Kernel(
            ctypes.cast(c, ctypes.c_void_p).value,
            self._free,
            [r * k for r, k in (self.in_shapes[i] for i in self._free)],
            [r * k for r, k in self.out_shapes],
            max(n_arg, len(self.in_shapes)),
            max(n_res, len(self.out_shapes)),
            n_iw,
            n_w,
            tuple(self._fixed.items()),
        )

    @property
    def compiled(self):
        """Whether calls run in the compiled library (else in CasADi's virtual machine)."""
        return self._kernel is not None

    def __call__(self, *args):
        if self._kernel is None:
            return self._virtual(args)
        out = [np.empty(shape, order="F") for shape in self.out_shapes]
        try:
            self._kernel(*args, *out)
        except TypeError:
            self._kernel(*self._converted(args), *out)
        return tuple(out)

    def vector(self, *args):
        """The first output alone, as a new flat array (in column order)."""
        if self._kernel is None:
            return self._virtual(args)[0].reshape(-1, order="F")
        out = np.empty(self._size)
        rest = [np.empty(shape, order="F") for shape in self._rest] if self._rest else ()
        try:
            self._kernel(*args, out, *rest)
        except TypeError:
            self._kernel(*self._converted(args), out, *rest)
        return out

    def _converted(self, args):
        """``args`` as Fortran-ordered float64 arrays (a list, another dtype, a matrix in
        row order), after the kernel refused one of them."""
        if len(args) != len(self._free):
            raise TypeError(f"{self.name} takes {len(self._free)} inputs, got {len(args)}")
        return [np.asfortranarray(v, dtype=float) for v in args]

    def _virtual(self, args):
        if len(args) != len(self._free):
            raise TypeError(f"{self.name} takes {len(self._free)} inputs, got {len(args)}")
        full = [self._fixed.get(i) for i in range(self.fn.n_in())]
        for i, value in zip(self._free, args, strict=True):
            full[i] = np.asarray(value, dtype=float)
        with self._lock:
            out = self.fn(*full)
        out = out if isinstance(out, tuple) else (out,)
        return tuple(np.array(cs.DM(o)).reshape(shape, order="F")
                     for o, shape in zip(out, self.out_shapes, strict=True))  # fmt: skip


def _restored(fn, how, fixed):
    """A `NativeFunction` unpickled: its library loaded (or built) by its recipe."""
    return NativeFunction(fn, None if how is None else _library(*how), fixed)


def _library(name, functions, extra, fast, prepare):
    key = (name, tuple(f.serialize() for f in functions), extra, fast, prepare)
    if key not in _LOADED:
        _LOADED[key] = library(name, functions, extra, fast, prepare)
    return _LOADED[key]


_LOADED = {}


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
