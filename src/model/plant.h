// SPDX-License-Identifier: MIT
/// Private: the right-hand side of the plant as a function of the compiled model, the
/// per-run plant data, the inputs of this instant and the state (MuJoCo's model/data split:
/// the model is shared and read only, the data is one run's).
#ifndef DCTCAL_PLANT_H
#define DCTCAL_PLANT_H

#include <stdbool.h>

#include "dctcal/effects.h"
#include "dctcal/friction.h"
#include "dctcal/model.h"
#include "model/model_impl.h"

/// One run's plant data: what the run switches (fidelity, friction law, effects), the
/// state layout it implies, the friction at its life point, and the clutch modes (the
/// discrete state, changed only at events).
typedef struct dct_plant {
    bool full; ///< full fidelity: harmonics, TE, bearings
    dct_friction_mode friction_mode;
    double regularisation_radps; ///< slip scale of the tanh law
    dct_effects effects;
    double damping_scale; ///< multiplies every shaft, mesh and bearing damping coefficient (1 = the model's)
    double lash_scale;    ///< mesh backlash = lash_scale x the mesh's nominal backlash (gear_backlash effect), 0 = none
    int n_state;
    int bearing_index[DCT_MAX_BODIES];    ///< state index of x (then y, vx, vy), or -1
    int engine_torque_index;              ///< state index of the lagged engine torque, or -1
    int pid_index;                        ///< state index of the PID integral, or -1
    int actuator_index[DCT_MAX_CLUTCHES]; ///< state of the lagged pressure (then its rate with overshoot), or -1
    int thermal_index[DCT_MAX_CLUTCHES];  ///< state of the pack temperature rise above the oil, K, or -1
    int intervention_lag_index;           ///< state of the lagged intervention torque, or -1
    double actuator_omega_radps;          ///< second-order actuator natural frequency (overshoot), 0 = first order
    double actuator_zeta;
    int piston_index[DCT_MAX_CLUTCHES];     ///< state of the piston pressure behind the piston path, or -1
    double piston_fill_s, piston_release_s; ///< its time constants (run options piston_fill_s/_release_s)
    dct_friction_params friction[DCT_MAX_CLUTCHES];
    int mode[DCT_MAX_CLUTCHES]; ///< dct_clutch_mode
} dct_plant;

/// The inputs at one instant, from the controller (or a recording): clutch pressures,
/// throttle, the intervention's speed reference, a replayed engine torque.
typedef struct dct_plant_inputs {
    bool controlled; ///< a shift controller drives the pressure clutches
    bool lagged;     ///< the actuators see `actuator_target_bar` (dead time or lag)
    double pressure_cmd_bar[DCT_MAX_CLUTCHES];
    double pressure_bar[DCT_MAX_CLUTCHES];        ///< effective pressure of the ideal actuator
    double actuator_target_bar[DCT_MAX_CLUTCHES]; ///< the (delayed) profile the lagged actuators follow
    double throttle;
    bool intervene;          ///< the intervention PID acts
    double torque_reduction; ///< share of the map torque the open-loop reduction takes off, [0, 1)
    double speed_ref_radps, speed_ref_rate_radps2;
    bool engine_torque_replayed; ///< the engine torque is the recorded one
    double engine_torque_replayed_nm;
} dct_plant_inputs;

/// Everything an evaluation computes besides the derivative (overwritten each call).
typedef struct dct_plant_out {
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
    double piston_input_bar[DCT_MAX_CLUTCHES]; ///< the valve's pressure the piston path follows
    double engine_map_nm, engine_intervention_nm, engine_torque_nm;
    double power_source_w, power_damping_w, power_road_w, power_constraint_w;
    double power_friction_w[DCT_MAX_CLUTCHES];
    double mesh_force_n[DCT_MAX_BODIES];
    bool mu_at_floor[DCT_MAX_CLUTCHES]; ///< a slipping, pressed clutch whose mu is the floor mu_min
} dct_plant_out;

/// Evaluates forces, clutch torques (with the lock constraints solved) and, when ydot is
/// non-NULL, the state derivative. 0 = ok, 1 = non-finite value (CVODE retries with a
/// smaller step), -1 = singular lock constraints.
int dct_plant_eval(const dct_model *m, const dct_plant *d, const dct_plant_inputs *in, double t, const double *y,
                   double *ydot, dct_plant_out *out);

/// Kinetic and potential energy of a state (J).
void dct_plant_energy(const dct_model *m, const dct_plant *d, const double *y, double *kinetic_j, double *potential_j);

/// Gaussian elimination with partial pivoting on an n x n system (n small). -1 if singular.
int dct_solve_dense(int n, double *a, double *b);

#endif
