"""Reference block of Fig. 2: desired path ``p_d(t)`` -> inverse kinematics -> ``theta_d``.

conventions §4: ``theta_d`` solves the pose of the path on the branch of the start
configuration, ``dtheta_d = J^-1 [v_d; w_d]`` and
``ddtheta_d = J^-1 ([a_d; dw_d] - dJ dtheta_d)``. At construction the path is
followed once by continuation on a coarse grid; each evaluation then starts a
Newton polish from that grid, so the output is exact to the IK tolerance at
any ``t`` (not only on grid points) and the block stays a pure function of t.
Both run in one compiled loop (`fismc.native.reference`), the one the FMUs run; a
circle path is evaluated there too, any other path in Python first.
"""

from dataclasses import dataclass

import control as ct
import numpy as np

from ..manipulator.inverse_kinematics import IKError
from ..model.path import POSE
from ..native.reference import ReferenceSetting, reference_kernel
from .declaration import declare_horizon, declare_time_function, own
from .parameters import as_numbers
from .paths import (
    CirclePath,
    _check_along,
    _check_derivatives,
    _check_point,
    _fields,
    _poses,
    start_path,
)
from .signals import labels

__all__ = ["reference_block", "ReferenceTable", "reference_table"]


class _Kept:
    """``table([t])``'s row at ``t``, every time asked kept (up to 2^16 of them, 8 MB: 300 s
    of RK4 at dt = 0.01 s), so that runs of one reference block on the same grid compute
    its IK once. It pickles without what it kept (a block sent to a Dask worker)."""

    LIMIT = 1 << 16

    def __init__(self, table):
        self.table, self.kept = table, {}

    def __call__(self, t):
        y = self.kept.get(t)
        if y is None:
            rows, failed = self.table([t])
            if failed is not None:
                raise failed[1]
            y = rows[0]
            y.flags.writeable = False
            if len(self.kept) >= self.LIMIT:
                self.kept.pop(next(iter(self.kept)))
            self.kept[t] = y
        return y

    def __getstate__(self):
        return {"table": self.table, "kept": {}}


@dataclass(frozen=True)
class ReferenceTable:
    """What a reference block computes from: its seed grid, and what the Newton polish uses.

    Attributes
    ----------
    grid, horizon : float
    seeds, rates : ndarray, shape (points, m)
        ``theta_d`` and ``dtheta_d`` at ``k * grid``.
    setting : fismc.native.reference.ReferenceSetting
        The circle's numbers (None for any other path), the rows of the pose error
        that count (position only for m < 6), the arm's D-H vector, the tolerance.
    path : callable
        ``path(t) -> PathPoint``.
    params : ArmParameters
    """

    grid: float
    horizon: float
    seeds: np.ndarray
    rates: np.ndarray
    setting: ReferenceSetting
    path: object
    params: object


_TABLE = "fismc_reference_table"


def reference_table(sys):
    """The `ReferenceTable` of a reference block, or None."""
    return getattr(sys, _TABLE, None)


#: The most seed-grid points a reference tabulates (horizon / grid).
MAX_GRID_POINTS = 10**6


def _floor_per_radian(params):
    """The pose error round-off leaves per radian of the largest joint angle:
    ``16 eps reach``. A joint that has turned 1000 rad (2e5 s of the paper's circle) takes
    sin and cos of arguments whose last bit is 2e-13 rad, 1e-12 m at the paper arm's
    10.7-m reach; the IK asks for ``max(tol, floor max(1, |q|))``."""
    return 16 * np.finfo(float).eps * params.chain.reach


def reference_block(
    arm, path=None, q_start=None, horizon=300.0, grid=0.25, tol=1e-12, name="reference"
):
    """Reference block: ``theta_d, dtheta_d, ddtheta_d`` and ``p_d`` from a path.

    Parameters
    ----------
    arm : Manipulator
    path : callable, optional
        ``path(t) -> PathPoint``; by default `start_path` (the paper's circle for
        the paper's arm).
    q_start : array_like, optional
        Configuration on the wanted IK branch near ``path(0)``; the arm's
        ``q_start`` by default.
    horizon : float
        Time span of the seed grid, s; beyond it the block refuses ``t`` (`IKError`).
    grid : float
        Spacing of the seed grid, s.
    tol : float
        IK tolerance on the pose error (m and rad); where the joints have wound far
        from zero, the round-off floor ``16 eps reach max|theta|`` if that is larger.
    name : str

    Returns
    -------
    control.NonlinearIOSystem
        No inputs, no states; outputs ``theta_d[i], dtheta_d[i], ddtheta_d[i],
        p_d[0..2]``.

    Examples
    --------
    >>> from fismc.manipulator import Manipulator, paper_arm
    >>> ref = reference_block(Manipulator(paper_arm()), horizon=10.0)
    >>> ref.output(0.0, [], [])[:6].round(5) + 0.0
    array([ 0.     , -0.31127,  2.25492,  0.     , -1.94365,  0.     ])
    """
    path = start_path(arm) if path is None else path
    m = arm.m
    p = arm.params
    if q_start is None:
        q_start = p.q_start
    if q_start is None:
        raise ValueError("q_start is needed: give it here or as ArmParameters(q_start=...)")
    q = as_numbers("q_start", q_start)
    if q.shape != (m,):
        raise ValueError(f"q_start must have {m} entries, got shape {q.shape}")
    if not np.all(np.isfinite(q)):
        raise ValueError(f"q_start must be finite, got {q}")
    # the same pose without large-angle round-off; angles in [-pi, pi] stay bit for bit
    q = np.where(np.abs(q) > np.pi, np.mod(q + np.pi, 2 * np.pi) - np.pi, q)
    for what, value in (("horizon", horizon), ("grid", grid), ("tol", tol)):
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"{what} must be a finite number > 0, got {value!r}")
    if horizon / grid > MAX_GRID_POINTS:
        raise ValueError(
            f"horizon = {horizon:g} s at grid = {grid:g} s needs {horizon / grid:.3g} IK "
            f"points; the limit is {MAX_GRID_POINTS:g}: shorten the horizon or widen the grid"
        )
    weights = np.ones(6) if m >= 6 else np.array([1.0, 1, 1, 0, 0, 0])
    circle = path.numbers if isinstance(path, CirclePath) else None
    setting = ReferenceSetting(circle, weights, p.chain.vector, tol, _floor_per_radian(p))
    kernel = reference_kernel(m)
    times = np.arange(0.0, horizon + grid, grid)
    seeds = np.empty((times.size, m))
    rates = np.empty((times.size, m))
    seeds[0] = q
    poses = None if circle is not None else _path_poses(path, times, check_derivatives=True)[0]
    status, k, err = kernel.grid(setting, grid, seeds, rates, 0, times.size, poses)
    _raise_failure(status, k, times, err, tol, path)

    def table(ts):
        """The outputs at the times ``ts`` and the first failure (`fismc.systems.fused`);
        each distinct time is solved once (RK4's ``t_k + h`` is mostly ``t_{k+1}``)."""
        ts = np.asarray(ts, dtype=float)
        outside = np.flatnonzero(~((ts >= 0.0) & (ts <= horizon + 1e-9)))
        first = int(outside[0]) if outside.size else ts.size
        distinct, index = np.unique(ts[:first], return_inverse=True)
        poses, refused = (None, None) if circle is not None else _path_poses(path, distinct)
        good = distinct if refused is None else distinct[: refused[0]]
        solved, status, k, err = kernel.table(setting, grid, seeds, rates, good, poses)
        failure = (k, _failure(status, distinct[k], err)) if status else refused
        rows = np.zeros((ts.size, solved.shape[1]))
        if failure is not None:  # the rows of the times before the one that failed are filled
            at = int(np.argmax(index >= failure[0]))
            rows[:at] = solved[index[:at]]
            return rows, (at, failure[1])
        rows[:first] = solved[index]
        if first < ts.size:
            return rows, (first, IKError(
                f"reference: t = {ts[first]:g} s is outside its horizon [0, {horizon:g}] s "
                "(reference_block(horizon=...), case(n, T=...))"))  # fmt: skip
        return rows, None

    at = _Kept(table)

    def output(t, x, u, params):
        return at(float(t))  # a pure function of t: RK4 asks twice at each midpoint

    system = ct.nlsys(
        None,
        output,
        name=name,
        inputs=0,
        outputs=labels("theta_d", m)
        + labels("dtheta_d", m)
        + labels("ddtheta_d", m)
        + labels("p_d", m),
    )
    setattr(system, _TABLE, ReferenceTable(grid, horizon, seeds, rates, setting, path, p))
    return declare_time_function(declare_horizon(own(system, False), horizon), at, table)


def _path_poses(path, times, check_derivatives=False):
    """The poses of a Python path at ``times``, each point checked (`_check_point`).

    On the seed grid (``check_derivatives``) its derivatives are checked against central
    differences and a mismatch raised. At the times of a run the path is checked where it
    is used: between those times (`_check_along`), or at a time asked on its own by
    central differences; the poses of the times before the first that fails are returned
    with ``(its index, the error)``.
    """
    if not len(times):
        return np.zeros((0, POSE)), None
    points = [path(float(t)) for t in times]
    refused = None
    if check_derivatives:
        for point, t in zip(points, times, strict=True):
            _check_point(point, t)
        _check_derivatives(path, times, points)
    elif len(times) == 1:
        try:
            _check_derivatives(path, times, points)
        except ValueError as exc:
            refused = (0, exc)
    fields = _fields(points, times)
    if len(times) > 1 and not check_derivatives:
        refused = _check_along(times, fields)
        if refused is not None:
            refused = (refused[0] + 1, refused[1])  # the first time that disagrees
    good = len(points) if refused is None else refused[0]
    return _poses({name: value[:good] for name, value in fields.items()}), refused


def _failure(status, t, err):
    """The exception of a failed evaluation of the compiled reference at ``t``."""
    if status == 2:
        return RuntimeError(f"reference: a compiled function failed at t = {t:.6f} s")
    return IKError(f"reference: IK failed at t = {t:.6f} s (error {err:.2e})")


def _raise_failure(status, k, times, err, tol, path):
    """Raise what the continuation on the seed grid met at point ``k``, if it failed."""
    if status == 1 and k == 0:
        raise ValueError(
            f"the path's start p_d(0) = {path(0.0).position} is not reached from q_start "
            f"(IK error {err:.2e} > tol = {tol:g}): give a q_start near it"
        )
    if status == 1:
        raise IKError(f"reference: path not reachable at t = {times[k]:.3f} s (error {err:.2e})")
    if status:
        raise _failure(status, times[k], err)
