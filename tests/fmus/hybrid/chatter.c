/* A sliding mode no integrator can pass: der(x) = -s, s := (x > 0 ? 1 : -1) at every
 * crossing of the indicator x, so that from t = 1 s (x = 0) each event sends x back over
 * zero. Output y = x; parameters nan_at, nan_derivative_at and nan_output_at (s) make the
 * indicator, the derivative or the output NaN from that time on. */
#include <math.h>
#include "model.h"

enum { X, DER_X, Y, NAN_AT, NAN_DERIVATIVE_AT, NAN_OUTPUT_AT };
enum { S };
const size_t NX = 1, NZ = 1;

void model_defaults(State *s) {
    s->r[X] = 1.0; s->i[S] = 1;
    s->r[NAN_AT] = INFINITY; s->r[NAN_DERIVATIVE_AT] = INFINITY; s->r[NAN_OUTPUT_AT] = INFINITY;
}
void model_calculate(State *s) {
    s->r[DER_X] = s->time >= s->r[NAN_DERIVATIVE_AT] ? NAN : -s->i[S];
    s->r[Y] = s->time >= s->r[NAN_OUTPUT_AT] ? NAN : s->r[X];
}
void model_get_states(const State *s, double *x) { x[0] = s->r[X]; }
void model_set_states(State *s, const double *x) { s->r[X] = x[0]; }
void model_derivatives(State *s, double *dx) { model_calculate(s); dx[0] = s->r[DER_X]; }
void model_indicators(State *s, double *z) { z[0] = s->time >= s->r[NAN_AT] ? NAN : s->r[X]; }
void model_event(State *s) {
    s->i[S] = s->r[X] > 0 ? 1 : -1;
    model_calculate(s);
}
bool model_step_event(State *s) { return false; }
bool model_variable(unsigned vr, Kind *kind, size_t *first, size_t *count) {
    *count = 1;
    if (vr <= NAN_OUTPUT_AT) { *kind = FLOAT64; *first = vr; return true; }
    if (vr == 6) { *kind = INT32; *first = S; return true; }
    if (vr == 7) { *kind = FLOAT64; *first = 63; return true; }
    return false;
}
