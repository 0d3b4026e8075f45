"""Bodies in the water: the fluid, and a link's strip bodies from its shape (a URDF's
collision geometry, or a `HydroBody` the user gives), in the link's frame.

A cylinder is a strip body along its axis (drag width ``D = 2 r``, area ``A = pi r²``);
a box one along its longest edge (``A`` its cross-section, ``D`` the mean of the other
two edges); a sphere a body without a direction (drag ``½ rho_w C_D pi r² |u| u``, added
mass ``rho_w C_M V``). Each displaces its volume, whose buoyancy acts at its centre. A
mesh has no such form: its link needs a `HydroBody`.
"""

import math
from dataclasses import dataclass

import numpy as np

from .bodies import Strip, strip_coefficients, tube_coefficients

__all__ = ["Fluid", "HydroBody", "FLUIDS", "fluid_of", "cylinder", "box", "sphere", "hydro_bodies"]


@dataclass(frozen=True)
class Fluid:
    """The water an arm moves in.

    Parameters
    ----------
    density : float
        kg/m³ (the paper's sea water: 1025.9).
    C_D : float
        Drag coefficient of every body's cross-section (the paper's 1.05).
    C_M : float
        Added-mass coefficient C_a (the paper's "C_M = 0.8", conventions §2).
    n_gauss : int
        Gauss-Legendre points per strip body.

    Examples
    --------
    >>> FLUIDS["sea water"].density
    1025.9
    """

    density: float = 1025.9
    C_D: float = 1.05
    C_M: float = 0.8
    n_gauss: int = 8

    def __post_init__(self):
        for name in ("density", "C_D", "C_M"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"Fluid.{name} must be a finite number >= 0, got {value!r}")
        if int(self.n_gauss) != self.n_gauss or self.n_gauss < 1:
            raise ValueError(f"Fluid.n_gauss must be an integer >= 1, got {self.n_gauss!r}")


#: Named fluids for ``from_urdf(fluid=...)``.
FLUIDS = {"sea water": Fluid(), "fresh water": Fluid(density=998.2)}


@dataclass(frozen=True)
class HydroBody:
    """A link's body in the water, where its collision geometry is a mesh (or to replace it).

    A straight strip body of ``length`` along ``axis`` centred at ``centre``, with a
    circular cross-section of ``radius``; all in the URDF link's frame.

    Parameters
    ----------
    radius : float
        m, > 0: drag width ``2 radius``, added-mass area ``pi radius²``.
    length : float
        m, > 0.
    axis : array_like, shape (3,)
        Direction of the body (normalised).
    centre : array_like, shape (3,)
        Middle of the body, m.
    C_D, C_M : float, optional
        The fluid's by default.
    volume : float, optional
        Displaced volume, m³ (``pi radius² length`` by default): the buoyancy.
    cob : array_like, shape (3,), optional
        Centre of buoyancy, m (``centre`` by default).

    Examples
    --------
    >>> body = HydroBody(radius=0.05, length=0.4, axis=(2, 0, 0))
    >>> body.axis, round(body.volume, 9)  # pi r^2 l
    ((1.0, 0.0, 0.0), 0.003141593)
    """

    radius: float
    length: float
    axis: tuple = (0.0, 0.0, 1.0)
    centre: tuple = (0.0, 0.0, 0.0)
    C_D: float = None
    C_M: float = None
    volume: float = None
    cob: tuple = None

    def __post_init__(self):
        set_ = object.__setattr__
        for name in ("radius", "length"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"HydroBody.{name} must be a finite number > 0, got {value!r}")
        for name in ("C_D", "C_M", "volume"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value >= 0):
                raise ValueError(f"HydroBody.{name} must be a finite number >= 0, got {value!r}")
        axis = np.array(self.axis, dtype=float).reshape(-1)
        if axis.shape != (3,) or not np.all(np.isfinite(axis)) or not np.linalg.norm(axis) > 0:
            raise ValueError(f"HydroBody.axis must be a non-zero 3-vector, got {self.axis!r}")
        set_(self, "axis", tuple(float(v) for v in axis / np.linalg.norm(axis)))
        for name in ("centre", "cob"):
            value = getattr(self, name)
            if value is None:
                continue
            vec = np.array(value, dtype=float).reshape(-1)
            if vec.shape != (3,) or not np.all(np.isfinite(vec)):
                raise ValueError(f"HydroBody.{name} must be a finite 3-vector, got {value!r}")
            set_(self, name, tuple(float(v) for v in vec))
        if self.volume is None:
            set_(self, "volume", math.pi * self.radius**2 * self.length)
        if self.cob is None:
            set_(self, "cob", self.centre)


def _tube(fluid, axis, centre, radius, length, C_D=None, C_M=None):
    """The strip of a circular cross-section of ``radius`` along the unit ``axis`` for
    ``length``, centred at ``centre``; the fluid's coefficients unless given."""
    C_D = fluid.C_D if C_D is None else C_D
    C_M = fluid.C_M if C_M is None else C_M
    coef = tube_coefficients(fluid.density, C_D, C_M, radius)
    return Strip(-1, centre - 0.5 * length * axis, axis, length, coef)


def cylinder(fluid, R, centre, radius, length):
    """A cylinder along the z axis of ``R`` centred at ``centre``: ``(strip, volume, centre)``."""
    strip = _tube(fluid, R[:, 2], centre, radius, length)
    return strip, np.pi * (radius * radius) * length, centre


def box(fluid, R, centre, size):
    """A box of edges ``size`` along the axes of ``R``, a strip along its longest edge."""
    k = int(np.argmax(size))
    others = np.delete(np.asarray(size, dtype=float), k)
    axis, length = R[:, k], float(size[k])
    area, width = float(others[0] * others[1]), float(others.mean())
    coef = strip_coefficients(fluid.density, fluid.C_D, fluid.C_M, width, area)
    return Strip(-1, centre - 0.5 * length * axis, axis, length, coef), area * length, centre


def sphere(fluid, centre, radius):
    """A sphere: a body without a direction, its coefficients its totals."""
    volume = 4.0 / 3.0 * math.pi * radius**3
    coef = strip_coefficients(fluid.density, fluid.C_D, fluid.C_M, math.pi * radius * radius,
                              volume)  # fmt: skip
    return Strip(-1, centre, np.zeros(3), 0.0, coef), volume, centre


def hydro_bodies(body, fluid):
    """``[(strip, volume, centre of buoyancy)]`` of a user's `HydroBody` (or a list)."""
    out = []
    for b in body if isinstance(body, (list, tuple)) else [body]:
        if not isinstance(b, HydroBody):
            raise TypeError(f"bodies values must be HydroBody, got {type(b).__name__}")
        strip = _tube(fluid, np.array(b.axis), np.array(b.centre), b.radius, b.length, b.C_D,
                      b.C_M)  # fmt: skip
        out.append((strip, b.volume, np.array(b.cob)))
    return out


def fluid_of(fluid):
    """The `Fluid` of ``fluid``: None (air), a `Fluid` or a name in `FLUIDS`."""
    if fluid is None or isinstance(fluid, Fluid):
        return fluid
    if isinstance(fluid, str) and fluid in FLUIDS:
        return FLUIDS[fluid]
    raise ValueError(f"fluid must be None (air), a Fluid or one of {sorted(FLUIDS)}, got {fluid!r}")
