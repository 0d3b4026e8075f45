"""Physics of an m-DOF underwater manipulator: kinematics, rigid body, fluid (eq. 1)."""

from .bodies import LinkBodies, link_bodies, link_segments
from .chain import Chain, JointLimits
from .hydro import FLUIDS, Fluid, HydroBody
from .inverse_kinematics import IKError, ik, ik_path
from .kinematics import end_effector_pose, frames, jacobian, jacobian_dot
from .model import CURRENT_ACCELERATION, CURRENT_VELOCITY, DynamicsTerms, Manipulator
from .parameters import PRESETS, ArmParameters, paper_arm, puma560_arm
from .serial import SerialArm
from .urdf import URDF_EXAMPLES, UrdfError, from_urdf

#: Initial configuration of the paper's arm (conventions §3): end effector at
#: (10.72, 0, 1) m with the base orientation, on the elbow branch.
THETA0_PAPER = paper_arm().configurations["theta0"]

__all__ = [
    "ArmParameters",
    "SerialArm",
    "Chain",
    "JointLimits",
    "from_urdf",
    "URDF_EXAMPLES",
    "Fluid",
    "FLUIDS",
    "HydroBody",
    "UrdfError",
    "PRESETS",
    "paper_arm",
    "puma560_arm",
    "Manipulator",
    "DynamicsTerms",
    "LinkBodies",
    "link_bodies",
    "link_segments",
    "frames",
    "jacobian",
    "jacobian_dot",
    "end_effector_pose",
    "ik",
    "ik_path",
    "IKError",
    "CURRENT_VELOCITY",
    "CURRENT_ACCELERATION",
    "THETA0_PAPER",
]
