// SPDX-License-Identifier: MIT
/// One simulation run of a compiled model (CVODES, event-driven clutch modes).
#ifndef DCTCAL_SIM_H
#define DCTCAL_SIM_H

#include <stdbool.h>
#include <stddef.h>

#include "dctcal/model.h"
#include "dctcal/status.h"
#include "dctcal/trace.h"

#ifdef __cplusplus
extern "C" {
#endif

#define DCT_MAX_REPLAY_CLUTCHES 8

/// Clutch modes (paper eq. 14; Modelica PartialFriction).
typedef enum dct_clutch_mode {
    DCT_CLUTCH_FREE = 0,      ///< no clamp force, no torque
    DCT_CLUTCH_SLIP_FWD = 1,  ///< w_rel > 0, tau = +mu*F*arm
    DCT_CLUTCH_SLIP_BWD = -1, ///< w_rel < 0, tau = -mu*F*arm
    DCT_CLUTCH_LOCKED = 2,    ///< w_rel held at 0, tau = constraint torque T_lock
} dct_clutch_mode;

/// Phases of the shift (docs/metrics.md): set by the controller's state machine.
typedef enum dct_shift_phase {
    DCT_PHASE_BEFORE = 0,  ///< driving in the old gear
    DCT_PHASE_FILL = 1,    ///< on-coming chamber filling, off-going stepped down
    DCT_PHASE_TORQUE = 2,  ///< torque handover: on-coming ramps, off-going releases
    DCT_PHASE_INERTIA = 3, ///< off-going open: engine speed pulled to the new gear
    DCT_PHASE_AFTER = 4,   ///< on-coming synchronised
    DCT_PHASE_COUNT
} dct_shift_phase;

/// One discrete event of a run.
typedef struct dct_sim_event {
    double time_s;
    int clutch;               ///< clutch index, or -1 for a controller event
    int mode_before;          ///< dct_clutch_mode (clutch events) or dct_shift_phase
    int mode_after;
    double slip_radps;        ///< clutch slip at the event (clutch events)
    double torque_nm;         ///< clutch torque just before the event
} dct_sim_event;

/// A slip episode of the on-coming clutch after a break-away (lock -> slip -> lock).
typedef struct dct_slip_episode {
    double start_s;
    double end_s;             ///< NAN if still slipping at the end of the run
    double peak_slip_radps;   ///< largest |w_rel| seen in the episode (output grid and events)
} dct_slip_episode;

/// Energy ledger, integrated as CVODES quadratures (J). Balance:
/// source_work = delta_kinetic + delta_potential + damping + friction + road + constraint.
typedef struct dct_energy {
    double source_work_j;        ///< engine and torque sources, integral of T*w
    double kinetic_start_j, kinetic_end_j;
    double potential_start_j, potential_end_j; ///< shafts, meshes, bearings
    double damping_j;            ///< shafts, meshes, bearings
    double friction_j;           ///< all clutches, integral of tau*w_rel while slipping
    double road_j;               ///< road load work (rolling, aero, grade)
    double constraint_j;         ///< work of lock stabilisation (should be ~0)
} dct_energy;

/// Fidelity (docs/model.md): full = all mesh harmonics, TE, bearing DOFs.
typedef enum dct_fidelity {
    DCT_FIDELITY_FULL,
    DCT_FIDELITY_FAST,
    DCT_FIDELITY_COUNT
} dct_fidelity;

/// Friction model: event-driven stick/slip (default) or a tanh-regularised law.
typedef enum dct_friction_mode {
    DCT_FRICTION_EVENTS,
    DCT_FRICTION_REGULARISED,
    DCT_FRICTION_MODE_COUNT
} dct_friction_mode;

/// Effects the nominal model leaves out (docs/effects.md), each switched off at 0. They
/// are parts of the one plant: `dctcal synth` turns them on to make "measured" data and the
/// diagnosis turns them on to close a gap. Typical sizes: ../shared/reference "unmodelled_effect_magnitudes".
typedef struct dct_effects {
    double hydraulic_lag_s;           ///< first-order time constant of the clutch pressure actuators (0 = ideal)
    double hydraulic_dead_time_s;     ///< dead time between the commanded and the applied pressure
    double pressure_overshoot;        ///< fractional overshoot of a pressure step (0..0.5; needs a lag > 0)
    double kiss_offset_bar;           ///< actual kiss point minus the nominal one (every pressure clutch)
    double thermal_dmu_per_k;         ///< friction change per kelvin of lining temperature (lumped thermal model)
    double thermal_capacity_j_per_k;  ///< heat capacity of each clutch pack (used with thermal_dmu_per_k)
    double thermal_conductance_w_per_k; ///< heat loss of each pack to the oil at the reference temperature
    double drag_torque_nm;            ///< viscous drag torque of an open (free) clutch at >= 1 rad/s of slip
    double backlash_deg;              ///< gear backlash of every mesh, degrees of driver rotation (smoothed dead zone)
    double firing_amplitude_nm;       ///< engine torque pulsation at the firing order (2 per revolution)
    double intervention_delay_s;      ///< lag of the engine torque intervention (first-order)
    double damper_knee_rad;           ///< two-stage torsional damper: twist where the second stage starts
    double damper_stiffness_ratio;    ///< second-stage / first-stage stiffness (with damper_knee_rad > 0)
} dct_effects;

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

/// What to simulate. Fill with dct_run_options_default, then set fields.
typedef struct dct_run_options {
    const char *stage;            ///< friction stage name, NULL = first stage
    double life_km;               ///< NAN = use `stage`; else interpolated friction (docs/model.md)
    double rise_rate_bar_per_s;   ///< NAN = problem nominal
    double max_pressure_bar;      ///< NAN = problem nominal
    dct_fidelity fidelity;
    dct_friction_mode friction_mode;
    double regularisation_radps;  ///< slip scale of the tanh law
    double wall_time_limit_s;     ///< 0 = none
    bool record_trace;            ///< fill result->trace
    bool quad_error_control;      ///< include the energy ledger in error control (tests)
    dct_effects effects;          ///< all zero = the nominal plant
    const dct_replay *replay;     ///< borrowed, NULL = the problem's own controller and schedule
} dct_run_options;

dct_run_options dct_run_options_default(void);

/// Everything a run produces. Create with dct_sim_result_create, free with _destroy.
typedef struct dct_sim_result {
    dct_status status;
    char message[512];            ///< reason on failure
    dct_trace *trace;             ///< NULL unless record_trace
    dct_sim_event *events;
    size_t event_count, event_capacity;
    dct_slip_episode *episodes;   ///< on-coming break-away episodes after its first lock
    size_t episode_count, episode_capacity;
    size_t raw_lock_to_slip;      ///< on-coming lock->slip transitions after its first lock
    /* key instants, NAN when they did not happen */
    double t_command_s;           ///< shift command
    double t_fill_end_s;
    double t_inertia_start_s;
    double t_sync_s;              ///< first |w_rel| <= lock tolerance of the on-coming clutch
    double t_first_lock_s;        ///< first lock of the on-coming clutch
    double t_end_s;               ///< end of the run (t_sync + post_shift_time, or the limit)
    bool synchronised;
    double end_slip_radps;        ///< mean |w_rel| of the on-coming over the post-shift window
    double micro_slip_threshold_nm; ///< on-coming capacity mu_s*F(p_max)*arm at the end
    double friction_loss_j[8];    ///< per clutch, integral of tau*w_rel from t_command to t_end
    dct_energy energy;
    /* solver statistics */
    long steps, rhs_evals, jac_evals, root_events, reinits;
    double wall_time_s;
    double max_mesh_frequency_hz; ///< highest mesh-harmonic frequency reached
    /* effective inputs */
    double rise_rate_bar_per_s, max_pressure_bar;
    double mu_s, k_per_mps, mu_k, alpha_s_per_m; ///< friction parameters used (on-coming lining)
    dct_fidelity fidelity;
} dct_sim_result;

dct_sim_result *dct_sim_result_create(void);
void dct_sim_result_destroy(dct_sim_result *result);

/// Runs one simulation. The model is read only (threads may share it). Returns the
/// status also stored in result->status; on failure result->message says why.
dct_status dct_sim_run(const dct_model *model, const dct_run_options *options, dct_sim_result *result);

#ifdef __cplusplus
}
#endif

#endif
