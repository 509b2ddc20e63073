// SPDX-License-Identifier: MIT
/// Private state of one simulation: the integrator's half of the model/data split. It
/// holds the run's plant data (model/plant.h), the controller's state (dctcal/control.h)
/// and the last evaluation's outputs; everything is sized at creation and nothing is
/// allocated in the right-hand side.
#ifndef DCTCAL_SIM_IMPL_H
#define DCTCAL_SIM_IMPL_H

#include <stdbool.h>

#include "base/printf_check.h"
#include "dctcal/control.h"
#include "dctcal/model.h"
#include "dctcal/sim.h"
#include "model/model_impl.h"
#include "model/plant.h"
#include "sim/sync.h"

/// Quadrature slots (CVODES quadratures, or ERKStep states after the plant's, integrated
/// alongside the state).
enum {
    DCT_Q_SOURCE = 0,     ///< engine and torque-source work
    DCT_Q_DAMPING = 1,    ///< shafts, meshes, bearings
    DCT_Q_ROAD = 2,       ///< road load work
    DCT_Q_CONSTRAINT = 3, ///< lock-stabilisation work
    DCT_Q_FRICTION0 = 4,  ///< + clutch index: friction loss of that clutch
};

/// Absolute tolerance of the energy ledger's integrals (J) where they are error-controlled.
#define DCT_LEDGER_ATOL_J 1e-6

typedef struct dct_sim {
    const dct_model *model;
    dct_run_options opt;
    int n_quad;
    dct_plant plant; ///< the run's plant data (fidelity, effects, layout, friction, modes)
    dct_controller ctl;
    dct_sync_tracker sync;      ///< honest synchronisation of the on-coming clutch (sim/sync.h)
    char solver_message[256];   ///< the integrator's last error text
    long rhs_calls, root_calls; ///< callback invocations, to check CVODE's summed counters
    /* each integrated value's tolerance rel x |y| + abs (the state, then the ledger for ERKStep) */
    double tol_rel[DCT_MAX_STATE + DCT_Q_FRICTION0 + DCT_MAX_CLUTCHES];
    double tol_abs[DCT_MAX_STATE + DCT_Q_FRICTION0 + DCT_MAX_CLUTCHES];
    double preload_alpha; ///< common acceleration found by the initial preload solve
    dct_plant_inputs in;  ///< inputs of the last evaluation (scratch)
    dct_plant_out out;    ///< outputs of the last evaluation (scratch, overwritten each call)
    /* last evaluation, reused when the integrator asks again at the same (t, y): the root
       and quadrature functions are evaluated at the accepted step, often where the RHS was */
    bool cache_valid;
    double cache_t;
    double cache_y[DCT_MAX_STATE];
    double cache_ydot[DCT_MAX_STATE];
    /* coordinated controller (src/sim/control_link.c) */
    int control_index;                ///< first of the DCT_CONTROL_STATES controller states, or -1 (paper mode)
    int dead_index[DCT_MAX_CLUTCHES]; ///< Pade-0 dead-time stage of a clutch's command, or -1
    dct_control_estimates est;        ///< the controller's estimates at the last evaluation
    double control_rates[DCT_CONTROL_STATES];
    double dead_rates[DCT_MAX_CLUTCHES];
} dct_sim;

/// The controller's inputs at (t, y), then the plant's right-hand side (dct_plant_eval):
/// 0 = ok, 1 = non-finite value, -1 = singular lock constraints. Invalidates the cache.
int dct_sim_eval(dct_sim *s, double t, const double *y, double *ydot);

/// dct_sim_eval with reuse of the previous evaluation at identical (t, y). Any direct
/// dct_sim_eval call invalidates the cache.
int dct_sim_eval_cached(dct_sim *s, double t, const double *y, double *ydot);

/// Initial state (speeds, preloaded angles, modes). 0 on success, else writes msg.
dct_status dct_init_state(dct_sim *s, double *y, char *msg, size_t msg_size);

/* Honest synchronisation driven by the simulator (src/sim/sync.c, docs/metrics.md). */

/// Initialises the run's tracker from the model and writes the band and dwell into the record.
void dct_sync_start(dct_sim *s, dct_sim_result *r);

/// The SYNC_ROOTS root functions (2 slots) at state y: the on-coming slip crossing the band's
/// upper edge while it slips in the drive sense, and (regularised law) crossing +lock
/// tolerance into reverse slip; 1 when inactive.
void dct_sync_roots(const dct_sim *s, const double *y, double *g);

/// One observation at (t, y) after the modes of an event or grid step are settled; `found`
/// is the root report of the two sync slots at a root return, else NULL.
void dct_sync_observe_state(dct_sim *s, double t, const double *y, const int *found);

/// At the dwell's time event: confirms and writes t_sync, t_sync_confirmed into the record.
bool dct_sync_confirm_run(dct_sim *s, dct_sim_result *r, double t);

/// At the run's end (t): counters and, for a shift that did not synchronise, the reason.
void dct_sync_finish(dct_sim *s, dct_sim_result *r, double t, bool replay);

/// Resolves each clutch's mode at an event: tentative locks are tested against
/// their static limit and broken away where needed, until nothing changes.
/// `forced` marks clutches that must not re-lock in this event (just broke away).
int dct_resolve_modes(dct_sim *s, double t, const double *y, unsigned forced);

/// Coordinated mode: appends the controller states and the dead-time stages to the state
/// layout at index *n (advanced); sets -1 everywhere in paper mode.
void dct_sim_layout_control(dct_sim *s, int *n);

/// Initial values of the controller states: filters at the hub speeds, integrators 0,
/// dead-time stages at the command of t = 0.
void dct_sim_init_control(dct_sim *s, double *y);

/// The controller's inputs in coordinated mode (signals from y, then the law): fills s->in's
/// pressures and the controller's rates.
void dct_sim_coordinated_inputs(dct_sim *s, double t, const double *y);

/// Writes the controller and dead-time rates into ydot.
void dct_sim_control_rates(const dct_sim *s, double *ydot);

/// CONTROL_ROOTS (coordinated mode; `found` is the block's root info): the handover (the
/// off-going ramps out from M_tie; the inertia phase starts at its kiss point, a breakpoint)
/// and the micro-slip engagement. Returns -1 when nothing happened, DCT_PHASE_TORQUE after
/// a handover, DCT_PHASE_MICROSLIP after an engagement (the caller records its event).
int dct_sim_control_roots(dct_sim *s, const int *found, double t);

/// Records a failure in r: its status and a printf-formatted message. Returns st.
dct_status dct_sim_fail(dct_sim_result *r, dct_status st, const char *fmt, ...) DCT_PRINTF(3, 4);

/// Allocates one run's simulation data and resolves the state layout, damping and lash,
/// friction, controller and replay (src/sim/setup.c). On failure nothing is left allocated.
dct_status dct_sim_create(const dct_model *model, const dct_run_options *options, dct_sim_result *r, dct_sim **out);

/// Trace columns appended after the original ones: per clutch its capacity, then the
/// controller's input-torque and on-coming torque estimates and the slip reference.
size_t dct_sim_extra_column_count(const dct_model *m);
void dct_sim_extra_column_name(const dct_model *m, size_t i, char *buf, size_t size);
/// The extra columns' values at the last evaluation; returns how many were written.
size_t dct_sim_extra_row(const dct_sim *s, double *row);

#endif
