/* A stair: an Integer output counter = 1, 2, 3, ... that steps up at the time events
 * t = 1, 2, ... s; at t = stop (a Real parameter, 9 s) the FMU asks to stop instead. */
#include <math.h>
#include "model.h"

enum { STOP };
enum { COUNTER };
const size_t NX = 0, NZ = 0;

void model_defaults(State *s) {
    s->r[STOP] = 9.0; s->i[COUNTER] = 1; s->next_defined = true; s->next_time = 1.0;
}
void model_calculate(State *s) {}
void model_get_states(const State *s, double *x) {}
void model_set_states(State *s, const double *x) {}
void model_derivatives(State *s, double *dx) {}
void model_indicators(State *s, double *z) {}
void model_event(State *s) {
    double tol = 1e-9 * (1.0 + fabs(s->time));
    if (s->time + tol >= s->r[STOP]) { s->terminate = true; return; }
    if (s->time + tol >= s->next_time) { s->i[COUNTER] += 1; s->next_time += 1.0; }
    s->next_defined = true;
}
bool model_step_event(State *s) { return false; }
bool model_variable(unsigned vr, Kind *kind, size_t *first, size_t *count) {
    *count = 1;
    if (vr == 0) { *kind = INT32; *first = COUNTER; return true; }
    if (vr == 1) { *kind = FLOAT64; *first = STOP; return true; }
    return false;
}
