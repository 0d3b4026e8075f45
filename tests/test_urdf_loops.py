"""URDF arms through every path: the blocks, a fused FISMC loop on a 7-joint arm, its batch,
its linearisation and its FMU in fmpy; the torque limit from the file's efforts; the gain
rule for another arm (`fismc.systems.arm_gains`) on two arms."""

import dataclasses
import re

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from fismc import blocks
from fismc.analysis import signal, table3_metrics
from fismc.blocks.parameters import DESCRIPTIONS
from fismc.cli import main
from fismc.fmu import cosimulate, export_fmu, read_ssp
from fismc.fmu.ssp import unprefixed
from fismc.manipulator import Manipulator, from_urdf
from fismc.reproduction.animation import arm_segments
from fismc.systems import (
    arm_case,
    arm_gains,
    closed_loop,
    fused_loop,
    initial_state,
    linearize,
    rename,
    scaled_gains,
    simulate,
    simulate_batch,
)
from fismc.systems.fused import FusedLoop
from fismc.systems.gains import SCALES, TIME_EXPONENTS

from .urdf_arms import OWN

#: Starts away from singular poses (cond J 5.9 and 7.7, from a search of random poses).
STARTS = {
    "seven_function_arm": [0.0, 0.6, 0.0, 1.2, 0.0, 0.8, 0.0],
    "six_link": [1.8, 0.6, 1.9, -0.1, 0.1, -1.7],
}


@pytest.fixture(scope="module")
def arm7():
    return from_urdf(OWN["seven_function_arm"][0], q_start=STARTS["seven_function_arm"])


def fismc_loop(arm, gains, T, delta=0.1, limit=True):
    """FISMC with the observer on a URDF arm, the paper's current, the arm's default path,
    behind a torque limit at the file's efforts."""
    controller = blocks.fismc_block(arm, **gains)
    return closed_loop(
        reference=blocks.reference_block(arm, horizon=T),
        plant=blocks.plant_block(arm, delta=delta),
        controller=rename(controller, outputs={"tau": "tau_cmd"}) if limit else controller,
        observer=blocks.observer_block(arm.m),
        disturbance=blocks.disturbance_block(None, arm.m),
        current=blocks.current_block(),
        end_effector=blocks.end_effector_block(arm),
        extra=[blocks.torque_limit_block(arm, arm.limits.effort)] if limit else [],
    )


def test_fismc_on_a_7_joint_urdf_arm_tracks_its_circle_fused(arm7):
    loop = fismc_loop(arm7, blocks.TABLE2[5], 60.0)
    assert isinstance(fused_loop(loop), FusedLoop)  # the torque limit is compiled too
    r = simulate(loop, 60.0, x0=initial_state(loop))
    error = np.linalg.norm(signal(r, "p") - signal(r, "p_d"), axis=0)
    assert np.ptp(signal(r, "p_d")[0]) > 0.09  # a 5-cm circle, one turn per 32 s
    assert error[r.time >= 10.0].max() < 1e-4  # measured 3.0e-6 m
    assert table3_metrics(r).E_t < 5e-3  # measured 1.9e-3 m: the first seconds' transient
    assert np.all(np.abs(signal(r, "tau")) <= arm7.limits.effort[:, None])


def test_its_fmu_runs_in_fmpy_and_equals_simulate(arm7, tmp_path):
    loop = fismc_loop(arm7, blocks.TABLE2[5], 10.0)
    x0 = initial_state(loop)
    path = export_fmu(loop, tmp_path / "arm7.fmu", x0=x0, step=0.05, stop_time=10.0)
    assert validate_fmu(str(path)) == []
    names = ["p[0]", "p[1]", "p[2]", "theta[6]", "tau[1]"]
    result = fmpy.simulate_fmu(str(path), stop_time=10.0, step_size=0.1, output_interval=0.1,
                               output=names)  # fmt: skip
    r = simulate(loop, 10.0, x0=x0)
    np.testing.assert_allclose(result["time"], r.time, atol=1e-12)
    for name in names:
        ours = r.outputs[r.output_labels.index(name)]
        # the same RK4 steps in the FMU's C: round-off of the time fmpy sums (measured 1e-11)
        np.testing.assert_allclose(
            result[name], ours, rtol=0, atol=1e-9 * max(1, np.abs(ours).max())
        )


def test_a_batch_and_the_linearisation_take_a_urdf_arm(arm7):
    loop = fismc_loop(arm7, blocks.TABLE2[5], 5.0, limit=False)
    x0 = initial_state(loop)
    batch = simulate_batch(loop, 5.0, params=[{"delta": 0.0}, {"delta": 0.2}], x0=x0)
    alone = simulate(loop, 5.0, params={"delta": 0.2}, x0=x0)
    np.testing.assert_array_equal(batch[1].outputs, alone.outputs)
    assert not np.array_equal(batch[0].outputs, batch[1].outputs)
    plant = blocks.plant_block(arm7)
    q = np.array(STARTS["seven_function_arm"])
    lin = linearize(plant, np.r_[q, np.zeros(7)], np.r_[np.zeros(14), 0.1, 0, 0, 0, 0, 0])
    # d(ddtheta)/d(tau) = M^-1 at rest: the exact Jacobian against the arm's own M
    rows = [lin.state_labels.index(f"dtheta[{i}]") for i in range(7)]
    cols = [lin.input_labels.index(f"tau[{i}]") for i in range(7)]
    M = arm7.mass_matrix(q)
    np.testing.assert_allclose(lin.B[np.ix_(rows, cols)] @ M, np.eye(7), atol=1e-9)


def test_the_torque_limit_clips_to_the_files_efforts_and_needs_one_per_joint(arm7):
    limit = blocks.torque_limit_block(arm7)
    command = np.array([500.0, -500.0, 10.0, -300.0, 200.0, -100.0, 70.0])
    np.testing.assert_array_equal(limit.output(0.0, [], command),
                                  [400.0, -400.0, 10.0, -250.0, 120.0, -80.0, 60.0])  # fmt: skip
    unlimited = from_urdf(OWN["six_link"][0].read_text().replace('effort="28"', 'effort="0"'))
    with pytest.raises(ValueError, match=r"joints \['j4', 'j5', 'j6'\] have no effort limit"):
        blocks.torque_limit_block(unlimited)
    with pytest.raises(ValueError, match=r"effort must be > 0"):
        blocks.torque_limit_block(arm7, effort=-1.0)


def _unit_time_power(unit):
    """The power of ``s`` in the denominator of a unit such as ``rad^(1/3)/s^(4/3)``."""
    power = re.search(r"/s(?:\^\((\d+)/(\d+)\)|(\d+))?$", unit)
    if power is None:
        return 0.0
    if power.group(1):
        return int(power.group(1)) / int(power.group(2))
    return float(power.group(3) or 1)


def test_the_time_scaling_follows_each_gains_unit():
    for name, exponent in TIME_EXPONENTS.items():
        assert exponent == pytest.approx(_unit_time_power(DESCRIPTIONS[name][0])), name
    g = scaled_gains(0.5)
    assert (g["C1"], g["C2"], g["Kp"], g["Kw"], g["eps"]) == pytest.approx(
        (1.0, 2.0, 10 * 0.5 ** (4 / 3), 0.05 * 0.5 ** (8 / 3), 0.15)
    )
    assert (g["alpha2"], g["varpi2"]) == (7 / 8, 9 / 8)


#: Efforts below what Table 2's gains ask on joints 1 and 3 (or 1) from a 0.05-rad start,
#: and over what the path and holding the arm take (measured on the nominal loop).
TIGHT = {"seven_function_arm": [1.0, 40.0, 2.0, 20.0, 1.0, 3.0, 1.0],
         "six_link": [0.5, 25.0, 6.0, 3.0, 1.0, 1.0]}  # fmt: skip


@pytest.mark.parametrize("name", list(TIGHT))
def test_the_gain_rule_slows_table_2_until_the_torques_fit(name):
    arm = from_urdf(OWN[name][0], q_start=STARTS[name])
    effort = np.array(TIGHT[name])
    tight = Manipulator(dataclasses.replace(arm.params, limits=dataclasses.replace(
        arm.limits, effort=effort)))  # fmt: skip
    rule = arm_gains(tight)
    assert rule["k"] < 1.0 and np.all(rule["peak"] <= effort)
    # the largest scale that fits: Table 2 at the scale before it asks for too much
    faster = SCALES[SCALES.index(rule["k"]) - 1]
    assert arm_gains(tight, base=scaled_gains(faster))["k"] < 1.0
    gains = {k: v for k, v in rule.items() if k not in ("k", "peak")}

    def run(g):
        loop = fismc_loop(tight, g, 30.0)
        x0 = initial_state(loop)
        x0[[i for i, s in enumerate(loop.state_labels) if s.startswith("plant_theta[")]] += 0.05
        r = simulate(loop, 30.0, x0=x0)
        clipped = np.abs(signal(r, "tau_cmd")) > effort[:, None]
        error = np.linalg.norm(signal(r, "p") - signal(r, "p_d"), axis=0)
        return clipped.mean(), error[r.time >= 20.0].max()

    clipped_paper, _ = run(blocks.TABLE2[5])
    clipped_rule, error_rule = run(gains)
    assert clipped_paper > 0.0  # Table 2's gains ask for more than the joints have
    assert clipped_rule == 0.0
    assert error_rule < 1e-3  # with delta = 0.1 and the current: measured 2.6e-5, 3.2e-5 m


def test_the_gain_rule_keeps_table_2_without_limits_and_names_a_joint_it_cannot_help(arm7):
    free = Manipulator(dataclasses.replace(arm7.params, limits=None))
    assert arm_gains(free)["k"] == 1.0
    weak = Manipulator(dataclasses.replace(arm7.params, limits=dataclasses.replace(
        arm7.limits, effort=np.full(7, 5.0))))  # fmt: skip
    with pytest.raises(ValueError, match="joint 'shoulder_pitch' needs .* N m even with the gains"):
        arm_gains(weak)
    with pytest.raises(ValueError, match="error must be a finite angle > 0"):
        arm_gains(arm7, error=0.0)


# -- the command line and the drawing ------------------------------------------------------

ARM7 = ["--arm", str(OWN["seven_function_arm"][0]),
        "--q-start", ",".join(map(str, STARTS["seven_function_arm"]))]  # fmt: skip


def test_simulate_on_the_command_line_runs_a_case_on_a_urdf_arm(arm7, tmp_path, capsys):
    out = tmp_path / "run.csv"
    assert main(["simulate", "--case", "5", "--horizon", "5", *ARM7, "-o", str(out)]) == 0
    assert "7 joints; the paper's disturbance sets have 6" in capsys.readouterr().err
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    header = out.read_text().splitlines()[0].split(",")
    r = simulate(arm_case(5, arm7, T=5.0))
    for label in ("p[0]", "theta[6]", "tau[1]"):
        np.testing.assert_allclose(data[:, header.index(label)],
                                   r.outputs[r.output_labels.index(label)], rtol=1e-15)  # fmt: skip


def test_fmu_export_of_named_blocks_takes_the_urdf_arm(tmp_path):
    out = tmp_path / "plant.fmu"
    assert main(["fmu", "export", "plant", *ARM7, "-o", str(out)]) == 0
    description = fmpy.read_model_description(str(out))
    names = {v.name for v in description.modelVariables}
    assert "tau[6]" in names and "tau[7]" not in names
    assert "seven_function_arm.urdf" in description.description
    assert validate_fmu(str(out)) == []


def test_urdf_options_without_an_arm_and_a_bad_file_are_one_line_of_error(tmp_path, capsys):
    with pytest.raises(SystemExit) as stop:
        main(["simulate", "--case", "5", "--tip", "jaw", "-o", str(tmp_path / "a.csv")])
    assert stop.value.code == 2 and "--tip and --q-start go with --arm" in capsys.readouterr().err
    bad = tmp_path / "bad.urdf"
    bad.write_text("<sdf/>")
    with pytest.raises(SystemExit) as stop:
        main(["simulate", "--case", "5", "--arm", str(bad), "-o", str(tmp_path / "b.csv")])
    err = capsys.readouterr().err
    assert stop.value.code == 2 and "not a URDF: the root element is <sdf>" in err
    assert "Traceback" not in err


def test_the_drawing_of_a_urdf_arm_joins_its_joints_to_the_tip(arm7, rng):
    for theta in rng.uniform(-np.pi, np.pi, (3, 7)):
        ends = arm_segments(arm7, theta)
        _, o = arm7.frames(theta)
        joints = np.vstack([np.zeros(3), o, arm7.fk(theta)[:3, 3]])
        # lines base -> joint 1 -> ... -> joint 7 -> tip, skipping coincident origins
        path = joints[np.r_[True, np.linalg.norm(np.diff(joints, axis=0), axis=1) > 0]]
        np.testing.assert_allclose(ends[:, 0], path[:-1], atol=1e-12)
        np.testing.assert_allclose(ends[:, 1], path[1:], atol=1e-12)


def test_the_ssp_of_a_urdf_arms_case_goes_to_the_fused_loop_at_first_order(arm7, tmp_path):
    """Co-simulation holds each signal over its step h: a first-order method, whose
    distance to the fused loop halves with h (tests/test_ssp.py); a wrong connection or a
    lost parameter of the 7-joint arm would not shrink."""
    T = 2.0
    path = tmp_path / "case5.ssp"
    assert main(["ssp", "export", "case5", *ARM7, "--horizon", str(T), "-o", str(path)]) == 0
    reference = simulate(arm_case(5, arm7, T=T), dt=5e-4, t_out=0.005)
    labels = [f"theta[{i}]" for i in range(7)] + [f"p[{i}]" for i in range(3)]

    def error(h):
        r = unprefixed(cosimulate(read_ssp(path), T, h))
        return max(np.abs(np.interp(reference.time, r.time, r.outputs[r.output_labels.index(s)])
                          - reference.outputs[reference.output_labels.index(s)]).max()
                   for s in labels)  # fmt: skip

    e1, e2 = error(0.01), error(0.005)
    assert 1.7 < e1 / e2 < 2.3, (e1, e2)
