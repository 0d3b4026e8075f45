"""The classroom page (`fismc web`): built from the package, driven in a real browser
(headless Chromium) from ``file://`` with every network request refused, and checked
against `simulate`.

The page's module is the FMU's C (model, core, reference) run at `simulate`'s step with
the same RK4 stages, so the two differ only where the WebAssembly libc's ``pow``, ``sin``,
... round differently from the host's (each within an ulp or so): measured 5.5e-13 relative
on Table 3 of case 5 over 300 s. The issue's bound, 1e-9 relative, holds with room.

Without Chromium or playwright the browser tests are skipped with the reason; .ci/run
installs both and sets FISMC_REQUIRE_BROWSER=1, which makes a skip a failure.
"""

import os
import re
from pathlib import Path

import numpy as np
import pytest

from fismc.analysis.metrics import signal, table3_metrics
from fismc.blocks.parameters import BOUNDS
from fismc.cli import main
from fismc.manipulator import Manipulator, from_urdf, paper_arm
from fismc.reproduction.animation import arm_segments
from fismc.reproduction.paper import PAPER_TABLE3
from fismc.systems import arm_case, case, simulate
from fismc.web import INSTALL_HINT, SCENARIOS, SLIDERS, build_site, zig
from fismc.web.browser import NO_CHROMIUM, chromium, launch
from fismc.web.questions import QUESTIONS

pytestmark = pytest.mark.xdist_group("web")  # one worker builds the page and its browser

#: The issue's bound on Table 3, browser against `simulate` (module docstring).
RTOL = 1e-9
KEYS = ("E_x", "E_y", "E_z", "E_t", "E_d")


def _unavailable(reason):
    if os.environ.get("FISMC_REQUIRE_BROWSER"):
        pytest.fail(f"FISMC_REQUIRE_BROWSER is set but {reason}")
    pytest.skip(reason)


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The page with case 5, case 2 (no observer) and the FISMC without DO."""
    if zig() is None:
        _unavailable(INSTALL_HINT)
    out = tmp_path_factory.mktemp("site")
    build_site(out, ["5", "2", "no_do"])
    return out


@pytest.fixture(scope="module")
def browser():
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _unavailable("playwright is not installed (pip install -e '.[test]')")
    if chromium() is None:
        _unavailable(NO_CHROMIUM)
    with sync_playwright() as p:
        browser = launch(p)
        yield browser
        browser.close()


class Page:
    """The built page in a fresh browser context whose every request outside the site's
    folder is refused and recorded."""

    def __init__(self, browser, site, width=1300, link=""):
        self.context = browser.new_context(viewport={"width": width, "height": 1000})
        self.requests, self.refused, self.errors = [], [], []
        root = Path(site).resolve().as_uri() + "/"

        def route(r):
            if r.request.url.startswith(root):
                r.continue_()
            else:
                self.refused.append(r.request.url)
                r.abort()

        self.context.route("**/*", route)
        self.page = self.context.new_page()
        self.page.on("request", lambda req: self.requests.append(req.url))
        self.page.on("pageerror", lambda exc: self.errors.append(str(exc)))
        self.page.goto(root + "index.html" + link)
        self.wait_runs(1)

    def runs(self):
        return int(self.page.evaluate("document.body.dataset.runs || 0"))

    def wait_runs(self, n):
        self.page.wait_for_function(f"(+document.body.dataset.runs || 0) >= {n}", timeout=60_000)

    def table(self, row="ours"):
        """The Table 3 the page shows in ``row`` (full precision, from data-value)."""
        cells = self.page.query_selector_all(f"#{row} td")
        values = {c.get_attribute("data-key"): c.get_attribute("data-value") for c in cells}
        return {k: float(v) if v else None for k, v in values.items()}

    def set_slider(self, name, value):
        done = self.runs()
        self.page.locator(f"#slider-{name}").evaluate(
            "(el, v) => { el.value = v; el.dispatchEvent(new Event('input')); }", str(value)
        )
        self.wait_runs(done + 1)

    def choose(self, key):
        done = self.runs()
        self.page.select_option("#scenario", key)
        self.wait_runs(done + 1)

    def close(self):
        self.context.close()


@pytest.fixture
def page(browser, site):
    p = Page(browser, site)
    yield p
    assert p.errors == []
    p.close()


def _close_to(shown, expected):
    for key in KEYS:
        want = getattr(expected, key)
        if want is None:
            assert shown[key] is None, key
        else:
            assert shown[key] == pytest.approx(want, rel=RTOL), key


def test_case_5_in_the_browser_is_simulate_s_run_offline_and_a_slider_reruns_it(page, site):
    assert page.page.inner_text("#status").startswith("300 s simulated in ")
    _close_to(page.table(), table3_metrics(simulate(case(5))))
    paper = page.table("paper")
    assert paper == pytest.approx(PAPER_TABLE3[5].as_dict(), rel=1e-12)
    page.set_slider("Kp", 12)  # live rerun as the slider moves
    _close_to(page.table(), table3_metrics(simulate(case(5), params={"Kp": 12.0})))
    page.set_slider("current", 0.25)  # a vector parameter's entry: current_velocity[0]
    params = {"Kp": 12.0, "current_velocity": [0.25, 0.0, 0.0]}
    _close_to(page.table(), table3_metrics(simulate(case(5), params=params)))
    # every request was for a file of the site's folder; none was refused
    root = Path(site).resolve().as_uri()
    assert page.refused == [] and page.requests
    assert all(url.startswith(root + "/") for url in page.requests), page.requests
    names = {url[len(root) + 1 :] for url in page.requests}
    assert names == {"index.html", "style.css", "site.js", "app.js", "draw.js", "models/5.js",
                     "models/2.js", "models/no_do.js"}  # fmt: skip


@pytest.mark.parametrize("width", [360, 390, 768, 1280, 1920])
def test_the_page_fits_every_screen_from_a_phone_to_a_wide_monitor(browser, site, width):
    """No horizontal overflow at any width (at 390 px the page was 525 px wide: the
    scenario menu's long options): every element ends inside the viewport."""
    page = Page(browser, site, width=width)
    try:
        for name in ("index.html", "reproduction.html"):  # the first as run, Table 3 filled
            if name != "index.html":
                page.page.goto(Path(site).resolve().as_uri() + "/" + name)
            wide = page.page.evaluate("""() => {
                const w = document.documentElement.clientWidth;
                const out = [...document.querySelectorAll("body *")]
                    .filter((e) => e.getBoundingClientRect().right > w + 0.5)
                    .map((e) => e.tagName + (e.id ? "#" + e.id : ""));
                return [document.documentElement.scrollWidth, w, out.slice(0, 8)];
            }""")
            assert wide[0] <= wide[1] and wide[2] == [], (width, name, wide)
    finally:
        page.close()


def test_a_link_opens_the_run_it_names_and_a_run_writes_its_link(browser, site):
    """A teacher's link, scenario, horizon and slider values in the page's address,
    opens that run (its Table 3 is simulate's at those settings); moving a slider
    writes the new settings into the address."""
    page = Page(browser, site, link="#scenario=2&T=60&Kp=4")
    try:
        assert page.page.input_value("#scenario") == "2"
        assert page.page.input_value("#horizon") == "60"
        assert page.page.input_value("#slider-Kp") == "4"
        _close_to(page.table(), table3_metrics(simulate(case(2), 60.0, params={"Kp": 4.0})))
        page.set_slider("C1", 8)
        hash_ = page.page.evaluate("location.hash")
        assert hash_.startswith("#scenario=2&T=60&") and "Kp=4" in hash_ and "C1=8" in hash_
    finally:
        page.close()


def test_the_arm_view_turns_with_the_keyboard_and_says_what_it_shows(page):
    """Keyboard alone: the arm's view takes the focus and turns with the arrow keys; its
    text alternative names the time, the end effector, the target, their distance and
    the current."""
    arm = page.page.locator("#arm")
    before = page.page.evaluate("fismc.view")
    arm.focus()
    page.page.keyboard.press("ArrowRight")
    page.page.keyboard.press("ArrowUp")
    after = page.page.evaluate("fismc.view")
    assert after["yaw"] == pytest.approx(before["yaw"] + 0.1)
    assert after["pitch"] == pytest.approx(before["pitch"] + 0.1)
    label = arm.get_attribute("aria-label")
    assert label.startswith("The arm at t = 0.0 s: end effector at (")
    assert "mm apart; current 0.1 m/s along x. Arrow keys turn the view." in label


def test_each_slider_has_its_name_its_value_and_its_question_for_a_screen_reader(page):
    for name, label in (("Kp", "Kp, FISMC gain on [s^(2/3)]"), ("eps", "ε, boundary layer of sat")):
        slider = page.page.locator(f"#slider-{name}")
        assert slider.get_attribute("aria-label") == label
        question = page.page.locator("#" + slider.get_attribute("aria-describedby"))
        assert question.inner_text().startswith("Predict, then try: ")
    asked = page.page.evaluate("""() => Object.fromEntries([...document.querySelectorAll(
        ".slider input")].map((e) => [e.dataset.name, document.getElementById(
        e.getAttribute("aria-describedby")).textContent]))""")  # fmt: skip
    bank = {q.slider: q.text for q in QUESTIONS}  # every slider of case 5: all but sigma
    assert asked == {name: f"Predict, then try: {bank[name]}" for name in bank if name != "sigma"}
    assert page.page.locator("#slider-eps").get_attribute("aria-valuetext") == "0.3 rad/s"
    page.set_slider("Kp", 12)
    assert page.page.locator("#slider-Kp").get_attribute("aria-valuetext").startswith("12 ")


def test_the_run_downloads_as_csv_equal_to_simulate(page, rng):
    """The CSV the page downloads (time and every output, a row per 0.1 s) is the page's
    run to the bit, and that run is simulate's at the same settings within the run's own
    precision; the button hands it over as a file.

    The page's arithmetic (WebAssembly, another compiler) departs from the native
    library's at every step, not once at the start: ten times the spread of four starts
    moved by 1e-12 bounds it (measured: at most 2.3 times, s[4] at the lowest bounds; the
    observer's sign terms turn round-off into 1e-9 of z0)."""
    import csv
    import io

    rows = list(csv.reader(io.StringIO(page.page.evaluate("fismc.csv()"))))
    header, data = rows[0], np.array(rows[1:], dtype=float)
    own = page.page.evaluate("""() => { const r = fismc.result;
        return Object.keys(r.scenario.outputs).map((k) => Array.from(
            { length: r.rows }, (_, j) => r.data[j * r.ny + r.scenario.outputs[k]])); }""")
    c = case(5)
    response = simulate(c)
    moved = [simulate(c, x0=c.x0 * (1 + 1e-12 * rng.choice([-1, 1], c.x0.size)))
             for _ in range(4)]  # fmt: skip
    assert header[0] == "time" and set(header[1:]) == set(response.output_labels)
    assert data.shape == (3001, len(header)) and data[-1, 0] == 300.0
    np.testing.assert_array_equal(data[:, 1:].T, np.array(own))  # the page's run, exactly
    every = np.searchsorted(response.time, data[:, 0] - 1e-9)  # the same times
    np.testing.assert_allclose(response.time[every], data[:, 0], rtol=0, atol=1e-9)
    for j, label in enumerate(header[1:], start=1):
        row = response.output_labels.index(label)
        want = response.outputs[row, every]
        spread = max(np.abs(m.outputs[row, every] - want).max() for m in moved)
        # a signal zero in exact arithmetic (theta_d[3] ~ 1e-16) differs by round-off,
        # below the IK's tolerance of 1e-12
        allowed = max(10 * spread, RTOL * np.abs(want).max(), 1e-12)
        assert np.abs(data[:, j] - want).max() <= allowed, label
    with page.page.expect_download() as got:
        page.page.click("#csv")
    assert got.value.suggested_filename == "fismc_5.csv"


def test_the_page_plots_the_torque_of_the_chosen_joint(page):
    """The torque's plot draws the run's tau of the joint chosen: its canvas has ink, and
    choosing another joint redraws it from that joint's column."""

    def ink():
        return page.page.evaluate("""() => {
            const c = document.getElementById("torque"), g = c.getContext("2d");
            const d = g.getImageData(0, 0, c.width, c.height).data;
            let n = 0; for (let i = 0; i < d.length; i += 4) if (d[i + 3] && d[i] < 200) n++;
            return n; }""")  # fmt: skip

    first = ink()
    page.page.select_option("#joint", "1")
    second = ink()
    assert first > 100 and second > 100 and second != first  # another joint, another curve


def test_the_page_says_why_this_run_differs_from_the_paper(page):
    """Beside Table 3, "why" and a link to the reproduction page, in the folder: the five
    cases' Table 3, simulate's beside the paper's, and the fit that explains them."""
    why = page.page.locator("#why")
    why.locator("summary").click()
    text = why.inner_text()
    assert "offset of the measured point" in text and "5 %" in text
    page.page.click("#why a")
    page.page.wait_for_url("**/reproduction.html")
    for n in range(1, 6):
        for row, want in (("this model", table3_metrics(simulate(case(n)))),
                          ("the paper", PAPER_TABLE3[n])):  # fmt: skip
            cells = page.page.query_selector_all(f"tr[data-case='{n}'][data-row='{row}'] td")
            shown = {c.get_attribute("data-key"): c.get_attribute("data-value") for c in cells}
            _close_to({k: float(v) if v else None for k, v in shown.items()}, want)
    assert "F(1, 11) = 1.08" in page.page.inner_text("main")
    from axe_playwright_python.sync_playwright import Axe

    assert Axe().run(page.page).response["violations"] == []
    page.page.click("text=Back to the classroom page")
    page.wait_runs(1)
    assert page.refused == []


def test_a_log_slider_runs_the_values_it_shows(page):
    """The ε slider moves over its positions on a log scale (site.py's Slider.positions):
    its third position is 0.03 rad/s, shown so, and the run is simulate's at ε = 0.03."""
    eps = next(s for s in SLIDERS if s.name == "eps")
    assert eps.scale == "log" and eps.positions[2] == pytest.approx(0.03, rel=1e-12)
    page.set_slider("eps", 2)
    assert page.page.inner_text("label[for=slider-eps] output") == "0.03 rad/s"
    _close_to(page.table(), table3_metrics(simulate(case(5), params={"eps": eps.positions[2]})))


def test_a_case_without_observer_shows_no_E_d_and_the_paper_s_row(page):
    page.choose("2")
    shown = page.table()
    _close_to(shown, table3_metrics(simulate(case(2))))
    assert shown["E_d"] is None and page.table("paper")["E_d"] is None
    assert page.page.inner_text("#ours td[data-key=E_d]") == "—"
    assert "L" not in page.page.evaluate("[...document.querySelectorAll('.slider input')]"
                                         ".map(e => e.dataset.name)")  # fmt: skip
    page.choose("no_do")  # no row of the paper for the FISMC without DO on set B
    assert all(v is None for v in page.table("paper").values())


def test_the_3d_view_draws_the_arm_as_fismc_does(page, rng):
    arm = Manipulator(paper_arm())
    for _ in range(3):
        theta = rng.uniform(-np.pi, np.pi, 6)
        tubes = np.array(page.page.evaluate("t => window.fismc.tubes(t)", theta.tolist()))
        # the same modified D-H products in another order: a few ulps of metres
        np.testing.assert_allclose(tubes, arm_segments(arm, theta), rtol=0, atol=1e-12)


def _refusal(page, call):
    """The message ``window.fismc.simulate(...)`` throws for the arguments ``call``."""
    return page.page.evaluate(
        f"async () => {{ try {{ await window.fismc.simulate({call}); return null; }}"
        " catch (e) { return e.message; } }"
    )


def test_the_page_api_checks_its_arguments_as_the_python_api_does(page):
    """Every argument of the page's `fismc.simulate(key, settings, T)`, refused by name
    before anything runs, with the ranges and the words of the Python API's rules."""
    keys = ", ".join(page.page.evaluate("window.FISMC_SITE.scenarios.map(s => s.key)"))
    refusals = {
        "'5', {}, -1": "T must be a finite time > 0 in s, got -1",
        "'5', {}, NaN": "T must be a finite time > 0 in s, got null",
        "'5', {}, '10'": 'T must be a finite time > 0 in s, got "10"',
        "'9', {}, 10": f'scenario must be one of {keys}, got "9"',
        "'5', {kp: 3}, 10": 'scenario 5 has no parameter "kp"; its parameters are ',
        "'5', {Kp: [1, 2]}, 10": "Kp must be a finite number, got [1,2]",
        "'5', null, 10": "settings must be an object of parameter values, got null",
    }  # fmt: skip
    for call, message in refusals.items():
        assert _refusal(page, call).startswith(message), call
    for name, value in (("Kp", -5), ("eps", 0), ("L", -1)):
        with pytest.raises(ValueError) as python:  # the same rule, in Python's words
            simulate(case(5, T=1.0), params={name: value})
        allowed = str(python.value).split(" must be ")[1].split(", got")[0]
        assert _refusal(page, f"'5', {{{name}: {value}}}, 10") == (
            f"{name} must be {allowed}, got {value}"
        )
    huge = _refusal(page, "'5', {}, 1e6")
    assert re.fullmatch(r"T = 1000000 s would keep \d+ MiB of samples; the page keeps at most "
                        r"512 MiB: T up to \d+ s", huge), huge  # fmt: skip
    # a slider widened from a script still cannot give the law a value outside its range
    page.page.evaluate("document.querySelector('#slider-Kp').min = -10")
    page.set_slider("Kp", -5)
    status = page.page.evaluate("document.querySelector('#status').textContent")
    assert status == "Kp must be > 0, got -5"


def test_a_diverging_run_stops_with_a_message_that_keeps_the_samples(page):
    T = 30.0
    rows, message = page.page.evaluate(
        "async T => { const r = await window.fismc.simulate('5', {C1: 1e4}, T);"
        " return [r.rows, r.message]; }", T)  # fmt: skip
    found = re.fullmatch(r"the simulation diverged at t = ([\d.]+) s: state\.(\S+) = \S+ "
                         r"\(bound \S+\)", message)  # fmt: skip
    assert found, message
    t_stop, state = float(found.group(1)), found.group(2)
    # the rows before the step that left the bound are kept: one per 0.1 s up to it
    assert 0 < rows == int(t_stop / 0.1 + 1e-9) + 1 < int(T / 0.1) + 1
    with pytest.raises(RuntimeError) as caught:  # the same RK4 steps leave it at that step
        simulate(case(5, T=T), params={"C1": 1e4})
    assert f"diverged at t = {t_stop:.4f} s: state {state} = " in str(caught.value)


@pytest.fixture(scope="module")
def arm7():
    from .test_urdf_loops import STARTS
    from .urdf_arms import OWN

    return from_urdf(OWN["seven_function_arm"][0], q_start=STARTS["seven_function_arm"])


def test_the_page_of_a_urdf_arm_runs_its_case_draws_it_and_names_its_joints(
    browser, arm7, tmp_path_factory, rng
):
    if zig() is None:
        _unavailable(INSTALL_HINT)
    out = tmp_path_factory.mktemp("site7")
    build_site(out, ["5"], arm=arm7)
    page = Page(browser, out)
    try:
        _close_to(page.table(), table3_metrics(simulate(arm_case(5, arm7))))
        assert all(v is None for v in page.table("paper").values())  # not the paper's arm
        options = page.page.evaluate("[...document.querySelectorAll('#joint option')]"
                                     ".map(o => o.textContent)")  # fmt: skip
        assert options == [f"{i + 1}: {n}" for i, n in enumerate(arm7.joint_names)]
        # the paper's Table 3 is not this arm's: no row of it, nothing to explain
        assert page.page.query_selector("#why") is None
        assert not (out / "reproduction.html").exists()
        for theta in rng.uniform(-np.pi, np.pi, (3, 7)):
            tubes = np.array(page.page.evaluate("t => window.fismc.tubes(t)", theta.tolist()))
            np.testing.assert_allclose(tubes, arm_segments(arm7, theta), rtol=0, atol=1e-12)
        assert page.errors == []
    finally:
        page.close()


def test_without_zig_the_command_says_what_to_install(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr("fismc.web.zig", lambda: None)
    monkeypatch.setattr("fismc.web.site.zig", lambda: None)
    with pytest.raises(SystemExit) as stop:
        main(["web", "--out", str(tmp_path / "site")])
    assert stop.value.code == 2
    assert "pip install 'fismc[web]'" in capsys.readouterr().err
    assert not (tmp_path / "site").exists()
    with pytest.raises(RuntimeError, match=re.escape(INSTALL_HINT)):
        build_site(tmp_path / "site", ["5"])


def test_unknown_scenarios_are_refused_by_name(capsys):
    with pytest.raises(ValueError, match="scenarios must be among"):
        build_site("unused", ["6"])
    with pytest.raises(SystemExit):
        main(["web", "--out", "unused", "--scenarios", "5,7"])
    assert "scenarios must be among 1,2,3,4,5,fismc,pd,pid_smc,no_do" in capsys.readouterr().err


def test_the_page_names_no_address_outside_its_folder(site):
    for path in Path(site).rglob("*"):
        if path.suffix in (".html", ".js", ".css"):
            text = path.read_text()
            assert not re.search(r"(src|href)\s*=\s*[\"']?(https?:)?//", text), path
            assert "fetch(" not in text and "XMLHttpRequest" not in text, path


def _spread(c, rng, n=4, size=1e-12):
    """Table 3 of case ``c``, and how far (relative, the largest over its entries) it moves
    when the start moves by rounding-level amounts (``size`` relative, ``n`` random
    directions): the run's own precision. Case 1's observer chatters on set A's steps and
    turns any such perturbation (1e-14 or 1e-10 alike) into 1e-8 to 3e-7 relative; case 5
    moves by 1e-11 of E_x."""
    ref = table3_metrics(simulate(c))
    moved = [table3_metrics(simulate(c, x0=c.x0 * (1 + size * rng.choice([-1, 1], c.x0.size))))
             for _ in range(n)]  # fmt: skip
    keys = [k for k in KEYS if getattr(ref, k) is not None]
    return ref, max(abs(getattr(m, k) / getattr(ref, k) - 1) for m in moved for k in keys)


@pytest.mark.slow
def test_every_scenario_of_the_full_page_runs_as_simulate_does(browser, tmp_path_factory, rng):
    if zig() is None:
        _unavailable(INSTALL_HINT)
    out = tmp_path_factory.mktemp("full_site")
    assert main(["web", "--out", str(out / "site")]) == 0
    page = Page(browser, out / "site")
    try:
        for key, scenario in SCENARIOS.items():
            if page.page.input_value("#scenario") != key:
                page.choose(key)
            ref, spread = _spread(case(scenario.spec), rng)
            # the bound, or, for a run that is itself only that precise, a few times
            # the largest of its n moves (another sample of the same rounding noise)
            bound = max(RTOL, 4 * spread)
            shown = page.table()
            for k in KEYS:
                want = getattr(ref, k)
                assert (
                    (shown[k] is None) if want is None else (abs(shown[k] / want - 1) <= bound)
                ), (key, k, shown[k], want, bound)
        assert page.refused == [] and page.errors == []
    finally:
        page.close()


def test_every_slider_stays_in_its_parameters_range_and_reaches_the_paper_s_value():
    for slider in SLIDERS:
        for param in slider.params:
            low, high, low_open, high_open = BOUNDS[param.partition("[")[0]]
            assert slider.low > low or (slider.low == low and not low_open), slider.name
            assert slider.high < high or (slider.high == high and not high_open), slider.name
    for key, scenario in SCENARIOS.items():
        loop = case(scenario.spec).system
        params = {name: value for sub in loop.syslist for name, value in sub.params.items()}
        for slider in SLIDERS:
            for param in slider.params:
                base, _, index = param.partition("[")
                if base in params:
                    value = np.ravel(params[base])[int(index.rstrip("]") or 0)]
                    assert slider.low <= value <= slider.high, (key, param, value)


# --- the lesson's page: compare, save, zoom, stay responsive, every person -----------
SVG = "{http://www.w3.org/2000/svg}"
FAINT = "0.4"  # the compared run's lines' opacity (draw.js)


def _svg(page, plot):
    """The plot ``plot`` as the page saves it in SVG, parsed."""
    import xml.etree.ElementTree as ET

    return ET.fromstring(page.page.evaluate("id => fismc.svg(id)", plot))


def _curves(root, colour, faint=False):
    """The vertices (x, y) of each data line stroked in ``colour`` (``faint``: the
    compared run's); a grid line or a legend's sample has two."""
    curves = []
    for path in root.iter(SVG + "path"):
        if path.get("stroke") != colour or (path.get("opacity") == FAINT) != faint:
            continue
        vertices = re.findall(r"[ML](-?[\d.]+) (-?[\d.]+)", path.get("d"))
        if len(vertices) > 2:
            curves.append(np.array(vertices, dtype=float))
    return curves


def _time_ticks(root):
    """The time axis' tick labels of a plot's SVG (centred, below the frame)."""
    texts = [t for t in root.iter(SVG + "text") if t.get("text-anchor") == "middle"]
    return sorted(float(t.text) for t in texts if re.fullmatch(r"[\d.]+", t.text))


def _error_x(response):
    """e_x in mm at the page's samples (0.1 s) of a `simulate` response."""
    p, pd = signal(response, "p"), signal(response, "p_d")
    every = np.searchsorted(response.time, np.arange(0, response.time[-1] + 1e-9, 0.1) - 1e-9)
    return 1000 * (p[0] - pd[0])[every]


def _affine(u, v):
    """The least-squares map v = a + b u and its largest residual."""
    (a, b), *_ = np.linalg.lstsq(np.c_[np.ones_like(u), u], v, rcond=None)
    return a, b, np.abs(a + b * u - v).max()


def test_a_plot_saved_as_svg_draws_the_run_s_samples_where_the_axes_say(page):
    """The SVG of the errors' plot has one vertex per sample of e_x, at x affine in the
    time and y affine in e_x (to the 0.01 px the SVG is written with); zoomed to 100-200
    s by the typed window, the vertices are that window's (one either side) and its time
    ticks 100, 120, ..., 200, in every time plot."""
    e_x = _error_x(simulate(case(5)))
    (curve,) = _curves(_svg(page, "errors"), "#1f77b4")
    assert len(curve) == len(e_x) == 3001
    t = 0.1 * np.arange(3001)
    a, slope, worst = _affine(t, curve[:, 0])
    assert slope > 0 and worst <= 0.006
    a, slope, worst = _affine(e_x, curve[:, 1])
    assert slope < 0 and worst <= 0.006  # up is -y on a screen
    page.page.fill("#from", "100")
    page.page.fill("#to", "200")
    page.page.press("#to", "Tab")  # a typed value applies on change
    assert page.page.evaluate("fismc.window") == [100, 200]
    (curve,) = _curves(_svg(page, "errors"), "#1f77b4")
    assert len(curve) == 2001 - 999 + 1  # samples 999..2001: the window and one either side
    assert _affine(e_x[999:2002], curve[:, 1])[2] <= 0.006  # y rescaled to the window
    for plot in ("errors", "disturbance", "torque"):
        assert _time_ticks(_svg(page, plot)) == [100, 120, 140, 160, 180, 200], plot


def test_each_plot_downloads_as_png_and_svg(page, tmp_path):
    """Each plot's buttons save it: the PNG has the canvas' pixels (same size, same ink),
    the SVG is the page's drawing of it."""
    import matplotlib.image

    for plot in ("errors", "disturbance", "torque", "arm"):
        with page.page.expect_download() as got:
            page.page.click(f"button[data-plot={plot}][data-format=png]")
        assert got.value.suggested_filename == f"fismc_5_{plot}.png"
        path = tmp_path / f"{plot}.png"
        got.value.save_as(path)
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        image = matplotlib.image.imread(path)
        size, ink = page.page.evaluate("""id => { const c = document.getElementById(id);
            const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
            let n = 0; for (let i = 0; i < d.length; i += 4) if (d[i + 3] && d[i] < 200) n++;
            return [[c.height, c.width], n]; }""", plot)  # fmt: skip
        assert list(image.shape[:2]) == size
        assert ((image[..., 3] > 0) & (image[..., 0] < 200 / 255)).sum() == ink > 100
        with page.page.expect_download() as got:
            page.page.click(f"button[data-plot={plot}][data-format=svg]")
        assert got.value.suggested_filename == f"fismc_5_{plot}.svg"
        got.value.save_as(tmp_path / f"{plot}.svg")
        drawn = page.page.evaluate("id => fismc.svg(id)", plot)
        assert (tmp_path / f"{plot}.svg").read_text() == drawn


def test_the_previous_or_a_pinned_run_is_compared_on_every_plot_and_in_table_3(page):
    """After a slider moves, Table 3 has the previous run's row (simulate's at the old
    value) and every plot its lines, faint, on the same axes; a pinned run stays the
    compared one while sliders move; unticked, the comparison goes."""
    base = simulate(case(5))
    page.set_slider("Kp", 12)
    assert page.page.inner_text("#other th") == "previous run: Kp = 10"
    _close_to(page.table("other"), table3_metrics(base))
    kp_12 = simulate(case(5), params={"Kp": 12.0})
    _close_to(page.table(), table3_metrics(kp_12))
    errors = _svg(page, "errors")
    (now,) = _curves(errors, "#1f77b4")
    (before,) = _curves(errors, "#1f77b4", faint=True)
    a, b, _ = _affine(_error_x(kp_12), now[:, 1])  # the axes' map, from this run's line
    np.testing.assert_allclose(before[:, 1], a + b * _error_x(base), rtol=0, atol=0.006)
    page.page.focus("#time")
    page.page.keyboard.press("End")  # the arm at the run's end, with the traces so far
    for plot, colour in (("disturbance", "#222"), ("torque", "#2ca02c"), ("arm", "#ff7f0e")):
        assert len(_curves(_svg(page, plot), colour, faint=True)) == 1, plot
    page.page.click("#pin")
    assert page.page.get_attribute("#pin", "aria-pressed") == "true"
    page.set_slider("Kp", 14)
    page.set_slider("C1", 8)
    assert page.page.inner_text("#other th") in ("pinned run: Kp = 12, C1 = 4",
                                                  "pinned run: C1 = 4, Kp = 12")  # fmt: skip
    _close_to(page.table("other"), table3_metrics(kp_12))
    page.page.click("#pin")  # unpinned: the previous run again
    assert page.page.inner_text("#other th") == "previous run: C1 = 4"
    page.page.uncheck("#overlay")
    assert page.page.is_hidden("#other")
    assert _curves(_svg(page, "errors"), "#1f77b4", faint=True) == []


def test_the_time_axis_zooms_and_pans_with_keys_and_pointer(page):
    window = lambda: page.page.evaluate("fismc.window")  # noqa: E731
    page.page.focus("#errors")
    page.page.keyboard.press("+")  # half the window, about its centre
    assert window() == [75, 225]
    page.page.keyboard.press("ArrowRight")  # a fifth of it later
    assert window() == pytest.approx([105, 255])
    page.page.keyboard.press("-")  # twice as long: past the run's end, so cut there
    assert window() == pytest.approx([30, 300])
    page.page.keyboard.press("0")
    assert window() == [0, 300]
    page.page.keyboard.press("+")
    box = page.page.locator("#errors").bounding_box()
    frame = page.page.evaluate("document.getElementById('errors').frame")
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.page.mouse.move(x, y)
    page.page.mouse.down()
    page.page.mouse.move(x - 100, y, steps=4)  # dragged left: later times come in
    page.page.mouse.up()
    assert window() == pytest.approx([75 + 150 * 100 / frame["w"], 225 + 150 * 100 / frame["w"]])
    t0, t1 = window()
    frame = page.page.evaluate("document.getElementById('errors').frame")  # its new margin
    under = t0 + (x - box["x"] - frame["left"]) / frame["w"] * (t1 - t0)
    page.page.mouse.move(x, y)
    page.page.keyboard.down("Control")
    page.page.mouse.wheel(0, -100)  # ctrl + wheel (a pinch): zoom about the pointer
    page.page.keyboard.up("Control")
    page.page.wait_for_function(f"fismc.window[1] - fismc.window[0] < {t1 - t0 - 1}")
    z0, z1 = window()
    assert z1 - z0 == pytest.approx((t1 - t0) * np.exp(-0.5))
    assert z0 + (under - t0) / (t1 - t0) * (z1 - z0) == pytest.approx(under)  # stays put
    page.page.dblclick("#errors")
    assert window() == [0, 300]
    page.page.fill("#to", "100")
    page.page.press("#to", "Tab")
    assert window() == [0, 100]
    page.page.fill("#from", "200")  # a window that ends before it starts is refused, by name
    page.page.press("#from", "Tab")
    assert window() == [0, 100]
    assert page.page.inner_text("#status") == (
        "The time shown must run from a time to a later one within 0-300 s, got 200 to 100 s."
    )


def test_the_page_answers_its_input_within_100_ms_while_a_run_goes_on(page):
    """A 3000-s run (about 1.5 s here) steps in slices between which the page handles
    its input: every key pressed during it is handled within 100 ms of its arrival (run
    in one call, the page answered after the whole run). Slicing changes nothing: the
    run is the one made with no input, to the bit; and a slider moved during a run of
    the page replaces it (one run completes, at the new value)."""
    page.page.evaluate("""() => {
        window._late = []; window._done = false;
        document.addEventListener("keydown", (ev) => {
            if (!window._done) window._late.push(performance.now() - ev.timeStamp); }, true);
        window._run = fismc.simulate("5", {Kp: 11}, 3000)
            .then((r) => { window._done = true; return r; }); }""")  # fmt: skip
    page.page.focus("#from")
    while not page.page.evaluate("window._done"):
        page.page.keyboard.press("Shift")
    late = page.page.evaluate("window._late")
    assert len(late) >= 5 and max(late) < 100, (len(late), max(late))
    same = page.page.evaluate("""async () => {
        const a = await window._run, b = await fismc.simulate("5", {Kp: 11}, 3000);
        return a.rows === b.rows && a.data.every((v, i) => Object.is(v, b.data[i])); }""")
    assert same
    done = page.runs()
    page.page.evaluate("""async () => {  // Kp = 5 as soon as the run at Kp = 3 has begun
        const kp = document.getElementById("slider-Kp"), status = document.getElementById("status");
        kp.value = 3; kp.dispatchEvent(new Event("input"));
        while (!/^Running\\.\\.\\. \\d+ %$/.test(status.textContent))
            await new Promise((r) => setTimeout(r, 0));
        kp.value = 5; kp.dispatchEvent(new Event("input")); }""")
    page.wait_runs(done + 1)
    page.page.wait_for_timeout(300)
    assert page.runs() == done + 1  # the run at Kp = 3 was replaced
    _close_to(page.table(), table3_metrics(simulate(case(5), params={"Kp": 5.0})))


def _overlap(a, b):
    """Whether boxes [x, y, w, h] share any point."""
    return a[0] < b[0] + b[2] and b[0] < a[0] + a[2] and a[1] < b[1] + b[3] and b[1] < a[1] + a[3]


def test_the_arm_view_s_labels_never_overlap_as_it_turns(page):
    """Turned all the way round at seven pitches (its arrow keys, sent in the page), the
    labels of the axes and the current never overlap; drawn where they point (right of
    their tips), they do at some views."""
    views = page.page.evaluate("""() => {
        const arm = document.getElementById("arm"), seen = [];
        const press = (key) => arm.dispatchEvent(new KeyboardEvent("keydown", { key }));
        for (let pitch = 0; pitch < 7; pitch++) {
            for (let turn = 0; turn < 16; turn++) {
                seen.push(fismc.labels);
                for (let i = 0; i < 4; i++) press("ArrowRight");
            }
            for (let i = 0; i < 5; i++) press("ArrowDown");
        }
        return seen; }""")  # fmt: skip
    naive = 0
    for labels in views:
        assert len(labels) == 4  # x, y, z and the current
        boxes = [label["box"] for label in labels]
        for i in range(4):
            for j in range(i):
                assert not _overlap(boxes[i], boxes[j]), (labels[i], labels[j])
        at_tips = [[lab["x"] + 4, lab["y"] - 7, lab["box"][2], 14] for lab in labels]
        naive += any(_overlap(at_tips[i], at_tips[j]) for i in range(4) for j in range(i))
    assert len(views) == 112 and naive > 0, naive
    assert len({str(v[0]["box"]) for v in views}) > 50  # the view did turn


@pytest.mark.parametrize("width", [390, 1280])
def test_the_page_passes_axe_core_s_accessibility_rules(browser, site, width):
    """axe-core (Deque's engine, every rule of its default set: WCAG 2.x A and AA and
    best practices) finds no violation of any impact, with the comparison row, the
    "why" text and a log plot shown, on a phone and on a laptop."""
    from axe_playwright_python.sync_playwright import Axe

    page = Page(browser, site, width=width)
    try:
        page.set_slider("Kp", 12)
        page.page.click("#why summary")
        page.page.check("#logd")
        results = Axe().run(page.page)
        violations = [(v["id"], v["impact"], [n["target"] for n in v["nodes"]])
                      for v in results.response["violations"]]  # fmt: skip
        assert violations == []
        assert page.errors == []
    finally:
        page.close()


def test_every_control_is_reached_and_worked_with_the_keyboard_alone(page):
    """Tab reaches every control of the page once, in the page's order; each then does
    its work from the keyboard: a slider's arrow reruns at its next value, the scenario
    menu's arrow chooses the next, Space pins the run and unticks the comparison, Enter
    opens "why", downloads the CSV and plays the arm."""
    describe = """() => { const e = document.activeElement;
        return e.id || (e.dataset.plot ? `${e.dataset.plot}.${e.dataset.format}` : e.tagName); }"""
    controls = page.page.evaluate("""() => [...document.querySelectorAll(
        "select, input, button, summary, [tabindex='0']")].map((e) =>
        e.id || (e.dataset.plot ? `${e.dataset.plot}.${e.dataset.format}` : e.tagName))""")
    reached = []
    for _ in range(len(controls) + 2):
        page.page.keyboard.press("Tab")
        reached.append(page.page.evaluate(describe))
    first = reached.index(controls[0])
    assert reached[first : first + len(controls)] == controls
    assert {"scenario", "slider-Kp", "run", "pin", "overlay", "from", "errors.svg", "SUMMARY",
            "errors", "arm", "time", "play"} <= set(controls)  # fmt: skip
    done = page.runs()
    page.page.focus("#slider-Kp")
    page.page.keyboard.press("ArrowRight")  # one step: Kp 10 -> 11
    page.wait_runs(done + 1)
    _close_to(page.table(), table3_metrics(simulate(case(5), params={"Kp": 11.0})))
    page.page.focus("#pin")
    page.page.keyboard.press("Space")
    assert page.page.get_attribute("#pin", "aria-pressed") == "true"
    page.page.focus("#overlay")
    page.page.keyboard.press("Space")
    assert page.page.is_hidden("#other")
    page.page.focus("#why summary")
    page.page.keyboard.press("Enter")
    assert page.page.evaluate("document.getElementById('why').open")
    page.page.focus("#csv")
    with page.page.expect_download() as got:
        page.page.keyboard.press("Enter")
    assert got.value.suggested_filename == "fismc_5.csv"
    page.page.focus("#play")
    page.page.keyboard.press("Enter")
    assert page.page.inner_text("#play") == "Pause"
    page.page.keyboard.press("Enter")
    assert page.page.inner_text("#play") == "Play"
    done = page.runs()
    page.page.focus("#scenario")
    page.page.keyboard.press("ArrowDown")  # case 5 -> the next in the menu
    page.wait_runs(done + 1)
    assert page.page.input_value("#scenario") != "5"
