"""A user's path is checked at every time a run evaluates it, not only on the seed grid.

The seed grid (0.25 s) is checked by central differences; a path wrong only between two
grid times used to run silently (issue 41: a velocity doubled in 12.03-12.23 s peaked at
3.5 cm of error against 0.18 mm). Each run now checks the path between the times it
evaluates (the trapezoid rule, `fismc.blocks.paths._check_along`).
"""

import re

import numpy as np
import pytest

from fismc.blocks import PathPoint, circle_path, reference_block
from fismc.blocks.declaration import time_table
from fismc.blocks.paths import FD_TOLERANCE
from fismc.systems import SimulationError, case, simulate

CIRCLE = circle_path()
R, OMEGA = 10.0, np.pi / 160  # the paper's circle: |v| = R omega, |a| = R omega^2
DT = 0.01  # RK4 evaluates the path every DT / 2


def altered(kind, lo, hi, factor=1.0):
    """The paper's circle with one quantity wrong in ``[lo, hi]`` only."""

    def path(t):
        pt = CIRCLE(t)
        position, velocity, acceleration = pt.position, pt.velocity, pt.acceleration
        if lo <= t <= hi:
            if kind == "velocity":
                velocity = factor * velocity
            elif kind == "acceleration":
                acceleration = factor * acceleration
            else:  # a 5-mm bump of the position, its derivatives left as they were
                position = position + np.array([0.0, 0.0, 0.005])
        return PathPoint(position, velocity, acceleration)

    return path


# what each wrong path changes over one step of DT / 2, worked out by hand
HOSTILE = {
    "velocity x2": (("velocity", 12.03, 12.23, 2.0), "velocity", "position",
                    R * OMEGA * DT / 2),
    "velocity x1.5": (("velocity", 12.005, 12.245, 1.5), "velocity", "position",
                      0.5 * R * OMEGA * DT / 2),
    "5-mm bump": (("position", 12.03, 12.23), "velocity", "position", 0.005),
    "acceleration x3": (("acceleration", 12.03, 12.23, 3.0), "acceleration", "velocity",
                        2 * R * OMEGA**2 * DT / 2),
}  # fmt: skip


@pytest.mark.parametrize("fused", [True, False], ids=["fused", "generic"])
@pytest.mark.parametrize("name", list(HOSTILE))
def test_a_path_wrong_between_grid_times_stops_the_run_where_it_is_wrong(name, fused):
    args, quantity, of, change = HOSTILE[name]
    lo, hi = args[1], args[2]
    c = case(5, T=20.0, path=altered(*args))  # the seed grid (0.25 s) passes
    with pytest.raises(SimulationError) as err:
        simulate(c, dt=DT, fused=fused)
    text = str(err.value)
    found = re.search(rf"the path's {quantity} does not integrate to its {of} .* worst from "
                      r"t = (\S+) to (\S+) s: the change (\S+) \S+ off the trapezoid rule "
                      r"\(allowed (\S+)\)", text)  # fmt: skip
    assert found, text
    start, end, off, allowed = map(float, found.groups())
    assert lo - DT / 2 - 1e-9 <= start < end <= hi + DT / 2 + 1e-9
    assert end - start == pytest.approx(DT / 2)
    # the largest component of a vector of size `change` is within sqrt(1/2) of it (x, y)
    assert change / np.sqrt(2) * 0.99 <= off <= change * 1.01
    assert allowed < off / 100
    # the run stops at the step before the first wrong time and keeps what it computed
    response = err.value.response
    assert lo - 0.05 - 1e-9 <= response.time[-1] <= lo  # outputs every t_out = 0.05 s
    assert err.value.time <= lo


def test_a_good_python_path_runs_as_the_circle_it_copies():
    """No false refusal: the circle through a Python function gives the compiled circle's
    run, on the fused and the generic path and with solve_ivp."""
    compiled = simulate(case(5, T=10.0), dt=DT)
    for options in ({"fused": True}, {"fused": False}):
        python = simulate(case(5, T=10.0, path=lambda t: CIRCLE(t)), dt=DT, **options)
        np.testing.assert_allclose(python.states, compiled.states, rtol=0, atol=1e-9)
    ivp = simulate(case(5, T=2.0, path=lambda t: CIRCLE(t)), method="ivp")
    assert ivp.time[-1] == 2.0


def _turning(rate, wrong=None):
    """A path that holds its position and turns its orientation about two axes,
    ``R = Rz(a) Rx(b)`` with ``a = 0.02 sin(0.5 t)``, ``b = 0.02 sin(0.3 t)``: its angular
    velocity ``a' z + b' Rz(a) x`` and acceleration ``a'' z + b'' Rz(a) x + a' b' (z x
    Rz(a) x)`` (``rate`` scales the angular velocity given; ``wrong`` a window of it)."""
    start = CIRCLE(0.0).position

    def path(t):
        a, da, dda = 0.02 * np.sin(0.5 * t), 0.01 * np.cos(0.5 * t), -0.005 * np.sin(0.5 * t)
        b, db, ddb = 0.02 * np.sin(0.3 * t), 0.006 * np.cos(0.3 * t), -0.0018 * np.sin(0.3 * t)
        ca, sa, cb, sb = np.cos(a), np.sin(a), np.cos(b), np.sin(b)
        Rz = np.array([[ca, -sa, 0], [sa, ca, 0], [0, 0, 1]])
        Rx = np.array([[1, 0, 0], [0, cb, -sb], [0, sb, cb]])
        x_turned, z = Rz[:, 0], np.array([0.0, 0, 1])
        w = da * z + db * x_turned
        dw = dda * z + ddb * x_turned + da * db * np.cross(z, x_turned)
        scale = rate if wrong is None or wrong[0] <= t <= wrong[1] else 1.0
        return PathPoint(start, np.zeros(3), np.zeros(3), Rz @ Rx, scale * w, dw)

    return path


def test_an_orientation_is_checked_between_the_times_of_a_run(paper):
    """A turning orientation with its derivatives right runs; its angular velocity at
    1.5 times the truth between two grid times is refused."""
    good = reference_block(paper, path=_turning(1.0), horizon=4.0)
    rows, failed = time_table(good)(np.arange(0.0, 4.0, DT / 2))
    assert failed is None
    bad = reference_block(paper, path=_turning(1.5, wrong=(2.03, 2.2)), horizon=4.0)
    rows, failed = time_table(bad)(np.arange(0.0, 4.0, DT / 2))
    assert failed is not None
    found = re.search(r"angular_velocity does not integrate to its rotation .* from t = (\S+) "
                      r"to (\S+) s: the change (\S+) rad", str(failed[1]))  # fmt: skip
    start, end, off = map(float, found.groups())
    assert 2.025 <= start < end <= 2.205
    # half the angular velocity given too much over a step: 0.5 |w| DT/2 at most, and its
    # largest component (w's x and z parts about equal, 0.005 rad/s) at least
    w = np.linalg.norm(_turning(1.0)(start).angular_velocity)
    assert 0.5 * 0.0045 * DT / 2 <= off <= 0.5 * w * DT / 2 * 1.01
    assert 2.02 <= np.arange(0.0, 4.0, DT / 2)[failed[0]] <= 2.035
    np.testing.assert_array_equal(rows[: failed[0]], time_table(good)(
        np.arange(0.0, 4.0, DT / 2)[: failed[0]])[0])  # fmt: skip


@pytest.mark.parametrize(("error", "refused"), [(0.5 * FD_TOLERANCE, False),
                                                (2 * FD_TOLERANCE, True)])  # fmt: skip
def test_the_tolerance_is_relative_to_the_velocity_over_the_step(error, refused, paper):
    """A velocity off by a relative ``error`` in 1.3-1.45 s (between the grid times 1.25
    and 1.5), evaluated in there: inside FD_TOLERANCE it passes, outside it is refused (a
    tolerance in h^2, or without the velocity's own scale, would fail one side)."""
    ref = reference_block(paper, path=altered("velocity", 1.3, 1.45, 1.0 + error), horizon=3.0)
    rows, failed = time_table(ref)(np.arange(1.3, 1.45, DT / 2))
    assert (failed is not None) == refused


def test_a_time_asked_on_its_own_is_checked_by_central_differences(paper):
    """solve_ivp and ``block.output`` ask one time at a time: the path is checked there by
    central differences, so a velocity wrong only near 1.1 s is refused at 1.1 s."""
    ref = reference_block(paper, path=altered("velocity", 1.05, 1.15, 2.0), horizon=2.0)
    ref.output(1.0, [], [])
    with pytest.raises(ValueError, match=r"velocity differs from its central difference at 1 "
                       r"of 1 times, worst at t = 1\.1 s"):  # fmt: skip
        ref.output(1.1, [], [])
