"""The lesson's questions as data: one "predict, then try" question per slider of the
classroom page, what it asks to try, the measures that answer it, and the answer, in
words and as a check the model's runs must pass.

`answers` runs each question's scenarios at the slider's value and at the one to try
(300-s runs, as the page's) and returns the measured values with the check's verdict;
a test asserts every check, so a question whose premise the model does not bear out
fails there and is rewritten (the current's question once asked whether E_d doubles or
grows four times when the current doubles: it stays within 0.1 %). `answer_key` writes
the answers with their numbers (docs/classroom.md shows it).

The measures: ``E_t`` and ``E_d`` of Table 3 (eq. 19), m and rad/s²; ``start``, the
largest end-effector error of the first `START` s, m; ``d_settle``, the time from which
``||d_hat - d||`` stays below `D_BAND` rad/s², s; ``d_rough``, the RMS of the second
difference of ``d_hat`` per second squared over the final 100 s (a high-pass measure of
its roughness, `fismc.analysis.measures.high_pass_rms`), rad/s⁴.
"""

from dataclasses import dataclass

import numpy as np

from ..analysis.measures import final_phase, high_pass_rms
from ..analysis.metrics import settling_time, signal, table3_metrics
from ..systems import case, simulate
from .scenarios import SCENARIOS, SLIDERS

__all__ = ["Question", "QUESTIONS", "Answer", "answers", "answer_key", "question_of", "START",
           "D_BAND"]  # fmt: skip

#: The first seconds of a run whose largest error ``start`` measures, s.
START = 10.0
#: The band of the estimation error that ``d_settle`` waits for, rad/s².
D_BAND = 0.05
#: Relations a check can state of a measure, tried against as-is: ``(name, test)``.
RELATIONS = {
    "lower": lambda before, after: after < before,
    "higher": lambda before, after: after > before,
    "within 1 %": lambda before, after: abs(after - before) <= 0.01 * abs(before),
}


@dataclass(frozen=True)
class Question:
    """One question of the lesson.

    Attributes
    ----------
    slider : str
        The page's slider it is about (`fismc.web.SLIDERS`).
    text : str
        The question, as the page and the tutorial ask it.
    scenarios : tuple of str
        The page's scenarios it runs (`fismc.web.scenarios.SCENARIOS`).
    value, tried : float
        The slider's value as the page opens (the paper's) and the one to try.
    expect : tuple
        ``(measure, relation)`` for every scenario, or ``(scenario, measure,
        relation)`` for one: what the answer says of each measure, tried against as-is
        (`RELATIONS`).
    answer : str
        The answer in words (its numbers come from `answers`).
    """

    slider: str
    text: str
    scenarios: tuple
    value: float
    tried: float
    expect: tuple
    answer: str


#: The lesson's questions, one per slider, in the page's order.
QUESTIONS = (
    Question("C1", "A stiffer loop: predict how C1 = 16 changes E_t and the largest error "
             "of the first 10 s, then try.", ("5",), 4.0, 16.0,
             (("E_t", "lower"), ("start", "lower")),
             "Both fall: the errors' dynamics (eq. 4) are faster, so the start is shorter "
             "and the error smaller all along."),
    Question("C2", "C2 damps what C1 stiffens. Predict what C2 = 1 does to the largest "
             "error of the first 10 s and to E_t, then try.", ("5",), 4.0, 1.0,
             (("start", "higher"), ("E_t", "higher")),
             "Both grow: with less damping the start swings wider (its largest error more "
             "than doubles) and E_t grows with it."),
    Question("Kp", "The FISMC's error settles faster and lower than DO-PD's. What does a "
             "smaller Kp do to its start? Predict, then try Kp = 2.", ("5",), 10.0, 2.0,
             (("start", "higher"), ("E_t", "higher")),
             "The start gets worse, and E_t with it: Kp is the gain that drives s to the "
             "surface (eq. 10)."),
    Question("Kw", "Kw drives the integral part of the sliding law. Predict whether a "
             "tenfold Kw lowers E_t, then try 0.5.", ("5",), 0.05, 0.5,
             (("E_t", "higher"),),
             "No: E_t grows a little. The integral term helps against what stays, and the "
             "observer already removes most of it."),
    Question("eps", "Inside |s| < ε the switching is smoothed (eq. 15). Predict how a "
             "thin layer, ε = 0.03, changes E_t and the start, then try.", ("5",),
             0.3, 0.03, (("E_t", "lower"), ("start", "lower")),
             "Both fall: a thinner layer keeps the full switching gain closer to the "
             "surface."),
    Question("sigma", "σ must beat what the observer misses. Predict what σ = 0.05 does "
             "to E_t in DO-PID-SMC (case 4), then try.", ("4",), 0.5, 0.05,
             (("E_t", "higher"), ("start", "higher")),
             "E_t grows: a switching gain below the observer's residual error no longer "
             "holds the error on its surface."),
    Question("delta", "δ is how wrong the controller's model of the arm is. Predict how "
             "E_t changes from δ = 0.1 to 0.5 with the observer (case 5) and without it "
             "(FISMC without DO), then try.", ("5", "no_do"), 0.1, 0.5,
             (("5", "E_t", "higher"), ("no_do", "E_t", "within 1 %"), ("5", "E_d", "higher")),
             "With the observer E_t nearly doubles, without it E_t hardly moves: without the "
             "observer the error is the disturbance's, far larger than what δ adds; with it, "
             "δ's share is what the observer estimates late (E_d grows too)."),
    Question("current", "The drag grows with |u| u. If the current doubles, from 0.1 to "
             "0.2 m/s, does the observer's error E_d double, grow four times, or stay? "
             "Predict, then try.", ("5",), 0.1, 0.2,
             (("E_d", "within 1 %"),),
             "It stays: the observer cancels the drag as part of d, and its error is set "
             "by how fast d changes, not by how large it is."),
    Question("L", "A larger L makes the observer's gains larger. Will d_hat meet d sooner "
             "or later, and will it be smoother or rougher? Predict, then try L = 1.0.",
             ("5",), 0.1, 1.0,
             (("d_settle", "lower"), ("d_rough", "higher"), ("E_d", "lower")),
             "Sooner and rougher: larger gains (eq. 9) converge faster and follow the "
             "switching more closely; E_d falls."),
)  # fmt: skip


def slider_of(question):
    """The page's `Slider` a question is about."""
    return next(s for s in SLIDERS if s.name == question.slider)


def question_of(slider):
    """The "predict, then try" question of a page's `Slider`."""
    return next(q.text for q in QUESTIONS if q.slider == slider.name)


def _measures(response):
    """Every measure of the module docstring on one response."""
    table = table3_metrics(response)
    e = np.linalg.norm(signal(response, "p") - signal(response, "p_d"), axis=0)
    out = {"E_t": table.E_t, "E_d": table.E_d,
           "start": float(e[response.time <= START].max())}  # fmt: skip
    if table.E_d is not None:
        d_hat = signal(response, "d_hat")
        error = np.linalg.norm(d_hat - signal(response, "d"), axis=0)
        out["d_settle"] = settling_time(response.time, error, D_BAND)
        out["d_rough"] = high_pass_rms(response.time, d_hat, final_phase(response.time))
    return out


@dataclass(frozen=True)
class Answer:
    """A question's measured answer: ``values[(scenario, measure)] = (as is, tried)``,
    and whether every expected relation holds."""

    question: Question
    values: dict
    holds: bool

    @property
    def numbers(self):
        """The measured values in words: ``"case 5 E_t: 3.09 mm -> 1.11 mm; ..."``."""
        return "; ".join(f"{_scenario(n)} {m}: {_shown(m, before)} -> {_shown(m, after)}"
                         for (n, m), (before, after) in self.values.items())  # fmt: skip


def answers(questions=QUESTIONS, horizon=300.0):
    """Run each question's scenarios at its slider's value and at the one to try (a
    scenario as the page opens runs once, whichever slider asks it).

    Parameters
    ----------
    questions : sequence of Question
    horizon : float
        Of each run, s (the page's 300 s).

    Returns
    -------
    list of Answer

    Examples
    --------
    >>> (a,) = answers([QUESTIONS[3]], horizon=20.0)
    >>> a.question.slider, sorted(a.values)
    ('Kw', [('5', 'E_t')])
    """
    measured = {}  # (scenario, the settings that differ from its own) -> measures

    def run(n, c, settings, own):
        changed = {k: v for k, v in settings.items()
                   if not np.array_equal(np.broadcast_to(v, np.shape(own[k])), own[k])}  # fmt: skip
        key = (n, tuple(sorted((k, tuple(np.ravel(v))) for k, v in changed.items())))
        if key not in measured:  # the scenario as the page opens is one run for all sliders
            measured[key] = _measures(simulate(c, params=changed or None))
        return measured[key]

    out = []
    for q in questions:
        values, holds = {}, True
        for n in q.scenarios:
            c = case(SCENARIOS[n].spec, T=horizon)
            own = {k: v for sub in c.system.syslist for k, v in sub.params.items()}
            runs = [run(n, c, slider_of(q).settings(v, own), own) for v in (q.value, q.tried)]
            for *where, measure, relation in q.expect:
                if where and where[0] != n:
                    continue
                before, after = runs[0][measure], runs[1][measure]
                values[(n, measure)] = (before, after)
                holds = holds and RELATIONS[relation](before, after)
        out.append(Answer(q, values, bool(holds)))
    return out


def _scenario(key):
    return f"case {key}" if key.isdigit() else SCENARIOS[key].label


def _shown(measure, value):
    if measure in ("E_t", "start"):
        return f"{1000 * value:.2f} mm"
    if measure == "d_settle":
        return f"{value:.1f} s"
    return f"{value:.4g} " + {"E_d": "rad/s²", "d_rough": "rad/s⁴"}[measure]


def answer_key(found):
    """The answer key as Markdown lines: each question, its answer in words and the
    measured values (as is -> tried), from `answers` (a ``|`` of the text escaped)."""
    lines = ["| slider | question | answer | measured (as is -> tried) |", "|---|---|---|---|"]
    for a in found:
        q = a.question
        cells = [f"{q.slider} = {q.tried:g} (from {q.value:g})", q.text, q.answer, a.numbers]
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return lines
