"""URDF arms for the tests: the files in tests/data/urdf, the paper's arm written as a URDF,
public arms from example-robot-data, and Pinocchio reading the same files.

The paper's arm is written here from Table 1 and the text of docs/conventions.md §3 (hollow
tubes, segment ownership), not from fismc's link bodies: each tube is a link of its own,
fixed to the moving link that owns it, so the reader's merging over fixed joints is used.
"""

import importlib.metadata
import math
import os
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from fismc.manipulator import URDF_EXAMPLES

DATA = Path(__file__).parent / "data" / "urdf"

#: Our own files: name -> (file, tip link, or None where the tip is the one leaf, named
#: in `LEAVES`); rpy origins, axes other than z (one unnormalised), fixed joints at the
#: base, between links and at the tip, a continuous joint.
OWN = {
    "bent_three_link": (DATA / "bent_three_link.urdf", None),
    "six_link": (DATA / "six_link.urdf", None),
    "seven_function_arm": (URDF_EXAMPLES["seven_function_arm"], None),
}

#: Public arms in example-robot-data: name -> (file below its robots/ folder, tip).
PUBLIC = {
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0"),
    "panda": ("panda_description/urdf/panda.urdf", "panda_hand"),
    "kinova": ("kinova_description/robots/kinova.urdf", "j2s6s200_end_effector"),
    "xarm7": ("xarm_description/urdf/xarm7.urdf", None),
    "z1": ("z1_description/urdf/z1.urdf", None),
    "so100": ("so_arm_description/urdf/so100.urdf", None),
    "talos_left_arm": ("talos_data/robots/talos_left_arm.urdf", "gripper_left_base_link"),
}

#: The one leaf of the files whose tip is found, not given.
LEAVES = {"bent_three_link": "tool", "six_link": "tool0", "seven_function_arm": "jaw",
          "xarm7": "link_eef", "z1": "gripperMover", "so100": "jaw"}  # fmt: skip


def public_file(name):
    """The path of a public arm's URDF; skipped where example-robot-data is not installed
    (a failure where FISMC_REQUIRE_ROBOTS is set, as CI sets it)."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        reason = "example-robot-data is not installed (pip install -e '.[robots]')"
        if os.environ.get("FISMC_REQUIRE_ROBOTS"):
            pytest.fail(f"FISMC_REQUIRE_ROBOTS is set but {reason}")
        pytest.skip(reason)
    path = Path(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")) / PUBLIC[name][0]
    if not path.is_file():
        pytest.fail(f"example-robot-data has no {PUBLIC[name][0]}")
    return path


def oracle(path, joint_names):
    """Pinocchio's model of the file (``pin.buildModelFromUrdf``), every joint that is not
    one of ``joint_names`` locked at its neutral value (a gripper below the tip)."""
    model = pin.buildModelFromUrdf(str(path))
    keep = {model.getJointId(n) for n in joint_names}
    lock = [j for j in range(1, model.njoints) if j not in keep]
    if lock:
        model = pin.buildReducedModel(model, lock, pin.neutral(model))
    assert [model.names[j] for j in range(1, model.njoints)] == list(joint_names)
    return model


def configuration(model, q):
    """Pinocchio's configuration of joint angles ``q``: ``(cos, sin)`` for a continuous joint."""
    out = []
    for joint, angle in zip(model.joints[1:], q, strict=True):
        out += [math.cos(angle), math.sin(angle)] if joint.nq == 2 else [angle]
    return np.array(out)


def rigid_terms(model, q, dq):
    """``M`` (CRBA) and ``H = C dq + G`` (RNEA with zero acceleration) of Pinocchio."""
    data = model.createData()
    qp = configuration(model, q)
    M = pin.crba(model, data, qp)
    M = np.triu(M) + np.triu(M, 1).T
    return M, pin.nonLinearEffects(model, data, qp, dq).copy()


def _tube(length, r_out, r_in, density):
    """Mass and principal moments (transverse, transverse, axial) of a hollow tube."""
    mass = float(density * math.pi * (r_out**2 - r_in**2) * length)
    axial = mass * (r_out**2 + r_in**2) / 2
    transverse = mass * (3 * (r_out**2 + r_in**2) + length**2) / 12
    return mass, (float(transverse), float(transverse), float(axial))


def _numbers(values):
    return " ".join(repr(float(v)) for v in values)


def paper_urdf(alpha, a, d, radius=0.10, wall=0.01, density=2700.0, tool_length=0.3):
    """The paper's arm (Table 1, conventions §3) as URDF text: joint ``i`` at
    ``RotX(alpha_{i-1}) Trans(a_{i-1}, -sin(alpha) d_i, cos(alpha) d_i)``, turning about z;
    link ``i`` owns the tube ``a_i`` along ``x_i`` and then ``d_{i+1}`` along ``z_{i+1}``,
    the last one the tool along ``+z``; each tube a fixed child link centred on it, its
    z axis along the tube."""
    m = len(alpha)
    parts = ['<robot name="paper_arm">', '<link name="link0"/>']
    for i in range(m):
        al, ca, sa = alpha[i], math.cos(alpha[i]), math.sin(alpha[i])
        parts.append(
            f'<joint name="joint{i + 1}" type="revolute"><parent link="link{i}"/>'
            f'<child link="link{i + 1}"/><origin xyz="{_numbers([a[i], -sa * d[i], ca * d[i]])}" '
            f'rpy="{_numbers([al, 0, 0])}"/><axis xyz="0 0 1"/></joint>'
        )
        parts.append(f'<link name="link{i + 1}"/>')
        tubes = []  # (length, centre, rpy turning z onto the tube)
        if i < m - 1:
            a_next, d_next, al_next = a[i + 1], d[i + 1], alpha[i + 1]
            if a_next:
                tubes.append(
                    (abs(a_next), [a_next / 2, 0, 0], [0, math.copysign(math.pi / 2, a_next), 0])
                )
            if d_next:
                z_next = np.array([0.0, -math.sin(al_next), math.cos(al_next)])
                centre = np.array([a_next, 0, 0]) + z_next * d_next / 2
                flip = 0.0 if d_next > 0 else math.pi
                tubes.append((abs(d_next), centre, [al_next + flip, 0, 0]))
        else:
            tubes.append((tool_length, [0, 0, tool_length / 2], [0, 0, 0]))
        for k, (length, centre, rpy) in enumerate(tubes):
            mass, moments = _tube(length, radius, radius - wall, density)
            name = f"link{i + 1}_tube{k}"
            parts.append(
                f'<joint name="{name}_mount" type="fixed"><parent link="link{i + 1}"/>'
                f'<child link="{name}"/><origin xyz="{_numbers(centre)}" rpy="{_numbers(rpy)}"/>'
                "</joint>"
            )
            parts.append(
                f'<link name="{name}"><inertial><mass value="{mass!r}"/><inertia '
                f'ixx="{moments[0]!r}" ixy="0" ixz="0" iyy="{moments[1]!r}" iyz="0" '
                f'izz="{moments[2]!r}"/></inertial><collision><geometry><cylinder '
                f'radius="{float(radius)!r}" length="{float(length)!r}"/></geometry>'
                "</collision></link>"
            )
    parts.append("</robot>")
    return "\n".join(parts)
