"""FMUs from other tools as blocks: `fmu_block` reads one and returns a Model-Exchange FMU
as a python-control system (`fismc.fmu.model_exchange`) or a Co-Simulation FMU as a
component stepped by the master of `fismc.fmu.cosim` (`fismc.fmu.co_simulation`);
`fismc.fmu.loading` reads, extracts, instantiates and calls them.

FMI 2.0 and 3.0 FMUs come in alike. The FMU is extracted and instantiated once (FMPy's
lifecycle); the instance is freed when the block is garbage-collected or the component
is closed."""

from pathlib import Path

from ..systems.hybrid import FmuEvent
from .co_simulation import CoSimFmu
from .loading import FmuError, _interfaces, read_fmu
from .model_exchange import FmuEvents, FmuSystem, _model_exchange_block

__all__ = ["fmu_block", "FmuError", "FmuSystem", "FmuEvent", "FmuEvents", "CoSimFmu",
           "read_fmu"]  # fmt: skip


def fmu_block(path, kind="auto", name=None, start_values=None, outputs=None, inputs=None):
    """Turn an FMU into a block.

    Parameters
    ----------
    path : str or Path
        An FMI 2.0 or 3.0 FMU.
    kind : {"auto", "me", "cs"}
        Model Exchange (a `FmuSystem` for `fismc.systems.simulate`) or Co-Simulation (a
        `CoSimFmu` for `fismc.fmu.cosim.cosimulate`); "auto" takes Model Exchange when
        the FMU offers it.
    name : str, optional
        Block name (default: the FMU's model name).
    start_values : dict, optional
        Variable name -> start value (all entries of an array, row-major), applied
        before initialization.
    outputs : list of str, optional
        The variables the block records as its outputs, of any causality (outputs,
        locals, parameters), as fmpy's ``output=``; the FMU's outputs by default.
    inputs : list of str, optional
        The variables the block sets: inputs, or tunable parameters (which then change
        during a run); the FMU's inputs by default.

    Returns
    -------
    FmuSystem or CoSimFmu
        Signals of every numeric type and FMI 3.0 arrays come in as floats
        (`fismc.fmu._signals`). A Model-Exchange block has the FMU's continuous
        states as states (its initial state is ``block.x0``); its events are handled
        by `fismc.systems.simulate` (`FmuSystem`).

    Raises
    ------
    FileNotFoundError, FmuError
        For a missing or corrupt file, another FMI version, a kind the FMU does
        not offer, a variable it does not have, a String signal, or a failing FMI call.

    Examples
    --------
    >>> import tempfile
    >>> from fismc.fmu import export_fmu
    >>> plant = fmu_block(export_fmu('plant', tempfile.mkdtemp() + '/plant.fmu'))
    >>> plant.nstates, plant.input_labels[0], plant.x0[:2].round(4)
    (12, 'tau[0]', array([ 0.    , -0.3113]))
    """
    md = read_fmu(path)
    if kind not in ("auto", "me", "cs"):
        raise ValueError(f"kind must be 'auto', 'me' or 'cs', got {kind!r}")
    _interfaces(path, md)
    if kind == "auto":
        kind = "me" if md.modelExchange is not None else "cs"
    if kind == "me":
        if md.modelExchange is None:
            raise FmuError(f"{path}: the FMU has no Model Exchange interface")
        return _model_exchange_block(Path(path), md, name, start_values, outputs, inputs)
    return CoSimFmu(path, name=name, start_values=start_values, outputs=outputs, inputs=inputs)
