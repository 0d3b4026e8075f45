"""Forward kinematics, geometric Jacobian and its derivative of a serial chain.

``T_{i-1,i} = origin_i RotZ(theta_i)`` (`fismc.manipulator.chain`; modified D-H of
Table 1 is one way of writing ``origin_i``). The end effector is the chain's tip in the
last frame. Twists and Jacobians stack (linear; angular) in the base frame.

The expressions are `fismc.model.kinematics`, compiled once per number of
joints (`fismc.native`); the chain is a parameter of the functions.
"""

import functools

import numpy as np

from ..model import kinematics as model
from ..native._binding import NativeFunction
from ..native.build import library

__all__ = ["frames", "jacobian", "jacobian_dot", "end_effector_pose", "compiled_kinematics"]


#: The two libraries of an m-joint chain's kinematics and what each holds: the chain
#: itself, and the inverse kinematics (built on first use, by `fismc.manipulator.ik`).
_LIBRARIES = {"chain": ("kinematics", "frames"), "ik": ("ik",)}


@functools.cache
def _compiled(m, part):
    builders = {"kinematics": model.build_kinematics, "frames": model.build_frames,
                "ik": model.build_inverse_kinematics}  # fmt: skip
    fns = {name: builders[name](m) for name in _LIBRARIES[part]}
    lib = library(f"fismc_{'kinematics' if part == 'chain' else 'ik'}_m{m}", list(fns.values()))
    return {name: NativeFunction(fn, lib) for name, fn in fns.items()}


class _Kinematics(dict):
    """``name -> NativeFunction``, each library compiled when one of its functions is asked for."""

    def __init__(self, m):
        super().__init__()
        self.m = m

    def __missing__(self, name):
        part = next((p for p, names in _LIBRARIES.items() if name in names), None)
        if part is None:
            raise KeyError(name)
        self.update(_compiled(self.m, part))
        return self[name]


@functools.cache
def compiled_kinematics(m):
    """The compiled kinematics of m-joint chains, by name: ``"kinematics"`` (p, R, J, dJ),
    ``"frames"`` and ``"ik"`` (Newton steps, `fismc.model.kinematics`); the inverse
    kinematics' library is built when first used."""
    return _Kinematics(m)


def _kinematics(params, q, dq):
    return compiled_kinematics(params.m)["kinematics"](q, dq, params.chain.vector)


def _as_joints(q, m, name="theta"):
    q = np.asarray(q, dtype=float).reshape(-1)
    if q.shape != (m,):
        raise ValueError(f"{name} must have {m} entries, got shape {q.shape}")
    return q


def frames(params, q):
    """Rotation and origin of every frame 1..m in the base frame.

    Parameters
    ----------
    params : ArmParameters
    q : array_like, shape (m,)
        Joint angles, rad.

    Returns
    -------
    R : ndarray, shape (m, 3, 3)
    o : ndarray, shape (m, 3)

    Examples
    --------
    >>> from fismc.manipulator import paper_arm, THETA0_PAPER
    >>> R, o = frames(paper_arm(), THETA0_PAPER)
    >>> R.shape, o[-1].round(6) + 0.0
    ((6, 3, 3), array([10.72,  0.  ,  1.  ]))
    """
    q = _as_joints(q, params.m)
    R, o = compiled_kinematics(params.m)["frames"](q, params.chain.vector)
    return R.reshape(3, params.m, 3).transpose(1, 0, 2), o.T.copy()


def end_effector_pose(params, q):
    """Homogeneous transform (4 x 4) of the end effector (the chain's tip).

    Parameters
    ----------
    params : ArmParameters
    q : array_like, shape (m,)
        Joint angles, rad.

    Returns
    -------
    ndarray, shape (4, 4)

    Examples
    --------
    >>> import numpy as np
    >>> from fismc.manipulator import paper_arm, end_effector_pose
    >>> q0 = np.deg2rad([0, -17.834459611, 129.197233960, 0, -111.362774350, 0])
    >>> np.round(end_effector_pose(paper_arm(), q0)[:3, 3], 6) + 0.0
    array([10.72,  0.  ,  1.  ])
    """
    p, R, _, _ = _kinematics(params, _as_joints(q, params.m), np.zeros(params.m))
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p[:, 0]
    return T


def jacobian(params, q):
    """Geometric Jacobian ``J`` (6 x m) of the end effector: ``[v; omega] = J dq``.

    Parameters
    ----------
    params : ArmParameters
    q : array_like, shape (m,)
        Joint angles, rad.

    Returns
    -------
    ndarray, shape (6, m)

    Examples
    --------
    >>> from fismc.manipulator import paper_arm, THETA0_PAPER
    >>> J = jacobian(paper_arm(), THETA0_PAPER)
    >>> J.shape, J[3:, 0].round(6) + 0.0  # joint 1 turns about the base z axis
    ((6, 6), array([0., 0., 1.]))
    """
    return _kinematics(params, _as_joints(q, params.m), np.zeros(params.m))[2]


def jacobian_dot(params, q, dq):
    """Time derivative ``dJ/dt`` (6 x m) of the end-effector Jacobian.

    Parameters
    ----------
    params : ArmParameters
    q : array_like, shape (m,)
        Joint angles, rad.
    dq : array_like, shape (m,)
        Joint velocities, rad/s.

    Returns
    -------
    ndarray, shape (6, m)

    Examples
    --------
    >>> from fismc.manipulator import paper_arm, THETA0_PAPER
    >>> bool(np.allclose(jacobian_dot(paper_arm(), THETA0_PAPER, np.zeros(6)), 0))  # at rest
    True
    """
    q, dq = _as_joints(q, params.m), _as_joints(dq, params.m, "dtheta")
    return _kinematics(params, q, dq)[3]
