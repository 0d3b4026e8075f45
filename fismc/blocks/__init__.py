"""The blocks of Fig. 2, each a `control.NonlinearIOSystem` with named signals (conventions §7)."""

from .controller_io import nominal, split_inputs
from .disturbance import DISTURBANCES, current_block, disturbance_block, set_a, set_b, windowed
from .end_effector import end_effector_block
from .fismc_controller import TABLE2, fismc_block
from .observer import observer_block, observer_initial_state
from .parameters import RULES, check_params
from .paths import PathPoint, circle_path, start_path
from .pd_controller import pd_block
from .pid_smc_controller import pid_smc_block
from .plant import plant_block
from .reference import reference_block
from .sensor import sensor_block
from .signals import SIGNALS, labels
from .switching import sat, sat_power, sig
from .torque_limit import torque_limit_block

__all__ = [
    "reference_block",
    "circle_path",
    "start_path",
    "PathPoint",
    "plant_block",
    "sensor_block",
    "torque_limit_block",
    "end_effector_block",
    "disturbance_block",
    "current_block",
    "DISTURBANCES",
    "set_a",
    "set_b",
    "windowed",
    "observer_block",
    "observer_initial_state",
    "fismc_block",
    "TABLE2",
    "pd_block",
    "pid_smc_block",
    "nominal",
    "split_inputs",
    "check_params",
    "RULES",
    "SIGNALS",
    "labels",
    "sig",
    "sat",
    "sat_power",
]
