"""The paper's reproduction: the five cases run (`runs`), Table 3 beside the paper's
(`paper`), its claims checked (`claims.claims`), the report (`report`, `document`), its
figures (`figures`) and the animation of a run (`animation`)."""

from .claims import CLAIMS, Claim
from .paper import PAPER_TABLE3
from .report import markdown_table3, write_report, write_tables
from .runs import CaseRun, case_run, gap_hypotheses, roundoff_runs, run_case, run_cases

__all__ = [
    "run_cases",
    "run_case",
    "case_run",
    "CaseRun",
    "roundoff_runs",
    "gap_hypotheses",
    "PAPER_TABLE3",
    "Claim",
    "CLAIMS",
    "write_tables",
    "write_report",
    "markdown_table3",
]
