/* The FMI 2.0 API (Model Exchange and Co-Simulation) over a model of model.h. */
#include <stdio.h>
#include "fmi2Functions.h"
#include "core.h"

typedef struct {
    Core core;
    fmi2CallbackFunctions cb;
} Instance;

CORE_ACCESS(access_real, fmi2Real, FLOAT64, r, SAME, SAME)
CORE_ACCESS(access_integer, fmi2Integer, INT32, i, SAME, SAME)
CORE_ACCESS(access_boolean, fmi2Boolean, BOOLEAN, b, TO_BOOL, SAME)

static fmi2Status refuse(Instance *m, const char *what) {
    if (m->cb.logger) m->cb.logger(m->cb.componentEnvironment, m->core.name, fmi2Error, "error", what);
    return fmi2Error;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) { return fmi2OK; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean vis, fmi2Boolean log) {
    Instance *m = calloc(1, sizeof(Instance));
    if (!m) return NULL;
    m->core.cs = type == fmi2CoSimulation;
    m->core.name = "fmu";
    if (cb) m->cb = *cb;
    model_defaults(&m->core.s);
    return m;
}
void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol, fmi2Real t, fmi2Real t0, fmi2Boolean stop, fmi2Real t1) {
    ((Instance *)c)->core.s.time = t0;
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *m = c;
    if (m->core.cs) core_event(&m->core, false); /* Model Exchange: the importer's event iteration */
    model_calculate(&m->core.s);
    return fmi2OK;
}
fmi2Status fmi2Terminate(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) {
    Instance *m = c;
    memset(&m->core.s, 0, sizeof(State));
    model_defaults(&m->core.s);
    m->core.terminated = false;
    return fmi2OK;
}

#define ACCESSOR(FN, TYPE, ACCESS, CONST, SET)                                                  \
    fmi2Status FN(fmi2Component c, const fmi2ValueReference vr[], size_t n, CONST TYPE v[]) {  \
        return ACCESS(&((Instance *)c)->core, vr, n, (TYPE *)v, n, SET) ? fmi2OK               \
                                                                        : refuse(c, #FN ": bad value reference"); \
    }
ACCESSOR(fmi2GetReal, fmi2Real, access_real, , false)
ACCESSOR(fmi2SetReal, fmi2Real, access_real, const, true)
ACCESSOR(fmi2GetInteger, fmi2Integer, access_integer, , false)
ACCESSOR(fmi2SetInteger, fmi2Integer, access_integer, const, true)
ACCESSOR(fmi2GetBoolean, fmi2Boolean, access_boolean, , false)
ACCESSOR(fmi2SetBoolean, fmi2Boolean, access_boolean, const, true)
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) { return n ? refuse(c, "no String variables") : fmi2OK; }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) { return n ? refuse(c, "no String variables") : fmi2OK; }

#include "../fmi2_unsupported.h"

/* Model Exchange */
fmi2Status fmi2EnterEventMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *e) {
    const State *s = core_update(&((Instance *)c)->core);
    *e = (fmi2EventInfo){fmi2False, s->terminate, fmi2False, s->values_changed, s->next_defined, s->next_time};
    return fmi2OK;
}
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean s, fmi2Boolean *ev, fmi2Boolean *term) {
    *ev = core_completed_step(&((Instance *)c)->core);
    *term = fmi2False;
    return fmi2OK;
}
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) { ((Instance *)c)->core.s.time = t; return fmi2OK; }
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    return core_vector(&((Instance *)c)->core, SET_STATES, (double *)x, nx) ? fmi2OK
           : refuse(c, "fmi2SetContinuousStates: wrong number of states");
}
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) {
    return core_vector(&((Instance *)c)->core, DERIVATIVES, dx, nx) ? fmi2OK
           : refuse(c, "fmi2GetDerivatives: wrong number of states");
}
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz) {
    return core_vector(&((Instance *)c)->core, INDICATORS, z, nz) ? fmi2OK
           : refuse(c, "fmi2GetEventIndicators: wrong number of indicators");
}
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    return core_vector(&((Instance *)c)->core, GET_STATES, x, nx) ? fmi2OK
           : refuse(c, "fmi2GetContinuousStates: wrong number of states");
}
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    core_nominals(x, nx);
    return fmi2OK;
}

/* Co-Simulation: a stop request is a Discard with fmi2Terminated true */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], const fmi2Real v[]) { return fmi2Error; }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], fmi2Real v[]) { return fmi2Error; }
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set) {
    Instance *m = c;
    if (m->core.terminated) return refuse(c, "fmi2DoStep: the model has stopped");
    if (core_step(&m->core, t, h)) return fmi2OK;
    if (m->cb.logger) m->cb.logger(m->cb.componentEnvironment, m->core.name, fmi2Discard, "info", "the model asks to stop");
    return fmi2Discard;
}
fmi2Status fmi2CancelStep(fmi2Component c) { return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) { return fmi2Discard; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    if (k != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = ((Instance *)c)->core.s.time;
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) { return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    if (k != fmi2Terminated) return fmi2Discard;
    *v = ((Instance *)c)->core.terminated;
    return fmi2OK;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) { return fmi2Discard; }
