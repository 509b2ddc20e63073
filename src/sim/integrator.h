// SPDX-License-Identifier: MIT
/// Private: the time integrator behind the simulation driver, one interface over two
/// SUNDIALS packages so that sim.c's event loop does not depend on which one runs:
///   - CVODES, Adams (fixed-point iteration) or BDF (dense Newton), the energy ledger as
///     CVODES quadratures;
///   - ARKODE's explicit Runge-Kutta stepper (ERKStep, an embedded pair, Cash-Karp 6-stage
///     4(5) by default), the ledger appended to the state vector: ERKStep has no quadratures, and an explicit
///     method gains nothing from keeping them apart (docs/problem-format.md, solver).
#ifndef DCTCAL_SIM_INTEGRATOR_H
#define DCTCAL_SIM_INTEGRATOR_H

#include <stdbool.h>
#include <sundials/sundials_context.h>
#include <sundials/sundials_linearsolver.h>
#include <sundials/sundials_matrix.h>
#include <sundials/sundials_nonlinearsolver.h>
#include <sundials/sundials_nvector.h>

#include "dctcal/problem.h"
#include "dctcal/sim.h"

/// The callbacks, in the signature both packages share (CVRhsFn = ARKRhsFn, ...).
typedef int (*dct_integ_rhs_fn)(sunrealtype t, N_Vector y, N_Vector ydot, void *user);
typedef int (*dct_integ_root_fn)(sunrealtype t, N_Vector y, sunrealtype *g, void *user);
typedef int (*dct_integ_weight_fn)(N_Vector y, N_Vector w, void *user);
typedef void (*dct_integ_error_fn)(int code, const char *module, const char *function, char *msg, void *user);

typedef struct dct_integ_callbacks {
    dct_integ_rhs_fn rhs;           ///< the state's derivative (n_state)
    dct_integ_rhs_fn quad_rhs;      ///< the quadratures' integrands (n_quad; CVODES)
    dct_integ_rhs_fn rhs_with_quad; ///< both, into one vector of n_state + n_quad (ERKStep)
    dct_integ_root_fn roots;
    dct_integ_weight_fn weights; ///< error weights of the whole integrated vector
    dct_integ_error_fn on_error;
    void *user;
} dct_integ_callbacks;

/// One run's integrator. `yd` is the state (n_state values) and `qd` the quadratures
/// (n_quad values): for ERKStep both live in one vector, qd right after the state.
typedef struct dct_integ {
    dct_integrator kind;
    int n_state, n_quad;
    SUNContext ctx;
    N_Vector y, q; ///< q: the CVODES quadratures (NULL for ERKStep)
    double *yd, *qd;
    SUNMatrix a_mat;
    SUNLinearSolver ls;
    SUNNonlinearSolver nls;
    void *mem;
    dct_integ_callbacks cb;
} dct_integ;

/// Returns of dct_integ_advance besides a negative failure flag, and sim.c's own for a time
/// event taken where the run is, without calling the integrator.
enum {
    DCT_INTEG_ROOT = 2,
    DCT_INTEG_IN_PLACE = 3
};

/// Context and vectors for n_state states and n_quad quadratures of the given kind, zeroed.
/// DCT_ERR_NOMEM or DCT_ERR_SOLVER on failure (then everything is freed).
dct_status dct_integ_open(dct_integ *it, dct_integrator kind, int n_state, int n_quad);

/// The integrator itself, started at t = 0 from the current yd/qd: tolerances through
/// cb.weights, the solver section's max_steps per advance, max_order (Adams/BDF; 0 = the
/// package's default) and erk_method, `n_roots` root functions with directions `dirs`,
/// quadrature error control (CVODES; ERKStep always controls them, as states) with relative
/// tolerance `quad_rtol` and absolute `quad_atol` (J). The message of a failure goes to err.
dct_status dct_integ_start(dct_integ *it, const dct_integ_callbacks *cb, const dct_solver_def *sv, int n_roots,
                           const int *dirs, bool quad_error_control, double quad_rtol, double quad_atol, char *err,
                           size_t err_size);

/// Integrates towards t_target, stopping exactly at t_stop if it comes first (or earlier at
/// a root). Writes the time reached; returns 0, 1 (stop time), DCT_INTEG_ROOT or a negative
/// package flag.
int dct_integ_advance(dct_integ *it, double t_target, double t_stop, double *t_ret);

/// Brings qd up to the last time reached (CVODES keeps the quadratures apart).
void dct_integ_sync_quadratures(dct_integ *it);

/// Which root functions fired at the last DCT_INTEG_ROOT return.
void dct_integ_root_info(dct_integ *it, int *found);

/// Restarts at time t from the current yd/qd with new root directions. 0 = ok.
int dct_integ_restart(dct_integ *it, double t, const int *dirs);

/// Adds the package's counters since the last restart to the result (a restart zeroes them).
void dct_integ_add_counters(dct_integ *it, dct_sim_result *r);

/// Frees everything (safe on a zeroed or half-built integrator).
void dct_integ_close(dct_integ *it);

#endif
