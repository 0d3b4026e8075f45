"""Fixed-time settling: the bound of Lemma 1 and Theorem 1, and the settling times measured.

The bound
---------
Theorem 1 splits a FISMC run into three phases.

1. *The observer* (eq. 9) converges in a finite time ``T_1`` (Shtessel et al.
   2007). The paper gives no bound on ``T_1``, which depends on the initial
   estimation error; the bound below starts where ``e_1 = 0`` (the proof
   assumes it from ``T_1`` on).
2. *Reaching* (eq. 14): with ``e_1 = 0``, ``s' = -k_p [s^(2/3)] + w``,
   ``w' = -k_w [s^(1/3)]``. This field is homogeneous of degree -1 with
   weights (3, 2) for (s, w): ``(s, w, t) -> (l^3 s, l^2 w, l t)`` maps
   solutions to solutions. From ``w(0) = 0`` (eq. 10's ``w`` starts at 0) the
   time to ``s = w = 0`` is therefore exactly ``T_r(s_0) = tau_r |s_0|^(1/3)``,
   with ``tau_r`` the time from ``(1, 0)``. It grows without bound in ``s_0``:
   the reaching phase is finite-time, not fixed-time. Since eq. (4)'s integral
   starts at 0, ``s(0) = omega_e(0)`` whatever ``theta_e(0)``: an initial
   *position* error adds no reaching time.
3. *Sliding* (eq. 5): ``theta_e'' = -c_2([w^a_2] + [w^v_2]) - c_1([th^a_1] +
   [th^v_1])`` with ``a_1 = a_2/(2 - a_2)``, ``v_1 = v_2/(2 - v_2)`` is Lemma 1
   with n = 2 (its Hurwitz conditions hold for ``c_1, c_2 > 0``). It is
   homogeneous of degree ``a_2 - 1 < 0`` near the origin (weights ``2 - a_2``,
   1 for ``theta_e``, ``omega_e``) and of degree ``v_2 - 1 > 0`` at infinity
   (weights ``2 - v_2``, 1): trajectories come from infinity in a finite time
   and reach the origin in a finite time, so the settling time is bounded over
   all initial states (fixed time). Lemma 1 states the bound exists but not
   its value; `sliding_bound` computes ``T_s = sup T(theta_e, omega_e)``
   from the gains, integrating eq. (5) from the sphere at infinity and from
   the unit spheres in the homogeneous polar coordinates of each limit.

So ``T_max = max_i [tau_r,i |s_0,i|^(1/3) + T_s,i]`` bounds the time ``theta_e``
takes to reach 0 once the observer has converged, with ``sign`` in eq. (10);
with ``sat`` (eq. 15) the reaching bound holds until ``|s| < eps``, inside
which ``s`` decays only asymptotically.

The measurement
---------------
`settling` starts cases 5 (FISMC), 3 (DO-PD) and 4 (DO-PID-SMC) with joint
errors ``theta_e(0) = k E_0 (1, -1, 1, ...)`` (``E_0 = 0.05`` rad, the unit of
the Monte Carlo study's ``--initial-error``) and velocity errors
``omega_e(0) = k V_0 (1, -1, ...)`` (``V_0 = 0.1`` rad/s, so ``s(0) = omega_e(0)``
spans the decades of ``k``: the reaching phase is exercised) for scales ``k`` over four
decades, and measures when ``|s_i| < eps`` for good (against the reaching bound) and
when ``||p - p_d||`` stays below 1 cm (against ``T_max``). (The paper itself starts on
the reference, ``theta_e(0) = 0``, ``omega_e(0) = -theta_d'(0)``.)

Each run is timed in its two phases: *reaching* (until ``|s_i| < eps`` for good), against
its own bound ``tau_r |s_0|^(1/3)``, and *sliding* (from then until the band), against
Lemma 1's ``T_s``. How each phase's time, and the settling time, grow with ``k`` tells
the kind of convergence only where the runs reject the other kinds
(`fismc.analysis.growth`: a bounded law, a power and a log fitted to the times);
otherwise the verdict says the data are consistent with both, and why.
"""

import functools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from .._files import write_rows
from ..analysis.growth import growth
from ..analysis.metrics import settling_time, signal
from ..blocks import reference_block
from ..manipulator import Manipulator, paper_arm
from ..reproduction.colours import COLOURS
from ..systems import COMPARED, CONTROLLERS, JOINT_ERROR_UNIT, case, offset_start, simulate_batch
from ..systems.cluster import using

__all__ = [
    "VELOCITY_UNIT",
    "PHASES",
    "reaching_time",
    "sliding_bound",
    "settling_bound",
    "SettlingResult",
    "settling",
    "write_settling",
]

_STOP = 200.0  # integrate to log(rho) = -200: what remains is below e^-25 of the time

#: V_0 of the starts' velocity errors ``omega_e(0) = k V_0 (1, -1, ...)``, rad/s.
VELOCITY_UNIT = 0.1


def _polar(x, y, r1, r2):
    """``(log rho, phi)`` with ``x = rho^r1 cos phi``, ``y = rho^r2 sin phi``."""

    def h(log_rho):
        return (x * math.exp(-r1 * log_rho)) ** 2 + (y * math.exp(-r2 * log_rho)) ** 2 - 1.0

    lo, hi = -150.0, 150.0
    for _ in range(100):  # h decreases in l: bisection on the log of the radius
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if h(mid) > 0 else (lo, mid)
    rho = math.exp(lo)
    return lo, math.atan2(y / rho**r2, x / rho**r1)


def _time_in(field, start, r1, r2, degree, until):
    """Time along ``(x, y)' = field(x, y)`` from polar ``start`` until ``log rho = until``.

    The field is written in the homogeneous polar coordinates of weights
    ``(r1, r2)`` and run in the time ``ds = rho^degree dt``, in which a field
    homogeneous of ``degree`` moves at a rate independent of ``rho``: the
    integration stays well scaled from ``rho = e^200`` to ``e^-200``.
    """

    def rhs(_, z):
        log_rho, phi, _t = z
        rho, c, s = math.exp(log_rho), math.cos(phi), math.sin(phi)
        a, b = field(rho**r1 * c, rho**r2 * s)
        A, B = a / rho**r1, b / rho**r2
        det = r1 * c * c + r2 * s * s
        g = rho**-degree
        return [g * (A * c + B * s) / det, g * (r1 * c * B - r2 * s * A) / det, g]

    def reached(_, z):
        return z[0] - until

    reached.terminal = True
    sol = solve_ivp(rhs, (0.0, 1e6), [*start, 0.0], events=reached, rtol=1e-9, atol=1e-12,
                    method="LSODA")  # fmt: skip
    if sol.status != 1:
        raise RuntimeError(f"the settling-time integration did not converge: {sol.message}")
    log_rho, phi, t = sol.y[:, -1]
    rho = math.exp(log_rho)
    return float(t), (rho**r1 * math.cos(phi), rho**r2 * math.sin(phi))


def _sig(x, p):
    return math.copysign(abs(x) ** p, x)


@functools.lru_cache(maxsize=64)
def reaching_time(Kp, Kw, s0=1.0):
    """Time of eq. (14) from ``(s, w) = (s0, 0)`` to the origin, s.

    Exactly ``reaching_time(Kp, Kw) * |s0|^(1/3)`` by homogeneity (module docstring).

    Parameters
    ----------
    Kp, Kw : float
        One joint's gains of eq. (10), > 0.
    s0 : float

    Examples
    --------
    >>> t1, t8 = reaching_time(10.0, 0.05), reaching_time(10.0, 0.05, 8.0)
    >>> round(t8 / t1, 6)
    2.0
    """
    if not (Kp > 0 and Kw > 0):
        raise ValueError(f"Kp and Kw must be > 0, got Kp = {Kp!r}, Kw = {Kw!r}")
    if s0 == 0:
        return 0.0

    def field(s, w):
        return -Kp * _sig(s, 2 / 3) + w, -Kw * _sig(s, 1 / 3)

    return _time_in(field, _polar(s0, 0.0, 3.0, 2.0), 3.0, 2.0, -1.0, -_STOP)[0]


def _sliding_time(gains, theta, omega, at_infinity=False, phi=0.0):
    """Time of eq. (5) from ``(theta, omega)`` (or from the direction ``phi`` at infinity)."""
    C1, C2, a2, v2 = gains
    a1, v1 = a2 / (2 - a2), v2 / (2 - v2)

    def field(th, w):
        return w, -C2 * (_sig(w, a2) + _sig(w, v2)) - C1 * (_sig(th, a1) + _sig(th, v1))

    near, far = (2 - a2, 1.0, a2 - 1), (2 - v2, 1.0, v2 - 1)
    t = 0.0
    if at_infinity:
        t, (theta, omega) = _time_in(field, (_STOP, phi), *far, until=0.0)
    elif _polar(theta, omega, *far[:2])[0] > 0:
        t, (theta, omega) = _time_in(field, _polar(theta, omega, *far[:2]), *far, until=0.0)
    return t + _time_in(field, _polar(theta, omega, *near[:2]), *near, until=-_STOP)[0]


@functools.lru_cache(maxsize=64)
def sliding_bound(C1, C2, alpha2, varpi2, directions=8):
    """``T_s``: the supremum over all initial states of eq. (5)'s settling time, s.

    The settling time from a direction at infinity bounds the time from any
    state on that ray far enough out; the supremum is taken over ``directions``
    rays at infinity and as many states on the circles of radius 1 and 100. (For
    the Table 2 gains every ray from infinity takes the same time, to 1e-8 s: at
    infinity the flow collapses onto one trajectory.)

    Parameters
    ----------
    C1, C2 : float
        One joint's gains of eq. (4), > 0.
    alpha2, varpi2 : float
        Its exponents, ``0 < alpha2 < 1 < varpi2 < 2``.
    directions : int

    Returns
    -------
    float

    Examples
    --------
    As for ``theta'' + C2 theta' + C1 theta = 0``, doubling the roots' speed
    (C1 x 4, C2 x 2) settles sooner, while doubling both gains does not (a slow
    root); the bound holds from any state:

    >>> b = sliding_bound(4.0, 4.0, 7 / 8, 9 / 8)
    >>> bool(sliding_bound(16.0, 8.0, 7 / 8, 9 / 8) < b < sliding_bound(8.0, 8.0, 7 / 8, 9 / 8))
    True
    >>> bool(_sliding_time((4.0, 4.0, 7 / 8, 9 / 8), 1e3, -1e2) <= b)
    True
    """
    if not (C1 > 0 and C2 > 0):
        raise ValueError(f"C1 and C2 must be > 0, got C1 = {C1!r}, C2 = {C2!r}")
    if not (0 < alpha2 < 1 < varpi2 < 2):
        raise ValueError(f"need 0 < alpha2 < 1 < varpi2 < 2, got {alpha2!r}, {varpi2!r}")
    gains = (C1, C2, alpha2, varpi2)
    phis = np.linspace(0.0, np.pi, directions, endpoint=False)  # odd field: half the circle
    far = [_sliding_time(gains, 0, 0, True, p) for p in phis]
    finite = [_sliding_time(gains, r * np.cos(p), r * np.sin(p)) for r in (1.0, 100.0)
              for p in phis]  # fmt: skip
    return float(max(*far, *finite))


@dataclass(frozen=True)
class Bound:
    """``T_max`` of one start (module docstring): reaching, sliding and their sum, s."""

    reaching: float
    sliding: float
    total: float


def settling_bound(gains, s0):
    """``T_max = max_i [tau_r,i |s_0,i|^(1/3) + T_s,i]`` from a FISMC's gains (eqs. 4, 10).

    Parameters
    ----------
    gains : dict
        ``C1, C2, alpha2, varpi2, Kp, Kw``, scalars or one value per joint
        (``fismc_block`` params, Table 2).
    s0 : array_like
        ``s(0) = omega_e(0)``, one per joint.

    Returns
    -------
    Bound
        Of the joint with the largest sum.

    Examples
    --------
    >>> from fismc.blocks import TABLE2
    >>> b = settling_bound(TABLE2[5], [0.0, 0.01])
    >>> bool(b.total == b.reaching + b.sliding), bool(b.reaching > 0)
    (True, True)
    """
    s0 = np.atleast_1d(np.asarray(s0, float))
    names = ("C1", "C2", "alpha2", "varpi2", "Kp", "Kw")
    per_joint = {n: np.broadcast_to(np.asarray(gains[n], float), s0.shape) for n in names}
    best = None
    for i, s in enumerate(s0):
        g = {n: float(v[i]) for n, v in per_joint.items()}
        reach = reaching_time(g["Kp"], g["Kw"]) * float(abs(s)) ** (1 / 3)
        slide = sliding_bound(g["C1"], g["C2"], g["alpha2"], g["varpi2"])
        if best is None or reach + slide > best.total:
            best = Bound(reach, slide, reach + slide)
    return best


def _surface(response, controller, gains):
    """The sliding variable of a run: the controller's own ``s`` (eqs. 4, 18), or for
    DO-PD, which has none, eq. (18)'s ``s`` computed from the run with its C1, C2."""
    if controller != "pd":
        return signal(response, "s")
    from scipy.integrate import cumulative_trapezoid

    theta_e = signal(response, "theta") - signal(response, "theta_d")
    omega_e = signal(response, "dtheta") - signal(response, "dtheta_d")
    integral = cumulative_trapezoid(theta_e, np.asarray(response.time), axis=1, initial=0.0)
    C1, C2 = (np.asarray(gains[n], float).reshape(-1, 1) for n in ("C1", "C2"))
    return omega_e + C2 * theta_e + C1 * integral


COLUMNS = ("controller", "scale", "initial_error", "s0", "success", "layer_time",
           "reach_bound", "sliding_time", "slide_bound", "settle_time", "T_max",
           "peak_error")  # fmt: skip
#: The phases a run is timed in, each by its column of `COLUMNS`.
PHASES = {"reaching": "layer_time", "sliding": "sliding_time", "settling": "settle_time"}


@dataclass(frozen=True)
class SettlingResult:
    """The settling times measured against the scale of the initial error, and the bound.

    Attributes
    ----------
    rows : list of dict
        One per controller and scale (`COLUMNS`): ``initial_error`` in rad, ``s0`` the
        largest ``|s_i(0)| = |omega_e,i(0)|`` in rad/s, ``layer_time`` when
        ``|s_i| < eps_i`` for good (the reaching phase), ``settle_time`` when
        ``||p - p_d|| < band`` for good, ``sliding_time`` the one less the other (the
        sliding phase), s (NaN: never), ``peak_error`` in m, ``reach_bound``,
        ``slide_bound`` and ``T_max`` the FISMC's bounds from that start (NaN for the
        comparators).
    bound : Bound
        ``T_max`` of the FISMC's largest start.
    band : float
        m.
    horizon : float
        s.
    resolution : float
        The runs' output period, s: the step the times are read at.

    Examples
    --------
    >>> r = settling(scales=[1e-3, 1.0], horizon=8.0)
    >>> [row["controller"] for row in r.rows][::2], r.band
    (['fismc', 'pd', 'pid_smc'], 0.01)
    """

    rows: list
    bound: Bound
    band: float
    horizon: float
    resolution: float = 0.1

    def times(self, controller, column="settle_time"):
        """``column`` of ``controller``'s runs, by scale."""
        return np.array([r[column] for r in self.rows if r["controller"] == controller])

    def growths(self, controller):
        """``phase -> Growth`` (`PHASES`) of ``controller``'s times over the scales
        (`fismc.analysis.growth.growth`); the sliding time, a difference of two read
        times, is read to ``sqrt(2)`` times the resolution."""
        scales = [r["scale"] for r in self.rows if r["controller"] == controller]
        return {phase: growth(scales, self.times(controller, column),
                              self.resolution * (math.sqrt(2) if phase == "sliding" else 1))
                for phase, column in PHASES.items()}  # fmt: skip

    def verdict(self):
        """What the settling times show per phase, with the numbers, against the bounds,
        and the kinds of convergence the runs can tell apart."""
        fismc = [r for r in self.rows if r["controller"] == "fismc"]
        parts = []
        if fismc:
            layer, sliding, times = (self.times("fismc", c) for c in PHASES.values())
            reach = np.array([r["reach_bound"] for r in fismc])
            slide = fismc[0]["slide_bound"]
            t_max = np.array([r["T_max"] for r in fismc])
            s0 = np.array([r["s0"] for r in fismc])
            parts.append(
                f"Over starts of {min(r['scale'] for r in fismc):g} to "
                f"{max(r['scale'] for r in fismc):g} x ({JOINT_ERROR_UNIT:g} rad, "
                f"{VELOCITY_UNIT:g} rad/s), |s(0)| {s0.min():.2g}-{s0.max():.2g} rad/s, the "
                f"FISMC's reaching phase (to |s| < eps for good) takes "
                f"{_span(layer, self.horizon)} against its bound tau_r |s(0)|^(1/3) = "
                f"{reach.min():.2f}-{reach.max():.2f} s ("
                + ("within it at every start" if np.all(layer <= reach + 1e-9) else
                   f"past it at {int(np.sum(~(layer <= reach + 1e-9)))} of {layer.size} "
                   "starts: the bound holds once the observer has converged, which the "
                   "runs start without")
                + f"); its sliding phase (from then to ‖e‖ < {self.band * 100:g} cm for "
                f"good) takes {_span(sliding, self.horizon)} against Lemma 1's T_s = "
                f"{slide:.2f} s ("
                + ("below it at every start" if np.all(sliding <= slide) else "NOT always "
                   "below it")
                + f"); it settles in {_span(times, self.horizon)} against T_max "
                f"{t_max.min():.2f}-{t_max.max():.2f} s ("
                + ("below it at every start" if np.all(times <= t_max) else "NOT always "
                   "below it")
                + ").")  # fmt: skip
        for name in dict.fromkeys(r["controller"] for r in self.rows):
            phases = "; ".join(f"{phase}: {_KINDS[g.kind]} ({g.reason})"
                               for phase, g in self.growths(name).items())  # fmt: skip
            parts.append(f"{_title(name)}, how the time grows with the start: {phases}.")
        parts.append(
            "What these runs cannot show: a bound over every start (four decades are not "
            "all of them), nor a law that none of the candidates has the form of; and the "
            "band is reached, not zero: inside sat's boundary layer (eq. 15) the last "
            "approach is asymptotic for every controller here."
        )
        return " ".join(parts)


_KINDS = {
    "fixed-time": "bounded, only a bounded law fits (fixed-time as far as the data go)",
    "finite-time": "a power of the start with no sign of levelling off, only the power "
                   "law fits (finite-time as far as the data go: a bound beyond the largest "
                   "start is not excluded)",
    "asymptotic": "the log of the start, only the log law fits (asymptotic)",
    "unbounded": "unbounded, the power and the log law fit and no bounded one",
    "consistent with both": "consistent with both a bounded and an unbounded law: the "
                            "runs do not tell fixed-time from finite-time",
    "undetermined": "undetermined, too few starts rise above the floor the start itself "
                    "sets",
    "none": "none, some run does not settle (or never enters the layer) within the run",
}  # fmt: skip


def _title(name):
    return CONTROLLERS[name].title if name in CONTROLLERS else name


def _bound(value):
    """A bound, s, or "-" for a controller that has none."""
    return "-" if math.isnan(value) else f"{value:.2f}"


def _time(value):
    return "never" if math.isnan(value) else f"{value:.2f}"


def _span(times, horizon):
    """``"a-b s (+c s)"``, or where a run never settles, says so."""
    if np.isnan(times).all():
        return f"not within the {horizon:g}-s run at any scale"
    if np.isnan(times).any():
        return f"from {np.nanmin(times):.2f} s to not within the {horizon:g}-s run"
    return f"{times.min():.2f}-{times.max():.2f} s (+{times.max() - times.min():.2f} s)"


def _starts(c, scales, reference):
    """The starts of `settling`: ``theta_e(0) = k E_0 p``, ``omega_e(0) = k V_0 p``
    (``p = (1, -1, ...)``), and ``s(0) = omega_e(0)`` of each."""
    m = next(sub for sub in c.system.syslist if sub.name == "plant").nstates // 2
    pattern = np.resize([1.0, -1.0], m)
    start = dict(zip(reference.output_labels, reference.output(0.0, [], []), strict=True))
    dtheta_d = np.array([start[f"dtheta_d[{i}]"] for i in range(m)])
    rows = [i for i, lbl in enumerate(c.system.state_labels) if lbl.startswith("plant_dtheta[")]
    starts, s0 = [], []
    for k in scales:
        x0 = offset_start(c, k * JOINT_ERROR_UNIT * pattern)
        x0[rows] = dtheta_d + k * VELOCITY_UNIT * pattern
        starts.append(x0)
        s0.append(k * VELOCITY_UNIT * pattern)
    return starts, s0


def _runs(spec, scales, horizon, reference, scheduler):
    c = case(spec, T=horizon, reference=reference)
    starts, s0 = _starts(c, scales, reference)
    return c, s0, simulate_batch(c, params=[{}] * len(scales), x0=starts, scheduler=scheduler)


def settling(scales=None, horizon=60.0, band=0.01, progress=None, controllers=None,
             scheduler="local", address=None):  # fmt: skip
    """Settling times of FISMC, DO-PD and DO-PID-SMC against the initial error, and T_max.

    Parameters
    ----------
    scales : sequence of float, optional
        ``k`` of ``theta_e(0) = k E_0 (1, -1, ...)``, ``omega_e(0) = k V_0 (1, -1, ...)``
        (module docstring); by default 9 values from 1e-3 to 10, two per decade.
    horizon : float
        Of each run, s.
    band : float
        The end-effector error that counts as settled, m.
    progress : callable, optional
        ``progress(done, total)`` after each controller.
    controllers : dict, optional
        ``name -> case`` (a number or a `fismc.systems.CaseSpec`) of the controllers to
        start; by default the FISMC's, DO-PD's and DO-PID-SMC's cases (5, 3, 4).
    scheduler : {"local", "dask"}
        This process, or Dask workers (`fismc.systems.cluster`): the same numbers.
    address : str, optional
        A Dask scheduler (``tcp://HOST:PORT``); a ``LocalCluster`` is started without one.

    Returns
    -------
    SettlingResult

    Examples
    --------
    >>> r = settling(scales=[1e-3, 1.0], horizon=8.0)
    >>> bool(np.all(r.times("fismc") <= r.bound.total)), len(r.rows)
    (True, 6)
    """
    scales = np.logspace(-3, 1, 9) if scales is None else np.asarray(scales, float)
    if scales.ndim != 1 or not scales.size or not np.all(np.isfinite(scales) & (scales >= 0)):
        raise ValueError(f"scales must be finite values >= 0, got {scales!r}")
    if not (math.isfinite(band) and band > 0):
        raise ValueError(f"band must be > 0 in m, got {band!r}")
    controllers = dict(COMPARED if controllers is None else controllers)
    reference = reference_block(Manipulator(paper_arm()), horizon=horizon)
    rows, bound = [], None
    with using(scheduler, address):  # one Dask client for the three batches
        for done, (name, spec) in enumerate(controllers.items(), 1):
            c, s0, responses = _runs(spec, scales, horizon, reference, scheduler)
            gains = c.spec.gains
            fismc = c.spec.controller.name == "fismc"
            # DO-PD has no boundary layer of its own: its s is measured against PID-SMC's
            eps = np.asarray(gains.get("eps", CONTROLLERS["pid_smc"].gains[4]["eps"]), float)
            eps = eps.reshape(-1, 1)
            for k, start, r in zip(scales, s0, responses, strict=True):
                time = np.asarray(r.time)
                e = np.linalg.norm(signal(r, "p") - signal(r, "p_d"), axis=0)
                s = np.abs(_surface(r, c.spec.controller.name, gains)) / eps
                own = settling_bound(gains, start) if fismc else None
                if own is not None and (bound is None or own.total > bound.total):
                    bound = own
                nan = float("nan")
                layer, settle = settling_time(time, s.max(axis=0), 1.0), settling_time(
                    time, e, band)  # fmt: skip
                rows.append({"controller": name, "scale": float(k),
                             "initial_error": float(k * JOINT_ERROR_UNIT),
                             "s0": float(np.abs(start).max()), "success": bool(r.success),
                             "layer_time": layer,
                             "reach_bound": own.reaching if own else nan,
                             "sliding_time": nan if math.isnan(layer + settle)
                             else max(settle - layer, 0.0),
                             "slide_bound": own.sliding if own else nan,
                             "settle_time": settle,
                             "T_max": own.total if own else nan,
                             "peak_error": float(e.max())})  # fmt: skip
                resolution = float(time[1] - time[0])
            if progress is not None:
                progress(done, len(controllers))
    return SettlingResult(rows, bound, float(band), float(horizon), resolution)


def write_settling(result, out_dir):
    """``results.csv``, ``settling.png`` and ``summary.md`` into ``out_dir``.

    Parameters
    ----------
    result : SettlingResult
    out_dir : str or Path

    Returns
    -------
    list of Path

    Examples
    --------
    >>> import tempfile
    >>> r = settling(scales=[1e-3, 1.0], horizon=8.0)
    >>> [p.name for p in write_settling(r, tempfile.mkdtemp())]
    ['results.csv', 'settling.png', 'summary.md']
    """
    from matplotlib.figure import Figure

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_rows(out / "results.csv", COLUMNS, result.rows)
    fig = Figure(figsize=(11, 4.2))
    axes = fig.subplots(1, 2, sharex=True)
    for ax, column, label in ((axes[0], "settle_time", f"‖p - p_d‖ < {result.band * 100:g} cm"),
                              (axes[1], "layer_time", "|s| < eps (boundary layer)")):  # fmt: skip
        for name in dict.fromkeys(r["controller"] for r in result.rows):
            scales = [r["scale"] for r in result.rows if r["controller"] == name]
            ax.plot(scales, result.times(name, column), "o-", label=_title(name),
                    color=COLOURS.get(COMPARED.get(name)))  # fmt: skip
        ax.set_xscale("log")
        ax.set_xlabel(f"scale k of the start (k x {JOINT_ERROR_UNIT:g} rad, "
                      f"k x {VELOCITY_UNIT:g} rad/s)")  # fmt: skip
        ax.set_ylabel("time, s")
        ax.set_title(f"time after which {label}")
        ax.grid(alpha=0.3)
    bounds = [(r["scale"], r["T_max"], r["reach_bound"]) for r in result.rows
              if not math.isnan(r["T_max"])]  # fmt: skip
    if bounds:
        k, t_max, reach = zip(*bounds, strict=True)
        axes[0].plot(k, t_max, "--", color="tab:red", label="FISMC T_max")
        axes[1].plot(k, reach, "--", color="tab:red", label="FISMC reaching bound")
    for ax in axes:
        ax.legend()
    fig.tight_layout()
    fig.savefig(out / "settling.png", dpi=110)
    lines = ["# Fixed-time settling", ""]
    b = result.bound
    if b is not None:
        lines += [f"Bound (Lemma 1, Theorem 1; computed from the FISMC's Table 2 gains): "
                  f"reaching (eq. 14) tau_r |s(0)|^(1/3), {b.reaching:.3f} s at the largest "
                  f"start; sliding (eq. 5, sup over all initial states) {b.sliding:.3f} s; "
                  f"T_max = {b.total:.3f} s there, once the observer has converged.",
                  ""]  # fmt: skip
    lines += ["| controller | scale | theta_e(0), rad | \\|s(0)\\|, rad/s | reaching: "
              "\\|s\\| < eps after, s | reaching bound, s | sliding, s | sliding bound, s | "
              f"‖e‖ < {result.band * 100:g} cm after, s | T_max, s | peak ‖e‖, m |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in result.rows:
        lines.append(f"| {_title(r['controller'])} | {r['scale']:.3g} | "
                     f"{r['initial_error']:.3g} | {r['s0']:.3g} | {_time(r['layer_time'])} | "
                     f"{_bound(r['reach_bound'])} | {_time(r['sliding_time'])} | "
                     f"{_bound(r['slide_bound'])} | {_time(r['settle_time'])} | "
                     f"{_bound(r['T_max'])} | {r['peak_error']:.3g} |")  # fmt: skip
    lines += ["", "DO-PD has no sliding surface: its column is eq. (18)'s s evaluated on its run, "
              "which nothing drives to 0 (never: not for good within the run). The bounds are "
              "the FISMC's; the comparators have none (-).", "",
              result.verdict(), "",
              "![settling times](settling.png)", ""]  # fmt: skip
    (out / "summary.md").write_text("\n".join(lines))
    return [out / "results.csv", out / "settling.png", out / "summary.md"]
