/*
 * FMI 2.0 Model Exchange and Co-Simulation on the fismc core (fismc_core.h).
 * Every function checks its instance and the call sequence; none aborts or exits.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fismc_core.h"
#include "fismc_model.h"
#include "fmi2Functions.h"

typedef struct {
  fismc_instance* core;
  fmi2CallbackLogger logger;
  fmi2ComponentEnvironment env;
  char name[128];
} fmi2_instance;

/* Where each function may be called: the state machines of the FMI 2.0 standard, for Model
 * Exchange (section 3.2.3) and Co-Simulation (section 4.2.4); FISMC_PHASE_STEP is the
 * slave's stepComplete (steps are never asynchronous here, so there is no stepInProgress,
 * stepFailed or stepCanceled). A call outside its phases is refused with a message and
 * leaves the instance as it was. */
#define ME_LIVE (FISMC_INSTANTIATED | FISMC_INITIALIZATION | FISMC_EVENT_MODE | \
                 FISMC_CONTINUOUS | FISMC_TERMINATED | FISMC_FAILED)
#define CS_LIVE (FISMC_INSTANTIATED | FISMC_INITIALIZATION | FISMC_STEP_MODE | \
                 FISMC_TERMINATED | FISMC_FAILED)
#define ME_GET (ME_LIVE & ~FISMC_INSTANTIATED)
#define CS_GET (CS_LIVE & ~FISMC_INSTANTIATED)
#define ME_SET_REAL (FISMC_INSTANTIATED | FISMC_INITIALIZATION | FISMC_EVENT_MODE | \
                     FISMC_CONTINUOUS)
#define ME_SET_OTHER (FISMC_INSTANTIATED | FISMC_INITIALIZATION | FISMC_EVENT_MODE)
#define CS_SET (FISMC_INSTANTIATED | FISMC_INITIALIZATION | FISMC_STEP_MODE)
#define ME_EVALUATE (FISMC_INITIALIZATION | FISMC_EVENT_MODE | FISMC_CONTINUOUS | \
                     FISMC_TERMINATED | FISMC_FAILED)

static void log_message(void* env, int status, const char* category, const char* message) {
  fmi2_instance* c = (fmi2_instance*)env;
  if (!c->logger) return;
  char escaped[2048]; /* the logger takes a format: a '%' of the message is doubled */
  size_t j = 0;
  for (size_t i = 0; message[i] && j + 2 < sizeof escaped; i++) {
    if (message[i] == '%') escaped[j++] = '%';
    escaped[j++] = message[i];
  }
  escaped[j] = '\0';
  c->logger(c->env, c->name, (fmi2Status)status, category, escaped);
}

/* c, the instance, if it is alive and may call function in its phase (masks me, cs) */
#define INSTANCE(function, me, cs)                                             \
  fmi2_instance* c = (fmi2_instance*)component;                                \
  if (!fismc_alive(c)) return fmi2Error;                                       \
  if (fismc_check_phase(c->core, function, (me), (cs)) != FISMC_OK) return fmi2Error

const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char* fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component component, fmi2Boolean loggingOn, size_t n,
                               const fmi2String categories[]) {
  (void)n;
  (void)categories;
  INSTANCE("fmi2SetDebugLogging", ME_LIVE, CS_LIVE);
  c->core->logging = loggingOn;
  return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String location, const fmi2CallbackFunctions* functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
  (void)location;
  (void)visible;
  fmi2CallbackLogger logger = functions ? functions->logger : NULL;
  fmi2ComponentEnvironment env = functions ? functions->componentEnvironment : NULL;
  const char* name = instanceName ? instanceName : "fismc";
  if (fmuType != fmi2ModelExchange && fmuType != fmi2CoSimulation) {
    if (logger) logger(env, name, fmi2Error, "logStatusError", "unknown FMU type");
    return NULL;
  }
  if (!fmuGUID || strcmp(fmuGUID, fismc_token) != 0) {
    if (logger)
      logger(env, name, fmi2Error, "logStatusError",
             "the GUID does not match this FMU's modelDescription.xml");
    return NULL;
  }
  fmi2_instance* c = (fmi2_instance*)calloc(1, sizeof(fmi2_instance));
  if (!c) return NULL;
  c->logger = logger;
  c->env = env;
  snprintf(c->name, sizeof c->name, "%s", name);
  c->core = fismc_new(name, fmuType == fmi2CoSimulation ? FISMC_CS : FISMC_ME, log_message, c,
                      loggingOn);
  if (!c->core || fismc_register(c) != FISMC_OK) {
    if (logger) logger(env, name, fmi2Error, "logStatusError", "out of memory");
    fismc_free(c->core);
    free(c);
    return NULL;
  }
  return c;
}

void fmi2FreeInstance(fmi2Component component) {
  fmi2_instance* c = (fmi2_instance*)component;
  if (!fismc_alive(c)) return; /* freed before, or never ours: nothing to free */
  fismc_unregister(c);
  fismc_free(c->core);
  free(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component component, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime, fmi2Boolean stopTimeDefined,
                               fmi2Real stopTime) {
  (void)toleranceDefined;
  (void)tolerance;
  INSTANCE("fmi2SetupExperiment", FISMC_INSTANTIATED, FISMC_INSTANTIATED);
  if (!isfinite(startTime)) return (fmi2Status)fismc_fail(c->core, "startTime must be finite");
  if (stopTimeDefined && !(stopTime >= startTime))
    return (fmi2Status)fismc_fail(c->core, "stopTime = %g s is before startTime = %g s",
                                  stopTime, startTime);
  if (fismc_set_horizon(c->core, stopTimeDefined ? stopTime : fismc_ref_horizon,
                        stopTimeDefined) != FISMC_OK)
    return fmi2Error;
  c->core->v.t = startTime;
  return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component component) {
  INSTANCE("fmi2EnterInitializationMode", FISMC_INSTANTIATED, FISMC_INSTANTIATED);
  c->core->phase = FISMC_PHASE_INITIALIZATION;
  return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component component) {
  INSTANCE("fmi2ExitInitializationMode", FISMC_INITIALIZATION, FISMC_INITIALIZATION);
  if (fismc_check_parameters(c->core) != FISMC_OK) return fmi2Error;
  fismc_start(c->core);
  c->core->phase = c->core->kind == FISMC_CS ? FISMC_PHASE_STEP : FISMC_PHASE_EVENT;
  return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component component) {
  INSTANCE("fmi2Terminate", FISMC_EVENT_MODE | FISMC_CONTINUOUS, FISMC_STEP_MODE);
  c->core->phase = FISMC_PHASE_TERMINATED;
  return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component component) {
  INSTANCE("fmi2Reset", ME_LIVE, CS_LIVE);
  fismc_reset(c->core);
  return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
  INSTANCE("fmi2GetReal", ME_GET, CS_GET);
  if (nvr > 0 && (!vr || !value)) return (fmi2Status)fismc_fail(c->core, "fmi2GetReal: NULL array");
  for (size_t i = 0; i < nvr; i++)
    if (fismc_get(c->core, vr[i], &value[i]) != FISMC_OK) return fmi2Error;
  return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
  INSTANCE("fmi2SetReal", ME_SET_REAL, CS_SET);
  if (nvr > 0 && (!vr || !value)) return (fmi2Status)fismc_fail(c->core, "fmi2SetReal: NULL array");
  for (size_t i = 0; i < nvr; i++)
    if (fismc_set(c->core, vr[i], value[i]) != FISMC_OK) return fmi2Error;
  return fmi2OK;
}

static fmi2Status no_variables(fmi2Component component, const char* function, unsigned me,
                               unsigned cs, size_t nvr) {
  INSTANCE(function, me, cs);
  if (nvr == 0) return fmi2OK;
  return (fmi2Status)fismc_refuse(c->core, "%s: this FMU has only Real variables", function);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
  (void)vr;
  (void)value;
  return no_variables(c, "fmi2GetInteger", ME_GET, CS_GET, nvr);
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
  (void)vr;
  (void)value;
  return no_variables(c, "fmi2GetBoolean", ME_GET, CS_GET, nvr);
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
  (void)vr;
  (void)value;
  return no_variables(c, "fmi2GetString", ME_GET, CS_GET, nvr);
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
  (void)vr;
  (void)value;
  return no_variables(c, "fmi2SetInteger", ME_SET_OTHER, CS_SET, nvr);
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
  (void)vr;
  (void)value;
  return no_variables(c, "fmi2SetBoolean", ME_SET_OTHER, CS_SET, nvr);
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
  (void)vr;
  (void)value;
  return no_variables(c, "fmi2SetString", ME_SET_OTHER, CS_SET, nvr);
}

/* --- FMU state ------------------------------------------------------------------------ */

fmi2Status fmi2GetFMUstate(fmi2Component component, fmi2FMUstate* state) {
  INSTANCE("fmi2GetFMUstate", ME_LIVE, CS_LIVE);
  return (fmi2Status)fismc_state_save(c->core, state);
}

fmi2Status fmi2SetFMUstate(fmi2Component component, fmi2FMUstate state) {
  INSTANCE("fmi2SetFMUstate", ME_LIVE, CS_LIVE);
  return (fmi2Status)fismc_state_restore(c->core, state);
}

fmi2Status fmi2FreeFMUstate(fmi2Component component, fmi2FMUstate* state) {
  INSTANCE("fmi2FreeFMUstate", ME_LIVE, CS_LIVE);
  fismc_state_release(state);
  return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component component, fmi2FMUstate state, size_t* size) {
  (void)state;
  INSTANCE("fmi2SerializedFMUstateSize", ME_LIVE, CS_LIVE);
  if (!size) return fmi2Error;
  *size = fismc_state_size();
  return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component component, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
  INSTANCE("fmi2SerializeFMUstate", ME_LIVE, CS_LIVE);
  return (fmi2Status)fismc_state_serialize(c->core, state, (char*)bytes, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component component, const fmi2Byte bytes[], size_t size, fmi2FMUstate* state) {
  INSTANCE("fmi2DeSerializeFMUstate", ME_LIVE, CS_LIVE);
  return (fmi2Status)fismc_state_deserialize(c->core, (const char*)bytes, size, state);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component component, const fmi2ValueReference u[],
                                        size_t nu, const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real du[], fmi2Real dz[]) {
  (void)u;
  (void)z;
  (void)du;
  (void)dz;
  INSTANCE("fmi2GetDirectionalDerivative", ME_GET, CS_GET);
  if (nu == 0 || nz == 0) return fmi2OK;
  return (fmi2Status)fismc_refuse(c->core, "fmi2GetDirectionalDerivative: directional "
                                  "derivatives are not provided");
}

/* --- Model Exchange ------------------------------------------------------------------- */

fmi2Status fmi2EnterEventMode(fmi2Component component) {
  INSTANCE("fmi2EnterEventMode", FISMC_EVENT_MODE | FISMC_CONTINUOUS, FISMC_NOWHERE);
  c->core->phase = FISMC_PHASE_EVENT;
  return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component component, fmi2EventInfo* info) {
  INSTANCE("fmi2NewDiscreteStates", FISMC_EVENT_MODE, FISMC_NOWHERE);
  if (!info) return fmi2Error;
  double next = fismc_next_event(c->core->v.t);
  info->newDiscreteStatesNeeded = fmi2False;
  info->terminateSimulation = fmi2False;
  info->nominalsOfContinuousStatesChanged = fmi2False;
  info->valuesOfContinuousStatesChanged = fmi2False;
  info->nextEventTimeDefined = next >= 0.0 ? fmi2True : fmi2False;
  info->nextEventTime = next >= 0.0 ? next : 0.0;
  return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component component) {
  INSTANCE("fmi2EnterContinuousTimeMode", FISMC_EVENT_MODE, FISMC_NOWHERE);
  c->core->phase = FISMC_PHASE_CONTINUOUS;
  return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component component, fmi2Boolean noSetPrior,
                                       fmi2Boolean* enterEventMode, fmi2Boolean* terminate) {
  (void)noSetPrior;
  INSTANCE("fmi2CompletedIntegratorStep", FISMC_CONTINUOUS, FISMC_NOWHERE);
  if (enterEventMode) *enterEventMode = fmi2False;
  if (terminate) *terminate = fmi2False;
  return fismc_check_states(c->core) == FISMC_OK ? fmi2OK : fmi2Error;
}

fmi2Status fmi2SetTime(fmi2Component component, fmi2Real time) {
  INSTANCE("fmi2SetTime", FISMC_EVENT_MODE | FISMC_CONTINUOUS, FISMC_NOWHERE);
  if (!isfinite(time)) return (fmi2Status)fismc_fail(c->core, "fmi2SetTime: time is not finite");
  c->core->v.t = time;
  fismc_changed(c->core);
  return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component component, const fmi2Real x[], size_t nx) {
  INSTANCE("fmi2SetContinuousStates", FISMC_CONTINUOUS, FISMC_NOWHERE);
  if (nx != (size_t)fismc_nx || (nx && !x))
    return (fmi2Status)fismc_fail(c->core, "fmi2SetContinuousStates: %zu states given, %d expected",
                                  nx, fismc_nx);
  for (size_t i = 0; i < nx; i++)
    if (!isfinite(x[i]))
      return (fmi2Status)fismc_fail(c->core, "fmi2SetContinuousStates: state %zu is not finite", i);
  memcpy(c->core->v.x, x, sizeof(double) * nx);
  fismc_changed(c->core);
  return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component component, fmi2Real dx[], size_t nx) {
  INSTANCE("fmi2GetDerivatives", ME_EVALUATE & ~FISMC_INITIALIZATION, FISMC_NOWHERE);
  if (nx != (size_t)fismc_nx || (nx && !dx))
    return (fmi2Status)fismc_fail(c->core, "fmi2GetDerivatives: %zu states asked, %d exist", nx,
                                  fismc_nx);
  return fismc_derivatives(c->core, dx) == FISMC_OK ? fmi2OK : fmi2Error;
}

fmi2Status fmi2GetEventIndicators(fmi2Component component, fmi2Real indicators[], size_t ni) {
  (void)indicators;
  INSTANCE("fmi2GetEventIndicators", ME_EVALUATE, FISMC_NOWHERE);
  return ni == 0 ? fmi2OK
                 : (fmi2Status)fismc_refuse(c->core, "fmi2GetEventIndicators: %zu asked, this "
                                          "FMU has none", ni);
}

fmi2Status fmi2GetContinuousStates(fmi2Component component, fmi2Real x[], size_t nx) {
  INSTANCE("fmi2GetContinuousStates", ME_EVALUATE, FISMC_NOWHERE);
  if (nx != (size_t)fismc_nx || (nx && !x))
    return (fmi2Status)fismc_fail(c->core, "fmi2GetContinuousStates: %zu asked, %d exist", nx,
                                  fismc_nx);
  memcpy(x, c->core->v.x, sizeof(double) * nx);
  return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component component, fmi2Real x[], size_t nx) {
  INSTANCE("fmi2GetNominalsOfContinuousStates", (ME_EVALUATE & ~FISMC_INITIALIZATION) | FISMC_INSTANTIATED, FISMC_NOWHERE);
  if (nx != (size_t)fismc_nx || (nx && !x)) return fmi2Error;
  for (size_t i = 0; i < nx; i++) x[i] = 1.0;
  return fmi2OK;
}

/* --- Co-Simulation -------------------------------------------------------------------- */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component component, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
  (void)vr;
  (void)order;
  (void)value;
  INSTANCE("fmi2SetRealInputDerivatives", FISMC_NOWHERE, CS_SET);
  return nvr == 0 ? fmi2OK
                  : (fmi2Status)fismc_refuse(c->core, "fmi2SetRealInputDerivatives: input "
                                             "derivatives are not supported");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component component, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[], fmi2Real value[]) {
  (void)vr;
  (void)order;
  (void)value;
  INSTANCE("fmi2GetRealOutputDerivatives", FISMC_NOWHERE,
           FISMC_STEP_MODE | FISMC_TERMINATED | FISMC_FAILED);
  return nvr == 0 ? fmi2OK
                  : (fmi2Status)fismc_refuse(c->core, "fmi2GetRealOutputDerivatives: output "
                                             "derivatives are not supported");
}

fmi2Status fmi2DoStep(fmi2Component component, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
  (void)noSetFMUStatePriorToCurrentPoint;
  INSTANCE("fmi2DoStep", FISMC_NOWHERE, FISMC_STEP_MODE);
  double t = c->core->v.t;
  if (!isfinite(currentCommunicationPoint) || !isfinite(communicationStepSize))
    return (fmi2Status)fismc_fail(c->core, "fmi2DoStep: the communication point (%g s) and "
                                  "step (%g s) must be finite", currentCommunicationPoint,
                                  communicationStepSize);
  if (!(fabs(currentCommunicationPoint - t) <= 1e-9 * (1.0 + fabs(t))))
    return (fmi2Status)fismc_fail(c->core, "fmi2DoStep at t = %g s, but the FMU is at t = %g s",
                                  currentCommunicationPoint, t);
  if (!(communicationStepSize >= 0.0))
    return (fmi2Status)fismc_fail(c->core, "fmi2DoStep: the step must be >= 0, got %g",
                                  communicationStepSize);
  c->core->v.t = currentCommunicationPoint;
  return fismc_step(c->core, communicationStepSize) == FISMC_OK ? fmi2OK : fmi2Error;
}

fmi2Status fmi2CancelStep(fmi2Component component) {
  INSTANCE("fmi2CancelStep", FISMC_NOWHERE, FISMC_STEP_MODE);
  return (fmi2Status)fismc_refuse(c->core, "fmi2CancelStep: no step is in progress (steps "
                                  "are not asynchronous)");
}

fmi2Status fmi2GetStatus(fmi2Component component, const fmi2StatusKind s, fmi2Status* value) {
  (void)s;
  (void)value;
  INSTANCE("fmi2GetStatus", FISMC_NOWHERE, CS_GET & ~FISMC_INITIALIZATION);
  return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component component, const fmi2StatusKind s, fmi2Real* value) {
  INSTANCE("fmi2GetRealStatus", FISMC_NOWHERE, CS_GET & ~FISMC_INITIALIZATION);
  if (s != fmi2LastSuccessfulTime || !value) return fmi2Discard;
  *value = c->core->v.t;
  return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component component, const fmi2StatusKind s,
                                fmi2Integer* value) {
  (void)s;
  (void)value;
  INSTANCE("fmi2GetIntegerStatus", FISMC_NOWHERE, CS_GET & ~FISMC_INITIALIZATION);
  return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component component, const fmi2StatusKind s,
                                fmi2Boolean* value) {
  INSTANCE("fmi2GetBooleanStatus", FISMC_NOWHERE, CS_GET & ~FISMC_INITIALIZATION);
  if (s != fmi2Terminated || !value) return fmi2Discard;
  *value = fmi2False; /* the slave never asks to end the simulation */
  return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component component, const fmi2StatusKind s,
                               fmi2String* value) {
  (void)s;
  (void)value;
  INSTANCE("fmi2GetStringStatus", FISMC_NOWHERE, CS_GET & ~FISMC_INITIALIZATION);
  return fmi2Discard;
}
