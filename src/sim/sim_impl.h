// SPDX-License-Identifier: MIT
/// Private state of one simulation: the "data" half of the model/data split.
/// Everything is sized at creation; nothing is allocated in the right-hand side.
#ifndef DCTCAL_SIM_IMPL_H
#define DCTCAL_SIM_IMPL_H

#include <stdbool.h>

#include "dctcal/friction.h"
#include "dctcal/model.h"
#include "dctcal/sim.h"
#include "model/model_impl.h"

/// Quadrature slots (CVODES quadratures, integrated alongside the state).
enum {
    DCT_Q_SOURCE = 0,     ///< engine and torque-source work
    DCT_Q_DAMPING = 1,    ///< shafts, meshes, bearings
    DCT_Q_ROAD = 2,       ///< road load work
    DCT_Q_CONSTRAINT = 3, ///< lock-stabilisation work
    DCT_Q_FRICTION0 = 4,  ///< + clutch index: friction loss of that clutch
};

/// Shift controller state (section 2.6-2.7, Fig. 12). Times are NAN until known.
typedef struct dct_controller {
    bool active;                ///< the problem has a shift
    dct_shift_phase phase;
    double throttle;
    double upshift_speed_mps;   ///< schedule speed at this throttle
    double rise_rate_bar_per_s;
    double max_pressure_bar;
    double holding_pressure_bar;
    double off_step_bar;        ///< off-going pressure after the command
    double release_rate_bar_per_s;
    double fill_pressure_bar;
    double fill_time_s;
    double t_command_s;
    double t_fill_end_s;
    double t_inertia_s;         ///< off-going reaches its kiss point
    double t_off_zero_s;        ///< off-going reaches 0 bar
    double t_ramp_end_s;        ///< on-coming reaches max pressure
    double t_sync_s;
    double engine_speed_at_inertia_radps;
    bool intervention;
} dct_controller;

typedef struct dct_sim {
    const dct_model *model;
    const dct_problem *problem;
    dct_run_options opt;
    bool full;                         ///< full fidelity: harmonics, TE, bearings
    int n_state;
    int n_quad;
    int bearing_index[DCT_MAX_BODIES]; ///< state index of x (then y, vx, vy), or -1
    int engine_torque_index;           ///< state index of the lagged engine torque, or -1
    int pid_index;                     ///< state index of the PID integral, or -1
    int actuator_index[DCT_MAX_CLUTCHES]; ///< state of the lagged pressure (then its rate with overshoot), or -1
    int thermal_index[DCT_MAX_CLUTCHES];  ///< state of the pack temperature rise above the oil, K, or -1
    int intervention_lag_index;        ///< state of the lagged intervention torque, or -1
    double actuator_omega_radps;       ///< second-order actuator natural frequency (overshoot), 0 = first order
    double actuator_zeta;
    dct_friction_params friction[DCT_MAX_CLUTCHES];
    int mode[DCT_MAX_CLUTCHES];        ///< dct_clutch_mode
    dct_controller ctl;
    char solver_message[256];          ///< CVODE's last error text
    double preload_alpha;              ///< common acceleration found by the initial preload solve
    /* replayed engine torque: one point per bus message (the held samples' first instants) */
    double *replay_torque_t, *replay_torque_v;
    size_t replay_torque_n;
    /* outputs of dct_dyn_eval (scratch, overwritten each call) */
    double torque[DCT_MAX_BODIES];
    double accel[DCT_MAX_BODIES];
    double bearing_force_x[DCT_MAX_BODIES];
    double bearing_force_y[DCT_MAX_BODIES];
    double clutch_torque[DCT_MAX_CLUTCHES];
    double clutch_force_n[DCT_MAX_CLUTCHES];
    double clutch_engage[DCT_MAX_CLUTCHES]; ///< > 0 when the clutch is pressed (root function)
    double clutch_hold_nm[DCT_MAX_CLUTCHES];
    double pressure_cmd_bar[DCT_MAX_CLUTCHES];
    double pressure_bar[DCT_MAX_CLUTCHES];
    double engine_map_nm, engine_intervention_nm, engine_torque_nm;
    double power_source_w, power_damping_w, power_road_w, power_constraint_w;
    double power_friction_w[DCT_MAX_CLUTCHES];
    double mesh_force_n[DCT_MAX_BODIES];
    /* last evaluation, reused when CVODE asks again at the same (t, y): the root and
       quadrature functions are evaluated at the accepted step, often where the RHS was */
    bool cache_valid;
    bool cache_has_ydot;
    double cache_t;
    double cache_y[DCT_MAX_STATE];
    double cache_ydot[DCT_MAX_STATE];
} dct_sim;

/// Evaluates forces, clutch torques (with the lock constraints solved) and, when
/// ydot is non-NULL, the state derivative. 0 = ok, 1 = non-finite value (CVODE retries
/// with a smaller step), -1 = singular lock constraints.
int dct_dyn_eval(dct_sim *s, double t, const double *y, double *ydot);

/// dct_dyn_eval with reuse of the previous evaluation at identical (t, y). Any direct
/// dct_dyn_eval call invalidates the cache.
int dct_dyn_eval_cached(dct_sim *s, double t, const double *y, double *ydot);

/// Kinetic and potential energy of a state (J).
void dct_dyn_energy(dct_sim *s, const double *y, double *kinetic_j, double *potential_j);

/// Pressures of every clutch at time t from the controller (bar).
void dct_control_pressures(const dct_sim *s, double t, double *cmd_bar, double *eff_bar);

/// Starts the shift at t (the command instant): plans the profile times.
void dct_control_command(dct_sim *s, double t, double off_going_torque_nm);

/// Next controller breakpoint strictly after t (pressure-profile kink), or INFINITY.
double dct_control_next_breakpoint(const dct_sim *s, double t);

/// Updates the shift phase for time t (after a breakpoint). engine_speed is the current engine speed.
void dct_control_update_phase(dct_sim *s, double t, double engine_speed_radps);

/// Initial state (speeds, preloaded angles, modes). 0 on success, else writes msg.
dct_status dct_init_state(dct_sim *s, double *y, char *msg, size_t msg_size);

/// Resolves each clutch's mode at an event: tentative locks are tested against
/// their static limit and broken away where needed, until nothing changes.
/// `forced` marks clutches that must not re-lock in this event (just broke away).
int dct_resolve_modes(dct_sim *s, double t, const double *y, unsigned forced);

#endif
