"""Arms from their URDF (`fismc.manipulator.from_urdf`) against Pinocchio reading the same
file, the paper's arm written as a URDF against the D-H model, the fluid terms against
sums written here, and every malformed file refused by name."""

import math

import numpy as np
import pinocchio as pin
import pytest

from fismc.analysis import table3_metrics
from fismc.manipulator import (
    THETA0_PAPER,
    Fluid,
    HydroBody,
    Manipulator,
    UrdfError,
    from_urdf,
    paper_arm,
)
from fismc.manipulator.urdf import TWO_LINKS
from fismc.systems import case, simulate

from .urdf_arms import (
    LEAVES,
    OWN,
    PUBLIC,
    configuration,
    oracle,
    paper_urdf,
    public_file,
    rigid_terms,
)

RHO, C_D, C_M, G = 1025.9, 1.05, 0.8, 9.81


def _file(name):
    return OWN[name] if name in OWN else (public_file(name), PUBLIC[name][1])


@pytest.fixture(scope="module")
def arms():
    """``name -> (arm in air, Pinocchio's model, path)``, each built once."""
    cache = {}

    def get(name):
        if name not in cache:
            path, tip = _file(name)
            arm = from_urdf(path, tip=tip, fluid=None)
            cache[name] = (arm, oracle(path, arm.joint_names), path)
        return cache[name]

    return get


@pytest.mark.parametrize("name", [*OWN, *PUBLIC])
@pytest.mark.parametrize("seed", range(3))
def test_in_air_M_and_H_equal_pinocchios_on_the_same_file(arms, name, seed):
    arm, model, _ = arms(name)
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, arm.m)
    dq = rng.uniform(-2.0, 2.0, arm.m)
    M, H = rigid_terms(model, q, dq)
    t = arm.terms(q, dq, np.zeros(3), np.zeros(3))
    # both sides sum the same products in other orders: a few eps of the largest entry
    np.testing.assert_allclose(t.M, M, rtol=0, atol=1e-10 * np.abs(M).max())
    np.testing.assert_allclose(t.H, H, rtol=0, atol=1e-10 * np.abs(H).max())
    assert not np.any(t.M_am) and not np.any(t.B) and not np.any(t.tau_h)  # air


@pytest.mark.parametrize("name", [*OWN, *PUBLIC])
def test_the_end_effector_is_the_tip_links_frame_as_pinocchio_places_it(arms, name):
    arm, model, path = arms(name)
    tip = _file(name)[1] or LEAVES[name]
    data = model.createData()
    for q in np.random.default_rng(7).uniform(-np.pi, np.pi, (3, arm.m)):
        pin.framesForwardKinematics(model, data, configuration(model, q))
        np.testing.assert_allclose(arm.fk(q), data.oMf[model.getFrameId(tip)].homogeneous,
                                   atol=1e-12)  # fmt: skip


def test_a_continuous_joint_has_no_position_limit_and_limits_come_from_the_file():
    arm = from_urdf(OWN["bent_three_link"][0], fluid=None)
    assert arm.joint_names == ("yaw", "pitch", "roll")
    np.testing.assert_array_equal(arm.limits.lower, [-2.8, -2.0, -np.inf])
    np.testing.assert_array_equal(arm.limits.upper, [2.8, 2.0, np.inf])
    np.testing.assert_array_equal(arm.limits.effort, [60.0, 45.0, 20.0])
    np.testing.assert_array_equal(arm.limits.velocity, [1.5, 1.5, 3.0])


@pytest.fixture(scope="module")
def paper_pair():
    p = paper_arm()
    urdf = from_urdf(paper_urdf(p.alpha, p.a, p.d), tip="link6", q_start=THETA0_PAPER)
    return urdf, Manipulator(p)


@pytest.mark.parametrize("seed", range(4))
def test_the_paper_arm_as_a_urdf_has_the_d_h_models_terms(paper_pair, seed):
    urdf, dh = paper_pair
    rng = np.random.default_rng(seed)
    q, dq = rng.uniform(-np.pi, np.pi, 6), rng.uniform(-1.0, 1.0, 6)
    u_f, a_f = rng.uniform(-0.3, 0.3, 3), rng.uniform(-0.05, 0.05, 3)
    ours, theirs = urdf.terms(q, dq, u_f, a_f), dh.terms(q, dq, u_f, a_f)
    for name in ("M_rb", "M_am", "Cdq", "G", "B", "tau_h"):
        a, b = getattr(ours, name), getattr(theirs, name)
        # the file's rpy of pi/2 leaves cos(pi/2) = 6e-17 in a tube's axis: round-off
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-13 * np.abs(b).max(), err_msg=name)
    np.testing.assert_allclose(urdf.fk(q), dh.fk(q), atol=1e-14)
    np.testing.assert_allclose(urdf.bodies.mass, dh.bodies.mass, rtol=1e-15)
    np.testing.assert_allclose(urdf.bodies.buoyancy, dh.bodies.buoyancy, rtol=1e-15)


@pytest.mark.parametrize("number", [1, 2, 3, 4, 5])
def test_the_paper_arm_as_a_urdf_gives_table_3(paper_pair, number):
    urdf, _ = paper_pair
    ours = table3_metrics(simulate(case(number, arm=urdf, T=60.0)))
    theirs = table3_metrics(simulate(case(number, T=60.0)))
    # cases 2-5 agree to 2.1e-13 (measured); the observer of case 1 amplifies round-off
    # to 3.5e-10 (tests/test_golden.py: up to 8.5e-7 under a change of the arithmetic)
    rel = 1e-6 if number == 1 else 1e-11
    for key in ("E_x", "E_y", "E_z", "E_t", "E_d"):
        if getattr(theirs, key) is not None:
            assert getattr(ours, key) == pytest.approx(getattr(theirs, key), rel=rel), key


# -- the fluid against sums written here ---------------------------------------------------

ONE_LINK = """<robot name="one"><link name="base"/>
  <link name="rod"><inertial><origin xyz="{half} 0 0"/><mass value="3"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.2"/></inertial>
    <collision><origin xyz="{half} 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="{r}" length="{L}"/></geometry></collision></link>
  <joint name="hinge" type="revolute"><parent link="base"/><child link="rod"/>
    <axis xyz="0 1 0"/></joint></robot>"""


def test_one_straight_link_has_the_closed_form_strip_integrals():
    """A rod of length L along x turning about y, still water accelerating along x:
    ``M_am = rho C_M A L^3 / 3``, drag ``½ rho C_D D |w| w L^4 / 4``, the current's
    acceleration ``rho A (1 + C_M) a_x sin q L^2 / 2``, buoyancy ``rho g A L (L/2) cos q``
    against gravity's ``-m g x_c cos q``."""
    r, L = 0.06, 0.8
    arm = from_urdf(ONE_LINK.format(half=L / 2, r=r, L=L))
    A, D = math.pi * r * r, 2 * r
    for q, w, a_x in [(0.3, 1.7, 0.02), (-1.1, -0.6, -0.05), (2.0, 0.2, 0.0)]:
        t = arm.terms([q], [w], np.zeros(3), [a_x, 0.0, 0.0])
        assert t.M_am[0, 0] == pytest.approx(RHO * C_M * A * L**3 / 3, rel=1e-13)
        drag = 0.5 * RHO * C_D * D * abs(w) * w * L**4 / 4
        current = RHO * A * (1 + C_M) * a_x * math.sin(q) * L**2 / 2
        assert t.tau_h[0] == pytest.approx(drag + current, rel=1e-12, abs=1e-15)
        assert t.B[0] == pytest.approx(RHO * G * A * L * (L / 2) * math.cos(q), rel=1e-13)
        assert t.G[0] == pytest.approx(-3 * G * (L / 2) * math.cos(q), rel=1e-13)
    assert arm.bodies.buoyancy[0] == pytest.approx(RHO * G * A * L, rel=1e-15)


def _point_kinematics(model, data, joint, point):
    """``J_v``, velocity and acceleration (``ddq = 0``) of a point fixed to ``joint``'s
    body, given in that joint's frame, from Pinocchio's joint quantities."""
    frame = pin.LOCAL_WORLD_ALIGNED
    oMi = data.oMi[joint]
    r = oMi.rotation @ point
    J = pin.getJointJacobian(model, data, joint, frame)
    Jv = J[:3] - np.cross(r, J[3:].T).T  # v_p = v_o + w x r
    v = pin.getVelocity(model, data, joint, frame)
    a_o = pin.getClassicalAcceleration(model, data, joint, frame).linear
    alpha = pin.getAcceleration(model, data, joint, frame).angular
    w = v.angular
    return (
        oMi.translation + r,
        Jv,
        v.linear + np.cross(w, r),
        a_o + np.cross(alpha, r) + np.cross(w, np.cross(w, r)),
    )


def test_a_bent_two_link_arm_in_a_current_has_the_strip_sums_written_here():
    """Strip theory by hand on the two cylinders of TWO_LINKS (conventions §3's forces),
    the points' motion from Pinocchio, 8 Gauss-Legendre points as fismc integrates."""
    arm = from_urdf(TWO_LINKS)
    path = TWO_LINKS
    model = pin.buildModelFromXML(path)
    data = model.createData()
    cylinders = {1: (0.25, 0.04, 0.5), 2: (0.2, 0.03, 0.4)}  # joint: centre x, radius, length
    nodes, weights = np.polynomial.legendre.leggauss(8)
    rng = np.random.default_rng(2)
    for _ in range(4):
        q, dq = rng.uniform(-2, 2, 2), rng.uniform(-1.5, 1.5, 2)
        u_f, a_f = rng.uniform(-0.4, 0.4, 3), rng.uniform(-0.1, 0.1, 3)
        pin.forwardKinematics(model, data, q, dq, np.zeros(2))
        pin.computeJointJacobians(model, data, q)
        M_am, tau_h, B = np.zeros((2, 2)), np.zeros(2), np.zeros(2)
        for joint, (cx, radius, length) in cylinders.items():
            A, D = math.pi * radius**2, 2 * radius
            e = data.oMi[joint].rotation[:, 0]  # the cylinders lie along their link's x
            P = np.eye(3) - np.outer(e, e)
            for x, w in zip(nodes, weights, strict=True):
                s = cx + 0.5 * x * length
                _, Jv, v, a = _point_kinematics(model, data, joint, np.array([s, 0, 0]))
                u_n = P @ (u_f - v)
                f = (0.5 * RHO * C_D * D * np.linalg.norm(u_n) * u_n
                     + RHO * A * (1 + C_M) * P @ a_f - RHO * C_M * A * P @ a)  # fmt: skip
                tau_h -= 0.5 * w * length * Jv.T @ f
                M_am += 0.5 * w * length * RHO * C_M * A * Jv.T @ P @ Jv
            _, Jc, _, _ = _point_kinematics(model, data, joint, np.array([cx, 0, 0]))
            B -= Jc.T @ np.array([0.0, 0.0, RHO * G * A * length])
        t = arm.terms(q, dq, u_f, a_f)
        np.testing.assert_allclose(t.M_am, M_am, rtol=0, atol=1e-12 * np.abs(M_am).max())
        np.testing.assert_allclose(t.tau_h, tau_h, rtol=0, atol=1e-12 * np.abs(tau_h).max())
        np.testing.assert_allclose(t.B, B, rtol=0, atol=1e-12 * np.abs(B).max())
    volumes = [math.pi * r**2 * length for _, r, length in cylinders.values()]
    np.testing.assert_allclose(arm.bodies.buoyancy, RHO * G * np.array(volumes), rtol=1e-15)


def test_boxes_spheres_and_hydro_bodies_displace_their_volume():
    arm = from_urdf(OWN["bent_three_link"][0])
    # link1: cylinder r 0.05 l 0.3; link2: box 0.4 x 0.06 x 0.08; link3 with the tool fixed
    # to it: a cylinder r 0.035 l 0.25, a sphere r 0.05 and the tool's sphere r 0.04
    volumes = [math.pi * 0.05**2 * 0.3, 0.4 * 0.06 * 0.08,
               math.pi * 0.035**2 * 0.25 + 4 / 3 * math.pi * (0.05**3 + 0.04**3)]  # fmt: skip
    np.testing.assert_allclose(arm.bodies.buoyancy, RHO * G * np.array(volumes), rtol=1e-14)
    body = HydroBody(radius=0.02, length=0.1, axis=(0, 1, 0), centre=(0.1, 0, 0), volume=2e-4)
    given = from_urdf(OWN["bent_three_link"][0], bodies={"link2": body})
    assert given.bodies.buoyancy[1] == pytest.approx(RHO * G * 2e-4, rel=1e-15)
    fresh = from_urdf(OWN["bent_three_link"][0], fluid=Fluid(density=1000.0))
    np.testing.assert_allclose(fresh.bodies.buoyancy, 1000.0 * G * np.array(volumes), rtol=1e-14)


def test_a_sphere_drags_and_adds_mass_in_every_direction():
    """A sphere on a massless rod of length l about z: ``M_am = rho C_M V l^2``, drag
    ``½ rho C_D pi r^2 |v| v`` at speed ``v = w l``."""
    r, ell = 0.1, 0.5
    text = f"""<robot name="ball"><link name="base"/>
      <link name="arm"><inertial><origin xyz="{ell} 0 0"/><mass value="2"/>
        <inertia ixx="0.008" ixy="0" ixz="0" iyy="0.008" iyz="0" izz="0.008"/></inertial>
        <collision><origin xyz="{ell} 0 0"/><geometry><sphere radius="{r}"/></geometry>
        </collision></link>
      <joint name="spin" type="continuous"><parent link="base"/><child link="arm"/>
        <axis xyz="0 0 1"/></joint></robot>"""
    arm = from_urdf(text)
    V = 4 / 3 * math.pi * r**3
    w = 0.7
    t = arm.terms([0.4], [w], np.zeros(3), np.zeros(3))
    assert t.M_am[0, 0] == pytest.approx(RHO * C_M * V * ell**2, rel=1e-13)
    drag = 0.5 * RHO * C_D * math.pi * r * r * abs(w * ell) * w * ell * ell
    # the sphere's centripetal acceleration w^2 l is along the rod: its added-mass
    # reaction has no moment about z
    assert t.tau_h[0] == pytest.approx(drag, rel=1e-12)


# -- bad input, one class each ---------------------------------------------------------------


def _robot(body):
    return f'<robot name="bad"><link name="base"/>{body}</robot>'


LINK = ('<link name="{n}"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" '
        'iyy="0.01" iyz="0" izz="0.01"/></inertial></link>')  # fmt: skip


def _joint(name, kind, parent, child, axis="0 0 1"):
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child '
            f'link="{child}"/><origin xyz="0 0 0.1"/><axis xyz="{axis}"/></joint>')  # fmt: skip


BRANCHES = (LINK.format(n="a") + LINK.format(n="b") + LINK.format(n="c")
            + _joint("ja", "revolute", "base", "a") + _joint("jb", "revolute", "a", "b")
            + _joint("jc", "revolute", "a", "c"))  # fmt: skip

BAD = {
    "not a URDF": (
        '<sdf version="1.6"><model name="x"/></sdf>',
        "not a URDF: the root element is <sdf>",
    ),
    "XML that does not parse": ("<robot name='x'><link", "not a URDF: the XML does not parse"),
    "a loop": (
        _robot(
            LINK.format(n="a")
            + LINK.format(n="b")
            + _joint("ja", "revolute", "base", "a")
            + _joint("jb", "revolute", "a", "b")
            + _joint("back", "revolute", "b", "a")
        ),
        "link 'a' is the child of joints 'ja' and 'back': a loop",
    ),
    "a floating joint": (
        _robot(LINK.format(n="a") + _joint("free", "floating", "base", "a")),
        "joint 'free' is floating: fismc's arms have revolute and continuous joints",
    ),
    "a planar joint": (
        _robot(LINK.format(n="a") + _joint("slide", "planar", "base", "a")),
        "joint 'slide' is planar",
    ),
    "a prismatic joint": (
        _robot(LINK.format(n="a") + _joint("rail", "prismatic", "base", "a")),
        "joint 'rail' is prismatic",
    ),
    "a missing mass": (
        _robot(
            '<link name="a"><inertial><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" '
            'izz="1"/></inertial></link>' + _joint("ja", "revolute", "base", "a")
        ),
        "link 'a' has an <inertial> without <mass value=...>",
    ),
    "a negative mass": (
        _robot(
            LINK.format(n="a").replace('value="1"', 'value="-2"')
            + _joint("ja", "revolute", "base", "a")
        ),
        "link 'a' has a negative mass -2.0 kg",
    ),
    "an inertia that is not positive definite": (
        _robot(
            LINK.format(n="a").replace('iyy="0.01"', 'iyy="-0.01"')
            + _joint("ja", "revolute", "base", "a")
        ),
        "link 'a': its inertia is not positive definite",
    ),
    "an inertia that breaks the triangle inequality": (
        _robot(
            LINK.format(n="a").replace('izz="0.01"', 'izz="0.05"')
            + _joint("ja", "revolute", "base", "a")
        ),
        "breaks the triangle inequality",
    ),
    "a joint to an unknown link": (
        _robot(LINK.format(n="a") + _joint("ja", "revolute", "base", "nowhere")),
        "joint 'ja': its child link 'nowhere' is not a link of the file",
    ),
    "a mesh without a HydroBody": (
        _robot(
            '<link name="a"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" '
            'ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial><collision><geometry>'
            '<mesh filename="package://arm/a.stl"/></geometry></collision></link>'
            + _joint("ja", "revolute", "base", "a")
        ),
        r"link 'a' <collision> 0 is a mesh \(package://arm/a.stl\).*bodies=\{'a': HydroBody",
    ),
    "a joint moving no mass": (
        _robot('<link name="a"/>' + _joint("ja", "revolute", "base", "a")),
        "joint 'ja' moves no mass or inertia",
    ),
}


@pytest.mark.parametrize("what", BAD)
def test_a_malformed_urdf_is_refused_naming_the_file_and_the_part(what):
    text, message = BAD[what]
    with pytest.raises(UrdfError, match=message):
        from_urdf(text)


def test_a_branch_between_base_and_tip_is_refused_and_one_below_the_tip_is_carried():
    with pytest.raises(UrdfError, match="the chain branches at link 'a': joint 'jc'"):
        from_urdf(_robot(BRANCHES), tip="b")
    # tip a: b and c hang below it, their joints held at zero, carried as one body
    carried = from_urdf(_robot(BRANCHES), tip="a", fluid=None)
    assert carried.m == 1 and carried.bodies.mass[0] == pytest.approx(3.0)


def test_unknown_base_tip_or_body_links_and_several_leaves_are_named(tmp_path):
    path = tmp_path / "arm.urdf"
    path.write_text(TWO_LINKS)
    with pytest.raises(UrdfError, match=rf"{path}: tip 'hand' is not a link of the file"):
        from_urdf(path, tip="hand")
    with pytest.raises(UrdfError, match="base 'ground' is not a link"):
        from_urdf(path, base="ground")
    with pytest.raises(UrdfError, match=r"bodies names links \['wing'\]"):
        from_urdf(path, bodies={"wing": HydroBody(radius=0.1, length=0.2)})
    with pytest.raises(UrdfError, match=r"end in several leaves \(j2s6s200_end_effector"):
        from_urdf(public_file("kinova"), fluid=None)
    with pytest.raises(UrdfError, match="no such file"):
        from_urdf(tmp_path / "missing.urdf")
    with pytest.raises(ValueError, match="fluid must be None \\(air\\), a Fluid or one of"):
        from_urdf(path, fluid="oil")
    with pytest.raises(ValueError, match="HydroBody.radius must be a finite number > 0"):
        HydroBody(radius=-1.0, length=0.2)
