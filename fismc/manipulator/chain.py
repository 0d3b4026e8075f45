"""The kinematic chain of a serial arm: per joint a fixed transform, then a turn about z.

Joint ``i`` moves frame ``i`` relative to frame ``i - 1`` by
``T_{i-1,i}(theta_i) = origin_i RotZ(theta_i)``, where ``origin_i`` is a fixed
homogeneous transform; the end effector sits at ``tip`` in frame ``m``. Modified
(Craig) D-H is one way of writing ``origin_i``: ``RotX(alpha_{i-1}) TransX(a_{i-1})
TransZ(d_i)`` (``TransZ`` commutes with ``RotZ``), so Table 1 gives
``R = RotX(alpha)`` and ``p = (a, -sin(alpha) d, cos(alpha) d)``. A URDF joint
(an origin with ``rpy``, an axis other than z) is another (`fismc.manipulator.urdf`):
its frame is turned so that its axis is z. The compiled model takes the chain as one
vector (`Chain.vector`), so one library serves every arm of the same number of joints.
"""

import functools
import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Chain", "JointLimits", "dh_chain", "transform", "turn_z_onto", "named_configurations"]


def transform(R=None, p=None):
    """The 4 x 4 homogeneous transform of rotation ``R`` and translation ``p``."""
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    if p is not None:
        T[:3, 3] = p
    return T


def turn_z_onto(axis):
    """A rotation ``Q`` with ``Q @ (0, 0, 1) = axis`` (unit): the identity for ``+z``.

    Rodrigues' formula about ``z x axis``; ``-z`` is a half turn about ``x``.
    """
    a = np.asarray(axis, dtype=float)
    c = a[2]
    if c <= -1.0 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    v = np.array([-a[1], a[0], 0.0])  # z x a
    vx = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + vx + vx @ vx / (1.0 + c)


@dataclass(frozen=True)
class Chain:
    """Fixed transforms of a serial chain of revolute joints turning about their z axes.

    Attributes
    ----------
    origins : ndarray, shape (m, 4, 4)
        ``origin_i``: frame ``i`` at ``theta_i = 0`` in frame ``i - 1`` (frame 0 is
        the base).
    tip : ndarray, shape (4, 4)
        The end effector in frame ``m``.
    names : tuple of str
        The joints' names.

    Examples
    --------
    >>> c = dh_chain([0.0, np.pi / 2], [0.0, 0.5], [0.3, 0.1])
    >>> c.m, c.vector.shape
    (2, (36,))
    """

    origins: np.ndarray
    tip: np.ndarray
    names: tuple

    def __post_init__(self):
        origins = np.asarray(self.origins, dtype=float)
        tip = np.asarray(self.tip, dtype=float)
        if origins.ndim != 3 or origins.shape[1:] != (4, 4) or origins.shape[0] < 1:
            raise ValueError(f"origins must have shape (m, 4, 4), m >= 1, got {origins.shape}")
        if tip.shape != (4, 4):
            raise ValueError(f"tip must be a 4 x 4 transform, got shape {tip.shape}")
        for what, T in [*((f"origins[{i}]", T) for i, T in enumerate(origins)), ("tip", tip)]:
            R = T[:3, :3]
            if not np.all(np.isfinite(T)) or not np.allclose(R @ R.T, np.eye(3), atol=1e-9):
                raise ValueError(f"{what} must be a finite rigid transform, got\n{T}")
        names = tuple(str(n) for n in self.names)
        if len(names) != origins.shape[0] or len(set(names)) != len(names):
            raise ValueError(f"names must be {origins.shape[0]} distinct joint names, got {names}")
        object.__setattr__(self, "origins", origins)
        object.__setattr__(self, "tip", tip)
        object.__setattr__(self, "names", names)

    @property
    def m(self):
        """Number of joints."""
        return self.origins.shape[0]

    @functools.cached_property
    def rows(self):
        """For each joint and then the tip, its rotation (row by row) and its translation:
        ``(m + 1, 12)`` (`fismc.model.kinematics.CHAIN`)."""
        out = np.array([np.concatenate((T[:3, :3].reshape(-1), T[:3, 3]))
                        for T in (*self.origins, self.tip)])  # fmt: skip
        out.flags.writeable = False
        return out

    @property
    def vector(self):
        """The chain as the compiled functions take it: `rows`, one after the other."""
        return self.rows.reshape(-1)

    @property
    def reach(self):
        """An upper bound of the tip's distance from the base origin, m: the lengths of
        the fixed offsets added up."""
        offsets = [*self.origins[:, :3, 3], self.tip[:3, 3]]
        return float(sum(np.linalg.norm(p) for p in offsets))


def dh_chain(alpha, a, d, names=None):
    """The chain of a modified D-H table (Table 1): ``origin_i = RotX(alpha) TransX(a)
    TransZ(d)``, the tip at frame ``m``'s origin.

    ``cos`` and ``sin`` are libm's (`math`), as the generated C computed them from the table.
    """
    origins = []
    for al, ai, di in zip(alpha, a, d, strict=True):
        ca, sa = math.cos(al), math.sin(al)
        R = np.array([[1.0, 0.0, 0.0], [0.0, ca, -sa], [0.0, sa, ca]])
        origins.append(transform(R, [ai, -sa * di, ca * di]))
    m = len(origins)
    names = [f"joint{i + 1}" for i in range(m)] if names is None else names
    return Chain(np.array(origins), np.eye(4), tuple(names))


@dataclass(frozen=True)
class JointLimits:
    """What each joint may do (a URDF's ``<limit>``): ``inf`` where nothing is said.

    Attributes
    ----------
    lower, upper : ndarray, shape (m,)
        Position limits, rad.
    velocity : ndarray, shape (m,)
        Speed limits, rad/s.
    effort : ndarray, shape (m,)
        Torque limits, N m (a torque-limit block's bound).

    Examples
    --------
    >>> JointLimits.none(2).effort
    array([inf, inf])
    """

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray

    def __post_init__(self):
        for name in ("lower", "upper", "velocity", "effort"):
            object.__setattr__(self, name, np.array(getattr(self, name), dtype=float))
        shapes = {getattr(self, n).shape for n in ("lower", "upper", "velocity", "effort")}
        if len(shapes) != 1 or len(shapes.pop()) != 1:
            raise ValueError("lower, upper, velocity and effort must be vectors of one length")
        bad = np.flatnonzero(~(self.lower <= self.upper))
        if bad.size:
            k = int(bad[0])
            raise ValueError(f"joint {k}: lower limit {self.lower[k]} > upper {self.upper[k]}")
        for name in ("velocity", "effort"):
            value = getattr(self, name)
            if np.any(~(value > 0)):
                k = int(np.flatnonzero(~(value > 0))[0])
                raise ValueError(f"joint {k}: {name} limit must be > 0, got {value[k]}")

    @classmethod
    def none(cls, m):
        """No limits on ``m`` joints."""
        inf = np.full(m, np.inf)
        return cls(-inf, inf, inf, inf)


def named_configurations(configurations, q_start, m):
    """``(configurations, q_start)`` of an arm of ``m`` joints: each named configuration
    as ``m`` finite angles, and the start configuration (a name among them, angles, or
    None) as angles or None; a `ValueError` names a bad one."""

    def angles(name, value):
        q = np.array(value, dtype=float).reshape(-1)
        if q.shape != (m,) or not np.all(np.isfinite(q)):
            raise ValueError(f"{name} must be {m} finite angles, got {value}")
        return q

    named = {str(k): angles(f"configurations[{k!r}]", v) for k, v in dict(configurations).items()}
    if isinstance(q_start, str):
        if q_start not in named:
            raise ValueError(
                f"q_start {q_start!r} is not one of the configurations {sorted(named)}"
            )
        return named, named[q_start]
    return named, None if q_start is None else angles("q_start", q_start)
