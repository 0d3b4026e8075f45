/*
 * The web page's entry points into one scenario's model (fismc.web): the FMU's core
 * (fismc_core.c, the same model.c an FMU carries) run as a co-simulation from t = 0 to a
 * stop time, every output sampled at each communication point. Compiled to WebAssembly,
 * these functions are what the page's JavaScript calls; they keep the first error's
 * message (a parameter out of range, a diverging run) and the samples made before it.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "fismc_core.h"
#include "fismc_model.h"

#define WEB_EXPORT(name) __attribute__((export_name(#name)))

static fismc_instance* instance;
static char message[1024];
static double* samples;

static void keep_first(void* env, int status, const char* category, const char* text) {
  (void)env;
  (void)category;
  if (status >= FISMC_WARNING && !message[0]) snprintf(message, sizeof message, "%s", text);
}

/* a new instance at the exported start values; 0, or 1 without memory */
WEB_EXPORT(fismc_web_new) int web_new(void) {
  if (instance) fismc_free(instance);
  message[0] = '\0';
  instance = fismc_new("web", FISMC_CS, keep_first, NULL, 1);
  return instance ? FISMC_OK : FISMC_ERROR;
}

/* set a parameter (a value reference of the scenario's manifest) before the run */
WEB_EXPORT(fismc_web_set) int web_set(int vr, double value) {
  return instance ? fismc_set(instance, (unsigned)vr, value) : FISMC_ERROR;
}

WEB_EXPORT(fismc_web_ny) int web_ny(void) { return fismc_ny; }
WEB_EXPORT(fismc_web_message) const char* web_message(void) { return message; }
WEB_EXPORT(fismc_web_samples) const double* web_samples(void) { return samples; }

/* run from 0 to stop in steps of the model's step h (RK4, as fismc_step does it) at the
 * times j h, as simulate steps (t0 + k h, not an accumulated sum): the outputs at t = 0,
 * interval, ..., n interval (n = stop / interval; interval a multiple of h) as rows of
 * fismc_ny in fismc_web_samples(). Returns how many rows were made: fewer than n + 1
 * after an error, whose message fismc_web_message() gives; -1 without memory. */
WEB_EXPORT(fismc_web_run) int web_run(double stop, double interval) {
  if (!instance) return -1;
  double h = instance->v.step;
  long long every = llround(interval / h);
  if (!(stop >= 0.0) || every < 1 || fabs((double)every * h - interval) > 1e-9 * interval) {
    snprintf(message, sizeof message, "the sample interval %g s must be a multiple of the "
             "step %g s, and the stop time %g s >= 0", interval, h, stop);
    return 0;
  }
  int n = (int)(stop / interval + 1e-9);
  free(samples);
  samples = (double*)calloc((size_t)(n + 1) * (size_t)(fismc_ny > 0 ? fismc_ny : 1),
                            sizeof(double));
  if (!samples) return -1;
  if (fismc_set_horizon(instance, stop, 1) != FISMC_OK ||
      fismc_check_parameters(instance) != FISMC_OK || fismc_start(instance) != FISMC_OK)
    return 0;
  instance->phase = FISMC_PHASE_STEP;
  for (long long j = 0;; j++) {
    instance->v.t = (double)j * h;
    fismc_changed(instance);
    if (j % every == 0) {
      long long k = j / every;
      double* row = samples + (size_t)k * (size_t)fismc_ny;
      for (int i = 0; i < fismc_nv; i++) {
        if (fismc_variables[i].kind != FISMC_KIND_OUTPUT) continue;
        if (fismc_get(instance, (unsigned)i, &row[fismc_variables[i].index]) != FISMC_OK)
          return (int)k;
      }
      if (k == n) return n + 1;
    }
    if (fismc_step(instance, h) != FISMC_OK) return (int)(j / every) + 1;
  }
}
