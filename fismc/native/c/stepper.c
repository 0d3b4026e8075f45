/*
 * The fused loop's fixed-step integration (RK4 or explicit Euler) and output sampling.
 *
 * Compiled into the same library as the CasADi-generated functions
 *   fused_rhs(t, x, r, p, z) -> dx   and   fused_both(t, x, r, p, z) -> (dx, y)
 * of one loop (fismc.systems.fused), and for a sampled-data loop
 *   fused_sample(t, x, r, p) -> (x_next, z)
 * r holds the outputs of the loop's blocks that are pure functions of time (the
 * reference), tabulated by the caller at every time the steps ask for: for step k, rows
 * t_k, t_k + h/2 and t_k + h (RK4) or t_k (Euler). z holds the discrete blocks' outputs:
 * every per_sample steps, fused_sample sets them and the discrete states' next values,
 * and they are held until the next sampling instant (zero-order hold).
 * Each step does exactly the floating-point operations of fismc.systems.stepping and of
 * the generic path's sampling (fismc.systems.simulate).
 */
#include <math.h>
#include <stdlib.h>

typedef int (*fismc_fn)(const casadi_real** arg, casadi_real** res, casadi_int* iw,
                        casadi_real* w, int mem);

typedef struct {
  casadi_int* iw;
  casadi_real* w;
  const casadi_real* arg[5];
  casadi_real* res[2];
  const casadi_real *p, *z;
  casadi_real t;
} fismc_work;

static int fismc_eval(fismc_fn f, fismc_work* wk, double t, const double* x, const double* r,
                      double* dx, double* y) {
  wk->t = t;
  wk->arg[0] = &wk->t;
  wk->arg[1] = x;
  wk->arg[2] = r;
  wk->arg[3] = wk->p;
  wk->arg[4] = wk->z;
  wk->res[0] = dx;
  wk->res[1] = y;
  return f(wk->arg, wk->res, wk->iw, wk->w, 0);
}

/* Steps k0 <= k < k1 (and the sample at k = n_steps, the last one), from state x (updated)
 * and held outputs z (updated; sampled where per_sample > 0 and k % per_sample == 0).
 * Samples at k % every == 0 and at k == n_steps go to ts, xs, ys at index info[0], which
 * counts them. Returns 0; 1 if a state left the bound after step info[2] (the state's index
 * in info[1]); or 2 if a generated function failed at step info[2]. */
CASADI_SYMBOL_EXPORT int fismc_run(int rk4, long long k0, long long k1, long long n_steps,
                                   long long every, long long per_sample, double t0, double h,
                                   double bound, double* x, double* z, const double* p,
                                   const double* table, double* ts, double* xs, double* ys,
                                   long long* info) {
  casadi_int sz_arg, sz_res, sz_iw, sz_w, a2, r2, i2, w2;
  fused_rhs_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  fused_both_work(&a2, &r2, &i2, &w2);
  if (i2 > sz_iw) sz_iw = i2;
  if (w2 > sz_w) sz_w = w2;
  fused_sample_work(&a2, &r2, &i2, &w2);
  if (i2 > sz_iw) sz_iw = i2;
  if (w2 > sz_w) sz_w = w2;
  const long long nx = NX, ny = NY, nr = NR, stages = rk4 ? 3 : 1;
  fismc_work wk;
  wk.p = p;
  wk.z = z;
  wk.iw = (casadi_int*)malloc(sizeof(casadi_int) * (sz_iw > 0 ? sz_iw : 1));
  wk.w = (casadi_real*)malloc(sizeof(casadi_real) * (sz_w > 0 ? sz_w : 1));
  double* buf = (double*)malloc(sizeof(double) * (7 * nx + 1));
  int status = 0;
  if (!wk.iw || !wk.w || !buf) {
    status = 2;
    goto done;
  }
  double *k1v = buf, *k2v = buf + nx, *k3v = buf + 2 * nx, *k4v = buf + 3 * nx;
  double *tmp = buf + 4 * nx, *next = buf + 6 * nx;
  for (long long k = k0; k < k1 || k == n_steps; k++) {
    info[2] = k;
    const double t = t0 + (double)k * h;
    const double* row = table + k * stages * nr;
    const int sampling = per_sample > 0 && k % per_sample == 0;
    if (sampling) { /* hold the discrete outputs; their states move after this instant */
      wk.t = t;
      const casadi_real* arg[4] = {&wk.t, x, row, p};
      casadi_real* res[2] = {next, z};
      if (fused_sample(arg, res, wk.iw, wk.w, 0)) {
        status = 2;
        goto done;
      }
    }
    if (k % every == 0 || k == n_steps) {
      long long n = info[0];
      ts[n] = t;
      for (long long i = 0; i < nx; i++) xs[n * nx + i] = x[i];
      if (fismc_eval(fused_both, &wk, t, x, row, k1v, ys + n * ny)) {
        status = 2;
        goto done;
      }
      info[0] = n + 1;
    } else if (fismc_eval(fused_rhs, &wk, t, x, row, k1v, NULL)) {
      status = 2;
      goto done;
    }
    if (k == n_steps) break;
    if (sampling)
      for (long long i = 0; i < nx; i++) x[i] = next[i];
    if (rk4) {
      const double half = 0.5 * h, sixth = h / 6.0;
      for (long long i = 0; i < nx; i++) tmp[i] = x[i] + half * k1v[i];
      if (fismc_eval(fused_rhs, &wk, t + 0.5 * h, tmp, row + nr, k2v, NULL)) { status = 2; goto done; }
      for (long long i = 0; i < nx; i++) tmp[i] = x[i] + half * k2v[i];
      if (fismc_eval(fused_rhs, &wk, t + 0.5 * h, tmp, row + nr, k3v, NULL)) { status = 2; goto done; }
      for (long long i = 0; i < nx; i++) tmp[i] = x[i] + h * k3v[i];
      if (fismc_eval(fused_rhs, &wk, t + h, tmp, row + 2 * nr, k4v, NULL)) { status = 2; goto done; }
      for (long long i = 0; i < nx; i++)
        x[i] = x[i] + sixth * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]);
    } else {
      for (long long i = 0; i < nx; i++) x[i] = x[i] + h * k1v[i];
    }
    for (long long i = 0; i < nx; i++) {
      if (!isfinite(x[i]) || fabs(x[i]) > bound) {
        info[1] = i;
        status = 1;
        goto done;
      }
    }
  }
done:
  free(wk.iw);
  free(wk.w);
  free(buf);
  return status;
}
