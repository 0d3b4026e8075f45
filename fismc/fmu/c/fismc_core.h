/*
 * One instance of a fismc FMU, whatever the FMI version and kind: its values, its life
 * cycle and its numerics. fmi2.c and fmi3.c map their API onto these functions.
 */
#ifndef FISMC_CORE_H
#define FISMC_CORE_H

#include <stddef.h>

#include "fismc_reference.h"

#define FISMC_OK 0
#define FISMC_WARNING 1
#define FISMC_DISCARD 2
#define FISMC_ERROR 3

#define FISMC_ME 0
#define FISMC_CS 1

/* the life cycle, as both FMI versions know it; which phases a kind passes through and
 * which calls each phase allows are the FMI version's own tables (fmi2.c, fmi3.c) */
typedef enum {
  FISMC_PHASE_INSTANTIATED,
  FISMC_PHASE_INITIALIZATION,
  FISMC_PHASE_STEP,       /* CS: step mode (FMI 2: stepComplete) */
  FISMC_PHASE_EVENT,      /* ME: event mode; FMI 3 CS: event mode (eventModeUsed) */
  FISMC_PHASE_CONTINUOUS, /* ME: continuous-time mode */
  FISMC_PHASE_TERMINATED,
  FISMC_PHASE_FAILED      /* after an error: only get, reset and free (and rollback) */
} fismc_phase;
#define FISMC_IN(phase) (1u << (phase))
#define FISMC_INSTANTIATED FISMC_IN(FISMC_PHASE_INSTANTIATED)
#define FISMC_INITIALIZATION FISMC_IN(FISMC_PHASE_INITIALIZATION)
#define FISMC_STEP_MODE FISMC_IN(FISMC_PHASE_STEP)
#define FISMC_EVENT_MODE FISMC_IN(FISMC_PHASE_EVENT)
#define FISMC_CONTINUOUS FISMC_IN(FISMC_PHASE_CONTINUOUS)
#define FISMC_TERMINATED FISMC_IN(FISMC_PHASE_TERMINATED)
#define FISMC_FAILED FISMC_IN(FISMC_PHASE_FAILED)
#define FISMC_NOWHERE 0u

typedef void (*fismc_logger)(void* env, int status, const char* category, const char* message);

typedef struct {
  double t, step;
  double *x, *u, *p, *x0;
} fismc_values;

typedef struct fismc_instance {
  int kind;
  fismc_phase phase;
  char name[128];
  fismc_logger log;
  void* env;
  int logging;
  fismc_values v;
  double *dx, *y, *r, *k, *tmp; /* derivatives, outputs, reference, RK4 stages */
  double r_time;
  int r_valid, y_valid;
  /* the reference's seed grid: the FMU's own table, extended by continuation up to
     horizon (fismc_set_horizon); seeds and rates own their memory once extended */
  double horizon, stop;
  int stop_defined;
  int ref_n;
  double *seeds, *rates, *q, *pose;
  fismc_ik ik; /* the reference's loop (fismc_reference.h) on the work arrays below */
  long long int* iw;
  double* w;
} fismc_instance;

fismc_instance* fismc_new(const char* name, int kind, fismc_logger log, void* env, int logging);
void fismc_free(fismc_instance* inst);
void fismc_reset(fismc_instance* inst);
int fismc_fail(fismc_instance* inst, const char* format, ...);
/* FISMC_OK if the instance's kind may call function in its phase (masks of FISMC_IN for
   Model Exchange and Co-Simulation instances); else logs why and returns FISMC_ERROR,
   leaving the instance as it was */
int fismc_check_phase(fismc_instance* inst, const char* function, unsigned me, unsigned cs);
/* refuse a call that this FMU does not offer, in any phase: logged, the instance unchanged */
int fismc_refuse(fismc_instance* inst, const char* format, ...);

/* the FMU's wrappers that are alive: a call on a freed (or never made) instance is refused
   instead of reading freed memory */
int fismc_register(void* wrapper);
void fismc_unregister(void* wrapper);
int fismc_alive(const void* wrapper);

/* the time span the reference covers: [0, stop + fismc_margin(stop)], stop being the
   experiment's stop time if defined, else the exported horizon; the margin, max(1 s, 1 %),
   lets variable-step solvers evaluate just past their last output time. Extends the seed
   grid by continuation as needed. */
int fismc_set_horizon(fismc_instance* inst, double stop, int defined);
double fismc_margin(double stop);

int fismc_set(fismc_instance* inst, unsigned vr, double value);
int fismc_get(fismc_instance* inst, unsigned vr, double* value);
int fismc_check_parameters(fismc_instance* inst);
int fismc_start(fismc_instance* inst); /* x = x0, at the end of initialization */
int fismc_derivatives(fismc_instance* inst, double* dx);
int fismc_step(fismc_instance* inst, double h);
int fismc_check_states(fismc_instance* inst);
void fismc_changed(fismc_instance* inst); /* after t, x, u or p changed */

/* FMU state: a copy of the values (rollback); each returns FISMC_OK or fails the instance */
size_t fismc_state_size(void);
int fismc_state_save(fismc_instance* inst, void** state); /* allocates *state if NULL */
int fismc_state_restore(fismc_instance* inst, const void* state);
void fismc_state_release(void** state);
int fismc_state_serialize(fismc_instance* inst, const void* state, char* bytes, size_t size);
int fismc_state_deserialize(fismc_instance* inst, const char* bytes, size_t size, void** state);

#endif
