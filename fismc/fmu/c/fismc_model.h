/*
 * What the generated model.c of one fismc FMU defines (fismc.fmu.sources): the sizes, the
 * variables and their value references, the start values, the reference's tables, and the
 * CasADi-generated functions of the block or loop.
 */
#ifndef FISMC_MODEL_H
#define FISMC_MODEL_H

/* a variable's kind, and so what its index points into (an enum: a name that another
 * header declares too fails the build instead of silently taking its value) */
typedef enum {
  FISMC_KIND_INPUT = 0,      /* u[index] */
  FISMC_KIND_OUTPUT = 1,     /* y[index] */
  FISMC_KIND_PARAM = 2,      /* p[index .. index + count - 1]: a tunable parameter */
  FISMC_KIND_START = 3,      /* x0[index]: an initial state, fixed */
  FISMC_KIND_STEP = 4,       /* the internal integration step, fixed */
  FISMC_KIND_STATE = 5,      /* x[index] */
  FISMC_KIND_DERIVATIVE = 6, /* dx[index] */
  FISMC_KIND_TIME = 7        /* the independent variable */
} fismc_kind;

typedef struct {
  const char* name;
  fismc_kind kind;
  int index;
  int count;                /* entries of p that a parameter sets (a scalar for every joint) */
  double low, high;         /* a parameter's allowed range */
  int low_open, high_open;  /* whether the range leaves out its ends */
} fismc_variable;

extern const char fismc_token[];      /* the GUID / instantiation token */
extern const char fismc_identifier[]; /* the model identifier */
extern const int fismc_nx, fismc_nu, fismc_ny, fismc_np, fismc_nr, fismc_nv;
extern const double fismc_p_start[], fismc_x_start[], fismc_step_start, fismc_bound;
extern const fismc_variable fismc_variables[];

/* the reference (fismc_nr > 0): Hermite seeds on a grid, then Newton steps on the path
   (fismc_reference.h), on the circle fismc_ref_circle */
extern const int fismc_ref_joints, fismc_ref_points;
extern const double fismc_ref_grid, fismc_ref_horizon, fismc_ref_tol, fismc_ref_floor;
extern const double fismc_ref_circle[], fismc_ref_weights[], fismc_ref_chain[];
extern const int fismc_ref_max_points; /* the most grid points an instance may extend to */
extern const double fismc_ref_seeds[], fismc_ref_rates[];

/* the next time a disturbance window opens or closes after t (ME time events), or -1 */
double fismc_next_event(double t);

/* CasADi's calling convention: (arg, res, iw, w, mem) -> 0 on success */
typedef int (*fismc_function)(const double** arg, double** res, long long int* iw, double* w,
                              int mem);
typedef int (*fismc_work_function)(long long int* n_arg, long long int* n_res,
                                   long long int* n_iw, long long int* n_w);
/* rhs(t, x, u, r, p) -> dx; out(t, x, u, r, p) -> y */
int fismc_rhs(const double** arg, double** res, long long int* iw, double* w, int mem);
int fismc_rhs_work(long long int*, long long int*, long long int*, long long int*);
int fismc_out(const double** arg, double** res, long long int* iw, double* w, int mem);
int fismc_out_work(long long int*, long long int*, long long int*, long long int*);
/* the reference's pose(t, circle), solve(q, pose, weights, chain) and more(...) of
   fismc_reference.h */
int fismc_ref_pose(const double** arg, double** res, long long int* iw, double* w, int mem);
int fismc_ref_pose_work(long long int*, long long int*, long long int*, long long int*);
int fismc_ref_solve(const double** arg, double** res, long long int* iw, double* w, int mem);
int fismc_ref_solve_work(long long int*, long long int*, long long int*, long long int*);
int fismc_ref_more(const double** arg, double** res, long long int* iw, double* w, int mem);
int fismc_ref_more_work(long long int*, long long int*, long long int*, long long int*);

#endif
