"""Arm parameters: conventions §3 defaults, checked facts and clear errors for bad input."""

import numpy as np
import pytest

from fismc.manipulator import PRESETS, ArmParameters, link_bodies, paper_arm


def test_paper_preset_is_registered():
    assert PRESETS["paper"]().d.tolist() == [1.195, 0.0, 0.7, 6.4, -0.7, -0.995]


def test_link_masses_match_spec_checked_facts():
    expected = [0.0, 91.8633, 103.1448, 11.2815, 16.0358, 4.8349]  # conventions §3
    np.testing.assert_allclose(link_bodies(paper_arm()).mass, expected, atol=5e-5)


@pytest.mark.parametrize(
    ("changes", "name"),
    [
        (dict(radius=0.0), "radius"),
        (dict(radius=-0.1), "radius"),
        (dict(density=0.0), "density"),
        (dict(wall=0.2), "wall"),
        (dict(wall=0.0), "wall"),
        (dict(rho_w=np.nan), "rho_w"),
        (dict(rho_w=-1.0), "rho_w"),
        (dict(a=[0.0, 1.0]), "a"),
        (dict(d=[0.0, 0.0, np.nan, 0.0, 0.0, 0.0]), "d"),
        (dict(tool_axis=[0.0, 0.0, 0.0]), "tool_axis"),
        (dict(n_gauss=0), "n_gauss"),
        (dict(C_D=np.inf), "C_D"),
    ],
)
def test_bad_parameters_name_the_parameter(changes, name):
    with pytest.raises(ValueError, match=name):
        paper_arm(**changes)


def test_empty_table_is_rejected():
    with pytest.raises(ValueError, match="alpha"):
        ArmParameters(alpha=[], a=[], d=[])
