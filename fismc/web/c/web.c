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

/* the run under way (fismc_web_start, fismc_web_advance): the next step j of h, every
 * how many steps a row is sampled, the last row n and the rows made */
static struct {
  double h;
  long long j, every;
  int n, rows, over;
} run;

/* start a run from 0 to stop in steps of the model's step h (RK4, as fismc_step does it)
 * at the times j h, as simulate steps (t0 + k h, not an accumulated sum), sampling the
 * outputs at t = 0, interval, ..., n interval (n = stop / interval; interval a multiple of
 * h) as rows of fismc_ny in fismc_web_samples(). Returns 0; 1 after an error, whose
 * message fismc_web_message() gives; -1 without memory. */
WEB_EXPORT(fismc_web_start) int web_start(double stop, double interval) {
  if (!instance) return -1;
  run.over = 1;
  run.rows = 0;
  run.j = 0;
  run.h = instance->v.step;
  run.every = llround(interval / run.h);
  if (!(stop >= 0.0) || run.every < 1 ||
      fabs((double)run.every * run.h - interval) > 1e-9 * interval) {
    snprintf(message, sizeof message, "the sample interval %g s must be a multiple of the "
             "step %g s, and the stop time %g s >= 0", interval, run.h, stop);
    return 1;
  }
  run.n = (int)(stop / interval + 1e-9);
  free(samples);
  samples = (double*)calloc((size_t)(run.n + 1) * (size_t)(fismc_ny > 0 ? fismc_ny : 1),
                            sizeof(double));
  if (!samples) return -1;
  if (fismc_set_horizon(instance, stop, 1) != FISMC_OK ||
      fismc_check_parameters(instance) != FISMC_OK || fismc_start(instance) != FISMC_OK)
    return 1;
  instance->phase = FISMC_PHASE_STEP;
  run.over = 0;
  return 0;
}

/* advance the run by up to `rows` more rows (the page yields to the browser between
 * calls, so it answers its input while a run goes on); returns the rows made so far.
 * The run is over when they are n + 1, or after an error (fismc_web_over() is 1, and
 * fismc_web_message() says what stopped it). */
WEB_EXPORT(fismc_web_advance) int web_advance(int rows) {
  int goal = run.rows + rows;
  while (!run.over && run.rows < goal) {
    instance->v.t = (double)run.j * run.h;
    fismc_changed(instance);
    if (run.j % run.every == 0) {
      double* row = samples + (size_t)run.rows * (size_t)fismc_ny;
      for (int i = 0; i < fismc_nv; i++) {
        if (fismc_variables[i].kind != FISMC_KIND_OUTPUT) continue;
        if (fismc_get(instance, (unsigned)i, &row[fismc_variables[i].index]) != FISMC_OK) {
          run.over = 1;
          return run.rows;
        }
      }
      run.rows++;
      if (run.rows == run.n + 1) {
        run.over = 1;
        break;
      }
    }
    if (fismc_step(instance, run.h) != FISMC_OK) run.over = 1;  /* its rows are kept */
    run.j++;
  }
  return run.rows;
}

WEB_EXPORT(fismc_web_over) int web_over(void) { return run.over; }
