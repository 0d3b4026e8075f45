/*
 * The FMU's numerics and checks on top of the generated model (fismc_model.h): values by
 * value reference, parameter ranges, the reference, outputs and derivatives, fixed-step RK4
 * for co-simulation, and copies of the state for rollback. Only libc and libm.
 */
#include "fismc_core.h"

#include <math.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#if defined(__GNUC__)
#pragma GCC visibility push(hidden) /* only the FMI functions leave the library */
#endif
#include "fismc_model.h"

static long long int work_iw, work_w;

static void work_size(fismc_work_function f) {
  long long int a, r, i, w;
  f(&a, &r, &i, &w);
  if (i > work_iw) work_iw = i;
  if (w > work_w) work_w = w;
}

static double* doubles(int n) { return (double*)calloc(n > 0 ? (size_t)n : 1, sizeof(double)); }

static void vlog(fismc_instance* inst, const char* format, va_list args) {
  char message[1024];
  vsnprintf(message, sizeof message, format, args);
  if (inst->log) inst->log(inst->env, FISMC_ERROR, "logStatusError", message);
}

int fismc_fail(fismc_instance* inst, const char* format, ...) {
  va_list args;
  va_start(args, format);
  vlog(inst, format, args);
  va_end(args);
  inst->phase = FISMC_PHASE_FAILED;
  return FISMC_ERROR;
}

int fismc_refuse(fismc_instance* inst, const char* format, ...) {
  va_list args;
  va_start(args, format);
  vlog(inst, format, args);
  va_end(args);
  return FISMC_ERROR;
}

static const char* phase_names[] = {"instantiated", "initialization mode", "step mode",
                                    "event mode", "continuous-time mode", "terminated",
                                    "error"};
static const char* kind_names[] = {"Model Exchange", "Co-Simulation"};

int fismc_check_phase(fismc_instance* inst, const char* function, unsigned me, unsigned cs) {
  unsigned allowed = inst->kind == FISMC_CS ? cs : me;
  if (allowed & FISMC_IN(inst->phase)) return FISMC_OK;
  if (!allowed) /* an illegal call is refused; the instance stays as it was */
    return fismc_refuse(inst, "%s is not a function of a %s instance", function,
                        kind_names[inst->kind]);
  return fismc_refuse(inst, "%s is not allowed in %s (%s)", function, phase_names[inst->phase],
                      kind_names[inst->kind]);
}

/* --- live instances -------------------------------------------------------------------- */

static atomic_flag registry_lock = ATOMIC_FLAG_INIT;
static void** registry;
static size_t registry_n, registry_size;

static void lock(void) {
  while (atomic_flag_test_and_set_explicit(&registry_lock, memory_order_acquire)) {
  }
}

static void unlock(void) { atomic_flag_clear_explicit(&registry_lock, memory_order_release); }

int fismc_register(void* wrapper) {
  int ok = 1;
  lock();
  if (registry_n == registry_size) {
    size_t size = registry_size ? 2 * registry_size : 16;
    void** grown = (void**)realloc(registry, size * sizeof(void*));
    if (grown) {
      registry = grown;
      registry_size = size;
    } else {
      ok = 0;
    }
  }
  if (ok) registry[registry_n++] = wrapper;
  unlock();
  return ok ? FISMC_OK : FISMC_ERROR;
}

void fismc_unregister(void* wrapper) {
  lock();
  for (size_t i = 0; i < registry_n; i++)
    if (registry[i] == wrapper) {
      registry[i] = registry[--registry_n];
      break;
    }
  unlock();
}

int fismc_alive(const void* wrapper) {
  int found = 0;
  if (!wrapper) return 0;
  lock();
  for (size_t i = 0; i < registry_n && !found; i++) found = registry[i] == wrapper;
  unlock();
  return found;
}

void fismc_reset(fismc_instance* inst) {
  memcpy(inst->v.p, fismc_p_start, sizeof(double) * (size_t)fismc_np);
  memcpy(inst->v.x0, fismc_x_start, sizeof(double) * (size_t)fismc_nx);
  memcpy(inst->v.x, fismc_x_start, sizeof(double) * (size_t)fismc_nx);
  memset(inst->v.u, 0, sizeof(double) * (size_t)(fismc_nu > 0 ? fismc_nu : 1));
  inst->v.t = 0.0;
  inst->v.step = fismc_step_start;
  inst->phase = FISMC_PHASE_INSTANTIATED;
  inst->stop = fismc_ref_horizon;
  inst->stop_defined = 0;
  inst->horizon = fismc_ref_horizon + fismc_margin(fismc_ref_horizon);
  fismc_changed(inst);
}

fismc_instance* fismc_new(const char* name, int kind, fismc_logger log, void* env, int logging) {
  fismc_instance* inst = (fismc_instance*)calloc(1, sizeof(fismc_instance));
  if (!inst) return NULL;
  inst->kind = kind;
  inst->log = log;
  inst->env = env;
  inst->logging = logging;
  snprintf(inst->name, sizeof inst->name, "%s", name ? name : "fismc");
  work_size(fismc_rhs_work);
  work_size(fismc_out_work);
  work_size(fismc_ref_pose_work);
  work_size(fismc_ref_solve_work);
  work_size(fismc_ref_more_work);
  inst->v.x = doubles(fismc_nx);
  inst->v.x0 = doubles(fismc_nx);
  inst->v.u = doubles(fismc_nu);
  inst->v.p = doubles(fismc_np);
  inst->dx = doubles(fismc_nx);
  inst->y = doubles(fismc_ny);
  inst->r = doubles(fismc_nr);
  inst->k = doubles(4 * fismc_nx);
  inst->tmp = doubles(2 * fismc_nx);
  inst->iw = (long long int*)calloc((size_t)(work_iw > 0 ? work_iw : 1), sizeof(long long int));
  inst->w = doubles((int)work_w);
  inst->q = doubles(4 * fismc_ref_joints);
  inst->pose = doubles(FISMC_POSE);
  inst->ref_n = fismc_ref_points;
  inst->seeds = (double*)fismc_ref_seeds; /* copied before it is extended */
  inst->rates = (double*)fismc_ref_rates;
  if (!inst->v.x || !inst->v.x0 || !inst->v.u || !inst->v.p || !inst->dx || !inst->y ||
      !inst->r || !inst->k || !inst->tmp || !inst->iw || !inst->w || !inst->q || !inst->pose) {
    fismc_free(inst);
    return NULL;
  }
  fismc_ik ik = {fismc_ref_pose, fismc_ref_solve, fismc_ref_more, fismc_ref_joints,
                 fismc_ref_circle, fismc_ref_weights, fismc_ref_chain, fismc_ref_tol,
                 fismc_ref_floor, inst->iw, inst->w, inst->pose, inst->q};
  inst->ik = ik;
  fismc_reset(inst);
  return inst;
}

void fismc_free(fismc_instance* inst) {
  if (!inst) return;
  free(inst->v.x);
  free(inst->v.x0);
  free(inst->v.u);
  free(inst->v.p);
  free(inst->dx);
  free(inst->y);
  free(inst->r);
  free(inst->k);
  free(inst->tmp);
  free(inst->iw);
  free(inst->w);
  free(inst->q);
  free(inst->pose);
  if (inst->seeds != fismc_ref_seeds) free(inst->seeds);
  if (inst->rates != fismc_ref_rates) free(inst->rates);
  free(inst);
}

void fismc_changed(fismc_instance* inst) { inst->y_valid = 0; }

static unsigned settable(const fismc_variable* v) {
  switch (v->kind) {
    case FISMC_KIND_INPUT: /* continuous inputs: in every phase of a run */
      return FISMC_IN(FISMC_PHASE_INSTANTIATED) | FISMC_IN(FISMC_PHASE_INITIALIZATION) |
             FISMC_IN(FISMC_PHASE_STEP) | FISMC_IN(FISMC_PHASE_EVENT) |
             FISMC_IN(FISMC_PHASE_CONTINUOUS);
    case FISMC_KIND_PARAM: /* tunable: between steps (CS) or in event mode, never in ME's
                              continuous-time mode */
      return FISMC_IN(FISMC_PHASE_INSTANTIATED) | FISMC_IN(FISMC_PHASE_INITIALIZATION) |
             FISMC_IN(FISMC_PHASE_STEP) | FISMC_IN(FISMC_PHASE_EVENT);
    case FISMC_KIND_START:
    case FISMC_KIND_STEP: /* fixed: before the end of initialization */
      return FISMC_IN(FISMC_PHASE_INSTANTIATED) | FISMC_IN(FISMC_PHASE_INITIALIZATION);
    default:
      return 0;
  }
}

static int check_value(fismc_instance* inst, const fismc_variable* v, double value) {
  if (!isfinite(value)) return fismc_fail(inst, "%s must be finite, got %g", v->name, value);
  if (v->kind == FISMC_KIND_STEP && !(value > 0))
    return fismc_fail(inst, "step must be > 0 s, got %g", value);
  if (v->kind != FISMC_KIND_PARAM) return FISMC_OK;
  int below = v->low_open ? !(value > v->low) : !(value >= v->low);
  int above = v->high_open ? !(value < v->high) : !(value <= v->high);
  if (below || above) {
    return fismc_fail(inst, "parameter %s must be in %s%g, %g%s, got %g", v->name,
                      v->low_open ? "(" : "[", v->low, v->high, v->high_open ? ")" : "]", value);
  }
  return FISMC_OK;
}

int fismc_set(fismc_instance* inst, unsigned vr, double value) {
  if (vr >= (unsigned)fismc_nv) return fismc_fail(inst, "no variable has value reference %u", vr);
  const fismc_variable* v = &fismc_variables[vr];
  if (!(settable(v) & FISMC_IN(inst->phase)))
    return fismc_refuse(inst, "%s cannot be set in %s", v->name, phase_names[inst->phase]);
  if (v->kind == FISMC_KIND_INPUT) {
    if (!isfinite(value)) return fismc_fail(inst, "input %s is not finite (%g)", v->name, value);
    inst->v.u[v->index] = value;
  } else if (v->kind == FISMC_KIND_PARAM) {
    /* checked at once where a run is on, at the end of initialization otherwise */
    if (inst->phase != FISMC_PHASE_INSTANTIATED && inst->phase != FISMC_PHASE_INITIALIZATION &&
        check_value(inst, v, value) != FISMC_OK)
      return FISMC_ERROR;
    for (int j = 0; j < v->count; j++) inst->v.p[v->index + j] = value;
  } else if (v->kind == FISMC_KIND_START) {
    inst->v.x0[v->index] = value;
  } else {
    inst->v.step = value;
  }
  fismc_changed(inst);
  return FISMC_OK;
}

double fismc_margin(double stop) { return fmax(1.0, 0.01 * fabs(stop)); }

int fismc_set_horizon(fismc_instance* inst, double stop, int defined) {
  if (defined && !(isfinite(stop) && stop >= 0.0))
    return fismc_fail(inst, "stopTime must be a finite time >= 0 s, got %g", stop);
  if (fismc_nr == 0) return FISMC_OK; /* no function of time to tabulate */
  /* the stop time (or the exported horizon) and a margin: variable-step solvers evaluate
     just past their last output time (fmpy's CVode, with a defined stop time too) */
  double horizon = stop + fismc_margin(stop);
  int m = fismc_ref_joints;
  double need = ceil(horizon / fismc_ref_grid) + 2.0;
  if (need > fismc_ref_max_points)
    return fismc_fail(inst, "stopTime = %g s needs %.0f reference points at the grid of %g s; "
                      "the limit is %d", stop, need, fismc_ref_grid, fismc_ref_max_points);
  int n = (int)need;
  if (n > inst->ref_n) { /* continuation from the last point, as the block tabulates */
    double* seeds = (double*)malloc(sizeof(double) * (size_t)n * (size_t)m);
    double* rates = (double*)malloc(sizeof(double) * (size_t)n * (size_t)m);
    if (!seeds || !rates) {
      free(seeds);
      free(rates);
      return fismc_fail(inst, "out of memory for the reference up to %g s", horizon);
    }
    memcpy(seeds, inst->seeds, sizeof(double) * (size_t)inst->ref_n * (size_t)m);
    memcpy(rates, inst->rates, sizeof(double) * (size_t)inst->ref_n * (size_t)m);
    if (inst->seeds != fismc_ref_seeds) free(inst->seeds);
    if (inst->rates != fismc_ref_rates) free(inst->rates);
    inst->seeds = seeds;
    inst->rates = rates;
    long long at = inst->ref_n;
    double err = 0.0;
    if (fismc_ik_grid(&inst->ik, fismc_ref_grid, inst->ref_n, n, NULL, seeds, rates, &at,
                      &err)) {
      inst->ref_n = (int)at;
      inst->r_valid = 0;
      return fismc_fail(inst, "reference: the path is not reachable at t = %.3f s "
                        "(IK error %.2e), on the way to stopTime = %g s",
                        (double)at * fismc_ref_grid, err, stop);
    }
    inst->ref_n = n;
    inst->r_valid = 0;
  }
  inst->stop = stop;
  inst->stop_defined = defined;
  inst->horizon = horizon;
  return FISMC_OK;
}

static int reference(fismc_instance* inst, double t) {
  if (fismc_nr == 0 || (inst->r_valid && inst->r_time == t)) return FISMC_OK;
  if (!(t >= 0.0 && t <= inst->horizon))
    return fismc_fail(inst, "reference: t = %.9g s is outside its horizon [0, %g] s (the %s, "
                      "%g s, and a margin of %g s)", t, inst->horizon,
                      inst->stop_defined ? "stop time" : "exported horizon", inst->stop,
                      inst->horizon - inst->stop);
  double err = 0.0;
  if (fismc_ik_at(&inst->ik, fismc_ref_grid, inst->ref_n, inst->seeds, inst->rates, t, NULL,
                  inst->r, &err))
    return fismc_fail(inst, "reference: IK failed at t = %.6f s (error %.2e)", t, err);
  inst->r_time = t;
  inst->r_valid = 1;
  return FISMC_OK;
}

static int evaluate(fismc_instance* inst, fismc_function f, double t, const double* x,
                    double* out) {
  if (reference(inst, t) != FISMC_OK) return FISMC_ERROR;
  const double* arg[5] = {&t, x, inst->v.u, inst->r, inst->v.p};
  double* res[1] = {out};
  if (f(arg, res, inst->iw, inst->w, 0)) return fismc_fail(inst, "the model failed at t = %g", t);
  return FISMC_OK;
}

static int outputs(fismc_instance* inst) {
  if (inst->y_valid) return FISMC_OK;
  if (evaluate(inst, fismc_out, inst->v.t, inst->v.x, inst->y) != FISMC_OK) return FISMC_ERROR;
  inst->y_valid = 1;
  return FISMC_OK;
}

int fismc_get(fismc_instance* inst, unsigned vr, double* value) {
  if (vr >= (unsigned)fismc_nv) return fismc_fail(inst, "no variable has value reference %u", vr);
  const fismc_variable* v = &fismc_variables[vr];
  switch (v->kind) {
    case FISMC_KIND_INPUT: *value = inst->v.u[v->index]; return FISMC_OK;
    case FISMC_KIND_PARAM: *value = inst->v.p[v->index]; return FISMC_OK;
    case FISMC_KIND_START: *value = inst->v.x0[v->index]; return FISMC_OK;
    case FISMC_KIND_STEP: *value = inst->v.step; return FISMC_OK;
    case FISMC_KIND_STATE: *value = inst->v.x[v->index]; return FISMC_OK;
    case FISMC_KIND_TIME: *value = inst->v.t; return FISMC_OK;
    default: break;
  }
  if (inst->phase == FISMC_PHASE_FAILED) return FISMC_ERROR; /* no model calls after an error */
  if (v->kind == FISMC_KIND_OUTPUT) {
    if (outputs(inst) != FISMC_OK) return FISMC_ERROR;
    *value = inst->y[v->index];
    return FISMC_OK;
  }
  if (fismc_derivatives(inst, inst->dx) != FISMC_OK) return FISMC_ERROR;
  *value = inst->dx[v->index];
  return FISMC_OK;
}

int fismc_check_parameters(fismc_instance* inst) {
  for (int i = 0; i < fismc_nv; i++) {
    const fismc_variable* v = &fismc_variables[i];
    double value;
    if (v->kind == FISMC_KIND_PARAM)
      value = inst->v.p[v->index];
    else if (v->kind == FISMC_KIND_START)
      value = inst->v.x0[v->index];
    else if (v->kind == FISMC_KIND_STEP)
      value = inst->v.step;
    else
      continue;
    if (check_value(inst, v, value) != FISMC_OK) return FISMC_ERROR;
  }
  return FISMC_OK;
}

int fismc_start(fismc_instance* inst) {
  memcpy(inst->v.x, inst->v.x0, sizeof(double) * (size_t)fismc_nx);
  fismc_changed(inst);
  return FISMC_OK;
}

int fismc_derivatives(fismc_instance* inst, double* dx) {
  return evaluate(inst, fismc_rhs, inst->v.t, inst->v.x, dx);
}

static const char* state_name(int i) {
  for (int j = 0; j < fismc_nv; j++)
    if (fismc_variables[j].kind == FISMC_KIND_STATE && fismc_variables[j].index == i)
      return fismc_variables[j].name;
  return "?";
}

int fismc_check_states(fismc_instance* inst) {
  for (int i = 0; i < fismc_nx; i++) {
    double xi = inst->v.x[i];
    if (!isfinite(xi) || fabs(xi) > fismc_bound) {
      return fismc_fail(inst, "the simulation diverged at t = %.4f s: %s = %g (bound %g)",
                        inst->v.t, state_name(i), xi, fismc_bound);
    }
  }
  return FISMC_OK;
}

int fismc_step(fismc_instance* inst, double h) {
  if (!(h >= 0.0) || !isfinite(h))
    return fismc_fail(inst, "the communication step must be >= 0, got %g", h);
  int n = (int)ceil(h / inst->v.step - 1e-9);
  if (n < 1) n = 1;
  double sub = h / n, t0 = inst->v.t;
  int nx = fismc_nx;
  double *x = inst->v.x, *k1 = inst->k, *k2 = k1 + nx, *k3 = k2 + nx, *k4 = k3 + nx;
  double* tmp = inst->tmp;
  for (int j = 0; j < n && h > 0.0; j++) {
    double t = t0 + j * sub;
    if (evaluate(inst, fismc_rhs, t, x, k1) != FISMC_OK) return FISMC_ERROR;
    for (int i = 0; i < nx; i++) tmp[i] = x[i] + 0.5 * sub * k1[i];
    if (evaluate(inst, fismc_rhs, t + 0.5 * sub, tmp, k2) != FISMC_OK) return FISMC_ERROR;
    for (int i = 0; i < nx; i++) tmp[i] = x[i] + 0.5 * sub * k2[i];
    if (evaluate(inst, fismc_rhs, t + 0.5 * sub, tmp, k3) != FISMC_OK) return FISMC_ERROR;
    for (int i = 0; i < nx; i++) tmp[i] = x[i] + sub * k3[i];
    if (evaluate(inst, fismc_rhs, t + sub, tmp, k4) != FISMC_OK) return FISMC_ERROR;
    for (int i = 0; i < nx; i++) x[i] = x[i] + sub / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    inst->v.t = t + sub;
    if (fismc_check_states(inst) != FISMC_OK) return FISMC_ERROR;
  }
  inst->v.t = t0 + h;
  fismc_changed(inst);
  return FISMC_OK;
}

/* --- FMU state ------------------------------------------------------------------------ */

#define STATE_MAGIC 0x66736d63 /* "fsmc" */

size_t fismc_state_size(void) {
  return sizeof(long long) * 2 + sizeof(double) * (size_t)(2 + 2 * fismc_nx + fismc_nu + fismc_np);
}

static void copy_out(fismc_instance* inst, void* state) {
  long long* head = (long long*)state;
  head[0] = STATE_MAGIC;
  head[1] = inst->phase;
  double* d = (double*)(head + 2);
  d[0] = inst->v.t;
  d[1] = inst->v.step;
  d += 2;
  memcpy(d, inst->v.x, sizeof(double) * (size_t)fismc_nx);
  d += fismc_nx;
  memcpy(d, inst->v.x0, sizeof(double) * (size_t)fismc_nx);
  d += fismc_nx;
  memcpy(d, inst->v.u, sizeof(double) * (size_t)fismc_nu);
  d += fismc_nu;
  memcpy(d, inst->v.p, sizeof(double) * (size_t)fismc_np);
}

int fismc_state_save(fismc_instance* inst, void** state) {
  if (!state) return fismc_fail(inst, "get FMU state: NULL state");
  if (!*state) *state = calloc(1, fismc_state_size());
  if (!*state) return fismc_fail(inst, "out of memory");
  copy_out(inst, *state);
  return FISMC_OK;
}

int fismc_state_restore(fismc_instance* inst, const void* state) {
  if (!state) return fismc_fail(inst, "set FMU state: NULL state");
  const long long* head = (const long long*)state;
  inst->phase = (fismc_phase)head[1];
  const double* d = (const double*)(head + 2);
  inst->v.t = d[0];
  inst->v.step = d[1];
  d += 2;
  memcpy(inst->v.x, d, sizeof(double) * (size_t)fismc_nx);
  d += fismc_nx;
  memcpy(inst->v.x0, d, sizeof(double) * (size_t)fismc_nx);
  d += fismc_nx;
  memcpy(inst->v.u, d, sizeof(double) * (size_t)fismc_nu);
  d += fismc_nu;
  memcpy(inst->v.p, d, sizeof(double) * (size_t)fismc_np);
  inst->r_valid = 0;
  fismc_changed(inst);
  return FISMC_OK;
}

void fismc_state_release(void** state) {
  if (state && *state) {
    free(*state);
    *state = NULL;
  }
}

int fismc_state_serialize(fismc_instance* inst, const void* state, char* bytes, size_t size) {
  if (!state || !bytes || size < fismc_state_size())
    return fismc_fail(inst, "serialize FMU state: bad state or buffer");
  memcpy(bytes, state, fismc_state_size());
  return FISMC_OK;
}

int fismc_state_deserialize(fismc_instance* inst, const char* bytes, size_t size, void** state) {
  long long magic;
  if (!bytes || !state) return fismc_fail(inst, "deserialize FMU state: NULL");
  if (size != fismc_state_size())
    return fismc_fail(inst, "a serialized state of %zu bytes, %zu expected", size,
                      fismc_state_size());
  memcpy(&magic, bytes, sizeof magic);
  if (magic != STATE_MAGIC) return fismc_fail(inst, "not a serialized state of this FMU");
  if (!*state) *state = calloc(1, size);
  if (!*state) return fismc_fail(inst, "out of memory");
  memcpy(*state, bytes, size);
  return FISMC_OK;
}
