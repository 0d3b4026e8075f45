"""Shared fixtures: the paper's arm, a second arm of another m, random states."""

import numpy as np
import pytest

from fismc.manipulator import ArmParameters, Manipulator, paper_arm


def second_arm_parameters(**changes):
    """A 4-DOF arm with every D-H column non-trivial, unlike the paper's."""
    table = dict(
        alpha=[0.0, np.pi / 2, 0.3, -np.pi / 2],
        a=[0.0, 0.2, 1.5, 0.4],
        d=[0.5, 0.1, -0.3, 0.8],
        tool_axis=[1.0, 0.0, 0.0],
        tool_length=0.5,
    )
    table.update(changes)
    return ArmParameters(**table)


@pytest.fixture(scope="session")
def paper():
    return Manipulator(paper_arm())


@pytest.fixture(scope="session")
def second():
    return Manipulator(second_arm_parameters())


@pytest.fixture
def rng():
    return np.random.default_rng(20261212)


@pytest.fixture(scope="session")
def case_response():
    """``case_response(n)``: the paper's case n simulated once at the default setting."""
    from fismc.systems import case, simulate

    cache = {}

    def get(number):
        if number not in cache:
            cache[number] = simulate(case(number))
        return cache[number]

    return get


@pytest.fixture(scope="session")
def oscillator_me_fmu(tmp_path_factory):
    """A Model-Exchange FMU compiled here from tests/fmus/oscillator.c with the machine's gcc."""
    import shutil
    import subprocess
    import zipfile
    from pathlib import Path

    import fmpy

    if shutil.which("gcc") is None:
        pytest.fail("gcc is needed to build the Model-Exchange test FMU")
    here = Path(__file__).parent / "fmus"
    build = tmp_path_factory.mktemp("me_fmu")
    lib = build / "oscillator.so"
    include = Path(fmpy.__file__).parent / "c-code"
    subprocess.run(
        [
            "gcc",
            "-shared",
            "-fPIC",
            "-O2",
            f"-I{include}",
            str(here / "oscillator.c"),
            "-o",
            str(lib),
        ],
        check=True,
    )
    fmu = build / "oscillator.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.write(here / "oscillator.xml", "modelDescription.xml")
        z.write(lib, "binaries/linux64/oscillator.so")
    return fmu


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    """``fmus(name, version, **options)``: the path of one of tests/hybrid_fmus.py's FMUs,
    built once a session for each set of options."""
    from .hybrid_fmus import build

    folder = tmp_path_factory.mktemp("hybrid_fmus")
    done = {}

    def get(name, version, **options):
        key = (name, version, repr(sorted(options.items())))
        if key not in done:
            done[key] = build(name, version, folder / str(len(done)), **options)
        return done[key]

    return get
