"""The target's path: `PathPoint` (a pose and its first two derivatives), the paper's
`circle_path` and an arm's `start_path`, and the checks of a path of one's own: each
point's fields, its derivatives on the reference's seed grid by central differences, and
between the times a run evaluates it by the trapezoid rule (`_check_along`,
docs/errors.md).
"""

from dataclasses import dataclass, field

import numpy as np

from ..model.path import POSE

__all__ = ["PathPoint", "CirclePath", "circle_path", "start_path"]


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

    Examples
    --------
    >>> pt = PathPoint(np.zeros(3), np.array([1.0, 0, 0]), np.zeros(3))
    >>> pt.rotation.shape, pt.angular_velocity
    ((3, 3), array([0., 0., 0.]))
    """

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    angular_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    angular_acceleration: np.ndarray = field(default_factory=lambda: np.zeros(3))


#: Step of the central differences that check a path's derivatives, s.
FD_STEP = 1e-4


#: Allowed mismatch between a path's derivatives and its central differences, relative.
FD_TOLERANCE = 1e-4


#: Round-off allowed in the change of a path quantity between two times, relative to the
#: quantity (64 eps: a few roundings of a few terms of p(t), and times a few ulp apart).
ROUNDOFF = 64 * np.finfo(float).eps


_FIELDS = {
    "position": (3,),
    "velocity": (3,),
    "acceleration": (3,),
    "rotation": (3, 3),
    "angular_velocity": (3,),
    "angular_acceleration": (3,),
}


def _check_point(pt, t):
    """`ValueError` naming the field of ``path(t)`` that is not a finite array of its shape."""
    if not isinstance(pt, PathPoint):
        raise ValueError(f"path(t) must return a PathPoint, got {type(pt).__name__} at t = {t:g} s")
    for name, shape in _FIELDS.items():
        got = getattr(pt, name)
        try:
            value = np.asarray(got, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"path({t:g}).{name} must be numbers, got {got!r}") from None
        if value.shape != shape:
            raise ValueError(f"path({t:g}).{name} must have shape {shape}, got {value.shape}")
        if not np.all(np.isfinite(value)):
            raise ValueError(f"path({t:g}).{name} must be finite, got {value}")
    R = np.asarray(pt.rotation, dtype=float)
    if np.abs(R.T @ R - np.eye(3)).max() > 1e-9:
        raise ValueError(f"path({t:g}).rotation must be a rotation matrix (orthonormal)")


def _stacked(points, times, name):
    """Field ``name`` of every point as one array; a bad point is named (`_check_point`)."""
    try:
        out = np.array([np.asarray(getattr(pt, name), dtype=float) for pt in points])
    except (AttributeError, TypeError, ValueError):
        out = None
    if out is None or out.shape != (len(points), *_FIELDS[name]) or not np.isfinite(out).all():
        for pt, t in zip(points, times, strict=True):
            _check_point(pt, t)
    return out


def _check_derivatives(path, times, points):
    """Compare the path's derivatives with central differences of step `FD_STEP` at every
    time of ``times`` (``points`` is the path there): the check of the seed grid and of a
    time asked on its own. A `ValueError` names the worst mismatch and its time."""
    times = np.asarray(times, dtype=float)
    before = [path(t) for t in times - FD_STEP]
    after = [path(t) for t in times + FD_STEP]

    def field(pts, shift, name):
        return _stacked(pts, times + shift, name)

    def rate(name):
        return (field(after, FD_STEP, name) - field(before, -FD_STEP, name)) / (2 * FD_STEP)

    # dR/dt R^T = skew(w)
    angular = _vee(np.einsum("kij,klj->kil", rate("rotation"), field(points, 0.0, "rotation")))
    checks = (
        ("velocity", rate("position")),
        ("acceleration", rate("velocity")),
        ("angular_velocity", angular),
        ("angular_acceleration", rate("angular_velocity")),
    )
    for name, fd in checks:
        given = field(points, 0.0, name)
        scale = np.maximum(np.maximum(np.abs(fd).max(axis=1), np.abs(given).max(axis=1)), 1e-3)
        off = np.abs(given - fd).max(axis=1)
        bad = off > FD_TOLERANCE * scale
        if bad.any():
            k = int(np.argmax(off / scale))
            raise ValueError(
                f"the path's {name} differs from its central difference at {int(bad.sum())} "
                f"of {times.size} times, worst at t = {times[k]:g} s: {given[k]} against "
                f"{fd[k]} (mismatch {off[k]:.3g}): give the derivatives of the path's position"
            )


def _vee(M):
    """The vectors of the skew parts of 3 x 3 matrices, one row per matrix."""
    return 0.5 * np.stack([M[:, 2, 1] - M[:, 1, 2], M[:, 0, 2] - M[:, 2, 0],
                           M[:, 1, 0] - M[:, 0, 1]], axis=1)  # fmt: skip


def _rotation_vectors(R0, R1):
    """The rotation vectors of ``R1 R0^T`` (base frame), one row per pair."""
    M = np.einsum("kij,klj->kil", R1, R0)
    s = _vee(M)
    sin = np.linalg.norm(s, axis=1)
    angle = np.arctan2(sin, 0.5 * (np.trace(M, axis1=1, axis2=2) - 1.0))
    ratio = np.divide(angle, sin, out=np.ones_like(sin), where=sin > 0)
    return s * ratio[:, None]


def _check_along(times, f):
    """Check a path between the times it is evaluated at (sorted, distinct, two or more):
    each quantity's change over ``h = t[k+1] - t[k]`` against the trapezoid rule on its
    derivative, ``h (d[k] + d[k+1]) / 2``, for position / velocity, velocity /
    acceleration, rotation / angular velocity and angular velocity / angular acceleration.

    The rule's error is ``h^3/12`` times the second derivative of ``d``; it is estimated
    from the path's own next derivative, ``h^2/12 |change of d' over the pair|`` (doubled),
    where ``d'`` is the acceleration (or angular acceleration) given by the path and, for
    the accelerations, the divided differences of the accelerations themselves; the
    rotation adds the rule's commutator term ``h^3/12 |w x dw|``. On top of that a relative
    `FD_TOLERANCE` of ``h max|d|`` and the round-off of the values differenced
    (`ROUNDOFF` of their size). So a velocity wrong, a position moved or an
    acceleration wrong anywhere between two times of a run is seen, not only on the seed
    grid.

    Returns
    -------
    (int, ValueError) or None
        The first time's index of the first pair that fails, and the error naming the
        worst pair, its mismatch and what was allowed.
    """
    t = np.asarray(times, dtype=float)
    h = np.diff(t)[:, None]
    R = f["rotation"]

    def divided(g):  # the derivative of g at each time from its own divided differences
        d = np.diff(g, axis=0) / h
        return np.vstack((d[:1], 0.5 * (d[:-1] + d[1:]), d[-1:]))

    def pair_max(g):
        a = np.abs(g).max(axis=1)
        return np.maximum(a[1:], a[:-1])

    commutator = np.linalg.norm(np.cross(f["angular_velocity"], f["angular_acceleration"]),
                                axis=1)  # fmt: skip
    checks = (
        ("velocity", "position", np.diff(f["position"], axis=0), "acceleration", "m"),
        ("acceleration", "velocity", np.diff(f["velocity"], axis=0), None, "m/s"),
        ("angular_velocity", "rotation", _rotation_vectors(R[:-1], R[1:]),
         "angular_acceleration", "rad"),
        ("angular_acceleration", "angular_velocity", np.diff(f["angular_velocity"], axis=0),
         None, "rad/s"),
    )  # fmt: skip
    failures = []
    for name, of, change, given_next, unit in checks:
        # the round-off of the values differenced, at times that differ in their last bits
        roundoff = ROUNDOFF if of == "rotation" else ROUNDOFF * pair_max(f[of].reshape(t.size, -1))
        d = f[name]
        nxt = f[given_next] if given_next else divided(d)
        rule = 0.5 * h * (d[1:] + d[:-1])
        off = np.abs(change - rule).max(axis=1)
        scale = np.maximum(np.maximum(pair_max(d), np.abs(change / h).max(axis=1)), 1e-3)
        allowed = (roundoff + FD_TOLERANCE * scale * h[:, 0]
                   + 2 * h[:, 0] ** 2 / 12 * np.abs(np.diff(nxt, axis=0)).max(axis=1))  # fmt: skip
        if of == "rotation":
            allowed += 2 * h[:, 0] ** 3 / 12 * np.maximum(commutator[1:], commutator[:-1])
        bad = off > allowed
        if bad.any():
            k = int(np.argmax(off / allowed))
            failures.append((int(np.flatnonzero(bad)[0]), ValueError(
                f"the path's {name} does not integrate to its {of.replace('_', ' ')} at "
                f"{int(bad.sum())} of {h.size} steps between the {t.size} times it is "
                f"evaluated at, worst from t = {t[k]:.6g} to {t[k + 1]:.6g} s: the change "
                f"{off[k]:.3g} {unit} off the trapezoid rule (allowed {allowed[k]:.3g}): "
                "give the derivatives of the path's position")))  # fmt: skip
    return min(failures, key=lambda failure: failure[0]) if failures else None


class CirclePath:
    """A horizontal circle at constant speed, ``path(t) -> PathPoint`` (see `circle_path`).

    Its `numbers` are what the compiled reference evaluates it from
    (`fismc.model.path.build_circle_pose`), in a block and in an exported FMU.
    """

    def __init__(self, radius, centre, omega, rotation):
        self.radius, self.omega = float(radius), float(omega)
        self.centre = np.asarray(centre, dtype=float)
        self.rotation = np.array(rotation, dtype=float)  # contiguous copy

    def __call__(self, t):
        r, w, c = self.radius, self.omega, self.centre
        cs_, sn = np.cos(w * t), np.sin(w * t)
        return PathPoint(
            position=c + r * np.array([cs_, sn, 0.0]),
            velocity=r * w * np.array([-sn, cs_, 0.0]),
            acceleration=-r * w**2 * np.array([cs_, sn, 0.0]),
            rotation=self.rotation,
        )

    def positions(self, times):
        """``p_d`` at many times at once, shape (3, len(times)), m.

        Examples
        --------
        >>> circle_path().positions(np.array([0.0, 80.0])).round(6)
        array([[10.72,  0.72],
               [ 0.  , 10.  ],
               [ 1.  ,  1.  ]])
        """
        w = self.omega * np.asarray(times, dtype=float)
        return self.centre.reshape(3, 1) + self.radius * np.vstack(
            (np.cos(w), np.sin(w), np.zeros_like(w))
        )

    @property
    def numbers(self):
        """Radius, centre, omega and the rotation in column order: the ``circle`` input of
        `fismc.model.path.build_circle_pose`, which evaluates it in compiled code."""
        return np.concatenate(([self.radius], self.centre, [self.omega],
                               self.rotation.ravel(order="F")))  # fmt: skip


def circle_path(radius=10.0, centre=(0.72, 0.0, 1.0), omega=np.pi / 160, rotation=None):
    """A horizontal circle at constant speed; by default the paper's (Sec. 4, conventions §4).

    ``p_d(t) = (r cos(omega t) + c_x, r sin(omega t) + c_y, c_z)``; the paper has
    r = 10 m, c = (0.72, 0, 1) m, omega = pi/160 rad/s, and the base orientation.

    Parameters
    ----------
    radius, centre, omega : float, array_like of 3, float
    rotation : array_like (3, 3), optional
        The orientation held along the path (the base frame by default).

    Returns
    -------
    CirclePath
        ``path(t) -> PathPoint``.

    Examples
    --------
    >>> path = circle_path()  # the paper's
    >>> path(0.0).position, path(80.0).position.round(6)
    (array([10.72,  0.  ,  1.  ]), array([ 0.72, 10.  ,  1.  ]))
    """
    return CirclePath(radius, centre, omega, np.eye(3) if rotation is None else rotation)


def start_path(arm, radius=0.05, period=32.0):
    """The default path of an arm: the paper's circle if it starts at the arm's start pose,
    else a horizontal circle of ``radius`` that starts at the end effector at
    ``arm.params.q_start``, holding its orientation, one turn per ``period`` s.

    Parameters
    ----------
    arm : Manipulator
        With ``params.q_start``.
    radius : float
        Of the circle, m.
    period : float
        Of one turn, s.

    Returns
    -------
    callable
        ``path(t) -> PathPoint``.

    Examples
    --------
    >>> from fismc.manipulator import Manipulator, paper_arm, puma560_arm
    >>> start_path(Manipulator(paper_arm()))(0.0).position  # the paper's circle
    array([10.72,  0.  ,  1.  ])
    >>> pt = start_path(Manipulator(puma560_arm()))(0.0)
    >>> pt.position.shape
    (3,)
    """
    q = arm.params.q_start
    if q is None:
        raise ValueError("the arm has no q_start: give ArmParameters(q_start=...) or a path")
    pose = arm.fk(q)
    paper = circle_path()
    if np.allclose(paper(0.0).position, pose[:3, 3], atol=1e-6) and np.allclose(
        pose[:3, :3], np.eye(3), atol=1e-6
    ):
        return paper
    centre = pose[:3, 3] - np.array([radius, 0.0, 0.0])
    return circle_path(radius, centre, 2 * np.pi / period, rotation=pose[:3, :3])


def _fields(points, times):
    """Every field of the path points as one array each (`_stacked`)."""
    return {name: _stacked(points, times, name) for name in _FIELDS}


def _poses(fields):
    """The poses (`fismc.model.path.POSE`) of path points (`_fields`), one row each."""
    n = len(fields["position"])
    rotation = fields["rotation"].transpose(0, 2, 1).reshape(n, 9)  # columns in a row
    poses = np.ascontiguousarray(np.hstack((
        fields["position"], rotation, fields["velocity"], fields["angular_velocity"],
        fields["acceleration"], fields["angular_acceleration"],
    )))  # fmt: skip
    return poses.reshape(n, POSE)
