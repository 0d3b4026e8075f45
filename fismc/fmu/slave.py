"""The Co-Simulation slave that runs a fismc block inside an FMU (pythonfmu).

It reads its spec from the FMU's resources, rebuilds the block, and exposes the
variables of `fismc.fmu.variables.block_variables`. ``doStep`` integrates the
block over the communication step with its inputs held, by RK4 substeps of at
most ``step`` seconds; outputs are computed on demand from the current state
and inputs, so a block with direct feedthrough answers new inputs at once.

No call lets a Python exception reach the PythonFMU binary: its error path
releases the slave's class and instance, and its ``fmi2FreeInstance`` releases
them again, which corrupts the host interpreter. Failures are logged with
status error instead, and ``doStep`` then reports failure to the host.
"""

import json
from pathlib import Path

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status

from ..systems.evaluation import Evaluator
from ..systems.stepping import advance
from .blocks import build_block
from .variables import block_variables

__all__ = ["BlockSlave", "SPEC_FILE", "hold_namespace"]

SPEC_FILE = "fismc_block.json"

#: Extra references to the FMU scripts' namespaces, one per execution (see `hold_namespace`).
_HELD = []


def hold_namespace(namespace):
    """Give the namespace the FMU script runs in one more reference, for good.

    On every ``fmi2Instantiate`` the PythonFMU 0.7 binary runs the script again
    with the module's dict as globals and then releases that borrowed dict
    (``Py_DECREF(pGlobals)`` in its ``findClass``). The dict is freed while the
    module still uses it: the next instantiation fails, and the next garbage
    collection may crash the interpreter. The generated script calls this with
    ``globals()`` each time it runs, which balances that release.
    """
    _HELD.append(namespace)


_CAUSALITY = {
    "input": Fmi2Causality.input,
    "output": Fmi2Causality.output,
    "parameter": Fmi2Causality.parameter,
}


class BlockSlave(Fmi2Slave):
    """FMI 2.0 Co-Simulation slave of a fismc block (subclassed by the export script)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        spec = json.loads((Path(self.resources) / SPEC_FILE).read_text())
        self.block, x0, self.description = build_block(spec["block"], spec.get("kwargs"))
        self.author = "fismc"
        self.x0 = x0.copy()
        self.x = x0.copy()
        self.u = np.zeros(self.block.ninputs)
        self.params = {
            k: np.array(v, dtype=float) if not isinstance(v, bool) else v
            for k, v in self.block.params.items()
        }
        self.step = float(spec["step"])
        self.time = 0.0
        self._y = None
        self.evaluator = Evaluator(self.block, self.params)
        for var in block_variables(self.block, x0, self.step):
            self._register(var)

    def _register(self, var):
        variability = None if var.causality != "parameter" else Fmi2Variability.tunable
        if var.role == "input":
            getter, setter = (lambda i=var.index: float(self.u[i])), self._input_setter(var.index)
        elif var.role == "output":
            getter, setter = (lambda i=var.index: float(self.outputs()[i])), None
        elif var.role == "param":
            getter, setter = self._param_access(var.key, var.index)
        elif var.role == "start":
            getter = lambda i=var.index: float(self.x0[i])  # noqa: E731
            setter = self._start_setter(var.index)
        else:
            getter, setter = (lambda: self.step), self._step_setter
        self.register_variable(
            Real(
                var.name,
                causality=_CAUSALITY[var.causality],
                variability=variability,
                description=var.description,
                start=var.start,
                getter=getter,
                setter=setter,
            ),
            nested=False,
        )

    # -- variable access ---------------------------------------------------------------------
    def _input_setter(self, i):
        def set_input(value):
            self.u[i] = value
            self._y = None

        return set_input

    def _param_access(self, key, j):
        def get():
            value = self.params[key]
            return float(value if j < 0 else value[j])

        def set_param(value):
            if j < 0:
                self.params[key] = np.array(float(value))
            else:
                self.params[key][j] = value
            self.evaluator.set_params(self.params)
            self._y = None

        return get, set_param

    def _start_setter(self, i):
        def set_start(value):
            self.x0[i] = value
            self.x[i] = value
            self._y = None

        return set_start

    def _step_setter(self, value):
        if value > 0:
            self.step = float(value)
        else:
            self.log(f"step must be > 0, got {value}; keeping {self.step}", Fmi2Status.error)

    def outputs(self):
        if self._y is None:
            try:
                self._y = self.evaluator.outputs(self.time, self.x, self.u)
            except Exception as exc:  # see the module docstring
                self.log(
                    f"outputs at t = {self.time}: {type(exc).__name__}: {exc}", Fmi2Status.error
                )
                return np.full(self.block.noutputs, np.nan)
        return self._y

    # -- FMI calls -----------------------------------------------------------------------------
    def setup_experiment(self, start_time, stop_time, tolerance):
        self.time = float(start_time)

    def exit_initialization_mode(self):
        self.x = self.x0.copy()
        self._y = None

    def do_step(self, current_time, step_size):
        try:
            x = advance(self.evaluator, current_time, self.x, self.u, step_size, self.step)
        except Exception as exc:  # see the module docstring
            self.log(f"doStep at t = {current_time}: {type(exc).__name__}: {exc}", Fmi2Status.error)
            return False
        if not np.all(np.isfinite(x)):
            self.log(
                f"doStep: the state became non-finite at t = {current_time + step_size}",
                Fmi2Status.error,
            )
            return False
        self.x, self.time, self._y = x, current_time + step_size, None
        return True
