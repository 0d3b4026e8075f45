"""The paper's claims: each measure on hand-built responses, each verdict flipped by its data.

Every response here is built by hand on t = 0, 0.1, ..., 300 s with ``p_d = 0``, so
``p`` is the position error; the expected values are worked out in the tests.
"""

import control as ct
import numpy as np
import pytest

from fismc.analysis import measures as ms
from fismc.analysis.metrics import table3_metrics
from fismc.reproduction import claims as cl
from fismc.reproduction import judges
from fismc.reproduction.runs import CaseRun

T = np.arange(3001) * 0.1
HOLDS, FAILS, UNSTATED = "holds", "does not hold", "not stated"
LABELS = (
    [f"p[{i}]" for i in range(3)]
    + [f"p_d[{i}]" for i in range(3)]
    + [f"d_hat[{i}]" for i in range(6)]
    + [f"d[{i}]" for i in range(6)]
    + [f"z0[{i}]" for i in range(6)]
    + [f"tau[{i}]" for i in range(6)]
)


def response(error=0.0, d_error=0.0, d=0.0, tau=0.0, time=T):
    """Outputs p = error (3 rows), p_d = 0, d_hat = d + d_error, d, z0 = 0, tau (6 rows)."""
    n = time.size
    e = np.broadcast_to(error, (3, n))
    dist = np.broadcast_to(d, (6, n))
    d_hat = dist + np.broadcast_to(d_error, (6, n))
    torque = np.broadcast_to(tau, (6, n))
    y = np.vstack([e, np.zeros((3, n)), d_hat, dist, np.zeros((6, n)), torque])
    return ct.TimeResponseData(time, y, output_labels=LABELS, issiso=False)


def run(number, **signals):
    r = response(**signals)
    return CaseRun(number, f"case {number}", r, 0.0, table3_metrics(r), None, None, None)


def verdict(runs, key):
    (claim,) = [c for c in cl.claims(runs) if c.key == key]
    return claim.direction, claim.size


def alternating(amplitude, mask):
    """``±amplitude`` flipping at every sample inside ``mask``, 0 outside."""
    return np.where(mask, amplitude * (-1.0) ** np.arange(T.size), 0.0)


# --- the measures -------------------------------------------------------------------------


def test_final_and_start_phases_are_the_last_100_s_and_the_first_50_s():
    final, start = ms.final_phase(T), ms.start_phase(T)
    assert T[final][0] == pytest.approx(200.0) and final.sum() == 1001
    assert T[start][-1] == pytest.approx(49.9) and start.sum() == 500


def test_peak_error_over_axes_and_mask():
    e = np.zeros((3, T.size))
    e[1, 2500] = -0.004  # in the final phase, axis y, negative
    e[2, 100] = 0.05  # before it
    r = response(error=e)
    assert ms.peak_error(r, ms.final_phase(T)) == pytest.approx(0.004)
    assert ms.peak_error(r, T >= 0) == pytest.approx(0.05)


def test_convergence_times_per_axis():
    # 0.05 e^(-t/tau) enters 1 cm at tau ln 5; the first sample after it counts.
    taus = np.array([1.0, 2.0, 4.0])
    r = response(error=0.05 * np.exp(-T / taus[:, None]))
    expected = np.ceil(taus * np.log(5.0) / 0.1 - 1e-9) * 0.1
    np.testing.assert_allclose(ms.convergence_times(r), expected, atol=1e-12)


def test_convergence_time_counts_the_last_exit_in_the_start_phase_only():
    e = np.zeros((3, T.size))
    e[0, 300] = 0.02  # t = 30 s: back in the band from 30.1 s
    e[1, 499] = -0.02  # t = 49.9 s, the start phase's last sample: never settled
    e[2, 600] = 0.02  # t = 60 s, after the start phase: does not count
    np.testing.assert_allclose(ms.convergence_times(response(error=e)), [30.1, np.inf, 0.0])


def test_chatter_is_blind_to_ramps_and_slow_recoveries_and_sees_a_flipping_error():
    # e = (1, 2, 2) mm/s * t: no second difference at all
    ramp = np.array([1.0, 2.0, 2.0])[:, None] * 1e-3 * T
    assert ms.chatter(response(error=ramp), T >= 0) < 1e-12
    # ±1 mm flipping every 0.1 s on one axis, inside the mask only: second differences of
    # 4 mm over (0.1 s)^2, 0.4 m/s²; what flips outside the mask does not count
    mask = ms.window(T, 50.0, 150.0)
    flip = np.zeros((3, T.size))
    flip[2] = alternating(1e-3, mask) + alternating(1.0, T > 200.0)
    assert ms.chatter(response(error=flip), mask) == pytest.approx(0.4)
    # a recovery of 10 cm with a 5-s time constant: its second derivative 0.1 / 25 e^(-t/5)
    # m/s², RMS sqrt(1/(2 * 5 * 10)) of its peak over a long window; a rate measure sees
    # 0.1 / 5 m/s instead, a hundred times the flip's
    slow = np.zeros((3, T.size))
    slow[0] = 0.1 * np.exp(-T / 5.0)
    expected = 0.1 / 25 * np.sqrt(5.0 / 2 / 300)  # RMS of the second derivative over 300 s
    assert ms.chatter(response(error=slow), T >= 0) == pytest.approx(expected, rel=0.02)


def test_estimation_error_in_the_final_phase():
    d_error = np.zeros((6, T.size))
    d_error[0] = np.where(T >= 200.0, 0.03, 1.0)
    d_error[4] = np.where(T >= 200.0, -0.04, 0.0)
    r = response(d_error=d_error)
    assert ms.estimation_error(r, ms.final_phase(T)) == pytest.approx(0.05)


def test_jump_windows_are_the_ten_seconds_after_each_jump_of_set_a():
    inside = ms.jump_windows(1, T)
    for t, expected in ((49.9, False), (50.0, True), (59.9, True), (60.0, False),
                        (149.9, False), (150.0, True), (159.9, True), (160.0, False)):  # fmt: skip
        assert inside[int(round(t * 10))] == expected, t
    assert not ms.jump_windows(5, T).any()  # set B acts throughout: no jump


def test_torque_rate_of_ramps_on_two_joints():
    # 3 and 4 N m/s on two joints: a rate of norm 5 N m/s; a jump outside the mask ignored
    tau = np.zeros((6, T.size))
    tau[0], tau[4] = 3.0 * T, -4.0 * T
    tau[2] = np.where(T >= 250.0, 100.0, 0.0)
    assert ms.torque_rate(response(tau=tau), T < 200.0) == pytest.approx(5.0)


def test_our_stricter_band_skips_the_start_and_ten_seconds_after_each_jump():
    keep = ms.steady_mask(1, T)  # set A jumps at 50 and 150 s
    for t, kept in ((19.9, False), (20.0, True), (50.0, False), (59.9, False), (60.0, True)):
        assert keep[int(round(t * 10))] == kept, t
    assert ms.steady_mask(5, T)[T >= 20.0].all()  # set B: no jump inside (0, 300)


# --- each verdict flips when its data cross its threshold ---------------------------------


@pytest.mark.parametrize(
    ("key", "numbers"), [("band_1_2", (1, 2)), ("band_3_5", (3, 4, 5))], ids=["1-2", "3-5"]
)
@pytest.mark.parametrize(
    ("final", "expected"),
    # within the band of about ±1 cm: up to (1 + ABOUT) 1 cm = 15 mm; 7 µm is well inside
    [(0.008, (HOLDS, HOLDS)), (7e-6, (HOLDS, HOLDS)), (0.014, (HOLDS, HOLDS)),
     (0.016, (HOLDS, FAILS)), (0.06, (FAILS, FAILS))],
)  # fmt: skip
def test_band_in_the_final_phase(key, numbers, final, expected):
    # 5 cm before the final phase: the errors settle unless the final peak is larger
    error = np.where(T >= 200.0, 0.007, 0.05)
    runs = {n: run(n, error=error) for n in numbers}
    runs[numbers[-1]] = run(numbers[-1], error=np.where(T >= 200.0, final, 0.05))
    assert verdict(runs, key) == expected


EDGE = 1e-9  # just inside or just outside a threshold, far above the measures' round-off


@pytest.mark.parametrize(
    ("ratio", "expected"),
    [(1.2, (HOLDS, HOLDS)), (2.0, (HOLDS, FAILS)), (0.8, (FAILS, FAILS)),
     (1 + EDGE, (HOLDS, HOLDS)), (1 - EDGE, (FAILS, FAILS)),
     (1.5 * (1 - EDGE), (HOLDS, HOLDS)), (1.5 * (1 + EDGE), (HOLDS, FAILS))],
)  # fmt: skip
def test_case_2_chatters_a_little_more_than_case_1(ratio, expected):
    mask = ms.window(T, 60.0, 150.0)  # set A's window from 10 s after it switches on
    # outside it, what must not count: the final phase and the 10 s after the jump at 50 s
    quiet = np.where(ms.final_phase(T), 0.5, 0.0) + alternating(0.05, ms.window(T, 50.0, 59.9))
    runs = {
        1: run(1, error=alternating(1e-3, mask)),
        2: run(2, error=alternating(ratio * 1e-3, mask) + quiet),
    }
    assert verdict(runs, "chatter_2_1") == expected


@pytest.mark.parametrize(("ratio", "expected"), [(1.2, (HOLDS, HOLDS)), (0.8, (FAILS, FAILS))])
def test_a_slow_recovery_is_not_chattering(ratio, expected):
    """A recovery of 5 cm with a 5-s time constant inside the window: a rate of change
    sees it as about 20 times the chattering (and called 0.8 "a little larger"); the
    second difference sees 1e-4 of it."""
    mask = ms.window(T, 60.0, 150.0)
    recovery = np.where(T >= 60.0, 0.05 * np.exp(-(T - 60.0) / 5.0), 0.0)
    runs = {
        1: run(1, error=alternating(1e-3, mask)),
        2: run(2, error=alternating(ratio * 1e-3, mask) + recovery),
    }
    assert verdict(runs, "chatter_2_1") == expected


@pytest.mark.parametrize(
    ("ratios", "expected"),
    # case 2's error per axis against case 1's: every axis must stay within 10 %, either way
    [((1.05, 1.05, 1.05), HOLDS), ((0.95, 1.0, 1.08), HOLDS), ((1.2, 1.2, 1.2), FAILS),
     ((1.0, 1.0, 1.15), FAILS), ((0.8, 1.0, 1.0), FAILS)],
)  # fmt: skip
def test_no_significant_difference_between_cases_1_and_2_per_axis(ratios, expected):
    # E_z moves by 30 % while E_t moves by less than 10 %: a check of E_t alone would hold
    runs = {1: run(1, error=0.01), 2: run(2, error=0.01 * np.array(ratios)[:, None])}
    assert verdict(runs, "no_difference_1_2") == (UNSTATED, expected)


@pytest.mark.parametrize(
    ("e_d", "expected"),
    # d = 0.2 sin t on 6 joints: RMS 0.2 * sqrt(3) = 0.346; "small" below 0.0346.
    [(0.0079, (HOLDS, HOLDS)), (0.04, (FAILS, FAILS)), (0.003, (HOLDS, FAILS))],
)
def test_small_estimation_error_of_case_1(e_d, expected):
    d_error = np.zeros((6, T.size))
    d_error[3] = e_d
    runs = {1: run(1, d=0.2 * np.sin(T), d_error=d_error)}
    assert verdict(runs, "small_ed_1") == expected


@pytest.mark.parametrize(
    ("inside", "outside", "expected"),
    # d = 0.2 sin t on 6 joints: RMS 0.346; "small" elsewhere below 0.0346
    [(0.05, 0.01, (HOLDS, HOLDS)), (0.05, 0.04, (HOLDS, FAILS)), (0.005, 0.01, (FAILS, HOLDS))],
)
def test_estimation_error_of_case_1_differs_only_after_the_jumps(inside, outside, expected):
    d_error = np.where(ms.jump_windows(1, T), inside, outside)
    runs = {1: run(1, d=0.2 * np.sin(T), d_error=d_error / np.sqrt(6.0))}
    assert verdict(runs, "estimation_at_jumps_1") == expected


@pytest.mark.parametrize(
    ("ratio", "expected"), [(3.0, (HOLDS, HOLDS)), (1.5, (HOLDS, FAILS)), (0.5, (FAILS, FAILS))]
)
def test_the_disturbance_moves_the_torques_most_after_its_jumps(ratio, expected):
    # a torque flipping by ±1 N m at every sample, ratio times more after the jumps
    amplitude = np.where(ms.jump_windows(1, T), ratio, 1.0)
    runs = {1: run(1, tau=amplitude * (-1.0) ** np.arange(T.size))}
    assert verdict(runs, "torque_at_jumps_1") == expected


@pytest.mark.parametrize(
    ("start", "final", "expected"),
    # the error of cases 3, 4, 5 (per axis x sqrt(3)) before 200 s and in the final phase:
    # tracking is E_t over the run, rejection the RMS error in the final phase
    [({3: 3.0, 4: 2.5, 5: 1.0}, {3: 3.0, 4: 2.5, 5: 1.0}, (HOLDS, HOLDS, HOLDS)),
     ({3: 3.0, 4: 2.5, 5: 9.0}, {3: 3.0, 4: 2.5, 5: 1.0}, (FAILS, HOLDS, FAILS)),
     ({3: 3.0, 4: 2.5, 5: 1.0}, {3: 3.0, 4: 0.5, 5: 1.0}, (HOLDS, FAILS, FAILS))],
)  # fmt: skip
def test_the_summary_holds_only_where_both_of_its_parts_hold(start, final, expected):
    runs = {n: run(n, error=1e-3 * np.where(T >= 200.0, final[n], start[n]) / np.sqrt(3.0))
            for n in (3, 4, 5)}  # fmt: skip
    got = tuple(verdict(runs, k)[0] for k in ("summary_tracking", "summary_rejection", "summary"))
    assert got == expected
    assert verdict(runs, "summary")[1] == UNSTATED
    (rejection,) = [c for c in cl.claims(runs) if c.key == "summary_rejection"]
    assert rejection.ours.startswith(f"case 3: {final[3]:.3f} mm, case 4: {final[4]:.3f} mm")


def test_the_summary_is_not_checked_without_its_parts():
    found = {c.key: c for c in cl.claims({n: run(n, time=T[T <= 150.0]) for n in (3, 4, 5)})}
    assert found["summary_tracking"].direction in (HOLDS, FAILS)
    assert found["summary_rejection"].direction == "not checked"  # it needs 200 s
    assert found["summary_rejection"].ours == "needs a run of at least 200 s"
    assert found["summary"].direction == "not checked"
    assert found["summary"].ours == "needs summary_rejection"


@pytest.mark.parametrize(("tau_5_z", "expected"), [(1.0, HOLDS), (4.0, FAILS)])
def test_case_5_converges_faster_at_the_beginning(tau_5_z, expected):
    def decay(taus):
        return 0.05 * np.exp(-T / np.asarray(taus)[:, None])

    runs = {3: run(3, error=decay([3.0, 3.0, 3.0])), 4: run(4, error=decay([2.0, 2.0, 2.0]))}
    runs[5] = run(5, error=decay([1.0, 1.0, tau_5_z]))
    assert verdict(runs, "faster_5") == (expected, UNSTATED)


@pytest.mark.parametrize(
    ("ratio", "expected"), [(3.0, (HOLDS, HOLDS)), (1.5, (HOLDS, FAILS)), (0.8, (FAILS, FAILS))]
)
def test_case_5_is_much_smoother_in_the_final_phase(ratio, expected):
    final = ms.final_phase(T)
    rough = alternating(ratio * 1e-4, final)
    runs = {3: run(3, error=rough), 4: run(4, error=1.01 * rough)}
    runs[5] = run(5, error=alternating(1e-4, final) + np.where(final, 0.0, 0.3))
    assert verdict(runs, "smoother_5") == expected


@pytest.mark.parametrize(
    ("drop", "expected"),
    [(0.003, (HOLDS, HOLDS)), (0.01, (HOLDS, FAILS)), (-0.001, (FAILS, FAILS))],
)
def test_case_5_lowers_e_t_by_about_3_mm(drop, expected):
    # A constant error c on each axis gives E_t = c sqrt(3).
    def with_e_t(n, e_t):
        return run(n, error=e_t / np.sqrt(3.0))

    runs = {5: with_e_t(5, 0.005), 3: with_e_t(3, 0.005 + drop), 4: with_e_t(4, 0.0055 + drop)}
    assert verdict(runs, "lower_et_5") == expected


@pytest.mark.parametrize(
    ("ratio", "expected"),
    # "a little larger": a ratio in (1, 1.5]; the paper's own 6.0 is more than a little
    [(1.2, (HOLDS, HOLDS)), (1.45, (HOLDS, HOLDS)), (6.0, (HOLDS, FAILS)), (0.9, (FAILS, FAILS))],
)
def test_case_3_has_a_little_larger_estimation_error(ratio, expected):
    runs = {n: run(n, d_error=0.1 / np.sqrt(6.0)) for n in (4, 5)}
    runs[3] = run(3, d_error=0.1 * ratio / np.sqrt(6.0))
    assert verdict(runs, "ed_3_largest") == expected


@pytest.mark.parametrize(("ratio", "expected"), [(1.1, HOLDS), (0.9, FAILS)])
def test_case_3_estimation_error_in_the_final_phase(ratio, expected):
    final = ms.final_phase(T)
    runs = {n: run(n, d_error=np.where(final, 1e-3, 0.5)) for n in (4, 5)}
    runs[3] = run(3, d_error=np.where(final, 1e-3 * ratio, 0.1))  # smaller over the run
    assert verdict(runs, "ed_3_largest_final") == (expected, UNSTATED)
    assert verdict(runs, "ed_3_largest")[0] == FAILS


@pytest.mark.parametrize(("t_bump", "expected"), [(15.0, HOLDS), (25.0, FAILS)])
def test_our_stricter_band(t_bump, expected):
    bump = np.where((T >= t_bump) & (T < t_bump + 1.0), 0.02, 0.001)
    runs = {5: run(5, error=bump), 3: run(3, error=0.001)}
    assert verdict(runs, "ours_band") == (expected, UNSTATED)


# --- what cannot be checked says why ------------------------------------------------------


def test_missing_cases_and_short_runs_are_not_checked_with_the_reason():
    short = T[T <= 150.0]
    runs = {n: run(n) for n in (1, 2)}
    runs[3] = run(3, time=short)
    found = {c.key: c for c in cl.claims(runs)}
    assert found["lower_et_5"].direction == "not checked"
    assert found["lower_et_5"].ours == "needs cases 3, 4, 5"
    assert found["band_1_2"].direction == HOLDS
    runs = {n: run(n, time=short) for n in (3, 4, 5)}
    found = {c.key: c for c in cl.claims(runs)}
    assert found["band_3_5"].ours == "needs a run of at least 200 s"
    # 150 s cover the first 50 s, so it is checked; equal times are not faster.
    assert found["faster_5"].direction == FAILS


def test_every_claim_has_a_key_and_a_verdict_of_each_kind():
    found = cl.claims({n: run(n, error=0.001, d=np.sin(T)) for n in (1, 2, 3, 4, 5)})
    assert len({c.key for c in found}) == len(found) == len(cl.CLAIMS) == 16
    for c in found:
        assert c.direction in (HOLDS, FAILS, UNSTATED) and c.size in (HOLDS, FAILS, UNSTATED)
    # the paper states no direction only where it says "no significant difference"
    assert [c.key for c in found if c.direction == UNSTATED] == ["no_difference_1_2"]


# --- thresholds: each verdict reads only its own ----------------------------------------


def test_a_judge_reads_no_threshold_it_does_not_declare():
    # every judge runs on full data through `Only`, which refuses undeclared thresholds
    runs = {n: run(n, error=0.001, d=np.sin(T), d_error=1e-3, tau=np.sin(T)) for n in range(1, 6)}
    assert all(c.direction != "not checked" for c in cl.claims(runs))
    with pytest.raises(KeyError, match="claim 'x' reads threshold 'MUCH'.*uses: ABOUT"):
        cl.Only("x", cl.THRESHOLDS, ("ABOUT",))["MUCH"]


@pytest.mark.parametrize("extreme", [1e300, -1e300])
def test_no_judge_reads_a_threshold_from_the_module(extreme, monkeypatch):
    # `Only` guards the thresholds handed to a judge; one that read the module's constant
    # instead would bypass it. With every constant huge, then hugely negative, a comparison
    # with one goes True in one run and False in the other: the verdicts must stay, as they
    # come from the values handed over, and only from those.
    runs = {n: run(n, error=0.001 * n, d=np.sin(T), d_error=1e-3 * n, tau=n * np.sin(T))
            for n in range(1, 6)}  # fmt: skip
    before = [(c.direction, c.size) for c in cl.claims(runs)]
    for name in cl.THRESHOLDS:
        monkeypatch.setattr(judges, name, extreme)  # the judges' module, and the claims'
        monkeypatch.setattr(cl, name, extreme, raising=False)
    assert [(c.direction, c.size) for c in cl.claims(runs)] == before
    assert all(set(spec.uses) <= set(cl.THRESHOLDS) for spec in cl.CLAIMS)


def test_a_threshold_given_to_claims_moves_its_verdicts():
    # case 2's errors 15 % above case 1's: significant at 10 %, not at 20 %
    runs = {1: run(1, error=0.01), 2: run(2, error=0.0115)}
    assert verdict(runs, "no_difference_1_2")[1] == FAILS
    (row,) = [c for c in cl.claims(runs, {"INSIGNIFICANT": 0.2}) if c.key == "no_difference_1_2"]
    assert row.size == HOLDS
    with pytest.raises(ValueError, match=r"unknown thresholds \['LITTLE'\]"):
        cl.claims(runs, {"LITTLE": 1.0})


def test_every_quote_stands_in_the_paper():
    from pathlib import Path

    paper = Path(__file__).parents[2] / "shared/paper/fismc_do_underwater_manipulator.txt"
    if not paper.exists():
        pytest.skip("the paper is not beside the repository")
    text = " ".join(paper.read_text().split())
    for c in cl.claims({n: run(n) for n in (1, 2, 3, 4, 5)}):
        if c.key != "ours_band":
            assert c.quote.replace("’", "'") in text.replace("’", "'"), c.key


@pytest.mark.slow
def test_the_claims_table_of_the_docs_follows_the_claims_of_our_runs():
    from pathlib import Path

    from fismc.reproduction.runs import run_cases

    # as `fismc reproduce` judges them: with four runs of each case from moved starts
    found = cl.claims(run_cases(range(1, 6), show_progress=False, roundoff=4))
    readme = (Path(__file__).parents[1] / "docs" / "reproduction.md").read_text()
    rows = {}
    for line in readme.splitlines():
        cells = [cell.strip() for cell in line.strip().strip("|").split(" | ")]
        if len(cells) == 4 and cells[0] in {c.key for c in found}:
            rows[cells[0]] = cells
    assert list(rows) == [c.key for c in found]  # every claim, in the table's order
    for c in found:
        _, _, direction, size = rows[c.key]
        # "does not hold: ..." must not pass for "holds": compare the verdict before ':'
        assert direction.split(":")[0] == c.direction, c.key
        assert size.split(":")[0] == c.size, c.key


def test_about_measures_the_distance_against_the_papers_value_at_the_bands_edges():
    """ "About x" is |ours - x| <= 50 % of |x| (the paper's value, not ours): 1.9 against
    1.0 is outside (measured against ours, 0.9 <= 0.95, it would pass), 0.5 and 1.5 are at
    the edges, and a negative x keeps its band."""
    from fismc.reproduction.judges import ABOUT, _about

    th = {"ABOUT": ABOUT}
    assert _about(1.5, 1.0, th) and _about(0.5, 1.0, th)
    assert not _about(1.5 + 1e-12, 1.0, th) and not _about(0.5 - 1e-12, 1.0, th)
    assert not _about(1.9, 1.0, th)
    assert _about(-0.004, -0.003, th) and not _about(-0.0046, -0.003, th)


# --- every threshold at its edges, through its claim ---------------------------------------

# d = 0.2 sin t on 6 joints, over the samples of eq. (19): t = 0, 0.1, ..., 299.9 s
RMS_D = 0.2 * np.sqrt(6 * np.mean(np.sin(T[:-1]) ** 2))


def _band_runs(final):
    return {n: run(n, error=np.where(T >= 200.0, final, 0.05)) for n in (1, 2)}


def _torque_runs(ratio):
    amplitude = np.where(ms.jump_windows(1, T), ratio, 1.0)
    return {1: run(1, tau=amplitude * (-1.0) ** np.arange(T.size))}


def _small_runs(e_d):
    d_error = np.zeros((6, T.size))
    d_error[3] = e_d
    return {1: run(1, d=0.2 * np.sin(T), d_error=d_error)}


def _smooth_runs(ratio):
    final = ms.final_phase(T)
    runs = {n: run(n, error=alternating(ratio * 1e-4, final)) for n in (3, 4)}
    runs[5] = run(5, error=alternating(1e-4, final))
    return runs


def _ed_runs(ratio):
    runs = {n: run(n, d_error=0.1 / np.sqrt(6.0)) for n in (4, 5)}
    runs[3] = run(3, d_error=0.1 * ratio / np.sqrt(6.0))
    return runs


def _no_difference_runs(ratio):
    return {1: run(1, error=0.01), 2: run(2, error=0.01 * np.array([1.0, 1.0, ratio])[:, None])}


def _drop_runs(drop):
    return {5: run(5, error=0.005 / np.sqrt(3.0)), 3: run(3, error=(0.005 + drop) / np.sqrt(3.0)),
            4: run(4, error=(0.005 + drop) / np.sqrt(3.0))}  # fmt: skip


def _ours_band_runs(peak):
    return {5: run(5, error=np.where((T >= 30.0) & (T < 31.0), peak, 0.001))}


# (claim, runs of a value, the threshold's edge, which verdict, inside below the edge?)
EDGES = [
    ("band_1_2", _band_runs, 1.5 * 0.01, 1, True),  # about the band: 1.5 x BAND
    ("torque_at_jumps_1", _torque_runs, 2.0, 1, False),  # LARGE
    ("small_ed_1", _small_runs, 0.1 * RMS_D, 0, True),  # SMALL, against the RMS of d
    ("small_ed_1", _small_runs, 1.5 * cl.PAPER_TABLE3[1].E_d, 1, True),  # ABOUT, above
    ("small_ed_1", _small_runs, 0.5 * cl.PAPER_TABLE3[1].E_d, 1, False),  # ABOUT, below
    ("smoother_5", _smooth_runs, 2.0, 1, False),  # MUCH
    ("ed_3_largest", _ed_runs, 1.5, 1, True),  # A_LITTLE, its top
    ("ed_3_largest", _ed_runs, 1.0, 1, False),  # A_LITTLE, its bottom: larger
    ("no_difference_1_2", _no_difference_runs, 1.1, 1, True),  # INSIGNIFICANT, above
    ("no_difference_1_2", _no_difference_runs, 0.9, 1, False),  # INSIGNIFICANT, below
    ("lower_et_5", _drop_runs, 0.0045, 1, True),  # ABOUT 3 mm, above
    ("lower_et_5", _drop_runs, 0.0015, 1, False),  # ABOUT 3 mm, below
    ("ours_band", _ours_band_runs, 0.01, 0, True),  # BAND
]


@pytest.mark.parametrize(("key", "build", "edge", "which", "below"), EDGES,
                         ids=[f"{e[0]}-{e[2]:.4g}" for e in EDGES])  # fmt: skip
def test_every_threshold_holds_just_inside_and_fails_just_outside(key, build, edge, which, below):
    """1e-9 of the edge on either side: a threshold off by any factor, on the wrong side,
    or a measure against the wrong reference value moves one of the two verdicts."""
    inside, outside = edge * (1 - EDGE), edge * (1 + EDGE)
    if not below:
        inside, outside = outside, inside
    assert verdict(build(inside), key)[which] == HOLDS
    assert verdict(build(outside), key)[which] == FAILS


# --- ties: what round-off decides -----------------------------------------------------------


def _with_roundoff(runs, moved):
    """``runs`` with their round-off draws: ``moved[n]`` the runs of case n from moved
    starts."""
    for n, draws in moved.items():
        runs[n].roundoff = tuple(draws)
    return runs


def _moved(*ratios):
    """Round-off draws of `_ed_runs`: case 3 at each of ``ratios``, cases 4, 5 unmoved."""
    return {3: [_ed_runs(r)[3] for r in ratios], 4: [_ed_runs(1.0)[4]] * len(ratios),
            5: [_ed_runs(1.0)[5]] * len(ratios)}  # fmt: skip


def test_a_comparison_that_round_off_flips_is_a_tie_and_says_how_often_it_holds():
    """Case 3's E_d 1.0001 times the others' at its start, 0.9999 times at one of three
    moved starts: neither holds nor fails, a tie."""
    runs = _with_roundoff(_ed_runs(1.0001), _moved(1.0002, 0.9999))
    (claim,) = [c for c in cl.claims(runs) if c.key == "ed_3_largest"]
    assert (claim.direction, claim.size) == (cl.TIE, cl.TIE)
    assert "direction holds at 2 of 3 starts" in claim.ours
    # the same moves away from the edge leave the verdicts
    runs = _with_roundoff(_ed_runs(1.2), _moved(1.2002, 1.1999))
    (claim,) = [c for c in cl.claims(runs) if c.key == "ed_3_largest"]
    assert (claim.direction, claim.size) == (HOLDS, HOLDS)
    assert "tie" not in claim.ours


def test_a_summary_with_a_tied_part_is_a_tie_and_with_a_failed_part_fails():
    start = {3: 3.0, 4: 2.5, 5: 1.0}

    def runs_of(final_5):
        return {n: run(n, error=1e-3 * np.where(T >= 200.0, final_5 if n == 5 else v, v)
                       / np.sqrt(3.0)) for n, v in start.items()}  # fmt: skip

    runs = _with_roundoff(runs_of(2.4999), {n: [runs_of(2.5001)[n]] for n in start})
    found = {c.key: c.direction for c in cl.claims(runs)}
    assert (found["summary_rejection"], found["summary"]) == (cl.TIE, cl.TIE)
    runs = _with_roundoff(runs_of(2.4999), {n: [runs_of(2.5001)[n]] for n in start})
    runs[3] = run(3, error=1e-4)  # case 3 the best tracker: the tracking part fails
    runs[3].roundoff = (run(3, error=1e-4),)
    found = {c.key: c.direction for c in cl.claims(runs)}
    assert (found["summary_tracking"], found["summary"]) == (FAILS, FAILS)
