// SPDX-License-Identifier: MIT
/// The shift controller (section 2.6-2.7, Fig. 11-12; docs/model.md "Shift control"): the
/// state machine of the shift phases, the clutch pressure profiles, the speed reference of
/// the engine torque intervention, or a recording replayed in its place. Its state is its
/// own (dct_controller); it reads the compiled model and knows nothing of the integrator.
#ifndef DCTCAL_CONTROL_H
#define DCTCAL_CONTROL_H

#include <stdbool.h>
#include <stddef.h>

#include "dctcal/friction.h"
#include "dctcal/model.h"
#include "dctcal/status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define DCT_MAX_REPLAY_CLUTCHES 8

/// Phases of the shift (docs/metrics.md): set by the controller's state machine. The codes
/// are not the time order: MICROSLIP comes between INERTIA and AFTER, its code is new (the
/// codes of the paper mode's phases, written in every trace, stay as they were).
typedef enum dct_shift_phase {
    DCT_PHASE_BEFORE = 0,    ///< driving in the old gear
    DCT_PHASE_FILL = 1,      ///< on-coming chamber filling, off-going stepped down
    DCT_PHASE_TORQUE = 2,    ///< torque handover: on-coming ramps, off-going releases
    DCT_PHASE_INERTIA = 3,   ///< off-going open: engine speed pulled to the new gear
    DCT_PHASE_AFTER = 4,     ///< on-coming synchronised
    DCT_PHASE_MICROSLIP = 5, ///< coordinated mode: on-coming slip held by the slip loop, not yet synchronised
    DCT_PHASE_COUNT
} dct_shift_phase;

/// Coordinated controller states in the integrator's state vector, in this order.
enum {
    DCT_CONTROL_FILTER_WHEEL = 0,   ///< filtered wheel speed (rad/s): its derivative is the vehicle's acceleration
    DCT_CONTROL_INTEGRAL_OFF = 1,   ///< off-going PI integral of the flare (rad)
    DCT_CONTROL_INTEGRAL_ON = 2,    ///< on-coming PI integral of s - s_ref (rad)
    DCT_CONTROL_FILTER_OFF_HUB = 3, ///< filtered off-going hub speed (rad/s)
    DCT_CONTROL_STATES = 4
};

/// Controller root slots (coordinated mode), after the simulator's own.
enum {
    DCT_CONTROL_ROOT_HANDOVER = 0, ///< T_in - T_on crossing 0 downwards (torque phase)
    DCT_CONTROL_ROOT_ENGAGE = 1,   ///< time-to-target at the approach rate = approach time (inertia phase)
    DCT_CONTROL_ROOT_BAND = 2,     ///< fallback engagement: slip enters the band (inertia phase)
    DCT_CONTROL_ROOTS = 3
};

/// Which clutch a controller quantity belongs to.
enum {
    DCT_CONTROL_OFF = 0,
    DCT_CONTROL_ON = 1
};

/// What the controller (a TCU) reads at one instant: sensor signals and its own states, never
/// the plant's constraint torques or effect-perturbed parameters (docs/model.md).
typedef struct dct_control_signals {
    double time_s;
    double drum_speed_radps;
    double hub_speed_radps[2]; ///< off-going and on-coming hub (input-shaft speed sensors)
    double wheel_speed_radps;  ///< wheel speed (ABS sensors)
    double engine_torque_nm;   ///< as the engine reports it (lagged mean, no firing pulses)
    double pressure_bar[2];    ///< applied (pressure sensors); NAN = ideal actuator, the command itself
    double state[DCT_CONTROL_STATES];
} dct_control_signals;

/// The controller's estimates, each defined once (dct_control_estimate).
typedef struct dct_control_estimates {
    double slip_radps[2];        ///< drive-sense slip s = w_drum - w_hub (> 0 in a power-on upshift)
    double wheel_accel_radps2;   ///< filtered derivative of the wheel speed
    double off_hub_accel_radps2; ///< filtered derivative of the off-going hub speed
    double
        input_torque_nm[2]; ///< off-going: T_e,rep - J_in a_hub,off (what it carries while locked, shuffle included);
                            ///< on-coming: T_e,rep - J_in i_new a_wheel (to move the drum with the car in the new gear)
    double clutch_torque_nm[2]; ///< from the applied pressure with the TCU's adapted coefficient mu^
    double input_torque_law_nm; ///< the T_in of the law in force (off-going hub until it opens, then on-coming)
    double slip_decel_radps2;   ///< a = (T_on - T_in,on) / J_in: estimated deceleration of the on-coming slip
    double slip_ref_radps;      ///< micro-slip reference, NAN outside MICROSLIP/AFTER
    double slip_ref_rate_radps2;
} dct_control_estimates;

/// Inputs recorded on a car, replayed instead of the controller (the diagnosis drives the
/// plant with what was recorded, so its gap is the plant's). Arrays are borrowed.
typedef struct dct_replay {
    size_t sample_count;
    const double *time_s;
    const double *pressure_cmd_bar[DCT_MAX_REPLAY_CLUTCHES]; ///< per clutch, NULL = the controller's profile
    const double *engine_torque_nm;   ///< reported engine torque (held samples), NULL = map and PID
    double shift_command_s;           ///< the recorded command instant
    double initial_vehicle_speed_kmh; ///< start speed (the preload is solved for it)
} dct_replay;

/// Shift controller state (section 2.6-2.7, Fig. 12). Times are NAN until known.
typedef struct dct_controller {
    bool active; ///< the problem has a shift
    dct_shift_phase phase;
    double throttle;
    double upshift_speed_mps; ///< schedule speed at this throttle
    double rise_rate_bar_per_s;
    double max_pressure_bar;
    double holding_pressure_bar;
    double off_step_bar; ///< off-going pressure after the command
    double release_rate_bar_per_s;
    double fill_pressure_bar;
    double fill_time_s;
    double fill_pulse_time_s; ///< the fill pressure is commanded this long, then the kiss point
    bool off_going_step;      ///< steps down at the command (else releases from holding)
    double release_delay_s;   ///< off-going release start after the command
    bool reduction;           ///< open-loop engine torque reduction (engine.torque_reduction)
    double restore_time_s;    ///< its ramp back after the synchronisation
    double t_command_s;
    double t_pulse_end_s; ///< end of the fill pulse
    double t_release_s;   ///< off-going release starts
    double t_reduction_s; ///< engine torque reduction starts
    double t_fill_end_s;
    double t_inertia_s;  ///< off-going reaches its kiss point
    double t_off_zero_s; ///< off-going reaches 0 bar
    double t_ramp_end_s; ///< on-coming reaches max pressure
    double t_sync_s;
    double engine_speed_at_inertia_radps;
    bool intervention;
    const dct_replay *replay; ///< borrowed, NULL = the planned profiles
    /* coordinated mode (docs/model.md "Coordinated handover", "Micro-slip end state") */
    bool coordinated;          ///< closed-loop handover and micro-slip (no replay)
    double t_handover_s;       ///< handover root: T_in - T_on reached 0
    double t_engage_s;         ///< micro-slip engagement
    double engage_slip_radps;  ///< s_e, slip at engagement
    double tie_margin_nm;      ///< M_tie
    double tie_pressure_bar;   ///< off-going pressure whose capacity is M_tie
    double j_in_kgm2;          ///< drum-side inertia (engine + drum), nominal
    double gain_b_nm_per_n[2]; ///< b = mu_s R z (capacity per clamp force)
    double kp_n_per_radps[2];  ///< K_p = J_in w_c / b
    double ki_n_per_rad[2];    ///< K_i = K_p / T_i, T_i = 4 / w_c
    double tracking_time_s;    ///< back-calculation T_t = T_i / 2
    double filter_s;           ///< hub-speed derivative filter
    double target_radps, band_radps, approach_s;
    double mu_hat[2]; ///< the TCU's adapted friction coefficient (at lock-up) of the off-going and on-coming clutch
    double peak[2];   ///< break-away over sliding friction at zero slip, per role
} dct_controller;

/// Sets up the controller of one run: inactive without a shift, else before the command with
/// the rise rate and maximum pressure given (NAN = the problem's nominal). DCT_ERR_VALUE with
/// a message when either lies outside the problem's range. `replay` is borrowed (may be NULL).
dct_status dct_control_init(dct_controller *c, const dct_model *m, double rise_rate_bar_per_s, double max_pressure_bar,
                            const dct_replay *replay, char *msg, size_t msg_size);

/// Commanded and effective pressures of every clutch at time t (bar).
void dct_control_pressures(const dct_model *m, const dct_controller *c, double t, double *cmd_bar, double *eff_bar);

/// Starts the shift at t (the command instant): plans the profile times. `off_going` is the
/// off-going clutch's friction at this run's life point.
void dct_control_command(const dct_model *m, dct_controller *c, const dct_friction_params *off_going, double t,
                         double off_going_torque_nm);

/// Next controller breakpoint strictly after t (pressure-profile kink), or INFINITY.
double dct_control_next_breakpoint(const dct_controller *c, double t);

/// Updates the shift phase for time t (after a breakpoint). engine_speed is the current engine speed.
void dct_control_update_phase(dct_controller *c, double t, double engine_speed_radps);

/// True while the engine torque intervention acts (inertia phase, intervention enabled).
bool dct_control_intervenes(const dct_controller *c);

/// Share of the engine's map torque taken off by the open-loop torque reduction at t, in
/// [0, 1): the fraction from its start until the controller's synchronisation (t_sync_s), then
/// a linear ramp to 0 over its restore time; 0 without a reduction or before its start.
double dct_control_torque_reduction(const dct_model *m, const dct_controller *c, double t);

/// Engine speed reference of the intervention at t and its rate: a ramp from the engine
/// speed at the start of the inertia phase to `target_radps` (the on-coming hub) over the
/// planned sync time, then the target.
void dct_control_speed_reference(const dct_model *m, const dct_controller *c, double t, double target_radps,
                                 double *ref_radps, double *ref_rate_radps2);

/// Coordinated mode set-up (after dct_control_init, with the nominal friction of both
/// clutches): J_in, the loop gains from the crossover, the micro-slip parameters. J_in comes
/// from `nominal` (the car the TCU was calibrated on, same layout as m; NULL = m). Does nothing
/// in paper mode or with a replay.
void dct_control_setup_coordinated(dct_controller *c, const dct_model *m, const dct_model *nominal,
                                   const dct_friction_params *off_going, const dct_friction_params *on_coming);

/// Clutch torque estimate of clutch `role` from its applied pressure, with the TCU's adapted
/// friction coefficient mu^ (no slip dependence).
double dct_control_torque_estimate(const dct_model *m, const dct_controller *c, int role, double pressure_bar);

/// The estimates from the signals (clutch torques where the pressure is known).
void dct_control_estimate(const dct_model *m, const dct_controller *c, const dct_control_signals *sig,
                          dct_control_estimates *est);

/// Coordinated mode: commanded and ideal-actuator pressures of every clutch, the estimates,
/// and the rates of the controller states.
void dct_control_coordinated(const dct_model *m, const dct_controller *c, const dct_control_signals *sig,
                             dct_control_estimates *est, double *cmd_bar, double *eff_bar,
                             double rates[DCT_CONTROL_STATES]);

/// At the command (coordinated mode): M_tie from the input torque then; the release waits for the handover.
void dct_control_command_coordinated(const dct_model *m, dct_controller *c, double input_torque_nm);

/// Controller root values (1 where inactive) and their directions.
void dct_control_roots(const dct_controller *c, const dct_control_estimates *est, double g[DCT_CONTROL_ROOTS]);
void dct_control_root_directions(int dir[DCT_CONTROL_ROOTS]);

/// Handover root: the off-going target drops to M_tie and ramps out; plans its kiss and zero times.
void dct_control_handover(dct_controller *c, const dct_model *m, double t);

/// Engagement root: phase MICROSLIP, the slip reference starts from slip_radps.
void dct_control_engage(dct_controller *c, double t, double slip_radps);

#ifdef __cplusplus
}
#endif

#endif
