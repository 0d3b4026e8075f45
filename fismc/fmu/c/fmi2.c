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

#define ALL (~0u)
#define RUNNING (FISMC_IN(FISMC_STEP) | FISMC_IN(FISMC_EVENT) | FISMC_IN(FISMC_CONTINUOUS))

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

#define INSTANCE(function, allowed)                                             \
  fmi2_instance* c = (fmi2_instance*)component;                                 \
  if (!c || !c->core) return fmi2Error;                                         \
  if (fismc_check_phase(c->core, function, (allowed)) != FISMC_OK) return fmi2Error

const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char* fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component component, fmi2Boolean loggingOn, size_t n,
                               const fmi2String categories[]) {
  (void)n;
  (void)categories;
  INSTANCE("fmi2SetDebugLogging", ALL);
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
  if (!c->core) {
    if (logger) logger(env, name, fmi2Error, "logStatusError", "out of memory");
    free(c);
    return NULL;
  }
  return c;
}

void fmi2FreeInstance(fmi2Component component) {
  fmi2_instance* c = (fmi2_instance*)component;
  if (!c) return;
  fismc_free(c->core);
  free(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component component, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime, fmi2Boolean stopTimeDefined,
                               fmi2Real stopTime) {
  (void)toleranceDefined;
  (void)tolerance;
  INSTANCE("fmi2SetupExperiment", FISMC_IN(FISMC_INSTANTIATED));
  if (!isfinite(startTime)) return (fmi2Status)fismc_fail(c->core, "startTime must be finite");
  if (fismc_nr > 0 && stopTimeDefined && stopTime > fismc_ref_horizon + 1e-9)
    return (fmi2Status)fismc_fail(c->core,
                                  "stopTime = %g s is past the reference's horizon, %g s",
                                  stopTime, fismc_ref_horizon);
  c->core->v.t = startTime;
  return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component component) {
  INSTANCE("fmi2EnterInitializationMode", FISMC_IN(FISMC_INSTANTIATED));
  c->core->phase = FISMC_INITIALIZATION;
  return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component component) {
  INSTANCE("fmi2ExitInitializationMode", FISMC_IN(FISMC_INITIALIZATION));
  if (fismc_check_parameters(c->core) != FISMC_OK) return fmi2Error;
  fismc_start(c->core);
  c->core->phase = c->core->kind == FISMC_CS ? FISMC_STEP : FISMC_EVENT;
  return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component component) {
  INSTANCE("fmi2Terminate", RUNNING | FISMC_IN(FISMC_INITIALIZATION));
  c->core->phase = FISMC_TERMINATED;
  return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component component) {
  INSTANCE("fmi2Reset", ALL);
  fismc_reset(c->core);
  return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
  INSTANCE("fmi2GetReal", ALL);
  if (nvr > 0 && (!vr || !value)) return (fmi2Status)fismc_fail(c->core, "fmi2GetReal: NULL array");
  for (size_t i = 0; i < nvr; i++)
    if (fismc_get(c->core, vr[i], &value[i]) != FISMC_OK) return fmi2Error;
  return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
  INSTANCE("fmi2SetReal", ALL & ~FISMC_IN(FISMC_FAILED) & ~FISMC_IN(FISMC_TERMINATED));
  if (nvr > 0 && (!vr || !value)) return (fmi2Status)fismc_fail(c->core, "fmi2SetReal: NULL array");
  for (size_t i = 0; i < nvr; i++)
    if (fismc_set(c->core, vr[i], value[i]) != FISMC_OK) return fmi2Error;
  return fmi2OK;
}

static fmi2Status no_variables(fmi2Component component, const char* function, size_t nvr) {
  INSTANCE(function, ALL);
  if (nvr == 0) return fmi2OK;
  return (fmi2Status)fismc_fail(c->core, "%s: this FMU has only Real variables", function);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
  (void)vr;
  (void)value;
  return no_variables(c, "fmi2GetInteger", nvr);
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
  (void)vr;
  (void)value;
  return no_variables(c, "fmi2GetBoolean", nvr);
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
  (void)vr;
  (void)value;
  return no_variables(c, "fmi2GetString", nvr);
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
  (void)vr;
  (void)value;
  return no_variables(c, "fmi2SetInteger", nvr);
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
  (void)vr;
  (void)value;
  return no_variables(c, "fmi2SetBoolean", nvr);
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
  (void)vr;
  (void)value;
  return no_variables(c, "fmi2SetString", nvr);
}

/* --- FMU state ------------------------------------------------------------------------ */

fmi2Status fmi2GetFMUstate(fmi2Component component, fmi2FMUstate* state) {
  INSTANCE("fmi2GetFMUstate", ALL & ~FISMC_IN(FISMC_FAILED));
  return (fmi2Status)fismc_state_save(c->core, state);
}

fmi2Status fmi2SetFMUstate(fmi2Component component, fmi2FMUstate state) {
  INSTANCE("fmi2SetFMUstate", ALL);
  return (fmi2Status)fismc_state_restore(c->core, state);
}

fmi2Status fmi2FreeFMUstate(fmi2Component component, fmi2FMUstate* state) {
  INSTANCE("fmi2FreeFMUstate", ALL);
  fismc_state_release(state);
  return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component component, fmi2FMUstate state, size_t* size) {
  (void)state;
  INSTANCE("fmi2SerializedFMUstateSize", ALL);
  if (!size) return fmi2Error;
  *size = fismc_state_size();
  return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component component, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
  INSTANCE("fmi2SerializeFMUstate", ALL);
  return (fmi2Status)fismc_state_serialize(c->core, state, (char*)bytes, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component component, const fmi2Byte bytes[], size_t size, fmi2FMUstate* state) {
  INSTANCE("fmi2DeSerializeFMUstate", ALL);
  return (fmi2Status)fismc_state_deserialize(c->core, (const char*)bytes, size, state);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component component, const fmi2ValueReference u[],
                                        size_t nu, const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real du[], fmi2Real dz[]) {
  (void)u;
  (void)nu;
  (void)z;
  (void)nz;
  (void)du;
  (void)dz;
  INSTANCE("fmi2GetDirectionalDerivative", ALL);
  return (fmi2Status)fismc_fail(c->core, "directional derivatives are not provided");
}

/* --- Model Exchange ------------------------------------------------------------------- */

fmi2Status fmi2EnterEventMode(fmi2Component component) {
  INSTANCE("fmi2EnterEventMode", FISMC_IN(FISMC_CONTINUOUS) | FISMC_IN(FISMC_EVENT));
  c->core->phase = FISMC_EVENT;
  return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component component, fmi2EventInfo* info) {
  INSTANCE("fmi2NewDiscreteStates", FISMC_IN(FISMC_EVENT));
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
  INSTANCE("fmi2EnterContinuousTimeMode", FISMC_IN(FISMC_EVENT));
  c->core->phase = FISMC_CONTINUOUS;
  return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component component, fmi2Boolean noSetPrior,
                                       fmi2Boolean* enterEventMode, fmi2Boolean* terminate) {
  (void)noSetPrior;
  INSTANCE("fmi2CompletedIntegratorStep", FISMC_IN(FISMC_CONTINUOUS));
  if (enterEventMode) *enterEventMode = fmi2False;
  if (terminate) *terminate = fmi2False;
  return fismc_check_states(c->core) == FISMC_OK ? fmi2OK : fmi2Error;
}

fmi2Status fmi2SetTime(fmi2Component component, fmi2Real time) {
  INSTANCE("fmi2SetTime", FISMC_IN(FISMC_EVENT) | FISMC_IN(FISMC_CONTINUOUS) |
                              FISMC_IN(FISMC_INSTANTIATED) | FISMC_IN(FISMC_INITIALIZATION));
  if (!isfinite(time)) return (fmi2Status)fismc_fail(c->core, "fmi2SetTime: time is not finite");
  c->core->v.t = time;
  fismc_changed(c->core);
  return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component component, const fmi2Real x[], size_t nx) {
  INSTANCE("fmi2SetContinuousStates", FISMC_IN(FISMC_CONTINUOUS) | FISMC_IN(FISMC_EVENT));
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
  INSTANCE("fmi2GetDerivatives", RUNNING | FISMC_IN(FISMC_INITIALIZATION));
  if (nx != (size_t)fismc_nx || (nx && !dx))
    return (fmi2Status)fismc_fail(c->core, "fmi2GetDerivatives: %zu states asked, %d exist", nx,
                                  fismc_nx);
  return fismc_derivatives(c->core, dx) == FISMC_OK ? fmi2OK : fmi2Error;
}

fmi2Status fmi2GetEventIndicators(fmi2Component component, fmi2Real indicators[], size_t ni) {
  (void)indicators;
  INSTANCE("fmi2GetEventIndicators", ALL);
  return ni == 0 ? fmi2OK : (fmi2Status)fismc_fail(c->core, "this FMU has no event indicators");
}

fmi2Status fmi2GetContinuousStates(fmi2Component component, fmi2Real x[], size_t nx) {
  INSTANCE("fmi2GetContinuousStates", ALL);
  if (nx != (size_t)fismc_nx || (nx && !x))
    return (fmi2Status)fismc_fail(c->core, "fmi2GetContinuousStates: %zu asked, %d exist", nx,
                                  fismc_nx);
  memcpy(x, c->core->v.x, sizeof(double) * nx);
  return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component component, fmi2Real x[], size_t nx) {
  INSTANCE("fmi2GetNominalsOfContinuousStates", ALL);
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
  INSTANCE("fmi2SetRealInputDerivatives", ALL);
  return nvr == 0 ? fmi2OK
                  : (fmi2Status)fismc_fail(c->core, "input derivatives are not supported");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component component, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[], fmi2Real value[]) {
  (void)vr;
  (void)order;
  (void)value;
  INSTANCE("fmi2GetRealOutputDerivatives", ALL);
  return nvr == 0 ? fmi2OK
                  : (fmi2Status)fismc_fail(c->core, "output derivatives are not supported");
}

fmi2Status fmi2DoStep(fmi2Component component, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
  (void)noSetFMUStatePriorToCurrentPoint;
  INSTANCE("fmi2DoStep", FISMC_IN(FISMC_STEP));
  double t = c->core->v.t;
  if (fabs(currentCommunicationPoint - t) > 1e-9 * (1.0 + fabs(t)))
    return (fmi2Status)fismc_fail(c->core, "fmi2DoStep at t = %g s, but the FMU is at t = %g s",
                                  currentCommunicationPoint, t);
  if (!(communicationStepSize >= 0.0))
    return (fmi2Status)fismc_fail(c->core, "fmi2DoStep: the step must be >= 0, got %g",
                                  communicationStepSize);
  c->core->v.t = currentCommunicationPoint;
  return fismc_step(c->core, communicationStepSize) == FISMC_OK ? fmi2OK : fmi2Error;
}

fmi2Status fmi2CancelStep(fmi2Component component) {
  INSTANCE("fmi2CancelStep", FISMC_IN(FISMC_STEP));
  return (fmi2Status)fismc_fail(c->core, "fmi2CancelStep: steps are not asynchronous");
}

fmi2Status fmi2GetStatus(fmi2Component component, const fmi2StatusKind s, fmi2Status* value) {
  (void)s;
  (void)value;
  INSTANCE("fmi2GetStatus", ALL);
  return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component component, const fmi2StatusKind s, fmi2Real* value) {
  INSTANCE("fmi2GetRealStatus", ALL);
  if (s != fmi2LastSuccessfulTime || !value) return fmi2Discard;
  *value = c->core->v.t;
  return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component component, const fmi2StatusKind s,
                                fmi2Integer* value) {
  (void)s;
  (void)value;
  INSTANCE("fmi2GetIntegerStatus", ALL);
  return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component component, const fmi2StatusKind s,
                                fmi2Boolean* value) {
  (void)s;
  (void)value;
  INSTANCE("fmi2GetBooleanStatus", ALL);
  return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component component, const fmi2StatusKind s,
                               fmi2String* value) {
  (void)s;
  (void)value;
  INSTANCE("fmi2GetStringStatus", ALL);
  return fmi2Discard;
}
