/* The interface between a test model and the FMI 2.0 / 3.0 wrappers (fmi2.c, fmi3.c).
 *
 * A model keeps its variables in the arrays of `State`; `model_variable` maps a value
 * reference to its type, first entry and number of entries (FMI 3.0 arrays are
 * consecutive entries). The wrappers own the FMI state machine, the Co-Simulation
 * stepping (RK4 substeps, events at substep ends, time events hit exactly) and the
 * event iteration; a model only computes. */
#ifndef TEST_MODEL_H
#define TEST_MODEL_H
#include <stdbool.h>
#include <stddef.h>

typedef enum { FLOAT64, INT32, BOOLEAN, OTHER } Kind;

typedef struct {
    double time;
    double r[64];
    int i[8];
    bool b[8];
    /* set by model_event, read and cleared by the wrappers */
    bool terminate, values_changed, next_defined;
    double next_time;
    /* set by the wrapper: the event mode was entered on the model's step-event request */
    bool step_pending;
} State;

extern const size_t NX, NZ;
void model_defaults(State *s);
void model_calculate(State *s); /* outputs and locals from states, inputs and parameters */
void model_get_states(const State *s, double *x);
void model_set_states(State *s, const double *x);
void model_derivatives(State *s, double *dx);
void model_indicators(State *s, double *z);
void model_event(State *s); /* event mode: discrete updates, re-initialization, next event */
bool model_step_event(State *s); /* after a completed integrator step: ask for an event? */
bool model_variable(unsigned vr, Kind *kind, size_t *first, size_t *count);
#endif
