/* Discrete inputs whose zero is wrong: mode (Integer, an enumeration 1..3: 0 is refused by
 * fmi*SetInt*), gain (discrete Real) and on (Boolean), taken at events; output
 * y = on ? mode * gain : 0 and x with der(x) = y. The description's start values (mode 1,
 * gain 2.5, on true) are what an importer must set. */
#include "model.h"

enum { GAIN, Y, X, DER_X, GAIN_HELD };
enum { MODE, MODE_HELD };
enum { ON, ON_HELD };
const size_t NX = 1, NZ = 0;

void model_defaults(State *s) {
    s->r[GAIN] = 2.5; s->r[GAIN_HELD] = 2.5; s->r[X] = 0;
    s->i[MODE] = 1; s->i[MODE_HELD] = 1; s->b[ON] = true; s->b[ON_HELD] = true;
}
void model_calculate(State *s) {
    s->r[Y] = s->b[ON_HELD] ? s->i[MODE_HELD] * s->r[GAIN_HELD] : 0.0;
    s->r[DER_X] = s->r[Y];
}
void model_get_states(const State *s, double *x) { x[0] = s->r[X]; }
void model_set_states(State *s, const double *x) { s->r[X] = x[0]; }
void model_derivatives(State *s, double *dx) { model_calculate(s); dx[0] = s->r[DER_X]; }
void model_indicators(State *s, double *z) {}
void model_event(State *s) {
    s->r[GAIN_HELD] = s->r[GAIN]; s->i[MODE_HELD] = s->i[MODE]; s->b[ON_HELD] = s->b[ON];
    model_calculate(s);
}
bool model_step_event(State *s) { return false; }
bool model_accepts(unsigned vr, double value) { return vr != 3 || (value >= 1 && value <= 3); }
bool model_variable(unsigned vr, Kind *kind, size_t *first, size_t *count) {
    static const int reals[] = {GAIN, Y, X, DER_X};
    *count = 1;
    if (vr < 3) { *kind = FLOAT64; *first = reals[vr]; return true; }
    if (vr == 3) { *kind = INT32; *first = MODE; return true; }
    if (vr == 4) { *kind = BOOLEAN; *first = ON; return true; }
    if (vr == 5) { *kind = FLOAT64; *first = DER_X; return true; }
    return false;
}
