"""The classroom page's speed: a 300-s run of case 5 in headless Chromium against
`simulate` (fused, compiled natively) in this process, and what building the page costs.

Prints: the time to build the whole page and its size (its WebAssembly modules cached
after the first build), the browser's first run (V8 compiles the module's hot code
then), and the median of ``--runs`` runs at distinct gains (Kp = 10, 10.5, ...; a
repeated input would time the same work) in the browser and in `simulate`, and their
ratio. Issue 26 asks for "well under a second" in the browser.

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

RUN = "async kp => (await window.fismc.simulate('5', {Kp: kp}, 300)).seconds"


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
            page.goto(Path(tmp, "index.html").as_uri())
            page.wait_for_function("(+document.body.dataset.runs || 0) >= 1")
            first = page.evaluate("window.fismc.result.seconds")  # the page's own, Kp = 10
            inside = [page.evaluate(RUN, kp) for kp in gains[1:]]
            browser.close()
    web, here = statistics.median(inside), statistics.median(native)
    print(f"build the whole page:     {built:5.1f} s, {size / 1e6:.1f} MB (modules cached "
          "after the first build)")  # fmt: skip
    print(f"300 s of case 5, browser: {web:.3f} s median of {args.runs} (first run {first:.3f} s)")
    print(f"300 s of case 5, simulate: {here:.3f} s median (fused, native)")
    print(f"browser / simulate: {web / here:.2f}x")


if __name__ == "__main__":
    main()
