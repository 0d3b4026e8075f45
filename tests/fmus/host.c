/*
 * A minimal FMI 2.0 co-simulation host with no Python: dlopen the FMU's binary, run it
 * under the inputs of a file (one row of values per communication step), print the
 * outputs after every step. Usage: host BINARY GUID STEP N_STEPS N_IN N_OUT VR_IN... VR_OUT...
 * < inputs.txt
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
  (void)env;
  fprintf(stderr, "[%s %d %s] %s\n", name, status, category, message);
}

#define LOAD(name) name##TYPE* name = (name##TYPE*)dlsym(lib, #name); if (!name) return 3

int main(int argc, char** argv) {
  if (argc < 7) return 2;
  void* lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
  if (!lib) {
    fprintf(stderr, "%s\n", dlerror());
    return 3;
  }
  LOAD(fmi2Instantiate);
  LOAD(fmi2SetupExperiment);
  LOAD(fmi2EnterInitializationMode);
  LOAD(fmi2ExitInitializationMode);
  LOAD(fmi2SetReal);
  LOAD(fmi2GetReal);
  LOAD(fmi2DoStep);
  LOAD(fmi2Terminate);
  LOAD(fmi2FreeInstance);
  double h = atof(argv[3]);
  int steps = atoi(argv[4]), n_in = atoi(argv[5]), n_out = atoi(argv[6]);
  if (argc != 7 + n_in + n_out) return 2;
  fmi2ValueReference* vr_in = malloc(sizeof(fmi2ValueReference) * (n_in + 1));
  fmi2ValueReference* vr_out = malloc(sizeof(fmi2ValueReference) * (n_out + 1));
  double* u = malloc(sizeof(double) * (n_in + 1));
  double* y = malloc(sizeof(double) * (n_out + 1));
  for (int i = 0; i < n_in; i++) vr_in[i] = (fmi2ValueReference)atoi(argv[7 + i]);
  for (int i = 0; i < n_out; i++) vr_out[i] = (fmi2ValueReference)atoi(argv[7 + n_in + i]);
  fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
  fmi2Component c = fmi2Instantiate("host", fmi2CoSimulation, argv[2], "", &callbacks,
                                    fmi2False, fmi2False);
  if (!c) return 4;
  if (fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) > fmi2Warning ||
      fmi2EnterInitializationMode(c) > fmi2Warning || fmi2ExitInitializationMode(c) > fmi2Warning)
    return 5;
  double t = 0.0;
  for (int k = 0; k < steps; k++) {
    for (int i = 0; i < n_in; i++)
      if (scanf("%lf", &u[i]) != 1) return 6;
    if (fmi2SetReal(c, vr_in, n_in, u) > fmi2Warning) return 7;
    if (fmi2DoStep(c, t, h, fmi2True) > fmi2Warning) return 8;
    t += h;
    if (fmi2GetReal(c, vr_out, n_out, y) > fmi2Warning) return 9;
    for (int i = 0; i < n_out; i++) printf("%.17g%c", y[i], i + 1 < n_out ? ' ' : '\n');
  }
  fmi2Terminate(c);
  fmi2FreeInstance(c);
  dlclose(lib);
  return 0;
}
