/* Signals of every kind: inputs u_c (continuous Real), u_d (discrete Real), k (Integer),
 * b (Boolean) and the tunable parameter p; outputs y_c = p u_c, y_d = u_d + k,
 * y_k = 2 k (Integer), y_b = not b (Boolean), and x with der(x) = u_d; local
 * twice_x = 2 x. Discrete inputs are taken at events only (FMI Model Exchange). */
#include "model.h"

enum { U_C, U_D, P, Y_C, Y_D, X, DER_X, TWICE_X, U_D_HELD };
enum { K, Y_K, K_HELD };
enum { B, Y_B, B_HELD };
const size_t NX = 1, NZ = 0;

void model_defaults(State *s) {
    s->r[U_C] = 0; s->r[U_D] = 0; s->r[P] = 2.0; s->r[X] = 0;
    s->r[U_D_HELD] = 0; s->i[K] = 0; s->i[K_HELD] = 0; s->b[B] = false; s->b[B_HELD] = false;
}
void model_calculate(State *s) {
    s->r[Y_C] = s->r[P] * s->r[U_C];
    s->r[Y_D] = s->r[U_D_HELD] + s->i[K_HELD];
    s->i[Y_K] = 2 * s->i[K_HELD];
    s->b[Y_B] = !s->b[B_HELD];
    s->r[DER_X] = s->r[U_D_HELD];
    s->r[TWICE_X] = 2.0 * s->r[X];
}
void model_get_states(const State *s, double *x) { x[0] = s->r[X]; }
void model_set_states(State *s, const double *x) { s->r[X] = x[0]; }
void model_derivatives(State *s, double *dx) { model_calculate(s); dx[0] = s->r[DER_X]; }
void model_indicators(State *s, double *z) {}
/* the discrete inputs set since the last event take effect here */
void model_event(State *s) {
    s->r[U_D_HELD] = s->r[U_D]; s->i[K_HELD] = s->i[K]; s->b[B_HELD] = s->b[B];
    model_calculate(s);
}
bool model_step_event(State *s) { return false; }
bool model_variable(unsigned vr, Kind *kind, size_t *first, size_t *count) {
    static const int reals[] = {U_C, U_D, P, Y_C, Y_D, X, DER_X, TWICE_X};
    *count = 1;
    if (vr < 8) { *kind = FLOAT64; *first = reals[vr]; return true; }
    if (vr == 8) { *kind = INT32; *first = K; return true; }
    if (vr == 9) { *kind = INT32; *first = Y_K; return true; }
    if (vr == 10) { *kind = BOOLEAN; *first = B; return true; }
    if (vr == 11) { *kind = BOOLEAN; *first = Y_B; return true; }
    return false;
}
