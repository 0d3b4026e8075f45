"""The judges of the paper's claims (`fismc.reproduction.claims`): what each claim measures on
the runs and its two verdicts, and the thresholds of the words the paper uses ("about",
"a little", "much", "large", "small", "no significant"), each fixed before any run.

A judge is ``judge(runs, thresholds) -> (ours, direction, size)`` and reads only the
thresholds its claim declares (`fismc.reproduction.claims.Only`).
"""

import numpy as np

from ..analysis.measures import (
    AFTER_JUMP,
    BAND,
    chatter,
    convergence_times,
    estimation_error,
    final_phase,
    jump_windows,
    peak_error,
    position_error,
    steady_mask,
    torque_rate,
    window,
)
from ..analysis.metrics import sample_indices, signal
from ..blocks.disturbance import WINDOWS
from .paper import PAPER_TABLE3

__all__ = ["THRESHOLDS", "TIE", "ABOUT", "INSIGNIFICANT", "A_LITTLE", "MUCH", "LARGE", "SMALL"]


#: "about x": within 50 % of x.
ABOUT = 0.5


#: "no significant difference": the two values within 10 % of each other.
INSIGNIFICANT = 0.1


#: "a little larger": larger, by a factor of at most 1.5.
A_LITTLE = 1.5


#: "much smoother": smoother by a factor of at least 2.
MUCH = 2.0


#: "large influence": a factor of at least 2 against the rest of the run.
LARGE = 2.0


#: "small" for an estimation error: below 10 % of the RMS of what it estimates.
SMALL = 0.1


#: Every verdict's threshold by name, as a judge asks for it.
THRESHOLDS = {
    "BAND": BAND,
    "ABOUT": ABOUT,
    "INSIGNIFICANT": INSIGNIFICANT,
    "A_LITTLE": A_LITTLE,
    "MUCH": MUCH,
    "LARGE": LARGE,
    "SMALL": SMALL,
}


HOLDS, FAILS, UNSTATED, UNCHECKED = "holds", "does not hold", "not stated", "not checked"


#: A verdict that round-off decides: it differs between runs from starts moved by round-off.
TIE = "tie"


AXES = ("E_x", "E_y", "E_z", "E_t")


def _verdict(ok):
    return HOLDS if ok else FAILS


def _ratio(a, b):
    """``a / b``; 1 when both are 0 (equal), inf when only ``b`` is."""
    if b == 0.0:
        return 1.0 if a == 0.0 else np.inf
    return a / b


def _about(ours, paper, th):
    return abs(ours - paper) <= th["ABOUT"] * abs(paper)


def _cases(values, fmt):
    return ", ".join(f"case {n}: {fmt(v)}" for n, v in values.items())


def _mm(value):
    return f"{1000 * value:.3f} mm"


def _response(runs, n):
    return runs[n].response


def _rms(values):
    return float(np.sqrt(np.mean(np.sum(values**2, axis=0))))


def _band(numbers):
    def judge(runs, th):
        final = {n: peak_error(_response(runs, n), final_phase(_response(runs, n).time))
                 for n in numbers}  # fmt: skip
        whole = {n: peak_error(_response(runs, n), _response(runs, n).time >= 0)
                 for n in numbers}  # fmt: skip
        ours = _cases(final, _mm) + " in the final phase (" + _cases(whole, _mm) + " overall)"
        settle = all(final[n] < whole[n] or whole[n] == 0.0 for n in numbers)
        inside = all(v <= (1 + th["ABOUT"]) * th["BAND"] for v in final.values())
        return ours, _verdict(settle), _verdict(inside)

    return judge


def _a_little_larger(ratio, th, digits):
    """``(shown, direction, size)`` of "a little larger" for ``ratio``: larger, and by a
    factor of at most `A_LITTLE`."""
    shown = f" (ratio {ratio:.{digits}f}; 'a little': in (1, {th['A_LITTLE']:g}])"
    return shown, _verdict(ratio > 1.0), _verdict(1.0 < ratio <= th["A_LITTLE"])


def _chatter_window():
    """Set A's window without the recovery from its switching on: (50 + 10, 150) s."""
    start, stop = WINDOWS["A"]
    return start + AFTER_JUMP, stop


def _chatter(runs, th):
    start, stop = _chatter_window()
    r = {n: chatter(_response(runs, n), window(_response(runs, n).time, start, stop))
         for n in (1, 2)}  # fmt: skip
    shown, direction, size = _a_little_larger(_ratio(r[2], r[1]), th, 2)
    return _cases(r, lambda v: f"{1000 * v:.3g} mm/s²") + shown, direction, size


def _no_difference(runs, th):
    ratios = {k: _ratio(getattr(runs[2].table3, k), getattr(runs[1].table3, k)) for k in AXES}
    shown = ", ".join(
        f"{k}: {getattr(runs[1].table3, k):.5f} / {getattr(runs[2].table3, k):.5f} m "
        f"(ratio {ratios[k]:.2f})"
        for k in AXES
    )
    close = all(abs(r - 1.0) <= th["INSIGNIFICANT"] for r in ratios.values())
    return "case 1 / case 2, " + shown, UNSTATED, _verdict(close)


def _small_ed(runs, th):
    r = _response(runs, 1)
    idx = sample_indices(r.time, int(round(r.time[-1] / 0.1)))
    rms_d = _rms(signal(r, "d")[:, idx])  # over eq. (19)'s samples, as E_d
    ed = runs[1].table3.E_d
    if rms_d == 0.0:
        return "d = 0 over the whole run", UNCHECKED, UNCHECKED
    return (
        f"E_d = {ed:.4f} rad/s², {ed / rms_d:.1%} of the RMS of d ({rms_d:.4f} rad/s²)",
        _verdict(ed < th["SMALL"] * rms_d),
        _verdict(_about(ed, PAPER_TABLE3[1].E_d, th)),
    )


def _estimation_at_jumps(runs, th):
    r = _response(runs, 1)
    jumps = jump_windows(1, r.time)
    inside, outside = estimation_error(r, jumps), estimation_error(r, ~jumps)
    rms_d = _rms(signal(r, "d"))
    if rms_d == 0.0:
        return "d = 0 over the whole run", UNCHECKED, UNCHECKED
    return (
        f"{inside:.2e} rad/s² in the {AFTER_JUMP:g} s after the jumps, "
        f"{outside:.2e} rad/s² elsewhere "
        f"({outside / rms_d:.1%} of the RMS of d)",
        _verdict(inside > outside),
        _verdict(outside < th["SMALL"] * rms_d),
    )


def _torque_at_jumps(runs, th):
    r = _response(runs, 1)
    jumps = jump_windows(1, r.time)
    inside, outside = torque_rate(r, jumps), torque_rate(r, ~jumps)
    ratio = _ratio(inside, outside)
    return (
        f"{inside:.1f} N m/s in the {AFTER_JUMP:g} s after the jumps, "
        f"{outside:.1f} N m/s elsewhere "
        f"(ratio {ratio:.2f}; 'large': at least {th['LARGE']:g})",
        _verdict(ratio > 1.0),
        _verdict(ratio >= th["LARGE"]),
    )


def _faster(runs, th):
    t = {n: convergence_times(_response(runs, n)) for n in (3, 4, 5)}
    ok = all(np.all(t[5] < t[n]) for n in (3, 4))
    shown = {n: "(" + ", ".join(f"{v:.1f}" for v in times) + ") s" for n, times in t.items()}
    return "x, y, z: " + _cases(shown, str), _verdict(ok), UNSTATED


def _smoother(runs, th):
    r = {n: chatter(_response(runs, n), final_phase(_response(runs, n).time))
         for n in (3, 4, 5)}  # fmt: skip
    ratios = [_ratio(r[n], r[5]) for n in (3, 4)]
    return (
        _cases(r, lambda v: f"{1000 * v:.3g} mm/s²")
        + f" (cases 3, 4 / case 5: {ratios[0]:.2f}x, {ratios[1]:.2f}x; 'much': at least "
        f"{th['MUCH']:g}x)",
        _verdict(r[5] < r[3] and r[5] < r[4]),
        _verdict(min(ratios) >= th["MUCH"]),
    )


def _lower(runs, th):
    E = {n: runs[n].table3.E_t for n in (3, 4, 5)}
    drop = {n: E[n] - E[5] for n in (3, 4)}
    return (
        f"E_t = {E[5]:.5f} m (case 5); lower by {drop[3]:.4f} m than case 3, "
        f"{drop[4]:.4f} m than case 4",
        _verdict(drop[3] > 0 and drop[4] > 0),
        _verdict(_about(drop[3], 0.003, th) and _about(drop[4], 0.003, th)),
    )


def _ed_larger(runs, th):
    ed = {n: runs[n].table3.E_d for n in (3, 4, 5)}
    shown, direction, size = _a_little_larger(_ratio(ed[3], max(ed[4], ed[5])), th, 4)
    return _cases(ed, lambda v: f"{v:.4f} rad/s²") + shown, direction, size


def _ed_final(runs, th):
    ed = {n: estimation_error(_response(runs, n), final_phase(_response(runs, n).time))
          for n in (3, 4, 5)}  # fmt: skip
    ratio = _ratio(ed[3], max(ed[4], ed[5]))
    shown = _cases(ed, lambda v: f"{v:.2e} rad/s²") + f" (ratio {ratio:.2f})"
    return shown, _verdict(ratio > 1.0), UNSTATED


def _tracking(runs, th):
    E = {n: runs[n].table3.E_t for n in (3, 4, 5)}
    return (
        _cases(E, lambda v: f"E_t {v:.5f} m"),
        _verdict(E[5] < E[3] and E[5] < E[4]),
        UNSTATED,
    )


def _rejection(runs, th):
    steady = {}
    for n in (3, 4, 5):  # what the disturbance and the uncertainty leave after the start
        r = _response(runs, n)
        steady[n] = position_error(r, final_phase(r.time))
    return (
        _cases(steady, _mm) + " RMS position error in the final phase",
        _verdict(steady[5] < steady[3] and steady[5] < steady[4]),
        UNSTATED,
    )


def _ours_band(runs, th):
    worst = {n: peak_error(run.response, steady_mask(n, run.response.time))
             for n, run in runs.items()}  # fmt: skip
    return _cases(worst, _mm), _verdict(all(v <= th["BAND"] for v in worst.values())), UNSTATED
