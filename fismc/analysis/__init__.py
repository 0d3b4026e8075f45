"""Measures of closed-loop runs: Table 3's metrics (eq. 19) and engineering metrics, the
measures the paper's claims are judged by, Lyapunov traces, and how a settling time
grows with the start.

The paper's reproduction (its claims, report and figures) is `fismc.reproduction`; the
robustness studies are `fismc.studies`. Their names imported from here still work for
this release, with a `DeprecationWarning`.
"""

import importlib
import warnings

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

#: Names that moved to `fismc.studies` in 0.2.0, imported from here until 0.3.0.
_MOVED = {name: "fismc.studies" for name in (
    "settling", "settling_bound", "SettlingResult", "write_settling", "sampled_data",
    "SampledDataResult", "write_sampled_data", "run_studies", "StudySection", "sensitivity",
    "SensitivityResult", "write_sensitivity", "montecarlo", "MonteCarloResult", "write_study",
)}  # fmt: skip


def __getattr__(name):
    if name in _MOVED:
        warnings.warn(f"fismc.analysis.{name} moved to {_MOVED[name]}.{name} in fismc 0.2.0; "
                      "the old name goes in 0.3.0", DeprecationWarning, stacklevel=2)  # fmt: skip
        return getattr(importlib.import_module(_MOVED[name]), name)
    raise AttributeError(f"module 'fismc.analysis' has no attribute {name!r}")
