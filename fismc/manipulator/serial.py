"""Any serial arm of revolute joints: its chain, link bodies, limits and configurations.

`ArmParameters` describes an arm by a D-H table and tubes (conventions §3); a
`SerialArm` takes what another description gives (`from_urdf`): the chain's fixed
transforms, each link's rigid body and fluid strips, already in the link frames of the
chain (the frame of joint ``i`` turns about its own z axis).
"""

from dataclasses import dataclass, field

import numpy as np

from .bodies import LinkBodies, Segment
from .chain import Chain, JointLimits, named_configurations

__all__ = ["SerialArm"]


@dataclass(frozen=True)
class SerialArm:
    """A serial arm: chain, bodies, gravity, limits and named configurations.

    Parameters
    ----------
    chain : Chain
        The joints' fixed transforms and the end effector (`fismc.manipulator.chain`).
    bodies : LinkBodies
        Each moving link's rigid body, buoyancy and fluid strips, in its link frame.
    g : float
        Gravitational acceleration along ``-z`` of the base frame, m/s².
    limits : JointLimits, optional
        None: no limits.
    drawing : tuple of Segment
        What a drawing of the arm shows, in link frames (e.g. lines between joints).
    configurations : dict
        ``name -> m angles`` (rad).
    q_start : array_like or str, optional
        The configuration a reference starts from: m angles or a name in
        ``configurations``.
    source : str
        Where the arm was read from (a URDF's path), for messages.

    Examples
    --------
    >>> from fismc.manipulator import from_urdf
    >>> from fismc.manipulator.urdf import TWO_LINKS  # a URDF's text; or give its path
    >>> arm = from_urdf(TWO_LINKS, fluid=None)
    >>> arm.params.m, arm.joint_names
    (2, ('shoulder', 'elbow'))
    """

    chain: Chain
    bodies: LinkBodies
    g: float = 9.81
    limits: JointLimits = None
    drawing: tuple = ()
    configurations: dict = field(default_factory=dict)
    q_start: object = None
    source: str = ""

    def __post_init__(self):
        if not isinstance(self.chain, Chain):
            raise TypeError(f"chain must be a Chain, got {type(self.chain).__name__}")
        if not isinstance(self.bodies, LinkBodies) or self.bodies.mass.shape != (self.m,):
            raise ValueError(f"bodies must be LinkBodies of {self.m} links")
        if not (np.isfinite(self.g) and self.g >= 0):
            raise ValueError(f"g must be a finite number >= 0, got {self.g}")
        set_ = object.__setattr__
        set_(self, "limits", JointLimits.none(self.m) if self.limits is None else self.limits)
        if self.limits.effort.shape != (self.m,):
            raise ValueError(f"limits must be for {self.m} joints")
        set_(self, "drawing", tuple(self.drawing))
        if not all(isinstance(s, Segment) for s in self.drawing):
            raise TypeError("drawing must be Segments")
        named, q_start = named_configurations(self.configurations, self.q_start, self.m)
        set_(self, "configurations", named)
        set_(self, "q_start", q_start)

    @property
    def m(self):
        """Number of joints."""
        return self.chain.m

    @property
    def joint_names(self):
        """The joints' names."""
        return self.chain.names

    def link_bodies(self):
        """The link bodies (`LinkBodies`)."""
        return self.bodies

    def segments(self):
        """What a drawing of the arm shows, in link frames."""
        return list(self.drawing)
