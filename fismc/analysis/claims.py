"""The paper's claims (Sec. 4), each checked on our runs for its direction and its size.

The four paragraphs after Table 3 make nine claims. Each is quoted here with its
paragraph, measured by one function defined below, and judged twice:

- **direction**: the qualitative statement (case 5 lower, case 2 rougher, the
  errors inside the band ...);
- **size**: the amount the paper states, in numbers ("about 0.003 m", Table 3)
  or in words ("no significant", "a little", "much"), each word given a fixed
  threshold below. Where the paper states no amount, the size is "not stated".

Every threshold is a constant of this module, fixed before any run and never
chosen after seeing one. A claim whose cases or horizon are missing from the
runs is "not checked", with the reason.
"""

from dataclasses import dataclass

import numpy as np

from ..blocks.disturbance import WINDOWS, jump_times
from ..systems import CASES
from .metrics import sample_indices, signal
from .paper import PAPER_TABLE3

__all__ = [
    "Claim",
    "claims",
    "final_phase",
    "start_phase",
    "window",
    "peak_error",
    "convergence_times",
    "roughness",
    "estimation_error",
    "steady_mask",
    "BAND",
    "FINAL_PHASE",
    "START_PHASE",
    "ABOUT",
    "INSIGNIFICANT",
    "A_LITTLE",
    "MUCH",
    "SMALL",
    "SETTLED",
    "AFTER_JUMP",
]

#: The paper's band on the steady-state position error, "about [-0.01, +0.01] m".
BAND = 0.01
#: "finally", "in the final phase": the last 100 s of a run (t in [200, 300] s of 300 s).
FINAL_PHASE = 100.0
#: "at the beginning": the first 50 s of a run (set A first switches on at 50 s).
START_PHASE = 50.0
#: "about x": within 50 % of x.
ABOUT = 0.5
#: "no significant difference": the two values within 10 % of each other.
INSIGNIFICANT = 0.1
#: "a little larger": larger, by a factor of at most 1.5.
A_LITTLE = 1.5
#: "much smoother": smoother by a factor of at least 2.
MUCH = 2.0
#: "small" for an estimation error: below 10 % of the RMS of what it estimates.
SMALL = 0.1
#: Our stricter band (not the paper's): every sample from 20 s on ...
SETTLED = 20.0
#: ... except the 10 s after each jump of d_tau.
AFTER_JUMP = 10.0


@dataclass(frozen=True)
class Claim:
    """One claim of the paper, measured on our runs.

    Attributes
    ----------
    key : str
        A short identifier, e.g. ``"lower_et_5"``.
    quote : str
        The paper's sentence (or ``"ours"`` for a check of our own).
    section : str
        Where it stands, e.g. ``"Sec. 4, 3rd paragraph after Table 3"``.
    measure : str
        What is measured, with its threshold.
    paper : str
        The paper's value, or "—" where it gives none.
    ours : str
        Our value, or why it was not checked.
    direction, size : str
        "holds", "does not hold" or "not checked"; ``size`` may also be
        "not stated" (the paper gives no amount).

    Examples
    --------
    >>> row = claims({})[0]
    >>> isinstance(row, Claim), bool(row.quote)
    (True, True)
    """

    key: str
    quote: str
    section: str
    measure: str
    paper: str
    ours: str
    direction: str
    size: str


def _verdict(ok):
    return "holds" if ok else "does not hold"


def _ratio(a, b):
    """``a / b``; 1 when both are 0 (equal), inf when only ``b`` is."""
    if b == 0.0:
        return 1.0 if a == 0.0 else np.inf
    return a / b


def _about(ours, paper):
    return abs(ours - paper) <= ABOUT * abs(paper)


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


def roughness(response, mask):
    """RMS of the rate of change of the position error over ``mask``, m/s.

    The rate is the forward difference of ``e = p - p_d`` between consecutive
    output samples, its norm over the three axes; a smooth error has a small
    value, a chattering one a large value.

    Parameters
    ----------
    response : control.TimeResponseData
        With outputs ``p`` and ``p_d``.
    mask : ndarray of bool
        The samples that count (a rate needs both of its samples in it).

    Returns
    -------
    float

    Examples
    --------
    An error of 1 mm that flips sign at every 0.1 s sample changes at 20 mm/s:

    >>> import control as ct, numpy as np
    >>> t = np.arange(11) * 0.1
    >>> y = np.zeros((6, t.size))
    >>> y[0] = 0.001 * (-1.0) ** np.arange(t.size)
    >>> labels = [f"p[{i}]" for i in range(3)] + [f"p_d[{i}]" for i in range(3)]
    >>> r = ct.TimeResponseData(t, y, output_labels=labels, issiso=False)
    >>> round(roughness(r, t >= 0), 6)
    0.02
    """
    t = response.time
    rate = np.diff(_error(response), axis=1) / np.diff(t)
    pairs = mask[1:] & mask[:-1]
    return float(np.sqrt(np.mean(np.sum(rate[:, pairs] ** 2, axis=0))))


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
    keep = time >= SETTLED
    disturbance = CASES[number].disturbance if number in CASES else None
    for jump in jump_times(disturbance, time[-1]) if isinstance(disturbance, str) else ():
        keep &= ~((time >= jump) & (time < jump + AFTER_JUMP))
    return keep


def _cases(values, fmt):
    return ", ".join(f"case {n}: {fmt(v)}" for n, v in values.items())


def _mm(value):
    return f"{1000 * value:.3f} mm"


class _Checker:
    """Builds the `Claim` list from ``runs``; each method is one claim."""

    def __init__(self, runs):
        self.runs = runs
        self.out = []

    def missing(self, numbers, horizon):
        """Why ``numbers`` can't be checked (absent, or shorter than ``horizon``), or ''."""
        absent = [n for n in numbers if n not in self.runs]
        if absent:
            return "needs case" + ("s " if len(numbers) > 1 else " ") + ", ".join(map(str, numbers))
        short = [n for n in numbers if self.runs[n].response.time[-1] < horizon - 1e-9]
        if short:
            return f"needs a run of at least {horizon:g} s"
        return ""

    def add(self, key, quote, section, measure, paper, numbers, horizon, judge):
        """Append a claim; ``judge()`` returns (ours, direction, size) when checkable."""
        why = self.missing(numbers, horizon)
        if why:
            ours, direction, size = why, "not checked", "not checked"
        else:
            ours, direction, size = judge()
        self.out.append(Claim(key, quote, section, measure, paper, ours, direction, size))

    def response(self, n):
        return self.runs[n].response

    def band(self, key, quote, section, numbers):
        def judge():
            peaks = {n: peak_error(self.response(n), final_phase(self.response(n).time))
                     for n in numbers}  # fmt: skip
            return (
                _cases(peaks, _mm),
                _verdict(all(v <= BAND for v in peaks.values())),
                _verdict(all(_about(v, BAND) for v in peaks.values())),
            )

        self.add(
            key,
            quote,
            section,
            f"largest |e_x|, |e_y|, |e_z| in the final phase (last {FINAL_PHASE:g} s); "
            f"direction: within ±{BAND:g} m; size: about {BAND:g} m (within {ABOUT:.0%}), "
            "as the paper's figures show",
            f"±{BAND:g} m",
            numbers,
            2 * FINAL_PHASE,
            judge,
        )


def claims(runs):
    """The paper's claims (Sec. 4, after Table 3), each checked on ``runs``.

    Parameters
    ----------
    runs : dict
        case number -> an object with ``response`` (outputs ``p``, ``p_d`` and,
        with an observer, ``d_hat``, ``d``) and ``table3`` (`Table3Row`), such
        as `fismc.analysis.reproduction.CaseRun`.

    Returns
    -------
    list of Claim
        In the paper's order, then our stricter band (``key = "ours_band"``).

    Examples
    --------
    >>> rows = claims({})  # no runs: every claim is listed, none is judged
    >>> len(rows) >= 9, sorted({r.direction for r in rows})
    (True, ['holds', 'not checked'])
    """
    c = _Checker(runs)
    p1 = "Sec. 4, 1st paragraph after Table 3 (Figs. 4-6)"
    p2 = "Sec. 4, 2nd paragraph after Table 3"
    p3 = "Sec. 4, 3rd paragraph after Table 3 (Figs. 11-13)"
    p4 = "Sec. 4, 4th paragraph after Table 3 (Figs. 14-19)"

    def E(n):
        return runs[n].table3

    c.band(
        "band_1_2",
        "although all of the position errors in two cases may occur sudden changes at t=50s "
        "due to the external disturbances, finally their steady-state position errors can "
        "reach the range of about [-0.01, +0.01] m",
        p1,
        (1, 2),
    )

    start, stop = WINDOWS["A"]

    def chatter():
        r = {n: roughness(c.response(n), window(c.response(n).time, start, stop)) for n in (1, 2)}
        ratio = _ratio(r[2], r[1])
        return (
            _cases(r, lambda v: f"{1000 * v:.3f} mm/s") + f" (ratio {ratio:.2f})",
            _verdict(ratio > 1.0),
            _verdict(1.0 < ratio <= A_LITTLE),
        )

    c.add(
        "chatter_2_1",
        "Compared with case 1, the position errors in case 2 have caused a little larger "
        "chattering because the disturbances are not handled.",
        p1,
        f"RMS of the rate of change of the position error while set A acts ({start:g}-"
        f"{stop:g} s); direction: case 2 larger; size: 'a little', a ratio in (1, {A_LITTLE:g}]",
        "—",
        (1, 2),
        stop,
        chatter,
    )

    def no_difference():
        ratio = _ratio(E(2).E_t, E(1).E_t)
        return (
            f"E_t = {E(1).E_t:.5f} m (case 1), {E(2).E_t:.5f} m (case 2), ratio {ratio:.2f}",
            _verdict(ratio >= 1.0),
            _verdict(abs(ratio - 1.0) <= INSIGNIFICANT),
        )

    c.add(
        "no_difference_1_2",
        "there are no significant differences of their averaged position errors between "
        "case 1 and case 2",
        p2,
        "E_t of Table 3; direction: case 2 no smaller (the paper's order); size: 'no "
        f"significant difference', within {INSIGNIFICANT:.0%} of each other",
        f"{PAPER_TABLE3[1].E_t:g} m vs {PAPER_TABLE3[2].E_t:g} m",
        (1, 2),
        0.0,
        no_difference,
    )

    def small():
        r = c.response(1)
        idx = sample_indices(r.time, int(round(r.time[-1] / 0.1)))
        rms_d = float(np.sqrt(np.sum(signal(r, "d")[:, idx] ** 2) / idx.size))
        ed, paper = E(1).E_d, PAPER_TABLE3[1].E_d
        if rms_d == 0.0:
            return "d = 0 over the whole run", "not checked", "not checked"
        return (
            f"E_d = {ed:.4f} rad/s², {ed / rms_d:.1%} of the RMS of d ({rms_d:.4f} rad/s²)",
            _verdict(ed < SMALL * rms_d),
            _verdict(_about(ed, paper)),
        )

    c.add(
        "small_ed_1",
        "the averaged disturbce estimation error in case 1 has a small value that shows the "
        "compensation for the effect of the external disturbances",
        p2,
        f"E_d of Table 3; direction: 'small', below {SMALL:.0%} of the RMS of d; size: about "
        f"the paper's value (within {ABOUT:.0%})",
        f"{PAPER_TABLE3[1].E_d:g} rad/s²",
        (1,),
        0.0,
        small,
    )

    def faster():
        t = {n: convergence_times(c.response(n)) for n in (3, 4, 5)}
        ok = all(np.all(t[5] < t[n]) for n in (3, 4))
        shown = {n: "(" + ", ".join(f"{v:.1f}" for v in times) + ") s" for n, times in t.items()}
        return "x, y, z: " + _cases(shown, str), _verdict(ok), "not stated"

    c.add(
        "faster_5",
        "three position errors in case 5 can obtain faster convergence than those in case 3 "
        "and case 4 at the beginning",
        p3,
        f"per axis, the time from which |e_h| < {BAND:g} m holds to the end of the first "
        f"{START_PHASE:g} s; direction: case 5 earlier on all three axes",
        "—",
        (3, 4, 5),
        START_PHASE,
        faster,
    )

    c.band(
        "band_3_5",
        "Their three steady-state position errors can all reach the range of about "
        "[-0.01, +0.01] m in the final phase",
        p3,
        (3, 4, 5),
    )

    def smoother():
        r = {n: roughness(c.response(n), final_phase(c.response(n).time)) for n in (3, 4, 5)}
        return (
            _cases(r, lambda v: f"{1000 * v:.4f} mm/s"),
            _verdict(r[5] < r[3] and r[5] < r[4]),
            _verdict(min(r[3], r[4]) >= MUCH * r[5]),
        )

    c.add(
        "smoother_5",
        "these steady-state errors in case 5 have much smoother changes than other two cases",
        p3,
        "RMS of the rate of change of the position error in the final phase (last "
        f"{FINAL_PHASE:g} s); direction: case 5 smallest; size: 'much', at least {MUCH:g}x "
        "smaller than both",
        "—",
        (3, 4, 5),
        2 * FINAL_PHASE,
        smoother,
    )

    def lower():
        drop = {n: E(n).E_t - E(5).E_t for n in (3, 4)}
        return (
            f"E_t = {E(5).E_t:.5f} m (case 5); lower by {drop[3]:.4f} m than case 3, "
            f"{drop[4]:.4f} m than case 4",
            _verdict(drop[3] > 0 and drop[4] > 0),
            _verdict(_about(drop[3], 0.003) and _about(drop[4], 0.003)),
        )

    paper_drop = [PAPER_TABLE3[n].E_t - PAPER_TABLE3[5].E_t for n in (3, 4)]
    c.add(
        "lower_et_5",
        "the averaged total position error in case 5 decreases about 0.003m compared to ones "
        "in both case 3 and case 4",
        p3,
        "E_t of Table 3; direction: case 5 lower than both; size: both decreases about "
        f"0.003 m (within {ABOUT:.0%})",
        f"0.003 m (Table 3: {paper_drop[0]:.4f}, {paper_drop[1]:.4f} m)",
        (3, 4, 5),
        0.0,
        lower,
    )

    ed_quote = (
        "the errors between the six disturbance components and their estimations in case 3 "
        "are a little larger than those in case 4-5. This result can be obviously seen from "
        "their averaged disturbance estimation errors in Table 3"
    )
    paper_ratio = PAPER_TABLE3[3].E_d / max(PAPER_TABLE3[4].E_d, PAPER_TABLE3[5].E_d)

    def ed_largest():
        ed = {n: E(n).E_d for n in (3, 4, 5)}
        ratio = _ratio(ed[3], max(ed[4], ed[5]))
        return (
            _cases(ed, lambda v: f"{v:.4f} rad/s²") + f" (ratio {ratio:.2f})",
            _verdict(ratio > 1.0),
            _verdict(_about(ratio, paper_ratio)),
        )

    c.add(
        "ed_3_largest",
        ed_quote,
        p4,
        "E_d of Table 3; direction: case 3 larger than cases 4 and 5; size: the ratio of case "
        f"3's to the larger of the others about the paper's (within {ABOUT:.0%})",
        ", ".join(f"{PAPER_TABLE3[n].E_d:g}" for n in (3, 4, 5))
        + f" rad/s² (ratio {paper_ratio:.2f})",
        (3, 4, 5),
        0.0,
        ed_largest,
    )

    def ed_final():
        ed = {n: estimation_error(c.response(n), final_phase(c.response(n).time))
              for n in (3, 4, 5)}  # fmt: skip
        ratio = _ratio(ed[3], max(ed[4], ed[5]))
        return (
            _cases(ed, lambda v: f"{v:.2e} rad/s²") + f" (ratio {ratio:.2f})",
            _verdict(ratio > 1.0),
            "not stated",
        )

    c.add(
        "ed_3_largest_final",
        ed_quote,
        p4,
        f"E_d over the final phase only (last {FINAL_PHASE:g} s), where the start-up "
        "transient no longer counts; direction: case 3 larger than cases 4 and 5",
        "—",
        (3, 4, 5),
        2 * FINAL_PHASE,
        ed_final,
    )

    def ours_band():
        worst = {}
        for n, run in runs.items():
            r = run.response
            worst[n] = peak_error(r, steady_mask(n, r.time))
        return _cases(worst, _mm), _verdict(all(v <= BAND for v in worst.values())), "not stated"

    c.add(
        "ours_band",
        "ours (stricter than the paper): the errors stay in the band at every sample after "
        "the start, not only in the final phase",
        "—",
        f"largest |e_x|, |e_y|, |e_z| from t = {SETTLED:g} s, except {AFTER_JUMP:g} s after "
        f"each jump of d_tau; direction: within ±{BAND:g} m",
        "—",
        tuple(runs),
        SETTLED + 1e-9,
        ours_band,
    )
    return c.out
