"""A strict FMI host in ctypes: an exported FMU's binary called function by function.

No fmpy between the test and the FMU: every call goes to the library as a C host makes
it, every status comes back as the integer the FMU returned, and every message the FMU
logs is kept. `Host.reach` brings a fresh instance into a phase by the legal calls only.
"""

import ctypes as C
import zipfile
from pathlib import Path

import fmpy

#: FMI's statuses (the same numbers in FMI 2 and 3).
OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3

LOGGER2 = C.CFUNCTYPE(None, C.c_void_p, C.c_char_p, C.c_int, C.c_char_p, C.c_char_p)
LOGGER3 = C.CFUNCTYPE(None, C.c_void_p, C.c_int, C.c_char_p, C.c_char_p)


class Callbacks2(C.Structure):
    _fields_ = [("logger", LOGGER2), ("allocateMemory", C.c_void_p),
                ("freeMemory", C.c_void_p), ("stepFinished", C.c_void_p),
                ("componentEnvironment", C.c_void_p)]  # fmt: skip


def unpack(fmu, folder):
    """``(library, model description)`` of an FMU unzipped into ``folder``."""
    with zipfile.ZipFile(fmu) as z:
        z.extractall(folder)
    md = fmpy.read_model_description(str(fmu))
    platform = "linux64" if md.fmiVersion.startswith("2") else "x86_64-linux"
    identifier = (md.coSimulation or md.modelExchange).modelIdentifier
    return Path(folder) / "binaries" / platform / f"{identifier}.so", md


class Host:
    """One FMU binary, and the instances made of it.

    Parameters
    ----------
    library : Path
        The FMU's shared library.
    md : fmpy.model_description.ModelDescription
    kind : {"me", "cs"}
    event_mode : bool
        FMI 3 Co-Simulation: instantiate with ``eventModeUsed``.
    """

    def __init__(self, library, md, kind, event_mode=False):
        self.lib = C.CDLL(str(library))
        self.md, self.kind, self.event_mode = md, kind, event_mode
        self.v = "fmi2" if md.fmiVersion.startswith("2") else "fmi3"
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.nx = sum(v.name.startswith("state.") for v in md.modelVariables)
        self.messages = []
        if self.v == "fmi2":
            self._logger = LOGGER2(lambda env, name, status, category, message:
                                   self.messages.append((status, message.decode())))  # fmt: skip
            self._callbacks = Callbacks2(self._logger, None, None, None, None)
        else:
            self._logger = LOGGER3(lambda env, status, category, message:
                                   self.messages.append((status, message.decode())))  # fmt: skip
        self.c = None

    def __call__(self, name, *args):
        """Call ``fmi2<name>`` (or ``fmi3<name>``) on the current instance; its status."""
        fn = getattr(self.lib, self.v + name)
        fn.restype = C.c_int
        return fn(C.c_void_p(self.c), *args)

    def instantiate(self):
        token = self.md.guid.encode()
        if self.v == "fmi2":
            fn = self.lib.fmi2Instantiate
            fn.restype = C.c_void_p
            kind = 0 if self.kind == "me" else 1
            self.c = fn(b"host", kind, token, b"", C.byref(self._callbacks), False, True)
        elif self.kind == "me":
            fn = self.lib.fmi3InstantiateModelExchange
            fn.restype = C.c_void_p
            self.c = fn(b"host", token, None, False, True, None, self._logger)
        else:
            fn = self.lib.fmi3InstantiateCoSimulation
            fn.restype = C.c_void_p
            self.c = fn(b"host", token, None, False, True, self.event_mode, False, None,
                        C.c_size_t(0), None, self._logger, None)  # fmt: skip
        assert self.c, self.messages
        self.messages.clear()
        return self.c

    def free(self):
        fn = getattr(self.lib, self.v + "FreeInstance")
        fn.restype = None
        fn(C.c_void_p(self.c))

    def real(self, name, value=None):
        """Get (or with ``value``, set) one Float64 variable; the status (and the value)."""
        vr = (C.c_uint * 1)(self.vr[name])
        buf = (C.c_double * 1)(0.0 if value is None else value)
        fn = "GetReal" if value is None else "SetReal"
        if self.v == "fmi3":
            fn = "GetFloat64" if value is None else "SetFloat64"
            status = self(fn, vr, C.c_size_t(1), buf, C.c_size_t(1))
        else:
            status = self(fn, vr, C.c_size_t(1), buf)
        return (status, buf[0]) if value is None else status

    def start(self):
        """Instantiated -> initialization mode."""
        if self.v == "fmi2":
            assert self("SetupExperiment", False, C.c_double(0), C.c_double(0), False,
                        C.c_double(0)) == OK  # fmt: skip
            assert self("EnterInitializationMode") == OK
        else:
            assert self("EnterInitializationMode", False, C.c_double(0), C.c_double(0), False,
                        C.c_double(0)) == OK  # fmt: skip

    def reach(self, phase):
        """A fresh instance in ``phase`` (a key of `PHASE_NAMES`), by legal calls only."""
        self.instantiate()
        if phase == "instantiated":
            return
        self.start()
        if phase == "initialization":
            return
        assert self("ExitInitializationMode") == OK, self.messages
        running = "step" if self.kind == "cs" and not self.event_mode else "event"
        if phase == "step" and running == "event":
            assert self("EnterStepMode") == OK
            running = "step"
        elif phase == "continuous":
            assert self("EnterContinuousTimeMode") == OK
            running = "continuous"
        if phase == running:
            self.messages.clear()
            return
        if phase == "terminated":
            assert self("Terminate") == OK
        elif phase == "error":
            assert self.real("delta", -2.0) == ERROR  # out of its range (-1, inf): fails
            assert any("parameter delta must be in" in m for _, m in self.messages)
        else:
            raise ValueError(f"no phase {phase!r} for a {self.kind} instance")
        self.messages.clear()


#: Our phases, by the words the FMU's messages use.
PHASE_NAMES = {"instantiated": "instantiated", "initialization": "initialization mode",
               "event": "event mode", "continuous": "continuous-time mode",
               "step": "step mode", "terminated": "terminated", "error": "error"}  # fmt: skip
