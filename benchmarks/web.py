"""The classroom page's speed: a 300-s run of case 5 in headless Chromium against
`simulate` (fused, compiled natively) in this process, and what building the page costs.

Prints: the time to build the whole page and its size (its WebAssembly modules cached
after the first build); the page's load, from opening it to its first run shown (the
page's scripts, the module compiled, case 5 run and drawn); the browser's first run (V8
compiles the module's hot code then); the median of ``--runs`` runs at distinct gains
(Kp = 10, 10.5, ...; a repeated input would time the same work) in the browser, as the
page waits for it (stepped in slices, yielding to its input between them) and the
computing alone, against `simulate` and their ratio; and the slowest answer to a key
pressed during a 3000-s run. Issue 26 asks for "well under a second" in the browser,
issue 40 for input answered within 100 ms during a run.

Run: ``python benchmarks/web.py [--runs N]`` (needs the [web] extra, playwright and a
Chromium on PATH).
"""

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from playwright.sync_api import sync_playwright

from fismc.systems import case, simulate
from fismc.web import build_site
from fismc.web.browser import launch

RUN = """async kp => {
    const r = await fismc.simulate('5', {Kp: kp}, 300); return [r.seconds, r.busy]; }"""
#: A 3000-s run started; the delay of every key the page handles until it ends, ms.
LATENCY = """() => { window._late = []; window._done = false;
    document.addEventListener("keydown", (ev) => {
        if (!window._done) window._late.push(performance.now() - ev.timeStamp); }, true);
    fismc.simulate("5", {Kp: 11}, 3000).then(() => { window._done = true; }); }"""


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=7)
    args = parser.parse_args()
    gains = [10.0 + 0.5 * k for k in range(args.runs + 1)]  # the first: the page's default
    c = case(5)
    simulate(c)  # the fused library, built or loaded once
    native = []
    for kp in gains[1:]:
        start = time.perf_counter()
        simulate(c, params={"Kp": kp})
        native.append(time.perf_counter() - start)
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        build_site(tmp)  # every scenario: the page fismc web writes
        built = time.perf_counter() - start
        size = sum(f.stat().st_size for f in Path(tmp).rglob("*") if f.is_file())
        with sync_playwright() as p:
            browser = launch(p)
            page = browser.new_page()
            start = time.perf_counter()
            page.goto(Path(tmp, "index.html").as_uri())
            page.wait_for_function("(+document.body.dataset.runs || 0) >= 1", polling=5)
            load = time.perf_counter() - start
            first = page.evaluate("window.fismc.result.seconds")  # the page's own, Kp = 10
            inside = [page.evaluate(RUN, kp) for kp in gains[1:]]
            page.evaluate(LATENCY)
            page.focus("#from")
            while not page.evaluate("window._done"):
                page.keyboard.press("Shift")
            late = page.evaluate("window._late")
            browser.close()
    web = statistics.median(r[0] for r in inside)
    busy = statistics.median(r[1] for r in inside)
    here = statistics.median(native)
    print(f"build the whole page:     {built:5.1f} s, {size / 1e6:.1f} MB (modules cached "
          "after the first build)")  # fmt: skip
    print(f"the page's load to its first run shown: {load:.2f} s")
    print(f"300 s of case 5, browser: {web:.3f} s median of {args.runs}, {busy:.3f} s of it "
          f"computing (first run {first:.3f} s)")  # fmt: skip
    print(f"300 s of case 5, simulate: {here:.3f} s median (fused, native)")
    print(f"browser / simulate: {web / here:.2f}x (computing alone {busy / here:.2f}x)")
    print(f"keys during a 3000-s run: {len(late)} answered, the slowest in {max(late):.1f} ms")


if __name__ == "__main__":
    main()
