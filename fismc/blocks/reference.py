"""Reference block of Fig. 2: desired path ``p_d(t)`` -> inverse kinematics -> ``theta_d``.

SPEC §4: ``theta_d`` solves the pose of the path on the branch of the start
configuration, ``dtheta_d = J^-1 [v_d; w_d]`` and
``ddtheta_d = J^-1 ([a_d; dw_d] - dJ dtheta_d)``. At construction the path is
followed once by continuation on a coarse grid; each evaluation then starts a
Newton polish from that grid, so the output is exact to the IK tolerance at
any ``t`` (not only on grid points) and the block stays a pure function of t.
"""

import functools
from dataclasses import dataclass, field

import control as ct
import numpy as np

from ..manipulator import THETA0_PAPER
from ..manipulator.inverse_kinematics import IKError, joint_reference_kernel
from .declaration import own
from .signals import labels

__all__ = ["PathPoint", "circle_path", "reference_block"]


@dataclass(frozen=True)
class PathPoint:
    """Pose of the desired path at one time, with its first two derivatives.

    Attributes
    ----------
    position, velocity, acceleration : ndarray, shape (3,)
        m, m/s, m/s² in the base frame.
    rotation : ndarray, shape (3, 3)
        Desired end-effector orientation (identity: the base frame).
    angular_velocity, angular_acceleration : ndarray, shape (3,)
        rad/s, rad/s² in the base frame.
    """

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    angular_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    angular_acceleration: np.ndarray = field(default_factory=lambda: np.zeros(3))


def circle_path(radius=10.0, centre=(0.72, 0.0, 1.0), omega=np.pi / 160):
    """The paper's target path (Sec. 4, SPEC §4), base orientation.

    ``p_d(t) = (r cos(omega t) + c_x, r sin(omega t) + c_y, c_z)``; the paper has
    r = 10 m, c = (0.72, 0, 1) m, omega = pi/160 rad/s.

    Returns
    -------
    callable
        ``path(t) -> PathPoint``.
    """
    c = np.asarray(centre, dtype=float)

    def path(t):
        cs, sn = np.cos(omega * t), np.sin(omega * t)
        return PathPoint(
            position=c + radius * np.array([cs, sn, 0.0]),
            velocity=radius * omega * np.array([-sn, cs, 0.0]),
            acceleration=-radius * omega**2 * np.array([cs, sn, 0.0]),
        )

    return path


def _kernel(p, seed, pt, weights, tol):
    return joint_reference_kernel(
        p.alpha,
        p.a,
        p.d,
        seed,
        pt.position,
        pt.rotation,
        np.concatenate((pt.velocity, pt.angular_velocity)),
        np.concatenate((pt.acceleration, pt.angular_acceleration)),
        weights,
        tol,
    )


def reference_block(
    arm, path=None, q_start=None, horizon=300.0, grid=0.25, tol=1e-12, name="reference"
):
    """Reference block: ``theta_d, dtheta_d, ddtheta_d`` and ``p_d`` from a path.

    Parameters
    ----------
    arm : Manipulator
    path : callable, optional
        ``path(t) -> PathPoint``; the paper's `circle_path` by default.
    q_start : array_like, optional
        Configuration on the wanted IK branch near ``path(0)``; the paper's
        initial configuration by default.
    horizon : float
        Time span of the seed grid, s. Outside it the seed is the nearest end.
    grid : float
        Spacing of the seed grid, s.
    tol : float
        IK tolerance on the pose error (m and rad).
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
    path = circle_path() if path is None else path
    m = arm.m
    p = arm.params
    q = np.asarray(THETA0_PAPER if q_start is None else q_start, dtype=float)
    if q.shape != (m,):
        raise ValueError(f"q_start must have {m} entries, got shape {q.shape}")
    if not horizon > 0 or not grid > 0:
        raise ValueError(f"horizon and grid must be > 0, got {horizon}, {grid}")
    weights = np.ones(6) if m >= 6 else np.array([1.0, 1, 1, 0, 0, 0])
    times = np.arange(0.0, horizon + grid, grid)
    seeds = np.empty((times.size, m))
    rates = np.empty((times.size, m))
    for k, t in enumerate(times):
        q, rates[k], _, err = _kernel(p, q, path(t), weights, tol)
        if not err < tol:
            raise IKError(f"reference: path not reachable at t = {t:.3f} s (error {err:.2e})")
        seeds[k] = q

    @functools.lru_cache(maxsize=8)
    def at(t):
        # cubic Hermite seed from the grid, then Newton to the tolerance
        k = min(max(int(t / grid), 0), times.size - 2)
        s = min(max((t - times[k]) / grid, 0.0), 1.0)
        h00, h10, h01, h11 = (
            2 * s**3 - 3 * s**2 + 1,
            s**3 - 2 * s**2 + s,
            3 * s**2 - 2 * s**3,
            s**3 - s**2,
        )
        seed = (
            h00 * seeds[k] + h10 * grid * rates[k] + h01 * seeds[k + 1] + h11 * grid * rates[k + 1]
        )
        pt = path(t)
        q, dq, ddq, err = _kernel(p, seed, pt, weights, tol)
        if not err < tol:
            raise IKError(f"reference: IK failed at t = {t:.6f} s (error {err:.2e})")
        y = np.concatenate((q, dq, ddq, pt.position))
        y.flags.writeable = False
        return y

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
    return own(system, False)
