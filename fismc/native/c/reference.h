/*
 * The reference of Fig. 2 in one loop (conventions §4): theta_d, dtheta_d, ddtheta_d and p_d
 * of a path, by continuation on a coarse grid and, at any time, a cubic Hermite seed from
 * that grid polished by Newton steps. The reference block, the fused loop's table
 * (fismc.native.reference) and the FMUs (fismc_core.c) all run this code, so all three give
 * the same bits.
 *
 * It calls three CasADi-generated functions (fismc.model.path, fismc.model.kinematics):
 *   pose(t, circle) -> pose          the path at t, laid out as fismc.model.path.POSE; or
 *                                    NULL, and the caller gives the poses (a Python path)
 *   solve(q, pose, weights, chain) -> (r, err)   two Newton-DLS steps from q, then the rates:
 *                                    r = (theta_d, dtheta_d, ddtheta_d), err after the steps
 *   more(q, pose, weights, chain) -> (r, err)    four steps, then the rates
 */
#ifndef FISMC_REFERENCE_H
#define FISMC_REFERENCE_H

#include <math.h>
#include <string.h>

#define FISMC_POSE 24
/* calls of more after solve: 2 + 4 * 12 = 50 Newton steps at most */
#define FISMC_IK_MORE 12

typedef int (*fismc_ik_function)(const double** arg, double** res, long long int* iw,
                                 double* w, int mem);

typedef struct {
  fismc_ik_function pose, solve, more;
  int m;
  const double *circle, *weights, *chain; /* pose's second input; the others' last two */
  /* Newton stops below max(tol, floor max(1, max |seed|)): where the joints have wound far
     from zero, sin and cos carry round-off of about floor per radian */
  double tol, floor;
  long long int* iw; /* work of the three functions, sized for the largest */
  double* w;
  double* pose_buf; /* FISMC_POSE doubles */
  double* q;        /* 4 m doubles: theta_d to iterate from, then the seed or r */
} fismc_ik;

static inline double fismc_ik_limit(const fismc_ik* ik, const double* seed) {
  double big = 1.0;
  for (int i = 0; i < ik->m; i++) big = fmax(big, fabs(seed[i]));
  return fmax(ik->tol, ik->floor * big);
}

/* The pose at t: computed into ik->pose_buf, or the given one. 0 on success. */
static inline int fismc_ik_pose(const fismc_ik* ik, double t, const double* given,
                         const double** pose) {
  if (!ik->pose) {
    *pose = given;
    return 0;
  }
  const double* arg[2] = {&t, ik->circle};
  double* res[1] = {ik->pose_buf};
  *pose = ik->pose_buf;
  return ik->pose(arg, res, ik->iw, ik->w, 0);
}

/* Newton from seed on pose into r (3 m); *err is the pose error where it stopped.
   Returns 0 if it fell below the limit, 1 if not, 2 if a function failed. */
static inline int fismc_ik_solve(const fismc_ik* ik, const double* seed, const double* pose,
                          double* r, double* err) {
  double limit = fismc_ik_limit(ik, seed);
  const double* arg[4] = {seed, pose, ik->weights, ik->chain};
  double* res[2] = {r, err};
  if (ik->solve(arg, res, ik->iw, ik->w, 0)) return 2;
  for (int it = 0; it < FISMC_IK_MORE && !(*err < limit); it++) {
    memcpy(ik->q, r, sizeof(double) * (size_t)ik->m); /* theta_d comes first */
    arg[0] = ik->q;
    if (ik->more(arg, res, ik->iw, ik->w, 0)) return 2;
  }
  return *err < limit ? 0 : 1;
}

/* Grid points k0 <= k < k1 at t = k grid, each from the last one's theta_d (point 0 from
   seeds[0], the start configuration): seeds[k] = theta_d, rates[k] = dtheta_d. poses holds
   a pose per point where ik->pose is NULL. Returns as fismc_ik_solve, *at the point. */
static inline int fismc_ik_grid(const fismc_ik* ik, double grid, long long k0, long long k1,
                         const double* poses, double* seeds, double* rates, long long* at,
                         double* err) {
  const int m = ik->m;
  double* r = ik->q + m;
  for (long long k = k0; k < k1; k++) {
    const double* pose;
    double* seed = seeds + (k > 0 ? k - 1 : 0) * m;
    *at = k;
    if (fismc_ik_pose(ik, (double)k * grid, poses + k * FISMC_POSE, &pose)) return 2;
    int status = fismc_ik_solve(ik, seed, pose, r, err);
    if (status) return status;
    memcpy(seeds + k * m, r, sizeof(double) * (size_t)m);
    memcpy(rates + k * m, r + m, sizeof(double) * (size_t)m);
  }
  return 0;
}

/* The Hermite seed at t from grid points k and k + 1 (n points). */
static inline void fismc_ik_seed(int m, double grid, long long n, const double* seeds,
                          const double* rates, double t, double* seed) {
  long long k = (long long)(t / grid);
  if (k < 0) k = 0;
  if (k > n - 2) k = n - 2;
  double s = (t - (double)k * grid) / grid;
  s = s < 0.0 ? 0.0 : (s > 1.0 ? 1.0 : s);
  double h00 = 2 * s * s * s - 3 * s * s + 1, h10 = s * s * s - 2 * s * s + s;
  double h01 = 3 * s * s - 2 * s * s * s, h11 = s * s * s - s * s;
  const double *a = seeds + k * m, *b = a + m, *da = rates + k * m, *db = da + m;
  for (int i = 0; i < m; i++)
    seed[i] = h00 * a[i] + h10 * grid * da[i] + h01 * b[i] + h11 * grid * db[i];
}

/* The reference at time t into out: (theta_d, dtheta_d, ddtheta_d, p_d), 3 m + 3 values.
   given is the pose where ik->pose is NULL. Returns as fismc_ik_solve. */
static inline int fismc_ik_at(const fismc_ik* ik, double grid, long long n, const double* seeds,
                       const double* rates, double t, const double* given, double* out,
                       double* err) {
  const double* pose;
  double* seed = ik->q + ik->m;
  if (fismc_ik_pose(ik, t, given, &pose)) return 2;
  fismc_ik_seed(ik->m, grid, n, seeds, rates, t, seed);
  int status = fismc_ik_solve(ik, seed, pose, out, err);
  memcpy(out + 3 * ik->m, pose, sizeof(double) * 3);
  return status;
}

#endif
