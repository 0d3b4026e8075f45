"""Measures of a closed-loop response that the paper's claims are judged by (Sec. 4).

Phases of a run ("finally", "at the beginning", after a jump of the disturbance), the
position error's peak, convergence time and chattering, the torques' rate of change, and
the disturbance estimation error over a part of a run. Each is one function of a
``TimeResponseData``; `fismc.reproduction.claims` holds the verdicts.
"""

import numpy as np

from ..blocks.disturbance import jump_times
from ..systems import CASES
from .metrics import signal

__all__ = [
    "final_phase",
    "start_phase",
    "window",
    "jump_windows",
    "steady_mask",
    "peak_error",
    "high_pass_rms",
    "convergence_times",
    "chatter",
    "torque_rate",
    "position_error",
    "estimation_error",
    "BAND",
    "FINAL_PHASE",
    "START_PHASE",
    "SETTLED",
    "AFTER_JUMP",
]

#: The paper's band on the steady-state position error, "about [-0.01, +0.01] m".
BAND = 0.01
#: "finally", "in the final phase": the last 100 s of a run (t in [200, 300] s of 300 s).
FINAL_PHASE = 100.0
#: "at the beginning": the first 50 s of a run (set A first switches on at 50 s).
START_PHASE = 50.0
#: Our stricter band (not the paper's): every sample from 20 s on ...
SETTLED = 20.0
#: ... except the 10 s after each jump of d_tau ("at t=50s and t=150s", Figs. 7-10).
AFTER_JUMP = 10.0


def final_phase(time):
    """Samples in the final phase: the last `FINAL_PHASE` seconds of the run.

    Parameters
    ----------
    time : ndarray
        Sample times, s.

    Returns
    -------
    ndarray of bool

    Examples
    --------
    >>> t = np.arange(0.0, 300.01, 0.1)
    >>> int(final_phase(t).sum())  # the last 100 s
    1001
    """
    return time >= time[-1] - FINAL_PHASE - 1e-9


def start_phase(time):
    """Samples at the beginning: the first `START_PHASE` seconds of the run.

    Parameters
    ----------
    time : ndarray
        Sample times, s.

    Returns
    -------
    ndarray of bool

    Examples
    --------
    >>> t = np.arange(0.0, 300.01, 0.1)
    >>> int(start_phase(t).sum())  # the first 50 s
    500
    """
    return time < time[0] + START_PHASE - 1e-9


def window(time, start, stop):
    """Samples with ``start <= t <= stop``.

    Parameters
    ----------
    time : ndarray
        Sample times, s.
    start, stop : float
        The window, s.

    Returns
    -------
    ndarray of bool

    Examples
    --------
    >>> window(np.array([0.0, 1.0, 2.0, 3.0]), 1.0, 2.0)
    array([False,  True,  True, False])
    """
    return (time >= start - 1e-9) & (time <= stop + 1e-9)


def _error(response):
    return signal(response, "p") - signal(response, "p_d")


def peak_error(response, mask):
    """Largest ``|p_h - p_d,h|`` over the three axes and the samples in ``mask``, m.

    Parameters
    ----------
    response : control.TimeResponseData
        With outputs ``p`` and ``p_d``.
    mask : ndarray of bool
        The samples that count.

    Returns
    -------
    float

    Examples
    --------
    >>> import control as ct
    >>> t = np.arange(0, 1.01, 0.5)
    >>> y = np.zeros((6, 3))
    >>> y[0] = [1.0, 1.2, 1.0]
    >>> y[3] = 1.0
    >>> labels = [f'p[{i}]' for i in range(3)] + [f'p_d[{i}]' for i in range(3)]
    >>> r = ct.TimeResponseData(t, y, output_labels=labels, issiso=False)
    >>> round(peak_error(r, t >= 0), 6)
    0.2
    """
    return float(np.abs(_error(response)[:, mask]).max())


def convergence_times(response, band=BAND):
    """Per axis, the time from which ``|e_h| < band`` holds to the end of `start_phase`, s.

    ``inf`` for an axis that is not inside the band at the end of the start phase.

    Parameters
    ----------
    response : control.TimeResponseData
        With outputs ``p`` and ``p_d``.
    band : float
        Half-width of the band, m.

    Returns
    -------
    ndarray, shape (3,)

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> t = np.arange(601) * 0.1
    >>> e = np.vstack([0.02 * np.exp(-t), 0.02 * (t < 7.25), 0.02 + 0 * t])
    >>> y = np.vstack([e, 0 * e])
    >>> labels = [f"p[{i}]" for i in range(3)] + [f"p_d[{i}]" for i in range(3)]
    >>> convergence_times(ct.TimeResponseData(t, y, output_labels=labels, issiso=False))
    array([0.7, 7.3, inf])
    """
    t = response.time
    keep = start_phase(t)
    e = np.abs(_error(response)[:, keep])
    times = np.full(3, np.inf)
    for h in range(3):
        outside = np.flatnonzero(e[h] >= band)
        if outside.size == 0:
            times[h] = t[0]
        elif outside[-1] < e.shape[1] - 1:
            times[h] = t[outside[-1] + 1]
    return times


def chatter(response, mask):
    """Chattering of the position error over ``mask``: the RMS of its second difference
    between consecutive output samples, per second squared, m/s².

    ``e[k+1] - 2 e[k] + e[k-1]`` is a high-pass filter: its gain at frequency ``w`` is
    ``2 - 2 cos(w dt)``, zero for a constant or a ramp, ``(w dt)^2`` for slow changes
    (1.6e-3 at dt = 0.1 s for the ~10-s recovery from a disturbance jump) and 4 at the
    sampling's Nyquist frequency. A rate of change (first difference) passes the slow
    recovery almost whole: over a window that holds it, the recovery, not the
    chattering, is what it measures. The norm is over the three axes; a second
    difference needs its three samples in ``mask``.

    Parameters
    ----------
    response : control.TimeResponseData
        With outputs ``p`` and ``p_d``, evenly sampled.
    mask : ndarray of bool
        The samples that count.

    Returns
    -------
    float

    Examples
    --------
    An error of 1 mm that flips sign at every 0.1 s sample has second differences of
    4 mm, 0.4 m/s²; a ramp has none:

    >>> import control as ct, numpy as np
    >>> t = np.arange(11) * 0.1
    >>> y = np.zeros((6, t.size))
    >>> y[0] = 0.001 * (-1.0) ** np.arange(t.size)
    >>> labels = [f"p[{i}]" for i in range(3)] + [f"p_d[{i}]" for i in range(3)]
    >>> r = ct.TimeResponseData(t, y, output_labels=labels, issiso=False)
    >>> round(chatter(r, t >= 0), 6)
    0.4
    >>> y[0] = 0.003 * t
    >>> chatter(ct.TimeResponseData(t, y, output_labels=labels, issiso=False), t >= 0) < 1e-12
    True
    """
    return high_pass_rms(response.time, _error(response), mask)


def high_pass_rms(time, values, mask):
    """RMS over ``mask`` of the norm of ``values``' second differences per second squared
    (rows: the components; the high-pass filter of `chatter`); a second difference needs
    its three samples in ``mask``.

    Examples
    --------
    >>> t = np.arange(5) * 0.5
    >>> high_pass_rms(t, np.array([t**2]), t >= 0)  # a parabola's second derivative, 2
    2.0
    """
    dt = np.diff(time)
    second = np.diff(values, n=2, axis=1) / (dt[1:] * dt[:-1])
    triples = mask[2:] & mask[1:-1] & mask[:-2]
    return float(np.sqrt(np.mean(np.sum(second[:, triples] ** 2, axis=0))))


def _rate_rms(time, values, mask):
    """RMS over ``mask`` of the norm of ``values``' forward differences per second."""
    rate = np.diff(values, axis=1) / np.diff(time)
    pairs = mask[1:] & mask[:-1]
    return float(np.sqrt(np.mean(np.sum(rate[:, pairs] ** 2, axis=0))))


def torque_rate(response, mask):
    """RMS of the rate of change of the joint torques over ``mask``, N m/s.

    The rate is the forward difference of ``tau`` between consecutive output samples,
    its norm over the joints (Figs. 9-10 show the torques whose changes it measures).

    Parameters
    ----------
    response : control.TimeResponseData
        With outputs ``tau``.
    mask : ndarray of bool
        The samples that count (a rate needs both of its samples in it).

    Returns
    -------
    float

    Examples
    --------
    A torque ramp of 3 N m/s on one joint and 4 N m/s on another:

    >>> import control as ct, numpy as np
    >>> t = np.arange(11) * 0.1
    >>> r = ct.TimeResponseData(t, np.vstack([3 * t, 4 * t]),
    ...                         output_labels=["tau[0]", "tau[1]"], issiso=False)
    >>> round(torque_rate(r, t >= 0), 6)
    5.0
    """
    return _rate_rms(response.time, signal(response, "tau"), mask)


def position_error(response, mask):
    """E_t of eq. (19) restricted to ``mask``: RMS of ``||p - p_d||``, m.

    Parameters
    ----------
    response : control.TimeResponseData
        With outputs ``p`` and ``p_d``.
    mask : ndarray of bool
        The samples that count.

    Returns
    -------
    float

    Examples
    --------
    An error of (3, 4, 0) mm, then none:

    >>> import control as ct
    >>> t = np.arange(4) * 0.1
    >>> y = np.zeros((6, 4))
    >>> y[0, :2], y[1, :2] = 0.003, 0.004
    >>> labels = [f"p[{i}]" for i in range(3)] + [f"p_d[{i}]" for i in range(3)]
    >>> r = ct.TimeResponseData(t, y, output_labels=labels, issiso=False)
    >>> round(position_error(r, t < 0.15), 9), round(position_error(r, t >= 0), 9)
    (0.005, 0.003535534)
    """
    return float(np.sqrt(np.mean(np.sum(_error(response)[:, mask] ** 2, axis=0))))


def estimation_error(response, mask):
    """E_d of eq. (19) restricted to ``mask``: RMS of ``||d_hat - d||``, rad/s².

    Parameters
    ----------
    response : control.TimeResponseData
        With outputs ``d_hat`` and ``d``.
    mask : ndarray of bool
        The samples that count.

    Returns
    -------
    float

    Examples
    --------
    >>> import control as ct
    >>> t = np.arange(0, 1.01, 0.1)
    >>> y = np.vstack([np.full(t.size, 0.3), np.full(t.size, 0.1)])
    >>> r = ct.TimeResponseData(t, y, output_labels=['d_hat[0]', 'd[0]'], issiso=False)
    >>> round(estimation_error(r, t >= 0), 6)
    0.2
    """
    err = signal(response, "d_hat")[:, mask] - signal(response, "d")[:, mask]
    return float(np.sqrt(np.mean(np.sum(err**2, axis=0))))


def jump_windows(number, time):
    """Samples within `AFTER_JUMP` seconds after a jump of case ``number``'s disturbance.

    Parameters
    ----------
    number : int
        The case, whose disturbance set (conventions §5) gives the jumps.
    time : ndarray
        Sample times, s.

    Returns
    -------
    ndarray of bool
        All False for a case whose disturbance never jumps (set B acts throughout).

    Examples
    --------
    >>> t = np.arange(0.0, 300.01, 0.1)
    >>> w = jump_windows(1, t)  # set A switches on at 50 s and off at 150 s
    >>> float(t[w][0]), float(t[w][-1]), int(w.sum())
    (50.0, 159.9, 200)
    """
    inside = np.zeros(time.shape, bool)
    disturbance = CASES[number].disturbance if number in CASES else None
    for jump in jump_times(disturbance, time[-1]) if isinstance(disturbance, str) else ():
        inside |= (time >= jump - 1e-9) & (time < jump + AFTER_JUMP - 1e-9)
    return inside


def steady_mask(number, time):
    """Our stricter steady state of case ``number``: from `SETTLED` s, outside `AFTER_JUMP`.

    Parameters
    ----------
    number : int
        The case, whose disturbance set gives the jumps.
    time : ndarray
        Sample times, s.

    Returns
    -------
    ndarray of bool

    Examples
    --------
    >>> t = np.arange(0.0, 300.01, 0.1)
    >>> bool(steady_mask(5, t)[0]), bool(steady_mask(5, t)[-1])
    (False, True)
    """
    return (time >= SETTLED) & ~jump_windows(number, time)
