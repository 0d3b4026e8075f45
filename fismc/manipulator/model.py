"""The manipulator model: eq. (1) terms, forward dynamics and kinematics of one arm.

The terms of eq. (1) come from the CasADi model (`fismc.model.dynamics`),
compiled once per arm structure (`fismc.native`) and called on flat buffers.
"""

import functools
from dataclasses import dataclass

import numpy as np

from ..model.dynamics import build_dynamics
from ..model.layout import arm_layout
from ..native._binding import NativeFunction
from ..native.build import library
from . import inverse_kinematics, kinematics
from .parameters import ArmParameters
from .serial import SerialArm

__all__ = ["Manipulator", "DynamicsTerms", "CURRENT_VELOCITY", "CURRENT_ACCELERATION"]

#: Ocean current of the paper, Sec. 4 (m/s and m/s², base frame).
CURRENT_VELOCITY = np.array([0.1, 0.0, 0.0])
CURRENT_ACCELERATION = np.array([0.01, 0.0, 0.0])


@dataclass(frozen=True)
class DynamicsTerms:
    """Every term of eq. (1) at one state (SI units, left-hand-side convention).

    Attributes
    ----------
    M_rb, M_am : ndarray, shape (m, m)
        Rigid-body and added-mass inertia; ``M = M_rb + M_am``.
    Cdq, G, B, tau_h : ndarray, shape (m,)
        Coriolis/centrifugal ``C(theta, dtheta) dtheta``, gravity, buoyancy and
        hydrodynamic torques; ``H = Cdq + G + B + tau_h``.

    Examples
    --------
    >>> from fismc.manipulator import paper_arm, THETA0_PAPER
    >>> t = Manipulator(paper_arm()).terms(THETA0_PAPER, np.zeros(6))
    >>> isinstance(t, DynamicsTerms), bool(np.allclose(t.M, t.M.T))
    (True, True)
    """

    M_rb: np.ndarray
    M_am: np.ndarray
    Cdq: np.ndarray
    G: np.ndarray
    B: np.ndarray
    tau_h: np.ndarray

    @property
    def M(self):
        return self.M_rb + self.M_am

    @property
    def H(self):
        return self.Cdq + self.G + self.B + self.tau_h


def _finite(value, name):
    """``value`` as a flat float array; a `ValueError` naming it if it is not finite."""
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of numbers, got {value!r}") from None
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise ValueError(f"{name} must be finite, got {name}[{bad}] = {arr[bad]}")
    return arr


@functools.cache
def _compiled(layout):
    """The CasADi functions of eq. (1) for a structure, and their library (or None)."""
    functions = build_dynamics(layout)
    lib = library(f"fismc_dynamics_{layout.key}", list(functions.values()), fast=True)
    return functions, lib


class Manipulator:
    """An m-DOF underwater manipulator: kinematics and dynamics of eq. (1).

    Parameters
    ----------
    params : ArmParameters or SerialArm
        Geometry, link bodies and fluid: a D-H table with tubes (conventions §3; see
        `paper_arm`), or any serial arm (`SerialArm`, e.g. from its URDF by `from_urdf`).

    Examples
    --------
    >>> import numpy as np
    >>> from fismc.manipulator import Manipulator, paper_arm
    >>> arm = Manipulator(paper_arm())
    >>> q0 = np.deg2rad([0, -17.834459611, 129.197233960, 0, -111.362774350, 0])
    >>> np.round(arm.terms(q0, np.zeros(6)).G[:3], 2)
    array([    0.  , 13620.87,  4895.4 ])
    """

    def __init__(self, params):
        if not isinstance(params, (ArmParameters, SerialArm)):
            raise TypeError(
                f"params must be ArmParameters or SerialArm, got {type(params).__name__}"
            )
        self.params = params
        self.bodies = params.link_bodies()
        layout, vector = arm_layout(self)
        functions, lib = _compiled(layout)
        self._native = {
            name: NativeFunction(fn, lib, {"arm": vector}) for name, fn in functions.items()
        }
        self._check_inertia()

    def _check_inertia(self):
        """A `ValueError` for an arm whose ``M(theta)`` is singular everywhere: a joint that
        moves no body, or joints that turn the same bodies about one axis (a D-H table of
        zero lengths); it would fail later, in a solve with ``M``. ``M`` is checked at two
        configurations of no special angle: a legitimate arm may be singular at some (a
        PUMA at zero, its wrist axes aligned), a degenerate design is at every one."""
        rng = np.random.default_rng(0)
        names, found = self.joint_names, []
        for _ in range(2):
            q = rng.uniform(-np.pi, np.pi, self.m)
            M, _ = self.mass_and_bias(q, np.zeros(self.m), np.zeros(3), np.zeros(3))
            eigenvalues, vectors = np.linalg.eigh(0.5 * (M + M.T))
            if eigenvalues[0] > 1e-12 * max(eigenvalues[-1], 0.0):
                return
            found.append((np.diag(M), eigenvalues, vectors[:, 0]))
        diag, eigenvalues, vector = found[-1]
        idle = np.flatnonzero(diag <= 1e-12 * max(diag.max(), 1e-300))
        if idle.size:
            i = int(idle[0])
            raise ValueError(
                f"joint {names[i]!r} moves no mass or inertia (M[{i}, {i}] = {diag[i]:.3g}): "
                "the links beyond it have no body (zero length: a = d = 0 in a D-H table, "
                "or no <inertial> in a URDF)"
            )
        joints = [names[i] for i in np.flatnonzero(np.abs(vector) > 0.1)]
        raise ValueError(
            f"M(theta) of this arm is singular at every angle (smallest eigenvalue "
            f"{eigenvalues[0]:.3g}, largest {eigenvalues[-1]:.3g}): joints {', '.join(joints)} "
            "turn the same bodies about one axis (links of zero length: a = d = 0 in a D-H "
            "table); give the links a length"
        )

    @property
    def m(self):
        """Number of joints."""
        return self.params.m

    @property
    def joint_names(self):
        """The joints' names (a URDF's, or ``joint1 .. jointm``); signal ``theta[i]`` is
        joint ``joint_names[i]``."""
        return self.params.joint_names

    @property
    def limits(self):
        """The joints' position, velocity and effort limits (`JointLimits`)."""
        return self.params.limits

    def joint_table(self):
        """Each joint's index, name, python-control signals and limits, as a text table.

        Examples
        --------
        >>> from fismc.manipulator import from_urdf
        >>> from fismc.manipulator.urdf import TWO_LINKS
        >>> print(from_urdf(TWO_LINKS, fluid=None).joint_table())
        i  joint     signals                    lower rad  upper rad  velocity rad/s  effort N m
        0  shoulder  theta[0] dtheta[0] tau[0]      -3         3            2             80
        1  elbow     theta[1] dtheta[1] tau[1]     -2.5       2.5           2             40
        """
        lim = self.limits
        rows = [("i", "joint", "signals", "lower rad", "upper rad", "velocity rad/s", "effort N m")]
        for i, name in enumerate(self.joint_names):
            numbers = (lim.lower[i], lim.upper[i], lim.velocity[i], lim.effort[i])
            rows.append((str(i), name, f"theta[{i}] dtheta[{i}] tau[{i}]",
                         *(f"{v:g}" for v in numbers)))  # fmt: skip
        widths = [max(len(r[k]) for r in rows) for k in range(len(rows[0]))]
        lines = []
        for r in rows:
            cells = [r[k].ljust(w) if k < 3 else r[k].center(w) for k, w in enumerate(widths)]
            lines.append("  ".join(cells).rstrip())
        return "\n".join(lines)

    def __repr__(self):
        return f"Manipulator(m={self.m}, strip points={self.bodies.pt_w.size})"

    def _joints(self, value, name):
        value = _finite(value, name)
        if value.shape != (self.m,):
            raise ValueError(f"{name} must have {self.m} entries, got shape {value.shape}")
        return value

    @staticmethod
    def _flow(value, default, name):
        value = default if value is None else _finite(value, name)
        if value.shape != (3,):
            raise ValueError(f"{name} must be a 3-vector, got shape {value.shape}")
        return value

    # -- fast paths (no input checks) ----------------------------------------------
    def mass_and_bias(self, q, dq, u_f, a_f):
        """``(M, H)`` of eq. (1) without input checks, for hot loops.

        ``M`` sums the rigid and added-mass inertias before the congruence, so it
        equals ``terms(...).M`` to round-off, and is exactly symmetric.
        """
        M, H = self._native["mass_bias"](q, dq, u_f, a_f)
        return M, H.reshape(-1)

    def mass_only(self, q):
        """``M`` of eq. (1) without input checks, as `mass_and_bias` computes it."""
        return self._native["mass"](q)[0]

    # -- dynamics -------------------------------------------------------------------
    def terms(self, theta, dtheta, u_f=None, a_f=None):
        """Every term of eq. (1), each on its own (see `DynamicsTerms`).

        Parameters
        ----------
        theta, dtheta : array_like, shape (m,)
            Joint angles (rad) and velocities (rad/s).
        u_f, a_f : array_like, shape (3,), optional
            Current velocity and acceleration in the base frame; the paper's
            (0.1, 0, 0) m/s and (0.01, 0, 0) m/s² by default.
        """
        q = self._joints(theta, "theta")
        dq = self._joints(dtheta, "dtheta")
        u_f = self._flow(u_f, CURRENT_VELOCITY, "u_f")
        a_f = self._flow(a_f, CURRENT_ACCELERATION, "a_f")
        M_rb, M_am, *vectors = self._native["terms"](q, dq, u_f, a_f)
        return DynamicsTerms(M_rb, M_am, *(v.reshape(-1) for v in vectors))

    def mass_matrix(self, theta):
        """``M(theta)``: rigid-body plus added-mass inertia, symmetric positive definite."""
        return self.mass_only(self._joints(theta, "theta"))

    def bias(self, theta, dtheta, u_f=None, a_f=None):
        """``H(theta, dtheta; u_f, a_f) = C dtheta + G + B + tau_h`` of eq. (2)."""
        return self.terms(theta, dtheta, u_f, a_f).H

    def forward_dynamics(self, theta, dtheta, tau, u_f=None, a_f=None):
        """``ddtheta = M^-1 (tau - H)`` (eq. 1 with ``tau_d = 0``)."""
        t = self.terms(theta, dtheta, u_f, a_f)
        return np.linalg.solve(t.M, self._joints(tau, "tau") - t.H)

    def energy(self, theta, dtheta):
        """Kinetic energy ``½ dtheta^T M_rb dtheta`` plus gravity potential, J."""
        q = self._joints(theta, "theta")
        dq = self._joints(dtheta, "dtheta")
        R, o = kinematics.frames(self.params, q)
        M_rb = self._native["terms"](q, dq, np.zeros(3), np.zeros(3))[0]
        kinetic = 0.5 * dq @ M_rb @ dq
        heights = [(o[i] + R[i] @ self.bodies.com[i])[2] for i in range(self.m)]
        return kinetic + self.params.g * float(self.bodies.mass @ np.array(heights))

    # -- kinematics -----------------------------------------------------------------
    def fk(self, theta):
        """End-effector transform (4 x 4), see `kinematics.end_effector_pose`."""
        return kinematics.end_effector_pose(self.params, theta)

    def frames(self, theta):
        """Rotation and origin of frames 1..m, see `kinematics.frames`."""
        return kinematics.frames(self.params, theta)

    def jacobian(self, theta):
        """End-effector geometric Jacobian (6 x m), linear then angular rows."""
        return kinematics.jacobian(self.params, theta)

    def jacobian_dot(self, theta, dtheta):
        """Time derivative of `jacobian` along ``dtheta``."""
        return kinematics.jacobian_dot(self.params, theta, dtheta)

    def ik(self, T_des, q0, **options):
        """Inverse kinematics on the branch of ``q0``, see `inverse_kinematics.ik`."""
        return inverse_kinematics.ik(self.params, T_des, q0, **options)
