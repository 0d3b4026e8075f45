"""The reference's inverse kinematics compiled whole: ``c/reference.h`` and its functions.

`ReferenceKernel` runs the loop of ``c/reference.h`` (the continuation on the seed grid,
and the reference at many times: Hermite seed, Newton steps, joint rates) in one call
into C through ctypes, for the reference block and the fused loop's table. The FMUs
compile the same header with the same generated functions, so a block, a fused run
and an FMU agree to the last bit. Where no C compiler exists, `ReferenceKernel` runs the
same steps in Python on CasADi's virtual machine.
"""

import ctypes
import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..model.kinematics import build_reference_steps
from ..model.path import CIRCLE, build_circle_pose
from ._binding import NativeFunction
from .build import library

__all__ = [
    "ReferenceSetting",
    "ReferenceKernel",
    "reference_kernel",
    "reference_functions",
    "REFERENCE_SOURCE",
    "MORE_CALLS",
]

#: The loop's C source (a header: the FMUs include it too).
REFERENCE_SOURCE = (Path(__file__).parent / "c" / "reference.h").read_text()
#: Calls of the four-step Newton after the first two steps (``FISMC_IK_MORE``).
MORE_CALLS = 12

_D = ctypes.POINTER(ctypes.c_double)
_LL = ctypes.c_longlong
_LLP = ctypes.POINTER(ctypes.c_longlong)

_WRAPPERS = """
static int fismc_ref_setup(fismc_ik* ik, int with_pose, const double* circle,
                           const double* weights, const double* chain, double tol, double floor) {
  long long int sz[4], iw = 0, w = 0;
  fismc_work_function works[3] = {FISMC_POSE_FN_work, FISMC_SOLVE_FN_work, FISMC_MORE_FN_work};
  for (int i = 0; i < 3; i++) {
    works[i](sz, sz + 1, sz + 2, sz + 3);
    if (sz[2] > iw) iw = sz[2];
    if (sz[3] > w) w = sz[3];
  }
  ik->pose = with_pose ? FISMC_POSE_FN : NULL;
  ik->solve = FISMC_SOLVE_FN;
  ik->more = FISMC_MORE_FN;
  ik->m = FISMC_M;
  ik->circle = circle;
  ik->weights = weights;
  ik->chain = chain;
  ik->tol = tol;
  ik->floor = floor;
  ik->iw = (long long int*)malloc(sizeof(long long int) * (size_t)(iw + 1));
  ik->w = (double*)malloc(sizeof(double) * (size_t)(w + FISMC_POSE + 4 * FISMC_M + 1));
  ik->pose_buf = ik->w + w;
  ik->q = ik->pose_buf + FISMC_POSE;
  return ik->iw && ik->w ? 0 : 2;
}

static void fismc_ref_release(fismc_ik* ik) {
  free(ik->iw);
  free(ik->w);
}

CASADI_SYMBOL_EXPORT int fismc_ref_run_grid(int with_pose, const double* circle,
    const double* weights, const double* chain, double tol, double floor, double grid,
    long long k0, long long k1, const double* poses, double* seeds, double* rates,
    long long* at, double* err) {
  fismc_ik ik;
  int status = fismc_ref_setup(&ik, with_pose, circle, weights, chain, tol, floor);
  if (!status) status = fismc_ik_grid(&ik, grid, k0, k1, poses, seeds, rates, at, err);
  fismc_ref_release(&ik);
  return status;
}

CASADI_SYMBOL_EXPORT int fismc_ref_run_table(int with_pose, const double* circle,
    const double* weights, const double* chain, double tol, double floor, double grid,
    long long n, const double* seeds, const double* rates, long long n_times,
    const double* times, const double* poses, double* rows, long long* at, double* err) {
  fismc_ik ik;
  int status = fismc_ref_setup(&ik, with_pose, circle, weights, chain, tol, floor);
  for (long long k = 0; k < n_times && !status; k++) {
    *at = k;
    status = fismc_ik_at(&ik, grid, n, seeds, rates, times[k], poses + k * FISMC_POSE,
                         rows + k * (3 * FISMC_M + 3), err);
  }
  fismc_ref_release(&ik);
  return status;
}
"""


@dataclass(frozen=True)
class ReferenceSetting:
    """What one reference solves with, as the loop takes it.

    Attributes
    ----------
    circle : ndarray, shape (CIRCLE,), or None
        The circle's numbers (`fismc.model.path.build_circle_pose`); None: the caller
        gives the poses.
    weights : ndarray, shape (6,)
        Rows of the pose error that count.
    chain : ndarray, shape (12 (m + 1),)
        The arm's chain (`fismc.manipulator.chain.Chain.vector`).
    tol, floor : float
        Newton stops below ``max(tol, floor max(1, max |seed|))``.
    """

    circle: object
    weights: np.ndarray
    chain: np.ndarray
    tol: float
    floor: float

    def __post_init__(self):
        for name in ("weights", "chain") + (("circle",) if self.circle is not None else ()):
            object.__setattr__(self, name, np.ascontiguousarray(getattr(self, name), dtype=float))
        if self.circle is not None and self.circle.shape != (CIRCLE,):
            raise ValueError(f"circle must have {CIRCLE} numbers, got {self.circle.shape}")


def reference_functions(m):
    """``(pose, solve, more)`` of ``c/reference.h`` for m joints, as CasADi functions."""
    return build_circle_pose(), build_reference_steps(m, 2), build_reference_steps(m, 4)


class ReferenceKernel:
    """The reference loop of m-joint arms (``c/reference.h``).

    Parameters
    ----------
    m : int
        Joints.

    Attributes
    ----------
    compiled : bool
        Whether it runs in C (else in Python on CasADi's virtual machine).
    """

    def __init__(self, m):
        self.m = m
        pose, solve, more = reference_functions(m)
        extra = (f"\n#define FISMC_M {m}\n"
                 f"#define FISMC_POSE_FN {pose.name()}\n#define FISMC_SOLVE_FN {solve.name()}\n"
                 f"#define FISMC_MORE_FN {more.name()}\n"
                 f"#define FISMC_POSE_FN_work {pose.name()}_work\n"
                 f"#define FISMC_SOLVE_FN_work {solve.name()}_work\n"
                 f"#define FISMC_MORE_FN_work {more.name()}_work\n"
                 "typedef int (*fismc_work_function)(long long int*, long long int*, "
                 "long long int*, long long int*);\n"
                 "#include <stdlib.h>\n" + REFERENCE_SOURCE + _WRAPPERS)  # fmt: skip
        lib = library(f"fismc_reference_m{m}", [pose, solve, more], extra)
        self.compiled = lib is not None
        if lib is not None:
            common = [ctypes.c_int, _D, _D, _D, ctypes.c_double, ctypes.c_double, ctypes.c_double]
            self._grid = lib.fismc_ref_run_grid
            self._grid.argtypes = common + [_LL, _LL, _D, _D, _D, _LLP, _D]
            self._table = lib.fismc_ref_run_table
            self._table.argtypes = common + [_LL, _D, _D, _LL, _D, _D, _D, _LLP, _D]
            for fn in (self._grid, self._table):
                fn.restype = ctypes.c_int
        else:
            self._python = [NativeFunction(fn) for fn in (pose, solve, more)]

    def __reduce__(self):
        return reference_kernel, (self.m,)  # one per process, as `reference_kernel` gives

    def grid(self, setting, grid, seeds, rates, k0, k1, poses=None):
        """Points ``k0 <= k < k1`` of the seed grid, in place: ``seeds[k]`` (theta_d) and
        ``rates[k]`` (dtheta_d) at ``t = k grid``, each from the point before it
        (point 0 from ``seeds[0]``, the start configuration).

        Parameters
        ----------
        setting : ReferenceSetting
        grid : float
        seeds, rates : ndarray, shape (points, m), C-contiguous float64
        k0, k1 : int
        poses : ndarray, shape (points, POSE), optional
            The path's poses, where the setting has no circle.

        Returns
        -------
        status : int
            0, 1 (Newton did not reach its limit) or 2 (a function failed).
        at : int
            The last point tried.
        err : float
            The pose error there.
        """
        if not self.compiled:
            return self._grid_python(setting, grid, seeds, rates, k0, k1, poses)
        at, err = ctypes.c_longlong(k0), ctypes.c_double(0.0)
        status = self._grid(*self._common(setting), float(grid), int(k0), int(k1),
                            _ptr(poses), _ptr(seeds), _ptr(rates), ctypes.byref(at),
                            ctypes.byref(err))  # fmt: skip
        return status, int(at.value), float(err.value)

    def table(self, setting, grid, seeds, rates, times, poses=None):
        """The reference ``(theta_d, dtheta_d, ddtheta_d, p_d)`` at ``times``, one row each.

        Returns
        -------
        rows : ndarray, shape (len(times), 3 m + 3)
            Filled up to ``at``.
        status, at, err
            As `grid`.
        """
        times = np.ascontiguousarray(times, dtype=float)
        rows = np.zeros((times.size, 3 * self.m + 3))
        if not times.size:
            return rows, 0, 0, 0.0
        if not self.compiled:
            return self._table_python(setting, grid, seeds, rates, times, poses, rows)
        at, err = ctypes.c_longlong(0), ctypes.c_double(0.0)
        status = self._table(*self._common(setting), float(grid), len(seeds), _ptr(seeds),
                             _ptr(rates), times.size, _ptr(times), _ptr(poses), _ptr(rows),
                             ctypes.byref(at), ctypes.byref(err))  # fmt: skip
        return rows, status, int(at.value), float(err.value)

    @staticmethod
    def _common(setting):
        return (int(setting.circle is not None), _ptr(setting.circle), _ptr(setting.weights),
                _ptr(setting.chain), setting.tol, setting.floor)  # fmt: skip

    # The same steps where nothing is compiled (c/reference.h, line for line).

    def _solve_python(self, setting, seed, pose):
        _, solve, more = self._python
        limit = max(setting.tol, setting.floor * max(1.0, float(np.abs(seed).max())))
        r, err = solve(seed, pose, setting.weights, setting.chain)
        for _ in range(MORE_CALLS):
            if err[0, 0] < limit:
                break
            r, err = more(r[: self.m, 0].copy(), pose, setting.weights, setting.chain)
        return r[:, 0], float(err[0, 0]), limit

    def _pose_python(self, setting, t, poses, k):
        if setting.circle is None:
            return poses[k]
        return self._python[0](t, setting.circle)[0][:, 0]

    def _grid_python(self, setting, grid, seeds, rates, k0, k1, poses):
        m, err = self.m, 0.0
        for k in range(k0, k1):
            seed = seeds[max(k - 1, 0)]
            pose = self._pose_python(setting, k * grid, poses, k)
            r, err, limit = self._solve_python(setting, seed, pose)
            if not err < limit:
                return 1, k, err
            seeds[k], rates[k] = r[:m], r[m : 2 * m]
        return 0, k1 - 1, err

    def _table_python(self, setting, grid, seeds, rates, times, poses, rows):
        m, n = self.m, len(seeds)
        for k, t in enumerate(times):
            i = min(max(int(t / grid), 0), n - 2)
            s = min(max((t - i * grid) / grid, 0.0), 1.0)
            h = (2 * s * s * s - 3 * s * s + 1, s * s * s - 2 * s * s + s,
                 3 * s * s - 2 * s * s * s, s * s * s - s * s)  # fmt: skip
            seed = (h[0] * seeds[i] + h[1] * grid * rates[i] + h[2] * seeds[i + 1]
                    + h[3] * grid * rates[i + 1])  # fmt: skip
            pose = self._pose_python(setting, t, poses, k)
            rows[k, : 3 * m], err, limit = self._solve_python(setting, seed, pose)
            rows[k, 3 * m :] = pose[:3]
            if not err < limit:
                return rows, 1, k, err
        return rows, 0, times.size - 1, err


def _ptr(array):
    if array is None:
        return None
    if array.dtype != np.float64 or not array.flags.c_contiguous:
        raise ValueError("the reference loop takes C-contiguous float64 arrays")
    return array.ctypes.data_as(_D)


@functools.cache
def reference_kernel(m):
    """The `ReferenceKernel` of m-joint arms, built (or loaded) once."""
    return ReferenceKernel(m)
