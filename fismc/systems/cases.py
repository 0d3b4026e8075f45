"""The paper's five cases (SPEC §5) as ready-to-simulate closed loops."""

from dataclasses import dataclass

import numpy as np

from .. import blocks
from ..manipulator import Manipulator, paper_arm
from .closed_loop import closed_loop

__all__ = ["Case", "case", "case_title", "controller_gains", "initial_state", "CASES"]

#: case -> (controller, with observer, delta, disturbance set) of SPEC §5.
CASES = {
    1: ("fismc", True, 0.0, "A"),
    2: ("fismc", False, 0.0, "A"),
    3: ("pd", True, 0.1, "B"),
    4: ("pid_smc", True, 0.1, "B"),
    5: ("fismc", True, 0.1, "B"),
}

CONTROLLER_NAMES = {
    "fismc": "FISMC",
    "pd": "DO-PD",
    "pid_smc": "DO-PID-SMC",
}


@dataclass(frozen=True)
class Case:
    """A closed loop with its initial state and horizon.

    Attributes
    ----------
    number : int
    system : control.InterconnectedSystem
    x0 : ndarray
        ``theta(0) = theta_d(0)``, ``dtheta(0) = 0`` (SPEC §4), controller and
        observer states from their blocks.
    T : float
        Horizon, s.
    title : str
    """

    number: int
    system: object
    x0: np.ndarray
    T: float
    title: str


def controller_gains(number):
    """The controller arguments of case ``number``: Table 2 and SPEC §5.

    Cases 1-2 take Table 2's "Case 1" column and case 5 its "Case 5" column;
    DO-PD and DO-PID-SMC share case 5's C1, C2, and DO-PID-SMC has
    ``sigma = max_i(k_wi k_pi)`` of case 5 (SPEC §2).
    """
    kind = CASES[number][0]
    if kind == "fismc":
        return dict(blocks.TABLE2[1 if number in (1, 2) else 5])
    fismc5 = blocks.TABLE2[5]
    shared = {"C1": fismc5["C1"], "C2": fismc5["C2"]}
    if kind == "pd":
        return shared
    return {**shared, "sigma": fismc5["Kw"] * fismc5["Kp"], "eps": fismc5["eps"]}


_FACTORIES = {"fismc": blocks.fismc_block, "pd": blocks.pd_block,
              "pid_smc": blocks.pid_smc_block}  # fmt: skip


def case(number, arm=None, T=300.0):
    """The paper's case ``number`` (1-5) of SPEC §5.

    Parameters
    ----------
    number : int
        1: FISMC + DO, set A; 2: FISMC without DO; 3: DO-PD; 4: DO-PID-SMC;
        5: FISMC + DO; cases 3-5 with delta = 0.1 and set B.
    arm : Manipulator, optional
        The paper's arm by default.
    T : float
        Horizon, s (300 s in the paper).

    Returns
    -------
    Case

    Examples
    --------
    >>> c = case(5)
    >>> c.system.nstates, c.T, c.title
    (42, 300.0, 'Case 5: FISMC with DO, delta = 0.1, disturbance set B')
    """
    if isinstance(number, bool) or number not in CASES:
        raise ValueError(f"case number must be one of {sorted(CASES)}, got {number!r}")
    if not (isinstance(T, (int, float, np.number)) and np.isfinite(T) and T > 0):
        raise ValueError(f"T must be a finite time > 0 in s, got {T!r}")
    kind, with_observer, delta, dist = CASES[number]
    arm = Manipulator(paper_arm()) if arm is None else arm
    if not isinstance(arm, Manipulator):
        raise TypeError(f"arm must be a Manipulator, got {type(arm).__name__}")
    reference = blocks.reference_block(arm, horizon=T)
    observer = blocks.observer_block(arm.m) if with_observer else None
    system = closed_loop(
        reference=reference,
        plant=blocks.plant_block(arm, delta=delta),
        controller=_FACTORIES[kind](arm, **controller_gains(number)),
        end_effector=blocks.end_effector_block(arm),
        disturbance=blocks.disturbance_block(dist, arm.m),
        current=blocks.current_block(),
        observer=observer,
        name=f"case{number}",
    )
    return Case(number, system, initial_state(system), float(T), case_title(number))


def case_title(number):
    """A one-line description of case ``number`` (SPEC §5)."""
    kind, with_observer, delta, dist = CASES[number]
    return (
        f"Case {number}: {CONTROLLER_NAMES[kind]} {'with' if with_observer else 'without'} DO, "
        f"delta = {delta:g}, disturbance set {dist}"
    )


def initial_state(system, reference=None):
    """SPEC §4: ``theta(0) = theta_d(0)``, ``dtheta(0) = 0``; other states from the blocks.

    Parameters
    ----------
    system : control.InterconnectedSystem
        A loop of `closed_loop`, with blocks named ``"plant"``, ``"observer"``
        and ``"reference"``.
    reference : control.NonlinearIOSystem, optional
        Its reference block; by default the block named ``"reference"`` inside it.

    Examples
    --------
    >>> c = case(1, T=1.0)
    >>> bool((initial_state(c.system) == c.x0).all())
    True
    """
    if reference is None:
        found = [sub for sub in system.syslist if sub.name == "reference"]
        if not found:
            names = [sub.name for sub in system.syslist]
            raise ValueError(f"the system has no block named 'reference'; it has {names}")
        reference = found[0]
    theta_d0 = reference.output(0.0, [], [])
    parts = []
    for sub in system.syslist:
        start = np.zeros(sub.nstates)
        if sub.name == "plant":
            m = sub.nstates // 2
            start[:m] = theta_d0[:m]
        elif sub.name == "observer" and "z_init" in sub.params:
            start = blocks.observer_initial_state(sub)
        parts.append(start)
    return np.concatenate(parts)
