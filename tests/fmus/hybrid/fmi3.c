/* The FMI 3.0 API (Model Exchange and Co-Simulation) over a model of model.h. */
#include "fmi3Functions.h"
#include "core.h"

typedef struct {
    Core core;
    fmi3LogMessageCallback log;
} Instance;

CORE_ACCESS(access_float64, fmi3Float64, FLOAT64, r, SAME, SAME)
CORE_ACCESS(access_int32, fmi3Int32, INT32, i, SAME, SAME)
CORE_ACCESS(access_boolean, fmi3Boolean, BOOLEAN, b, SAME, SAME)

static fmi3Status refuse(fmi3Instance c, const char *what) {
    Instance *m = c;
    if (m->log) m->log(m->core.log_env, fmi3Error, "error", what);
    return fmi3Error;
}

static fmi3Instance create(bool cs, fmi3InstanceEnvironment env, fmi3LogMessageCallback log) {
    Instance *m = calloc(1, sizeof(Instance));
    if (!m) return NULL;
    m->core.cs = cs;
    m->core.log_env = env;
    m->log = log;
    model_defaults(&m->core.s);
    return m;
}

const char *fmi3GetVersion(void) { return fmi3Version; }
fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String cat[]) { return fmi3OK; }
fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String res, fmi3Boolean vis,
                                          fmi3Boolean log, fmi3InstanceEnvironment env, fmi3LogMessageCallback cb) {
    return create(false, env, cb);
}
fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String res, fmi3Boolean vis,
                                         fmi3Boolean log, fmi3Boolean event_mode, fmi3Boolean early,
                                         const fmi3ValueReference req[], size_t nreq,
                                         fmi3InstanceEnvironment env, fmi3LogMessageCallback cb,
                                         fmi3IntermediateUpdateCallback upd) {
    return create(true, env, cb);
}
fmi3Instance fmi3InstantiateScheduledExecution(fmi3String name, fmi3String token, fmi3String res, fmi3Boolean vis,
                                               fmi3Boolean log, fmi3InstanceEnvironment env, fmi3LogMessageCallback cb,
                                               fmi3ClockUpdateCallback cu, fmi3LockPreemptionCallback lp,
                                               fmi3UnlockPreemptionCallback up) { return NULL; }
void fmi3FreeInstance(fmi3Instance c) { free(c); }
fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tol_defined, fmi3Float64 tol, fmi3Float64 t0,
                                       fmi3Boolean stop_defined, fmi3Float64 stop) {
    ((Instance *)c)->core.s.time = t0;
    return fmi3OK;
}
fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    Instance *m = c;
    if (m->core.cs) core_event(&m->core, false);
    model_calculate(&m->core.s);
    return fmi3OK;
}
fmi3Status fmi3EnterEventMode(fmi3Instance c) { return fmi3OK; }
fmi3Status fmi3Terminate(fmi3Instance c) { return fmi3OK; }
fmi3Status fmi3Reset(fmi3Instance c) {
    Instance *m = c;
    memset(&m->core.s, 0, sizeof(State));
    model_defaults(&m->core.s);
    m->core.terminated = false;
    return fmi3OK;
}

#define GETTER(FN, TYPE, ACCESS)                                                                  \
    fmi3Status FN(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, TYPE v[], size_t nv) { \
        return ACCESS(&((Instance *)c)->core, vr, nvr, v, nv, false) ? fmi3OK : refuse(c, #FN ": bad value reference or count"); \
    }
#define SETTER(FN, TYPE, ACCESS)                                                                        \
    fmi3Status FN(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const TYPE v[], size_t nv) { \
        return ACCESS(&((Instance *)c)->core, vr, nvr, (TYPE *)v, nv, true) ? fmi3OK : refuse(c, #FN ": bad value reference or count"); \
    }
#define NONE_GET(FN, TYPE)                                                                         \
    fmi3Status FN(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, TYPE v[], size_t nv) { \
        return nvr ? refuse(c, #FN ": no such variables") : fmi3OK;                                  \
    }
#define NONE_SET(FN, TYPE)                                                                               \
    fmi3Status FN(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const TYPE v[], size_t nv) { \
        return nvr ? refuse(c, #FN ": no such variables") : fmi3OK;                                        \
    }
GETTER(fmi3GetFloat64, fmi3Float64, access_float64)
SETTER(fmi3SetFloat64, fmi3Float64, access_float64)
GETTER(fmi3GetInt32, fmi3Int32, access_int32)
SETTER(fmi3SetInt32, fmi3Int32, access_int32)
GETTER(fmi3GetBoolean, fmi3Boolean, access_boolean)
SETTER(fmi3SetBoolean, fmi3Boolean, access_boolean)
NONE_GET(fmi3GetFloat32, fmi3Float32) NONE_SET(fmi3SetFloat32, fmi3Float32)
NONE_GET(fmi3GetInt8, fmi3Int8) NONE_SET(fmi3SetInt8, fmi3Int8)
NONE_GET(fmi3GetUInt8, fmi3UInt8) NONE_SET(fmi3SetUInt8, fmi3UInt8)
NONE_GET(fmi3GetInt16, fmi3Int16) NONE_SET(fmi3SetInt16, fmi3Int16)
NONE_GET(fmi3GetUInt16, fmi3UInt16) NONE_SET(fmi3SetUInt16, fmi3UInt16)
NONE_GET(fmi3GetUInt32, fmi3UInt32) NONE_SET(fmi3SetUInt32, fmi3UInt32)
NONE_GET(fmi3GetInt64, fmi3Int64) NONE_SET(fmi3SetInt64, fmi3Int64)
NONE_GET(fmi3GetUInt64, fmi3UInt64) NONE_SET(fmi3SetUInt64, fmi3UInt64)
NONE_GET(fmi3GetString, fmi3String) NONE_SET(fmi3SetString, fmi3String)
fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, size_t s[], fmi3Binary v[], size_t nv) { return fmi3Error; }
fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const size_t s[], const fmi3Binary v[], size_t nv) { return fmi3Error; }
fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Clock v[]) { return fmi3Error; }
fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock v[]) { return fmi3Error; }
fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference vr, size_t *n) { return fmi3Error; }
fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference vr, size_t e[], fmi3ValueReference i[],
                                       size_t k[], fmi3DependencyKind d[], size_t n) { return fmi3Error; }
fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *s) { return fmi3Error; }
fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState s) { return fmi3Error; }
fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *s) { return fmi3Error; }
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState s, size_t *n) { return fmi3Error; }
fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState s, fmi3Byte b[], size_t n) { return fmi3Error; }
fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte b[], size_t n, fmi3FMUState *s) { return fmi3Error; }
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference u[], size_t nu, const fmi3ValueReference k[],
                                        size_t nk, const fmi3Float64 s[], size_t ns, fmi3Float64 v[], size_t nv) { return fmi3Error; }
fmi3Status fmi3GetAdjointDerivative(fmi3Instance c, const fmi3ValueReference u[], size_t nu, const fmi3ValueReference k[],
                                    size_t nk, const fmi3Float64 s[], size_t ns, fmi3Float64 v[], size_t nv) { return fmi3Error; }
fmi3Status fmi3EnterConfigurationMode(fmi3Instance c) { return fmi3Error; }
fmi3Status fmi3ExitConfigurationMode(fmi3Instance c) { return fmi3Error; }
fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 v[], fmi3IntervalQualifier q[]) { return fmi3Error; }
fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3UInt64 v[], fmi3UInt64 r[], fmi3IntervalQualifier q[]) { return fmi3Error; }
fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 v[]) { return fmi3Error; }
fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3UInt64 v[], fmi3UInt64 r[]) { return fmi3Error; }
fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 v[]) { return fmi3Error; }
fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 v[], const fmi3UInt64 r[]) { return fmi3Error; }
fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 v[]) { return fmi3Error; }
fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 v[], const fmi3UInt64 r[]) { return fmi3Error; }
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance c) { return fmi3OK; }
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *need, fmi3Boolean *term, fmi3Boolean *nominals,
                                    fmi3Boolean *values, fmi3Boolean *next_defined, fmi3Float64 *next) {
    const State *s = core_update(&((Instance *)c)->core);
    *need = *nominals = fmi3False;
    *term = s->terminate; *values = s->values_changed;
    *next_defined = s->next_defined; *next = s->next_time;
    return fmi3OK;
}

/* Model Exchange */
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) { return fmi3OK; }
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean no_set, fmi3Boolean *ev, fmi3Boolean *term) {
    *ev = core_completed_step(&((Instance *)c)->core);
    *term = fmi3False;
    return fmi3OK;
}
fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 t) { ((Instance *)c)->core.s.time = t; return fmi3OK; }
fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t nx) {
    return core_vector(&((Instance *)c)->core, SET_STATES, (double *)x, nx) ? fmi3OK
           : refuse(c, "fmi3SetContinuousStates: wrong number of states");
}
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 dx[], size_t nx) {
    return core_vector(&((Instance *)c)->core, DERIVATIVES, dx, nx) ? fmi3OK
           : refuse(c, "fmi3GetContinuousStateDerivatives: wrong number of states");
}
fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 z[], size_t nz) {
    return core_vector(&((Instance *)c)->core, INDICATORS, z, nz) ? fmi3OK
           : refuse(c, "fmi3GetEventIndicators: wrong number of indicators");
}
fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t nx) {
    return core_vector(&((Instance *)c)->core, GET_STATES, x, nx) ? fmi3OK
           : refuse(c, "fmi3GetContinuousStates: wrong number of states");
}
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t nx) {
    core_nominals(x, nx);
    return fmi3OK;
}
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *n) { *n = NZ; return fmi3OK; }
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *n) { *n = NX; return fmi3OK; }

/* Co-Simulation: a stop request is terminateSimulation with the time reached */
fmi3Status fmi3EnterStepMode(fmi3Instance c) { return fmi3OK; }
fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 o[],
                                    fmi3Float64 v[], size_t nv) { return fmi3Error; }
fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean no_set, fmi3Boolean *event,
                      fmi3Boolean *term, fmi3Boolean *early, fmi3Float64 *last) {
    Instance *m = c;
    if (m->core.terminated) return refuse(c, "fmi3DoStep: the model has stopped");
    *term = !core_step(&m->core, t, h);
    *event = fmi3False;
    *early = fmi3False;
    *last = m->core.s.time;
    return fmi3OK;
}
fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference clock, fmi3Float64 t) { return fmi3Error; }
