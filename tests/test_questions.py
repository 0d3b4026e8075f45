"""The lesson's questions (fismc.web.questions): every answer checked against the model,
one question per slider, the page's sliders asking them, and the answer key in the docs
as the model computes it."""

from pathlib import Path

import numpy as np
import pytest

from fismc.web import SLIDERS
from fismc.web.questions import QUESTIONS, RELATIONS, answer_key, answers
from fismc.web.scenarios import SCENARIOS

DOCS = Path(__file__).resolve().parents[1] / "docs"


@pytest.fixture(scope="module")
def found():
    return answers()


@pytest.mark.parametrize("index", range(len(QUESTIONS)), ids=[q.slider for q in QUESTIONS])
def test_every_answer_is_what_the_model_does(found, index):
    """A question whose premise the model does not bear out fails here (the current's
    "double or four times" did: E_d stays within 0.1 %)."""
    a = found[index]
    for (scenario, measure), (before, after) in a.values.items():
        relation = next(r for *where, m, r in a.question.expect
                        if m == measure and (not where or where[0] == scenario))  # fmt: skip
        assert RELATIONS[relation](before, after), (a.question.slider, scenario, measure,
                                                    before, after)  # fmt: skip
    assert a.holds


def test_a_false_premise_is_caught():
    """The old current question, E_d twice or four times as large: the model says no."""
    import dataclasses

    old = dataclasses.replace(QUESTIONS[7], expect=(("E_d", "higher"),), tried=0.2, value=0.1)
    (a,) = answers([old], horizon=60.0)
    before, after = a.values[("5", "E_d")]
    assert not a.holds and after < 2 * before


def test_one_question_per_slider_and_the_page_asks_it():
    assert [q.slider for q in QUESTIONS] == [s.name for s in SLIDERS]
    for q, s in zip(QUESTIONS, SLIDERS, strict=True):
        assert s.question == q.text
        assert s.low <= q.tried <= s.high and s.low <= q.value <= s.high, q.slider
        assert all(key in SCENARIOS for key in q.scenarios)
        assert all(r[-1] in RELATIONS for r in q.expect)


def test_the_measures_are_what_their_names_say():
    """``start`` is the largest error of the first 10 s, ``d_settle`` the time the
    estimation error enters its band for good, computed here from the response."""
    from fismc.analysis import signal
    from fismc.systems import case, simulate
    from fismc.web.questions import D_BAND, START, _measures

    r = simulate(case(5, T=30.0))
    m = _measures(r)
    e = np.linalg.norm(signal(r, "p") - signal(r, "p_d"), axis=0)
    assert m["start"] == e[r.time <= START].max()
    error = np.linalg.norm(signal(r, "d_hat") - signal(r, "d"), axis=0)
    after = r.time >= m["d_settle"]
    assert np.all(error[after] < D_BAND) and error[~after][-1] >= D_BAND


def test_the_docs_answer_key_is_the_models(found):
    text = (DOCS / "classroom.md").read_text()
    for line in answer_key(found):
        assert line in text, line[:80]
