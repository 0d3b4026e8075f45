"""What an installed fismc carries: every file of the package that is not Python."""

import fnmatch
import re
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_every_file_the_package_reads_is_package_data():
    """A wheel holds the .py files and ``package-data`` only: the C that fismc compiles
    where it runs (stepper, call kernel, FMU wrappers) must be listed there."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    patterns = config["tool"]["setuptools"]["package-data"]["fismc"]
    package = ROOT / "fismc"
    others = sorted(
        p.relative_to(package).as_posix()
        for p in package.rglob("*")
        if p.is_file() and p.suffix not in (".py", ".pyc") and "__pycache__" not in p.parts
    )
    assert others, "the package has C sources"
    missing = [f for f in others if not any(fnmatch.fnmatch(f, pat) for pat in patterns)]
    assert missing == []


def _lower_bounds(requirements):
    """``{name: version}`` of each ``name[extra]>=version`` requirement."""
    bounds = {}
    for requirement in requirements:
        match = re.fullmatch(r"([A-Za-z0-9_.-]+)(?:\[[^\]]*\])?>=([0-9.]+)(?:,<[0-9.]+)?",
                             requirement.split(";")[0].strip())  # fmt: skip
        assert match, f"{requirement!r} has no lower bound"
        bounds[match[1].lower()] = match[2]
    return bounds


def test_the_lowest_constraints_pin_every_dependency_at_its_lower_bound():
    """``.ci/lowest.txt`` is what CI installs for the fast suite: the declared lower bounds
    of the dependencies, the test tools and the web page's compiler (the extras CI
    installs), each pinned exactly, so a bound that stops passing fails CI instead of a
    user's fresh install."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    extras = project["optional-dependencies"]
    declared = _lower_bounds(project["dependencies"] + extras["test"] + extras["web"])
    pinned = {}
    for line in (ROOT / ".ci" / "lowest.txt").read_text().splitlines():
        line = line.split("#")[0].strip()
        if line:
            name, version = line.split("==")
            pinned[name.lower()] = version
    for name, version in declared.items():
        # "pytest>=8" is pinned as 8.0.0: compare the release numbers, zero-padded
        ours = [int(v) for v in version.split(".")]
        theirs = [int(v) for v in pinned.get(name, "-1").split(".")]
        assert theirs + [0] * (3 - len(theirs)) == ours + [0] * (3 - len(ours)), name
    assert sorted(pinned) == sorted(declared)


def test_the_study_names_of_fismc_analysis_still_import_with_a_warning():
    """0.2.0 moved the studies to fismc.studies; their old names work until 0.3.0."""
    import fismc.analysis
    import fismc.studies

    with pytest.warns(DeprecationWarning, match=r"fismc.analysis.montecarlo moved to "
                      r"fismc.studies.montecarlo in fismc 0.2.0"):  # fmt: skip
        moved = fismc.analysis.montecarlo
    assert moved is fismc.studies.montecarlo
    with pytest.raises(AttributeError, match="has no attribute 'claims'"):
        fismc.analysis.claims  # noqa: B018 (a module that moved is not forwarded)
