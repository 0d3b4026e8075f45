/* What fmi2.c and fmi3.c share: the instance, Co-Simulation stepping and events. */
#ifndef TEST_CORE_H
#define TEST_CORE_H
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "model.h"

#define MAX_X 8
#define MAX_Z 8
/* Co-Simulation: the largest RK4 substep, s */
#define SUBSTEP 1e-3

typedef struct {
    State s;
    bool cs;            /* Co-Simulation (else Model Exchange) */
    bool step_request;  /* Model Exchange: completedIntegratorStep asked for an event */
    bool terminated;    /* Co-Simulation: the model asked to stop */
    void *log_env;
    const char *name;
} Core;

static void core_event(Core *c, bool step) {
    c->s.step_pending = step;
    model_event(&c->s);
    c->s.step_pending = false;
}

/* one round of the event iteration (fmi2NewDiscreteStates, fmi3UpdateDiscreteStates):
 * the model's flags tell the importer what happened */
static const State *core_update(Core *c) {
    c->s.terminate = c->s.values_changed = false;
    core_event(c, c->step_request);
    c->step_request = false;
    return &c->s;
}

/* completedIntegratorStep: does the model ask for a step event? */
static bool core_completed_step(Core *c) {
    c->step_request = model_step_event(&c->s);
    return c->step_request;
}

static void core_rk4(State *s, double h) {
    double x[MAX_X], y[MAX_X], k[4][MAX_X];
    if (NX == 0) { s->time += h; model_calculate(s); return; }
    model_get_states(s, x);
    double t = s->time;
    static const double c[4] = {0, 0.5, 0.5, 1};
    for (int j = 0; j < 4; j++) {
        for (size_t i = 0; i < NX; i++) y[i] = j ? x[i] + c[j] * h * k[j - 1][i] : x[i];
        s->time = t + c[j] * h;
        model_set_states(s, y);
        model_derivatives(s, k[j]);
    }
    for (size_t i = 0; i < NX; i++) y[i] = x[i] + h / 6 * (k[0][i] + 2 * k[1][i] + 2 * k[2][i] + k[3][i]);
    model_set_states(s, y);
    s->time = t + h;
    model_calculate(s);
}

/* Co-Simulation over [t, t + h]: the inputs set since the last step take effect as an
 * event at t, then RK4 substeps; a state event (an indicator's sign change) is handled at
 * the end of the substep it falls in, a time event exactly at its time. Returns false
 * where the model asks to stop (its time then is the last successful one). */
static bool core_step(Core *c, double t, double h) {
    State *s = &c->s;
    double z0[MAX_Z], z1[MAX_Z], end = t + h, eps = 1e-12 * (1 + fabs(end));
    s->time = t;
    core_event(c, false);
    while (!s->terminate && s->time < end - eps) {
        double dt = fmin(SUBSTEP, end - s->time);
        bool timed = s->next_defined && s->next_time > s->time + eps && s->next_time <= s->time + dt + eps;
        if (timed) dt = s->next_time - s->time;
        model_indicators(s, z0);
        core_rk4(s, dt);
        if (timed) s->time = s->next_time;
        model_indicators(s, z1);
        bool event = timed;
        for (size_t i = 0; i < NZ; i++) event |= (z0[i] > 0) != (z1[i] > 0);
        if (event) core_event(c, false);
        if (model_step_event(s)) core_event(c, true);
    }
    if (s->terminate) c->terminated = true;
    return !s->terminate;
}

/* Model Exchange's array calls: false for the wrong number of values */
typedef enum { GET_STATES, SET_STATES, DERIVATIVES, INDICATORS } Vector;
static bool core_vector(Core *c, Vector what, double *v, size_t n) {
    if (n != (what == INDICATORS ? NZ : NX)) return false;
    switch (what) {
    case GET_STATES: model_get_states(&c->s, v); break;
    case SET_STATES: model_set_states(&c->s, v); break;
    case DERIVATIVES: model_derivatives(&c->s, v); break;
    case INDICATORS: model_indicators(&c->s, v); break;
    }
    return true;
}

/* a model may refuse a value (an enumeration's illegal one): it defines model_accepts */
bool model_accepts(unsigned vr, double value) __attribute__((weak));

/* the nominal values of the states (a solver's absolute tolerance scales with them): 1,
 * unless the model defines model_nominals */
void model_nominals(double *x) __attribute__((weak));
static void core_nominals(double *x, size_t nx) {
    for (size_t i = 0; i < nx; i++) x[i] = 1.0;
    if (model_nominals) model_nominals(x);
}

/* values of a list of value references, one copy loop for every type */
#define CORE_ACCESS(NAME, CTYPE, KIND, FIELD, CONVERT_IN, CONVERT_OUT)                     \
    static bool NAME(Core *c, const unsigned vr[], size_t nvr, CTYPE v[], size_t nv, bool set) { \
        size_t j = 0;                                                                       \
        if (!set) model_calculate(&c->s);                                                   \
        for (size_t i = 0; i < nvr; i++) {                                                  \
            Kind kind; size_t first, count;                                                 \
            if (!model_variable(vr[i], &kind, &first, &count) || kind != KIND) return false; \
            if (j + count > nv) return false;                                               \
            for (size_t e = 0; e < count; e++, j++) {                                       \
                if (set && model_accepts && !model_accepts(vr[i], (double)v[j])) return false; \
                if (set) c->s.FIELD[first + e] = CONVERT_IN(v[j]);                          \
                else v[j] = CONVERT_OUT(c->s.FIELD[first + e]);                             \
            }                                                                               \
        }                                                                                   \
        return j == nv;                                                                     \
    }
#define SAME(x) (x)
#define TO_BOOL(x) ((x) != 0)
#endif
