"""Analysis of closed-loop runs: metrics (eq. 19), Lyapunov traces, figures, reports."""

from .metrics import (
    ControlMetrics,
    Table3Row,
    control_metrics,
    sample_indices,
    signal,
    table3_metrics,
)

__all__ = [
    "signal",
    "table3_metrics",
    "control_metrics",
    "Table3Row",
    "ControlMetrics",
    "sample_indices",
]
