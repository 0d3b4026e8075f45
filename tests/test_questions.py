"""The lesson's questions (fismc.web.questions): every answer checked against the model,
one question per slider, the page's sliders asking them, and the answer key in the docs
as the model computes it."""

from pathlib import Path

import numpy as np
import pytest

from fismc.web import SLIDERS
from fismc.web.questions import QUESTIONS, RELATIONS, answer_key, answers, question_of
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

    old = dataclasses.replace(QUESTIONS[7], expect=(("E_d", "higher"),))
    (a,) = answers([old], horizon=60.0)
    before, after = a.values[("5", "E_d")]
    assert not a.holds and after < 2 * before


def test_one_question_per_slider_and_the_page_asks_it():
    """Each question starts where the page opens (the scenario's own value) and tries a
    value the slider can take."""
    from fismc.systems import case

    assert [q.slider for q in QUESTIONS] == [s.name for s in SLIDERS]
    for q, s in zip(QUESTIONS, SLIDERS, strict=True):
        assert question_of(s) == q.text
        assert np.min(np.abs(s.positions - q.tried)) < 1e-9, q.slider
        assert all(r[-1] in RELATIONS for r in q.expect)
        name, _, index = s.params[0].partition("[")
        for key in q.scenarios:
            loop = case(SCENARIOS[key].spec).system
            params = {n: v for sub in loop.syslist for n, v in sub.params.items()}
            assert np.ravel(params[name])[int(index.rstrip("]") or 0)] == q.value, (q.slider, key)


@pytest.mark.parametrize("slider", SLIDERS, ids=[s.name for s in SLIDERS])
def test_every_position_of_a_slider_changes_what_the_page_shows(slider):
    """Table 3 at neighbouring positions, at both ends and in the middle of each slider,
    differs, in the scenario its question runs (the page opens on case 5). The ε slider
    once ran 15 of its 20 positions to the same bits: it now runs on a log scale to the
    paper's 0.3. (In case 1, whose |s| stays smaller, ε from 0.044 up still gives one
    run: a range cannot suit every scenario.)"""
    from fismc.analysis import table3_metrics
    from fismc.systems import case, simulate

    question = next(q for q in QUESTIONS if q.slider == slider.name)
    c = case(SCENARIOS[question.scenarios[0]].spec)
    own = {k: v for sub in c.system.syslist for k, v in sub.params.items()}
    positions = slider.positions
    middle = len(positions) // 2
    for i in sorted({0, middle - 1, len(positions) - 2}):
        rows = []
        for value in positions[i : i + 2]:
            t = table3_metrics(simulate(c, params=slider.settings(value, own)))
            rows.append((t.E_t, t.E_d))
        assert rows[0] != rows[1], (slider.name, positions[i : i + 2], rows)


def test_the_measures_are_what_their_names_say():
    """On a response built by hand (300 s at 0.1 s, p_d = 0): an error of 20 mm at 5 s
    and 50 mm at 20 s gives ``start`` = 20 mm (the first 10 s only); an estimation error
    of 0.1 rad/s² until 7.2 s, then 0.01, gives ``d_settle`` = 7.3 s; d_hat = sin(t) + a
    constant on six joints gives ``d_rough`` = sqrt(6) (2 - 2 cos dt) / dt² times the RMS
    of sin over the final 100 s (the second difference of sin(t), exactly)."""
    import control as ct

    from fismc.web.questions import _measures

    t = np.arange(3001) * 0.1
    e = np.where(np.isclose(t, 5.0), 0.02, np.where(np.isclose(t, 20.0), 0.05, 0.001))
    d = np.sin(t)
    miss = np.where(t <= 7.2 + 1e-9, 0.1, 0.01)
    y = np.vstack([np.tile(e, (3, 1)) / np.sqrt(3), np.zeros((3, t.size)),
                   np.tile(d + miss / np.sqrt(6), (6, 1)), np.tile(d, (6, 1)),
                   np.zeros((6, t.size))])  # fmt: skip
    labels = ([f"p[{i}]" for i in range(3)] + [f"p_d[{i}]" for i in range(3)]
              + [f"d_hat[{i}]" for i in range(6)] + [f"d[{i}]" for i in range(6)]
              + [f"z0[{i}]" for i in range(6)])  # fmt: skip
    m = _measures(ct.TimeResponseData(t, y, output_labels=labels, issiso=False))
    assert m["start"] == pytest.approx(0.02, rel=1e-12)
    assert m["d_settle"] == pytest.approx(7.3)
    inner = t[(t >= 200.0 + 0.1 - 1e-9) & (t <= 300.0 - 0.1 + 1e-9)]  # each triple's middle
    gain = (2 - 2 * np.cos(0.1)) / 0.1**2
    assert m["d_rough"] == pytest.approx(np.sqrt(6) * gain * np.sqrt(np.mean(np.sin(inner) ** 2)),
                                         rel=1e-9)  # fmt: skip


def test_the_docs_answer_key_is_the_models(found):
    text = (DOCS / "classroom.md").read_text()
    for line in answer_key(found):
        assert line in text, line[:80]


def test_a_slider_sets_a_whole_parameter_or_one_entry_of_a_vector():
    current = next(s for s in SLIDERS if s.name == "current")
    own = {"current_velocity": np.array([0.1, 0.02, 0.0])}
    np.testing.assert_array_equal(current.settings(0.3, own)["current_velocity"], [0.3, 0.02, 0])
    assert own["current_velocity"][0] == 0.1  # the loop's own vector is left alone
    assert next(s for s in SLIDERS if s.name == "C1").settings(8.0, {}) == {"C1": 8.0}
