"""The robustness studies, one module each: Monte Carlo over the model's uncertainty
(`montecarlo`), Table 3's sensitivity to the unpublished settings (`sensitivity`), the
settings that reproduce the paper's table (`identification`), fixed-time settling
against Lemma 1's bound (`settling`; the bound itself in `fixed_time`), the controller
sampled behind a hold (`sampled_data`), and the runner of all of them for ``fismc
reproduce --studies`` (`runner`)."""

from .fixed_time import settling_bound
from .identification import Identification, identify
from .montecarlo import MonteCarloResult, montecarlo, write_study
from .runner import StudySection, run_studies
from .sampled_data import SampledDataResult, sampled_data, write_sampled_data
from .sensitivity import SensitivityResult, sensitivity, write_sensitivity
from .settling import SettlingResult, settling, write_settling

__all__ = [
    "montecarlo",
    "MonteCarloResult",
    "write_study",
    "sensitivity",
    "SensitivityResult",
    "write_sensitivity",
    "identify",
    "Identification",
    "settling",
    "settling_bound",
    "SettlingResult",
    "write_settling",
    "sampled_data",
    "SampledDataResult",
    "write_sampled_data",
    "run_studies",
    "StudySection",
]
