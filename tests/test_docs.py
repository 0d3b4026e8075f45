"""The documentation site (``docs/``, extra ``[docs]``): it builds with warnings as errors,
and every public callable of fismc is in its API reference.

.ci/run builds the site (its notebooks executed) and sets FISMC_DOCS_BUILD to the folder;
elsewhere the test builds it here, without executing the notebooks.
"""

import importlib
import inspect
import os
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

import fismc

DOCS = Path(__file__).resolve().parents[1] / "docs"


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    built = os.environ.get("FISMC_DOCS_BUILD")
    if built:
        return Path(built)
    pytest.importorskip("sphinx", reason="the documentation needs the [docs] extra")
    out = tmp_path_factory.mktemp("docs")
    command = [sys.executable, "-m", "sphinx", "-W", "-q", "-b", "html", "-D",
               "nb_execution_mode=off", str(DOCS), str(out)]  # fmt: skip
    done = subprocess.run(command, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-3000:]
    return out


def _apigen():
    """docs/apigen.py, which needs Sphinx (the ``[docs]`` extra)."""
    pytest.importorskip("sphinx", reason="the documentation needs the [docs] extra")
    sys.path.insert(0, str(DOCS))
    try:
        import apigen
    finally:
        sys.path.remove(str(DOCS))
    return apigen


def _documented(site):
    """The objects the site's inventory names (``py:`` domains), imported."""
    from sphinx.util.inventory import InventoryFile

    inventory = InventoryFile.loads((site / "objects.inv").read_bytes(), uri="").data
    names = [n for kind, entries in inventory.items() if kind.startswith("py:") for n in entries]
    found = {}
    for name in names:
        module, _, attr = name.rpartition(".")
        try:
            found[id(getattr(importlib.import_module(module), attr))] = name
        except (ImportError, AttributeError, ValueError):
            continue  # a method, a module: named by their class or page
    return found


@pytest.mark.slow
def test_every_public_callable_is_in_the_api_reference(site):
    documented = _documented(site)
    missing = []
    for module in ["fismc", *(m.name for m in pkgutil.walk_packages(fismc.__path__, "fismc."))]:
        if any(part.startswith("_") for part in module.split(".")):
            continue  # the inside: not in the reference (below)
        mod = importlib.import_module(module)
        for name in getattr(mod, "__all__", []):
            obj = getattr(mod, name)
            if (callable(obj) or inspect.isclass(obj)) and id(obj) not in documented:
                missing.append(f"{module}.{name}")
    assert missing == []
    # no module of the inside is in it
    from sphinx.util.inventory import InventoryFile

    inventory = InventoryFile.loads((site / "objects.inv").read_bytes(), uri="").data
    inside = sorted(n for entries in inventory.values() for n in entries
                    if n.startswith("fismc.") and any(p.startswith("_") and p != "__init__"
                                                      for p in n.split(".")[1:-1]))  # fmt: skip
    assert inside == []
    # and each is on a page that renders its docstring
    page = (site / "api" / "fismc.systems.cases.html").read_text()
    assert "The paper’s case" in page or "The paper's case" in page


@pytest.mark.slow
def test_the_blocks_page_tables_every_block_from_the_code(site):
    page = (site / "blocks.html").read_text()
    for factory in ("reference_block", "plant_block", "observer_block", "fismc_block",
                    "pd_block", "pid_smc_block", "sensor_block"):  # fmt: skip
        assert f"{factory}(" in page
    assert "d_hat[6]" in page and "current_velocity" in page


def test_the_reference_reads_by_task_with_every_public_name_once(site):
    """The API index groups the packages' public names by task (docs/apigen.py's TASKS),
    each once with its summary; `grouped` refuses a name under no title or two."""
    import html
    import re

    apigen = _apigen()
    groups = apigen.grouped()
    text = html.unescape(re.sub(r"<[^>]+>", "", (site / "api" / "index.html").read_text()))
    titles = [title for title, _ in groups]
    assert [t for t in titles if t in text] == titles
    text = text[text.index(titles[0]) : text.index("Every public module#")]  # the index itself
    for title, entries in groups:
        for name, _, package in entries:
            assert text.count(f"{package}.{name} –") + text.count(f"{package}.{name}\n") == 1, (
                title, name)  # fmt: skip
    named = [(p, n) for _, entries in groups for n, _, p in entries]
    assert len(named) == len(set(named))
    assert "fismc.systems.simulate – Simulate a system" in text


def test_a_public_name_under_no_task_or_two_stops_the_build(monkeypatch):
    apigen = _apigen()
    tasks = apigen.TASKS
    without = tuple(t for t in tasks if t[0] != "Linearisation")
    monkeypatch.setattr(apigen, "TASKS", without)
    with pytest.raises(ValueError, match=r"fismc.systems.linearize is under 0 titles"):
        apigen.grouped()
    twice = (*tasks, ("Again", "fismc.systems", ("simulate",)))
    monkeypatch.setattr(apigen, "TASKS", twice)
    with pytest.raises(ValueError, match=r"fismc.systems.simulate is under 2 titles"):
        apigen.grouped()


def test_the_site_reads_offline_with_no_raw_tex(site):
    """No page loads a script or stylesheet from the network (MathJax from a CDN showed raw
    TeX offline: the equations are written in Unicode now), and no rendered text holds TeX."""
    import html
    import re

    for page in sorted(site.rglob("*.html")):
        text = page.read_text()
        remote = re.findall(r'<(?:script|link)[^>]+(?:src|href)="(https?://[^"]+)"', text)
        assert remote == [], (page.name, remote)
        body = html.unescape(re.sub(r"<script.*?</script>|<[^>]+>", "", text, flags=re.S))
        tex = re.findall(r"\$\$|\\\(|\\\[|\\(?:sqrt|frac|omega|lambda|sum|int|dot|hat)\b", body)
        assert tex == [], (page.name, tex[:5])


def test_every_section_is_in_the_top_bar_on_a_laptop(site):
    """The site's top bar names its five sections, "The classroom" among them, with no
    "More" menu, from 1024 px up (it hid the classroom under "More" at 1280 px)."""
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright: the [test] extra")
    from fismc.web.browser import NO_CHROMIUM, chromium, launch

    if chromium() is None:
        if os.environ.get("FISMC_REQUIRE_BROWSER"):
            pytest.fail(f"FISMC_REQUIRE_BROWSER is set but {NO_CHROMIUM}")
        pytest.skip(NO_CHROMIUM)
    with sync_api.sync_playwright() as p:
        browser = launch(p)
        try:
            for width in (1024, 1280, 1920):
                page = browser.new_page(viewport={"width": width, "height": 800})
                page.goto((site / "index.html").resolve().as_uri())
                shown = page.evaluate("""() => [...document.querySelectorAll(
                    ".bd-header .navbar-header-items__center .navbar-nav > li")]
                    .filter((li) => li.getBoundingClientRect().width > 0)
                    .map((li) => li.innerText.trim())""")  # fmt: skip
                assert shown == ["Getting started", "Using fismc", "The classroom",
                                 "The paper", "Reference"], (width, shown)  # fmt: skip
                page.close()
        finally:
            browser.close()
