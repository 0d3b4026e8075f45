"""The paper's claims (Sec. 4), each checked on our runs for its direction and its size.

Every claim is one record of `CLAIMS`: the paper's sentence and where it stands, what
is measured (a function of `fismc.analysis.measures`), the paper's value, the cases and
horizon it needs, the thresholds its verdicts use, and a short judge. One loop,
`claims`, evaluates them all. Each is judged twice:

- **direction**: the qualitative statement (case 5 lower, case 2 rougher, the errors
  settle ...), or "not stated" where the paper gives none ("no significant difference"
  says nothing of which is larger);
- **size**: the amount the paper states, in numbers ("about 0.003 m", Table 3, a band)
  or in words ("no significant", "a little", "much", "large", "small"), each word given
  one threshold below. Where the paper states no amount, the size is "not stated".

Every threshold is a constant of `fismc.reproduction.judges` (with the judges), fixed
before any run and never chosen after seeing one, and a judge reads only the thresholds
its record names (`Only` refuses any other). A claim whose cases or horizon are missing
from the runs is "not checked", with the reason.

At over 400 lines it stays whole: most of it is `CLAIMS`, each claim's quote, place,
measure and judge as data; the judges are `fismc.reproduction.judges`'.
"""

from collections.abc import Callable, Mapping
from dataclasses import dataclass

from ..analysis.measures import (
    AFTER_JUMP,
    BAND,
    FINAL_PHASE,
    SETTLED,
    START_PHASE,
)
from ..blocks.disturbance import WINDOWS
from .judges import (
    A_LITTLE,
    ABOUT,
    AXES,
    FAILS,
    HOLDS,
    INSIGNIFICANT,
    LARGE,
    MUCH,
    SMALL,
    THRESHOLDS,
    TIE,
    UNCHECKED,
    UNSTATED,
    _band,
    _chatter,
    _chatter_window,
    _ed_final,
    _ed_larger,
    _estimation_at_jumps,
    _faster,
    _lower,
    _no_difference,
    _ours_band,
    _rejection,
    _small_ed,
    _smoother,
    _torque_at_jumps,
    _tracking,
)
from .paper import PAPER_TABLE3

__all__ = ["Claim", "ClaimSpec", "CLAIMS", "Only", "claims"]


P1 = "Sec. 4, 1st paragraph after Table 3 (Figs. 4-6)"


P1_FIGS_7_8 = "Sec. 4, 1st paragraph after Table 3 (Figs. 7-8)"


P1_FIGS_9_10 = "Sec. 4, 1st paragraph after Table 3 (Figs. 9-10)"


P2 = "Sec. 4, 2nd paragraph after Table 3"


P3 = "Sec. 4, 3rd paragraph after Table 3 (Figs. 11-13)"


P4 = "Sec. 4, 4th paragraph after Table 3 (Figs. 14-19)"


SUMMARY = "Sec. 4, last sentence"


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
        "holds", "does not hold", "tie" (round-off decides it), "not stated" (the paper
        states none) or "not checked".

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


@dataclass(frozen=True)
class ClaimSpec:
    """A claim as data: what it says, what it needs, and how it is judged.

    Attributes
    ----------
    key, quote, section, measure, paper : str
        As in `Claim`.
    cases : tuple of int or None
        The cases it needs; None for every case given.
    horizon : float
        The shortest run it can be judged on, s.
    uses : tuple of str
        The names of `THRESHOLDS` its judge reads.
    judge : callable
        ``judge(runs, thresholds) -> (ours, direction, size)``; None for a claim
        derived from ``parts``.
    parts : tuple of str
        Keys of earlier claims whose directions this one's verdict is derived from.

    Examples
    --------
    >>> spec = {s.key: s for s in CLAIMS}["chatter_2_1"]
    >>> spec.cases, spec.uses
    ((1, 2), ('A_LITTLE',))
    """

    key: str
    quote: str
    section: str
    measure: str
    paper: str
    cases: tuple | None
    horizon: float
    uses: tuple
    judge: Callable | None
    parts: tuple = ()


class Only(Mapping):
    """The thresholds a claim declared, and no other: reading another is an error.

    Parameters
    ----------
    key : str
        The claim's key, named in the error.
    thresholds : mapping
        Every threshold by name (`THRESHOLDS`, or values replacing them).
    uses : tuple of str
        The names the claim declared.

    Examples
    --------
    >>> th = Only("demo", THRESHOLDS, ("ABOUT",))
    >>> th["ABOUT"]
    0.5
    >>> th["MUCH"]
    Traceback (most recent call last):
    ...
    KeyError: "claim 'demo' reads threshold 'MUCH', which it does not declare (uses: ABOUT)"
    """

    def __init__(self, key, thresholds, uses):
        self._key, self._values = key, {name: thresholds[name] for name in uses}

    def __getitem__(self, name):
        if name not in self._values:
            raise KeyError(
                f"claim {self._key!r} reads threshold {name!r}, which it does not declare "
                f"(uses: {', '.join(self._values) or 'none'})"
            )
        return self._values[name]

    def __iter__(self):
        return iter(self._values)

    def __len__(self):
        return len(self._values)


ED_QUOTE = (
    "the errors between the six disturbance components and their estimations in case 3 are "
    "a little larger than those in case 4-5. This result can be obviously seen from their "
    "averaged disturbance estimation errors in Table 3"
)


_PAPER_ED_RATIO = PAPER_TABLE3[3].E_d / max(PAPER_TABLE3[4].E_d, PAPER_TABLE3[5].E_d)


_PAPER_DROP = [PAPER_TABLE3[n].E_t - PAPER_TABLE3[5].E_t for n in (3, 4)]


_BAND_MEASURE = (
    f"largest |e_x|, |e_y|, |e_z| in the final phase (last {FINAL_PHASE:g} s) and over the "
    "run; direction: the errors settle (smaller in the final phase than over the run); "
    f"size: within the band of about ±{BAND:g} m, i.e. at most {1 + ABOUT:g} x {BAND:g} m"
)


#: The paper's claims in its order, then our own stricter band.
CLAIMS = (
    ClaimSpec(
        "band_1_2",
        "although all of the position errors in two cases may occur sudden changes at t=50s "
        "due to the external disturbances, finally their steady-state position errors can "
        "reach the range of about [-0.01, +0.01] m",
        P1, _BAND_MEASURE, f"within ±{BAND:g} m", (1, 2), 2 * FINAL_PHASE,
        ("BAND", "ABOUT"), _band((1, 2)),
    ),
    ClaimSpec(
        "chatter_2_1",
        "Compared with case 1, the position errors in case 2 have caused a little larger "
        "chattering because the disturbances are not handled.",
        P1,
        "chattering: RMS of the second difference of the position error (a high-pass "
        "measure, blind to the slow recovery from a jump) while set A acts, from "
        f"{AFTER_JUMP:g} s after it switches on ({_chatter_window()[0]:g}-"
        f"{_chatter_window()[1]:g} s); direction: case 2 larger; size: 'a little', a ratio "
        f"in (1, {A_LITTLE:g}]",
        "—", (1, 2), WINDOWS["A"][1], ("A_LITTLE",), _chatter,
    ),
    ClaimSpec(
        "estimation_at_jumps_1",
        "Figs. 7-8 describe the six components of the external disturbance term and their "
        "estimations in case 1, which show that their errors may have a little differences "
        "only at t=50s and t=150s.",
        P1_FIGS_7_8,
        f"RMS of ||d_hat - d|| in the {AFTER_JUMP:g} s after each jump of set A (50 s, 150 s) "
        "and over the "
        "rest of the run; direction: larger after the jumps; size: 'only' there, elsewhere "
        f"small: below {SMALL:.0%} of the RMS of d",
        "—", (1,), WINDOWS["A"][1] + AFTER_JUMP, ("SMALL",), _estimation_at_jumps,
    ),
    ClaimSpec(
        "torque_at_jumps_1",
        "It's obviously seen that the external disturbances have large influence on the "
        "joint input torques, especially at the periods of its sudden appearance and "
        "disappearance.",
        P1_FIGS_9_10,
        f"RMS of the rate of change of the joint torques in the {AFTER_JUMP:g} s after each jump "
        "of set A "
        "and over the rest of the run; direction: larger after the jumps; size: 'large', a "
        f"ratio of at least {LARGE:g}",
        "—", (1,), WINDOWS["A"][1] + AFTER_JUMP, ("LARGE",), _torque_at_jumps,
    ),
    ClaimSpec(
        "no_difference_1_2",
        "there are no significant differences of their averaged position errors between "
        "case 1 and case 2",
        P2,
        "E_x, E_y, E_z and E_t of Table 3, case 2 against case 1; direction: not stated (the "
        f"paper names none); size: 'no significant difference', each within "
        f"{INSIGNIFICANT:.0%} of the other",
        ", ".join(f"{k} {getattr(PAPER_TABLE3[1], k):g} / {getattr(PAPER_TABLE3[2], k):g}"
                  for k in AXES) + " m",  # fmt: skip
        (1, 2), 0.0, ("INSIGNIFICANT",), _no_difference,
    ),
    ClaimSpec(
        "small_ed_1",
        "the averaged disturbce estimation error in case 1 has a small value that shows the "
        "compensation for the effect of the external disturbances",
        P2,
        f"E_d of Table 3; direction: 'small', below {SMALL:.0%} of the RMS of d; size: about "
        f"the paper's value (within {ABOUT:.0%})",
        f"{PAPER_TABLE3[1].E_d:g} rad/s²", (1,), 0.0, ("SMALL", "ABOUT"), _small_ed,
    ),
    ClaimSpec(
        "faster_5",
        "three position errors in case 5 can obtain faster convergence than those in case 3 "
        "and case 4 at the beginning",
        P3,
        f"per axis, the time from which |e_h| < {BAND:g} m holds to the end of the first "
        f"{START_PHASE:g} s; direction: case 5 earlier on all three axes",
        "—", (3, 4, 5), START_PHASE, (), _faster,
    ),
    ClaimSpec(
        "band_3_5",
        "Their three steady-state position errors can all reach the range of about "
        "[-0.01, +0.01] m in the final phase",
        P3, _BAND_MEASURE, f"within ±{BAND:g} m", (3, 4, 5), 2 * FINAL_PHASE,
        ("BAND", "ABOUT"), _band((3, 4, 5)),
    ),
    ClaimSpec(
        "smoother_5",
        "these steady-state errors in case 5 have much smoother changes than other two cases",
        P3,
        "chattering: RMS of the second difference of the position error (a high-pass "
        f"measure) in the final phase (last {FINAL_PHASE:g} s; set B acts throughout, no "
        f"jump in it); direction: case 5 smallest; size: 'much', at least {MUCH:g}x "
        "smaller than both",
        "—", (3, 4, 5), 2 * FINAL_PHASE, ("MUCH",), _smoother,
    ),
    ClaimSpec(
        "lower_et_5",
        "the averaged total position error in case 5 decreases about 0.003m compared to ones "
        "in both case 3 and case 4",
        P3,
        "E_t of Table 3; direction: case 5 lower than both; size: both decreases about "
        f"0.003 m (within {ABOUT:.0%})",
        f"0.003 m (Table 3: {_PAPER_DROP[0]:.4f}, {_PAPER_DROP[1]:.4f} m)",
        (3, 4, 5), 0.0, ("ABOUT",), _lower,
    ),
    ClaimSpec(
        "ed_3_largest",
        ED_QUOTE,
        P4,
        "E_d of Table 3, case 3 against the larger of cases 4 and 5; direction: case 3 "
        f"larger; size: 'a little larger', a ratio in (1, {A_LITTLE:g}]",
        ", ".join(f"{PAPER_TABLE3[n].E_d:g}" for n in (3, 4, 5))
        + f" rad/s² (ratio {_PAPER_ED_RATIO:.2f}: more than 'a little' in the paper's own "
        "table)",
        (3, 4, 5), 0.0, ("A_LITTLE",), _ed_larger,
    ),
    ClaimSpec(
        "ed_3_largest_final",
        ED_QUOTE,
        P4,
        f"E_d over the final phase only (last {FINAL_PHASE:g} s), where the start-up "
        "transient no longer counts; direction: case 3 larger than cases 4 and 5",
        "—", (3, 4, 5), 2 * FINAL_PHASE, (), _ed_final,
    ),
    ClaimSpec(
        "summary_tracking",
        "the control system with the proposed scheme has better tracking performance",
        SUMMARY,
        "its tracking part: E_t of Table 3, the FISMC with the DO (case 5) against DO-PD "
        "(case 3) and DO-PID-SMC (case 4); direction: case 5 lowest",
        ", ".join(f"{PAPER_TABLE3[n].E_t:g}" for n in (3, 4, 5)) + " m",
        (3, 4, 5), 0.0, (), _tracking,
    ),
    ClaimSpec(
        "summary_rejection",
        "and stronger robustness of disturbance rejection",
        SUMMARY,
        "its rejection part, against the other controllers as the paper compares them: "
        "the RMS position error in the final phase (last "
        f"{FINAL_PHASE:g} s), what set B and delta = 0.1 leave once the start is over, "
        "of the FISMC with the DO (case 5) against DO-PD (case 3) and DO-PID-SMC (case 4); "
        "direction: case 5 lowest",
        "—", (3, 4, 5), 2 * FINAL_PHASE, (), _rejection,
    ),
    ClaimSpec(
        "summary",
        "In summary, simulation results under 5 different cases, show that the control "
        "system with the proposed scheme has better tracking performance and stronger "
        "robustness of disturbance rejection",
        SUMMARY,
        "derived: holds when both of its parts above hold",
        "—", None, 0.0, (), None, parts=("summary_tracking", "summary_rejection"),
    ),
    ClaimSpec(
        "ours_band",
        "ours (stricter than the paper): the errors stay in the band at every sample after "
        "the start, not only in the final phase",
        "—",
        f"largest |e_x|, |e_y|, |e_z| from t = {SETTLED:g} s, except {AFTER_JUMP:g} s after "
        f"each jump of d_tau; direction: within ±{BAND:g} m",
        "—", None, SETTLED + 1e-9, ("BAND",), _ours_band,
    ),
)  # fmt: skip


def _missing(runs, numbers, horizon):
    """Why ``numbers`` can't be checked (absent, or shorter than ``horizon``), or ''."""
    absent = [n for n in numbers if n not in runs]
    if absent:
        return "needs case" + ("s " if len(numbers) > 1 else " ") + ", ".join(map(str, numbers))
    if any(runs[n].response.time[-1] < horizon - 1e-9 for n in numbers):
        return f"needs a run of at least {horizon:g} s"
    return ""


def _derived(spec, done):
    parts = [done[key] for key in spec.parts]
    if any(part.direction == UNCHECKED for part in parts):
        return "needs " + ", ".join(p.key for p in parts if p.direction == UNCHECKED), UNCHECKED
    shown = "; ".join(f"{p.key}: {p.direction}" for p in parts)
    directions = {part.direction for part in parts}
    if FAILS in directions:
        return shown, FAILS
    return shown, TIE if TIE in directions else HOLDS


def _worlds(runs, cases):
    """The runs of ``cases`` from starts moved by round-off, one dict per draw (as many as
    every case has; `fismc.reproduction.runs.CaseRun.roundoff`)."""
    draws = min(len(getattr(runs[n], "roundoff", ())) for n in cases)
    return [{**runs, **{n: runs[n].roundoff[k] for n in cases}} for k in range(draws)]


def _judged(spec, runs, cases, thresholds):
    """``(ours, direction, size)`` of ``spec`` on ``runs``; a verdict that differs between
    the runs and their round-off draws is a `TIE`, with how often it holds."""
    ours, direction, size = spec.judge(runs, thresholds)
    worlds = _worlds(runs, cases)
    if not worlds:
        return ours, direction, size
    verdicts = [(direction, size)] + [spec.judge(w, thresholds)[1:] for w in worlds]
    notes = []
    for i, what in ((0, "direction"), (1, "size")):
        seen = [v[i] for v in verdicts]
        if len(set(seen)) > 1:
            notes.append(f"{what} holds at {seen.count(HOLDS)} of {len(seen)} starts")
    if notes:
        ours += (f" [a tie: round-off decides; from starts moved by round-off the "
                 f"{'; the '.join(notes)}]")  # fmt: skip
    tie = [len({v[i] for v in verdicts}) > 1 for i in (0, 1)]
    return ours, TIE if tie[0] else direction, TIE if tie[1] else size


def claims(runs, thresholds=None):
    """The paper's claims (Sec. 4), each checked on ``runs``.

    Parameters
    ----------
    runs : dict
        case number -> an object with ``response`` (outputs ``p``, ``p_d``, ``tau``
        and, with an observer, ``d_hat``, ``d``) and ``table3`` (`Table3Row`), such as
        `fismc.reproduction.runs.CaseRun`. Where the runs carry ``roundoff`` runs
        (the same case from starts moved by round-off), a verdict that differs between
        them is `TIE`: round-off, not the model, decides it.
    thresholds : dict, optional
        Values that replace those of `THRESHOLDS` by name (to see a verdict move); the
        module's values are the ones fixed before any run.

    Returns
    -------
    list of Claim
        In the order of `CLAIMS`: the paper's, then our stricter band.

    Examples
    --------
    >>> rows = claims({})  # no runs: every claim is listed, none is judged
    >>> len(rows) == len(CLAIMS), sorted({r.direction for r in rows})
    (True, ['not checked'])
    """
    unknown = sorted(set(thresholds or {}) - set(THRESHOLDS))
    if unknown:
        raise ValueError(f"unknown thresholds {unknown}; known: {sorted(THRESHOLDS)}")
    values = {**THRESHOLDS, **(thresholds or {})}
    done = {}
    for spec in CLAIMS:
        if spec.parts:
            ours, direction = _derived(spec, done)
            size = UNCHECKED if direction == UNCHECKED else UNSTATED
        else:
            cases = tuple(runs) if spec.cases is None else spec.cases
            why = _missing(runs, cases, spec.horizon) if cases else "needs a run"
            if why:
                ours, direction, size = why, UNCHECKED, UNCHECKED
            else:
                ours, direction, size = _judged(spec, runs, cases, Only(spec.key, values,
                                                                        spec.uses))  # fmt: skip
        done[spec.key] = Claim(
            spec.key, spec.quote, spec.section, spec.measure, spec.paper, ours, direction, size
        )
    return list(done.values())
