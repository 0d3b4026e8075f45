"""Tracking metrics: the paper's eq. (19) and what a control engineer also asks for.

Eq. (19) with conventions §2: over the N = 3000 samples t = 0, 0.1, ..., 299.9 s,

::

    E_h = √(‖e_h‖² / N),  h = x, y, z
    E_t = √(E_x² + E_y² + E_z²)
    E_d = √(Σ_k ‖ẑ₁(k) − d(k)‖² / N)

with ``e = p - p_d`` and ``d`` the lumped disturbance the plant feels (rad/s²).
"""

from dataclasses import asdict, dataclass

import numpy as np

__all__ = [
    "signal",
    "Table3Row",
    "ControlMetrics",
    "table3_metrics",
    "control_metrics",
    "sample_indices",
    "settling_time",
    "TABLE3_PERIOD",
]


#: The sample period of eq. (19)'s sums (the paper's 3000 samples over 300 s), s.
TABLE3_PERIOD = 0.1


def signal(response, name):
    """Rows of ``response.outputs`` labelled ``name[0], name[1], ...``, shape (n, N).

    Parameters
    ----------
    response : control.TimeResponseData
    name : str
        A signal's base name, e.g. ``"p"``.

    Returns
    -------
    ndarray
        A plain array, without the labels of the other outputs.

    Raises
    ------
    ValueError
        If the response has no such output.

    Examples
    --------
    >>> import control as ct
    >>> y = [[1, 2], [3, 4]]
    >>> r = ct.TimeResponseData([0.0, 1.0], y, output_labels=['p[0]', 'p[1]'], issiso=False)
    >>> signal(r, 'p').tolist()
    [[1, 2], [3, 4]]
    """
    rows = [i for i, lbl in enumerate(response.output_labels) if lbl.partition("[")[0] == name]
    if not rows:
        raise ValueError(f"the response has no output {name!r}")
    # a plain array: python-control's NamedSignal keeps every output's label on a slice,
    # so the rows of tau would answer to 'd_tau[0]' with tau[0]'s values
    return np.asarray(response.outputs)[rows]


def sample_indices(time, n=3000, period=TABLE3_PERIOD):
    """Indices of the samples ``t = 0, period, ..., (n - 1) period`` in ``time``.

    Parameters
    ----------
    time : ndarray
        A response's sample times, s.
    n : int
        Number of samples wanted.
    period : float
        Their spacing, s.

    Returns
    -------
    ndarray of int

    Raises
    ------
    ValueError
        If the response does not reach or does not hold one of those times.

    Examples
    --------
    >>> sample_indices(np.arange(0.0, 1.01, 0.05), n=3)
    array([0, 2, 4])
    """
    targets = np.arange(n) * period
    if time[-1] < targets[-1] - 1e-9:
        raise ValueError(f"the response ends at t = {time[-1]:g} s, before {targets[-1]:g} s")
    idx = np.searchsorted(time, targets - 1e-9)  # <= time.size - 1: the response reaches them
    off = np.abs(time[idx] - targets)
    if off.max() > 1e-6:
        k = int(np.argmax(off))
        raise ValueError(f"the response has no sample at t = {targets[k]:g} s")
    return idx


@dataclass(frozen=True)
class Table3Row:
    """One row of the paper's Table 3 (eq. 19): metres, and rad/s² for ``E_d``.

    Parameters
    ----------
    E_x, E_y, E_z, E_t : float
        Averaged position errors along x, y, z and in total, m.
    E_d : float or None
        Averaged disturbance-estimation error, rad/s² (None without an observer).

    Examples
    --------
    >>> row = Table3Row(0.001, 0.002, 0.002, 0.003, None)
    >>> row.as_dict()['E_t'], row.E_d is None
    (0.003, True)
    """

    E_x: float
    E_y: float
    E_z: float
    E_t: float
    E_d: float | None

    def as_dict(self):
        return asdict(self)


def table3_metrics(response, n=None, period=TABLE3_PERIOD, observer=None):
    """Eq. (19) from a closed-loop response.

    Parameters
    ----------
    response : control.TimeResponseData
        With outputs ``p``, ``p_d`` and, for ``E_d``, ``d_hat`` and ``d``.
    n, period : int, float
        Number of samples and their spacing (paper: 3000 at 0.1 s); by default
        every sample before the end of the response, ``t = 0, ..., T - period``
        (3000 for the paper's 300 s).
    observer : bool, optional
        Whether the loop has a disturbance observer; ``E_d`` is None without
        one (the paper's case 2). By default: whether ``z0`` is an output.

    Returns
    -------
    Table3Row

    Examples
    --------
    A constant error of (3, 4, 0) mm and a constant estimation error of 0.02:

    >>> import control as ct, numpy as np
    >>> t = np.arange(3001) * 0.1
    >>> y = np.zeros((3 + 3 + 6 + 6 + 6, t.size))
    >>> y[0], y[1] = 0.003, 0.004
    >>> y[12] = 0.02  # d_hat[0]
    >>> labels = ([f"p[{i}]" for i in range(3)] + [f"p_d[{i}]" for i in range(3)]
    ...           + [f"d_hat[{i}]" for i in range(6)] + [f"d[{i}]" for i in range(6)]
    ...           + [f"z0[{i}]" for i in range(6)])
    >>> row = table3_metrics(ct.TimeResponseData(t, y, output_labels=labels, issiso=False))
    >>> round(row.E_x, 6), round(row.E_t, 6), round(row.E_d, 6)
    (0.003, 0.005, 0.02)
    """
    time = np.asarray(response.time)
    if n is None:
        n = int(np.floor((time[-1] - time[0]) / period + 1e-9)) if time.size else 0
    if n < 1:
        span = f"{time[-1] - time[0]:g} s" if time.size else "no samples"
        raise ValueError(
            f"the response is too short for eq. (19): it spans {span}; at least one sample "
            f"period ({period:g} s) is needed"
        )
    idx = sample_indices(time, n, period)
    for name in ("p", "p_d", "d_hat", "d"):
        if name in ("d_hat", "d") and observer is False:
            continue
        _finite_samples(response, name, idx)
    e = (signal(response, "p") - signal(response, "p_d"))[:, idx]
    E = np.sqrt(np.sum(e**2, axis=1) / n)
    if observer is None:
        observer = any(lbl.startswith("z0[") for lbl in response.output_labels)
    E_d = None
    if observer:
        err = (signal(response, "d_hat") - signal(response, "d"))[:, idx]
        E_d = float(np.sqrt(np.sum(err**2) / n))
    return Table3Row(float(E[0]), float(E[1]), float(E[2]), float(np.sqrt(np.sum(E**2))), E_d)


def _finite_samples(response, name, idx):
    """`ValueError` naming the first non-finite sample of signal ``name``, if it has one."""
    rows = [i for i, lbl in enumerate(response.output_labels) if lbl.partition("[")[0] == name]
    if not rows:
        return  # missing signals are reported where they are read
    values = response.outputs[rows][:, idx]
    bad = ~np.isfinite(values)
    if bad.any():
        r, k = np.argwhere(bad)[0]
        raise ValueError(
            f"{response.output_labels[rows[r]]} is {values[r, k]} at t = "
            f"{response.time[idx[k]]:g} s: eq. (19) needs finite signals"
        )


def settling_time(time, values, band):
    """The first time after which ``values < band`` for good.

    Parameters
    ----------
    time : ndarray
        Sample times, s.
    values : ndarray
        One value per sample.
    band : float

    Returns
    -------
    float
        ``time[0]`` if every value is inside, NaN if the last one is not.

    Examples
    --------
    >>> t = np.arange(6.0)
    >>> settling_time(t, np.array([5, 3, 0.5, 2, 0.1, 0.1]), 1.0)
    4.0
    >>> settling_time(t, np.zeros(6), 1.0), settling_time(t, np.ones(6), 1.0)
    (0.0, nan)
    """
    outside = np.flatnonzero(np.asarray(values) >= band)
    if outside.size == 0:
        return float(time[0])
    if outside[-1] == len(time) - 1:
        return float("nan")
    return float(time[outside[-1] + 1])


@dataclass(frozen=True)
class ControlMetrics:
    """Engineering figures of a run (SI units).

    Attributes
    ----------
    peak_error : float
        Largest end-effector position error norm, m.
    peak_error_time : float
        When it occurred, s.
    settling_time : float
        First time after which the error norm stays below ``band``, s (NaN if never).
    band : float
        The settling band, m.
    torque_rms, torque_peak : ndarray, shape (m,)
        RMS and largest absolute torque of each joint, N m.
    chattering : ndarray, shape (m,)
        Total variation of each torque per second, N m/s: large values mean
        the torque switches fast (chattering).
    labels : tuple of str
        The torque signal of each entry of those arrays (``tau[0]``, ...); indexing
        by one gives its three figures.

    Examples
    --------
    >>> from fismc.systems import case, simulate
    >>> m = control_metrics(simulate(case(5, T=2.0)))
    >>> isinstance(m, ControlMetrics), m.torque_rms.shape, m.labels[0]
    (True, (6,), 'tau[0]')
    >>> sorted(m["tau[1]"])
    ['chattering', 'peak', 'rms']
    """

    peak_error: float
    peak_error_time: float
    settling_time: float
    band: float
    torque_rms: np.ndarray
    torque_peak: np.ndarray
    chattering: np.ndarray
    labels: tuple

    def __getitem__(self, label):
        """``{"rms", "peak", "chattering"}`` of the torque signal ``label``."""
        if label not in self.labels:
            raise KeyError(f"{label!r} is not a torque signal of these metrics: "
                           f"{', '.join(self.labels)}")  # fmt: skip
        i = self.labels.index(label)
        return {"rms": float(self.torque_rms[i]), "peak": float(self.torque_peak[i]),
                "chattering": float(self.chattering[i])}  # fmt: skip


def control_metrics(response, band=0.01):
    """Peak and settling of the position error, torque RMS, peak and chattering.

    Parameters
    ----------
    response : control.TimeResponseData
        With outputs ``p``, ``p_d`` and ``tau``.
    band : float
        Settling band on the position error norm, m (default 1 cm).

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> t = np.linspace(0, 10, 101)
    >>> err = 0.05 * np.exp(-t)
    >>> tau = np.sign(np.sin(np.pi * t))  # 0 -> 1, then 9 jumps of 2 in 10 s
    >>> y = np.vstack([err, 0 * t, 0 * t, 0 * t, 0 * t, 0 * t, tau])
    >>> labels = ["p[0]", "p[1]", "p[2]", "p_d[0]", "p_d[1]", "p_d[2]", "tau[0]"]
    >>> cm = control_metrics(ct.TimeResponseData(t, y, output_labels=labels, issiso=False))
    >>> round(cm.peak_error, 3), round(cm.settling_time, 1), cm.chattering.round(1)
    (0.05, 1.7, array([1.9]))
    """
    t = np.asarray(response.time)
    if t.size < 2:
        raise ValueError(f"control_metrics needs a response of at least 2 samples, got {t.size}")
    err = np.linalg.norm(signal(response, "p") - signal(response, "p_d"), axis=0)
    k = int(np.argmax(err))
    settling = settling_time(t, err, band)
    tau = signal(response, "tau")
    duration = t[-1] - t[0]
    return ControlMetrics(
        peak_error=float(err[k]),
        peak_error_time=float(t[k]),
        settling_time=settling,
        band=band,
        torque_rms=np.sqrt(np.mean(tau**2, axis=1)),
        torque_peak=np.abs(tau).max(axis=1),
        chattering=np.abs(np.diff(tau, axis=1)).sum(axis=1) / duration,
        labels=tuple(lbl for lbl in response.output_labels if lbl.partition("[")[0] == "tau"),
    )
