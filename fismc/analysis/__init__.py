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
from .sensitivity import SensitivityResult, sensitivity, write_sensitivity

__all__ = [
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
