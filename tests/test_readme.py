"""Every code block of the README and of the documentation's pages runs as documented: the
horizon, the settings, the files.

The Python blocks of a page run in order in one namespace, as a reader pastes them, at
the horizons they state. The shell blocks run, command by command, in a folder of their
own (the set-up block is the CI's own, checked against ``.ci/run``). The numbers the
pages quote from ``examples/saturation.py`` are what the script prints.
"""

import contextlib
import io
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import control as ct
import numpy as np
import pytest

from fismc.analysis import signal
from fismc.blocks.controller_io import ERRORS_AND_ESTIMATE, compiled_controller, gains

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = ROOT / "docs"
#: The pages with code to run, in the order their Python blocks are numbered.
PAGES = [README] + [DOCS / f"{name}.md" for name in (
    "getting-started", "blocks", "simulation", "own-controller", "studies", "fmi",
    "classroom", "reproduction", "errors", "own-arm")]  # fmt: skip
#: Everything a user reads: the README and every page of the documentation.
TEXT = " ".join(" ".join(p.read_text().split()) for p in [README, *sorted(DOCS.glob("*.md"))])


def page_blocks(language, page):
    return re.findall(rf"```{language}\n(.*?)```", page.read_text(), re.S)


def blocks(language):
    """``(page, code)`` of every block of ``language``, page by page."""
    return [(page, code) for page in PAGES for code in page_blocks(language, page)]


@pytest.fixture(scope="module")
def after(tmp_path_factory):
    """The pages' Python blocks, run in order, a namespace per page, in a folder of their own.

    ``after[n]`` is the namespace as block n (from 1) left it, and what it printed.
    """
    folder = tmp_path_factory.mktemp("readme")
    namespaces, snapshots, previous = {}, {}, Path.cwd()
    os.chdir(folder)
    try:
        for number, (page, code) in enumerate(blocks("python"), 1):
            names = namespaces.setdefault(page, {})  # one namespace per page
            printed = io.StringIO()
            with contextlib.redirect_stdout(printed):
                exec(compile(code, f"{page.name}, Python block {number}", "exec"), names)
            snapshots[number] = {**names, "printed": printed.getvalue(), "folder": folder}
    finally:
        os.chdir(previous)
    return snapshots


def test_the_readme_is_what_a_first_visit_needs():
    assert README.stat().st_size < 8 * 1024
    assert page_blocks("python", README) == []  # the examples are on the pages


def test_the_pages_have_the_blocks_these_tests_check():
    python = [code for _, code in blocks("python")]
    assert len(python) == 9
    assert "simulate(loop, 300.0" in python[0] and "simulate(loop, 300.0" in python[1]
    assert "case(5, T=60.0)" in python[2] and "case(spec, T=10.0)" in python[3]
    assert "bounds=" in python[4] and "computed_torque" in python[5]
    assert "discretize(" in python[6]
    assert "case(5, T=60.0)" in python[7] and "arm_case(5, arm, T=60.0)" in python[8]


def test_your_own_arm_from_its_urdf_tracks_as_the_page_says(after):
    printed = after[9]["printed"]
    assert printed.startswith("7 ('shoulder_yaw', 'shoulder_pitch', 'upper_roll') [400. 400. 250.]")
    # the page quotes these figures
    assert "E_t = 0.0011 m, after 10 s: 5.9 um" in printed
    assert "error of 5.9 µm" in TEXT and "E_t = 1.1 mm" in TEXT


def test_the_loop_from_blocks_runs_its_300_s(after):
    first = after[1]
    assert first["response"].time[-1] == pytest.approx(300.0) and first["response"].success
    assert first["printed"].startswith("Table3Row(E_x=")
    assert first["x0"].shape == (first["loop"].nstates,)


def test_the_saturation_example_clips_and_still_tracks(after):
    r = after[2]["response"]
    assert r.time[-1] == pytest.approx(300.0) and r.success
    tau, command = signal(r, "tau"), signal(r, "tau_cmd")
    assert np.abs(tau).max() <= 2.08e4
    clipped = np.any(np.abs(command) > 2.08e4, axis=0)
    # the README: clipped for 1.9 s around t = 31 s, then back below 0.1 mm
    assert 0.0 < clipped.sum() * 0.1 < 5.0
    assert 25.0 < r.time[clipped].min() and r.time[clipped].max() < 40.0
    error = np.linalg.norm(signal(r, "p") - signal(r, "p_d"), axis=0)
    assert error[r.time >= 45.0].max() < 1e-4


def test_the_batch_and_the_linearisation_run(after):
    runs, lin = after[3]["runs"], after[3]["lin"]
    assert len(runs) == 3 and all(run.time[-1] == pytest.approx(60.0) for run in runs)
    assert all(run.success for run in runs)
    assert isinstance(lin, ct.StateSpace) and lin.nstates == after[3]["c"].system.nstates


def test_your_own_controller_runs_fused_for_its_10_s(after):
    response = after[4]["response"]
    assert response.time[-1] == pytest.approx(10.0) and response.success
    assert "integral[0]" in response.output_labels
    assert np.all(np.isfinite(signal(response, "p")))


def test_a_law_of_ones_own_declares_its_own_ranges(after):
    model = after[5]["model"]
    assert model.bounds == {"Ki": (0.0, 10.0, False, False)}
    block = after[4]["pid_block"]
    with pytest.raises(ValueError, match=r"Ki must be in \[0, 10\], got \[20\. "):
        compiled_controller(
            model,
            6,
            "controller",
            ("integral",),
            ("integral",),
            gains(6, C1=4.0, C2=4.0, Ki=20.0),
            {"Fu": ERRORS_AND_ESTIMATE},
        )
    assert block(after[5]["arm"], Ki=-1.0).params["Ki"][0] == -1.0  # its own law: no range


def test_the_computed_torque_and_the_digital_controller_run(after):
    ct_run = after[6]["ct_run"]
    assert ct_run.time[-1] == pytest.approx(10.0) and ct_run.success
    run = after[7]["run"]
    assert run.time[-1] == pytest.approx(60.0) and run.success
    assert run.options.dt == 0.01 and run.blocks["controller"] == "fused"


def test_the_cosimulation_with_the_plant_fmu_runs_its_60_s(after):
    response = after[8]["response"]
    assert response.time[-1] == pytest.approx(60.0) and response.success
    assert (after[8]["folder"] / "plant.fmu").is_file()
    assert np.all(np.isfinite(signal(response, "p")))


def commands(block):
    """The commands of a shell block, continuation lines joined."""
    return [line for line in block.replace("\\\n", " ").splitlines() if line.strip()]


def test_the_setup_block_is_what_ci_runs():
    setup, main = page_blocks("bash", README)[:2]
    assert page_blocks("bash", DOCS / "getting-started.md")[:2] == [setup, main]
    assert 'pip install -e ".[test,web]"' in setup and "python -m pytest" in setup
    assert main.strip() == "fismc reproduce --out out/"
    ci = (ROOT / ".ci" / "run").read_text()
    assert "pip install" in ci and '-e ".[test,web]"' in ci and "-m pytest" in ci
    assert "-c .ci/lowest.txt" in ci  # and the fast suite at the lower bounds


SETUP = page_blocks("bash", README)[0]
SHELL = list(dict.fromkeys(line for _, block in blocks("bash") if block != SETUP
                           for line in commands(block)))  # fmt: skip


def test_the_shell_blocks_after_the_setup_are_fismc_commands():
    assert len(SHELL) >= 5 and all(shlex.split(line)[0] == "fismc" for line in SHELL)


@pytest.mark.slow
@pytest.mark.parametrize("line", SHELL)
def test_every_shell_command_runs_as_written(line, tmp_path):
    # one command a test, so that the workers share them; each in a folder of its own
    done = subprocess.run([sys.executable, "-m", "fismc.cli", *shlex.split(line)[1:]],
                          cwd=tmp_path, capture_output=True, text=True)  # fmt: skip
    assert done.returncode == 0, f"{line}\n{done.stderr}"


@pytest.mark.slow
def test_the_saturation_table_is_what_the_example_prints():
    done = subprocess.run([sys.executable, str(ROOT / "examples" / "saturation.py")],
                          capture_output=True, text=True, check=True)  # fmt: skip
    table = [line for line in done.stdout.splitlines() if line.strip()]
    quoted = (DOCS / "blocks.md").read_text()
    assert "\n".join(table) in quoted


@pytest.mark.parametrize(
    ("command", "phrase"),
    [("simulate", "within 0.8 %"), ("simulate", "within 2.9 %"),
     ("reproduce", "about 45 s on 2 cores")],
)  # fmt: skip
def test_the_readme_and_help_say_the_same_numbers(command, phrase):
    done = subprocess.run([sys.executable, "-m", "fismc.cli", command, "--help"],
                          capture_output=True, text=True, check=True)  # fmt: skip
    assert phrase in " ".join(done.stdout.split())
    assert phrase in TEXT


def test_every_document_the_project_cites_is_in_the_repository():
    # the conventions once lived in a file outside the repository (SPEC.md): a user could
    # not open what the README, the tutorial and the docstrings cited
    cited = set()
    for path in [README, *ROOT.glob("docs/*.md"), *ROOT.glob("examples/*"),
                 *ROOT.glob("fismc/**/*.py"), *ROOT.glob("tests/*.py")]:  # fmt: skip
        text = path.read_text()
        for outside in ("SPEC §", "SPEC.md", "DESIGN.md"):  # shared/ is not shipped
            assert outside not in text or path == Path(__file__), (path, outside)
        for name in re.findall(r"(?:docs|examples)/[\w./-]+\.(?:md|ipynb|py)", text):
            cited.add(name)
    assert "docs/conventions.md" in cited
    missing = sorted(name for name in cited if not (ROOT / name).is_file())
    assert missing == []
