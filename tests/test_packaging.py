"""What an installed fismc carries: every file of the package that is not Python."""

import fnmatch
import tomllib
from pathlib import Path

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
