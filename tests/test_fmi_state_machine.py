"""The FMI state machines of our FMUs, call by call, as a strict host drives them.

Every FMI 2 and FMI 3 function is called from every phase of a Model Exchange and a
Co-Simulation instance (`tests.fmi_host`, ctypes on the binary, no fmpy between). The
phases where each call is allowed are written here from the standards' tables (FMI 2.0:
sections 3.2.3 and 4.2.4; FMI 3.0: sections 3.2 and 4.2), not read from our C: an allowed
call must not be refused for its phase, a call outside them must return Error with a
message that names the function and the phase (or the kind), and leave the instance in
its phase.
"""

import ctypes as C
import subprocess
import sys

import numpy as np
import pytest

from fismc.fmu import export_fmu
from fismc.native.build import compiler

from .fmi_host import DISCARD, ERROR, OK, PHASE_NAMES, Host, unpack

pytestmark = pytest.mark.skipif(compiler() is None, reason="needs a C compiler")

INST, INIT, EVENT, CONT, STEP = "instantiated", "initialization", "event", "continuous", "step"
TERM, ERR = "terminated", "error"
ME_PHASES = (INST, INIT, EVENT, CONT, TERM, ERR)
CS2_PHASES = (INST, INIT, STEP, TERM, ERR)
CS3_PHASES = (INST, INIT, EVENT, STEP, TERM, ERR)  # instantiated with eventModeUsed
EVERY = set(ME_PHASES) | set(CS3_PHASES)
NONE = set()


def _null(n=0):
    return None if n == 0 else (C.c_double * n)()


def _state(h):
    """An FMU state saved from the instance (before it is brought to its phase)."""
    state = C.c_void_p()
    assert h("GetFMUstate" if h.v == "fmi2" else "GetFMUState", C.byref(state)) == OK
    return state


def _bytes(h, state):
    size = C.c_size_t()
    name = "SerializedFMUstateSize" if h.v == "fmi2" else "SerializedFMUStateSize"
    assert h(name, state, C.byref(size)) == OK
    buf = (C.c_char * size.value)()
    name = "SerializeFMUstate" if h.v == "fmi2" else "SerializeFMUState"
    assert h(name, state, buf, size) == OK
    return buf, size


def _x0(h):
    """The start values of the states, in their order."""
    start = {v.name: v.start for v in h.md.modelVariables}
    names = [v.name for v in h.md.modelVariables if v.name.startswith("state.")]
    return (C.c_double * h.nx)(*[float(start["start." + n[6:]]) for n in names])


def _state_calls(state, deserialize):
    """The FMU state's six calls (``state``: ``FMUstate`` in FMI 2, ``FMUState`` in 3),
    allowed in every phase; ``s`` is a state saved before, with its bytes."""
    return {
        f"Get{state}": (EVERY, EVERY, lambda h, s: h(f"Get{state}", C.byref(C.c_void_p())), OK),
        f"Set{state}": (EVERY, EVERY, lambda h, s: h(f"Set{state}", s), OK),
        f"Free{state}": (EVERY, EVERY, lambda h, s: h(f"Free{state}", C.byref(C.c_void_p())), OK),
        f"Serialized{state}Size": (EVERY, EVERY, lambda h, s: h(
            f"Serialized{state}Size", s, C.byref(C.c_size_t())), OK),
        f"Serialize{state}": (EVERY, EVERY, lambda h, s: h(f"Serialize{state}", s, *s.blob), OK),
        deserialize: (EVERY, EVERY, lambda h, s: h(deserialize, *s.blob,
                                                   C.byref(C.c_void_p())), OK),
    }  # fmt: skip


def _me_calls(flag):
    """Model Exchange's calls that FMI 2 and 3 share (``flag``: fmi2Boolean is an int, fmi3Boolean
    a bool)."""
    return {
        "EnterContinuousTimeMode": ({EVENT}, NONE, lambda h, s: h("EnterContinuousTimeMode"), OK),
        "CompletedIntegratorStep": ({CONT}, NONE, lambda h, s: h(
            "CompletedIntegratorStep", True, C.byref(flag()), C.byref(flag())), OK),
        "SetTime": ({EVENT, CONT}, NONE, lambda h, s: h("SetTime", C.c_double(0.0)), OK),
        "SetContinuousStates": ({CONT}, NONE, lambda h, s: h(
            "SetContinuousStates", _x0(h), C.c_size_t(h.nx)), OK),
    }  # fmt: skip


#: FMI 2.0: name -> (ME phases, CS phases, the call, what an allowed call returns).
FMI2 = {
    "SetDebugLogging": (
        EVERY,
        EVERY,
        lambda h, s: h("SetDebugLogging", True, C.c_size_t(0), None),
        OK,
    ),
    "SetupExperiment": (
        {INST},
        {INST},
        lambda h, s: h(
            "SetupExperiment", False, C.c_double(0), C.c_double(0), False, C.c_double(0)
        ),
        OK,
    ),
    "EnterInitializationMode": ({INST}, {INST}, lambda h, s: h("EnterInitializationMode"), OK),
    "ExitInitializationMode": ({INIT}, {INIT}, lambda h, s: h("ExitInitializationMode"), OK),
    "Terminate": ({EVENT, CONT}, {STEP}, lambda h, s: h("Terminate"), OK),
    "Reset": (EVERY, EVERY, lambda h, s: h("Reset"), OK),
    "GetReal": (
        {INIT, EVENT, CONT, TERM, ERR},
        {INIT, STEP, TERM, ERR},
        lambda h, s: h.real("tau[0]")[0],
        OK,
    ),
    **{
        f"Get{t}": (
            {INIT, EVENT, CONT, TERM, ERR},
            {INIT, STEP, TERM, ERR},
            lambda h, s, t=t: h(f"Get{t}", None, C.c_size_t(0), None),
            OK,
        )
        for t in ("Integer", "Boolean", "String")
    },
    "SetReal": (
        {INST, INIT, EVENT, CONT},
        {INST, INIT, STEP},
        lambda h, s: h.real("tau[0]", 0.5),
        OK,
    ),
    **{
        f"Set{t}": (
            {INST, INIT, EVENT},
            {INST, INIT, STEP},
            lambda h, s, t=t: h(f"Set{t}", None, C.c_size_t(0), None),
            OK,
        )
        for t in ("Integer", "Boolean", "String")
    },
    **_state_calls("FMUstate", "DeSerializeFMUstate"),
    "GetDirectionalDerivative": (
        {INIT, EVENT, CONT, TERM, ERR},
        {INIT, STEP, TERM, ERR},
        lambda h, s: h(
            "GetDirectionalDerivative", None, C.c_size_t(0), None, C.c_size_t(0), None, None
        ),
        OK,
    ),
    # Model Exchange only
    "EnterEventMode": ({EVENT, CONT}, NONE, lambda h, s: h("EnterEventMode"), OK),
    **_me_calls(C.c_int),
    "NewDiscreteStates": (
        {EVENT},
        NONE,
        lambda h, s: h("NewDiscreteStates", C.byref((C.c_int * 6)())),
        OK,
    ),
    "GetEventIndicators": (
        {INIT, EVENT, CONT, TERM, ERR},
        NONE,
        lambda h, s: h("GetEventIndicators", None, C.c_size_t(0)),
        OK,
    ),
    "GetContinuousStates": (
        {INIT, EVENT, CONT, TERM, ERR},
        NONE,
        lambda h, s: h("GetContinuousStates", _null(h.nx), C.c_size_t(h.nx)),
        OK,
    ),
    "GetDerivatives": (
        {EVENT, CONT, TERM, ERR},
        NONE,
        lambda h, s: h("GetDerivatives", _null(h.nx), C.c_size_t(h.nx)),
        OK,
    ),
    "GetNominalsOfContinuousStates": (
        {INST, EVENT, CONT, TERM, ERR},
        NONE,
        lambda h, s: h("GetNominalsOfContinuousStates", _null(h.nx), C.c_size_t(h.nx)),
        OK,
    ),
    # Co-Simulation only
    "SetRealInputDerivatives": (
        NONE,
        {INST, INIT, STEP},
        lambda h, s: h("SetRealInputDerivatives", None, C.c_size_t(0), None, None),
        OK,
    ),
    "GetRealOutputDerivatives": (
        NONE,
        {STEP, TERM, ERR},
        lambda h, s: h("GetRealOutputDerivatives", None, C.c_size_t(0), None, None),
        OK,
    ),
    "DoStep": (NONE, {STEP}, lambda h, s: h("DoStep", C.c_double(0), C.c_double(0.01), True), OK),
    # steps are never asynchronous: the standard's stepInProgress is never reached
    "CancelStep": (NONE, {STEP}, lambda h, s: h("CancelStep"), (ERROR, "no step is in progress")),
    **{
        f"Get{kind}Status": (
            NONE,
            {STEP, TERM, ERR},
            lambda h, s, kind=kind, which=which, ctype=ctype: h(
                f"Get{kind}Status", which, C.byref(ctype())
            ),
            outcome,
        )
        for kind, which, ctype, outcome in (
            ("", 0, C.c_int, DISCARD),  # fmi2DoStepStatus: only for asynchronous steps
            ("Real", 2, C.c_double, OK),  # fmi2LastSuccessfulTime
            ("Integer", 0, C.c_int, DISCARD),  # no Integer status exists
            ("Boolean", 3, C.c_int, OK),  # fmi2Terminated: false
            ("String", 1, C.c_char_p, DISCARD),  # fmi2PendingStatus: never pending
        )
    },  # fmt: skip
}

_OTHER3 = ("Float32", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64",
           "UInt64", "Boolean", "String")  # fmt: skip
_NOT_OFFERED3 = {
    "EnterConfigurationMode": (), "ExitConfigurationMode": (),
    "GetNumberOfVariableDependencies": (0, C.byref(C.c_size_t())),
    "GetVariableDependencies": (0, None, None, None, None, C.c_size_t(0)),
    "GetIntervalDecimal": (None, C.c_size_t(0), None, None),
    "GetIntervalFraction": (None, C.c_size_t(0), None, None, None),
    "GetShiftDecimal": (None, C.c_size_t(0), None),
    "GetShiftFraction": (None, C.c_size_t(0), None, None),
    "SetIntervalDecimal": (None, C.c_size_t(0), None),
    "SetIntervalFraction": (None, C.c_size_t(0), None, None),
    "SetShiftDecimal": (None, C.c_size_t(0), None),
    "SetShiftFraction": (None, C.c_size_t(0), None, None),
    "ActivateModelPartition": (0, C.c_double(0)),
}  # fmt: skip
_ME3_EVALUATE = {INIT, EVENT, CONT, TERM, ERR}

#: FMI 3.0: name -> (ME phases, CS phases, the call, what an allowed call returns).
FMI3 = {
    "SetDebugLogging": (
        EVERY,
        EVERY,
        lambda h, s: h("SetDebugLogging", True, C.c_size_t(0), None),
        OK,
    ),
    "EnterInitializationMode": (
        {INST},
        {INST},
        lambda h, s: h(
            "EnterInitializationMode", False, C.c_double(0), C.c_double(0), False, C.c_double(0)
        ),
        OK,
    ),
    "ExitInitializationMode": ({INIT}, {INIT}, lambda h, s: h("ExitInitializationMode"), OK),
    "EnterEventMode": ({CONT}, {STEP}, lambda h, s: h("EnterEventMode"), OK),
    "Terminate": ({EVENT, CONT}, {EVENT, STEP}, lambda h, s: h("Terminate"), OK),
    "Reset": (EVERY, EVERY, lambda h, s: h("Reset"), OK),
    "GetFloat64": (EVERY, EVERY, lambda h, s: h.real("tau[0]")[0], OK),
    **{
        f"Get{t}": (
            EVERY,
            EVERY,
            lambda h, s, t=t: h(f"Get{t}", None, C.c_size_t(0), None, C.c_size_t(0)),
            OK,
        )
        for t in _OTHER3
    },
    "GetBinary": (
        EVERY,
        EVERY,
        lambda h, s: h("GetBinary", None, C.c_size_t(0), None, None, C.c_size_t(0)),
        OK,
    ),
    "GetClock": (EVERY, EVERY, lambda h, s: h("GetClock", None, C.c_size_t(0), None), OK),
    "SetFloat64": (
        {INST, INIT, EVENT, CONT},
        {INST, INIT, EVENT, STEP},
        lambda h, s: h.real("tau[0]", 0.5),
        OK,
    ),
    **{
        f"Set{t}": (
            {INST, INIT, EVENT},
            {INST, INIT, EVENT, STEP},
            lambda h, s, t=t: h(f"Set{t}", None, C.c_size_t(0), None, C.c_size_t(0)),
            OK,
        )
        for t in _OTHER3
    },
    "SetBinary": (
        {INST, INIT, EVENT},
        {INST, INIT, EVENT, STEP},
        lambda h, s: h("SetBinary", None, C.c_size_t(0), None, None, C.c_size_t(0)),
        OK,
    ),
    "SetClock": (EVERY, EVERY, lambda h, s: h("SetClock", None, C.c_size_t(0), None), OK),
    **_state_calls("FMUState", "DeserializeFMUState"),
    **{
        f"Get{w}Derivative": (
            _ME3_EVALUATE,
            {INIT, EVENT, STEP, TERM, ERR},
            lambda h, s, w=w: h(
                f"Get{w}Derivative",
                None,
                C.c_size_t(0),
                None,
                C.c_size_t(0),
                None,
                C.c_size_t(0),
                None,
                C.c_size_t(0),
            ),
            OK,
        )
        for w in ("Directional", "Adjoint")
    },
    "EvaluateDiscreteStates": ({EVENT}, {EVENT}, lambda h, s: h("EvaluateDiscreteStates"), OK),
    "UpdateDiscreteStates": (
        {EVENT},
        {EVENT},
        lambda h, s: h(
            "UpdateDiscreteStates", *[C.byref(C.c_bool()) for _ in range(5)], C.byref(C.c_double())
        ),
        OK,
    ),
    **{
        name: (
            EVERY,
            EVERY,
            lambda h, s, name=name, args=args: h(name, *args),
            (ERROR, f"fmi3{name} is not offered by this FMU"),
        )
        for name, args in _NOT_OFFERED3.items()
    },
    # Model Exchange only
    **_me_calls(C.c_bool),
    "GetContinuousStateDerivatives": (
        _ME3_EVALUATE,
        NONE,
        lambda h, s: h("GetContinuousStateDerivatives", _null(h.nx), C.c_size_t(h.nx)),
        OK,
    ),
    "GetEventIndicators": (
        _ME3_EVALUATE,
        NONE,
        lambda h, s: h("GetEventIndicators", None, C.c_size_t(0)),
        OK,
    ),
    "GetContinuousStates": (
        _ME3_EVALUATE,
        NONE,
        lambda h, s: h("GetContinuousStates", _null(h.nx), C.c_size_t(h.nx)),
        OK,
    ),
    "GetNominalsOfContinuousStates": (
        _ME3_EVALUATE,
        NONE,
        lambda h, s: h("GetNominalsOfContinuousStates", _null(h.nx), C.c_size_t(h.nx)),
        OK,
    ),
    "GetNumberOfEventIndicators": (
        EVERY,
        NONE,
        lambda h, s: h("GetNumberOfEventIndicators", C.byref(C.c_size_t())),
        OK,
    ),
    "GetNumberOfContinuousStates": (
        EVERY,
        NONE,
        lambda h, s: h("GetNumberOfContinuousStates", C.byref(C.c_size_t())),
        OK,
    ),
    # Co-Simulation only
    "EnterStepMode": (NONE, {EVENT}, lambda h, s: h("EnterStepMode"), OK),
    "GetOutputDerivatives": (
        NONE,
        {STEP, TERM, ERR},
        lambda h, s: h("GetOutputDerivatives", None, C.c_size_t(0), None, None, C.c_size_t(0)),
        OK,
    ),
    "DoStep": (
        NONE,
        {STEP},
        lambda h, s: h(
            "DoStep",
            C.c_double(0),
            C.c_double(0.01),
            True,
            *[C.byref(C.c_bool()) for _ in range(3)],
            C.byref(C.c_double()),
        ),
        OK,
    ),
}


class _Saved(C.c_void_p):
    """An FMU state with its serialized bytes (``blob``), as the state calls take them."""


def _probe(h, phase):
    """Whether the instance is still in ``phase``: the phase's own legal call succeeds."""
    if phase == INST:
        return h.start() is None
    if phase == INIT:
        return h("ExitInitializationMode") == OK
    if phase == EVENT:
        if h.v == "fmi2":
            return h("NewDiscreteStates", C.byref((C.c_int * 6)())) == OK
        return h("UpdateDiscreteStates", *[C.byref(C.c_bool()) for _ in range(5)],
                 C.byref(C.c_double())) == OK  # fmt: skip
    if phase == CONT:
        return h("CompletedIntegratorStep", True, C.byref(C.c_int()), C.byref(C.c_int())) == OK
    if phase == STEP:
        if h.v == "fmi2":
            return h("DoStep", C.c_double(0), C.c_double(0.01), True) == OK
        return h("DoStep", C.c_double(0), C.c_double(0.01), True,
                 *[C.byref(C.c_bool()) for _ in range(3)], C.byref(C.c_double())) == OK  # fmt: skip
    if phase == TERM:  # outputs are computed, inputs are no longer set
        return h.real("theta[0]")[0] == OK and h.real("tau[0]", 0.1) == ERROR
    return h.real("theta[0]")[0] == ERROR and h("Reset") == OK  # error: only stored values


@pytest.fixture(scope="module")
def plants(tmp_path_factory):
    """The plant exported as FMI 2 and FMI 3, both kinds, unpacked: ``{fmi: (library, md)}``."""
    folder = tmp_path_factory.mktemp("state_machine")
    out = {}
    for fmi in ("2", "3"):
        fmu = export_fmu("plant", folder / f"plant{fmi}.fmu", fmi=fmi)
        out[fmi] = unpack(fmu, folder / f"plant{fmi}")
    return out


@pytest.mark.parametrize(("fmi", "kind"), [("2", "me"), ("2", "cs"), ("3", "me"), ("3", "cs")])
def test_every_function_from_every_phase(fmi, kind, plants):
    table = FMI2 if fmi == "2" else FMI3
    phases = ME_PHASES if kind == "me" else (CS2_PHASES if fmi == "2" else CS3_PHASES)
    kind_name = "Model Exchange" if kind == "me" else "Co-Simulation"
    h = Host(*plants[fmi], kind, event_mode=(fmi == "3" and kind == "cs"))
    wrong, calls = [], 0
    for name, (me, cs, call, outcome) in table.items():
        allowed = me if kind == "me" else cs
        for phase in phases:
            h.instantiate()
            saved = _Saved(_state(h).value)
            saved.blob = _bytes(h, saved)
            h.free()
            h.reach(phase)
            status = call(h, saved)
            calls += 1
            said = " | ".join(m for _, m in h.messages)
            function = f"{h.v}{name}"
            if phase in allowed:
                expected, text = (outcome, None) if isinstance(outcome, int) else outcome
                if status != expected or (text and text not in said):
                    wrong.append(f"{function} in {phase}: status {status}, said {said!r}")
            else:
                refusal = (f"{function} is not allowed in {PHASE_NAMES[phase]} ({kind_name})"
                           if allowed else f"{function} is not a function of a {kind_name} "
                           "instance")  # fmt: skip
                if status != ERROR or refusal not in said:
                    wrong.append(
                        f"{function} in {phase}: status {status}, said {said!r}, "
                        f"not the refusal {refusal!r}"
                    )
                elif not _probe(h, phase):
                    wrong.append(f"{function} in {phase} was refused but left the phase")
            h.free()
    assert not wrong, f"{len(wrong)} of {calls} calls:\n" + "\n".join(wrong)
    assert calls == len(table) * len(phases)


@pytest.mark.parametrize("fmi", ["2", "3"])
def test_a_tunable_parameter_is_refused_in_continuous_time_mode(fmi, plants):
    h = Host(*plants[fmi], "me")
    h.reach(CONT)
    assert h.real("delta", 0.2) == ERROR
    assert "delta cannot be set in continuous-time mode" in h.messages[-1][1]
    assert h.real("tau[0]", 0.2) == OK  # a continuous input can
    h.reach(EVENT)
    assert h.real("delta", 0.2) == OK  # in event mode it can
    assert h.real("delta")[1] == 0.2
    h.free()


def test_a_co_simulation_instance_without_event_mode_refuses_event_mode(plants):
    h = Host(*plants["3"], "cs", event_mode=False)
    h.reach(STEP)
    assert h("EnterEventMode") == ERROR
    assert "instantiated with eventModeUsed = false" in h.messages[-1][1]
    assert _probe(h, STEP)  # and steps on
    h.free()


@pytest.mark.parametrize("fmi", ["2", "3"])
def test_a_communication_point_or_step_that_is_not_finite_is_an_error(fmi, plants):
    h = Host(*plants[fmi], "cs")
    for point, step in ((np.nan, 0.5), (0.0, np.nan), (0.0, np.inf)):
        h.reach(STEP)
        args = (C.c_double(point), C.c_double(step), True)
        if fmi == "3":
            args += (*[C.byref(C.c_bool()) for _ in range(3)], C.byref(C.c_double()))
        assert h("DoStep", *args) == ERROR
        assert "must be finite" in h.messages[-1][1]
        assert not _probe(h, STEP)  # the instance is in error: the next step is refused too
        assert h.real("time")[1] == 0.0  # its time did not become NaN
        h.free()


@pytest.mark.parametrize("fmi", ["2", "3"])
def test_freeing_twice_is_harmless_and_a_freed_instance_refuses_calls(fmi, plants):
    library, md = plants[fmi]
    script = f"""
import ctypes, fmpy, sys
sys.path.insert(0, {str(__import__("pathlib").Path(__file__).parent.parent)!r})
from tests.fmi_host import Host, ERROR
h = Host({str(library)!r}, fmpy.read_model_description({str(library.parents[2])!r}), "cs")
h.reach("step")
h.free()
h.free()  # glibc aborts on a double free: the FMU must not free again
assert h("Terminate") == ERROR, "a call on a freed instance"
h.c = 12345
assert h("Reset") == ERROR, "a call on a pointer that was never an instance"
print("alive")
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert done.returncode == 0 and done.stdout.strip() == "alive", done.stderr


def test_the_wrapper_compiles_without_a_warning(plants, tmp_path):
    """-Wall -Wextra -Werror on our C (CasADi's generated model.c is not ours): a name that
    one header defines and another uses in another sense fails the build."""
    for fmi, (library, _) in plants.items():
        sources = library.parents[2] / "sources"
        for name in ("fismc_core.c", f"fmi{fmi}.c"):
            warnings = ["-std=c11", "-Wall", "-Wextra", "-Werror"]
            command = [compiler(), *warnings, "-c", "-I", str(sources), "-o",
                       str(tmp_path / f"{name}.o"), str(sources / name)]  # fmt: skip
            done = subprocess.run(command, capture_output=True, text=True)
            assert done.returncode == 0, done.stderr


def test_a_kind_shadowed_by_a_phase_fails_the_build(plants, tmp_path):
    """The defect of the last round, put back on purpose: a variable kind whose name is a
    phase's. The build must fail, so that no header can silently shadow another."""
    library, _ = plants["2"]
    sources = library.parents[2] / "sources"
    clash = tmp_path / "clash.c"
    clash.write_text('#include "fismc_core.h"\n'
                     "typedef enum { FISMC_PHASE_STEP = 4 } shadow;\n")  # fmt: skip
    done = subprocess.run([compiler(), "-c", "-I", str(sources), "-o", str(tmp_path / "x.o"),
                           str(clash)], capture_output=True, text=True)  # fmt: skip
    assert done.returncode != 0 and "FISMC_PHASE_STEP" in done.stderr


def test_messages_of_co_simulation_never_speak_of_model_exchange(plants):
    for fmi in ("2", "3"):
        h = Host(*plants[fmi], "cs")
        h.reach(STEP)
        h("EnterContinuousTimeMode")
        h("SetTime", C.c_double(1.0))
        said = " ".join(m for _, m in h.messages)
        assert "continuous-time mode" not in said and "Co-Simulation" in said, said
        h.free()
