/* Robertson's chemical kinetics, the classic stiff test (Hairer & Wanner, II.1):
 *   der(y1) = -k1 y1 + k3 y2 y3
 *   der(y2) =  k1 y1 - k3 y2 y3 - k2 y2^2
 *   der(y3) =  k2 y2^2
 * with k1 = 0.04, k2 = 3e7, k3 = 1e4 (rates spread over 10 decades) and y = (1, 0, 0).
 * One event indicator, y1 - level: the Boolean output `converted` turns true where y1
 * falls through `level` (0.9), and `crossings` counts the events. The nominal of y2 is
 * 1e-5, as a Modelica tool would give it, so that a solver's absolute tolerance fits. */
#include "model.h"

enum { Y1, Y2, Y3, DER_Y1, DER_Y2, DER_Y3, K1, K2, K3, LEVEL };
enum { CROSSINGS };
enum { CONVERTED };
const size_t NX = 3, NZ = 1;

void model_defaults(State *s) {
    s->r[Y1] = 1.0; s->r[Y2] = 0.0; s->r[Y3] = 0.0;
    s->r[K1] = 0.04; s->r[K2] = 3e7; s->r[K3] = 1e4; s->r[LEVEL] = 0.9;
    s->i[CROSSINGS] = 0; s->b[CONVERTED] = false;
}
void model_calculate(State *s) {
    double y1 = s->r[Y1], y2 = s->r[Y2], y3 = s->r[Y3];
    double k1 = s->r[K1], k2 = s->r[K2], k3 = s->r[K3];
    s->r[DER_Y1] = -k1 * y1 + k3 * y2 * y3;
    s->r[DER_Y2] = k1 * y1 - k3 * y2 * y3 - k2 * y2 * y2;
    s->r[DER_Y3] = k2 * y2 * y2;
    s->r[63] = y1 - s->r[LEVEL];
}
void model_get_states(const State *s, double *x) { for (int k = 0; k < 3; k++) x[k] = s->r[Y1 + k]; }
void model_set_states(State *s, const double *x) { for (int k = 0; k < 3; k++) s->r[Y1 + k] = x[k]; }
void model_derivatives(State *s, double *dx) {
    model_calculate(s);
    for (int k = 0; k < 3; k++) dx[k] = s->r[DER_Y1 + k];
}
void model_indicators(State *s, double *z) { model_calculate(s); z[0] = s->r[63]; }
void model_event(State *s) {
    bool below = s->r[Y1] <= s->r[LEVEL];
    if (below != s->b[CONVERTED]) { s->b[CONVERTED] = below; s->i[CROSSINGS] += 1; }
    model_calculate(s);
}
bool model_step_event(State *s) { return false; }
void model_nominals(double *x) { x[1] = 1e-5; } /* y2 stays below 4e-5 */
bool model_variable(unsigned vr, Kind *kind, size_t *first, size_t *count) {
    *count = 1;
    if (vr <= LEVEL) { *kind = FLOAT64; *first = vr; return true; }
    if (vr == 10) { *kind = INT32; *first = CROSSINGS; return true; }
    if (vr == 11) { *kind = BOOLEAN; *first = CONVERTED; return true; }
    if (vr == 12) { *kind = FLOAT64; *first = 63; return true; }
    return false;
}
