/*
 * One instance of a fismc FMU, whatever the FMI version and kind: its values, its life
 * cycle and its numerics. fmi2.c and fmi3.c map their API onto these functions.
 */
#ifndef FISMC_CORE_H
#define FISMC_CORE_H

#include <stddef.h>

#define FISMC_OK 0
#define FISMC_WARNING 1
#define FISMC_DISCARD 2
#define FISMC_ERROR 3

#define FISMC_ME 0
#define FISMC_CS 1

/* the life cycle, as both FMI versions know it */
typedef enum {
  FISMC_INSTANTIATED,
  FISMC_INITIALIZATION,
  FISMC_STEP,       /* CS: between steps */
  FISMC_EVENT,      /* ME: event mode */
  FISMC_CONTINUOUS, /* ME: continuous-time mode */
  FISMC_TERMINATED,
  FISMC_FAILED      /* after an error: only get, reset and free */
} fismc_phase;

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
  long long int* iw;
  double* w;
} fismc_instance;

fismc_instance* fismc_new(const char* name, int kind, fismc_logger log, void* env, int logging);
void fismc_free(fismc_instance* inst);
void fismc_reset(fismc_instance* inst);
int fismc_fail(fismc_instance* inst, const char* format, ...);
int fismc_check_phase(fismc_instance* inst, const char* function, unsigned allowed);
#define FISMC_IN(phase) (1u << (phase))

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
