"""Build, compile and call time of an m-link arm's model (eq. 1), m = 2 ... 96.

For each m, a fresh cache folder, then `fismc.manipulator.Manipulator` of an arm of
m equal links (alpha 0.3 rad, a = d = 0.1 m): the CasADi expressions (built by
composite inertias, `fismc.model.dynamics`), their C and its compilation, timed
apart; then ``mass_and_bias`` at 200 distinct random states. It prints each
figure, and the growth exponent between successive m (issue 29: at most 2 for the
build); and the first call of the chain's kinematics (``jacobian_dot``), which compiles
its straight-line code, O(m). Run: ``python benchmarks/scale.py [m ...]``.

``--urdf`` does the same for arms read from a URDF (`fismc.manipulator.from_urdf`,
issue 37) that this script writes: m links with rpy origins, axes turning z, y, x in
turn and a cylinder each, in sea water; "read+build+compile" is then ``from_urdf``'s
whole time, and Pinocchio's ``crba`` + ``nonLinearEffects`` on the same file (rigid
body only) is timed at the same states beside the call.
"""

import os
import sys
import tempfile
import time
import timeit

import numpy as np

from fismc.manipulator import ArmParameters, Manipulator, from_urdf
from fismc.manipulator.bodies import link_bodies
from fismc.model.dynamics import build_dynamics
from fismc.model.layout import ArmLayout

STATES = 200


def arm(m):
    return ArmParameters(alpha=np.full(m, 0.3), a=np.full(m, 0.1), d=np.full(m, 0.1))


def urdf_text(m):
    """A URDF of m cylinders 0.2 m long, each joint's origin at the last one's end with an
    rpy of (0.3, -0.2, 0.1), axes z, y, x in turn."""
    links = ['<link name="base"/>']
    joints = []
    for i in range(m):
        links.append(
            f'<link name="l{i}"><inertial><origin xyz="0 0 0.1"/><mass value="{1.0 + 0.1 * i}"/>'
            '<inertia ixx="0.004" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.001"/></inertial>'
            '<collision><origin xyz="0 0 0.1"/><geometry><cylinder radius="0.03" length="0.2"/>'
            "</geometry></collision></link>"
        )
        parent, lift = ("base", 0.0) if i == 0 else (f"l{i - 1}", 0.2)
        joints.append(
            f'<joint name="j{i}" type="revolute"><parent link="{parent}"/><child link="l{i}"/>'
            f'<origin xyz="0 0 {lift}" rpy="0.3 -0.2 0.1"/><axis xyz="{AXES[i % 3]}"/>'
            '<limit lower="-3" upper="3" effort="100" velocity="2"/></joint>'
        )
    return f'<robot name="chain{m}">{"".join(links + joints)}</robot>'


AXES = ("0 0 1", "0 1 0", "1 0 0")


def measure(m, urdf=False):
    if urdf:  # one cylinder of 8 strip points per link (reading the file would compile it)
        layout = ArmLayout(m, tuple(range(m)), (8,) * m)
    else:
        params = arm(m)
        bodies = link_bodies(params)
        layout = ArmLayout(m, tuple(map(int, bodies.seg_link)), tuple(map(int, bodies.seg_points)))
    start = time.perf_counter()
    functions = build_dynamics(layout)
    build = time.perf_counter() - start
    operations = sum(fn.n_instructions() for fn in functions.values())
    with tempfile.TemporaryDirectory() as cache:
        os.environ["FISMC_CACHE"] = cache
        start = time.perf_counter()
        manipulator = from_urdf(urdf_text(m)) if urdf else Manipulator(params)
        total = time.perf_counter() - start
    rng = np.random.default_rng(m)
    states = rng.uniform(-1, 1, (STATES, 2, m))
    u_f, a_f = np.array([0.1, 0, 0]), np.array([0.01, 0, 0])
    calls = iter(states)

    def call():
        q, dq = next(calls)
        manipulator.mass_and_bias(q, dq, u_f, a_f)

    per_call = timeit.timeit(call, number=STATES) / STATES
    pinocchio = _pinocchio(m, states) if urdf else None
    with tempfile.TemporaryDirectory() as cache:
        os.environ["FISMC_CACHE"] = cache
        start = time.perf_counter()
        manipulator.jacobian_dot(states[0, 0], states[0, 1])
        chain = time.perf_counter() - start
    return build, total, operations, per_call, chain, pinocchio


def _pinocchio(m, states):
    """Pinocchio's time per ``crba`` + ``nonLinearEffects`` of the same file, s."""
    import pinocchio as pin

    model = pin.buildModelFromXML(urdf_text(m))
    data = model.createData()
    calls = iter(states)

    def call():
        q, dq = next(calls)
        pin.crba(model, data, q)
        pin.nonLinearEffects(model, data, q, dq)

    return timeit.timeit(call, number=STATES) / STATES


def main(ms, urdf=False):
    total_name = "read+build+compile s" if urdf else "build+compile s"
    print(f"{'m':>4} {'operations':>11} {'build s':>8} {total_name:>21} {'call us':>8} "
          f"{'kinematics s':>13}" + (f" {'pinocchio us':>13}" if urdf else ""))  # fmt: skip
    rows = []
    for m in ms:
        build, total, operations, per_call, chain, pinocchio = measure(m, urdf)
        rows.append((m, operations, build, total))
        print(f"{m:>4} {operations:>11} {build:>8.2f} {total:>21.2f} {per_call * 1e6:>8.1f} "
              f"{chain:>13.2f}" + (f" {pinocchio * 1e6:>13.1f}" if urdf else ""),
              flush=True)  # fmt: skip
    print("growth exponent between successive m (operations, build+compile):")
    for (m0, n0, _, t0), (m1, n1, _, t1) in zip(rows, rows[1:], strict=False):
        ratio = np.log(m1 / m0)
        print(f"  {m0:>3} -> {m1:<3} {np.log(n1 / n0) / ratio:5.2f} {np.log(t1 / t0) / ratio:5.2f}")


if __name__ == "__main__":
    urdf = "--urdf" in sys.argv[1:]
    sizes = [int(m) for m in sys.argv[1:] if m != "--urdf"]
    main(sizes or ([2, 7, 14, 28, 56] if urdf else [2, 6, 12, 24, 48, 96]), urdf)
