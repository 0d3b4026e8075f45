"""Parameters of an m-DOF underwater manipulator and the registry of presets.

The kinematics follow the modified (Craig) Denavit-Hartenberg convention of the
paper's Table 1 [1]_; the link bodies, fluid and hydrodynamic coefficients are
those of conventions §3 (the paper gives only the material density and the fluid data).
All quantities are SI: metres, radians, kilograms, seconds.

References
----------
.. [1] Han, Tang, Xu, Huang, Xie, "Tracking Control of an Underwater
   Manipulator Using Fractional Integral Sliding Mode and Disturbance
   Observer", Table 1 and Sec. 4.
"""

import functools
from dataclasses import dataclass, field

import numpy as np

from .bodies import link_bodies, link_segments
from .chain import JointLimits, dh_chain, named_configurations

__all__ = ["ArmParameters", "PRESETS", "paper_arm", "puma560_arm"]


def _vector(name, value, length=None):
    arr = np.array(value, dtype=float).reshape(-1)
    if length is not None and arr.shape != (length,):
        raise ValueError(f"{name} must have {length} entries, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or Inf), got {arr}")
    return arr


def _scalar(name, value, low, low_open=True):
    value = float(value)
    if not np.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value}")
    if (low_open and value <= low) or (not low_open and value < low):
        bound = ">" if low_open else ">="
        raise ValueError(f"{name} must be {bound} {low}, got {value}")
    return value


@dataclass(frozen=True)
class ArmParameters:
    """Geometry, link bodies and fluid of an underwater manipulator (conventions §3).

    Parameters
    ----------
    alpha, a, d : array_like, shape (m,)
        Modified D-H table: link twist ``alpha[i] = alpha_{i}`` (rad), link
        length ``a[i] = a_{i}`` (m) and link offset ``d[i] = d_{i+1}`` (m), so
        that row ``i`` is ``T_{i,i+1} = RotX(alpha_i) TransX(a_i) RotZ(theta_{i+1})
        TransZ(d_{i+1})`` (paper Table 1, one column per joint).
    radius : float
        Outer radius of every link tube, m (default 0.10).
    wall : float
        Wall thickness of the tubes, m, ``0 < wall <= radius`` (default 0.01).
    density : float
        Material density of the tubes, kg/m³ (paper: 2700).
    tool_length : float
        Length of the tool tube carried by the last link, m (default 0.3).
    tool_axis : array_like, shape (3,)
        Direction of the tool tube in the last link's frame (default ``+z``).
    rho_w : float
        Water density, kg/m³ (paper: 1025.9); 0 removes buoyancy and
        hydrodynamics.
    C_D : float
        Drag coefficient of the tube cross-section (paper: 1.05).
    C_M : float
        Added-mass coefficient C_a (paper's "C_M = 0.8", conventions §2).
    g : float
        Gravitational acceleration along ``-z`` of the base frame, m/s².
    n_gauss : int
        Gauss-Legendre points per tube segment for the strip integrals.
    configurations : dict, optional
        Named joint configurations, ``name -> m angles`` (rad), as
        robotics-toolbox keeps ``qz``, ``qr``.
    q_start : array_like or str, optional
        The configuration a reference starts its inverse kinematics from (on
        the wanted branch): m angles, or a name in ``configurations``.

    Examples
    --------
    >>> p = ArmParameters(alpha=[0.0, 1.2], a=[0.0, 0.7], d=[0.3, 0.1], tool_length=0.3)
    >>> p.m, p.radius
    (2, 0.1)
    """

    alpha: np.ndarray
    a: np.ndarray
    d: np.ndarray
    radius: float = 0.10
    wall: float = 0.01
    density: float = 2700.0
    tool_length: float = 0.3
    tool_axis: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    rho_w: float = 1025.9
    C_D: float = 1.05
    C_M: float = 0.8
    g: float = 9.81
    n_gauss: int = 8
    configurations: dict = field(default_factory=dict)
    q_start: object = None

    def __post_init__(self):
        alpha = _vector("alpha", self.alpha)
        m = alpha.size
        if m < 1:
            raise ValueError("alpha must have at least one entry (m >= 1 joints)")
        set_ = object.__setattr__
        set_(self, "alpha", alpha)
        set_(self, "a", _vector("a", self.a, m))
        set_(self, "d", _vector("d", self.d, m))
        set_(self, "radius", _scalar("radius", self.radius, 0.0))
        set_(self, "wall", _scalar("wall", self.wall, 0.0))
        if self.wall > self.radius:
            raise ValueError(f"wall must be in (0, radius={self.radius}], got {self.wall}")
        set_(self, "density", _scalar("density", self.density, 0.0))
        set_(self, "tool_length", _scalar("tool_length", self.tool_length, 0.0, False))
        axis = _vector("tool_axis", self.tool_axis, 3)
        norm = np.linalg.norm(axis)
        if norm == 0.0:
            raise ValueError("tool_axis must be a non-zero vector")
        set_(self, "tool_axis", axis / norm)
        for name in ("rho_w", "C_D", "C_M", "g"):
            set_(self, name, _scalar(name, getattr(self, name), 0.0, False))
        if int(self.n_gauss) != self.n_gauss or self.n_gauss < 1:
            raise ValueError(f"n_gauss must be an integer >= 1, got {self.n_gauss}")
        set_(self, "n_gauss", int(self.n_gauss))
        named, q_start = named_configurations(self.configurations, self.q_start, m)
        set_(self, "configurations", named)
        set_(self, "q_start", q_start)

    @property
    def m(self):
        """Number of joints."""
        return self.alpha.size

    @functools.cached_property
    def chain(self):
        """The kinematic chain of the D-H table (`fismc.manipulator.chain.dh_chain`)."""
        return dh_chain(self.alpha, self.a, self.d)

    @property
    def joint_names(self):
        """``joint1 .. jointm``."""
        return self.chain.names

    @property
    def limits(self):
        """No joint limits (a D-H table gives none)."""
        return JointLimits.none(self.m)

    def link_bodies(self):
        """The tubes' mass, inertia and strip points (`fismc.manipulator.bodies`)."""
        return link_bodies(self)

    def segments(self):
        """The tubes, in link frames: what a drawing of the arm shows."""
        return link_segments(self)


def paper_arm(**changes):
    """The paper's 6-DOF arm: Table 1 with the link bodies and fluid of conventions §3.

    Parameters
    ----------
    **changes
        Any `ArmParameters` field to override.

    Examples
    --------
    >>> arm = paper_arm()
    >>> arm.m, float(arm.d[3])
    (6, 6.4)
    """
    table = dict(
        alpha=np.deg2rad([0.0, 90.0, 0.0, 90.0, -90.0, -90.0]),
        a=[0.0, 0.0, 5.0, 0.0, 0.0, 0.0],
        d=[1.195, 0.0, 0.7, 6.4, -0.7, -0.995],
        # conventions §3: end effector at (10.72, 0, 1) m, base orientation, elbow branch
        configurations={
            "theta0": np.deg2rad([0.0, -17.834459611, 129.197233960, 0.0, -111.362774350, 0.0])
        },  # fmt: skip
        q_start="theta0",
    )
    table.update(changes)
    return ArmParameters(**table)


def puma560_arm(**changes):
    """A PUMA 560 under water: Craig's modified D-H table, with tubes of our own.

    The kinematics are Craig's (Introduction to Robotics, 3rd ed., Table 3.4 and
    Fig. 3.21): ``a2 = d4 = 17.0 in = 0.4318 m``, ``a3 = 0.8 in = 0.02032 m``,
    ``d3 = 4.9 in = 0.12446 m``, twists ``(0, -90, 0, -90, 90, -90)`` degrees.
    The bodies are aluminium tubes as conventions §3's but thinner (outer radius
    0.05 m, wall 0.005 m) with a 0.1 m tool along ``+z6``; the fluid is the
    paper's. Configurations: ``qz`` (all zero), ``qn`` (nominal, away from
    singularities, the start by default).

    Parameters
    ----------
    **changes
        Any `ArmParameters` field to override.

    Examples
    --------
    >>> arm = puma560_arm()
    >>> arm.m, float(arm.a[2]), float(arm.d[3])
    (6, 0.4318, 0.4318)
    """
    table = dict(
        alpha=np.deg2rad([0.0, -90.0, 0.0, -90.0, 90.0, -90.0]),
        a=[0.0, 0.0, 0.4318, 0.02032, 0.0, 0.0],
        d=[0.0, 0.0, 0.12446, 0.4318, 0.0, 0.0],
        radius=0.05,
        wall=0.005,
        tool_length=0.1,
        # qn: the best-conditioned pose of a 15-degree grid (cond J = 6.6), the hand
        # at (0.449, 0.124, 0.010) m
        configurations={"qz": np.zeros(6), "qn": np.deg2rad([0.0, -60.0, 30.0, 0.0, 45.0, 0.0])},
        q_start="qn",
    )
    table.update(changes)
    return ArmParameters(**table)


#: Named arms, ``PRESETS[name](**changes) -> ArmParameters``.
PRESETS = {"paper": paper_arm, "puma560": puma560_arm}
