"""Wiring and simulation: the closed loop of Fig. 2, the paper's cases, solvers."""

from .batch import BatchError, BatchInterrupted, simulate_batch
from .cases import (
    CASES,
    COMPARED,
    CONTROLLERS,
    JOINT_ERROR_UNIT,
    Case,
    CaseSpec,
    ControllerSpec,
    arm_case,
    case,
    case_title,
    controller_gains,
    initial_state,
    offset_start,
)
from .closed_loop import PAPER_BLOCKS, closed_loop, no_observer_block, rename
from .digital import digital_case
from .discretize import discretize
from .evaluation import PRIVATE_API, Evaluator
from .fused import fused_loop
from .gains import arm_gains, scaled_gains
from .linearize import linearize
from .options import METHODS, SolverOptions
from .response import SimulationError
from .sampled import SampledDataSystem, interconnect
from .simulate import simulate

__all__ = [
    "simulate_batch",
    "BatchError",
    "BatchInterrupted",
    "linearize",
    "fused_loop",
    "closed_loop",
    "no_observer_block",
    "PAPER_BLOCKS",
    "rename",
    "case",
    "arm_case",
    "Case",
    "CASES",
    "case_title",
    "controller_gains",
    "CaseSpec",
    "ControllerSpec",
    "CONTROLLERS",
    "COMPARED",
    "initial_state",
    "offset_start",
    "JOINT_ERROR_UNIT",
    "simulate",
    "arm_gains",
    "scaled_gains",
    "SolverOptions",
    "SimulationError",
    "METHODS",
    "discretize",
    "digital_case",
    "Evaluator",
    "PRIVATE_API",
    "interconnect",
    "SampledDataSystem",
]
