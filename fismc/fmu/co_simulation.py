"""A Co-Simulation FMU as a component the master of `fismc.fmu.cosim` steps (`CoSimFmu`)."""

import weakref
from pathlib import Path

from ._signals import REAL, block_name, flat_labels
from .cosim import Stop, checked_inputs, checked_step, checked_time
from .loading import (
    FmuError,
    _call,
    _chosen,
    _failure,
    _initialize,
    _instantiate,
    _interfaces,
    _load,
    _logged,
    _named,
    _release,
    _renamed,
    _repr_names,
    names_of,
    read_fmu,
)

__all__ = ["CoSimFmu"]


class CoSimFmu:
    """A Co-Simulation FMU as a component of the master (`fismc.fmu.cosim`).

    Extract and instantiate once, ``reset`` per run, ``close`` (or a ``with``
    block) at the end, as FMPy's efficient loops do.

    Parameters
    ----------
    path : str or Path
    name : str, optional
    start_values : dict, optional
        Variable name -> value, applied at every `reset`.
    outputs, inputs : list of str, optional
        As for `fmu_block`: recorded variables of any causality; inputs and tunable
        parameters to set at every communication point (e.g. from a `TableComponent`).

    Attributes
    ----------
    held_inputs : list of str
        The inputs that are discrete or tunable: a table should hold them between rows,
        as fmpy does (``TableComponent(table, hold=fmu.held_inputs)``).

    Examples
    --------
    >>> import tempfile
    >>> from fismc.fmu import export_fmu
    >>> path = export_fmu('pd', tempfile.mkdtemp() + '/pd.fmu', kind='cs')
    >>> fmu = CoSimFmu(path)
    >>> fmu.reset()
    >>> len(fmu.input_labels), len(fmu.output_labels)
    (42, 12)
    >>> fmu.close()
    """

    def __init__(self, path, name=None, start_values=None, outputs=None, inputs=None):
        self.path = Path(path)
        md = read_fmu(self.path)
        _interfaces(self.path, md)
        if md.coSimulation is None:
            raise FmuError(f"{self.path}: the FMU has no Co-Simulation interface")
        self.md = md
        self.name = name or block_name(md.modelName)
        self.start_values = dict(start_values or {})
        _named(md, self.path, list(self.start_values))  # names checked now
        self._inputs = _chosen(self.path, md, inputs, "input", "inputs")
        self._outputs = _chosen(self.path, md, outputs, "output", "outputs")
        self.input_labels, self.output_labels = self._inputs.labels, self._outputs.labels
        names = names_of(md)
        self.held_inputs = [lbl for v in self._inputs.variables
                            if v.variability != "continuous" or v.type not in REAL
                            for lbl in flat_labels(v, names)]  # fmt: skip
        self.fmu_names = _renamed(names, [*self._inputs.variables, *self._outputs.variables], md)
        self._v = "fmi3" if md.fmiVersion == "3.0" else "fmi2"
        self._fail = _failure(self.path)
        self._fmu, self._unzipdir = _load(self.path, md, "cs", self.name)
        _instantiate(self.path, self._fmu, self._unzipdir)
        self._finalizer = weakref.finalize(self, _release, self._fmu, self._unzipdir)
        self._fresh = True

    def __repr__(self):
        return _repr_names(f"CoSimFmu({str(self.path)!r}, name={self.name!r})", self.fmu_names)

    def _open(self):
        if not self._finalizer.alive:
            raise FmuError(f"{self.path}: the FMU {self.name} is closed")
        return self._fmu

    def reset(self, t0=0.0):
        """Back to the start: reset, start values, initialization at ``t0``."""
        t0 = checked_time(self.name, t0)
        fmu, path = self._open(), self.path
        if not self._fresh:
            _call(path, f"{self._v}Reset", fmu.reset)
        self._fresh = False
        _initialize(path, fmu, self.md, self.start_values, t0)

    def set_inputs(self, u):
        fmu = self._open()
        u = checked_inputs(self.name, u, self._inputs.size)
        if self._inputs.size:
            self._inputs.set(fmu, u, self._fail)

    def outputs(self):
        return self._outputs.get(self._open(), self._fail)

    def do_step(self, t, h):
        """One communication step: None, or a `fismc.fmu.cosim.Stop` where the FMU ends
        the run (an FMI 3.0 ``terminateSimulation``; an FMI 2.0 Discard, a regular end
        where ``fmi2Terminated`` says it stopped itself)."""
        fmu = self._open()
        checked_step(self.name, h)
        call = f"{self._v}DoStep"
        try:
            result = fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        except Exception as exc:
            if getattr(exc, "status", None) == 2:  # fmi2Discard / fmi3Discard
                return self._discarded(t, h)
            raise FmuError(f"{self.path}: {call} at t = {t:g} s (step {h:g} s) failed: {exc}"
                           f"{_logged(fmu.doStep)}") from exc  # fmt: skip
        if self._v == "fmi3" and result[1]:  # terminateSimulation
            return Stop(result[3], True, f"{self.name} asked to stop at t = {result[3]:g} s "
                        f"(terminateSimulation from {call}){_logged(fmu.doStep)}")  # fmt: skip
        return None

    def _discarded(self, t, h):
        fmu, call = self._fmu, f"{self._v}DoStep"
        logged = _logged(fmu.doStep)
        if self._v == "fmi2":
            from fmpy.fmi2 import fmi2LastSuccessfulTime, fmi2Terminated

            try:
                if fmu.getBooleanStatus(fmi2Terminated):
                    stopped = fmu.getRealStatus(fmi2LastSuccessfulTime)
                    return Stop(stopped, True, f"{self.name} asked to stop at t = {stopped:g} s "
                                f"({call} discarded the step from t = {t:g} s with "
                                f"fmi2Terminated){logged}")  # fmt: skip
            except Exception:  # noqa: BLE001, S110 - the status is optional in FMI 2.0
                pass
        return Stop(t, False, f"{self.name} discarded the step from t = {t:g} s "
                    f"({call}, step {h:g} s): the run ends there{logged}")  # fmt: skip

    def close(self):
        """Terminate and free the instance, remove the extracted files."""
        self._finalizer()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
