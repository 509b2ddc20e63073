// SPDX-License-Identifier: MIT
// Problem-file loader (problem.h, docs/problem-format.md).
//
// Three passes over one in-memory copy of the file:
//  1. a libyaml event pre-pass that walks the libcyaml schema alongside the events.
//     It reports syntax and encoding errors with libyaml's line and column, rejects
//     unknown, duplicated and missing keys with their full path, and parses every
//     number strictly (libcyaml 1.3.1 takes "1.0abc" as 1, "010" as 8, "1e3" as an
//     unsigned 1, "nan" and "inf" as numbers, and any word but a few as `true`).
//     It records every key path with its line and text, so the later passes can say
//     where a value came from and whether an optional key was given at all.
//  2. cyaml_load_data with the schema: maps the YAML onto the dct_* structs. Its
//     remaining errors (enum strings, string lengths, sequence counts) arrive through
//     the log function and are turned into the same one-line format.
//  3. defaults for absent optional keys, then validation of ranges and references.
#include "dctcal/problem.h"

#include <assert.h>
#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cyaml/cyaml.h>
#include <yaml.h>

#include "base/decimal.h"
#include "dctcal/mesh.h"
#include "dctcal/signal.h"

#if defined(__GNUC__)
#define DCT_PRINTF(fmt_index, first_arg) __attribute__((format(printf, fmt_index, first_arg)))
#else
#define DCT_PRINTF(fmt_index, first_arg)
#endif

enum {
    /// Real problem files are a few kB; the caps keep hostile input from taking the machine.
    PROBLEM_MAX_FILE_BYTES = 32 * 1024 * 1024,
    PROBLEM_MAX_NODES = 100000,
    PROBLEM_MAX_CLUTCHES = DCT_PROBLEM_MAX_CLUTCHES,
    PROBLEM_MAX_BODIES = DCT_PROBLEM_MAX_BODIES,
    PROBLEM_MAX_MESHES = DCT_PROBLEM_MAX_MESHES,
    PROBLEM_MAX_ELEMENTS = 1024, ///< per sequence of shafts, frictions, map rows, ...
    PROBLEM_MAX_HARMONICS = 15,
    NAME_MAX_BYTES = 63,
    LABEL_MAX_BYTES = 15,
    MESH_MAX_TEETH = 1000,
    TEXT_MAX_BYTES = 4096,
    PATH_CAP = 256,
    SHOWN_SOURCE_BYTES = 48,           ///< how much of a value a message quotes
    SHOWN_CAP = 4 * SHOWN_SOURCE_BYTES + 8, ///< room for \xHH escapes
    PP_MAX_DEPTH = 16,
    LOG_LINES = 24,
    LOG_LINE_CAP = 256,
    CALIBRATION_MIN_LIFE_POINTS = 7,
    CALIBRATION_MIN_GRID = 2,
    CALIBRATION_MAX_GRID = 201,
    CALIBRATION_MIN_EVALUATIONS = 4,
    CALIBRATION_MAX_EVALUATIONS = 100000,
};

/// Largest magnitude of any number in a problem file. No physical quantity of a driveline
/// comes near it, and products of a few such numbers stay far from overflow.
static const double PROBLEM_MAX_MAGNITUDE = 1e12;
/// Bounds that keep a run's time finite: every period and time constant is resolved
/// by the integrator, so tiny ones make it take steps without end.
static const double SIGNAL_MAX_FREQUENCY_HZ = 1e4;
static const double PROBLEM_MAX_DURATION_S = 10.0; ///< settle, fill, shift, post-shift times, sync time
static const double PROBLEM_MAX_END_TIME_S = 100.0;
static const double MAX_VEHICLE_SPEED_KMH = 500.0; ///< plausibility bound of every vehicle speed
static const long SOLVER_MAX_STEPS = 10000000;
static const double CALIBRATION_MAX_TIME_LIMIT_S = 604800.0; ///< a week per life point
static const double CALIBRATION_MIN_TIME_LIMIT_S = 0.01;     ///< the search needs >= 1e-3 s
static const double CALIBRATION_MAX_WEIGHT = 1e6;            ///< cost weights
static const double CALIBRATION_MIN_REFERENCE = 1e-3;        ///< cost references and limits
static const double CALIBRATION_MAX_PENALTY = 1e9;           ///< cost of a failed simulation
static const double CALIBRATION_MAX_LIFE_KM = 1e7;           ///< the life axis

/* ------------------------------------------------------------------------------ */
/* Schema                                                                          */
/* ------------------------------------------------------------------------------ */

static const cyaml_strval_t signal_kind_strings[] = {
    {"constant", DCT_SIGNAL_CONSTANT},
    {"sine", DCT_SIGNAL_SINE},
    {"step", DCT_SIGNAL_STEP},
};
static const cyaml_strval_t friction_law_strings[] = {
    {"linear", DCT_FRICTION_LINEAR},
    {"exponential", DCT_FRICTION_EXPONENTIAL},
    {"constant", DCT_FRICTION_CONSTANT},
};
static const cyaml_strval_t actuation_strings[] = {
    {"pressure", DCT_ACTUATION_PRESSURE},
    {"force", DCT_ACTUATION_FORCE},
};
static const cyaml_strval_t initial_mode_strings[] = {
    {"explicit", DCT_INITIAL_EXPLICIT},
    {"from_schedule", DCT_INITIAL_FROM_SCHEDULE},
};
static const cyaml_strval_t integrator_strings[] = {
    {"adams", DCT_INTEGRATOR_ADAMS},
    {"bdf", DCT_INTEGRATOR_BDF},
};
static const cyaml_strval_t calibration_fidelity_strings[] = {
    {"fast", DCT_CALIB_FIDELITY_FAST},
    {"full", DCT_CALIB_FIDELITY_FULL},
};

#define REQ CYAML_FLAG_DEFAULT
#define OPT CYAML_FLAG_OPTIONAL
#define SEQ_REQ CYAML_FLAG_POINTER
#define SEQ_OPT (CYAML_FLAG_POINTER | CYAML_FLAG_OPTIONAL)
#define NAME_FIELD(key, flags, type, member) \
    CYAML_FIELD_STRING_PTR(key, flags, type, member, 1, NAME_MAX_BYTES)
#define ENUM_FIELD(key, flags, type, member, strings) \
    CYAML_FIELD_ENUM(key, (flags) | CYAML_FLAG_STRICT, type, member, strings, CYAML_ARRAY_LEN(strings))

static const cyaml_schema_value_t double_entry = {CYAML_VALUE_FLOAT(CYAML_FLAG_DEFAULT, double)};
static const cyaml_schema_value_t uint_entry = {CYAML_VALUE_UINT(CYAML_FLAG_DEFAULT, unsigned)};

static const cyaml_schema_field_t signal_fields[] = {
    ENUM_FIELD("kind", REQ, dct_signal_def, kind, signal_kind_strings),
    CYAML_FIELD_FLOAT("amplitude", OPT, dct_signal_def, amplitude),
    CYAML_FIELD_FLOAT("frequency_hz", OPT, dct_signal_def, frequency_hz),
    CYAML_FIELD_FLOAT("phase_rad", OPT, dct_signal_def, phase_rad),
    CYAML_FIELD_FLOAT("offset", OPT, dct_signal_def, offset),
    CYAML_FIELD_FLOAT("start_time_s", OPT, dct_signal_def, start_time_s),
    CYAML_FIELD_END,
};

static const cyaml_schema_field_t body_fields[] = {
    NAME_FIELD("name", REQ, dct_body_def, name),
    CYAML_FIELD_FLOAT("inertia_kgm2", REQ, dct_body_def, inertia_kgm2),
    CYAML_FIELD_FLOAT("mass_kg", OPT, dct_body_def, mass_kg),
    CYAML_FIELD_FLOAT("bearing_stiffness_n_per_m", OPT, dct_body_def, bearing_stiffness_n_per_m),
    CYAML_FIELD_FLOAT("bearing_damping_ns_per_m", OPT, dct_body_def, bearing_damping_ns_per_m),
    CYAML_FIELD_FLOAT("initial_speed_radps", OPT, dct_body_def, initial_speed_radps),
    CYAML_FIELD_END,
};
static const cyaml_schema_value_t body_entry = {
    CYAML_VALUE_MAPPING(CYAML_FLAG_DEFAULT, dct_body_def, body_fields)};

static const cyaml_schema_field_t shaft_fields[] = {
    NAME_FIELD("name", REQ, dct_shaft_def, name),
    NAME_FIELD("from", REQ, dct_shaft_def, from),
    NAME_FIELD("to", REQ, dct_shaft_def, to),
    CYAML_FIELD_FLOAT("stiffness_nm_per_rad", REQ, dct_shaft_def, stiffness_nm_per_rad),
    CYAML_FIELD_FLOAT("damping_nms_per_rad", OPT, dct_shaft_def, damping_nms_per_rad),
    CYAML_FIELD_END,
};
static const cyaml_schema_value_t shaft_entry = {
    CYAML_VALUE_MAPPING(CYAML_FLAG_DEFAULT, dct_shaft_def, shaft_fields)};

static const cyaml_schema_field_t stage_fields[] = {
    NAME_FIELD("name", REQ, dct_friction_stage_def, name),
    CYAML_FIELD_FLOAT("life_start_km", REQ, dct_friction_stage_def, life_start_km),
    CYAML_FIELD_FLOAT("life_end_km", REQ, dct_friction_stage_def, life_end_km),
    CYAML_FIELD_FLOAT("mu_s", REQ, dct_friction_stage_def, mu_s),
    CYAML_FIELD_FLOAT("k_per_mps", OPT, dct_friction_stage_def, k_per_mps),
    CYAML_FIELD_FLOAT("mu_k", OPT, dct_friction_stage_def, mu_k),
    CYAML_FIELD_FLOAT("alpha_s_per_m", OPT, dct_friction_stage_def, alpha_s_per_m),
    CYAML_FIELD_END,
};
static const cyaml_schema_value_t stage_entry = {
    CYAML_VALUE_MAPPING(CYAML_FLAG_DEFAULT, dct_friction_stage_def, stage_fields)};

static const cyaml_schema_field_t friction_fields[] = {
    NAME_FIELD("name", REQ, dct_friction_def, name),
    ENUM_FIELD("law", REQ, dct_friction_def, law, friction_law_strings),
    CYAML_FIELD_FLOAT("peak", OPT, dct_friction_def, peak),
    CYAML_FIELD_FLOAT("mu_min", OPT, dct_friction_def, mu_min),
    CYAML_FIELD_SEQUENCE_COUNT("stages", SEQ_REQ, dct_friction_def, stages, stage_count, &stage_entry,
                               1, 64),
    CYAML_FIELD_END,
};
static const cyaml_schema_value_t friction_entry = {
    CYAML_VALUE_MAPPING(CYAML_FLAG_DEFAULT, dct_friction_def, friction_fields)};

static const cyaml_schema_field_t clutch_fields[] = {
    NAME_FIELD("name", REQ, dct_clutch_def, name),
    NAME_FIELD("from", REQ, dct_clutch_def, from),
    NAME_FIELD("to", REQ, dct_clutch_def, to),
    NAME_FIELD("friction", REQ, dct_clutch_def, friction),
    ENUM_FIELD("actuation", REQ, dct_clutch_def, actuation, actuation_strings),
    CYAML_FIELD_FLOAT("lining_outer_radius_m", OPT, dct_clutch_def, lining_outer_radius_m),
    CYAML_FIELD_FLOAT("lining_inner_radius_m", OPT, dct_clutch_def, lining_inner_radius_m),
    CYAML_FIELD_UINT("friction_faces", OPT, dct_clutch_def, friction_faces),
    CYAML_FIELD_FLOAT("piston_outer_radius_m", OPT, dct_clutch_def, piston_outer_radius_m),
    CYAML_FIELD_FLOAT("piston_inner_radius_m", OPT, dct_clutch_def, piston_inner_radius_m),
    CYAML_FIELD_FLOAT("kiss_point_bar", OPT, dct_clutch_def, kiss_point_bar),
    CYAML_FIELD_FLOAT("max_line_pressure_bar", OPT, dct_clutch_def, max_line_pressure_bar),
    CYAML_FIELD_FLOAT("torque_arm_m", OPT, dct_clutch_def, torque_arm_m),
    CYAML_FIELD_FLOAT("max_normal_force_n", OPT, dct_clutch_def, max_normal_force_n),
    CYAML_FIELD_MAPPING("force_signal", OPT, dct_clutch_def, force_signal, signal_fields),
    CYAML_FIELD_FLOAT("lock_tolerance_radps", OPT, dct_clutch_def, lock_tolerance_radps),
    CYAML_FIELD_END,
};
static const cyaml_schema_value_t clutch_entry = {
    CYAML_VALUE_MAPPING(CYAML_FLAG_DEFAULT, dct_clutch_def, clutch_fields)};

static const cyaml_schema_field_t mesh_fields[] = {
    NAME_FIELD("name", REQ, dct_mesh_def, name),
    NAME_FIELD("driver", REQ, dct_mesh_def, driver),
    NAME_FIELD("driven", REQ, dct_mesh_def, driven),
    CYAML_FIELD_UINT("driver_teeth", REQ, dct_mesh_def, driver_teeth),
    CYAML_FIELD_UINT("driven_teeth", REQ, dct_mesh_def, driven_teeth),
    CYAML_FIELD_FLOAT("normal_module_mm", REQ, dct_mesh_def, normal_module_mm),
    CYAML_FIELD_FLOAT("pressure_angle_deg", REQ, dct_mesh_def, pressure_angle_deg),
    CYAML_FIELD_FLOAT("contact_ratio", OPT, dct_mesh_def, contact_ratio),
    CYAML_FIELD_FLOAT("single_pair_stiffness_n_per_m", REQ, dct_mesh_def, single_pair_stiffness_n_per_m),
    CYAML_FIELD_FLOAT("double_pair_stiffness_n_per_m", REQ, dct_mesh_def, double_pair_stiffness_n_per_m),
    CYAML_FIELD_FLOAT("damping_ratio", OPT, dct_mesh_def, damping_ratio),
    CYAML_FIELD_FLOAT("line_of_action_angle_deg", OPT, dct_mesh_def, line_of_action_angle_deg),
    CYAML_FIELD_UINT("harmonics", OPT, dct_mesh_def, harmonics),
    CYAML_FIELD_SEQUENCE_COUNT("te_amplitude_m", SEQ_OPT, dct_mesh_def, te_amplitude_m, te_amplitude_count,
                               &double_entry, 0, PROBLEM_MAX_HARMONICS),
    CYAML_FIELD_SEQUENCE_COUNT("te_phase_rad", SEQ_OPT, dct_mesh_def, te_phase_rad, te_phase_count,
                               &double_entry, 0, PROBLEM_MAX_HARMONICS),
    CYAML_FIELD_END,
};
static const cyaml_schema_value_t mesh_entry = {
    CYAML_VALUE_MAPPING(CYAML_FLAG_DEFAULT, dct_mesh_def, mesh_fields)};

static const cyaml_schema_field_t map_row_fields[] = {
    CYAML_FIELD_FLOAT("throttle", REQ, dct_engine_map_row, throttle),
    CYAML_FIELD_SEQUENCE_COUNT("torque_nm", SEQ_REQ, dct_engine_map_row, torque_nm, torque_count,
                               &double_entry, 1, PROBLEM_MAX_ELEMENTS),
    CYAML_FIELD_END,
};
static const cyaml_schema_value_t map_row_entry = {
    CYAML_VALUE_MAPPING(CYAML_FLAG_DEFAULT, dct_engine_map_row, map_row_fields)};

static const cyaml_schema_field_t intervention_fields[] = {
    CYAML_FIELD_BOOL("enabled", OPT, dct_intervention_def, enabled),
    CYAML_FIELD_FLOAT("kp_nm_per_radps", OPT, dct_intervention_def, kp_nm_per_radps),
    CYAML_FIELD_FLOAT("ki_nm_per_rad", OPT, dct_intervention_def, ki_nm_per_rad),
    CYAML_FIELD_FLOAT("kd_nms2_per_rad", OPT, dct_intervention_def, kd_nms2_per_rad),
    CYAML_FIELD_FLOAT("max_reduction_nm", OPT, dct_intervention_def, max_reduction_nm),
    CYAML_FIELD_FLOAT("sync_time_s", OPT, dct_intervention_def, sync_time_s),
    CYAML_FIELD_END,
};

static const cyaml_schema_field_t engine_fields[] = {
    NAME_FIELD("body", REQ, dct_engine_def, body),
    CYAML_FIELD_SEQUENCE_COUNT("speed_axis_rpm", SEQ_REQ, dct_engine_def, speed_axis_rpm, speed_axis_count,
                               &double_entry, 2, PROBLEM_MAX_ELEMENTS),
    CYAML_FIELD_SEQUENCE_COUNT("map", SEQ_REQ, dct_engine_def, map, map_count, &map_row_entry, 2,
                               PROBLEM_MAX_ELEMENTS),
    CYAML_FIELD_FLOAT("torque_time_constant_s", OPT, dct_engine_def, torque_time_constant_s),
    CYAML_FIELD_MAPPING("intervention", OPT, dct_engine_def, intervention, intervention_fields),
    CYAML_FIELD_END,
};

static const cyaml_schema_field_t torque_source_fields[] = {
    NAME_FIELD("name", REQ, dct_torque_source_def, name),
    NAME_FIELD("body", REQ, dct_torque_source_def, body),
    CYAML_FIELD_MAPPING("signal", REQ, dct_torque_source_def, signal, signal_fields),
    CYAML_FIELD_END,
};
static const cyaml_schema_value_t torque_source_entry = {
    CYAML_VALUE_MAPPING(CYAML_FLAG_DEFAULT, dct_torque_source_def, torque_source_fields)};

static const cyaml_schema_field_t vehicle_fields[] = {
    NAME_FIELD("body", REQ, dct_vehicle_def, body),
    CYAML_FIELD_FLOAT("mass_kg", REQ, dct_vehicle_def, mass_kg),
    CYAML_FIELD_FLOAT("wheel_radius_m", REQ, dct_vehicle_def, wheel_radius_m),
    CYAML_FIELD_FLOAT("drag_coefficient", REQ, dct_vehicle_def, drag_coefficient),
    CYAML_FIELD_FLOAT("frontal_area_m2", REQ, dct_vehicle_def, frontal_area_m2),
    CYAML_FIELD_FLOAT("air_density_kg_m3", OPT, dct_vehicle_def, air_density_kg_m3),
    CYAML_FIELD_FLOAT("rolling_resistance_coefficient", REQ, dct_vehicle_def, rolling_resistance_coefficient),
    CYAML_FIELD_FLOAT("road_grade_rad", OPT, dct_vehicle_def, road_grade_rad),
    CYAML_FIELD_FLOAT("gravity_m_s2", OPT, dct_vehicle_def, gravity_m_s2),
    CYAML_FIELD_END,
};

static const cyaml_schema_field_t control_range_fields[] = {
    CYAML_FIELD_FLOAT("min", REQ, dct_control_range, min),
    CYAML_FIELD_FLOAT("max", REQ, dct_control_range, max),
    CYAML_FIELD_FLOAT("nominal", OPT, dct_control_range, nominal),
    // Inline array: no CYAML_FLAG_POINTER, libcyaml fills levels[] and level_count.
    CYAML_FIELD_SEQUENCE_COUNT("levels", OPT, dct_control_range, levels, level_count, &double_entry, 3, 3),
    CYAML_FIELD_END,
};

static const cyaml_schema_field_t shift_fields[] = {
    CYAML_FIELD_STRING_PTR("from_gear", REQ, dct_shift_def, from_gear, 1, LABEL_MAX_BYTES),
    CYAML_FIELD_STRING_PTR("to_gear", REQ, dct_shift_def, to_gear, 1, LABEL_MAX_BYTES),
    NAME_FIELD("off_going_clutch", REQ, dct_shift_def, off_going_clutch),
    NAME_FIELD("on_coming_clutch", REQ, dct_shift_def, on_coming_clutch),
    CYAML_FIELD_SEQUENCE_COUNT("schedule_throttle", SEQ_REQ, dct_shift_def, schedule_throttle,
                               schedule_throttle_count, &double_entry, 1, PROBLEM_MAX_ELEMENTS),
    CYAML_FIELD_SEQUENCE_COUNT("schedule_speed_kmh", SEQ_REQ, dct_shift_def, schedule_speed_kmh,
                               schedule_speed_count, &double_entry, 1, PROBLEM_MAX_ELEMENTS),
    CYAML_FIELD_FLOAT("throttle", REQ, dct_shift_def, throttle),
    CYAML_FIELD_FLOAT("holding_pressure_bar", REQ, dct_shift_def, holding_pressure_bar),
    CYAML_FIELD_FLOAT("off_going_step_margin", OPT, dct_shift_def, off_going_step_margin),
    CYAML_FIELD_FLOAT("off_going_release_rate_bar_per_s", REQ, dct_shift_def, off_going_release_rate_bar_per_s),
    CYAML_FIELD_FLOAT("fill_pressure_bar", REQ, dct_shift_def, fill_pressure_bar),
    CYAML_FIELD_FLOAT("fill_time_s", REQ, dct_shift_def, fill_time_s),
    CYAML_FIELD_MAPPING("rise_rate_bar_per_s", REQ, dct_shift_def, rise_rate_bar_per_s, control_range_fields),
    CYAML_FIELD_MAPPING("max_pressure_bar", REQ, dct_shift_def, max_pressure_bar, control_range_fields),
    CYAML_FIELD_FLOAT("settle_time_s", OPT, dct_shift_def, settle_time_s),
    CYAML_FIELD_FLOAT("post_shift_time_s", OPT, dct_shift_def, post_shift_time_s),
    CYAML_FIELD_FLOAT("max_shift_time_s", OPT, dct_shift_def, max_shift_time_s),
    CYAML_FIELD_END,
};

static const cyaml_schema_field_t initial_fields[] = {
    ENUM_FIELD("mode", OPT, dct_initial_def, mode, initial_mode_strings),
    CYAML_FIELD_FLOAT("vehicle_speed_kmh", OPT, dct_initial_def, vehicle_speed_kmh),
    CYAML_FIELD_END,
};

static const cyaml_schema_field_t solver_fields[] = {
    ENUM_FIELD("integrator_full", OPT, dct_solver_def, integrator_full, integrator_strings),
    ENUM_FIELD("integrator_fast", OPT, dct_solver_def, integrator_fast, integrator_strings),
    CYAML_FIELD_FLOAT("rtol", OPT, dct_solver_def, rtol),
    CYAML_FIELD_FLOAT("atol_angle_rad", OPT, dct_solver_def, atol_angle_rad),
    CYAML_FIELD_FLOAT("atol_speed_radps", OPT, dct_solver_def, atol_speed_radps),
    CYAML_FIELD_FLOAT("atol_displacement_m", OPT, dct_solver_def, atol_displacement_m),
    CYAML_FIELD_FLOAT("output_interval_s", OPT, dct_solver_def, output_interval_s),
    CYAML_FIELD_FLOAT("end_time_s", OPT, dct_solver_def, end_time_s),
    CYAML_FIELD_INT("max_steps", OPT, dct_solver_def, max_steps),
    CYAML_FIELD_UINT("max_order", OPT, dct_solver_def, max_order),
    CYAML_FIELD_FLOAT("lock_stabilisation_s", OPT, dct_solver_def, lock_stabilisation_s),
    CYAML_FIELD_END,
};

static const cyaml_schema_field_t metrics_fields[] = {
    CYAML_FIELD_FLOAT("stick_slip_hysteresis_radps", OPT, dct_metrics_def, stick_slip_hysteresis_radps),
    CYAML_FIELD_FLOAT("sensor_sample_hz", OPT, dct_metrics_def, sensor_sample_hz),
    CYAML_FIELD_FLOAT("sensor_cutoff_hz", OPT, dct_metrics_def, sensor_cutoff_hz),
    CYAML_FIELD_FLOAT("engagements_per_km", OPT, dct_metrics_def, engagements_per_km),
    CYAML_FIELD_END,
};

static const cyaml_schema_field_t calibration_weights_fields[] = {
    CYAML_FIELD_FLOAT("hub_speed_std", OPT, dct_calibration_weights, hub_speed_std),
    CYAML_FIELD_FLOAT("stick_slip", OPT, dct_calibration_weights, stick_slip),
    CYAML_FIELD_FLOAT("friction_loss", OPT, dct_calibration_weights, friction_loss),
    CYAML_FIELD_FLOAT("shift_time", OPT, dct_calibration_weights, shift_time),
    CYAML_FIELD_END,
};

static const cyaml_schema_field_t calibration_reference_fields[] = {
    CYAML_FIELD_FLOAT("hub_speed_std_rpm", OPT, dct_calibration_reference, hub_speed_std_rpm),
    CYAML_FIELD_FLOAT("stick_slip_count", OPT, dct_calibration_reference, stick_slip_count),
    CYAML_FIELD_FLOAT("friction_loss_J", OPT, dct_calibration_reference, friction_loss_J),
    CYAML_FIELD_FLOAT("shift_time_s", OPT, dct_calibration_reference, shift_time_s),
    CYAML_FIELD_END,
};

static const cyaml_schema_field_t calibration_limits_fields[] = {
    CYAML_FIELD_FLOAT("max_friction_loss_J", OPT, dct_calibration_limits, max_friction_loss_J),
    CYAML_FIELD_FLOAT("max_shift_time_s", OPT, dct_calibration_limits, max_shift_time_s),
    CYAML_FIELD_END,
};

// Strings and arrays are inline (no CYAML_FLAG_POINTER), so the defaults of an absent
// section are plain copies and dct_problem_free has nothing extra to free.
static const cyaml_schema_field_t calibration_fields[] = {
    CYAML_FIELD_MAPPING("weights", OPT, dct_calibration_def, weights, calibration_weights_fields),
    CYAML_FIELD_MAPPING("reference", OPT, dct_calibration_def, reference, calibration_reference_fields),
    CYAML_FIELD_MAPPING("limits", OPT, dct_calibration_def, limits, calibration_limits_fields),
    CYAML_FIELD_SEQUENCE_COUNT("dense_grid", OPT, dct_calibration_def, dense_grid, dense_grid_count, &uint_entry,
                               2, 2),
    CYAML_FIELD_SEQUENCE_COUNT("life_points_km", OPT, dct_calibration_def, life_points_km, life_point_count,
                               &double_entry, CALIBRATION_MIN_LIFE_POINTS, DCT_CALIBRATION_MAX_LIFE_POINTS),
    CYAML_FIELD_STRING("method", OPT, dct_calibration_def, method, 1),
    ENUM_FIELD("fidelity", OPT, dct_calibration_def, fidelity, calibration_fidelity_strings),
    CYAML_FIELD_UINT("max_evaluations", OPT, dct_calibration_def, max_evaluations),
    CYAML_FIELD_FLOAT("time_limit_s", OPT, dct_calibration_def, time_limit_s),
    CYAML_FIELD_UINT("seed", OPT, dct_calibration_def, seed),
    CYAML_FIELD_FLOAT("stick_slip_soft_scale_radps", OPT, dct_calibration_def, stick_slip_soft_scale_radps),
    CYAML_FIELD_FLOAT("failure_penalty", OPT, dct_calibration_def, failure_penalty),
    CYAML_FIELD_STRING("table_prefix", OPT, dct_calibration_def, table_prefix, 1),
    CYAML_FIELD_END,
};

static const cyaml_schema_field_t problem_fields[] = {
    NAME_FIELD("name", REQ, dct_problem, name),
    CYAML_FIELD_STRING_PTR("description", OPT, dct_problem, description, 0, TEXT_MAX_BYTES),
    CYAML_FIELD_SEQUENCE_COUNT("bodies", SEQ_REQ, dct_problem, bodies, body_count, &body_entry, 1,
                               PROBLEM_MAX_BODIES),
    CYAML_FIELD_SEQUENCE_COUNT("shafts", SEQ_OPT, dct_problem, shafts, shaft_count, &shaft_entry, 0,
                               PROBLEM_MAX_ELEMENTS),
    CYAML_FIELD_SEQUENCE_COUNT("frictions", SEQ_OPT, dct_problem, frictions, friction_count, &friction_entry,
                               0, PROBLEM_MAX_ELEMENTS),
    CYAML_FIELD_SEQUENCE_COUNT("clutches", SEQ_OPT, dct_problem, clutches, clutch_count, &clutch_entry, 0,
                               PROBLEM_MAX_CLUTCHES),
    CYAML_FIELD_SEQUENCE_COUNT("meshes", SEQ_OPT, dct_problem, meshes, mesh_count, &mesh_entry, 0,
                               PROBLEM_MAX_MESHES),
    CYAML_FIELD_MAPPING_PTR("engine", OPT, dct_problem, engine, engine_fields),
    CYAML_FIELD_SEQUENCE_COUNT("torque_sources", SEQ_OPT, dct_problem, torque_sources, torque_source_count,
                               &torque_source_entry, 0, PROBLEM_MAX_ELEMENTS),
    CYAML_FIELD_MAPPING_PTR("vehicle", OPT, dct_problem, vehicle, vehicle_fields),
    CYAML_FIELD_MAPPING_PTR("shift", OPT, dct_problem, shift, shift_fields),
    CYAML_FIELD_MAPPING("initial", OPT, dct_problem, initial, initial_fields),
    CYAML_FIELD_MAPPING("solver", OPT, dct_problem, solver, solver_fields),
    CYAML_FIELD_MAPPING("metrics", OPT, dct_problem, metrics, metrics_fields),
    CYAML_FIELD_MAPPING("calibration", OPT, dct_problem, calibration, calibration_fields),
    CYAML_FIELD_END,
};
static const cyaml_schema_value_t problem_schema = {
    CYAML_VALUE_MAPPING(CYAML_FLAG_POINTER, dct_problem, problem_fields)};

/// Used only to free what cyaml_load_data allocated (same allocator, no logging).
static const cyaml_config_t free_config = {
    .log_fn = NULL,
    .log_ctx = NULL,
    .mem_fn = cyaml_mem,
    .mem_ctx = NULL,
    .log_level = CYAML_LOG_ERROR,
    .flags = CYAML_CFG_DEFAULT,
};

/* ------------------------------------------------------------------------------ */
/* Small helpers                                                                   */
/* ------------------------------------------------------------------------------ */

static char *dup_string(const char *s)
{
    size_t n = strlen(s) + 1;
    char *d = malloc(n);
    if (d != NULL) {
        memcpy(d, s, n);
    }
    return d;
}

static bool ascii_equal_nocase(const char *a, size_t a_len, const char *b)
{
    size_t b_len = strlen(b);
    if (a_len != b_len) {
        return false;
    }
    for (size_t i = 0; i < a_len; ++i) {
        char ca = a[i], cb = b[i];
        if (ca >= 'A' && ca <= 'Z') {
            ca = (char)(ca - 'A' + 'a');
        }
        if (ca != cb) {
            return false;
        }
    }
    return true;
}

/// Copies at most max_src bytes of s[0..len) into out as printable one-line text
/// (dct_text_shown: control characters escaped, a cut marked with "...").
static void copy_shown(char *out, size_t cap, const char *s, size_t len, size_t max_src)
{
    assert(cap >= 4 * max_src + 4);
    dct_text_shown(out, cap, s, len, max_src);
}

/// Writes "FILE:LINE: <fmt...>" (or "FILE: ..." when line is 0) as one line.
static void set_error_v(dct_problem_error *err, const char *file, unsigned line, const char *fmt, va_list ap)
{
    const size_t cap = sizeof err->message;
    int n = line > 0 ? snprintf(err->message, cap, "%s:%u: ", file, line)
                     : snprintf(err->message, cap, "%s: ", file);
    size_t used = n < 0 ? 0 : (size_t)n;
    if (used < cap - 1) {
        vsnprintf(err->message + used, cap - used, fmt, ap);
    }
    for (char *c = err->message; *c != '\0'; ++c) {
        if (*c == '\n' || *c == '\r') {
            *c = ' ';
        }
    }
}

DCT_PRINTF(5, 6)
static dct_status set_error(dct_problem_error *err, dct_status status, const char *file, unsigned line,
                            const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    set_error_v(err, file, line, fmt, ap);
    va_end(ap);
    return status;
}

/// "a number", "one of a, b", ...: what a schema value accepts, for messages.
static void describe_schema(const cyaml_schema_value_t *s, char *out, size_t cap)
{
    switch (s->type) {
    case CYAML_FLOAT:
        snprintf(out, cap, "a number");
        break;
    case CYAML_INT:
        snprintf(out, cap, "an integer");
        break;
    case CYAML_UINT:
        snprintf(out, cap, "a non-negative integer");
        break;
    case CYAML_BOOL:
        snprintf(out, cap, "true or false");
        break;
    case CYAML_ENUM: {
        size_t o = (size_t)snprintf(out, cap, "one of ");
        for (uint32_t i = 0; i < s->enumeration.count && o < cap; ++i) {
            int n = snprintf(out + o, cap - o, "%s%s", i > 0 ? ", " : "", s->enumeration.strings[i].str);
            o += n < 0 ? 0 : (size_t)n;
        }
        break;
    }
    case CYAML_STRING:
        snprintf(out, cap, "a string");
        break;
    case CYAML_MAPPING:
        snprintf(out, cap, "a mapping");
        break;
    case CYAML_SEQUENCE:
    case CYAML_SEQUENCE_FIXED:
        snprintf(out, cap, "a sequence");
        break;
    default:
        snprintf(out, cap, "a value");
        break;
    }
}

/* ------------------------------------------------------------------------------ */
/* Key map: every node of the file by path ("bodies[3].inertia_kgm2")             */
/* ------------------------------------------------------------------------------ */

typedef enum node_kind { NODE_SCALAR, NODE_MAPPING, NODE_SEQUENCE } node_kind;

typedef struct key_entry {
    size_t path_off;                     ///< into key_map.chars
    size_t text_off;                     ///< shown scalar text, into key_map.chars ("" for collections)
    unsigned line;                       ///< 1-based: line of the key, or of the entry in a sequence
    unsigned column;                     ///< 1-based
    node_kind kind;
    const cyaml_schema_value_t *schema;  ///< borrowed from the static schema
} key_entry;

typedef struct key_map {
    key_entry *entries;
    size_t count, cap;
    char *chars; ///< arena for paths and texts (offsets stay valid across realloc)
    size_t chars_len, chars_cap;
    uint32_t *slots; ///< open addressing, 0 = empty, else entry index + 1
    size_t slot_count;
} key_map;

static uint64_t hash_string(const char *s)
{
    uint64_t h = 1469598103934665603u; // FNV-1a
    for (; *s != '\0'; ++s) {
        h ^= (unsigned char)*s;
        h *= 1099511628211u;
    }
    return h;
}

static void km_free(key_map *km)
{
    free(km->entries);
    free(km->chars);
    free(km->slots);
    memset(km, 0, sizeof *km);
}

static const char *km_path(const key_map *km, const key_entry *e)
{
    return km->chars + e->path_off;
}

static const key_entry *km_find(const key_map *km, const char *path)
{
    if (km->slot_count == 0) {
        return NULL;
    }
    size_t mask = km->slot_count - 1;
    for (size_t i = (size_t)hash_string(path) & mask;; i = (i + 1) & mask) {
        uint32_t slot = km->slots[i];
        if (slot == 0) {
            return NULL;
        }
        const key_entry *e = &km->entries[slot - 1];
        if (strcmp(km_path(km, e), path) == 0) {
            return e;
        }
    }
}

static bool km_append_chars(key_map *km, const char *s, size_t *off)
{
    size_t n = strlen(s) + 1;
    if (km->chars_len + n > km->chars_cap) {
        size_t cap = km->chars_cap ? km->chars_cap : 4096;
        while (cap < km->chars_len + n) {
            cap *= 2;
        }
        char *c = realloc(km->chars, cap);
        if (c == NULL) {
            return false;
        }
        km->chars = c;
        km->chars_cap = cap;
    }
    memcpy(km->chars + km->chars_len, s, n);
    *off = km->chars_len;
    km->chars_len += n;
    return true;
}

static bool km_rehash(key_map *km, size_t slot_count)
{
    uint32_t *slots = calloc(slot_count, sizeof *slots);
    if (slots == NULL) {
        return false;
    }
    for (size_t k = 0; k < km->count; ++k) {
        size_t i = (size_t)hash_string(km_path(km, &km->entries[k])) & (slot_count - 1);
        while (slots[i] != 0) {
            i = (i + 1) & (slot_count - 1);
        }
        slots[i] = (uint32_t)(k + 1);
    }
    free(km->slots);
    km->slots = slots;
    km->slot_count = slot_count;
    return true;
}

/// Adds a path that is known not to be in the map yet.
static bool km_add(key_map *km, const char *path, const char *text, unsigned line, unsigned column,
                   node_kind kind, const cyaml_schema_value_t *schema)
{
    if (km->count == km->cap) {
        size_t cap = km->cap ? 2 * km->cap : 256;
        key_entry *e = realloc(km->entries, cap * sizeof *e);
        if (e == NULL) {
            return false;
        }
        km->entries = e;
        km->cap = cap;
    }
    if (2 * (km->count + 1) > km->slot_count && !km_rehash(km, km->slot_count ? 2 * km->slot_count : 512)) {
        return false;
    }
    key_entry e = {.line = line, .column = column, .kind = kind, .schema = schema};
    if (!km_append_chars(km, path, &e.path_off) || !km_append_chars(km, text, &e.text_off)) {
        return false;
    }
    km->entries[km->count] = e;
    size_t mask = km->slot_count - 1;
    size_t i = (size_t)hash_string(path) & mask;
    while (km->slots[i] != 0) {
        i = (i + 1) & mask;
    }
    km->slots[i] = (uint32_t)(km->count + 1);
    ++km->count;
    return true;
}

/// Line of `path`, or of its closest ancestor in the file; 0 if none.
static unsigned km_line(const key_map *km, const char *path)
{
    char buf[PATH_CAP];
    snprintf(buf, sizeof buf, "%s", path);
    for (;;) {
        const key_entry *e = km_find(km, buf);
        if (e != NULL) {
            return e->line;
        }
        size_t n = strlen(buf);
        while (n > 0 && buf[n - 1] != '.' && buf[n - 1] != '[') {
            --n;
        }
        if (n == 0) {
            return 0;
        }
        buf[n - 1] = '\0';
    }
}

DCT_PRINTF(2, 3)
static bool km_has(const key_map *km, const char *fmt, ...)
{
    char path[PATH_CAP];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(path, sizeof path, fmt, ap);
    va_end(ap);
    return km_find(km, path) != NULL;
}

/* ------------------------------------------------------------------------------ */
/* Pass 1: libyaml event pre-pass                                                  */
/* ------------------------------------------------------------------------------ */

typedef struct pp_frame {
    const cyaml_schema_value_t *schema;
    bool is_mapping;
    size_t path_len;                    ///< length of this node's path
    unsigned next_index;                ///< sequences: index of the next entry
    const cyaml_schema_field_t *field;  ///< mappings: field whose value comes next; NULL = a key comes next
    unsigned key_line, key_column;
    unsigned line;                      ///< where the node starts
} pp_frame;

typedef struct prepass {
    const char *file;
    dct_problem_error *err;
    key_map *km;
    const unsigned char *buf;
    size_t len;
    pp_frame stack[PP_MAX_DEPTH];
    unsigned depth;
    char path[PATH_CAP];
    bool root_seen;
} prepass;

/// Truncates pp->path to base_len and appends a formatted component.
DCT_PRINTF(3, 4)
static bool pp_set_path(prepass *pp, size_t base_len, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(pp->path + base_len, sizeof pp->path - base_len, fmt, ap);
    va_end(ap);
    return n >= 0 && base_len + (size_t)n < sizeof pp->path;
}

static const char *path_or_top(const char *path)
{
    return path[0] != '\0' ? path : "(top level)";
}

static bool is_digit(char c)
{
    return c >= '0' && c <= '9';
}

/// YAML's and C's spellings of the non-finite values, with an optional sign.
static bool names_non_finite(const char *s, size_t len)
{
    if (len > 0 && (s[0] == '+' || s[0] == '-')) {
        ++s;
        --len;
    }
    static const char *const words[] = {".inf", ".nan", "inf", "nan", "infinity", ".infinity"};
    for (size_t i = 0; i < sizeof words / sizeof words[0]; ++i) {
        if (ascii_equal_nocase(s, len, words[i])) {
            return true;
        }
    }
    return false;
}

/// Strict check of a scalar against its schema type. libcyaml's own parsing is
/// lax (see the file comment), so numbers and booleans are decided here.
static dct_status pp_check_scalar(prepass *pp, const cyaml_schema_value_t *schema, const char *s, size_t len,
                                  const char *shown, unsigned line)
{
    const char *path = path_or_top(pp->path);
    switch (schema->type) {
    case CYAML_FLOAT: {
        if (names_non_finite(s, len)) {
            return set_error(pp->err, DCT_ERR_VALUE, pp->file, line,
                             "key '%s': value '%s': expected a finite number", path, shown);
        }
        if (!dct_decimal_syntax_ok(s, len)) {
            return set_error(pp->err, DCT_ERR_VALUE, pp->file, line,
                             "key '%s': value '%s': expected a number", path, shown);
        }
        errno = 0;
        double x = strtod(s, NULL);
        if (!isfinite(x) || (errno == ERANGE && fabs(x) > 1.0)) {
            return set_error(pp->err, DCT_ERR_VALUE, pp->file, line,
                             "key '%s': value '%s': expected a finite number (out of double range)", path, shown);
        }
        if (x == 0.0 && dct_decimal_names_nonzero(s, len)) {
            return set_error(pp->err, DCT_ERR_VALUE, pp->file, line,
                             "key '%s': value '%s': expected a number that is 0 or of magnitude at least %g "
                             "(it underflows to 0)",
                             path, shown, DBL_TRUE_MIN);
        }
        if (dct_decimal_is_negative_zero(s, len)) {
            // libcyaml would keep the sign, and tables and messages would print "-0".
            return set_error(pp->err, DCT_ERR_VALUE, pp->file, line,
                             "key '%s': value '%s': expected 0 written without a minus sign", path, shown);
        }
        if (fabs(x) > PROBLEM_MAX_MAGNITUDE) {
            return set_error(pp->err, DCT_ERR_VALUE, pp->file, line,
                             "key '%s': value '%s': expected a number of magnitude at most %g (no driveline "
                             "quantity is larger)",
                             path, shown, PROBLEM_MAX_MAGNITUDE);
        }
        return DCT_OK;
    }
    case CYAML_INT:
    case CYAML_UINT: {
        bool is_signed = schema->type == CYAML_INT;
        size_t i = 0;
        bool negative = false;
        if (i < len && is_signed && s[i] == '-') { // no '+': decimal digits with an optional minus only
            negative = true;
            ++i;
        }
        size_t first = i;
        while (i < len && is_digit(s[i])) {
            ++i;
        }
        // Leading zeros are refused because libcyaml would read "010" as octal 8.
        bool ok = i == len && i > first && !(s[first] == '0' && i - first > 1);
        const char *what = is_signed ? "an integer" : "a non-negative integer";
        if (!ok) {
            return set_error(pp->err, DCT_ERR_VALUE, pp->file, line,
                             "key '%s': value '%s': expected %s (decimal digits only)", path, shown, what);
        }
        errno = 0;
        unsigned bits = 8u * schema->data_size;
        bool in_range;
        if (is_signed) {
            long long v = strtoll(s, NULL, 10);
            long long lim = bits >= 64 ? INT64_MAX : (1LL << (bits - 1)) - 1;
            in_range = errno != ERANGE && v <= lim && v >= -lim - 1;
        } else {
            unsigned long long v = strtoull(s, NULL, 10);
            unsigned long long lim = bits >= 64 ? UINT64_MAX : (1ULL << bits) - 1;
            in_range = errno != ERANGE && v <= lim && !negative;
        }
        if (!in_range) {
            return set_error(pp->err, DCT_ERR_VALUE, pp->file, line,
                             "key '%s': value '%s': expected %s of at most %u bits", path, shown, what, bits);
        }
        return DCT_OK;
    }
    case CYAML_BOOL: {
        static const char *const words[] = {"true", "false", "yes", "no", "on", "off"};
        for (size_t i = 0; i < sizeof words / sizeof words[0]; ++i) {
            if (ascii_equal_nocase(s, len, words[i])) {
                return DCT_OK;
            }
        }
        return set_error(pp->err, DCT_ERR_VALUE, pp->file, line,
                         "key '%s': value '%s': expected true or false", path, shown);
    }
    case CYAML_STRING: {
        // A "\0" escape would silently cut the C string; control characters in a
        // name would break the tables and messages that print it.
        bool is_name = schema->string.max <= NAME_MAX_BYTES;
        for (size_t i = 0; i < len; ++i) {
            unsigned char c = (unsigned char)s[i];
            if (c == 0 || (is_name && (c < 0x20u || c == 0x7Fu))) {
                return set_error(pp->err, DCT_ERR_VALUE, pp->file, line,
                                 "key '%s': value '%s': expected a string without %s characters", path, shown,
                                 c == 0 ? "NUL" : "control");
            }
        }
        return DCT_OK; // lengths are checked by libcyaml
    }
    default:
        return DCT_OK; // enums: libcyaml checks them against the schema
    }
}

static dct_status pp_key(prepass *pp, pp_frame *parent, const yaml_event_t *ev)
{
    unsigned line = (unsigned)ev->start_mark.line + 1u;
    unsigned column = (unsigned)ev->start_mark.column + 1u;
    if (ev->type != YAML_SCALAR_EVENT) {
        pp->path[parent->path_len] = '\0';
        return set_error(pp->err, DCT_ERR_PARSE, pp->file, line,
                         "key '%s': a mapping or sequence used as a key: expected a plain key name",
                         path_or_top(pp->path));
    }
    const char *key = (const char *)ev->data.scalar.value;
    size_t key_len = ev->data.scalar.length;
    const cyaml_schema_field_t *field = parent->schema->mapping.fields;
    for (; field->key != NULL; ++field) {
        if (strlen(field->key) == key_len && memcmp(field->key, key, key_len) == 0) {
            break;
        }
    }
    pp->path[parent->path_len] = '\0';
    if (field->key == NULL) {
        char shown[SHOWN_CAP];
        copy_shown(shown, sizeof shown, key, key_len, SHOWN_SOURCE_BYTES);
        char known[640];
        size_t o = 0;
        for (const cyaml_schema_field_t *f = parent->schema->mapping.fields; f->key != NULL && o < sizeof known;
             ++f) {
            int n = snprintf(known + o, sizeof known - o, "%s%s", o > 0 ? ", " : "", f->key);
            o += n < 0 ? 0 : (size_t)n;
        }
        return set_error(pp->err, DCT_ERR_PARSE, pp->file, line, "key '%s%s%s': unknown key: expected one of %s",
                         pp->path, pp->path[0] != '\0' ? "." : "", shown, known);
    }
    if (!pp_set_path(pp, parent->path_len, "%s%s", parent->path_len > 0 ? "." : "", field->key)) {
        return set_error(pp->err, DCT_ERR_PARSE, pp->file, line, "key path too long: expected less nesting");
    }
    const key_entry *first = km_find(pp->km, pp->path);
    if (first != NULL) {
        return set_error(pp->err, DCT_ERR_PARSE, pp->file, line,
                         "key '%s': duplicate key (first given at line %u): expected each key once per mapping",
                         pp->path, first->line);
    }
    parent->field = field;
    parent->key_line = line;
    parent->key_column = column;
    return DCT_OK;
}

static dct_status pp_value(prepass *pp, pp_frame *parent, const yaml_event_t *ev)
{
    const cyaml_schema_value_t *schema;
    unsigned line = (unsigned)ev->start_mark.line + 1u;
    unsigned column = (unsigned)ev->start_mark.column + 1u;
    if (parent == NULL) {
        schema = &problem_schema;
        pp->path[0] = '\0';
    } else if (parent->is_mapping) {
        schema = &parent->field->value;
        line = parent->key_line;
        column = parent->key_column;
        parent->field = NULL; // a key comes next
    } else {
        schema = parent->schema->sequence.entry;
        if (!pp_set_path(pp, parent->path_len, "[%u]", parent->next_index)) {
            return set_error(pp->err, DCT_ERR_PARSE, pp->file, line, "key path too long: expected less nesting");
        }
        ++parent->next_index;
    }
    if (pp->km->count >= PROBLEM_MAX_NODES) {
        return set_error(pp->err, DCT_ERR_PARSE, pp->file, line,
                         "key '%s': more than %d YAML nodes: expected a problem file of sensible size",
                         path_or_top(pp->path), PROBLEM_MAX_NODES);
    }

    char shown[SHOWN_CAP] = "";
    node_kind kind = NODE_SCALAR;
    if (ev->type == YAML_MAPPING_START_EVENT) {
        kind = NODE_MAPPING;
        snprintf(shown, sizeof shown, "{...}");
    } else if (ev->type == YAML_SEQUENCE_START_EVENT) {
        kind = NODE_SEQUENCE;
        snprintf(shown, sizeof shown, "[...]");
    } else {
        copy_shown(shown, sizeof shown, (const char *)ev->data.scalar.value, ev->data.scalar.length,
                   SHOWN_SOURCE_BYTES);
    }

    bool want_mapping = schema->type == CYAML_MAPPING;
    bool want_sequence = schema->type == CYAML_SEQUENCE || schema->type == CYAML_SEQUENCE_FIXED;
    if ((want_mapping && kind != NODE_MAPPING) || (want_sequence && kind != NODE_SEQUENCE) ||
        (!want_mapping && !want_sequence && kind != NODE_SCALAR)) {
        char what[256];
        describe_schema(schema, what, sizeof what);
        return set_error(pp->err, DCT_ERR_PARSE, pp->file, line, "key '%s': value '%s': expected %s",
                         path_or_top(pp->path), shown, what);
    }
    if (kind == NODE_SCALAR) {
        dct_status st = pp_check_scalar(pp, schema, (const char *)ev->data.scalar.value, ev->data.scalar.length,
                                        shown, line);
        if (st != DCT_OK) {
            return st;
        }
    }
    if (!km_add(pp->km, pp->path, kind == NODE_SCALAR ? shown : "", line, column, kind, schema)) {
        return set_error(pp->err, DCT_ERR_NOMEM, pp->file, 0, "out of memory while reading the file");
    }
    if (kind != NODE_SCALAR) {
        if (pp->depth >= PP_MAX_DEPTH) {
            return set_error(pp->err, DCT_ERR_PARSE, pp->file, line, "key '%s': nested too deeply",
                             path_or_top(pp->path));
        }
        pp->stack[pp->depth++] = (pp_frame){
            .schema = schema,
            .is_mapping = kind == NODE_MAPPING,
            .path_len = strlen(pp->path),
            .line = (unsigned)ev->start_mark.line + 1u,
        };
    }
    return DCT_OK;
}

/// At the end of a mapping: every key the schema requires must have been given.
static dct_status pp_mapping_end(prepass *pp)
{
    pp_frame *f = &pp->stack[pp->depth - 1];
    for (const cyaml_schema_field_t *field = f->schema->mapping.fields; field->key != NULL; ++field) {
        if ((field->value.flags & CYAML_FLAG_OPTIONAL) != 0) {
            continue;
        }
        if (!pp_set_path(pp, f->path_len, "%s%s", f->path_len > 0 ? "." : "", field->key)) {
            return set_error(pp->err, DCT_ERR_PARSE, pp->file, f->line, "key path too long");
        }
        if (km_find(pp->km, pp->path) == NULL) {
            char what[256];
            describe_schema(&field->value, what, sizeof what);
            return set_error(pp->err, DCT_ERR_PARSE, pp->file, f->line,
                             "key '%s': missing required key: expected %s", pp->path, what);
        }
    }
    pp->path[f->path_len] = '\0';
    --pp->depth;
    return DCT_OK;
}

static void offset_to_line(const unsigned char *buf, size_t len, size_t offset, unsigned *line, unsigned *column)
{
    unsigned l = 1, c = 1;
    for (size_t i = 0; i < offset && i < len; ++i) {
        if (buf[i] == '\n') {
            ++l;
            c = 1;
        } else {
            ++c;
        }
    }
    *line = l;
    *column = c;
}

static dct_status pp_yaml_error(prepass *pp, const yaml_parser_t *parser)
{
    const char *problem = parser->problem != NULL ? parser->problem : "unknown libyaml error";
    switch (parser->error) {
    case YAML_MEMORY_ERROR:
        return set_error(pp->err, DCT_ERR_NOMEM, pp->file, 0, "out of memory while parsing YAML");
    case YAML_READER_ERROR: {
        size_t off = parser->problem_offset;
        if (strstr(problem, "UTF-8") == NULL) {
            unsigned line, column;
            offset_to_line(pp->buf, pp->len, off, &line, &column);
            return set_error(pp->err, DCT_ERR_PARSE, pp->file, line,
                             "%s at column %u (byte 0x%02X): expected printable UTF-8 text", problem, column,
                             (unsigned)(parser->problem_value & 0xFF));
        }
        // libyaml points at the byte where decoding failed; back up to the lead byte of
        // the broken sequence so the message names the byte the user has to fix.
        size_t lead = off;
        while (lead > 0 && off - lead < 3 && lead <= pp->len && pp->buf[lead - 1] >= 0x80u &&
               strstr(problem, "trailing") != NULL) {
            --lead;
        }
        unsigned line, column;
        offset_to_line(pp->buf, pp->len, lead, &line, &column);
        char bytes[32] = "";
        size_t o = 0;
        for (size_t i = lead; i <= off && i < pp->len && o + 6 < sizeof bytes; ++i) {
            o += (size_t)snprintf(bytes + o, sizeof bytes - o, "%s0x%02X", i > lead ? " " : "", pp->buf[i]);
        }
        return set_error(pp->err, DCT_ERR_PARSE, pp->file, line,
                         "invalid UTF-8 at column %u (bytes %s: %s): expected UTF-8 encoded text", column,
                         bytes[0] != '\0' ? bytes : "?", problem);
    }
    default: {
        unsigned line = (unsigned)parser->problem_mark.line + 1u;
        unsigned column = (unsigned)parser->problem_mark.column + 1u;
        if (parser->context != NULL) {
            return set_error(pp->err, DCT_ERR_PARSE, pp->file, line,
                             "YAML syntax error at column %u: %s (%s started at line %u, column %u): expected "
                             "well-formed YAML",
                             column, problem, parser->context, (unsigned)parser->context_mark.line + 1u,
                             (unsigned)parser->context_mark.column + 1u);
        }
        return set_error(pp->err, DCT_ERR_PARSE, pp->file, line,
                         "YAML syntax error at column %u: %s: expected well-formed YAML", column, problem);
    }
    }
}

static dct_status pp_event(prepass *pp, const yaml_event_t *ev, unsigned *documents)
{
    pp_frame *top = pp->depth > 0 ? &pp->stack[pp->depth - 1] : NULL;
    switch (ev->type) {
    case YAML_DOCUMENT_START_EVENT:
        if (++*documents > 1) {
            return set_error(pp->err, DCT_ERR_PARSE, pp->file, (unsigned)ev->start_mark.line + 1u,
                             "a second YAML document: expected one document per problem file");
        }
        return DCT_OK;
    case YAML_ALIAS_EVENT:
        // The path of the node the alias stands for: the next entry of a sequence (a
        // mapping's key has set the path already; an alias used as a key stands in the mapping).
        if (top != NULL && top->is_mapping && top->field == NULL) {
            pp->path[top->path_len] = '\0';
        }
        if (top != NULL && !top->is_mapping && !pp_set_path(pp, top->path_len, "[%u]", top->next_index)) {
            return set_error(pp->err, DCT_ERR_PARSE, pp->file, (unsigned)ev->start_mark.line + 1u,
                             "key path too long: expected less nesting");
        }
        return set_error(pp->err, DCT_ERR_PARSE, pp->file, (unsigned)ev->start_mark.line + 1u,
                         "key '%s': YAML alias '*%s': expected plain values (anchors and aliases are not "
                         "supported)",
                         path_or_top(pp->path), (const char *)ev->data.alias.anchor);
    case YAML_SCALAR_EVENT:
    case YAML_MAPPING_START_EVENT:
    case YAML_SEQUENCE_START_EVENT:
        if (top != NULL && top->is_mapping && top->field == NULL) {
            return pp_key(pp, top, ev);
        }
        if (top == NULL) {
            if (pp->root_seen) {
                return set_error(pp->err, DCT_ERR_PARSE, pp->file, (unsigned)ev->start_mark.line + 1u,
                                 "a second top-level node: expected one mapping");
            }
            pp->root_seen = true;
        }
        return pp_value(pp, top, ev);
    case YAML_MAPPING_END_EVENT:
        return pp_mapping_end(pp);
    case YAML_SEQUENCE_END_EVENT:
        pp->path[top->path_len] = '\0';
        --pp->depth;
        return DCT_OK;
    default:
        return DCT_OK;
    }
}

static dct_status run_prepass(const char *file, const unsigned char *buf, size_t len, key_map *km,
                              dct_problem_error *err)
{
    prepass pp = {.file = file, .err = err, .km = km, .buf = buf, .len = len};
    yaml_parser_t parser;
    // Syntax first: a value check must not fire on a scalar that only exists because
    // of a syntax error further on (an unclosed '[' swallows the next line).
    if (!yaml_parser_initialize(&parser)) {
        return set_error(err, DCT_ERR_NOMEM, file, 0, "could not initialise libyaml");
    }
    yaml_parser_set_input_string(&parser, buf, len);
    dct_status st = DCT_OK;
    unsigned depth = 0;
    for (bool done = false; !done && st == DCT_OK;) {
        yaml_event_t ev;
        if (!yaml_parser_parse(&parser, &ev)) {
            st = pp_yaml_error(&pp, &parser);
            break;
        }
        done = ev.type == YAML_STREAM_END_EVENT;
        if (ev.type == YAML_MAPPING_START_EVENT || ev.type == YAML_SEQUENCE_START_EVENT) {
            // libyaml has no nesting limit and grows its stacks with the depth ("[[[[...").
            if (++depth > PP_MAX_DEPTH) {
                st = set_error(err, DCT_ERR_PARSE, file, (unsigned)ev.start_mark.line + 1u,
                               "nesting deeper than %d levels at column %u: expected a problem file",
                               PP_MAX_DEPTH, (unsigned)ev.start_mark.column + 1u);
            }
        } else if (ev.type == YAML_MAPPING_END_EVENT || ev.type == YAML_SEQUENCE_END_EVENT) {
            --depth;
        }
        yaml_event_delete(&ev);
    }
    yaml_parser_delete(&parser);
    if (st != DCT_OK) {
        return st;
    }

    if (!yaml_parser_initialize(&parser)) {
        return set_error(err, DCT_ERR_NOMEM, file, 0, "could not initialise libyaml");
    }
    yaml_parser_set_input_string(&parser, buf, len);
    unsigned documents = 0;
    for (bool done = false; !done && st == DCT_OK;) {
        yaml_event_t ev;
        if (!yaml_parser_parse(&parser, &ev)) {
            st = pp_yaml_error(&pp, &parser);
            break;
        }
        done = ev.type == YAML_STREAM_END_EVENT;
        st = pp_event(&pp, &ev, &documents);
        yaml_event_delete(&ev);
    }
    yaml_parser_delete(&parser);
    if (st == DCT_OK && !pp.root_seen) {
        st = set_error(err, DCT_ERR_PARSE, file, 0,
                       "file is empty: expected a YAML mapping with at least the keys name and bodies");
    }
    return st;
}

/* ------------------------------------------------------------------------------ */
/* Pass 2: libcyaml, and its log turned into one line                              */
/* ------------------------------------------------------------------------------ */

typedef struct cyaml_log_buf {
    char lines[LOG_LINES][LOG_LINE_CAP];
    unsigned count;
} cyaml_log_buf;

static void cyaml_log_collect(cyaml_log_t level, void *ctx, const char *fmt, va_list args)
{
    cyaml_log_buf *b = ctx;
    if (level < CYAML_LOG_ERROR || b->count >= LOG_LINES) {
        return;
    }
    char *line = b->lines[b->count++];
    vsnprintf(line, LOG_LINE_CAP, fmt, args);
    size_t n = strlen(line);
    while (n > 0 && (line[n - 1] == '\n' || line[n - 1] == '\r')) {
        line[--n] = '\0';
    }
}

typedef struct cyaml_frame {
    bool is_field; ///< "in mapping field 'K'" (else "in sequence entry 'N'")
    char key[64];
    unsigned entry; ///< libcyaml counts entries from 1
    unsigned line;
} cyaml_frame;

/// Turns libcyaml's log ("Load: <message>", "Load: Backtrace:", then frames from the
/// innermost out, each "  in mapping field 'k' (line: L, column: C)" or "  in sequence
/// entry 'N' ...") into "FILE:LINE: key 'a.b[2].c': value 'V': expected W".
static dct_status translate_cyaml_error(const cyaml_log_buf *log, cyaml_err_t cerr, const char *file,
                                        const key_map *km, dct_problem_error *err)
{
    if (cerr == CYAML_ERR_OOM) {
        return set_error(err, DCT_ERR_NOMEM, file, 0, "out of memory while loading");
    }
    const char *msg = cyaml_strerror(cerr);
    bool have_msg = false;
    cyaml_frame frames[LOG_LINES];
    unsigned nframes = 0;
    unsigned mapping_line = 0;
    for (unsigned i = 0; i < log->count; ++i) {
        const char *l = log->lines[i];
        cyaml_frame f = {0};
        unsigned column = 0;
        if (strncmp(l, "Load: ", 6) == 0 && strcmp(l + 6, "Backtrace:") != 0 && !have_msg) {
            msg = l + 6;
            have_msg = true;
        } else if (sscanf(l, "  in mapping field '%63[^']' (line: %u, column: %u)", f.key, &f.line, &column) == 3) {
            f.is_field = true;
            frames[nframes++] = f;
        } else if (sscanf(l, "  in sequence entry '%u' (line: %u, column: %u)", &f.entry, &f.line, &column) == 3) {
            frames[nframes++] = f;
        } else if (nframes == 0 && sscanf(l, "  in mapping (line: %u, column: %u)", &mapping_line, &column) == 2) {
            // the mapping itself; no path component
        }
    }

    // Frames that do not name the failing key: for count errors the innermost frame is
    // the last entry; for a missing field it is the last field that was present.
    unsigned skip = 0;
    bool is_count = strncmp(msg, "Insufficient entries", 20) == 0 || strncmp(msg, "Excessive entries", 17) == 0;
    const char *missing = NULL;
    if (is_count) {
        while (skip < nframes && !frames[skip].is_field) {
            ++skip;
        }
    } else if (strncmp(msg, "Missing required mapping field: ", 32) == 0) {
        missing = msg + 32;
        if (skip < nframes && frames[skip].is_field) {
            ++skip;
        }
    }

    char path[PATH_CAP] = "";
    size_t o = 0;
    for (unsigned k = nframes; k > skip && o < sizeof path; --k) {
        const cyaml_frame *f = &frames[k - 1];
        int n = f->is_field ? snprintf(path + o, sizeof path - o, "%s%s", o > 0 ? "." : "", f->key)
                            : snprintf(path + o, sizeof path - o, "[%u]", f->entry > 0 ? f->entry - 1 : 0);
        o += n < 0 ? 0 : (size_t)n;
    }
    if (missing != NULL && o < sizeof path) {
        snprintf(path + o, sizeof path - o, "%s%s", o > 0 ? "." : "", missing);
    }
    // Prefer the line of the key itself (libcyaml gives the line of the value).
    const key_entry *e = km_find(km, path);
    unsigned line = e != NULL ? e->line : (skip < nframes ? frames[skip].line : mapping_line);
    if (line == 0) {
        line = km_line(km, path);
    }

    char value[SHOWN_CAP + 16] = "";
    if (e != NULL && e->kind == NODE_SCALAR) {
        snprintf(value, sizeof value, "value '%s': ", km->chars + e->text_off);
    }

    char what[400];
    unsigned a = 0, b = 0;
    dct_status st = DCT_ERR_VALUE;
    if (strncmp(msg, "Invalid ENUM value", 18) == 0 && e != NULL && e->schema != NULL) {
        describe_schema(e->schema, what, sizeof what);
    } else if (sscanf(msg, "STRING length > %u", &a) == 1) {
        snprintf(what, sizeof what, "a string of at most %u bytes", a);
    } else if (sscanf(msg, "STRING length < %u", &a) == 1) {
        if (a == 1) {
            snprintf(what, sizeof what, "a non-empty string");
        } else {
            snprintf(what, sizeof what, "a string of at least %u bytes", a);
        }
    } else if (sscanf(msg, "Insufficient entries (%u of %u min)", &a, &b) == 2) {
        bool exact = e != NULL && e->schema != NULL && e->schema->sequence.max == b;
        snprintf(what, sizeof what, "%s %u entr%s (got %u)", exact ? "exactly" : "at least", b, b == 1 ? "y" : "ies",
                 a);
    } else if (sscanf(msg, "Excessive entries (%u max)", &a) == 1) {
        bool exact = e != NULL && e->schema != NULL && e->schema->sequence.min == a;
        snprintf(what, sizeof what, "%s %u entr%s", exact ? "exactly" : "at most", a, a == 1 ? "y" : "ies");
    } else if (strncmp(msg, "Invalid ", 8) == 0) {
        snprintf(what, sizeof what, "a valid value (libcyaml: %s)", msg);
    } else {
        st = DCT_ERR_PARSE;
        snprintf(what, sizeof what, "input matching the schema (libcyaml: %s)", msg);
    }
    return set_error(err, st, file, line, "key '%s': %sexpected %s", path_or_top(path), value, what);
}

static dct_status run_cyaml(const char *file, const unsigned char *buf, size_t len, const key_map *km,
                            dct_problem **out, dct_problem_error *err)
{
    cyaml_log_buf log = {.count = 0};
    const cyaml_config_t config = {
        .log_fn = cyaml_log_collect,
        .log_ctx = &log,
        .mem_fn = cyaml_mem,
        .mem_ctx = NULL,
        .log_level = CYAML_LOG_ERROR,
        .flags = (cyaml_cfg_flags_t)(CYAML_CFG_DEFAULT | CYAML_CFG_NO_ALIAS),
    };
    cyaml_data_t *data = NULL;
    cyaml_err_t cerr = cyaml_load_data(buf, len, &config, &problem_schema, &data, NULL);
    if (cerr != CYAML_OK) {
        return translate_cyaml_error(&log, cerr, file, km, err);
    }
    if (data == NULL) {
        return set_error(err, DCT_ERR_PARSE, file, 0, "no data: expected a YAML mapping");
    }
    *out = data;
    return DCT_OK;
}

/* ------------------------------------------------------------------------------ */
/* Pass 3a: defaults                                                               */
/* ------------------------------------------------------------------------------ */

static void default_range(dct_control_range *r, const key_map *km, const char *path)
{
    if (!km_has(km, "%s.nominal", path)) {
        r->nominal = 0.5 * (r->min + r->max);
    }
    if (!km_has(km, "%s.levels", path)) {
        r->levels[0] = r->min;
        r->levels[1] = r->nominal;
        r->levels[2] = r->max;
        r->level_count = 3;
    }
}

/// Life axis of the calibration tables when the file gives none: every 25 000 km up to
/// 300 000 km, the end of the last friction stage of the reference problem. The friction
/// changes between the first and last stage midpoints, so the table resolves that range
/// (points on the end plateaus share one search, docs/calibration.md).
static const double default_life_points_km[] = {0.0,      25000.0,  50000.0,  75000.0,  100000.0, 125000.0, 150000.0,
                                                175000.0, 200000.0, 225000.0, 250000.0, 275000.0, 300000.0};

/// Defaults of the calibration section, key by key: a partial section keeps the
/// defaults of the keys it leaves out. Runs after the metrics and shift defaults,
/// because two defaults derive from them.
static void default_calibration(dct_problem *p, const key_map *km)
{
    dct_calibration_def *c = &p->calibration;
    c->present = km_has(km, "calibration");

    dct_calibration_weights *w = &c->weights;
    if (!km_has(km, "calibration.weights.hub_speed_std")) {
        w->hub_speed_std = 0.4;
    }
    if (!km_has(km, "calibration.weights.stick_slip")) {
        w->stick_slip = 0.2;
    }
    if (!km_has(km, "calibration.weights.friction_loss")) {
        w->friction_loss = 0.2;
    }
    if (!km_has(km, "calibration.weights.shift_time")) {
        w->shift_time = 0.2;
    }

    dct_calibration_reference *r = &c->reference;
    if (!km_has(km, "calibration.reference.hub_speed_std_rpm")) {
        r->hub_speed_std_rpm = 150.0;
    }
    if (!km_has(km, "calibration.reference.stick_slip_count")) {
        r->stick_slip_count = 5.0;
    }
    if (!km_has(km, "calibration.reference.friction_loss_J")) {
        r->friction_loss_J = 3000.0;
    }
    if (!km_has(km, "calibration.reference.shift_time_s")) {
        r->shift_time_s = 0.4;
    }

    dct_calibration_limits *l = &c->limits;
    if (!km_has(km, "calibration.limits.max_friction_loss_J")) {
        l->max_friction_loss_J = 6000.0;
    }
    if (!km_has(km, "calibration.limits.max_shift_time_s")) {
        // A default must not make a valid file invalid: a shift that gives up before
        // 0.8 s caps the limit at its own give-up time.
        l->max_shift_time_s = 0.8;
        if (p->shift != NULL && p->shift->max_shift_time_s < l->max_shift_time_s) {
            l->max_shift_time_s = p->shift->max_shift_time_s;
        }
    }

    if (!km_has(km, "calibration.dense_grid")) {
        c->dense_grid[0] = 25;
        c->dense_grid[1] = 25;
        c->dense_grid_count = 2;
    }
    if (!km_has(km, "calibration.life_points_km")) {
        enum { N = sizeof default_life_points_km / sizeof default_life_points_km[0] };
        static_assert(N <= DCT_CALIBRATION_MAX_LIFE_POINTS, "default life axis fits the inline array");
        memcpy(c->life_points_km, default_life_points_km, sizeof default_life_points_km);
        c->life_point_count = N;
    }
    if (!km_has(km, "calibration.method")) {
        snprintf(c->method, sizeof c->method, "%s", "nlopt");
    }
    if (!km_has(km, "calibration.fidelity")) {
        c->fidelity = DCT_CALIB_FIDELITY_FAST;
    }
    if (!km_has(km, "calibration.max_evaluations")) {
        c->max_evaluations = 60;
    }
    if (!km_has(km, "calibration.time_limit_s")) {
        c->time_limit_s = 900.0;
    }
    if (!km_has(km, "calibration.seed")) {
        c->seed = 20201ul;
    }
    if (!km_has(km, "calibration.stick_slip_soft_scale_radps")) {
        // The soft count of the smooth cost uses the same slip scale as the hard count.
        double h = p->metrics.stick_slip_hysteresis_radps;
        c->stick_slip_soft_scale_radps = h != 0.0 ? h : 1.0;
    }
    if (!km_has(km, "calibration.failure_penalty")) {
        c->failure_penalty = 100.0;
    }
    if (!km_has(km, "calibration.table_prefix")) {
        snprintf(c->table_prefix, sizeof c->table_prefix, "%s", "DCT");
    }
}

/// Fills optional keys the file did not give (docs/problem-format.md lists them).
/// libcyaml leaves absent keys zero, so only non-zero defaults are written here.
static void apply_defaults(dct_problem *p, const key_map *km)
{
    for (unsigned i = 0; i < p->friction_count; ++i) {
        dct_friction_def *f = &p->frictions[i];
        if (!km_has(km, "frictions[%u].peak", i)) {
            f->peak = 1.0;
        }
        if (!km_has(km, "frictions[%u].mu_min", i)) {
            f->mu_min = 0.02;
        }
        for (unsigned s = 0; s < f->stage_count; ++s) {
            if (!km_has(km, "frictions[%u].stages[%u].mu_k", i, s)) {
                f->stages[s].mu_k = f->stages[s].mu_s;
            }
        }
    }
    for (unsigned i = 0; i < p->clutch_count; ++i) {
        dct_clutch_def *c = &p->clutches[i];
        if (!km_has(km, "clutches[%u].lock_tolerance_radps", i)) {
            c->lock_tolerance_radps = 0.5;
        }
        if (!km_has(km, "clutches[%u].max_line_pressure_bar", i)) {
            c->max_line_pressure_bar = 10.0;
        }
        // torque_arm_m for pressure actuation is derived during validation, after the
        // geometry is known to be sound.
    }
    for (unsigned i = 0; i < p->mesh_count; ++i) {
        dct_mesh_def *m = &p->meshes[i];
        if (!km_has(km, "meshes[%u].harmonics", i)) {
            m->harmonics = 7;
        }
        if (!km_has(km, "meshes[%u].damping_ratio", i)) {
            m->damping_ratio = 0.07;
        }
    }
    if (p->engine != NULL) {
        if (!km_has(km, "engine.torque_time_constant_s")) {
            p->engine->torque_time_constant_s = 0.05;
        }
        // Giving an intervention block switches the intervention on unless it says enabled: false.
        if (!km_has(km, "engine.intervention.enabled")) {
            p->engine->intervention.enabled = km_has(km, "engine.intervention");
        }
    }
    if (p->vehicle != NULL) {
        if (!km_has(km, "vehicle.air_density_kg_m3")) {
            p->vehicle->air_density_kg_m3 = 1.206;
        }
        if (!km_has(km, "vehicle.gravity_m_s2")) {
            p->vehicle->gravity_m_s2 = 9.81;
        }
    }
    if (p->shift != NULL) {
        dct_shift_def *s = p->shift;
        if (!km_has(km, "shift.off_going_step_margin")) {
            s->off_going_step_margin = 1.3;
        }
        if (!km_has(km, "shift.settle_time_s")) {
            s->settle_time_s = 0.3;
        }
        if (!km_has(km, "shift.post_shift_time_s")) {
            s->post_shift_time_s = 0.3;
        }
        if (!km_has(km, "shift.max_shift_time_s")) {
            s->max_shift_time_s = 2.0;
        }
        default_range(&s->rise_rate_bar_per_s, km, "shift.rise_rate_bar_per_s");
        default_range(&s->max_pressure_bar, km, "shift.max_pressure_bar");
    }
    if (!km_has(km, "initial.mode")) {
        p->initial.mode = DCT_INITIAL_EXPLICIT;
    }
    dct_solver_def *sv = &p->solver;
    if (!km_has(km, "solver.integrator_full")) {
        sv->integrator_full = DCT_INTEGRATOR_ADAMS;
    }
    if (!km_has(km, "solver.integrator_fast")) {
        sv->integrator_fast = DCT_INTEGRATOR_BDF;
    }
    if (!km_has(km, "solver.rtol")) {
        sv->rtol = 1e-6;
    }
    if (!km_has(km, "solver.atol_angle_rad")) {
        sv->atol_angle_rad = 1e-8;
    }
    if (!km_has(km, "solver.atol_speed_radps")) {
        sv->atol_speed_radps = 1e-6;
    }
    if (!km_has(km, "solver.atol_displacement_m")) {
        sv->atol_displacement_m = 1e-10;
    }
    if (!km_has(km, "solver.output_interval_s")) {
        sv->output_interval_s = 2e-4;
    }
    if (!km_has(km, "solver.end_time_s")) {
        sv->end_time_s = 1.0;
    }
    if (!km_has(km, "solver.max_steps")) {
        sv->max_steps = 500000;
    }
    if (!km_has(km, "solver.lock_stabilisation_s")) {
        sv->lock_stabilisation_s = 1e-3;
    }
    dct_metrics_def *mt = &p->metrics;
    if (!km_has(km, "metrics.stick_slip_hysteresis_radps")) {
        mt->stick_slip_hysteresis_radps = 1.0;
    }
    if (!km_has(km, "metrics.sensor_sample_hz")) {
        mt->sensor_sample_hz = 500.0;
    }
    if (!km_has(km, "metrics.sensor_cutoff_hz")) {
        mt->sensor_cutoff_hz = 150.0;
    }
    if (!km_has(km, "metrics.engagements_per_km")) {
        mt->engagements_per_km = 4.805;
    }
    default_calibration(p, km);
}

/* ------------------------------------------------------------------------------ */
/* Pass 3b: validation                                                             */
/* ------------------------------------------------------------------------------ */

typedef struct vctx {
    const char *file;
    const key_map *km;
    dct_problem_error *err;
    char base[PATH_CAP]; ///< path of the element being checked, e.g. "clutches[1]"
} vctx;

#define TRY(expr)                          \
    do {                                   \
        dct_status try_st_ = (expr);       \
        if (try_st_ != DCT_OK) {           \
            return try_st_;                \
        }                                  \
    } while (0)

DCT_PRINTF(2, 3)
static void v_base(vctx *v, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(v->base, sizeof v->base, fmt, ap);
    va_end(ap);
}

/// out = base + "." + field (either may be empty), cut to fit. Plain copies rather
/// than snprintf: GCC's -Wformat-truncation cannot see that schema paths are short.
static void v_path(const vctx *v, const char *field, char *out, size_t cap)
{
    size_t base_len = strlen(v->base), field_len = strlen(field), o = 0;
    const size_t room = cap - 1;
    size_t n = base_len < room ? base_len : room;
    memcpy(out, v->base, n);
    o = n;
    if (base_len > 0 && field_len > 0 && o < room) {
        out[o++] = '.';
    }
    n = field_len < room - o ? field_len : room - o;
    memcpy(out + o, field, n);
    out[o + n] = '\0';
}

static bool v_has(const vctx *v, const char *field)
{
    char path[PATH_CAP];
    v_path(v, field, path, sizeof path);
    return km_find(v->km, path) != NULL;
}

/// Reports a bad value of base.field. The value shown is the file's own text when
/// the key is in the file, else `shown` (a default or derived value), else nothing.
DCT_PRINTF(5, 6)
static dct_status v_fail(const vctx *v, dct_status st, const char *field, const char *shown, const char *fmt, ...)
{
    char path[PATH_CAP];
    v_path(v, field, path, sizeof path);
    const key_entry *e = km_find(v->km, path);
    const char *text = e != NULL && e->kind == NODE_SCALAR ? v->km->chars + e->text_off : shown;
    char what[700];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(what, sizeof what, fmt, ap);
    va_end(ap);
    unsigned line = km_line(v->km, path);
    if (text != NULL) {
        return set_error(v->err, st, v->file, line, "key '%s': value '%s': expected %s", path, text, what);
    }
    return set_error(v->err, st, v->file, line, "key '%s': expected %s", path, what);
}

static dct_status v_missing(const vctx *v, const char *field, const char *why)
{
    char path[PATH_CAP];
    v_path(v, field, path, sizeof path);
    return set_error(v->err, DCT_ERR_PARSE, v->file, km_line(v->km, path),
                     "key '%s': missing required key: expected %s", path, why);
}

typedef enum bound { B_NONE, B_OPEN, B_CLOSED } bound;

/// x must be finite and within the bounds; `note` (may be NULL) says where a bound comes from.
static dct_status v_range_note(const vctx *v, const char *field, double x, bound lo_kind, double lo, bound hi_kind,
                               double hi, const char *note)
{
    char shown[64];
    snprintf(shown, sizeof shown, "%.9g (default)", x);
    if (!isfinite(x)) {
        return v_fail(v, DCT_ERR_VALUE, field, shown, "a finite number");
    }
    bool lo_ok = lo_kind == B_NONE || (lo_kind == B_OPEN ? x > lo : x >= lo);
    bool hi_ok = hi_kind == B_NONE || (hi_kind == B_OPEN ? x < hi : x <= hi);
    if (lo_ok && hi_ok) {
        return DCT_OK;
    }
    const char *sep = note != NULL ? " (" : "", *end = note != NULL ? ")" : "";
    if (note == NULL) {
        note = "";
    }
    if (lo_kind != B_NONE && hi_kind != B_NONE) {
        return v_fail(v, DCT_ERR_VALUE, field, shown, "a value in %c%g, %g%c%s%s%s", lo_kind == B_OPEN ? '(' : '[',
                      lo, hi, hi_kind == B_OPEN ? ')' : ']', sep, note, end);
    }
    if (lo_kind != B_NONE) {
        return v_fail(v, DCT_ERR_VALUE, field, shown, "%s %g%s%s%s", lo_kind == B_OPEN ? ">" : ">=", lo, sep, note,
                      end);
    }
    return v_fail(v, DCT_ERR_VALUE, field, shown, "%s %g%s%s%s", hi_kind == B_OPEN ? "<" : "<=", hi, sep, note, end);
}

static dct_status v_range(const vctx *v, const char *field, double x, bound lo_kind, double lo, bound hi_kind,
                          double hi)
{
    return v_range_note(v, field, x, lo_kind, lo, hi_kind, hi, NULL);
}

static dct_status v_finite(const vctx *v, const char *field, double x)
{
    return v_range(v, field, x, B_NONE, 0.0, B_NONE, 0.0);
}
static dct_status v_positive(const vctx *v, const char *field, double x)
{
    return v_range(v, field, x, B_OPEN, 0.0, B_NONE, 0.0);
}
static dct_status v_nonneg(const vctx *v, const char *field, double x)
{
    return v_range(v, field, x, B_CLOSED, 0.0, B_NONE, 0.0);
}

/// A bound beyond the sign rule of a key: a plausibility bound, or one that keeps a run's
/// memory and time finite. Checked after the sign rule, so that message comes first.
static dct_status v_within(const vctx *v, const char *field, double x, double lo, double hi, const char *why)
{
    return v_range_note(v, field, x, B_CLOSED, lo, B_CLOSED, hi, why);
}

static const char PLAUSIBLE[] = "plausibility bound";
static const char RESOLVABLE[] = "bound that keeps the run's time and memory finite";
static const char COST_FINITE[] = "bound that keeps every cost and constraint finite";

/// "a, b, c" from the `name` members of an array of structs, cut to fit.
static void join_names(char *out, size_t cap, const void *array, unsigned count, size_t stride, size_t name_offset)
{
    size_t o = 0;
    out[0] = '\0';
    for (unsigned i = 0; i < count; ++i) {
        const char *name = *(char *const *)(const void *)((const char *)array + i * stride + name_offset);
        size_t need = strlen(name) + 2;
        if (o + need + 5 >= cap) {
            snprintf(out + o, cap - o, "%s...", o > 0 ? ", " : "");
            return;
        }
        o += (size_t)snprintf(out + o, cap - o, "%s%s", o > 0 ? ", " : "", name);
    }
    if (count == 0) {
        snprintf(out, cap, "(none defined)");
    }
}

static int name_index(const void *array, unsigned count, size_t stride, size_t name_offset, const char *name)
{
    if (array == NULL || name == NULL) {
        return -1;
    }
    for (unsigned i = 0; i < count; ++i) {
        const char *n = *(char *const *)(const void *)((const char *)array + i * stride + name_offset);
        if (n != NULL && strcmp(n, name) == 0) {
            return (int)i;
        }
    }
    return -1;
}

#define NAME_INDEX(array, count, type, wanted) \
    name_index(array, count, sizeof(type), offsetof(type, name), wanted)

/// base.field must name an element of `array` (one of `kind_plural`).
static dct_status v_ref(const vctx *v, const char *field, const char *name, const void *array, unsigned count,
                        size_t stride, size_t name_offset, const char *kind_plural)
{
    if (name_index(array, count, stride, name_offset, name) >= 0) {
        return DCT_OK;
    }
    char names[400];
    join_names(names, sizeof names, array, count, stride, name_offset);
    return v_fail(v, DCT_ERR_REFERENCE, field, name, "the name of one of the %s: %s", kind_plural, names);
}

#define V_REF_BODY(v, p, field, wanted)                                                                \
    v_ref(v, field, wanted, (p)->bodies, (p)->body_count, sizeof(dct_body_def), offsetof(dct_body_def, name), \
          "bodies")

static bool name_char_ok(char c)
{
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_';
}

/// Names become CSV column headers, DCM/CDFX labels, store keys and plot labels, so
/// they are kept to [A-Za-z0-9_], which every one of these formats takes as it is.
static dct_status v_name(const vctx *v, const char *field, const char *name)
{
    for (const char *c = name; *c != '\0'; ++c) {
        if (!name_char_ok(*c)) {
            return v_fail(v, DCT_ERR_VALUE, field, name,
                          "a name of letters, digits and '_' only ([A-Za-z0-9_]+; it becomes part of CSV "
                          "headers and calibration labels)");
        }
    }
    return DCT_OK;
}

/// Names must be unique among the elements of one kind; seq is the sequence's full key
/// path (e.g. "frictions[0].stages"), so the message names the key from the top, with its line.
static dct_status v_unique(vctx *v, const char *seq, const void *array, unsigned count, size_t stride,
                           size_t name_offset)
{
    for (unsigned i = 1; i < count; ++i) {
        const char *ni = *(char *const *)(const void *)((const char *)array + i * stride + name_offset);
        for (unsigned j = 0; j < i; ++j) {
            const char *nj = *(char *const *)(const void *)((const char *)array + j * stride + name_offset);
            if (strcmp(ni, nj) == 0) {
                v_base(v, "%s[%u]", seq, i);
                return v_fail(v, DCT_ERR_VALUE, "name", ni, "a unique name (already used by %s[%u])", seq, j);
            }
        }
    }
    return DCT_OK;
}

static dct_status v_signal(vctx *v, const dct_signal_def *s)
{
    // v->base is the signal's path.
    TRY(v_finite(v, "amplitude", s->amplitude));
    TRY(v_nonneg(v, "frequency_hz", s->frequency_hz));
    TRY(v_within(v, "frequency_hz", s->frequency_hz, 0.0, SIGNAL_MAX_FREQUENCY_HZ, RESOLVABLE));
    TRY(v_finite(v, "phase_rad", s->phase_rad));
    TRY(v_finite(v, "offset", s->offset));
    TRY(v_finite(v, "start_time_s", s->start_time_s));
    return DCT_OK;
}

static dct_status v_bodies(vctx *v, const dct_problem *p)
{
    for (unsigned i = 0; i < p->body_count; ++i) {
        const dct_body_def *b = &p->bodies[i];
        v_base(v, "bodies[%u]", i);
        TRY(v_name(v, "name", b->name));
        TRY(v_positive(v, "inertia_kgm2", b->inertia_kgm2));
        TRY(v_within(v, "inertia_kgm2", b->inertia_kgm2, 1e-6, 1e4, PLAUSIBLE));
        TRY(v_nonneg(v, "mass_kg", b->mass_kg));
        TRY(v_within(v, "mass_kg", b->mass_kg, 0.0, 1e4, PLAUSIBLE));
        if (b->mass_kg > 0.0) {
            if (!v_has(v, "bearing_stiffness_n_per_m")) {
                return v_missing(v, "bearing_stiffness_n_per_m", "a number > 0 (required when mass_kg > 0)");
            }
            TRY(v_positive(v, "bearing_stiffness_n_per_m", b->bearing_stiffness_n_per_m));
        } else {
            TRY(v_nonneg(v, "bearing_stiffness_n_per_m", b->bearing_stiffness_n_per_m));
        }
        TRY(v_nonneg(v, "bearing_damping_ns_per_m", b->bearing_damping_ns_per_m));
        TRY(v_within(v, "initial_speed_radps", b->initial_speed_radps, -1e4, 1e4, PLAUSIBLE));
    }
    return v_unique(v, "bodies", p->bodies, p->body_count, sizeof(dct_body_def), offsetof(dct_body_def, name));
}

static dct_status v_two_bodies(vctx *v, const dct_problem *p, const char *from_key, const char *from,
                               const char *to_key, const char *to)
{
    TRY(V_REF_BODY(v, p, from_key, from));
    TRY(V_REF_BODY(v, p, to_key, to));
    if (strcmp(from, to) == 0) {
        return v_fail(v, DCT_ERR_VALUE, to_key, to, "a body other than %s '%s'", from_key, from);
    }
    return DCT_OK;
}

static dct_status v_shafts(vctx *v, const dct_problem *p)
{
    for (unsigned i = 0; i < p->shaft_count; ++i) {
        const dct_shaft_def *s = &p->shafts[i];
        v_base(v, "shafts[%u]", i);
        TRY(v_name(v, "name", s->name));
        TRY(v_two_bodies(v, p, "from", s->from, "to", s->to));
        TRY(v_positive(v, "stiffness_nm_per_rad", s->stiffness_nm_per_rad));
        TRY(v_nonneg(v, "damping_nms_per_rad", s->damping_nms_per_rad));
    }
    return v_unique(v, "shafts", p->shafts, p->shaft_count, sizeof(dct_shaft_def), offsetof(dct_shaft_def, name));
}

static dct_status v_frictions(vctx *v, const dct_problem *p)
{
    for (unsigned i = 0; i < p->friction_count; ++i) {
        const dct_friction_def *f = &p->frictions[i];
        v_base(v, "frictions[%u]", i);
        TRY(v_name(v, "name", f->name));
        TRY(v_range(v, "peak", f->peak, B_CLOSED, 1.0, B_NONE, 0.0));
        TRY(v_range(v, "mu_min", f->mu_min, B_CLOSED, 0.0, B_OPEN, 1.0));
        for (unsigned s = 0; s < f->stage_count; ++s) {
            const dct_friction_stage_def *st = &f->stages[s];
            v_base(v, "frictions[%u].stages[%u]", i, s);
            TRY(v_name(v, "name", st->name));
            TRY(v_nonneg(v, "life_start_km", st->life_start_km));
            TRY(v_range_note(v, "life_end_km", st->life_end_km, B_OPEN, st->life_start_km, B_NONE, 0.0,
                             "after life_start_km"));
            if (s > 0 && st->life_start_km < f->stages[s - 1].life_end_km) {
                return v_fail(v, DCT_ERR_VALUE, "life_start_km", NULL,
                              ">= %g, the life_end_km of stages[%u] (stages in life order, not overlapping)",
                              f->stages[s - 1].life_end_km, s - 1);
            }
            TRY(v_range(v, "mu_s", st->mu_s, B_OPEN, 0.0, B_CLOSED, 1.0));
            TRY(v_range_note(v, "mu_k", st->mu_k, B_OPEN, 0.0, B_CLOSED, st->mu_s, "at most mu_s"));
            TRY(v_finite(v, "k_per_mps", st->k_per_mps));
            TRY(v_nonneg(v, "alpha_s_per_m", st->alpha_s_per_m));
            if (f->mu_min >= st->mu_s) {
                v_base(v, "frictions[%u]", i);
                return v_fail(v, DCT_ERR_VALUE, "mu_min", NULL, "< mu_s of stages[%u] (%g)", s, st->mu_s);
            }
        }
        char stages_path[48];
        snprintf(stages_path, sizeof stages_path, "frictions[%u].stages", i);
        TRY(v_unique(v, stages_path, f->stages, f->stage_count, sizeof(dct_friction_stage_def),
                     offsetof(dct_friction_stage_def, name)));
    }
    return v_unique(v, "frictions", p->frictions, p->friction_count, sizeof(dct_friction_def),
                    offsetof(dct_friction_def, name));
}

/// R' of eq. (9): the mean friction radius of an annular lining, uniform wear.
static double mean_friction_radius_m(double outer_m, double inner_m)
{
    return 2.0 * (outer_m * outer_m * outer_m - inner_m * inner_m * inner_m) /
           (3.0 * (outer_m * outer_m - inner_m * inner_m));
}

static dct_status v_clutch(vctx *v, const dct_problem *p, dct_clutch_def *c)
{
    TRY(v_name(v, "name", c->name));
    TRY(v_two_bodies(v, p, "from", c->from, "to", c->to));
    TRY(v_ref(v, "friction", c->friction, p->frictions, p->friction_count, sizeof(dct_friction_def),
              offsetof(dct_friction_def, name), "frictions"));
    TRY(v_positive(v, "lock_tolerance_radps", c->lock_tolerance_radps));
    if (c->actuation == DCT_ACTUATION_PRESSURE) {
        static const char *const required[] = {"lining_outer_radius_m", "lining_inner_radius_m", "friction_faces",
                                               "piston_outer_radius_m", "piston_inner_radius_m"};
        for (size_t k = 0; k < sizeof required / sizeof required[0]; ++k) {
            if (!v_has(v, required[k])) {
                return v_missing(v, required[k], "a value (required when actuation is pressure)");
            }
        }
        TRY(v_positive(v, "lining_inner_radius_m", c->lining_inner_radius_m));
        if (!(c->lining_inner_radius_m < c->lining_outer_radius_m)) {
            return v_fail(v, DCT_ERR_VALUE, "lining_inner_radius_m", NULL, "< lining_outer_radius_m (%g)",
                          c->lining_outer_radius_m);
        }
        TRY(v_within(v, "lining_outer_radius_m", c->lining_outer_radius_m, 0.0, 1.0, PLAUSIBLE));
        if (c->friction_faces < 1) {
            return v_fail(v, DCT_ERR_VALUE, "friction_faces", NULL, ">= 1");
        }
        if (c->friction_faces > 100) {
            return v_fail(v, DCT_ERR_VALUE, "friction_faces", NULL, "<= 100 (%s)", PLAUSIBLE);
        }
        TRY(v_nonneg(v, "piston_inner_radius_m", c->piston_inner_radius_m));
        if (!(c->piston_inner_radius_m < c->piston_outer_radius_m)) {
            return v_fail(v, DCT_ERR_VALUE, "piston_inner_radius_m", NULL, "< piston_outer_radius_m (%g)",
                          c->piston_outer_radius_m);
        }
        TRY(v_within(v, "piston_outer_radius_m", c->piston_outer_radius_m, 0.0, 1.0, PLAUSIBLE));
        TRY(v_positive(v, "max_line_pressure_bar", c->max_line_pressure_bar));
        TRY(v_within(v, "max_line_pressure_bar", c->max_line_pressure_bar, 0.0, 1000.0, PLAUSIBLE));
        TRY(v_range_note(v, "kiss_point_bar", c->kiss_point_bar, B_CLOSED, 0.0, B_OPEN, c->max_line_pressure_bar,
                         "below max_line_pressure_bar"));
        if (v_has(v, "torque_arm_m")) {
            TRY(v_positive(v, "torque_arm_m", c->torque_arm_m));
        } else {
            c->torque_arm_m = mean_friction_radius_m(c->lining_outer_radius_m, c->lining_inner_radius_m) *
                              (double)c->friction_faces;
            if (!(isfinite(c->torque_arm_m) && c->torque_arm_m > 0.0)) {
                char shown[64];
                snprintf(shown, sizeof shown, "%.9g (computed)", c->torque_arm_m);
                return v_fail(v, DCT_ERR_VALUE, "torque_arm_m", shown, "a finite value > 0 from the geometry");
            }
        }
    } else {
        static const char *const required[] = {"torque_arm_m", "max_normal_force_n", "force_signal"};
        for (size_t k = 0; k < sizeof required / sizeof required[0]; ++k) {
            if (!v_has(v, required[k])) {
                return v_missing(v, required[k], "a value (required when actuation is force)");
            }
        }
        TRY(v_positive(v, "torque_arm_m", c->torque_arm_m));
        TRY(v_positive(v, "max_normal_force_n", c->max_normal_force_n));
        char base[PATH_CAP];
        memcpy(base, v->base, sizeof base);
        v_base(v, "%s.force_signal", base);
        TRY(v_signal(v, &c->force_signal));
        memcpy(v->base, base, sizeof base);
    }
    return DCT_OK;
}

static dct_status v_clutches(vctx *v, dct_problem *p)
{
    if (p->clutch_count > PROBLEM_MAX_CLUTCHES) { // the schema caps it already; a second guard
        v->base[0] = '\0';
        return v_fail(v, DCT_ERR_VALUE, "clutches", NULL, "at most %d clutches", PROBLEM_MAX_CLUTCHES);
    }
    for (unsigned i = 0; i < p->clutch_count; ++i) {
        v_base(v, "clutches[%u]", i);
        TRY(v_clutch(v, p, &p->clutches[i]));
    }
    return v_unique(v, "clutches", p->clutches, p->clutch_count, sizeof(dct_clutch_def),
                    offsetof(dct_clutch_def, name));
}

static dct_status v_meshes(vctx *v, const dct_problem *p)
{
    for (unsigned i = 0; i < p->mesh_count; ++i) {
        const dct_mesh_def *m = &p->meshes[i];
        v_base(v, "meshes[%u]", i);
        TRY(v_name(v, "name", m->name));
        TRY(v_two_bodies(v, p, "driver", m->driver, "driven", m->driven));
        if (m->driver_teeth < 5) {
            return v_fail(v, DCT_ERR_VALUE, "driver_teeth", NULL, ">= 5 teeth");
        }
        if (m->driven_teeth < 5) {
            return v_fail(v, DCT_ERR_VALUE, "driven_teeth", NULL, ">= 5 teeth");
        }
        if (m->driver_teeth > MESH_MAX_TEETH || m->driven_teeth > MESH_MAX_TEETH) {
            return v_fail(v, DCT_ERR_VALUE, m->driver_teeth > MESH_MAX_TEETH ? "driver_teeth" : "driven_teeth", NULL,
                          "<= %d teeth (%s)", MESH_MAX_TEETH, PLAUSIBLE);
        }
        TRY(v_positive(v, "normal_module_mm", m->normal_module_mm));
        TRY(v_within(v, "normal_module_mm", m->normal_module_mm, 0.0, 100.0, PLAUSIBLE));
        TRY(v_range(v, "pressure_angle_deg", m->pressure_angle_deg, B_OPEN, 10.0, B_OPEN, 30.0));
        if (m->contact_ratio != 0.0) {
            if (!(m->contact_ratio > 1.0 && m->contact_ratio < 2.0)) {
                return v_fail(v, DCT_ERR_VALUE, "contact_ratio", NULL,
                              "0 (computed from the involute geometry) or a value in (1, 2)");
            }
        } else {
            // The model needs 1 < eps < 2 (one or two pairs in contact): check the computed one now.
            double eps = dct_mesh_contact_ratio(m->driver_teeth, m->driven_teeth, m->normal_module_mm,
                                                m->pressure_angle_deg);
            if (!(eps > 1.0 && eps < 2.0)) {
                char shown[64];
                snprintf(shown, sizeof shown, "%.4g (computed)", eps);
                return v_fail(v, DCT_ERR_VALUE, "contact_ratio", shown,
                              "a contact ratio in (1, 2) from the teeth, normal_module_mm and pressure_angle_deg "
                              "(or give contact_ratio)");
            }
        }
        TRY(v_positive(v, "single_pair_stiffness_n_per_m", m->single_pair_stiffness_n_per_m));
        TRY(v_range_note(v, "double_pair_stiffness_n_per_m", m->double_pair_stiffness_n_per_m, B_CLOSED,
                         m->single_pair_stiffness_n_per_m, B_NONE, 0.0, "at least single_pair_stiffness_n_per_m"));
        TRY(v_range(v, "damping_ratio", m->damping_ratio, B_CLOSED, 0.0, B_OPEN, 1.0));
        TRY(v_finite(v, "line_of_action_angle_deg", m->line_of_action_angle_deg));
        if (m->harmonics < 1 || m->harmonics > PROBLEM_MAX_HARMONICS) {
            char shown[32];
            snprintf(shown, sizeof shown, "%u", m->harmonics);
            return v_fail(v, DCT_ERR_VALUE, "harmonics", shown, "a value in [1, %d]", PROBLEM_MAX_HARMONICS);
        }
        if (m->te_phase_count != m->te_amplitude_count) {
            char shown[48];
            snprintf(shown, sizeof shown, "%u values", m->te_phase_count);
            return v_fail(v, DCT_ERR_VALUE, "te_phase_rad", shown,
                          "as many values as te_amplitude_m (%u)", m->te_amplitude_count);
        }
        if (m->te_amplitude_count > m->harmonics) {
            char shown[48];
            snprintf(shown, sizeof shown, "%u values", m->te_amplitude_count);
            return v_fail(v, DCT_ERR_VALUE, "te_amplitude_m", shown, "at most harmonics (%u) values",
                          m->harmonics);
        }
        for (unsigned k = 0; k < m->te_amplitude_count; ++k) {
            char field[48];
            snprintf(field, sizeof field, "te_amplitude_m[%u]", k);
            TRY(v_nonneg(v, field, m->te_amplitude_m[k]));
            snprintf(field, sizeof field, "te_phase_rad[%u]", k);
            TRY(v_finite(v, field, m->te_phase_rad[k]));
        }
    }
    return v_unique(v, "meshes", p->meshes, p->mesh_count, sizeof(dct_mesh_def), offsetof(dct_mesh_def, name));
}

/// values[] strictly increasing (or non-decreasing), each within [lo, hi].
static dct_status v_axis(const vctx *v, const char *key, const double *values, unsigned count, bool strict,
                         bound lo_kind, double lo, bound hi_kind, double hi)
{
    for (unsigned k = 0; k < count; ++k) {
        char field[96];
        snprintf(field, sizeof field, "%s[%u]", key, k);
        TRY(v_range(v, field, values[k], lo_kind, lo, hi_kind, hi));
        if (k > 0 && (strict ? !(values[k] > values[k - 1]) : !(values[k] >= values[k - 1]))) {
            return v_fail(v, DCT_ERR_VALUE, field, NULL, "%s %g, the value of %s[%u] (%s)", strict ? ">" : ">=",
                          values[k - 1], key, k - 1, strict ? "strictly increasing" : "non-decreasing");
        }
    }
    return DCT_OK;
}

static dct_status v_engine(vctx *v, const dct_problem *p)
{
    const dct_engine_def *e = p->engine;
    if (e == NULL) {
        return DCT_OK;
    }
    v_base(v, "engine");
    TRY(V_REF_BODY(v, p, "body", e->body));
    TRY(v_axis(v, "speed_axis_rpm", e->speed_axis_rpm, e->speed_axis_count, true, B_CLOSED, 0.0, B_NONE, 0.0));
    for (unsigned r = 0; r < e->map_count; ++r) {
        const dct_engine_map_row *row = &e->map[r];
        v_base(v, "engine.map[%u]", r);
        TRY(v_range(v, "throttle", row->throttle, B_CLOSED, 0.0, B_CLOSED, 1.0));
        if (r > 0 && !(row->throttle > e->map[r - 1].throttle)) {
            return v_fail(v, DCT_ERR_VALUE, "throttle", NULL,
                          "> %g, the throttle of map[%u] (rows strictly increasing in throttle)",
                          e->map[r - 1].throttle, r - 1);
        }
        if (row->torque_count != e->speed_axis_count) {
            char shown[48];
            snprintf(shown, sizeof shown, "%u values", row->torque_count);
            return v_fail(v, DCT_ERR_VALUE, "torque_nm", shown, "%u values, one per speed_axis_rpm point",
                          e->speed_axis_count);
        }
        for (unsigned k = 0; k < row->torque_count; ++k) {
            char field[48];
            snprintf(field, sizeof field, "torque_nm[%u]", k);
            TRY(v_finite(v, field, row->torque_nm[k]));
        }
    }
    v_base(v, "engine");
    TRY(v_positive(v, "torque_time_constant_s", e->torque_time_constant_s));
    TRY(v_within(v, "torque_time_constant_s", e->torque_time_constant_s, 1e-5, 10.0, RESOLVABLE));
    const dct_intervention_def *iv = &e->intervention;
    v_base(v, "engine.intervention");
    TRY(v_nonneg(v, "kp_nm_per_radps", iv->kp_nm_per_radps));
    TRY(v_nonneg(v, "ki_nm_per_rad", iv->ki_nm_per_rad));
    TRY(v_nonneg(v, "kd_nms2_per_rad", iv->kd_nms2_per_rad));
    TRY(v_nonneg(v, "max_reduction_nm", iv->max_reduction_nm));
    if (iv->enabled) {
        if (!v_has(v, "max_reduction_nm")) {
            return v_missing(v, "max_reduction_nm", "a number >= 0 (required when the intervention is enabled)");
        }
        if (!v_has(v, "sync_time_s")) {
            return v_missing(v, "sync_time_s", "a number > 0 (required when the intervention is enabled)");
        }
    }
    if (iv->enabled || v_has(v, "sync_time_s")) {
        TRY(v_positive(v, "sync_time_s", iv->sync_time_s));
        TRY(v_within(v, "sync_time_s", iv->sync_time_s, 0.0, PROBLEM_MAX_DURATION_S, RESOLVABLE));
    }
    return DCT_OK;
}

static dct_status v_torque_sources(vctx *v, const dct_problem *p)
{
    for (unsigned i = 0; i < p->torque_source_count; ++i) {
        const dct_torque_source_def *t = &p->torque_sources[i];
        v_base(v, "torque_sources[%u]", i);
        TRY(v_name(v, "name", t->name));
        TRY(V_REF_BODY(v, p, "body", t->body));
        v_base(v, "torque_sources[%u].signal", i);
        TRY(v_signal(v, &t->signal));
    }
    return v_unique(v, "torque_sources", p->torque_sources, p->torque_source_count, sizeof(dct_torque_source_def),
                    offsetof(dct_torque_source_def, name));
}

static dct_status v_vehicle(vctx *v, const dct_problem *p)
{
    const dct_vehicle_def *w = p->vehicle;
    if (w == NULL) {
        return DCT_OK;
    }
    v_base(v, "vehicle");
    TRY(V_REF_BODY(v, p, "body", w->body));
    TRY(v_positive(v, "mass_kg", w->mass_kg));
    TRY(v_within(v, "mass_kg", w->mass_kg, 0.0, 1e5, PLAUSIBLE));
    TRY(v_positive(v, "wheel_radius_m", w->wheel_radius_m));
    TRY(v_within(v, "wheel_radius_m", w->wheel_radius_m, 0.0, 2.0, PLAUSIBLE));
    TRY(v_nonneg(v, "drag_coefficient", w->drag_coefficient));
    TRY(v_nonneg(v, "frontal_area_m2", w->frontal_area_m2));
    TRY(v_nonneg(v, "air_density_kg_m3", w->air_density_kg_m3));
    TRY(v_nonneg(v, "rolling_resistance_coefficient", w->rolling_resistance_coefficient));
    TRY(v_range(v, "road_grade_rad", w->road_grade_rad, B_OPEN, -0.5, B_OPEN, 0.5));
    TRY(v_positive(v, "gravity_m_s2", w->gravity_m_s2));
    TRY(v_within(v, "gravity_m_s2", w->gravity_m_s2, 0.0, 100.0, PLAUSIBLE));
    return DCT_OK;
}

/// min < max, nominal and the three levels within [min, max], levels non-decreasing.
static dct_status v_control_range(vctx *v, const dct_control_range *r)
{
    TRY(v_finite(v, "min", r->min));
    TRY(v_range_note(v, "max", r->max, B_OPEN, r->min, B_NONE, 0.0, "above min"));
    TRY(v_range_note(v, "nominal", r->nominal, B_CLOSED, r->min, B_CLOSED, r->max, "within [min, max]"));
    if (r->level_count != 3) {
        return v_fail(v, DCT_ERR_VALUE, "levels", NULL, "3 levels");
    }
    return v_axis(v, "levels", r->levels, r->level_count, false, B_CLOSED, r->min, B_CLOSED, r->max);
}

static dct_status v_shift(vctx *v, const dct_problem *p)
{
    const dct_shift_def *s = p->shift;
    if (s == NULL) {
        return DCT_OK;
    }
    v_base(v, "shift");
    TRY(v_name(v, "from_gear", s->from_gear));
    TRY(v_name(v, "to_gear", s->to_gear));
    static const size_t stride = sizeof(dct_clutch_def), off = offsetof(dct_clutch_def, name);
    TRY(v_ref(v, "off_going_clutch", s->off_going_clutch, p->clutches, p->clutch_count, stride, off, "clutches"));
    TRY(v_ref(v, "on_coming_clutch", s->on_coming_clutch, p->clutches, p->clutch_count, stride, off, "clutches"));
    if (strcmp(s->off_going_clutch, s->on_coming_clutch) == 0) {
        return v_fail(v, DCT_ERR_VALUE, "on_coming_clutch", s->on_coming_clutch,
                      "a clutch other than the off_going_clutch");
    }
    const dct_clutch_def *off_going = &p->clutches[NAME_INDEX(p->clutches, p->clutch_count, dct_clutch_def,
                                                               s->off_going_clutch)];
    const dct_clutch_def *on_coming = &p->clutches[NAME_INDEX(p->clutches, p->clutch_count, dct_clutch_def,
                                                               s->on_coming_clutch)];
    if (off_going->actuation != DCT_ACTUATION_PRESSURE) {
        return v_fail(v, DCT_ERR_VALUE, "off_going_clutch", s->off_going_clutch,
                      "a clutch with actuation: pressure (the shift controller commands pressures)");
    }
    if (on_coming->actuation != DCT_ACTUATION_PRESSURE) {
        return v_fail(v, DCT_ERR_VALUE, "on_coming_clutch", s->on_coming_clutch,
                      "a clutch with actuation: pressure (the shift controller commands pressures)");
    }
    if (s->schedule_speed_count != s->schedule_throttle_count) {
        char shown[48];
        snprintf(shown, sizeof shown, "%u values", s->schedule_speed_count);
        return v_fail(v, DCT_ERR_VALUE, "schedule_speed_kmh", shown, "as many values as schedule_throttle (%u)",
                      s->schedule_throttle_count);
    }
    TRY(v_axis(v, "schedule_throttle", s->schedule_throttle, s->schedule_throttle_count, true, B_CLOSED, 0.0,
               B_CLOSED, 1.0));
    // An upshift at standstill never comes: the command fires when the speed rises through it.
    TRY(v_axis(v, "schedule_speed_kmh", s->schedule_speed_kmh, s->schedule_speed_count, false, B_OPEN, 0.0,
               B_CLOSED, MAX_VEHICLE_SPEED_KMH));
    TRY(v_range(v, "throttle", s->throttle, B_CLOSED, 0.0, B_CLOSED, 1.0));
    TRY(v_range_note(v, "holding_pressure_bar", s->holding_pressure_bar, B_OPEN, off_going->kiss_point_bar,
                     B_CLOSED, off_going->max_line_pressure_bar,
                     "above the off-going kiss_point_bar, at most its max_line_pressure_bar"));
    TRY(v_range(v, "off_going_step_margin", s->off_going_step_margin, B_CLOSED, 1.0, B_NONE, 0.0));
    TRY(v_positive(v, "off_going_release_rate_bar_per_s", s->off_going_release_rate_bar_per_s));
    TRY(v_range_note(v, "fill_pressure_bar", s->fill_pressure_bar, B_OPEN, 0.0, B_CLOSED,
                     on_coming->max_line_pressure_bar, "at most the on-coming max_line_pressure_bar"));
    TRY(v_positive(v, "fill_time_s", s->fill_time_s));
    TRY(v_within(v, "fill_time_s", s->fill_time_s, 0.0, PROBLEM_MAX_DURATION_S, RESOLVABLE));
    TRY(v_nonneg(v, "settle_time_s", s->settle_time_s));
    TRY(v_within(v, "settle_time_s", s->settle_time_s, 0.0, PROBLEM_MAX_DURATION_S, RESOLVABLE));
    TRY(v_nonneg(v, "post_shift_time_s", s->post_shift_time_s));
    TRY(v_within(v, "post_shift_time_s", s->post_shift_time_s, 0.0, PROBLEM_MAX_DURATION_S, RESOLVABLE));
    TRY(v_positive(v, "max_shift_time_s", s->max_shift_time_s));
    TRY(v_within(v, "max_shift_time_s", s->max_shift_time_s, 0.0, PROBLEM_MAX_DURATION_S, RESOLVABLE));

    v_base(v, "shift.rise_rate_bar_per_s");
    TRY(v_positive(v, "min", s->rise_rate_bar_per_s.min));
    TRY(v_control_range(v, &s->rise_rate_bar_per_s));

    v_base(v, "shift.max_pressure_bar");
    const dct_control_range *mp = &s->max_pressure_bar;
    TRY(v_range_note(v, "min", mp->min, B_OPEN, on_coming->kiss_point_bar, B_NONE, 0.0,
                     "above the on-coming kiss_point_bar"));
    TRY(v_control_range(v, mp));
    if (mp->max > on_coming->max_line_pressure_bar) {
        return v_fail(v, DCT_ERR_VALUE, "max", NULL, "<= %g, the max_line_pressure_bar of on-coming clutch '%s'",
                      on_coming->max_line_pressure_bar, on_coming->name);
    }
    return DCT_OK;
}

/// Longest simulated time of a run: the shift's settle time (4x, the longest pre-shift run
/// the schedule start allows), its give-up time and the post-shift window after the latest
/// synchronisation (the simulator runs all of it, src/sim.c); solver.end_time_s without a shift.
static double simulated_time_s(const dct_problem *p)
{
    return p->shift != NULL ? dct_problem_longest_run_s(p) : p->solver.end_time_s;
}

static dct_status v_initial(vctx *v, const dct_problem *p)
{
    v_base(v, "initial");
    if (p->initial.mode == DCT_INITIAL_FROM_SCHEDULE && (p->shift == NULL || p->vehicle == NULL)) {
        return v_fail(v, DCT_ERR_VALUE, "mode", "from_schedule",
                      "explicit (from_schedule needs both a shift and a vehicle section)");
    }
    TRY(v_nonneg(v, "vehicle_speed_kmh", p->initial.vehicle_speed_kmh));
    TRY(v_within(v, "vehicle_speed_kmh", p->initial.vehicle_speed_kmh, 0.0, MAX_VEHICLE_SPEED_KMH, PLAUSIBLE));
    if (p->initial.mode == DCT_INITIAL_FROM_SCHEDULE && p->initial.vehicle_speed_kmh == 0.0 &&
        p->shift->settle_time_s == 0.0) {
        // The derived start is the upshift speed itself, and the command fires only when
        // the speed rises through it.
        v_base(v, "shift");
        return v_fail(v, DCT_ERR_VALUE, "settle_time_s", "0 (default)",
                      "> 0 with initial.mode from_schedule (the run would start at the upshift speed, "
                      "and the shift command fires only when the speed rises through it)");
    }
    if (p->initial.mode == DCT_INITIAL_FROM_SCHEDULE && p->initial.vehicle_speed_kmh > 0.0) {
        // The shift command fires when the speed rises through the upshift speed.
        double upshift = dct_problem_upshift_speed_kmh(p);
        TRY(v_range_note(v, "vehicle_speed_kmh", p->initial.vehicle_speed_kmh, B_CLOSED, 0.0, B_OPEN, upshift,
                         "below the upshift speed of shift.schedule_speed_kmh at shift.throttle"));
    }
    return DCT_OK;
}

static dct_status v_solver(vctx *v, const dct_problem *p)
{
    const dct_solver_def *s = &p->solver;
    v_base(v, "solver");
    // Lower bounds on tolerances and time scales bound the number of integrator steps.
    TRY(v_range(v, "rtol", s->rtol, B_OPEN, 0.0, B_CLOSED, 1e-2));
    TRY(v_within(v, "rtol", s->rtol, 1e-12, 1e-2, RESOLVABLE));
    TRY(v_positive(v, "atol_angle_rad", s->atol_angle_rad));
    TRY(v_within(v, "atol_angle_rad", s->atol_angle_rad, 1e-15, 1.0, RESOLVABLE));
    TRY(v_positive(v, "atol_speed_radps", s->atol_speed_radps));
    TRY(v_within(v, "atol_speed_radps", s->atol_speed_radps, 1e-15, 1.0, RESOLVABLE));
    TRY(v_positive(v, "atol_displacement_m", s->atol_displacement_m));
    TRY(v_within(v, "atol_displacement_m", s->atol_displacement_m, 1e-15, 1.0, RESOLVABLE));
    TRY(v_positive(v, "output_interval_s", s->output_interval_s));
    TRY(v_within(v, "output_interval_s", s->output_interval_s, 1e-6, 1.0, RESOLVABLE));
    TRY(v_positive(v, "end_time_s", s->end_time_s));
    TRY(v_within(v, "end_time_s", s->end_time_s, 0.0, PROBLEM_MAX_END_TIME_S, RESOLVABLE));
    if (s->max_steps <= 0) {
        return v_fail(v, DCT_ERR_VALUE, "max_steps", NULL, "> 0");
    }
    if (s->max_steps > SOLVER_MAX_STEPS) {
        return v_fail(v, DCT_ERR_VALUE, "max_steps", NULL, "<= %ld (%s)", SOLVER_MAX_STEPS, RESOLVABLE);
    }
    TRY(v_positive(v, "lock_stabilisation_s", s->lock_stabilisation_s));
    TRY(v_within(v, "lock_stabilisation_s", s->lock_stabilisation_s, 1e-6, 1.0, RESOLVABLE));
    if (s->max_order > 12 || ((s->integrator_full == DCT_INTEGRATOR_BDF || s->integrator_fast == DCT_INTEGRATOR_BDF) &&
                              s->max_order > 5)) {
        return v_fail(v, DCT_ERR_VALUE, "max_order", NULL, "0 (default) or 1..12 for Adams, 1..5 when BDF is used");
    }
    // The trace keeps one row per output interval of the simulated time.
    double rows = simulated_time_s(p) / s->output_interval_s;
    if (rows > (double)DCT_PROBLEM_MAX_TRACE_ROWS) {
        return v_fail(v, DCT_ERR_VALUE, "output_interval_s", NULL,
                      ">= %g s: %s %g s of simulated time would give %.3g trace rows, at most %d are kept",
                      simulated_time_s(p) / (double)DCT_PROBLEM_MAX_TRACE_ROWS,
                      p->shift != NULL ? "4 x shift.settle_time_s + shift.max_shift_time_s + shift.post_shift_time_s ="
                                      : "end_time_s =",
                      simulated_time_s(p), rows, DCT_PROBLEM_MAX_TRACE_ROWS);
    }
    return DCT_OK;
}

static dct_status v_metrics(vctx *v, const dct_problem *p)
{
    const dct_metrics_def *m = &p->metrics;
    v_base(v, "metrics");
    TRY(v_nonneg(v, "stick_slip_hysteresis_radps", m->stick_slip_hysteresis_radps));
    TRY(v_positive(v, "sensor_sample_hz", m->sensor_sample_hz));
    TRY(v_within(v, "sensor_sample_hz", m->sensor_sample_hz, 1.0, 1e5, RESOLVABLE));
    TRY(v_range_note(v, "sensor_cutoff_hz", m->sensor_cutoff_hz, B_OPEN, 0.0, B_OPEN, 0.5 * m->sensor_sample_hz,
                     "below half of sensor_sample_hz"));
    TRY(v_positive(v, "engagements_per_km", m->engagements_per_km));
    // --life-engagements N is divided by it.
    TRY(v_within(v, "engagements_per_km", m->engagements_per_km, 1e-3, 1e3, PLAUSIBLE));
    return DCT_OK;
}

static bool ascii_letter(char c)
{
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z');
}

/// [A-Za-z][A-Za-z0-9_]*: the prefix starts C-identifier-like names in DCM and CDFX files.
static bool table_prefix_ok(const char *s)
{
    if (!ascii_letter(s[0])) {
        return false;
    }
    for (const char *c = s + 1; *c != '\0'; ++c) {
        if (!ascii_letter(*c) && !is_digit(*c) && *c != '_') {
            return false;
        }
    }
    return true;
}

/// Only the method family is checked here; the NLopt algorithm after "nlopt:" is
/// checked by the search module, which knows NLopt's names.
static bool calibration_method_ok(const char *m)
{
    static const char nlopt_prefix[] = "nlopt:";
    return strcmp(m, "grid") == 0 || strcmp(m, "grid:levels") == 0 || strcmp(m, "ipopt") == 0 || strcmp(m, "nlopt") == 0 ||
           (strncmp(m, nlopt_prefix, sizeof nlopt_prefix - 1) == 0 && m[sizeof nlopt_prefix - 1] != '\0');
}

static dct_status v_calibration(vctx *v, const dct_problem *p)
{
    const dct_calibration_def *c = &p->calibration;

    const dct_calibration_weights *w = &c->weights;
    v_base(v, "calibration.weights");
    // cost = sum of weight * metric / reference: bounding both keeps every cost finite
    // (each weight / reference at most 1e9) and every term meaningful (docs/problem-format.md).
    static const char *const weight_keys[] = {"hub_speed_std", "stick_slip", "friction_loss", "shift_time"};
    const double weights[] = {w->hub_speed_std, w->stick_slip, w->friction_loss, w->shift_time};
    for (unsigned k = 0; k < 4; ++k) {
        TRY(v_nonneg(v, weight_keys[k], weights[k]));
        TRY(v_within(v, weight_keys[k], weights[k], 0.0, CALIBRATION_MAX_WEIGHT, COST_FINITE));
    }
    if (w->hub_speed_std == 0.0 && w->stick_slip == 0.0 && w->friction_loss == 0.0 && w->shift_time == 0.0) {
        return v_fail(v, DCT_ERR_VALUE, "", NULL,
                      "at least one weight > 0 (hub_speed_std, stick_slip, friction_loss and shift_time are all 0)");
    }

    const dct_calibration_reference *r = &c->reference;
    v_base(v, "calibration.reference");
    TRY(v_positive(v, "hub_speed_std_rpm", r->hub_speed_std_rpm));
    TRY(v_within(v, "hub_speed_std_rpm", r->hub_speed_std_rpm, CALIBRATION_MIN_REFERENCE, 1e4, COST_FINITE));
    TRY(v_positive(v, "stick_slip_count", r->stick_slip_count));
    TRY(v_within(v, "stick_slip_count", r->stick_slip_count, CALIBRATION_MIN_REFERENCE, 1e4, COST_FINITE));
    TRY(v_positive(v, "friction_loss_J", r->friction_loss_J));
    TRY(v_within(v, "friction_loss_J", r->friction_loss_J, CALIBRATION_MIN_REFERENCE, 1e9, COST_FINITE));
    TRY(v_positive(v, "shift_time_s", r->shift_time_s));
    TRY(v_within(v, "shift_time_s", r->shift_time_s, CALIBRATION_MIN_REFERENCE, PROBLEM_MAX_DURATION_S, COST_FINITE));

    const dct_calibration_limits *l = &c->limits;
    v_base(v, "calibration.limits");
    // The limits also scale the constraints (g / limit): a tiny one would make them infinite.
    TRY(v_positive(v, "max_friction_loss_J", l->max_friction_loss_J));
    TRY(v_within(v, "max_friction_loss_J", l->max_friction_loss_J, CALIBRATION_MIN_REFERENCE, 1e9, COST_FINITE));
    if (p->shift != NULL) {
        // A limit above the simulator's give-up time could never be tested.
        TRY(v_range_note(v, "max_shift_time_s", l->max_shift_time_s, B_OPEN, 0.0, B_CLOSED,
                         p->shift->max_shift_time_s, "at most shift.max_shift_time_s"));
    } else {
        TRY(v_positive(v, "max_shift_time_s", l->max_shift_time_s));
    }
    TRY(v_within(v, "max_shift_time_s", l->max_shift_time_s, CALIBRATION_MIN_REFERENCE, PROBLEM_MAX_DURATION_S,
                 COST_FINITE));

    v_base(v, "calibration");
    if (c->dense_grid_count != 2) { // the schema asks for exactly 2; a second guard
        return v_fail(v, DCT_ERR_VALUE, "dense_grid", NULL, "exactly 2 entries [N, M]");
    }
    for (unsigned k = 0; k < 2; ++k) {
        if (c->dense_grid[k] < CALIBRATION_MIN_GRID || c->dense_grid[k] > CALIBRATION_MAX_GRID) {
            char field[32], shown[32];
            snprintf(field, sizeof field, "dense_grid[%u]", k);
            snprintf(shown, sizeof shown, "%u (default)", c->dense_grid[k]);
            return v_fail(v, DCT_ERR_VALUE, field, shown, "a value in [%d, %d] (grid points along %s)",
                          CALIBRATION_MIN_GRID, CALIBRATION_MAX_GRID, k == 0 ? "the rise rate" : "the max pressure");
        }
    }

    unsigned n = c->life_point_count;
    if (n < CALIBRATION_MIN_LIFE_POINTS || n > DCT_CALIBRATION_MAX_LIFE_POINTS) { // the schema checks it first
        char shown[48];
        snprintf(shown, sizeof shown, "%u values", n);
        return v_fail(v, DCT_ERR_VALUE, "life_points_km", shown, "%d to %d values", CALIBRATION_MIN_LIFE_POINTS,
                      DCT_CALIBRATION_MAX_LIFE_POINTS);
    }
    if (c->life_points_km[0] != 0.0) {
        return v_fail(v, DCT_ERR_VALUE, "life_points_km[0]", NULL, "0 (the life axis starts with a new clutch)");
    }
    TRY(v_axis(v, "life_points_km", c->life_points_km, n, true, B_CLOSED, 0.0, B_NONE, 0.0));
    char last[48];
    snprintf(last, sizeof last, "life_points_km[%u]", n - 1);
    if (c->life_points_km[n - 1] < 300000.0) {
        return v_fail(v, DCT_ERR_VALUE, last, NULL, ">= 300000 (the life axis must reach the end of clutch life)");
    }
    TRY(v_within(v, last, c->life_points_km[n - 1], 0.0, CALIBRATION_MAX_LIFE_KM, PLAUSIBLE));

    if (!calibration_method_ok(c->method)) {
        bool empty_suffix = strcmp(c->method, "nlopt:") == 0;
        return v_fail(v, DCT_ERR_VALUE, "method", c->method, "%s",
                      empty_suffix ? "an NLopt algorithm name after 'nlopt:', e.g. nlopt:LN_BOBYQA"
                                   : "one of grid, grid:levels, ipopt, nlopt or nlopt:<NLopt algorithm name>");
    }
    if (c->max_evaluations < CALIBRATION_MIN_EVALUATIONS || c->max_evaluations > CALIBRATION_MAX_EVALUATIONS) {
        char shown[32];
        snprintf(shown, sizeof shown, "%u (default)", c->max_evaluations);
        return v_fail(v, DCT_ERR_VALUE, "max_evaluations", shown, "a value in [%d, %d]", CALIBRATION_MIN_EVALUATIONS,
                      CALIBRATION_MAX_EVALUATIONS);
    }
    TRY(v_positive(v, "time_limit_s", c->time_limit_s));
    TRY(v_within(v, "time_limit_s", c->time_limit_s, CALIBRATION_MIN_TIME_LIMIT_S, CALIBRATION_MAX_TIME_LIMIT_S,
                 "from 0.01 s, shorter stops before the first evaluation, to a week per life point"));
    // The smooth count divides by the scale squared: a tiny one gives 0/0 at zero slip.
    TRY(v_positive(v, "stick_slip_soft_scale_radps", c->stick_slip_soft_scale_radps));
    TRY(v_within(v, "stick_slip_soft_scale_radps", c->stick_slip_soft_scale_radps, 1e-6, 1e3, COST_FINITE));
    TRY(v_positive(v, "failure_penalty", c->failure_penalty));
    TRY(v_within(v, "failure_penalty", c->failure_penalty, 0.0, CALIBRATION_MAX_PENALTY, COST_FINITE));
    if (!table_prefix_ok(c->table_prefix)) {
        return v_fail(v, DCT_ERR_VALUE, "table_prefix", c->table_prefix,
                      "a name matching [A-Za-z][A-Za-z0-9_]* (it starts every table and label name)");
    }
    return DCT_OK;
}

/// The problem name is also the CDFX SHORT-NAME of the calibrated system: an identifier.
static dct_status v_problem_name(vctx *v, const dct_problem *p)
{
    v->base[0] = '\0';
    TRY(v_name(v, "name", p->name));
    if (!ascii_letter(p->name[0])) {
        return v_fail(v, DCT_ERR_VALUE, "name", p->name,
                      "a name that starts with a letter ([A-Za-z][A-Za-z0-9_]*; it names the calibrated system)");
    }
    return DCT_OK;
}

static dct_status validate(vctx *v, dct_problem *p)
{
    TRY(v_problem_name(v, p));
    TRY(v_bodies(v, p));
    TRY(v_shafts(v, p));
    TRY(v_frictions(v, p));
    TRY(v_clutches(v, p));
    TRY(v_meshes(v, p));
    TRY(v_engine(v, p));
    TRY(v_torque_sources(v, p));
    TRY(v_vehicle(v, p));
    TRY(v_shift(v, p));
    TRY(v_initial(v, p));
    TRY(v_solver(v, p));
    TRY(v_metrics(v, p));
    TRY(v_calibration(v, p));
    return DCT_OK;
}

/* ------------------------------------------------------------------------------ */
/* Public API                                                                      */
/* ------------------------------------------------------------------------------ */

struct dct_problem_keys {
    key_map km;
};

static dct_status read_file(const char *path, unsigned char **buf_out, size_t *len_out, dct_problem_error *err)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        int e = errno;
        return set_error(err, DCT_ERR_IO, path, 0, "cannot open: %s: expected a readable problem file",
                         strerror(e));
    }
    size_t cap = 16384, len = 0;
    unsigned char *buf = malloc(cap);
    if (buf == NULL) {
        fclose(f);
        return set_error(err, DCT_ERR_NOMEM, path, 0, "out of memory reading the file");
    }
    for (;;) {
        if (len == cap) {
            if (cap > (size_t)PROBLEM_MAX_FILE_BYTES) {
                free(buf);
                fclose(f);
                return set_error(err, DCT_ERR_PARSE, path, 0, "file is larger than %d bytes: expected a problem file",
                                 PROBLEM_MAX_FILE_BYTES);
            }
            unsigned char *b = realloc(buf, 2 * cap);
            if (b == NULL) {
                free(buf);
                fclose(f);
                return set_error(err, DCT_ERR_NOMEM, path, 0, "out of memory reading the file");
            }
            buf = b;
            cap *= 2;
        }
        size_t n = fread(buf + len, 1, cap - len, f);
        len += n;
        if (n == 0) {
            break;
        }
    }
    bool failed = ferror(f) != 0;
    int e = errno;
    fclose(f);
    if (failed) {
        free(buf);
        return set_error(err, DCT_ERR_IO, path, 0, "read error: %s: expected a readable problem file", strerror(e));
    }
    if (len > (size_t)PROBLEM_MAX_FILE_BYTES) {
        free(buf);
        return set_error(err, DCT_ERR_PARSE, path, 0, "file is larger than %d bytes: expected a problem file",
                         PROBLEM_MAX_FILE_BYTES);
    }
    *buf_out = buf;
    *len_out = len;
    return DCT_OK;
}

dct_status dct_problem_load(const char *path, dct_problem **out, dct_problem_error *err)
{
    assert(path != NULL && out != NULL);
    dct_problem_error scratch;
    if (err == NULL) {
        err = &scratch;
    }
    *out = NULL;
    err->message[0] = '\0';

    unsigned char *buf = NULL;
    size_t len = 0;
    dct_status st = read_file(path, &buf, &len, err);
    if (st != DCT_OK) {
        return st;
    }
    key_map km = {0};
    dct_problem *p = NULL;
    st = run_prepass(path, buf, len, &km, err);
    if (st == DCT_OK) {
        st = run_cyaml(path, buf, len, &km, &p, err);
    }
    free(buf);
    if (st == DCT_OK) {
        p->source_path = dup_string(path);
        if (p->source_path == NULL) {
            st = set_error(err, DCT_ERR_NOMEM, path, 0, "out of memory");
        }
    }
    if (st == DCT_OK) {
        apply_defaults(p, &km);
        vctx v = {.file = path, .km = &km, .err = err};
        st = validate(&v, p);
    }
    if (st == DCT_OK) {
        // Kept for the messages of faults that only the model or the simulator can see.
        p->keys = malloc(sizeof *p->keys);
        if (p->keys == NULL) {
            st = set_error(err, DCT_ERR_NOMEM, path, 0, "out of memory");
        } else {
            p->keys->km = km;
            memset(&km, 0, sizeof km);
        }
    }
    km_free(&km);
    if (st != DCT_OK) {
        dct_problem_free(p);
        return st;
    }
    *out = p;
    return DCT_OK;
}

void dct_problem_free(dct_problem *problem)
{
    if (problem == NULL) {
        return;
    }
    free(problem->source_path); // not part of the schema, so libcyaml does not know it
    problem->source_path = NULL;
    if (problem->keys != NULL) {
        km_free(&problem->keys->km);
        free(problem->keys);
        problem->keys = NULL;
    }
    cyaml_free(&free_config, &problem_schema, problem, 0);
}

int dct_problem_body_index(const dct_problem *problem, const char *name)
{
    return problem == NULL ? -1 : NAME_INDEX(problem->bodies, problem->body_count, dct_body_def, name);
}

int dct_problem_clutch_index(const dct_problem *problem, const char *name)
{
    return problem == NULL ? -1 : NAME_INDEX(problem->clutches, problem->clutch_count, dct_clutch_def, name);
}

int dct_problem_friction_index(const dct_problem *problem, const char *name)
{
    return problem == NULL ? -1 : NAME_INDEX(problem->frictions, problem->friction_count, dct_friction_def, name);
}

void dct_problem_key_message(const dct_problem *problem, const char *path, const char *shown, char *out,
                             size_t out_size, const char *fmt, ...)
{
    char what[700];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(what, sizeof what, fmt, ap);
    va_end(ap);
    const key_map *km = problem->keys != NULL ? &problem->keys->km : NULL;
    const key_entry *e = km != NULL ? km_find(km, path) : NULL;
    const char *text = e != NULL && e->kind == NODE_SCALAR ? km->chars + e->text_off : shown;
    unsigned line = km != NULL ? km_line(km, path) : 0;
    const char *file = problem->source_path != NULL ? problem->source_path : "(problem)";
    dct_problem_error err;
    if (text != NULL) {
        set_error(&err, DCT_ERR_VALUE, file, line, "key '%s': value '%s': expected %s", path, text, what);
    } else {
        set_error(&err, DCT_ERR_VALUE, file, line, "key '%s': expected %s", path, what);
    }
    snprintf(out, out_size, "%s", err.message);
}

static bool friction_has_stage(const dct_friction_def *f, const char *stage)
{
    for (unsigned s = 0; s < f->stage_count; ++s) {
        if (strcmp(f->stages[s].name, stage) == 0) {
            return true;
        }
    }
    return false;
}

double dct_problem_longest_run_s(const dct_problem *problem)
{
    const dct_shift_def *s = problem->shift;
    return 4.0 * s->settle_time_s + s->max_shift_time_s + s->post_shift_time_s;
}

bool dct_problem_has_stage(const dct_problem *problem, const char *stage)
{
    if (problem == NULL || stage == NULL) {
        return false;
    }
    if (problem->clutch_count == 0) {
        for (unsigned i = 0; i < problem->friction_count; ++i) {
            if (friction_has_stage(&problem->frictions[i], stage)) {
                return true;
            }
        }
        return false;
    }
    for (unsigned c = 0; c < problem->clutch_count; ++c) {
        int f = dct_problem_friction_index(problem, problem->clutches[c].friction);
        if (f < 0 || !friction_has_stage(&problem->frictions[f], stage)) {
            return false;
        }
    }
    return true;
}

double dct_problem_upshift_speed_kmh(const dct_problem *problem)
{
    const dct_shift_def *s = problem != NULL ? problem->shift : NULL;
    if (s == NULL || s->schedule_throttle_count == 0) {
        return NAN;
    }
    return dct_interp1(s->schedule_throttle, s->schedule_speed_kmh, s->schedule_throttle_count, s->throttle);
}
