"""A serial arm from its URDF: joints, rigid bodies merged over fixed joints, fluid bodies.

The URDF (ROS's robot description, http://wiki.ros.org/urdf/XML) gives each joint an
origin (``xyz``, ``rpy``: ``R = Rz(yaw) Ry(pitch) Rx(roll)``) in its parent link's frame
and an axis (default ``x``) in its child's; each link an ``<inertial>`` (mass, centre of
mass and inertia tensor, in the frame of its ``<origin>``) and ``<collision>`` geometry.

The chain is the path from ``base`` to ``tip``. Its revolute and continuous joints are
the arm's joints; a fixed joint merges its child into its parent (mass, centre of mass
and inertia added up, as Pinocchio does), and so does every joint below the tip, held
at zero (a gripper carried as one body). Joint ``i``'s frame is the URDF child link's
frame turned by ``Q_i`` (``Q_i z = axis_i``, `fismc.manipulator.chain.turn_z_onto`), so
that every joint turns about its z axis (`fismc.manipulator.chain.Chain`); the link
bodies are expressed in that frame. The end effector is the tip link's frame.

Fluid (``fluid=None``: the arm in air): each link's bodies in the water come from its
collision geometry or from a `HydroBody` (`fismc.manipulator.hydro`).

At over 400 lines it stays whole: one file format, its elements, their checks and the
chain built from them.
"""

import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .bodies import Segment, Strip, assemble_bodies
from .chain import Chain, JointLimits, transform, turn_z_onto
from .hydro import FLUIDS, box, cylinder, fluid_of, hydro_bodies, sphere
from .serial import SerialArm

__all__ = ["UrdfError", "from_urdf", "URDF_EXAMPLES"]

#: URDF files shipped with fismc, by name: ``seven_function_arm``, a redundant 7-joint
#: arm for water (about 1.2 m of reach, axes z y z y z y z, a cylinder per link, a jaw).
URDF_EXAMPLES = {"seven_function_arm": Path(__file__).parent / "data" / "seven_function_arm.urdf"}


class UrdfError(ValueError):
    """A URDF that does not describe an arm fismc can model; the message names the file
    and the link or joint.

    Examples
    --------
    >>> try:
    ...     from_urdf('<robot name="r"><link name="a"/></robot>')
    ... except UrdfError as exc:
    ...     print(exc)
    <URDF text>: no joint below link 'a': nothing moves
    """


def _floats(text, count, what):
    try:
        values = [float(v) for v in text.split()]
    except ValueError:
        raise UrdfError(f"{what} must be {count} numbers, got {text!r}") from None
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise UrdfError(f"{what} must be {count} finite numbers, got {text!r}")
    return np.array(values)


def _rpy(roll, pitch, yaw):
    """``Rz(yaw) Ry(pitch) Rx(roll)`` (URDF's fixed-axis roll, pitch, yaw)."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])  # fmt: skip


def _origin(element, what):
    """The transform of an element's ``<origin xyz rpy>`` (identity if absent)."""
    node = None if element is None else element.find("origin")
    if node is None:
        return np.eye(4)
    xyz = _floats(node.get("xyz", "0 0 0"), 3, f"{what} <origin xyz>")
    rpy = _floats(node.get("rpy", "0 0 0"), 3, f"{what} <origin rpy>")
    return transform(_rpy(*rpy), xyz)


def _number(node, key, what, default=None):
    text = None if node is None else node.get(key)
    if text is None:
        if default is None:
            raise UrdfError(f"{what} has no {key}")
        return default
    try:
        value = float(text)
    except ValueError:
        raise UrdfError(f"{what} {key} must be a number, got {text!r}") from None
    if not math.isfinite(value):
        raise UrdfError(f"{what} {key} must be finite, got {text!r}")
    return value


@dataclass(frozen=True)
class _Joint:
    name: str
    kind: str
    parent: str
    child: str
    origin: np.ndarray
    axis: np.ndarray
    limits: tuple  # lower, upper, velocity, effort


@dataclass(frozen=True)
class _Body:
    """A link's rigid body in its own frame: mass, centre of mass, inertia about it."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray


_MOVING = ("revolute", "continuous")
_KINDS = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")


class _Urdf:
    """The links and joints of a URDF document, checked as a tree."""

    def __init__(self, source):
        text = str(source).lstrip().startswith("<")
        self.file = "<URDF text>" if text else source
        try:
            root = ET.fromstring(str(source)) if text else ET.parse(os.fspath(source)).getroot()
        except FileNotFoundError:
            raise UrdfError(f"{self.file}: no such file") from None
        except ET.ParseError as exc:
            raise UrdfError(f"{self.file}: not a URDF: the XML does not parse ({exc})") from None
        if root.tag != "robot":
            raise UrdfError(f"{self.file}: not a URDF: the root element is <{root.tag}>, "
                            "not <robot>")  # fmt: skip
        self.links = {}
        for node in root.findall("link"):
            name = node.get("name")
            if not name:
                raise UrdfError(f"{self.file}: a <link> has no name")
            if name in self.links:
                raise UrdfError(f"{self.file}: link {name!r} is defined twice")
            self.links[name] = node
        self.joints = {}
        self.parent_joint = {}
        for node in root.findall("joint"):
            joint = self._joint(node)
            if joint.child in self.parent_joint:
                raise UrdfError(
                    f"{self.file}: link {joint.child!r} is the child of joints "
                    f"{self.parent_joint[joint.child].name!r} and {joint.name!r}: a loop, "
                    "not a tree"
                )
            self.joints[joint.name] = joint
            self.parent_joint[joint.child] = joint
        self.children = {name: [] for name in self.links}
        for joint in self.joints.values():
            self.children[joint.parent].append(joint)
        roots = [name for name in self.links if name not in self.parent_joint]
        if not roots:
            raise UrdfError(f"{self.file}: every link has a parent joint: a loop, not a tree")
        for name in self.links:  # a cycle leaves its links unreachable from the roots
            seen, link = set(), name
            while link in self.parent_joint:
                if link in seen:
                    raise UrdfError(f"{self.file}: the joints above link {name!r} form a loop")
                seen.add(link)
                link = self.parent_joint[link].parent
        self.roots = roots

    def _joint(self, node):
        name = node.get("name")
        what = f"{self.file}: joint {name!r}"
        if not name:
            raise UrdfError(f"{self.file}: a <joint> has no name")
        if name in self.joints:
            raise UrdfError(f"{what} is defined twice")
        kind = node.get("type")
        if kind not in _KINDS:
            raise UrdfError(f"{what} has type {kind!r}; URDF's types are {', '.join(_KINDS)}")
        ends = {}
        for end in ("parent", "child"):
            tag = node.find(end)
            link = None if tag is None else tag.get("link")
            if link is None:
                raise UrdfError(f"{what} has no <{end} link=...>")
            if link not in self.links:
                raise UrdfError(f"{what}: its {end} link {link!r} is not a link of the file")
            ends[end] = link
        axis_node = node.find("axis")
        axis = _floats(axis_node.get("xyz", "1 0 0") if axis_node is not None else "1 0 0", 3,
                       f"{what} <axis xyz>")  # fmt: skip
        if kind in _MOVING and not np.linalg.norm(axis) > 0:
            raise UrdfError(f"{what} has a zero axis")
        limits = self._limits(node.find("limit"), kind, what)
        return _Joint(name, kind, ends["parent"], ends["child"], _origin(node, what),
                      axis / (np.linalg.norm(axis) or 1.0), limits)  # fmt: skip

    @staticmethod
    def _limits(limit, kind, what):
        """``(lower, upper, velocity, effort)`` of a ``<limit>``: infinite where it says
        nothing, and where velocity or effort is 0 (as many URDFs write "not given")."""
        if kind not in _MOVING or limit is None:
            return (-np.inf, np.inf, np.inf, np.inf)
        bounded = kind == "revolute"
        lower = _number(limit, "lower", f"{what} <limit>", -np.inf) if bounded else -np.inf
        upper = _number(limit, "upper", f"{what} <limit>", np.inf) if bounded else np.inf
        if not lower <= upper:
            raise UrdfError(f"{what} <limit>: lower {lower} > upper {upper}")
        rates = []
        for key in ("velocity", "effort"):
            value = _number(limit, key, f"{what} <limit>", np.inf)
            if value < 0:
                raise UrdfError(f"{what} <limit> {key} must be >= 0 (0: none), got {value}")
            rates.append(np.inf if value == 0 else value)
        return (lower, upper, *rates)

    def check_links(self, **links):
        """Refuse a link name (``base=...``, ``tip=...``; None passes) the file lacks."""
        for what, link in links.items():
            if link is not None and link not in self.links:
                raise UrdfError(f"{self.file}: {what} {link!r} is not a link of the file; its "
                                f"links are {', '.join(self.links)}")  # fmt: skip

    def path(self, base, tip):
        """The joints from ``base`` down to ``tip``, in order."""
        joints, link = [], tip
        while link != base:
            if link not in self.parent_joint:
                raise UrdfError(f"{self.file}: tip {tip!r} is not below base {base!r}")
            joint = self.parent_joint[link]
            joints.append(joint)
            link = joint.parent
        return joints[::-1]

    def leaves(self, base):
        """The links below ``base`` that have no child."""
        out, todo = [], [base]
        while todo:
            link = todo.pop()
            kids = self.children[link]
            if not kids and link != base:
                out.append(link)
            todo.extend(j.child for j in kids)
        return out

    def fixed_group(self, link, path_joints, tip):
        """``link`` and every link fixed to it, with each one's transform from ``link``.

        Below the tip every joint is held at zero (a gripper carried as one body); above
        it, a moving joint off the path is a branch the arm cannot have.
        """
        group, todo = [], [(link, np.eye(4), link == tip)]
        while todo:
            name, T, carried = todo.pop(0)
            group.append((name, T))
            for joint in self.children[name]:
                if joint.kind == "fixed" or carried:
                    todo.append((joint.child, T @ joint.origin, carried or joint.child == tip))
                elif joint.name not in path_joints:
                    raise UrdfError(
                        f"{self.file}: the chain branches at link {name!r}: joint "
                        f"{joint.name!r} ({joint.kind}) leads off the path to the tip; fismc "
                        "models serial arms (give base= and tip= of one serial chain)"
                    )
        return group

    def body(self, name):
        """The rigid body of link ``name`` (a link without ``<inertial>`` is massless)."""
        what = f"{self.file}: link {name!r}"
        node = self.links[name].find("inertial")
        if node is None:
            return _Body(0.0, np.zeros(3), np.zeros((3, 3)))
        mass_node = node.find("mass")
        if mass_node is None or mass_node.get("value") is None:
            raise UrdfError(f"{what} has an <inertial> without <mass value=...>")
        mass = _number(mass_node, "value", f"{what} <mass>")
        if mass < 0:
            raise UrdfError(f"{what} has a negative mass {mass} kg")
        tensor = node.find("inertia")
        keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
        values = {k: _number(tensor, k, f"{what} <inertia>", 0.0 if tensor is None else None)
                  for k in keys}  # fmt: skip
        inertia = np.array([[values["ixx"], values["ixy"], values["ixz"]],
                            [values["ixy"], values["iyy"], values["iyz"]],
                            [values["ixz"], values["iyz"], values["izz"]]])  # fmt: skip
        eig = np.linalg.eigvalsh(inertia)
        scale = max(abs(eig).max(), 1e-300)
        triangle = 2 * eig.max() <= eig.sum() * (1 + 1e-9)
        point = not np.any(inertia)  # a point mass, as sensor links often are
        if mass > 0 and not point and (eig.min() <= 1e-12 * scale or not triangle):
            raise UrdfError(
                f"{what}: its inertia is not positive definite or breaks the triangle "
                f"inequality (principal moments {np.round(eig, 12).tolist()} kg m²); a body "
                "of mass > 0 needs three moments > 0, each at most the sum of the others "
                "(or all three 0: a point mass)"
            )
        T = _origin(node, f"{what} <inertial>")
        R = T[:3, :3]
        return _Body(mass, T[:3, 3], R @ inertia @ R.T)


def _merged(bodies):
    """One body of several ``(body, transform into the common frame)``: masses added, the
    centre of mass averaged, the inertias moved to it (parallel axes)."""
    mass = sum(b.mass for b, _ in bodies)
    if mass == 0:
        return _Body(0.0, np.zeros(3), np.zeros((3, 3)))
    coms = [T[:3, :3] @ b.com + T[:3, 3] for b, T in bodies]
    com = sum(b.mass * c for (b, _), c in zip(bodies, coms, strict=True)) / mass
    inertia = np.zeros((3, 3))
    for (b, T), c in zip(bodies, coms, strict=True):
        R, r = T[:3, :3], c - com
        inertia += R @ b.inertia @ R.T + b.mass * (r @ r * np.eye(3) - np.outer(r, r))
    return _Body(mass, com, inertia)


def from_urdf(path, *, base=None, tip=None, fluid="sea water", bodies=None, q_start=None,
              g=9.81):  # fmt: skip
    """The serial arm of a URDF from ``base`` to ``tip``, in water or in air.

    Parameters
    ----------
    path : str or path-like
        The URDF file (or its XML text).
    base : str, optional
        The link the arm stands on (its frame is the base frame, gravity along its
        ``-z``); the root link by default.
    tip : str, optional
        The end effector's link; by default the one leaf below ``base`` (an error lists
        the leaves where there are several).
    fluid : None, str or Fluid
        None: in air (gravity only, no buoyancy, added mass, drag or current);
        ``"sea water"`` (the paper's, `FLUIDS`) or a `Fluid`: buoyancy, added mass and
        drag per link from its collision geometry or ``bodies`` (module docstring).
    bodies : dict, optional
        ``link name -> HydroBody`` (or a list of them): the link's body in the water,
        instead of its collision geometry; needed for a link whose geometry is a mesh.
    q_start : array_like, optional
        The configuration a reference starts from (rad); the joints' zero clipped into
        their limits by default. Kept as the configuration ``"q_start"`` beside ``"zero"``.
    g : float
        Gravitational acceleration, m/s².

    Returns
    -------
    Manipulator
        Its joints named as in the URDF (``arm.joint_names``), its limits from the
        joints' ``<limit>`` (``arm.limits``).

    Raises
    ------
    UrdfError
        For a file that is not a URDF, a branching tree between base and tip, a loop, a
        prismatic, floating or planar joint, a missing or negative mass, an inertia
        that is not positive definite, an unknown link, a mesh without a `HydroBody`:
        each naming the file and the link or joint.

    Examples
    --------
    >>> arm = from_urdf(TWO_LINKS, fluid=None)
    >>> arm.m, arm.joint_names, float(arm.limits.effort[1])
    (2, ('shoulder', 'elbow'), 40.0)
    """
    from .model import Manipulator  # the model compiles what this module describes

    urdf = _Urdf(path)
    fluid = fluid_of(fluid)
    urdf.check_links(base=base, tip=tip)
    if base is None:
        if len(urdf.roots) > 1:
            raise UrdfError(f"{urdf.file}: several root links ({', '.join(urdf.roots)}): "
                            "give base=")  # fmt: skip
        base = urdf.roots[0]
    if tip is None:
        leaves = urdf.leaves(base)
        if not leaves:
            raise UrdfError(f"{urdf.file}: no joint below link {base!r}: nothing moves")
        if len(leaves) != 1:
            raise UrdfError(f"{urdf.file}: the links below {base!r} end in several leaves "
                            f"({', '.join(sorted(leaves))}): give tip= one of them")  # fmt: skip
        tip = leaves[0]
    path_joints = urdf.path(base, tip)
    for joint in path_joints:
        if joint.kind not in _MOVING + ("fixed",):
            raise UrdfError(
                f"{urdf.file}: joint {joint.name!r} is {joint.kind}: fismc's arms have "
                "revolute and continuous joints (and fixed ones, merged into their parent)"
            )
    moving = [j for j in path_joints if j.kind in _MOVING]
    if not moving:
        raise UrdfError(f"{urdf.file}: no revolute or continuous joint from {base!r} to {tip!r}")
    on_path = {j.name for j in path_joints}
    given = {} if bodies is None else dict(bodies)
    unknown = sorted(set(given) - set(urdf.links))
    if unknown:
        raise UrdfError(f"{urdf.file}: bodies names links {unknown} that the file does not have")

    Qs = [transform(turn_z_onto(j.axis)) for j in moving]
    chain = _chain(path_joints, Qs)
    links = [_link(urdf, joint.child, Qs[k], k, fluid, given, on_path, tip, g)
             for k, joint in enumerate(moving)]  # fmt: skip
    mass, com, inertia, buoyancy, cob, strips = zip(*links, strict=True)
    n_gauss = FLUIDS["sea water"].n_gauss if fluid is None else fluid.n_gauss
    strips = [strip for part in strips for strip in part]
    link_bodies = assemble_bodies(np.array(mass), np.array(com), np.array(inertia),
                                  np.array(buoyancy), np.array(cob), strips, n_gauss)  # fmt: skip
    limits = JointLimits(*(np.array(v) for v in zip(*(j.limits for j in moving), strict=True)))
    zero = np.clip(np.zeros(len(moving)), limits.lower, limits.upper)
    arm = SerialArm(chain, link_bodies, g=g, limits=limits, drawing=_drawing(chain),
                    configurations={"zero": zero, "q_start": zero if q_start is None else q_start},
                    q_start="q_start", source=str(urdf.file))  # fmt: skip
    try:
        manipulator = Manipulator(arm)
    except ValueError as exc:  # M singular: name the file, say what the links need
        raise UrdfError(f"{urdf.file}: {exc}; give the links beyond it <inertial>") from None
    return manipulator


def _chain(path_joints, Qs):
    """The `Chain` of the path's joints: joint k's frame is its child link's turned by
    ``Qs[k]`` (its axis onto z), its origin in joint k-1's frame (the base's for the
    first), the fixed joints between them folded in; the tip in the last joint's frame."""
    origins, before, previous = [], np.eye(4), np.eye(4)
    names = []
    for joint in path_joints:
        if joint.kind == "fixed":
            before = before @ joint.origin
            continue
        Q = Qs[len(origins)]
        origins.append(previous.T @ before @ joint.origin @ Q)
        names.append(joint.name)
        previous, before = Q, np.eye(4)
    return Chain(np.array(origins), previous.T @ before, tuple(names))


def _link(urdf, name, Q, k, fluid, given, on_path, tip, g):
    """Moving link ``k`` (URDF link ``name`` and every link fixed to it) in joint k's frame:
    ``(mass, com, inertia, buoyancy, cob, strips)``."""
    group = urdf.fixed_group(name, on_path, tip)
    body = _merged([(urdf.body(link), T) for link, T in group])
    R_q = Q[:3, :3]
    strips, volume, moment = [], 0.0, np.zeros(3)
    for link, T in group if fluid is not None else ():
        parts = (hydro_bodies(given[link], fluid) if link in given
                 else _geometry_bodies(urdf, link, fluid))  # fmt: skip
        to_frame = Q.T @ T  # the URDF link's frame -> joint k's frame
        R, p = to_frame[:3, :3], to_frame[:3, 3]
        for strip, v, centre in parts:
            strips.append(Strip(k, R @ strip.start + p, R @ strip.axis, strip.length, strip.coef))
            volume += v
            moment += v * (R @ centre + p)
    buoyancy = 0.0 if fluid is None else fluid.density * g * volume
    cob = moment / volume if volume > 0 else np.zeros(3)
    return body.mass, R_q.T @ body.com, R_q.T @ body.inertia @ R_q, buoyancy, cob, strips


def _drawing(chain):
    """Lines from each joint's origin to the next one's (and to the tip), in link frames."""
    ends = [*chain.origins[1:, :3, 3], chain.tip[:3, 3]]
    return tuple(Segment(k, np.zeros(3), p / np.linalg.norm(p), float(np.linalg.norm(p)))
                 for k, p in enumerate(ends) if np.linalg.norm(p) > 0)  # fmt: skip


def _geometry_bodies(urdf, name, fluid):
    """``[(strip in the link's frame, volume, centre of buoyancy)]`` of link ``name``'s
    collision geometry (`fismc.manipulator.hydro`)."""
    out = []
    for k, node in enumerate(urdf.links[name].findall("collision")):
        what = f"{urdf.file}: link {name!r} <collision> {k}"
        T = _origin(node, what)
        geometry = node.find("geometry")
        shape = None if geometry is None or not len(geometry) else geometry[0]
        if shape is None:
            raise UrdfError(f"{what} has no <geometry>")
        if shape.tag == "mesh":
            raise UrdfError(
                f"{what} is a mesh ({shape.get('filename')}), whose volume and shape fismc "
                f"cannot read: give bodies={{{name!r}: HydroBody(radius=..., length=..., "
                "axis=..., centre=...)}} for it, in the link's frame (or fluid=None)"
            )
        if shape.tag not in _SHAPES:
            raise UrdfError(f"{what} has an unknown geometry <{shape.tag}>")
        read, body = _SHAPES[shape.tag]
        sizes = read(shape, f"{what} <{shape.tag}>")
        if not all(v > 0 for v in sizes):
            raise UrdfError(f"{what}: its <{shape.tag}> must have sizes > 0, got {sizes}")
        out.append(body(fluid, T[:3, :3], T[:3, 3], sizes))
    return out


#: URDF collision geometry: tag -> (its sizes from the element, its body in the water).
_SHAPES = {
    "cylinder": (lambda node, what: [_number(node, key, what) for key in ("radius", "length")],
                 lambda fluid, R, centre, sizes: cylinder(fluid, R, centre, *sizes)),
    "box": (lambda node, what: list(_floats(node.get("size", ""), 3, f"{what} size")), box),
    "sphere": (lambda node, what: [_number(node, "radius", what)],
               lambda fluid, R, centre, sizes: sphere(fluid, centre, *sizes)),
}  # fmt: skip


#: A two-link arm in URDF, for the examples: a shoulder about z and an elbow about y.
TWO_LINKS = """<robot name="two_links">
  <link name="base"/>
  <link name="upper">
    <inertial><origin xyz="0.25 0 0"/><mass value="2"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.04" iyz="0" izz="0.04"/></inertial>
    <collision><origin xyz="0.25 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.04" length="0.5"/></geometry></collision>
  </link>
  <link name="fore">
    <inertial><origin xyz="0.2 0 0"/><mass value="1"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.014" iyz="0" izz="0.014"/></inertial>
    <collision><origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.03" length="0.4"/></geometry></collision>
  </link>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="80" velocity="2"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="fore"/>
    <origin xyz="0.5 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="40" velocity="2"/></joint>
</robot>
"""
