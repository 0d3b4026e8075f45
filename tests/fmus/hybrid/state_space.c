/* An FMI 3.0 state-space model with arrays: der(x) = A x + B u, y = C x, with
 * n = 3 states (a structural parameter), 2 inputs and 2 outputs; A, B, C are
 * parameters (row-major arrays). */
#include <string.h>
#include "model.h"

#define N 3
#define M 2
enum { A = 0, B = A + N * N, C = B + N * M, X = C + M * N, DX = X + N, U = DX + N, Y = U + M };
const size_t NX = N, NZ = 0;

void model_defaults(State *s) {
    static const double a[] = {-1, 0.5, 0, 0, -2, 1, 0.2, 0, -3};
    static const double b[] = {1, 0, 0, 2, 0.5, -1};
    static const double c[] = {1, 0, 0, 0, 1, 1};
    static const double x0[] = {1, -0.5, 0.25};
    memcpy(s->r + A, a, sizeof a); memcpy(s->r + B, b, sizeof b);
    memcpy(s->r + C, c, sizeof c); memcpy(s->r + X, x0, sizeof x0);
    s->r[U] = 0; s->r[U + 1] = 0;
}
void model_calculate(State *s) {
    for (int i = 0; i < N; i++) {
        double d = 0;
        for (int j = 0; j < N; j++) d += s->r[A + N * i + j] * s->r[X + j];
        for (int j = 0; j < M; j++) d += s->r[B + M * i + j] * s->r[U + j];
        s->r[DX + i] = d;
    }
    for (int i = 0; i < M; i++) {
        double y = 0;
        for (int j = 0; j < N; j++) y += s->r[C + N * i + j] * s->r[X + j];
        s->r[Y + i] = y;
    }
}
void model_get_states(const State *s, double *x) { memcpy(x, s->r + X, N * sizeof(double)); }
void model_set_states(State *s, const double *x) { memcpy(s->r + X, x, N * sizeof(double)); }
void model_derivatives(State *s, double *dx) { model_calculate(s); memcpy(dx, s->r + DX, N * sizeof(double)); }
void model_indicators(State *s, double *z) {}
void model_event(State *s) { model_calculate(s); }
bool model_step_event(State *s) { return false; }
bool model_variable(unsigned vr, Kind *kind, size_t *first, size_t *count) {
    static const size_t firsts[] = {A, B, C, X, DX, U, Y};
    static const size_t counts[] = {N * N, N * M, M * N, N, N, M, M};
    if (vr == 0) { *kind = OTHER; *first = 0; *count = 1; return true; } /* n: UInt64 */
    if (vr > 7) return false;
    *kind = FLOAT64; *first = firsts[vr - 1]; *count = counts[vr - 1];
    return true;
}
