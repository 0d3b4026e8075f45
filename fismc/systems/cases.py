"""The paper's five cases (conventions §5) as ready-to-simulate closed loops."""

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from .. import blocks
from ..blocks.declaration import horizon
from ..manipulator import Manipulator, paper_arm
from .closed_loop import closed_loop

__all__ = [
    "Case",
    "CaseSpec",
    "ControllerSpec",
    "CONTROLLERS",
    "COMPARED",
    "CASES",
    "case",
    "arm_case",
    "case_title",
    "controller_gains",
    "initial_state",
    "offset_start",
    "JOINT_ERROR_UNIT",
]


@dataclass(frozen=True)
class ControllerSpec:
    """A controller the cases can use.

    Attributes
    ----------
    name : str
        Short name, e.g. ``"fismc"``.
    title : str
        As reports show it, e.g. ``"FISMC"``.
    factory : callable
        ``factory(arm, **gains) -> control.NonlinearIOSystem`` with the
        controller's signals (`fismc.blocks.controller_io`).
    gains : dict
        Case number -> the factory's keyword arguments for that case.
    lyapunov : str, optional
        The Lyapunov function of its proof, a name `fismc.analysis.lyapunov`
        knows (``"fismc"``, ``"pid_smc"``), or None.

    Examples
    --------
    >>> spec = CONTROLLERS['pid_smc']
    >>> isinstance(spec, ControllerSpec), spec.title, spec.lyapunov
    (True, 'DO-PID-SMC', 'pid_smc')
    """

    name: str
    title: str
    factory: object
    gains: dict = field(default_factory=dict)
    lyapunov: str | None = None


@dataclass(frozen=True)
class CaseSpec:
    """One closed-loop scenario: a controller, a plant, a disturbance (conventions §5).

    Attributes
    ----------
    number : int
    controller : ControllerSpec
        Its gains for this case are ``controller.gains[number]``.
    disturbance : str, callable or None
        ``"A"``, ``"B"`` (with their windows), ``f(t) -> d_tau``, or None (none).
    delta : float
        Relative model uncertainty of the plant.
    observer : bool
        With the disturbance observer (else ``d_hat = 0``).
    horizon : float
        Default length of a run, s.

    Examples
    --------
    >>> spec = CaseSpec(7, CONTROLLERS['fismc'], 'B', 0.2, horizon=10.0)
    >>> spec.title
    'Case 7: FISMC with DO, delta = 0.2, disturbance set B'
    """

    number: int
    controller: ControllerSpec
    disturbance: object
    delta: float
    observer: bool = True
    horizon: float = 300.0

    @property
    def gains(self):
        return dict(self.controller.gains.get(self.number, {}))

    @property
    def title(self):
        return (
            f"Case {self.number}: {self.controller.title} "
            f"{'with' if self.observer else 'without'} DO, delta = {self.delta:g}, "
            + self._disturbance_text()
        )

    def _disturbance_text(self):
        if self.disturbance is None:
            return "no disturbance"
        name = self.disturbance if isinstance(self.disturbance, str) else "f(t)"
        return f"disturbance set {name}"


def _comparator_gains():
    """DO-PD and DO-PID-SMC share case 5's C1, C2; sigma = max_i(k_wi k_pi) of case 5."""
    fismc5 = blocks.TABLE2[5]
    shared = {"C1": fismc5["C1"], "C2": fismc5["C2"]}
    return shared, {**shared, "sigma": fismc5["Kw"] * fismc5["Kp"], "eps": fismc5["eps"]}


_PD_GAINS, _PID_SMC_GAINS = _comparator_gains()

#: The paper's controllers, with their Table 2 gains per case.
CONTROLLERS = {
    "fismc": ControllerSpec("fismc", "FISMC", blocks.fismc_block,
                            {n: dict(blocks.TABLE2[1 if n in (1, 2) else 5]) for n in (1, 2, 5)},
                            lyapunov="fismc"),
    "pd": ControllerSpec("pd", "DO-PD", blocks.pd_block, {3: _PD_GAINS}),
    "pid_smc": ControllerSpec("pid_smc", "DO-PID-SMC", blocks.pid_smc_block, {4: _PID_SMC_GAINS},
                              lyapunov="pid_smc"),
}  # fmt: skip

#: The case that runs each controller on the same plant (delta = 0.1) and disturbance
#: (set B): the comparison of the paper's Figs. 11-19.
COMPARED = {"fismc": 5, "pd": 3, "pid_smc": 4}

#: The paper's five cases (conventions §5).
CASES = {
    1: CaseSpec(1, CONTROLLERS["fismc"], "A", 0.0),
    2: CaseSpec(2, CONTROLLERS["fismc"], "A", 0.0, observer=False),
    3: CaseSpec(3, CONTROLLERS["pd"], "B", 0.1),
    4: CaseSpec(4, CONTROLLERS["pid_smc"], "B", 0.1),
    5: CaseSpec(5, CONTROLLERS["fismc"], "B", 0.1),
}


@dataclass(frozen=True)
class Case:
    """A closed loop with its initial state and horizon.

    Attributes
    ----------
    number : int
    system : control.InterconnectedSystem
    x0 : ndarray
        ``theta(0) = theta_d(0)``, ``dtheta(0) = 0`` (conventions §4), controller and
        observer states from their blocks.
    T : float
        Horizon, s.
    title : str
    spec : CaseSpec

    Examples
    --------
    >>> c = case(3, T=2.0)
    >>> isinstance(c, Case), c.T, c.x0.shape == (c.system.nstates,)
    (True, 2.0, True)
    """

    number: int
    system: object
    x0: np.ndarray
    T: float
    title: str
    spec: CaseSpec = None


def _spec(number):
    """The `CaseSpec` of a case number, or the spec itself."""
    if isinstance(number, CaseSpec):
        return number
    if isinstance(number, bool) or number not in CASES:
        raise ValueError(f"case number must be one of {sorted(CASES)}, got {number!r}")
    return CASES[number]


def controller_gains(number):
    """The controller arguments of case ``number`` (or a `CaseSpec`): Table 2 and conventions §5.

    Parameters
    ----------
    number : int or CaseSpec

    Returns
    -------
    dict

    Examples
    --------
    >>> controller_gains(4)
    {'C1': 4.0, 'C2': 4.0, 'sigma': 0.5, 'eps': 0.3}
    """
    return _spec(number).gains


def case(number, arm=None, T=None, path=None, reference=None):
    """The paper's case ``number`` (1-5) of conventions §5, or any `CaseSpec`.

    Parameters
    ----------
    number : int or CaseSpec
        1: FISMC + DO, set A; 2: FISMC without DO; 3: DO-PD; 4: DO-PID-SMC;
        5: FISMC + DO; cases 3-5 with delta = 0.1 and set B. A `CaseSpec`
        builds a scenario of your own, e.g. with a controller of your own.
    arm : Manipulator, optional
        The paper's arm by default.
    T : float, optional
        Horizon, s (the spec's, 300 s for the paper's cases).
    path : callable, optional
        ``path(t) -> PathPoint`` of the target; the arm's `start_path` by default
        (the paper's circle for the paper's arm).
    reference : control.NonlinearIOSystem, optional
        A `fismc.blocks.reference_block` of ``arm`` to use instead of a new one
        (``path`` is then ignored): cases that share one share its tabulated
        values.

    Returns
    -------
    Case

    Examples
    --------
    >>> c = case(5)
    >>> c.system.nstates, c.T, c.title
    (42, 300.0, 'Case 5: FISMC with DO, delta = 0.1, disturbance set B')
    """
    spec = _spec(number)
    T = spec.horizon if T is None else T
    if not (isinstance(T, (int, float, np.number)) and np.isfinite(T) and T > 0):
        raise ValueError(f"T must be a finite time > 0 in s, got {T!r}")
    arm = Manipulator(paper_arm()) if arm is None else arm
    if not isinstance(arm, Manipulator):
        raise TypeError(f"arm must be a Manipulator, got {type(arm).__name__}")
    if reference is None:
        reference = blocks.reference_block(arm, path=path, horizon=T)
    elif horizon(reference) < T:
        raise ValueError(
            f"the reference's horizon {horizon(reference):g} s is shorter than T = {T:g} s"
        )
    system = closed_loop(
        reference=reference,
        plant=blocks.plant_block(arm, delta=spec.delta),
        controller=spec.controller.factory(arm, **spec.gains),
        end_effector=blocks.end_effector_block(arm),
        disturbance=blocks.disturbance_block(spec.disturbance, arm.m),
        current=blocks.current_block(),
        observer=blocks.observer_block(arm.m) if spec.observer else None,
        name=f"case{spec.number}",
    )
    return Case(spec.number, system, initial_state(system), float(T), spec.title, spec)


def arm_case(number, arm, T=None):
    """Case ``number`` (or a `CaseSpec`) on ``arm``, whatever its number of joints: its
    controller, gains, observer, delta and horizon; the paper's disturbance set where the
    arm has the 6 joints it is written for, none otherwise.

    Parameters
    ----------
    number : int or CaseSpec
    arm : Manipulator
    T : float, optional

    Returns
    -------
    Case

    Examples
    --------
    >>> from fismc.manipulator import URDF_EXAMPLES, from_urdf
    >>> arm = from_urdf(URDF_EXAMPLES["seven_function_arm"], q_start=[0, 0.6, 0, 1.2, 0, 0.8, 0])
    >>> arm_case(5, arm, T=1.0).title
    'Case 5: FISMC with DO, delta = 0.1, no disturbance'
    """
    spec = _spec(number)
    if arm.m != 6 and isinstance(spec.disturbance, str):
        spec = dataclasses.replace(spec, disturbance=None)
    return case(spec, arm=arm, T=T)


def case_title(number):
    """A one-line description of case ``number`` (conventions §5).

    Parameters
    ----------
    number : int or CaseSpec

    Returns
    -------
    str

    Examples
    --------
    >>> case_title(2)
    'Case 2: FISMC without DO, delta = 0, disturbance set A'
    """
    return _spec(number).title


#: The unit of the studies' initial joint error, rad (``--initial-error 1`` of the Monte
#: Carlo study, scale 1 of the settling study).
JOINT_ERROR_UNIT = 0.05


def offset_start(c, offset):
    """``c.x0`` with the plant's joint angles moved by ``offset``.

    Parameters
    ----------
    c : Case
    offset : array_like, shape (m,)
        Joint-angle offsets, rad.

    Returns
    -------
    ndarray
        A new initial state.

    Examples
    --------
    >>> c = case(5, T=1.0)
    >>> x0 = offset_start(c, [0.1, 0, 0, 0, 0, -0.1])
    >>> rows = [i for i, lbl in enumerate(c.system.state_labels) if lbl.startswith("plant_")]
    >>> (x0 - c.x0)[rows][:6].round(3).tolist()
    [0.1, 0.0, 0.0, 0.0, 0.0, -0.1]
    """
    rows = [i for i, lbl in enumerate(c.system.state_labels) if lbl.startswith("plant_theta[")]
    x0 = np.array(c.x0, dtype=float)
    x0[rows] += np.asarray(offset, dtype=float)
    return x0


def initial_state(system, reference=None):
    """conventions §4: ``theta(0) = theta_d(0)``, ``dtheta(0) = 0``; other states from the blocks.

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
