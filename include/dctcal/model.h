// SPDX-License-Identifier: MIT
/// The compiled, immutable driveline model: a problem file resolved into indexed
/// bodies and elements with derived constants, and every setting a run reads (engine,
/// vehicle, torque sources, shift controller, solver, initial state). Algorithms never
/// modify it, so parallel runs share one model and own one simulation each (MuJoCo's
/// model/data split). It keeps no pointer into the problem: the problem may be freed
/// once the model is compiled.
#ifndef DCTCAL_MODEL_H
#define DCTCAL_MODEL_H

#include <stdbool.h>
#include <stddef.h>

#include "dctcal/effects.h"
#include "dctcal/friction.h"
#include "dctcal/mesh.h"
#include "dctcal/problem.h"
#include "dctcal/status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define DCT_NAME_MAX 64

/// Clutch modes (paper eq. 14; Modelica PartialFriction).
typedef enum dct_clutch_mode {
    DCT_CLUTCH_FREE = 0,      ///< no clamp force, no torque
    DCT_CLUTCH_SLIP_FWD = 1,  ///< w_rel > 0, tau = +mu*F*arm
    DCT_CLUTCH_SLIP_BWD = -1, ///< w_rel < 0, tau = -mu*F*arm
    DCT_CLUTCH_LOCKED = 2,    ///< w_rel held at 0, tau = constraint torque T_lock
} dct_clutch_mode;

/// Friction model: event-driven stick/slip (default) or a tanh-regularised law.
typedef enum dct_friction_mode {
    DCT_FRICTION_EVENTS,
    DCT_FRICTION_REGULARISED,
    DCT_FRICTION_MODE_COUNT
} dct_friction_mode;

typedef struct dct_model_body {
    char name[DCT_NAME_MAX];
    double inertia_kgm2; ///< including the vehicle's m*r^2 on the load body
    double mass_kg;      ///< bearing mass, 0 = none
    double bearing_stiffness_n_per_m;
    double bearing_damping_ns_per_m;
    double initial_speed_radps;
} dct_model_body;

typedef struct dct_model_shaft {
    char name[DCT_NAME_MAX];
    int a, b;
    double stiffness_nm_per_rad, damping_nms_per_rad;
} dct_model_shaft;

typedef struct dct_model_clutch {
    char name[DCT_NAME_MAX];
    int a, b; ///< slip w_rel = w_b - w_a; +tau on a, -tau on b
    dct_actuation_kind actuation;
    double arm_m;            ///< torque per newton of clamp force: R*z (eq. 9) or cgeo
    double sliding_radius_m; ///< R' of eq. (10-11): v = |w_rel| * R'
    double piston_area_m2;
    double kiss_point_bar;
    double max_line_pressure_bar;
    double max_normal_force_n;
    dct_signal_def force_signal;
    double lock_tolerance_radps;
    int friction; ///< index into model->frictions
} dct_model_clutch;

typedef struct dct_model_mesh {
    char name[DCT_NAME_MAX];
    int a, b;                      ///< driver, driven
    double radius_a_m, radius_b_m; ///< base-circle radii: lever arms along the line of action
    double teeth_a, teeth_b;
    dct_mesh_stiffness stiffness;
    double damping_ns_per_m; ///< c of eq. (24), from the mean stiffness and the torsional equivalent mass
    double backlash_half_m;  ///< half the normal backlash along the line of action, m (0 = none)
    dct_mesh_te te;          ///< static transmission error (eq. 28), Cartesian form
    double sin_phi, cos_phi; ///< line-of-action direction in the bearing x/y plane
} dct_model_mesh;

/// A torque source against ground, driven by a signal (benchmarks).
typedef struct dct_model_source {
    char name[DCT_NAME_MAX];
    int body;              ///< body index, resolved at compile time
    dct_signal_def signal; ///< N m
} dct_model_source;

/// Road load parameters of eq. (38) (the vehicle mass itself is in the wheel body's inertia).
typedef struct dct_model_vehicle {
    double mass_kg;
    double wheel_radius_m;
    double drag_coefficient;
    double frontal_area_m2;
    double air_density_kg_m3;
    double rolling_resistance_coefficient;
    double road_grade_rad;
    double cos_grade, sin_grade; ///< of road_grade_rad, computed once (the road load is in every evaluation)
    double gravity_m_s2;
    double speed_reading_gain; ///< the vehicle-speed reading over the true speed (recordings only)
} dct_model_vehicle;

/// The shift controller's parameters (section 2.6-2.7), from the problem's shift section.
typedef struct dct_model_shift {
    bool present;             ///< false: no shift, clutches by signal
    double throttle;          ///< driver throttle during the run, 0..1
    double upshift_speed_mps; ///< schedule speed at this throttle
    double holding_pressure_bar;
    double off_going_step_margin;
    double off_going_release_rate_bar_per_s;
    double fill_pressure_bar;
    double fill_time_s;
    double fill_pulse_time_s;
    double off_going_release_delay_s;
    bool off_going_step;
    dct_control_range rise_rate_bar_per_s;
    dct_control_range max_pressure_bar;
    double settle_time_s;
    double post_shift_time_s;
    double max_shift_time_s;
    double longest_run_s;      ///< dct_problem_longest_run_s
    dct_shift_control control; ///< coordinated or paper (docs/model.md "Shift control")
    double tie_up_margin;      ///< M_tie / input torque at the command
    dct_slip_control_def slip_control;
    double sync_band_radps; ///< synchronised: drive-sense slip in [0, band] ...
    double sync_dwell_s;    ///< ... for this long (docs/metrics.md)
} dct_model_shift;

/// A problem key's location, compiled for messages the simulator may give at run time
/// (the initial state blames a problem key): "<file>:<line>: key '...': value '...': expected "
/// up to the explanation, and what follows it.
typedef struct dct_model_key_note {
    char *before; ///< owned, never NULL in a compiled model
    char *after;
} dct_model_key_note;

typedef struct dct_model {
    int body_count, shaft_count, clutch_count, mesh_count, source_count, friction_count;
    dct_model_body *bodies;
    dct_model_shaft *shafts;
    dct_model_clutch *clutches;
    dct_model_mesh *meshes;
    dct_model_source *sources;
    dct_friction_def *frictions; ///< owned copies of the problem's friction models (names, stages)
    int engine_body;             ///< -1 without an engine
    int vehicle_body;            ///< -1 without a vehicle
    int off_going_clutch;        ///< -1 without a shift
    int on_coming_clutch;        ///< -1 without a shift
    double old_gear_ratio;       ///< engine speed / wheel speed through the off-going path (kinematic)
    double new_gear_ratio;       ///< through the on-coming path
    dct_engine_def engine;       ///< owned copy of the map (body name not kept: engine_body); zero without an engine
    dct_model_vehicle vehicle;   ///< zero without a vehicle
    dct_model_shift shift;
    dct_solver_def solver;
    dct_initial_def initial;
    dct_metrics_def metrics;
    dct_effects plant_effects;           ///< the problem's `effects` (docs/effects.md); all zero = the nominal plant
    dct_recording_def recording;         ///< the problem's `recording`: a lagging speed channel (recordings only)
    dct_model_key_note settle_time_note; ///< shift.settle_time_s (the start speed is not reachable)
    dct_model_key_note holding_pressure_note; ///< shift.holding_pressure_bar (the off-going clutch slips)
} dct_model;

/// Compiles a validated problem; the model copies what it needs (the problem may be freed
/// afterwards). On failure returns NULL and writes a message to `err` (may be NULL).
dct_model *dct_model_create(const dct_problem *problem, char *err, size_t err_size);
/// The same at another shift throttle in [0, 1] (a torque level of a calibration map): the
/// upshift speed follows the problem's schedule; fails like dct_model_create when the
/// vehicle cannot reach the upshift at that throttle.
dct_model *dct_model_create_at_throttle(const dct_problem *problem, double throttle, char *err, size_t err_size);
/// Engine torque at the shift command (the map at the shift throttle and the engine speed of
/// the upshift speed in the old gear), N m: the input torque the clutches hand over. NAN
/// without a shift, engine or vehicle.
double dct_model_shift_input_torque_nm(const dct_model *model, const dct_problem *problem);
/// Frees a model. Accepts NULL.
void dct_model_destroy(dct_model *model);

/// The effects a run simulates: the model's plant_effects with every non-zero field of `run`
/// (a run's --effect, a diagnosis candidate; NULL = none) in place of the model's
/// (dct_effects_overlay), checked by dct_effects_check. DCT_ERR_VALUE with a message in err
/// when the merged set fails the checks.
dct_status dct_model_run_effects(const dct_model *model, const dct_effects *run, dct_effects *out, char *err,
                                 size_t err_size);

/// Index of the clutch named `name`, or `fallback` when there is none.
int dct_model_clutch_by_name(const dct_model *model, const char *name, int fallback);

/// The body most meshes drive (the DCT's differential ring, the "output shaft" of a
/// recording); the vehicle body when no body is driven by two meshes.
int dct_model_output_body(const dct_model *model);
/// The transmission output shaft, the body a DCT's output-speed sensor reads: the driver of
/// the first mesh (in problem order) that drives the output body, the final-drive pinion's
/// shaft (differential speed x the final-drive ratio); the output body itself when no mesh
/// drives it. The measured format's `output_shaft_speed_rpm` is this body's speed.
int dct_model_output_shaft_body(const dct_model *model);

/// Writes to `out` the message of a key note with `what` as its explanation (the text
/// dct_problem_key_message would give for that key).
void dct_model_key_message(const dct_model_key_note *note, const char *what, char *out, size_t out_size);

#ifdef __cplusplus
}
#endif

#endif
