// SPDX-License-Identifier: MIT
/// Problem definition: the contents of a problem YAML file, as plain C structs.
///
/// The structs mirror the YAML one to one (libcyaml maps the file onto them; see
/// docs/problem-format.md for every key and its unit). `dct_problem_load` loads,
/// applies defaults and validates; after a successful load every field holds a
/// usable value, so the model compiler (model.h) can trust it.
///
/// A driveline is a set of rotational bodies joined by elements: spring-damper
/// shafts, friction clutches and gear meshes, plus torque sources (an engine with a
/// map, or a signal) and at most one vehicle load. The paper's DCT is one topology;
/// the CoupledClutches benchmark is another.
#ifndef DCTCAL_PROBLEM_H
#define DCTCAL_PROBLEM_H

#include <stdbool.h>
#include <stddef.h>

#include "dctcal/effects.h"
#include "dctcal/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/// A time signal, used for torque sources and clutch normal-force actuation.
typedef enum dct_signal_kind {
    DCT_SIGNAL_CONSTANT, ///< value = offset
    DCT_SIGNAL_SINE, ///< value = offset + amplitude*sin(2*pi*frequency_hz*(t-start_time_s) + phase_rad) for t >= start_time_s, else offset
    DCT_SIGNAL_STEP, ///< value = offset for t < start_time_s, offset + amplitude after
    DCT_SIGNAL_COUNT
} dct_signal_kind;

typedef struct dct_signal_def {
    dct_signal_kind kind;
    double amplitude;    ///< signal units
    double frequency_hz; ///< Hz, >= 0 (sine only)
    double phase_rad;    ///< rad (sine only)
    double offset;       ///< signal units
    double start_time_s; ///< s
} dct_signal_def;

/// A rotational inertia. With mass_kg > 0 a body also has bearing x/y degrees of
/// freedom in `full` fidelity (paper eq. 15-20, 29-37).
typedef struct dct_body_def {
    char *name;
    double inertia_kgm2;              ///< > 0
    double mass_kg;                   ///< >= 0; 0 = no bearing DOFs
    double bearing_stiffness_n_per_m; ///< > 0 when mass_kg > 0
    double bearing_damping_ns_per_m;  ///< >= 0
    double initial_speed_radps;       ///< used when initial.mode is explicit
} dct_body_def;

/// A torsional spring-damper between two bodies: torque k*(theta_from - theta_to) + c*(w_from - w_to)
/// acts negatively on `from` and positively on `to`.
typedef struct dct_shaft_def {
    char *name;
    char *from;
    char *to;
    double stiffness_nm_per_rad; ///< > 0
    double damping_nms_per_rad;  ///< >= 0
} dct_shaft_def;

/// Friction law of a clutch lining (paper eq. 10, 11), with one parameter set per life stage.
typedef enum dct_friction_law {
    DCT_FRICTION_LINEAR,      ///< mu = mu_s + k*v, v = |slip|*R' (eq. 11)
    DCT_FRICTION_EXPONENTIAL, ///< mu = mu_k + (mu_s - mu_k)*exp(-alpha*v) (eq. 10)
    DCT_FRICTION_CONSTANT,    ///< mu = mu_s at every slip speed
    DCT_FRICTION_LAW_COUNT
} dct_friction_law;

/// Largest |dmu/dv(0) of eq. (10) - k of eq. (11)| the loader accepts, 1/(m/s): both laws of
/// a stage share the gradient at zero slip, -alpha (mu_s - mu_k) = k (docs/mesh-and-friction.md).
#define DCT_FRICTION_GRADIENT_TOLERANCE 1e-9
/// The lowest asymptote mu_k of eq. (10) a problem may give. Below mu_min the law meets the floor
/// at a finite slip. -2 holds every law the diagnosis's friction factors reach on the default
/// problem (the steepest, final stage x 1.15 level x 40 fall, is -1.48; docs/problem-format.md).
#define DCT_FRICTION_MU_K_LOWEST (-2.0)

typedef struct dct_friction_stage_def {
    char *name;           ///< e.g. "early", "metaphase", "final"
    double life_start_km; ///< km, >= 0
    double life_end_km;   ///< km, > life_start_km
    double mu_s;          ///< static coefficient, (0, 1]
    double k_per_mps;     ///< linear law gradient, 1/(m/s) (derived from alpha when absent)
    double mu_k;          ///< exponential law asymptote, [DCT_FRICTION_MU_K_LOWEST, mu_s]
    double alpha_s_per_m; ///< exponential law decay, s/m, >= 0 (derived from k when absent)
} dct_friction_stage_def;

typedef struct dct_friction_def {
    char *name;
    dct_friction_law law;
    double peak;   ///< break-away torque / sliding torque at zero slip, >= 1 (1 = none)
    double mu_min; ///< floor on mu so a steep negative gradient never gives mu <= 0
    dct_friction_stage_def *stages;
    unsigned stage_count; ///< >= 1
} dct_friction_def;

/// How a clutch is pressed together.
typedef enum dct_actuation_kind {
    DCT_ACTUATION_PRESSURE, ///< F = max(0, p - p_kiss) * piston area; p from the shift controller channel
    DCT_ACTUATION_FORCE,    ///< F = max_normal_force_n * signal(t) (clamped at 0)
    DCT_ACTUATION_COUNT
} dct_actuation_kind;

/// A friction clutch between body `from` (side a, e.g. the drum) and `to` (side b, the hub).
/// Slip w_rel = w_to - w_from; the clutch torque tau acts +tau on `from` and -tau on `to`.
typedef struct dct_clutch_def {
    char *name;
    char *from;
    char *to;
    char *friction; ///< name of a dct_friction_def
    dct_actuation_kind actuation;
    /* geometry (pressure actuation; eq. 9) */
    double lining_outer_radius_m; ///< R_o > R_i
    double lining_inner_radius_m; ///< R_i > 0
    unsigned friction_faces;      ///< z >= 1
    double piston_outer_radius_m; ///< r_po > r_pi
    double piston_inner_radius_m; ///< r_pi >= 0
    double kiss_point_bar;        ///< pressure that balances the return spring, >= 0
    double max_line_pressure_bar; ///< highest pressure the hydraulics can give
    /* force actuation (benchmarks) */
    double torque_arm_m;         ///< effective radius*faces (cgeo), > 0; computed for pressure actuation
    double max_normal_force_n;   ///< N
    dct_signal_def force_signal; ///< normalised force signal
    double lock_tolerance_radps; ///< delta-omega of eq. (14), > 0
} dct_clutch_def;

/// Time-varying mesh stiffness and transmission error of a gear pair (eq. 21-28).
typedef struct dct_mesh_def {
    char *name;
    char *driver;                         ///< pinion body
    char *driven;                         ///< wheel body
    unsigned driver_teeth;                ///< z1 >= 5
    unsigned driven_teeth;                ///< z2 >= 5
    double normal_module_mm;              ///< > 0
    double pressure_angle_deg;            ///< (10, 30)
    double contact_ratio;                 ///< 1 < eps < 2; 0 in the file = computed from the involute geometry
    double single_pair_stiffness_n_per_m; ///< > 0
    double double_pair_stiffness_n_per_m; ///< >= single
    double damping_ratio;                 ///< zeta_g, [0, 1)
    double line_of_action_angle_deg;      ///< phi of eq. (22-26): direction of the mesh force in the x/y plane
    double backlash_um;     ///< normal backlash j_n along the line of action, um, [0, 200 m_n] (default 0)
    unsigned harmonics;     ///< Fourier terms of eq. (27), 1..15 (default 7)
    double *te_amplitude_m; ///< static transmission error harmonics, m (eq. 28), at most `harmonics`
    unsigned te_amplitude_count;
    double *te_phase_rad; ///< phase of each TE harmonic, rad; same count as te_amplitude_m
    unsigned te_phase_count;
} dct_mesh_def;

/// One row of the engine map: full torque curve at a throttle.
typedef struct dct_engine_map_row {
    double throttle;   ///< 0..1, rows strictly increasing
    double *torque_nm; ///< one value per speed axis point
    unsigned torque_count;
} dct_engine_map_row;

/// Engine torque intervention during the inertia phase (section 2.7): a PID on the
/// engine speed error against a reference falling linearly to the target-gear speed
/// over sync_time_s; its output is clamped to [-max_reduction_nm, 0].
typedef struct dct_intervention_def {
    bool enabled;
    double kp_nm_per_radps;  ///< >= 0
    double ki_nm_per_rad;    ///< >= 0
    double kd_nms2_per_rad;  ///< >= 0, derivative on measured engine speed
    double max_reduction_nm; ///< >= 0
    double sync_time_s;      ///< planned inertia-phase duration, > 0
} dct_intervention_def;

/// Open-loop engine torque reduction of a vehicle's own TCU (docs/problem-format.md): from
/// delay_s after the shift command the requested torque is the map torque times (1 - fraction),
/// until the controller's synchronisation; then it returns linearly over restore_time_s. The
/// request goes through the engine's torque lag. Exclusive with the intervention PID.
typedef struct dct_torque_reduction_def {
    bool enabled;
    double fraction;       ///< [0, 1): share of the map torque taken off
    double delay_s;        ///< >= 0, after the shift command
    double restore_time_s; ///< >= 0, ramp back after the synchronisation (0 = a step)
} dct_torque_reduction_def;

/// Engine: map T_e(throttle, speed) (eq. 1), first-order torque response, and the
/// torque intervention PID of section 2.7.
typedef struct dct_engine_def {
    char *body;
    double *speed_axis_rpm; ///< strictly increasing, >= 2 points
    unsigned speed_axis_count;
    dct_engine_map_row *map; ///< >= 2 rows
    unsigned map_count;
    double torque_time_constant_s; ///< > 0
    /// The engine's torque over what its controller reports (a replay drives the plant with a
    /// recording's engine_torque_Nm times this; synth records the plant's torque over it). Default 1.
    double reported_torque_factor;
    dct_intervention_def intervention;
    dct_torque_reduction_def torque_reduction;
} dct_engine_def;

/// A torque source driven by a signal, acting on a body against ground.
typedef struct dct_torque_source_def {
    char *name;
    char *body;
    dct_signal_def signal; ///< N m
} dct_torque_source_def;

/// Vehicle road load (eq. 38). The translational mass is added to the body as
/// mass_kg * r_w^2, so the F_j term of eq. (38) is not applied as a force.
typedef struct dct_vehicle_def {
    char *body;                            ///< the wheel body
    double mass_kg;                        ///< > 0
    double wheel_radius_m;                 ///< > 0
    double drag_coefficient;               ///< >= 0
    double frontal_area_m2;                ///< >= 0
    double air_density_kg_m3;              ///< >= 0
    double rolling_resistance_coefficient; ///< >= 0
    double road_grade_rad;                 ///< |grade| < 0.5
    double gravity_m_s2;                   ///< default 9.81
    /// The vehicle-speed reading over the true speed (a rolling-radius error; a replay starts at
    /// the recorded speed over it, synth records the speed times it). Default 1.
    double speed_reading_gain;
} dct_vehicle_def;

/// Controllable range and the paper's three levels of one calibration variable.
typedef struct dct_control_range {
    double min;
    double max;
    double nominal;       ///< used when the user gives none
    double levels[3];     ///< slow/medium/fast or low/medium/high
    unsigned level_count; ///< 3
} dct_control_range;

/// The upshift: schedule, which clutches swap, and the pressure profiles (Fig. 12).
/// Shift control mode (docs/model.md "Shift control"): the coordinated handover with the
/// micro-slip end state (default), or the paper's open-loop release (section 2.7, Fig. 12).
typedef enum dct_shift_control {
    DCT_SHIFT_CONTROL_COORDINATED = 0,
    DCT_SHIFT_CONTROL_PAPER = 1,
    DCT_SHIFT_CONTROL_COUNT
} dct_shift_control;

/// The slip loops of the coordinated mode (docs/model.md "Coordinated handover").
typedef struct dct_slip_control_def {
    double crossover_radps; ///< loop crossover w_c; gains K_p = J_in w_c / b, T_i = 4 / w_c
    double accel_filter_s;  ///< time constant of the filtered hub-speed derivative
    double target_rpm;      ///< micro-slip target s*
    double band_rpm;        ///< micro-slip band [0, band]; also the engagement fallback
    double approach_time_s; ///< time constant of the slip reference towards s*
} dct_slip_control_def;

typedef struct dct_shift_def {
    char *from_gear;           ///< label, e.g. "1"
    char *to_gear;             ///< e.g. "2"
    char *off_going_clutch;    ///< clutch name
    char *on_coming_clutch;    ///< clutch name
    double *schedule_throttle; ///< upshift schedule: throttle axis (0..1, increasing)
    unsigned schedule_throttle_count;
    double *schedule_speed_kmh; ///< upshift vehicle speed at each throttle, increasing
    unsigned schedule_speed_count;
    double throttle;              ///< driver throttle during the run, 0..1
    double holding_pressure_bar;  ///< off-going pressure before the shift
    double off_going_step_margin; ///< off-going steps to margin * (pressure that just holds the pre-shift torque)
    double off_going_release_rate_bar_per_s; ///< > 0
    double fill_pressure_bar;                ///< on-coming fill pulse (commanded)
    double fill_time_s;                      ///< > 0; no clamp force until the chamber is filled
    double fill_pulse_time_s;         ///< (0, fill_time_s]: fill pressure commanded this long, then the kiss point
    double off_going_release_delay_s; ///< >= 0: the off-going release starts this long after the command
    bool off_going_step;              ///< true: steps down to the margin pressure at the command; false: releases
                                      ///< from the holding pressure
    dct_control_range rise_rate_bar_per_s;
    dct_control_range max_pressure_bar;
    double settle_time_s;      ///< pre-shift time simulated before the shift command
    double post_shift_time_s;  ///< time simulated after synchronisation
    double max_shift_time_s;   ///< give up (not synchronised) after this
    dct_shift_control control; ///< coordinated (default) or paper
    double tie_up_margin;      ///< off-going capacity margin M_tie / input torque at the command, [0, 1]
    dct_slip_control_def slip_control;
    double sync_band_rpm; ///< synchronised: drive-sense slip in [0, band] (docs/metrics.md), default 50
    double sync_dwell_s;  ///< ... without a break for this long, default 0.2
} dct_shift_def;

typedef enum dct_initial_mode {
    DCT_INITIAL_EXPLICIT,      ///< speeds from bodies[].initial_speed_radps, clutch modes from slip
    DCT_INITIAL_FROM_SCHEDULE, ///< vehicle speed chosen so the shift command falls at settle_time_s; springs preloaded
    DCT_INITIAL_MODE_COUNT
} dct_initial_mode;

typedef struct dct_initial_def {
    dct_initial_mode mode;
    double vehicle_speed_kmh; ///< explicit override for from_schedule; 0 = derive
} dct_initial_def;

typedef enum dct_integrator {
    DCT_INTEGRATOR_ADAMS, ///< CVODES Adams-Moulton, fixed-point iteration
    DCT_INTEGRATOR_BDF,   ///< CVODES BDF, Newton with the dense LU
    DCT_INTEGRATOR_ERK,   ///< ARKODE ERKStep, the pair of dct_solver_def.erk_method
    DCT_INTEGRATOR_COUNT
} dct_integrator;

/// ARKODE's embedded explicit Runge-Kutta pairs offered for `erk` (stages, embedding, order).
typedef enum dct_erk_method {
    DCT_ERK_CASH_KARP_6_4_5,
    DCT_ERK_DORMAND_PRINCE_7_4_5,
    DCT_ERK_FEHLBERG_6_4_5,
    DCT_ERK_BOGACKI_SHAMPINE_4_2_3,
    DCT_ERK_ZONNEVELD_5_3_4,
    DCT_ERK_ARK436L2SA_6_3_4,
    DCT_ERK_VERNER_8_5_6,
    DCT_ERK_FEHLBERG_13_7_8,
    DCT_ERK_METHOD_COUNT
} dct_erk_method;

typedef struct dct_solver_def {
    dct_integrator integrator_full; ///< integrator at full fidelity
    dct_integrator integrator_fast; ///< integrator at fast fidelity
    double rtol;                    ///< (0, 1e-2]
    double atol_angle_rad;          ///< > 0
    double atol_speed_radps;        ///< > 0
    double atol_displacement_m;     ///< bearing displacement, > 0
    double output_interval_s;       ///< trace sample interval, > 0
    double end_time_s;              ///< used when the problem has no shift
    long max_steps;                 ///< per call, > 0
    unsigned max_order;             ///< highest method order; 0 = CVODE's default (12 Adams, 5 BDF); not ERK
    double full_tolerance_factor;   ///< full fidelity: rtol and every atol times this, [0.01, 100] (default 1)
    dct_erk_method erk_method;      ///< the pair `erk` integrates with (default Cash-Karp)
    double lock_stabilisation_s;    ///< time constant pulling a locked clutch's residual slip to 0
    double damping_scale; ///< multiplies every shaft, mesh and bearing damping coefficient, [0.1, 10] (default 1)
} dct_solver_def;

/// Metric settings (docs/metrics.md).
typedef struct dct_metrics_def {
    double stick_slip_hysteresis_radps; ///< a break-away counts only if its slip episode reaches this
    double sensor_sample_hz;            ///< recorder sample rate for the sensor view, > 0
    double sensor_cutoff_hz;            ///< recorder anti-alias low-pass, (0, sample/2)
    double engagements_per_km;          ///< on-coming engagements per km, for life in engagements
    double self_excitation_highpass_hz; ///< high-pass corner of self_excitation_rpm, default 25
    double self_excitation_window_s;    ///< its window before t_sync, default 0.1
    double shuffle_band_hz[2];          ///< band-pass corners of shuffle_rpm, default [1.5, 12]
    unsigned shuffle_band_count;        ///< 2
    double shuffle_window_s;            ///< its window after t_sync, default 0.5
    double mesh_average_window_s;       ///< centred moving average of mesh_dynamic_factor, default 0.05
} dct_metrics_def;

/// Most bodies and most meshes of a problem (the simulator's fixed state arrays).
#define DCT_PROBLEM_MAX_BODIES 64
#define DCT_PROBLEM_MAX_MESHES 64
/// Most clutches of a problem.
#define DCT_PROBLEM_MAX_CLUTCHES 8
/// Most rows of a trace: the simulated time over solver.output_interval_s is checked
/// against it at load (docs/problem-format.md, solver), so a run's memory is bounded.
#define DCT_PROBLEM_MAX_TRACE_ROWS 1000000

/// Most points of calibration.life_points_km.
#define DCT_CALIBRATION_MAX_LIFE_POINTS 64
/// Buffer sizes of calibration.method and calibration.table_prefix, terminating NUL included.
#define DCT_CALIBRATION_METHOD_MAX 64
#define DCT_CALIBRATION_PREFIX_MAX 32
/// Most levels of calibration.torque_levels.
#define DCT_CALIBRATION_MAX_TORQUE_LEVELS 16
/// Buffer size of calibration.label_map (a path), terminating NUL included.
#define DCT_CALIBRATION_PATH_MAX 1024

/// Simulation fidelity of the calibration runs. Mirrors dct_fidelity of sim.h without
/// including it (problem.h stays free of the simulator); the caller maps one onto the other.
typedef enum dct_calibration_fidelity {
    DCT_CALIB_FIDELITY_FAST, ///< "fast": no bearing DOFs
    DCT_CALIB_FIDELITY_FULL, ///< "full": every DOF of the model
    DCT_CALIB_FIDELITY_COUNT
} dct_calibration_fidelity;

/// Weights of the four normalised metrics in the calibration cost; dimensionless,
/// each >= 0 and not all zero.
typedef struct dct_calibration_weights {
    double hub_speed_std;   ///< default 0.4
    double stick_slip;      ///< default 0.2
    double friction_loss;   ///< default 0.2
    double shift_time;      ///< default 0.2
    double self_excitation; ///< default 0 (not in the paper's cost)
    double shuffle;         ///< default 0 (not in the paper's cost)
} dct_calibration_weights;

/// Reference values that normalise each metric (metric / reference); each > 0.
typedef struct dct_calibration_reference {
    double hub_speed_std_rpm;   ///< rpm, default 150
    double stick_slip_count;    ///< episodes, default 5
    double friction_loss_J;     ///< J, default 3000
    double shift_time_s;        ///< s, default 0.4
    double self_excitation_rpm; ///< rpm, default 25
    double shuffle_rpm;         ///< rpm, default 50
} dct_calibration_reference;

/// Limits a feasible calibration must meet (g <= 0 in the search); each > 0.
typedef struct dct_calibration_limits {
    double max_friction_loss_J; ///< J, default 6000
    double max_shift_time_s;    ///< s, <= shift.max_shift_time_s; default 0.8 (or shift.max_shift_time_s if smaller)
} dct_calibration_limits;

/// One input-torque level of the calibration maps: the engine torque at the shift command
/// (the throttle that gives it is found from the engine map and the upshift schedule), with
/// its own cost references and limits (each key defaults to the calibration section's).
typedef struct dct_calibration_level {
    double input_torque_Nm; ///< N m, > 0, strictly increasing over the levels
    dct_calibration_reference reference;
    dct_calibration_limits limits;
} dct_calibration_level;

/// The calibration run: cost, limits, search settings and table output (docs/problem-format.md).
/// Optional in the file; every key has a default, so the struct is always usable.
typedef struct dct_calibration_def {
    bool present; ///< not from the file: true when the file has a calibration section
    dct_calibration_weights weights;
    dct_calibration_reference reference;
    dct_calibration_limits limits;
    unsigned dense_grid[2];    ///< points of the dense grid along rise rate, max pressure; each 2..201, default 25, 25
    unsigned dense_grid_count; ///< 2
    double life_points_km[DCT_CALIBRATION_MAX_LIFE_POINTS]; ///< km; strictly increasing, first 0, last >= 300000
    unsigned life_point_count; ///< 7..DCT_CALIBRATION_MAX_LIFE_POINTS; default 13 (0, 25000, ..., 300000)
    char method
        [DCT_CALIBRATION_METHOD_MAX]; ///< "grid", "ipopt", "nlopt" or "nlopt:<NAME>" (NAME checked by search); default "nlopt"
    dct_calibration_fidelity fidelity;             ///< default DCT_CALIB_FIDELITY_FAST
    unsigned max_evaluations;                      ///< evaluation budget per life point, 4..100000; default 60
    double time_limit_s;                           ///< wall-time limit per life point, s, > 0; default 900
    unsigned long seed;                            ///< random seed of the search; default 20201
    double stick_slip_soft_scale_radps;            ///< rad/s, > 0: slip scale of the smooth stick-slip count; default
                                                   ///< metrics.stick_slip_hysteresis_radps, or 1.0 if that is 0
    double failure_penalty;                        ///< cost of a failed evaluation, > 0; default 100
    char table_prefix[DCT_CALIBRATION_PREFIX_MAX]; ///< [A-Za-z][A-Za-z0-9_]*, 1..31 chars; default "DCT"
    dct_calibration_level torque_levels[DCT_CALIBRATION_MAX_TORQUE_LEVELS]; ///< the maps' torque axis
    unsigned torque_level_count;  ///< 0..16; 0 (default) = one level, the shift's own throttle
    double torque_reserve_factor; ///< clutch capacity at the maximum pressure / input torque, >= 1; default 1.2
    double smoothing_weight;      ///< penalty weight on the change between life neighbours, >= 0; default 0.02
    bool warm_start;              ///< searches start from their neighbours' optima (dct_calib_graph); default false
    bool noise_stop;              ///< a polish ends when its gains fall below cost_noise_rel; default false
    double cost_noise_rel;        ///< relative cost noise, [0, 0.1]; NAN (default): the fidelity's own
    char label_map[DCT_CALIBRATION_PATH_MAX]; ///< label-map file, relative to the problem file; "" = default names
} dct_calibration_def;

/// Room for the effect library's rows in dct_problem_effect_values (the loader asserts it).
#define DCT_PROBLEM_MAX_EFFECTS 16

/// The `effects` section as written (the loader's; read dct_problem.effects): row i holds the
/// parameters of dct_effect_at(i) in its order, 0 for an effect not given.
typedef struct dct_problem_effect_values {
    double value[DCT_PROBLEM_MAX_EFFECTS][DCT_EFFECT_MAX_PARAMS];
} dct_problem_effect_values;

/// A recorded speed channel of the measured-shift format (docs/measured-format.md), in the
/// diagnosis's channel order after DCT_RECORDING_NONE.
typedef enum dct_recording_channel {
    DCT_RECORDING_NONE,
    DCT_RECORDING_ENGINE_SPEED,
    DCT_RECORDING_DRUM_SPEED,
    DCT_RECORDING_ODD_HUB_SPEED,
    DCT_RECORDING_EVEN_HUB_SPEED,
    DCT_RECORDING_OUTPUT_SHAFT_SPEED,
    DCT_RECORDING_VEHICLE_SPEED,
    DCT_RECORDING_CHANNEL_COUNT
} dct_recording_channel;

/// The vehicle's recorder (docs/problem-format.md, `recording`): one channel that lags the others.
/// Acts on recordings only (a replay compares that channel of the simulation delayed by it;
/// synth records it delayed).
typedef struct dct_recording_def {
    dct_recording_channel delay_channel; ///< default none
    double delay_s;                      ///< [0, 0.1] s, default 0
} dct_recording_def;

/// The whole problem file.
typedef struct dct_problem {
    char *name;
    char *description;
    dct_body_def *bodies;
    unsigned body_count;
    dct_shaft_def *shafts;
    unsigned shaft_count;
    dct_friction_def *frictions;
    unsigned friction_count;
    dct_clutch_def *clutches;
    unsigned clutch_count;
    dct_mesh_def *meshes;
    unsigned mesh_count;
    dct_engine_def *engine; ///< optional (NULL)
    dct_torque_source_def *torque_sources;
    unsigned torque_source_count;
    dct_vehicle_def *vehicle; ///< optional (NULL)
    dct_shift_def *shift;     ///< optional (NULL): no shift control, clutches by signal
    dct_initial_def initial;
    dct_solver_def solver;
    dct_metrics_def metrics;
    dct_calibration_def calibration; ///< optional section; defaults when absent (calibration.present false)
    dct_recording_def recording;     ///< optional section; none when absent
    /// The plant's unmodelled effects (docs/effects.md, `effects` section); all zero = none.
    /// The model carries them into every run (dct_model.plant_effects).
    dct_effects effects;
    dct_problem_effect_values effects_given; ///< the section as libcyaml mapped it (compiled into `effects`)
    /* not from the file: */
    char *source_path; ///< path the problem was loaded from
    /// The bytes the loader read (owned): what the provenance and the store key are made from,
    /// never a second read of source_path (a pipe reads empty twice, a file may change meanwhile).
    unsigned char *source_bytes;
    size_t source_length;
    struct dct_problem_keys *keys; ///< line and text of every key, for dct_problem_key_message
} dct_problem;

/// Error report of a failed load: one line naming file, key, line, value and expectation.
typedef struct dct_problem_error {
    char message[1024];
} dct_problem_error;

/// Loads, applies defaults and validates a problem file. On success *out owns a
/// problem to free with dct_problem_free. On failure *out is NULL, err->message
/// says what is wrong ("FILE:LINE: key 'a.b': value 'x': expected ..."), and the
/// status is DCT_ERR_IO, DCT_ERR_PARSE, DCT_ERR_VALUE or DCT_ERR_REFERENCE.
dct_status dct_problem_load(const char *path, dct_problem **out, dct_problem_error *err);

/// Writes "FILE:LINE: key 'PATH': value 'V': expected WHAT" into out, for a fault in a
/// loaded problem that only the model or the simulator can see (e.g. a throttle at which
/// the car cannot reach the upshift speed). LINE and V come from the file; a key that is
/// not in the file gets the line of its closest enclosing key and `shown` (may be NULL)
/// as its value. WHAT is printf-formatted from fmt.
#if defined(__GNUC__)
__attribute__((format(printf, 6, 7)))
#endif
void dct_problem_key_message(const dct_problem *problem, const char *path, const char *shown, char *out,
                             size_t out_size, const char *fmt, ...);

/// True when `stage` names a life stage of the friction of every clutch (of some
/// friction when there is no clutch): the test for a --stage on the command line.
bool dct_problem_has_stage(const dct_problem *problem, const char *stage);
/// The longest simulated time of a run of a problem with a shift: 4 x settle_time_s (the
/// latest shift command), max_shift_time_s (the latest synchronisation) and post_shift_time_s
/// (the window after it, always simulated whole). The loader bounds the trace rows by it.
double dct_problem_longest_run_s(const dct_problem *problem);

/// The vehicle speed of the upshift, km/h: shift.schedule_speed_kmh interpolated at
/// shift.throttle (clamped to the schedule's ends). NAN without a shift.
double dct_problem_upshift_speed_kmh(const dct_problem *problem);

/// Frees a problem from dct_problem_load. Accepts NULL.
void dct_problem_free(dct_problem *problem);

/// Index of the body/clutch/friction named `name`, or -1.
int dct_problem_body_index(const dct_problem *problem, const char *name);
int dct_problem_clutch_index(const dct_problem *problem, const char *name);
int dct_problem_friction_index(const dct_problem *problem, const char *name);

#ifdef __cplusplus
}
#endif

#endif
