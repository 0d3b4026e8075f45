/* A bouncing ball: der(h) = v, der(v) = -g; state event at h = 0 while falling, where
 * v := -e v. A bounce slower than v_min asks for a step event, in which the ball comes
 * to rest (h := 0, v := 0). Outputs h, v (Real), bounces (Integer), resting (Boolean);
 * local speed = |v|; parameters g, e, v_min. */
#include <math.h>
#include "model.h"

enum { H, DER_H, V, DER_V, G, E, V_MIN, SPEED };
enum { BOUNCES };
enum { RESTING, SETTLE };
const size_t NX = 2, NZ = 1;

void model_defaults(State *s) {
    s->r[H] = 1.0; s->r[V] = 0.0; s->r[G] = 9.81; s->r[E] = 0.5; s->r[V_MIN] = 0.1;
    s->i[BOUNCES] = 0; s->b[RESTING] = false; s->b[SETTLE] = false;
}
void model_calculate(State *s) {
    s->r[DER_H] = s->r[V];
    s->r[DER_V] = s->b[RESTING] ? 0.0 : -s->r[G];
    s->r[SPEED] = fabs(s->r[V]);
    /* h while falling; 1 while rising (no bounce can come then), so a bounce at h = 0
     * leaves no indicator on zero to trigger a second one */
    s->r[63] = s->r[V] > 0 ? 1.0 : s->r[H];
}
void model_get_states(const State *s, double *x) { x[0] = s->r[H]; x[1] = s->r[V]; }
void model_set_states(State *s, const double *x) { s->r[H] = x[0]; s->r[V] = x[1]; }
void model_derivatives(State *s, double *dx) { model_calculate(s); dx[0] = s->r[DER_H]; dx[1] = s->r[DER_V]; }
void model_indicators(State *s, double *z) { model_calculate(s); z[0] = s->r[63]; }
void model_event(State *s) {
    if (s->step_pending && s->b[SETTLE]) {
        s->b[SETTLE] = false; s->b[RESTING] = true;
        s->r[H] = 0.0; s->r[V] = 0.0; s->values_changed = true;
    } else if (!s->b[RESTING] && s->r[H] <= 0.0 && s->r[V] < 0.0) {
        s->r[H] = 0.0; s->r[V] = -s->r[E] * s->r[V]; s->i[BOUNCES] += 1;
        s->values_changed = true;
        if (s->r[V] < s->r[V_MIN]) s->b[SETTLE] = true;
    }
    model_calculate(s);
}
bool model_step_event(State *s) { return s->b[SETTLE]; }
bool model_variable(unsigned vr, Kind *kind, size_t *first, size_t *count) {
    *count = 1;
    if (vr <= SPEED) { *kind = FLOAT64; *first = vr; return true; }
    if (vr == 8) { *kind = INT32; *first = BOUNCES; return true; }
    if (vr == 9) { *kind = BOOLEAN; *first = RESTING; return true; }
    if (vr == 10) { *kind = FLOAT64; *first = 63; return true; } /* FMI 3.0's indicator variable */
    return false;
}
