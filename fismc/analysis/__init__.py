"""Analysis of closed-loop runs: metrics (eq. 19), Lyapunov traces, figures, reports."""

from .metrics import (
    ControlMetrics,
    Table3Row,
    control_metrics,
    sample_indices,
    signal,
    table3_metrics,
)
from .montecarlo import MonteCarloResult, montecarlo, write_study
from .sampled_data import SampledDataResult, sampled_data, write_sampled_data
from .sensitivity import SensitivityResult, sensitivity, write_sensitivity
from .settling import SettlingResult, settling, settling_bound, write_settling
from .studies import StudySection, run_studies

__all__ = [
    "settling",
    "settling_bound",
    "SettlingResult",
    "write_settling",
    "sampled_data",
    "SampledDataResult",
    "write_sampled_data",
    "run_studies",
    "StudySection",
    "sensitivity",
    "SensitivityResult",
    "write_sensitivity",
    "montecarlo",
    "MonteCarloResult",
    "write_study",
    "signal",
    "table3_metrics",
    "control_metrics",
    "Table3Row",
    "ControlMetrics",
    "sample_indices",
]
