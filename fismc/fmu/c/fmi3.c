/*
 * FMI 3.0 Model Exchange and Co-Simulation on the fismc core (fismc_core.h).
 * Every function checks its instance and the call sequence; none aborts or exits.
 * Only Float64 variables exist; Scheduled Execution, clocks and configuration mode are
 * not offered (the calls say so).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fismc_core.h"
#include "fismc_model.h"
#include "fmi3Functions.h"

typedef struct {
  fismc_instance* core;
  fmi3LogMessageCallback logger;
  fmi3InstanceEnvironment env;
  int event_mode_used;
} fmi3_instance;

/* Where each function may be called: the state machines of the FMI 3.0 standard for Model
 * Exchange (section 3.2) and Co-Simulation (section 4.2); a Co-Simulation instance enters
 * event mode only if it was instantiated with eventModeUsed. A call outside its phases is
 * refused with a message and leaves the instance as it was. */
#define LIVE (FISMC_INSTANTIATED | FISMC_INITIALIZATION | FISMC_STEP_MODE | FISMC_EVENT_MODE | \
              FISMC_CONTINUOUS | FISMC_TERMINATED | FISMC_FAILED)
#define ME_SET_FLOAT (FISMC_INSTANTIATED | FISMC_INITIALIZATION | FISMC_EVENT_MODE | \
                      FISMC_CONTINUOUS)
#define ME_SET_OTHER (FISMC_INSTANTIATED | FISMC_INITIALIZATION | FISMC_EVENT_MODE)
#define CS_SET (FISMC_INSTANTIATED | FISMC_INITIALIZATION | FISMC_EVENT_MODE | FISMC_STEP_MODE)
#define EVALUATE (FISMC_INITIALIZATION | FISMC_EVENT_MODE | FISMC_CONTINUOUS | \
                  FISMC_TERMINATED | FISMC_FAILED)
#define CS_EVALUATE (FISMC_INITIALIZATION | FISMC_EVENT_MODE | FISMC_STEP_MODE | \
                     FISMC_TERMINATED | FISMC_FAILED)

static void log_message(void* env, int status, const char* category, const char* message) {
  fmi3_instance* c = (fmi3_instance*)env;
  if (c->logger) c->logger(c->env, (fmi3Status)status, category, message);
}

/* c, the instance, if it is alive and may call function in its phase (masks me, cs) */
#define INSTANCE(function, me, cs)                                   \
  fmi3_instance* c = (fmi3_instance*)instance;                       \
  if (!fismc_alive(c)) return fmi3Error;                             \
  if (fismc_check_phase(c->core, function, (me), (cs)) != FISMC_OK) return fmi3Error

#define FAIL(...) ((fmi3Status)fismc_fail(c->core, __VA_ARGS__))

const char* fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t n,
                               const fmi3String categories[]) {
  (void)n;
  (void)categories;
  INSTANCE("fmi3SetDebugLogging", LIVE, LIVE);
  c->core->logging = loggingOn;
  return fmi3OK;
}

static fmi3Instance instantiate(fmi3String name, fmi3String token, int kind, fmi3Boolean logging,
                                fmi3InstanceEnvironment env, fmi3LogMessageCallback logger,
                                int event_mode_used) {
  if (!token || strcmp(token, fismc_token) != 0) {
    if (logger)
      logger(env, fmi3Error, "logStatusError",
             "the instantiation token does not match this FMU's modelDescription.xml");
    return NULL;
  }
  fmi3_instance* c = (fmi3_instance*)calloc(1, sizeof(fmi3_instance));
  if (!c) return NULL;
  c->logger = logger;
  c->env = env;
  c->event_mode_used = event_mode_used;
  c->core = fismc_new(name ? name : "fismc", kind, log_message, c, logging);
  if (!c->core || fismc_register(c) != FISMC_OK) {
    if (logger) logger(env, fmi3Error, "logStatusError", "out of memory");
    fismc_free(c->core);
    free(c);
    return NULL;
  }
  return c;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
  (void)resourcePath;
  (void)visible;
  return instantiate(instanceName, instantiationToken, FISMC_ME, loggingOn, instanceEnvironment,
                     logMessage, 0);
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
  (void)resourcePath;
  (void)visible;
  (void)earlyReturnAllowed;
  (void)requiredIntermediateVariables;
  (void)nRequiredIntermediateVariables;
  (void)intermediateUpdate;
  return instantiate(instanceName, instantiationToken, FISMC_CS, loggingOn, instanceEnvironment,
                     logMessage, eventModeUsed);
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) {
  (void)instanceName;
  (void)instantiationToken;
  (void)resourcePath;
  (void)visible;
  (void)loggingOn;
  (void)clockUpdate;
  (void)lockPreemption;
  (void)unlockPreemption;
  if (logMessage)
    logMessage(instanceEnvironment, fmi3Error, "logStatusError",
               "this FMU does not offer Scheduled Execution");
  return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
  fmi3_instance* c = (fmi3_instance*)instance;
  if (!fismc_alive(c)) return; /* freed before, or never ours: nothing to free */
  fismc_unregister(c);
  fismc_free(c->core);
  free(c);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
  (void)toleranceDefined;
  (void)tolerance;
  INSTANCE("fmi3EnterInitializationMode", FISMC_INSTANTIATED, FISMC_INSTANTIATED);
  if (!isfinite(startTime)) return FAIL("startTime must be finite");
  if (stopTimeDefined && !(stopTime >= startTime))
    return FAIL("stopTime = %g s is before startTime = %g s", stopTime, startTime);
  if (fismc_set_horizon(c->core, stopTimeDefined ? stopTime : fismc_ref_horizon,
                        stopTimeDefined) != FISMC_OK)
    return fmi3Error;
  c->core->v.t = startTime;
  c->core->phase = FISMC_PHASE_INITIALIZATION;
  return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
  INSTANCE("fmi3ExitInitializationMode", FISMC_INITIALIZATION, FISMC_INITIALIZATION);
  if (fismc_check_parameters(c->core) != FISMC_OK) return fmi3Error;
  fismc_start(c->core);
  c->core->phase = (c->core->kind == FISMC_CS && !c->event_mode_used) ? FISMC_PHASE_STEP
                                                                       : FISMC_PHASE_EVENT;
  return fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
  INSTANCE("fmi3EnterEventMode", FISMC_CONTINUOUS, FISMC_STEP_MODE);
  if (c->core->kind == FISMC_CS && !c->event_mode_used)
    return (fmi3Status)fismc_refuse(c->core, "fmi3EnterEventMode: this Co-Simulation instance "
                                    "was instantiated with eventModeUsed = false");
  c->core->phase = FISMC_PHASE_EVENT;
  return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
  INSTANCE("fmi3Terminate", FISMC_EVENT_MODE | FISMC_CONTINUOUS,
           FISMC_EVENT_MODE | FISMC_STEP_MODE);
  c->core->phase = FISMC_PHASE_TERMINATED;
  return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
  INSTANCE("fmi3Reset", LIVE, LIVE);
  fismc_reset(c->core);
  return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 values[], size_t nValues) {
  INSTANCE("fmi3GetFloat64", LIVE, LIVE);
  if (nvr > 0 && (!vr || !values)) return FAIL("fmi3GetFloat64: NULL array");
  if (nValues != nvr) return FAIL("fmi3GetFloat64: %zu values for %zu variables", nValues, nvr);
  for (size_t i = 0; i < nvr; i++)
    if (fismc_get(c->core, vr[i], &values[i]) != FISMC_OK) return fmi3Error;
  return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues) {
  INSTANCE("fmi3SetFloat64", ME_SET_FLOAT, CS_SET);
  if (nvr > 0 && (!vr || !values)) return FAIL("fmi3SetFloat64: NULL array");
  if (nValues != nvr) return FAIL("fmi3SetFloat64: %zu values for %zu variables", nValues, nvr);
  for (size_t i = 0; i < nvr; i++)
    if (fismc_set(c->core, vr[i], values[i]) != FISMC_OK) return fmi3Error;
  return fmi3OK;
}

static fmi3Status only_float64(fmi3Instance instance, const char* function, unsigned me,
                               unsigned cs, size_t nvr) {
  INSTANCE(function, me, cs);
  return nvr == 0 ? fmi3OK
                  : (fmi3Status)fismc_refuse(c->core, "%s: this FMU has only Float64 variables",
                                             function);
}

#define GET_OTHER(Name, Type)                                                             \
  fmi3Status fmi3Get##Name(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, \
                           Type values[], size_t nValues) {                                 \
    (void)vr;                                                                              \
    (void)values;                                                                          \
    (void)nValues;                                                                         \
    return only_float64(instance, "fmi3Get" #Name, LIVE, LIVE, nvr);                       \
  }                                                                                        \
  fmi3Status fmi3Set##Name(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, \
                           const Type values[], size_t nValues) {                           \
    (void)vr;                                                                              \
    (void)values;                                                                          \
    (void)nValues;                                                                         \
    return only_float64(instance, "fmi3Set" #Name, ME_SET_OTHER, CS_SET, nvr);             \
  }

GET_OTHER(Float32, fmi3Float32)
GET_OTHER(Int8, fmi3Int8)
GET_OTHER(UInt8, fmi3UInt8)
GET_OTHER(Int16, fmi3Int16)
GET_OTHER(UInt16, fmi3UInt16)
GET_OTHER(Int32, fmi3Int32)
GET_OTHER(UInt32, fmi3UInt32)
GET_OTHER(Int64, fmi3Int64)
GET_OTHER(UInt64, fmi3UInt64)
GET_OTHER(Boolean, fmi3Boolean)
GET_OTHER(String, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         size_t sizes[], fmi3Binary values[], size_t nValues) {
  (void)vr;
  (void)sizes;
  (void)values;
  (void)nValues;
  return only_float64(instance, "fmi3GetBinary", LIVE, LIVE, nvr);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const size_t sizes[], const fmi3Binary values[], size_t nValues) {
  (void)vr;
  (void)sizes;
  (void)values;
  (void)nValues;
  return only_float64(instance, "fmi3SetBinary", ME_SET_OTHER, CS_SET, nvr);
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Clock values[]) {
  (void)vr;
  (void)values;
  return only_float64(instance, "fmi3GetClock", LIVE, LIVE, nvr);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Clock values[]) {
  (void)vr;
  (void)values;
  return only_float64(instance, "fmi3SetClock", LIVE, LIVE, nvr);
}

static fmi3Status not_offered(fmi3Instance instance, const char* what) {
  INSTANCE(what, LIVE, LIVE);
  return (fmi3Status)fismc_refuse(c->core, "%s is not offered by this FMU", what);
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference vr,
                                               size_t* n) {
  (void)vr;
  (void)n;
  return not_offered(instance, "fmi3GetNumberOfVariableDependencies");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[], size_t n) {
  (void)dependent;
  (void)elementIndicesOfDependent;
  (void)independents;
  (void)elementIndicesOfIndependents;
  (void)dependencyKinds;
  (void)n;
  return not_offered(instance, "fmi3GetVariableDependencies");
}

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState* state) {
  INSTANCE("fmi3GetFMUState", LIVE, LIVE);
  return (fmi3Status)fismc_state_save(c->core, state);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState state) {
  INSTANCE("fmi3SetFMUState", LIVE, LIVE);
  return (fmi3Status)fismc_state_restore(c->core, state);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState* state) {
  INSTANCE("fmi3FreeFMUState", LIVE, LIVE);
  fismc_state_release(state);
  return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState state, size_t* size) {
  (void)state;
  INSTANCE("fmi3SerializedFMUStateSize", LIVE, LIVE);
  if (!size) return fmi3Error;
  *size = fismc_state_size();
  return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState state, fmi3Byte bytes[], size_t size) {
  INSTANCE("fmi3SerializeFMUState", LIVE, LIVE);
  return (fmi3Status)fismc_state_serialize(c->core, state, (char*)bytes, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte bytes[], size_t size, fmi3FMUState* state) {
  INSTANCE("fmi3DeserializeFMUState", LIVE, LIVE);
  return (fmi3Status)fismc_state_deserialize(c->core, (const char*)bytes, size, state);
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference u[],
                                        size_t nu, const fmi3ValueReference k[], size_t nk,
                                        const fmi3Float64 seed[], size_t ns,
                                        fmi3Float64 sens[], size_t nsens) {
  (void)u, (void)k, (void)seed, (void)ns, (void)sens, (void)nsens;
  INSTANCE("fmi3GetDirectionalDerivative", EVALUATE, CS_EVALUATE);
  if (nu == 0 || nk == 0) return fmi3OK;
  return (fmi3Status)fismc_refuse(c->core, "fmi3GetDirectionalDerivative is not offered by this "
                                  "FMU");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference u[],
                                    size_t nu, const fmi3ValueReference k[], size_t nk,
                                    const fmi3Float64 seed[], size_t ns, fmi3Float64 sens[],
                                    size_t nsens) {
  (void)u, (void)k, (void)seed, (void)ns, (void)sens, (void)nsens;
  INSTANCE("fmi3GetAdjointDerivative", EVALUATE, CS_EVALUATE);
  if (nu == 0 || nk == 0) return fmi3OK;
  return (fmi3Status)fismc_refuse(c->core, "fmi3GetAdjointDerivative is not offered by this "
                                  "FMU");
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
  return not_offered(instance, "fmi3EnterConfigurationMode");
}
fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
  return not_offered(instance, "fmi3ExitConfigurationMode");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[],
                                  size_t nvr, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[]) {
  (void)vr, (void)nvr, (void)intervals, (void)qualifiers;
  return not_offered(instance, "fmi3GetIntervalDecimal");
}
fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[],
                                   size_t nvr, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[]) {
  (void)vr, (void)nvr, (void)counters, (void)resolutions, (void)qualifiers;
  return not_offered(instance, "fmi3GetIntervalFraction");
}
fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                               fmi3Float64 shifts[]) {
  (void)vr, (void)nvr, (void)shifts;
  return not_offered(instance, "fmi3GetShiftDecimal");
}
fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
  (void)vr, (void)nvr, (void)counters, (void)resolutions;
  return not_offered(instance, "fmi3GetShiftFraction");
}
fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[],
                                  size_t nvr, const fmi3Float64 intervals[]) {
  (void)vr, (void)nvr, (void)intervals;
  return not_offered(instance, "fmi3SetIntervalDecimal");
}
fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[],
                                   size_t nvr, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[]) {
  (void)vr, (void)nvr, (void)counters, (void)resolutions;
  return not_offered(instance, "fmi3SetIntervalFraction");
}
fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                               const fmi3Float64 shifts[]) {
  (void)vr, (void)nvr, (void)shifts;
  return not_offered(instance, "fmi3SetShiftDecimal");
}
fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
  (void)vr, (void)nvr, (void)counters, (void)resolutions;
  return not_offered(instance, "fmi3SetShiftFraction");
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
  INSTANCE("fmi3EvaluateDiscreteStates", FISMC_EVENT_MODE, FISMC_EVENT_MODE);
  return fmi3OK;
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean* discreteStatesNeedUpdate,
                                    fmi3Boolean* terminateSimulation,
                                    fmi3Boolean* nominalsOfContinuousStatesChanged,
                                    fmi3Boolean* valuesOfContinuousStatesChanged,
                                    fmi3Boolean* nextEventTimeDefined,
                                    fmi3Float64* nextEventTime) {
  INSTANCE("fmi3UpdateDiscreteStates", FISMC_EVENT_MODE, FISMC_EVENT_MODE);
  double next = fismc_next_event(c->core->v.t);
  if (discreteStatesNeedUpdate) *discreteStatesNeedUpdate = fmi3False;
  if (terminateSimulation) *terminateSimulation = fmi3False;
  if (nominalsOfContinuousStatesChanged) *nominalsOfContinuousStatesChanged = fmi3False;
  if (valuesOfContinuousStatesChanged) *valuesOfContinuousStatesChanged = fmi3False;
  if (nextEventTimeDefined) *nextEventTimeDefined = next >= 0.0 ? fmi3True : fmi3False;
  if (nextEventTime) *nextEventTime = next >= 0.0 ? next : 0.0;
  return fmi3OK;
}

/* --- Model Exchange ------------------------------------------------------------------- */

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
  INSTANCE("fmi3EnterContinuousTimeMode", FISMC_EVENT_MODE, FISMC_NOWHERE);
  c->core->phase = FISMC_PHASE_CONTINUOUS;
  return fmi3OK;
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetPrior,
                                       fmi3Boolean* enterEventMode, fmi3Boolean* terminate) {
  (void)noSetPrior;
  INSTANCE("fmi3CompletedIntegratorStep", FISMC_CONTINUOUS, FISMC_NOWHERE);
  if (enterEventMode) *enterEventMode = fmi3False;
  if (terminate) *terminate = fmi3False;
  return fismc_check_states(c->core) == FISMC_OK ? fmi3OK : fmi3Error;
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
  INSTANCE("fmi3SetTime", FISMC_EVENT_MODE | FISMC_CONTINUOUS, FISMC_NOWHERE);
  if (!isfinite(time)) return FAIL("fmi3SetTime: time is not finite");
  c->core->v.t = time;
  fismc_changed(c->core);
  return fmi3OK;
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 x[], size_t nx) {
  INSTANCE("fmi3SetContinuousStates", FISMC_CONTINUOUS, FISMC_NOWHERE);
  if (nx != (size_t)fismc_nx || (nx && !x))
    return FAIL("fmi3SetContinuousStates: %zu states given, %d expected", nx, fismc_nx);
  for (size_t i = 0; i < nx; i++)
    if (!isfinite(x[i])) return FAIL("fmi3SetContinuousStates: state %zu is not finite", i);
  memcpy(c->core->v.x, x, sizeof(double) * nx);
  fismc_changed(c->core);
  return fmi3OK;
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 dx[], size_t nx) {
  INSTANCE("fmi3GetContinuousStateDerivatives", EVALUATE, FISMC_NOWHERE);
  if (nx != (size_t)fismc_nx || (nx && !dx))
    return FAIL("fmi3GetContinuousStateDerivatives: %zu states asked, %d exist", nx, fismc_nx);
  return fismc_derivatives(c->core, dx) == FISMC_OK ? fmi3OK : fmi3Error;
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 indicators[], size_t n) {
  (void)indicators;
  INSTANCE("fmi3GetEventIndicators", EVALUATE, FISMC_NOWHERE);
  return n == 0 ? fmi3OK
                : (fmi3Status)fismc_refuse(c->core, "fmi3GetEventIndicators: %zu asked, this "
                                           "FMU has none", n);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 x[], size_t nx) {
  INSTANCE("fmi3GetContinuousStates", EVALUATE, FISMC_NOWHERE);
  if (nx != (size_t)fismc_nx || (nx && !x))
    return FAIL("fmi3GetContinuousStates: %zu asked, %d exist", nx, fismc_nx);
  memcpy(x, c->core->v.x, sizeof(double) * nx);
  return fmi3OK;
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 x[], size_t nx) {
  INSTANCE("fmi3GetNominalsOfContinuousStates", EVALUATE, FISMC_NOWHERE);
  if (nx != (size_t)fismc_nx || (nx && !x)) return fmi3Error;
  for (size_t i = 0; i < nx; i++) x[i] = 1.0;
  return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t* n) {
  INSTANCE("fmi3GetNumberOfEventIndicators", LIVE, FISMC_NOWHERE);
  if (!n) return fmi3Error;
  *n = 0;
  return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t* n) {
  INSTANCE("fmi3GetNumberOfContinuousStates", LIVE, FISMC_NOWHERE);
  if (!n) return fmi3Error;
  *n = (size_t)fismc_nx;
  return fmi3OK;
}

/* --- Co-Simulation -------------------------------------------------------------------- */

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
  INSTANCE("fmi3EnterStepMode", FISMC_NOWHERE, FISMC_EVENT_MODE);
  c->core->phase = FISMC_PHASE_STEP;
  return fmi3OK;
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[],
                                    size_t nvr, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
  (void)vr, (void)orders, (void)values, (void)nValues;
  INSTANCE("fmi3GetOutputDerivatives", FISMC_NOWHERE,
           FISMC_STEP_MODE | FISMC_TERMINATED | FISMC_FAILED);
  return nvr == 0 ? fmi3OK
                  : (fmi3Status)fismc_refuse(c->core, "fmi3GetOutputDerivatives is not offered "
                                             "by this FMU");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePrior,
                      fmi3Boolean* eventHandlingNeeded, fmi3Boolean* terminateSimulation,
                      fmi3Boolean* earlyReturn, fmi3Float64* lastSuccessfulTime) {
  (void)noSetFMUStatePrior;
  INSTANCE("fmi3DoStep", FISMC_NOWHERE, FISMC_STEP_MODE);
  if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
  if (terminateSimulation) *terminateSimulation = fmi3False;
  if (earlyReturn) *earlyReturn = fmi3False;
  double t = c->core->v.t;
  if (lastSuccessfulTime) *lastSuccessfulTime = t;
  if (!isfinite(currentCommunicationPoint) || !isfinite(communicationStepSize))
    return FAIL("fmi3DoStep: the communication point (%g s) and step (%g s) must be finite",
                currentCommunicationPoint, communicationStepSize);
  if (!(fabs(currentCommunicationPoint - t) <= 1e-9 * (1.0 + fabs(t))))
    return FAIL("fmi3DoStep at t = %g s, but the FMU is at t = %g s", currentCommunicationPoint,
                t);
  if (!(communicationStepSize >= 0.0))
    return FAIL("fmi3DoStep: the step must be >= 0, got %g", communicationStepSize);
  c->core->v.t = currentCommunicationPoint;
  if (fismc_step(c->core, communicationStepSize) != FISMC_OK) return fmi3Error;
  if (lastSuccessfulTime) *lastSuccessfulTime = c->core->v.t;
  return fmi3OK;
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
  (void)clockReference, (void)activationTime;
  return not_offered(instance, "fmi3ActivateModelPartition");
}
