// SPDX-License-Identifier: MIT
// The libcyaml schema of the problem file (docs/problem-format.md): one table of fields
// per section, mapped onto the dct_* structs of problem.h.
#include <stdio.h>

#include "problem/problem_impl.h"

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
    {"erk", DCT_INTEGRATOR_ERK},
};
static const cyaml_strval_t erk_method_strings[] = {
    {"cash_karp_6_4_5", DCT_ERK_CASH_KARP_6_4_5}, {"dormand_prince_7_4_5", DCT_ERK_DORMAND_PRINCE_7_4_5},
    {"fehlberg_6_4_5", DCT_ERK_FEHLBERG_6_4_5},   {"bogacki_shampine_4_2_3", DCT_ERK_BOGACKI_SHAMPINE_4_2_3},
    {"zonneveld_5_3_4", DCT_ERK_ZONNEVELD_5_3_4}, {"ark436l2sa_6_3_4", DCT_ERK_ARK436L2SA_6_3_4},
    {"verner_8_5_6", DCT_ERK_VERNER_8_5_6},       {"fehlberg_13_7_8", DCT_ERK_FEHLBERG_13_7_8},
};
static const cyaml_strval_t shift_control_strings[] = {
    {"coordinated", DCT_SHIFT_CONTROL_COORDINATED},
    {"paper", DCT_SHIFT_CONTROL_PAPER},
};
static const cyaml_strval_t calibration_fidelity_strings[] = {
    {"fast", DCT_CALIB_FIDELITY_FAST},
    {"full", DCT_CALIB_FIDELITY_FULL},
};

#define REQ                                  CYAML_FLAG_DEFAULT
#define OPT                                  CYAML_FLAG_OPTIONAL
#define SEQ_REQ                              CYAML_FLAG_POINTER
#define SEQ_OPT                              (CYAML_FLAG_POINTER | CYAML_FLAG_OPTIONAL)
#define NAME_FIELD(key, flags, type, member) CYAML_FIELD_STRING_PTR(key, flags, type, member, 1, NAME_MAX_BYTES)
#define ENUM_FIELD(key, flags, type, member, strings)                                                                  \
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
static const cyaml_schema_value_t body_entry = {CYAML_VALUE_MAPPING(CYAML_FLAG_DEFAULT, dct_body_def, body_fields)};

static const cyaml_schema_field_t shaft_fields[] = {
    NAME_FIELD("name", REQ, dct_shaft_def, name),
    NAME_FIELD("from", REQ, dct_shaft_def, from),
    NAME_FIELD("to", REQ, dct_shaft_def, to),
    CYAML_FIELD_FLOAT("stiffness_nm_per_rad", REQ, dct_shaft_def, stiffness_nm_per_rad),
    CYAML_FIELD_FLOAT("damping_nms_per_rad", OPT, dct_shaft_def, damping_nms_per_rad),
    CYAML_FIELD_END,
};
static const cyaml_schema_value_t shaft_entry = {CYAML_VALUE_MAPPING(CYAML_FLAG_DEFAULT, dct_shaft_def, shaft_fields)};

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
    CYAML_FIELD_SEQUENCE_COUNT("stages", SEQ_REQ, dct_friction_def, stages, stage_count, &stage_entry, 1, 64),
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
    CYAML_FIELD_FLOAT("backlash_um", OPT, dct_mesh_def, backlash_um),
    CYAML_FIELD_UINT("harmonics", OPT, dct_mesh_def, harmonics),
    CYAML_FIELD_SEQUENCE_COUNT("te_amplitude_m", SEQ_OPT, dct_mesh_def, te_amplitude_m, te_amplitude_count,
                               &double_entry, 0, PROBLEM_MAX_HARMONICS),
    CYAML_FIELD_SEQUENCE_COUNT("te_phase_rad", SEQ_OPT, dct_mesh_def, te_phase_rad, te_phase_count, &double_entry, 0,
                               PROBLEM_MAX_HARMONICS),
    CYAML_FIELD_END,
};
static const cyaml_schema_value_t mesh_entry = {CYAML_VALUE_MAPPING(CYAML_FLAG_DEFAULT, dct_mesh_def, mesh_fields)};

static const cyaml_schema_field_t map_row_fields[] = {
    CYAML_FIELD_FLOAT("throttle", REQ, dct_engine_map_row, throttle),
    CYAML_FIELD_SEQUENCE_COUNT("torque_nm", SEQ_REQ, dct_engine_map_row, torque_nm, torque_count, &double_entry, 1,
                               PROBLEM_MAX_ELEMENTS),
    CYAML_FIELD_END,
};
static const cyaml_schema_value_t map_row_entry = {
    CYAML_VALUE_MAPPING(CYAML_FLAG_DEFAULT, dct_engine_map_row, map_row_fields)};

static const cyaml_schema_field_t torque_reduction_fields[] = {
    CYAML_FIELD_BOOL("enabled", OPT, dct_torque_reduction_def, enabled),
    CYAML_FIELD_FLOAT("fraction", OPT, dct_torque_reduction_def, fraction),
    CYAML_FIELD_FLOAT("delay_s", OPT, dct_torque_reduction_def, delay_s),
    CYAML_FIELD_FLOAT("restore_time_s", OPT, dct_torque_reduction_def, restore_time_s),
    CYAML_FIELD_END,
};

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
    CYAML_FIELD_SEQUENCE_COUNT("map", SEQ_REQ, dct_engine_def, map, map_count, &map_row_entry, 2, PROBLEM_MAX_ELEMENTS),
    CYAML_FIELD_FLOAT("torque_time_constant_s", OPT, dct_engine_def, torque_time_constant_s),
    CYAML_FIELD_FLOAT("reported_torque_factor", OPT, dct_engine_def, reported_torque_factor),
    CYAML_FIELD_MAPPING("intervention", OPT, dct_engine_def, intervention, intervention_fields),
    CYAML_FIELD_MAPPING("torque_reduction", OPT, dct_engine_def, torque_reduction, torque_reduction_fields),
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
    CYAML_FIELD_FLOAT("speed_reading_gain", OPT, dct_vehicle_def, speed_reading_gain),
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

static const cyaml_schema_field_t slip_control_fields[] = {
    CYAML_FIELD_FLOAT("crossover_radps", OPT, dct_slip_control_def, crossover_radps),
    CYAML_FIELD_FLOAT("accel_filter_s", OPT, dct_slip_control_def, accel_filter_s),
    CYAML_FIELD_FLOAT("target_rpm", OPT, dct_slip_control_def, target_rpm),
    CYAML_FIELD_FLOAT("band_rpm", OPT, dct_slip_control_def, band_rpm),
    CYAML_FIELD_FLOAT("approach_time_s", OPT, dct_slip_control_def, approach_time_s),
    CYAML_FIELD_END,
};

static const cyaml_schema_field_t shift_fields[] = {
    CYAML_FIELD_STRING_PTR("from_gear", REQ, dct_shift_def, from_gear, 1, LABEL_MAX_BYTES),
    CYAML_FIELD_STRING_PTR("to_gear", REQ, dct_shift_def, to_gear, 1, LABEL_MAX_BYTES),
    NAME_FIELD("off_going_clutch", REQ, dct_shift_def, off_going_clutch),
    NAME_FIELD("on_coming_clutch", REQ, dct_shift_def, on_coming_clutch),
    CYAML_FIELD_SEQUENCE_COUNT("schedule_throttle", SEQ_REQ, dct_shift_def, schedule_throttle, schedule_throttle_count,
                               &double_entry, 1, PROBLEM_MAX_ELEMENTS),
    CYAML_FIELD_SEQUENCE_COUNT("schedule_speed_kmh", SEQ_REQ, dct_shift_def, schedule_speed_kmh, schedule_speed_count,
                               &double_entry, 1, PROBLEM_MAX_ELEMENTS),
    CYAML_FIELD_FLOAT("throttle", REQ, dct_shift_def, throttle),
    CYAML_FIELD_FLOAT("holding_pressure_bar", REQ, dct_shift_def, holding_pressure_bar),
    CYAML_FIELD_FLOAT("off_going_step_margin", OPT, dct_shift_def, off_going_step_margin),
    CYAML_FIELD_FLOAT("off_going_release_rate_bar_per_s", REQ, dct_shift_def, off_going_release_rate_bar_per_s),
    CYAML_FIELD_FLOAT("fill_pressure_bar", REQ, dct_shift_def, fill_pressure_bar),
    CYAML_FIELD_FLOAT("fill_time_s", REQ, dct_shift_def, fill_time_s),
    CYAML_FIELD_FLOAT("fill_pulse_time_s", OPT, dct_shift_def, fill_pulse_time_s),
    CYAML_FIELD_FLOAT("off_going_release_delay_s", OPT, dct_shift_def, off_going_release_delay_s),
    CYAML_FIELD_BOOL("off_going_step", OPT, dct_shift_def, off_going_step),
    CYAML_FIELD_MAPPING("rise_rate_bar_per_s", REQ, dct_shift_def, rise_rate_bar_per_s, control_range_fields),
    CYAML_FIELD_MAPPING("max_pressure_bar", REQ, dct_shift_def, max_pressure_bar, control_range_fields),
    CYAML_FIELD_FLOAT("settle_time_s", OPT, dct_shift_def, settle_time_s),
    CYAML_FIELD_FLOAT("post_shift_time_s", OPT, dct_shift_def, post_shift_time_s),
    CYAML_FIELD_FLOAT("max_shift_time_s", OPT, dct_shift_def, max_shift_time_s),
    ENUM_FIELD("control", OPT, dct_shift_def, control, shift_control_strings),
    CYAML_FIELD_FLOAT("tie_up_margin", OPT, dct_shift_def, tie_up_margin),
    CYAML_FIELD_MAPPING("slip_control", OPT, dct_shift_def, slip_control, slip_control_fields),
    CYAML_FIELD_FLOAT("sync_band_rpm", OPT, dct_shift_def, sync_band_rpm),
    CYAML_FIELD_FLOAT("sync_dwell_s", OPT, dct_shift_def, sync_dwell_s),
    CYAML_FIELD_END,
};

static const cyaml_strval_t recording_channel_strings[] = {
    {"none", DCT_RECORDING_NONE},
    {"engine_speed_rpm", DCT_RECORDING_ENGINE_SPEED},
    {"drum_speed_rpm", DCT_RECORDING_DRUM_SPEED},
    {"odd_hub_speed_rpm", DCT_RECORDING_ODD_HUB_SPEED},
    {"even_hub_speed_rpm", DCT_RECORDING_EVEN_HUB_SPEED},
    {"output_shaft_speed_rpm", DCT_RECORDING_OUTPUT_SHAFT_SPEED},
    {"vehicle_speed_kmh", DCT_RECORDING_VEHICLE_SPEED},
};

static const cyaml_schema_field_t recording_fields[] = {
    ENUM_FIELD("delay_channel", OPT, dct_recording_def, delay_channel, recording_channel_strings),
    CYAML_FIELD_FLOAT("delay_s", OPT, dct_recording_def, delay_s),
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
    CYAML_FIELD_FLOAT("full_tolerance_factor", OPT, dct_solver_def, full_tolerance_factor),
    ENUM_FIELD("erk_method", OPT, dct_solver_def, erk_method, erk_method_strings),
    CYAML_FIELD_FLOAT("lock_stabilisation_s", OPT, dct_solver_def, lock_stabilisation_s),
    CYAML_FIELD_FLOAT("damping_scale", OPT, dct_solver_def, damping_scale),
    CYAML_FIELD_END,
};

static const cyaml_schema_field_t metrics_fields[] = {
    CYAML_FIELD_FLOAT("stick_slip_hysteresis_radps", OPT, dct_metrics_def, stick_slip_hysteresis_radps),
    CYAML_FIELD_FLOAT("sensor_sample_hz", OPT, dct_metrics_def, sensor_sample_hz),
    CYAML_FIELD_FLOAT("sensor_cutoff_hz", OPT, dct_metrics_def, sensor_cutoff_hz),
    CYAML_FIELD_FLOAT("engagements_per_km", OPT, dct_metrics_def, engagements_per_km),
    CYAML_FIELD_FLOAT("self_excitation_highpass_hz", OPT, dct_metrics_def, self_excitation_highpass_hz),
    CYAML_FIELD_FLOAT("self_excitation_window_s", OPT, dct_metrics_def, self_excitation_window_s),
    CYAML_FIELD_SEQUENCE_COUNT("shuffle_band_hz", OPT, dct_metrics_def, shuffle_band_hz, shuffle_band_count,
                               &double_entry, 2, 2),
    CYAML_FIELD_FLOAT("shuffle_window_s", OPT, dct_metrics_def, shuffle_window_s),
    CYAML_FIELD_FLOAT("mesh_average_window_s", OPT, dct_metrics_def, mesh_average_window_s),
    CYAML_FIELD_END,
};

static const cyaml_schema_field_t calibration_weights_fields[] = {
    CYAML_FIELD_FLOAT("hub_speed_std", OPT, dct_calibration_weights, hub_speed_std),
    CYAML_FIELD_FLOAT("stick_slip", OPT, dct_calibration_weights, stick_slip),
    CYAML_FIELD_FLOAT("friction_loss", OPT, dct_calibration_weights, friction_loss),
    CYAML_FIELD_FLOAT("shift_time", OPT, dct_calibration_weights, shift_time),
    CYAML_FIELD_FLOAT("self_excitation", OPT, dct_calibration_weights, self_excitation),
    CYAML_FIELD_FLOAT("shuffle", OPT, dct_calibration_weights, shuffle),
    CYAML_FIELD_END,
};

static const cyaml_schema_field_t calibration_reference_fields[] = {
    CYAML_FIELD_FLOAT("hub_speed_std_rpm", OPT, dct_calibration_reference, hub_speed_std_rpm),
    CYAML_FIELD_FLOAT("stick_slip_count", OPT, dct_calibration_reference, stick_slip_count),
    CYAML_FIELD_FLOAT("friction_loss_J", OPT, dct_calibration_reference, friction_loss_J),
    CYAML_FIELD_FLOAT("shift_time_s", OPT, dct_calibration_reference, shift_time_s),
    CYAML_FIELD_FLOAT("self_excitation_rpm", OPT, dct_calibration_reference, self_excitation_rpm),
    CYAML_FIELD_FLOAT("shuffle_rpm", OPT, dct_calibration_reference, shuffle_rpm),
    CYAML_FIELD_END,
};

static const cyaml_schema_field_t calibration_limits_fields[] = {
    CYAML_FIELD_FLOAT("max_friction_loss_J", OPT, dct_calibration_limits, max_friction_loss_J),
    CYAML_FIELD_FLOAT("max_shift_time_s", OPT, dct_calibration_limits, max_shift_time_s),
    CYAML_FIELD_END,
};

static const cyaml_schema_field_t calibration_level_fields[] = {
    CYAML_FIELD_FLOAT("input_torque_Nm", REQ, dct_calibration_level, input_torque_Nm),
    CYAML_FIELD_MAPPING("reference", OPT, dct_calibration_level, reference, calibration_reference_fields),
    CYAML_FIELD_MAPPING("limits", OPT, dct_calibration_level, limits, calibration_limits_fields),
    CYAML_FIELD_END,
};

static const cyaml_schema_value_t calibration_level_entry = {
    CYAML_VALUE_MAPPING(CYAML_FLAG_DEFAULT, dct_calibration_level, calibration_level_fields),
};

// Strings and arrays are inline (no CYAML_FLAG_POINTER), so the defaults of an absent
// section are plain copies and dct_problem_free has nothing extra to free.
static const cyaml_schema_field_t calibration_fields[] = {
    CYAML_FIELD_MAPPING("weights", OPT, dct_calibration_def, weights, calibration_weights_fields),
    CYAML_FIELD_MAPPING("reference", OPT, dct_calibration_def, reference, calibration_reference_fields),
    CYAML_FIELD_MAPPING("limits", OPT, dct_calibration_def, limits, calibration_limits_fields),
    CYAML_FIELD_SEQUENCE_COUNT("dense_grid", OPT, dct_calibration_def, dense_grid, dense_grid_count, &uint_entry, 2, 2),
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
    CYAML_FIELD_SEQUENCE_COUNT("torque_levels", OPT, dct_calibration_def, torque_levels, torque_level_count,
                               &calibration_level_entry, 1, DCT_CALIBRATION_MAX_TORQUE_LEVELS),
    CYAML_FIELD_FLOAT("torque_reserve_factor", OPT, dct_calibration_def, torque_reserve_factor),
    CYAML_FIELD_FLOAT("smoothing_weight", OPT, dct_calibration_def, smoothing_weight),
    CYAML_FIELD_BOOL("warm_start", OPT, dct_calibration_def, warm_start),
    CYAML_FIELD_BOOL("noise_stop", OPT, dct_calibration_def, noise_stop),
    CYAML_FIELD_FLOAT("cost_noise_rel", OPT, dct_calibration_def, cost_noise_rel),
    CYAML_FIELD_STRING("label_map", OPT, dct_calibration_def, label_map, 1),
    CYAML_FIELD_END,
};

static const cyaml_schema_field_t problem_fields[] = {
    NAME_FIELD("name", REQ, dct_problem, name),
    CYAML_FIELD_STRING_PTR("description", OPT, dct_problem, description, 0, TEXT_MAX_BYTES),
    CYAML_FIELD_SEQUENCE_COUNT("bodies", SEQ_REQ, dct_problem, bodies, body_count, &body_entry, 1, PROBLEM_MAX_BODIES),
    CYAML_FIELD_SEQUENCE_COUNT("shafts", SEQ_OPT, dct_problem, shafts, shaft_count, &shaft_entry, 0,
                               PROBLEM_MAX_ELEMENTS),
    CYAML_FIELD_SEQUENCE_COUNT("frictions", SEQ_OPT, dct_problem, frictions, friction_count, &friction_entry, 0,
                               PROBLEM_MAX_ELEMENTS),
    CYAML_FIELD_SEQUENCE_COUNT("clutches", SEQ_OPT, dct_problem, clutches, clutch_count, &clutch_entry, 0,
                               PROBLEM_MAX_CLUTCHES),
    CYAML_FIELD_SEQUENCE_COUNT("meshes", SEQ_OPT, dct_problem, meshes, mesh_count, &mesh_entry, 0, PROBLEM_MAX_MESHES),
    CYAML_FIELD_MAPPING_PTR("engine", OPT, dct_problem, engine, engine_fields),
    CYAML_FIELD_SEQUENCE_COUNT("torque_sources", SEQ_OPT, dct_problem, torque_sources, torque_source_count,
                               &torque_source_entry, 0, PROBLEM_MAX_ELEMENTS),
    CYAML_FIELD_MAPPING_PTR("vehicle", OPT, dct_problem, vehicle, vehicle_fields),
    CYAML_FIELD_MAPPING_PTR("shift", OPT, dct_problem, shift, shift_fields),
    CYAML_FIELD_MAPPING("initial", OPT, dct_problem, initial, initial_fields),
    CYAML_FIELD_MAPPING("solver", OPT, dct_problem, solver, solver_fields),
    CYAML_FIELD_MAPPING("metrics", OPT, dct_problem, metrics, metrics_fields),
    CYAML_FIELD_MAPPING("calibration", OPT, dct_problem, calibration, calibration_fields),
    CYAML_FIELD_MAPPING("recording", OPT, dct_problem, recording, recording_fields),
    // Built from the effect library's table at the first load (problem_effects.c).
    CYAML_FIELD_MAPPING("effects", OPT, dct_problem, effects_given, dct_problem_effect_fields),
    CYAML_FIELD_END,
};
const cyaml_schema_value_t dct_problem_schema = {CYAML_VALUE_MAPPING(CYAML_FLAG_POINTER, dct_problem, problem_fields)};

/// Used only to free what cyaml_load_data allocated (same allocator, no logging).
const cyaml_config_t dct_problem_free_config = {
    .log_fn = NULL,
    .log_ctx = NULL,
    .mem_fn = cyaml_mem,
    .mem_ctx = NULL,
    .log_level = CYAML_LOG_ERROR,
    .flags = CYAML_CFG_DEFAULT,
};

/// "a number", "one of a, b", ...: what a schema value accepts, for messages.
void dct_problem_describe_schema(const cyaml_schema_value_t *s, char *out, size_t cap)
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
