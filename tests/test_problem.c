// SPDX-License-Identifier: MIT
// Problem loader: the two reference problems load with the values of the files and
// the documented defaults; every file of tests/bad_problems/ fails with the status
// and message of expected.tsv; huge lines fail cleanly. Run from the repo root.
#include "dctcal/problem.h"

#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "bad_corpus.h"
#include "check.h"

static const char *const bad_dir = "tests/bad_problems";

static void check_failed_load(const char *path, dct_problem *p, const dct_problem_error *err);

/// A path in /tmp unique to this process, for files written at test time.
static void tmp_path(char *out, size_t cap, const char *tag)
{
    snprintf(out, cap, "/tmp/dctcal_test_problem_%ld_%s.yaml", (long)getpid(), tag);
}

static int write_file(const char *path, const char *text, size_t len)
{
    FILE *f = fopen(path, "wb");
    if (f == NULL) {
        return -1;
    }
    size_t n = fwrite(text, 1, len, f);
    int rc = fclose(f);
    return n == len && rc == 0 ? 0 : -1;
}

/// Writes `text` to a temporary file and loads it.
static dct_status load_text(const char *tag, const char *text, dct_problem **out, dct_problem_error *err)
{
    char path[256];
    tmp_path(path, sizeof path, tag);
    CHECK(write_file(path, text, strlen(text)) == 0);
    dct_status st = dct_problem_load(path, out, err);
    remove(path);
    return st;
}

static void problem_should_load_sedan_dct6(void)
{
    dct_problem *p = NULL;
    dct_problem_error err = {{0}};
    dct_status st = dct_problem_load("problems/sedan_dct6.yaml", &p, &err);
    CHECK(st == DCT_OK);
    if (st != DCT_OK) {
        fprintf(stderr, "%s\n", err.message);
        return;
    }
    CHECK(strcmp(p->name, "sedan_dct6") == 0);
    CHECK(p->description != NULL && strstr(p->description, "1st->2nd") != NULL);
    CHECK(strcmp(p->source_path, "problems/sedan_dct6.yaml") == 0);

    CHECK(p->body_count == 12);
    CHECK(strcmp(p->bodies[11].name, "wheels") == 0);
    CHECK_NEAR(p->bodies[0].inertia_kgm2, 0.16, 0.0);
    CHECK_NEAR(p->bodies[0].mass_kg, 0.0, 0.0); // default
    CHECK_NEAR(p->bodies[5].mass_kg, 1.6, 0.0);
    CHECK_NEAR(p->bodies[5].bearing_stiffness_n_per_m, 5.0e8, 0.0);
    CHECK_NEAR(p->bodies[5].bearing_damping_ns_per_m, 1000.0, 0.0);

    CHECK(p->shaft_count == 6);
    CHECK(strcmp(p->shafts[5].from, "diff_ring") == 0 && strcmp(p->shafts[5].to, "wheels") == 0);
    CHECK_NEAR(p->shafts[2].stiffness_nm_per_rad, 150000.0, 0.0);
    CHECK_NEAR(p->shafts[5].damping_nms_per_rad, 40.0, 0.0);

    CHECK(p->friction_count == 1);
    const dct_friction_def *f = &p->frictions[0];
    CHECK(f->law == DCT_FRICTION_EXPONENTIAL); // issue 11: eq. (10) is the default
    CHECK_NEAR(f->peak, 1.0, 0.0);
    CHECK_NEAR(f->mu_min, 0.02, 0.0);
    CHECK(f->stage_count == 3);
    CHECK(strcmp(f->stages[1].name, "metaphase") == 0);
    CHECK_NEAR(f->stages[1].life_start_km, 100000.0, 0.0);
    CHECK_NEAR(f->stages[2].k_per_mps, -0.002077, 0.0); // Fig. 17, -1.5e-5 per rpm of slip
    CHECK_NEAR(f->stages[2].mu_k, 0.075, 0.0);
    // Not in the file: derived, alpha = -k/(mu_s - mu_k) = 0.002077/0.035 (tests/test_friction.c).
    CHECK_NEAR(f->stages[2].alpha_s_per_m, 0.002077 / 0.035, 1e-15);
    CHECK_NEAR(p->meshes[0].backlash_um, 100.0, 0.0); // 4.5 % of the 2.25 mm module
    CHECK_NEAR(p->meshes[3].backlash_um, 125.0, 0.0); // 4.5 % of 2.75 mm
    CHECK_NEAR(p->solver.damping_scale, 1.0, 0.0);    // default

    CHECK(p->clutch_count == 2);
    const dct_clutch_def *odd = &p->clutches[0], *even = &p->clutches[1];
    CHECK(odd->actuation == DCT_ACTUATION_PRESSURE);
    CHECK(strcmp(odd->friction, "wet_lining") == 0);
    CHECK(odd->friction_faces == 6);
    // torque_arm_m = z * 2(Ro^3-Ri^3)/(3(Ro^2-Ri^2)), worked by hand:
    // odd: 6 * 2*0.000602/(3*0.004) = 0.602; even: 10 * 2*0.00027944/(3*0.00272) = 0.684901960784...
    CHECK_NEAR(odd->torque_arm_m, 0.602, 1e-12);
    CHECK_NEAR(even->torque_arm_m, 0.684901960784314, 1e-12);
    CHECK_NEAR(even->kiss_point_bar, 1.0, 0.0);
    CHECK_NEAR(even->max_line_pressure_bar, 10.0, 0.0);
    CHECK_NEAR(even->lock_tolerance_radps, 0.5, 0.0);

    CHECK(p->mesh_count == 4);
    const dct_mesh_def *fd2 = &p->meshes[3];
    CHECK(fd2->driver_teeth == 17 && fd2->driven_teeth == 70);
    CHECK_NEAR(fd2->line_of_action_angle_deg, 140.0, 0.0);
    CHECK(fd2->harmonics == 7);               // default
    CHECK_NEAR(fd2->contact_ratio, 0.0, 0.0); // 0 = computed later
    CHECK(fd2->te_amplitude_count == 2 && fd2->te_phase_count == 2);
    CHECK_NEAR(fd2->te_amplitude_m[0], 6.0e-6, 0.0);
    CHECK_NEAR(fd2->te_phase_rad[1], 1.5, 0.0);

    CHECK(p->engine != NULL);
    if (p->engine == NULL) { // the checks below dereference it
        dct_problem_free(p);
        return;
    }
    const dct_engine_def *e = p->engine;
    CHECK(strcmp(e->body, "engine") == 0);
    CHECK(e->speed_axis_count == 12 && e->map_count == 9);
    CHECK_NEAR(e->speed_axis_rpm[11], 6500.0, 0.0);
    CHECK_NEAR(e->map[4].throttle, 0.4, 0.0);
    CHECK(e->map[4].torque_count == 12);
    CHECK_NEAR(e->map[4].torque_nm[3], 131.6, 0.0);
    CHECK_NEAR(e->torque_time_constant_s, 0.05, 0.0);
    CHECK(e->intervention.enabled);
    CHECK_NEAR(e->intervention.ki_nm_per_rad, 15.0, 0.0);
    CHECK_NEAR(e->intervention.sync_time_s, 0.30, 0.0);

    CHECK(p->torque_source_count == 0);
    CHECK(p->vehicle != NULL);
    if (p->vehicle == NULL) { // the checks below dereference it
        dct_problem_free(p);
        return;
    }
    CHECK_NEAR(p->vehicle->mass_kg, 1500.0, 0.0);
    CHECK_NEAR(p->vehicle->gravity_m_s2, 9.81, 0.0); // default

    CHECK(p->shift != NULL);
    if (p->shift == NULL) { // the checks below dereference it
        dct_problem_free(p);
        return;
    }
    const dct_shift_def *s = p->shift;
    CHECK(strcmp(s->from_gear, "1") == 0 && strcmp(s->to_gear, "2") == 0);
    CHECK(strcmp(s->on_coming_clutch, "even") == 0);
    CHECK(s->schedule_throttle_count == 6 && s->schedule_speed_count == 6);
    CHECK_NEAR(s->schedule_speed_kmh[5], 38.0, 0.0);
    CHECK_NEAR(s->rise_rate_bar_per_s.nominal, 20.0, 0.0);
    CHECK(s->max_pressure_bar.level_count == 3);
    CHECK_NEAR(s->max_pressure_bar.levels[2], 7.0, 0.0);
    CHECK_NEAR(s->max_shift_time_s, 2.0, 0.0);

    CHECK(p->initial.mode == DCT_INITIAL_FROM_SCHEDULE);
    CHECK(p->solver.integrator_full == DCT_INTEGRATOR_ERK);
    CHECK(p->solver.integrator_fast == DCT_INTEGRATOR_BDF);
    CHECK_NEAR(p->solver.full_tolerance_factor, 20.0, 0.0);
    CHECK_NEAR(p->solver.end_time_s, 1.0, 0.0); // default
    CHECK(p->solver.max_steps == 500000);
    CHECK_NEAR(p->metrics.engagements_per_km, 4.805, 0.0);
    dct_problem_free(p);
}

static void problem_should_load_coupled_clutches(void)
{
    dct_problem *p = NULL;
    dct_problem_error err = {{0}};
    dct_status st = dct_problem_load("problems/coupled_clutches.yaml", &p, &err);
    CHECK(st == DCT_OK);
    if (st != DCT_OK) {
        fprintf(stderr, "%s\n", err.message);
        return;
    }
    CHECK(p->body_count == 4);
    CHECK_NEAR(p->bodies[0].initial_speed_radps, 10.0, 0.0);
    CHECK_NEAR(p->bodies[3].initial_speed_radps, 0.0, 0.0);
    CHECK(p->shaft_count == 0 && p->mesh_count == 0);
    CHECK(p->engine == NULL && p->vehicle == NULL && p->shift == NULL);

    const dct_friction_def *f = &p->frictions[0];
    CHECK(f->law == DCT_FRICTION_CONSTANT);
    CHECK_NEAR(f->peak, 1.1, 0.0);
    CHECK_NEAR(f->mu_min, 0.02, 0.0);        // default
    CHECK_NEAR(f->stages[0].mu_k, 0.5, 0.0); // default mu_k = mu_s
    CHECK_NEAR(f->stages[0].k_per_mps, 0.0, 0.0);

    CHECK(p->clutch_count == 3);
    for (unsigned i = 0; i < p->clutch_count; ++i) {
        const dct_clutch_def *c = &p->clutches[i];
        CHECK(c->actuation == DCT_ACTUATION_FORCE);
        CHECK_NEAR(c->torque_arm_m, 1.0, 0.0); // given, not computed
        CHECK_NEAR(c->max_normal_force_n, 20.0, 0.0);
        CHECK_NEAR(c->lock_tolerance_radps, 1.0e-3, 0.0);
        CHECK_NEAR(c->kiss_point_bar, 0.0, 0.0);
        CHECK_NEAR(c->max_line_pressure_bar, 10.0, 0.0);
    }
    CHECK(p->clutches[0].force_signal.kind == DCT_SIGNAL_SINE);
    CHECK_NEAR(p->clutches[0].force_signal.frequency_hz, 0.2, 0.0);
    CHECK_NEAR(p->clutches[0].force_signal.phase_rad, 1.57, 0.0);
    CHECK(p->clutches[2].force_signal.kind == DCT_SIGNAL_STEP);
    CHECK_NEAR(p->clutches[2].force_signal.start_time_s, 0.9, 0.0);
    CHECK_NEAR(p->clutches[2].force_signal.offset, 0.0, 0.0);

    CHECK(p->torque_source_count == 1);
    CHECK(strcmp(p->torque_sources[0].body, "J1") == 0);
    CHECK(p->torque_sources[0].signal.kind == DCT_SIGNAL_SINE);
    CHECK_NEAR(p->torque_sources[0].signal.amplitude, 10.0, 0.0);
    CHECK_NEAR(p->torque_sources[0].signal.frequency_hz, 5.0, 0.0);

    CHECK(p->initial.mode == DCT_INITIAL_EXPLICIT);
    CHECK(p->solver.integrator_full == DCT_INTEGRATOR_BDF);
    CHECK_NEAR(p->solver.rtol, 1.0e-10, 0.0);
    CHECK_NEAR(p->solver.atol_displacement_m, 1.0e-10, 0.0); // default
    CHECK_NEAR(p->solver.end_time_s, 1.5, 0.0);
    CHECK(p->solver.max_steps == 100000);
    CHECK_NEAR(p->metrics.stick_slip_hysteresis_radps, 1.0, 0.0);
    CHECK_NEAR(p->metrics.sensor_sample_hz, 500.0, 0.0);
    CHECK_NEAR(p->metrics.sensor_cutoff_hz, 150.0, 0.0);
    CHECK_NEAR(p->metrics.engagements_per_km, 4.805, 0.0);
    dct_problem_free(p);
}

static const char minimal_with_defaults[] =
    "name: minimal\n"
    "bodies:\n"
    "  - {name: a, inertia_kgm2: 0.25}\n"
    "  - {name: b, inertia_kgm2: 0.5}\n"
    "  - {name: c, inertia_kgm2: 0.75}\n"
    "shafts:\n"
    "  - {name: s, from: a, to: b, stiffness_nm_per_rad: 123.5}\n"
    "frictions:\n"
    "  - name: f\n"
    "    law: exponential\n"
    "    stages: [{name: only, life_start_km: 0, life_end_km: 10, mu_s: 0.13}]\n"
    "clutches:\n"
    "  - {name: k1, from: b, to: c, friction: f, actuation: pressure, lining_outer_radius_m: 0.1,\n"
    "     lining_inner_radius_m: 0.05, friction_faces: 2, piston_outer_radius_m: 0.09, piston_inner_radius_m: 0.04}\n"
    "  - {name: k2, from: a, to: c, friction: f, actuation: pressure, lining_outer_radius_m: 0.1,\n"
    "     lining_inner_radius_m: 0.05, friction_faces: 2, piston_outer_radius_m: 0.09, piston_inner_radius_m: 0.04}\n"
    "meshes:\n"
    "  - {name: m, driver: b, driven: c, driver_teeth: 21, driven_teeth: 37, normal_module_mm: 2,\n"
    "     pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 3e8, double_pair_stiffness_n_per_m: 3e8}\n"
    "engine:\n"
    "  body: a\n"
    "  speed_axis_rpm: [800, 6000]\n"
    "  map: [{throttle: 0, torque_nm: [-10, -30]}, {throttle: 1, torque_nm: [100, 150]}]\n"
    "vehicle: {body: c, mass_kg: 1200, wheel_radius_m: 0.3, drag_coefficient: 0.3, frontal_area_m2: 2,\n"
    "          rolling_resistance_coefficient: 0.01}\n"
    "shift:\n"
    "  from_gear: '1'\n"
    "  to_gear: '2'\n"
    "  off_going_clutch: k1\n"
    "  on_coming_clutch: k2\n"
    "  schedule_throttle: [0.5]\n"
    "  schedule_speed_kmh: [20]\n"
    "  throttle: 0.5\n"
    "  holding_pressure_bar: 6\n"
    "  off_going_release_rate_bar_per_s: 10\n"
    "  fill_pressure_bar: 3\n"
    "  fill_time_s: 0.1\n"
    "  rise_rate_bar_per_s: {min: 4, max: 36}\n"
    "  max_pressure_bar: {min: 2, max: 9}\n";

static void problem_should_apply_documented_defaults(void)
{
    dct_problem *p = NULL;
    dct_problem_error err = {{0}};
    dct_status st = load_text("defaults", minimal_with_defaults, &p, &err);
    CHECK(st == DCT_OK);
    if (st != DCT_OK) {
        fprintf(stderr, "%s\n", err.message);
        return;
    }
    CHECK(p->description == NULL);
    CHECK_NEAR(p->bodies[1].mass_kg, 0.0, 0.0);
    CHECK_NEAR(p->bodies[1].bearing_stiffness_n_per_m, 0.0, 0.0);
    CHECK_NEAR(p->bodies[1].bearing_damping_ns_per_m, 0.0, 0.0);
    CHECK_NEAR(p->bodies[1].initial_speed_radps, 0.0, 0.0);
    CHECK_NEAR(p->shafts[0].damping_nms_per_rad, 0.0, 0.0);

    const dct_friction_def *f = &p->frictions[0];
    CHECK_NEAR(f->peak, 1.0, 0.0);
    CHECK_NEAR(f->mu_min, 0.02, 0.0);
    CHECK_NEAR(f->stages[0].k_per_mps, 0.0, 0.0);
    CHECK_NEAR(f->stages[0].mu_k, 0.13, 0.0);
    CHECK_NEAR(f->stages[0].alpha_s_per_m, 0.0, 0.0);

    const dct_clutch_def *k = &p->clutches[0];
    CHECK_NEAR(k->lock_tolerance_radps, 0.5, 0.0);
    CHECK_NEAR(k->kiss_point_bar, 0.0, 0.0);
    CHECK_NEAR(k->max_line_pressure_bar, 10.0, 0.0);
    // R = 2(0.001-0.000125)/(3(0.01-0.0025)) = 0.00175/0.0225 = 0.0777...; z = 2
    CHECK_NEAR(k->torque_arm_m, 2.0 * 0.00175 / 0.0225, 1e-15);

    const dct_mesh_def *m = &p->meshes[0];
    CHECK(m->harmonics == 7);
    CHECK_NEAR(m->contact_ratio, 0.0, 0.0);
    CHECK_NEAR(m->damping_ratio, 0.07, 0.0);
    CHECK_NEAR(m->line_of_action_angle_deg, 0.0, 0.0);
    CHECK(m->te_amplitude_count == 0 && m->te_amplitude_m == NULL);

    CHECK_NEAR(p->engine->torque_time_constant_s, 0.05, 0.0);
    CHECK(!p->engine->intervention.enabled); // no intervention block

    CHECK_NEAR(p->vehicle->air_density_kg_m3, 1.206, 0.0);
    CHECK_NEAR(p->vehicle->gravity_m_s2, 9.81, 0.0);
    CHECK_NEAR(p->vehicle->road_grade_rad, 0.0, 0.0);

    const dct_shift_def *s = p->shift;
    CHECK_NEAR(s->settle_time_s, 0.3, 0.0);
    CHECK_NEAR(s->post_shift_time_s, 0.3, 0.0);
    CHECK_NEAR(s->max_shift_time_s, 2.0, 0.0);
    CHECK_NEAR(s->off_going_step_margin, 1.3, 0.0);
    // nominal = midpoint, levels = {min, nominal, max}
    CHECK_NEAR(s->rise_rate_bar_per_s.nominal, 20.0, 0.0);
    CHECK(s->rise_rate_bar_per_s.level_count == 3);
    CHECK_NEAR(s->rise_rate_bar_per_s.levels[0], 4.0, 0.0);
    CHECK_NEAR(s->rise_rate_bar_per_s.levels[1], 20.0, 0.0);
    CHECK_NEAR(s->rise_rate_bar_per_s.levels[2], 36.0, 0.0);
    CHECK_NEAR(s->max_pressure_bar.nominal, 5.5, 0.0);

    CHECK(p->initial.mode == DCT_INITIAL_EXPLICIT);
    CHECK_NEAR(p->initial.vehicle_speed_kmh, 0.0, 0.0);
    const dct_solver_def *sv = &p->solver;
    CHECK(sv->integrator_full == DCT_INTEGRATOR_ADAMS);
    CHECK(sv->integrator_fast == DCT_INTEGRATOR_BDF);
    CHECK_NEAR(sv->full_tolerance_factor, 1.0, 0.0);
    CHECK(sv->erk_method == DCT_ERK_CASH_KARP_6_4_5);
    CHECK_NEAR(sv->rtol, 1e-6, 0.0);
    CHECK_NEAR(sv->atol_angle_rad, 1e-8, 0.0);
    CHECK_NEAR(sv->atol_speed_radps, 1e-6, 0.0);
    CHECK_NEAR(sv->atol_displacement_m, 1e-10, 0.0);
    CHECK_NEAR(sv->output_interval_s, 2e-4, 0.0);
    CHECK_NEAR(sv->end_time_s, 1.0, 0.0);
    CHECK(sv->max_steps == 500000);
    CHECK_NEAR(sv->lock_stabilisation_s, 1e-3, 0.0);
    const dct_metrics_def *mt = &p->metrics;
    CHECK_NEAR(mt->stick_slip_hysteresis_radps, 1.0, 0.0);
    CHECK_NEAR(mt->sensor_sample_hz, 500.0, 0.0);
    CHECK_NEAR(mt->sensor_cutoff_hz, 150.0, 0.0);
    CHECK_NEAR(mt->engagements_per_km, 4.805, 0.0);
    dct_problem_free(p);
}

/// The documented calibration defaults, field by field (docs/problem-format.md#calibration).
/// Two defaults derive from other sections, so the caller gives them: the soft stick-slip
/// scale (metrics.stick_slip_hysteresis_radps) and the shift-time limit (capped by the shift).
static void check_calibration_defaults(const dct_calibration_def *c, double soft_scale_radps, double max_shift_time_s)
{
    CHECK_NEAR(c->weights.hub_speed_std, 0.4, 0.0);
    CHECK_NEAR(c->weights.stick_slip, 0.2, 0.0);
    CHECK_NEAR(c->weights.friction_loss, 0.2, 0.0);
    CHECK_NEAR(c->weights.shift_time, 0.2, 0.0);
    CHECK_NEAR(c->reference.hub_speed_std_rpm, 150.0, 0.0);
    CHECK_NEAR(c->reference.stick_slip_count, 5.0, 0.0);
    CHECK_NEAR(c->reference.friction_loss_J, 3000.0, 0.0);
    CHECK_NEAR(c->reference.shift_time_s, 0.4, 0.0);
    CHECK_NEAR(c->limits.max_friction_loss_J, 6000.0, 0.0);
    CHECK_NEAR(c->limits.max_shift_time_s, max_shift_time_s, 0.0);
    CHECK(c->dense_grid_count == 2 && c->dense_grid[0] == 25 && c->dense_grid[1] == 25);
    CHECK(c->life_point_count == 13); // every 25 000 km from 0 to 300 000
    for (unsigned k = 0; k < 13 && k < c->life_point_count; ++k) {
        CHECK_NEAR(c->life_points_km[k], 25000.0 * k, 0.0);
    }
    CHECK(strcmp(c->method, "nlopt") == 0);
    // (fidelity is checked by the callers: the default problem searches at full fidelity.)
    CHECK(c->max_evaluations == 60);
    CHECK_NEAR(c->time_limit_s, 900.0, 0.0);
    CHECK(c->seed == 20201ul);
    CHECK_NEAR(c->stick_slip_soft_scale_radps, soft_scale_radps, 0.0);
    CHECK_NEAR(c->failure_penalty, 100.0, 0.0);
    CHECK_NEAR(c->torque_reserve_factor, 1.2, 0.0);
    CHECK_NEAR(c->smoothing_weight, 0.02, 0.0);
    CHECK(!c->warm_start); // opt-in (results/bench_calibrate.md)
    CHECK(!c->noise_stop);
    CHECK(isnan(c->cost_noise_rel)); // not given: the search fidelity's own (dct_calib_cost_noise_rel)
    // (table_prefix is checked by the callers: the default problem sets "DCT_K2".)
}

static void problem_should_load_calibration_of_sedan_dct6(void)
{
    dct_problem *p = NULL;
    dct_problem_error err = {{0}};
    dct_status st = dct_problem_load("problems/sedan_dct6.yaml", &p, &err);
    CHECK(st == DCT_OK);
    if (st != DCT_OK) {
        fprintf(stderr, "%s\n", err.message);
        return;
    }
    // The file writes every key out, with the value of its default.
    CHECK(p->calibration.present);
    check_calibration_defaults(&p->calibration, 1.0, 0.8);
    CHECK(strcmp(p->calibration.table_prefix, "DCT_K2") == 0); // named after the on-coming clutch
    CHECK(p->calibration.fidelity == DCT_CALIB_FIDELITY_FULL);
    // Its torque axis: three levels; a reference or limit a level leaves out is the section's.
    CHECK(p->calibration.torque_level_count == 3);
    CHECK_NEAR(p->calibration.torque_levels[2].input_torque_Nm, 230.0, 0.0);
    CHECK_NEAR(p->calibration.torque_levels[2].limits.max_friction_loss_J, 17000.0, 0.0);
    CHECK_NEAR(p->calibration.torque_levels[2].reference.shift_time_s, p->calibration.reference.shift_time_s, 0.0);
    CHECK_NEAR(p->calibration.torque_levels[0].limits.max_shift_time_s, p->calibration.limits.max_shift_time_s, 0.0);
    CHECK(strcmp(p->calibration.label_map, "sedan_dct6.labels.yaml") == 0);

    // The 2->3 file has no section: the defaults give the very same calibration.
    dct_problem *q = NULL;
    st = dct_problem_load("problems/sedan_dct6_2to3.yaml", &q, &err);
    CHECK(st == DCT_OK);
    if (st == DCT_OK) {
        CHECK(!q->calibration.present);
        check_calibration_defaults(&q->calibration, 1.0, 0.8);
        CHECK(strcmp(q->calibration.table_prefix, "DCT") == 0);    // the default
        CHECK(q->calibration.fidelity == DCT_CALIB_FIDELITY_FAST); // the default
        dct_calibration_def a = p->calibration, b = q->calibration;
        a.present = b.present = false;
        memcpy(a.table_prefix, b.table_prefix, sizeof a.table_prefix); // the keys set apart
        a.fidelity = b.fidelity;
        memcpy(a.label_map, b.label_map, sizeof a.label_map);
        memcpy(a.torque_levels, b.torque_levels, sizeof a.torque_levels);
        a.torque_level_count = b.torque_level_count;
        CHECK(memcmp(&a, &b, sizeof a) == 0); // inline arrays and strings: no pointers to compare
        dct_problem_free(q);
    } else {
        fprintf(stderr, "%s\n", err.message);
    }
    dct_problem_free(p);
}

static void problem_without_calibration_should_get_the_defaults(void)
{
    dct_problem *p = NULL;
    dct_problem_error err = {{0}};
    dct_status st = load_text("calib_absent", minimal_with_defaults, &p, &err);
    CHECK(st == DCT_OK);
    if (st == DCT_OK) {
        CHECK(!p->calibration.present);
        check_calibration_defaults(&p->calibration, 1.0, 0.8);
        dct_problem_free(p);
    } else {
        fprintf(stderr, "%s\n", err.message);
    }
    // No shift at all: the shift-time limit keeps its plain default.
    st = dct_problem_load("problems/coupled_clutches.yaml", &p, &err);
    CHECK(st == DCT_OK);
    if (st == DCT_OK) {
        CHECK(!p->calibration.present);
        check_calibration_defaults(&p->calibration, 1.0, 0.8);
        dct_problem_free(p);
    }
    // An empty section is present and all defaults.
    static char text[sizeof minimal_with_defaults + 1024];
    snprintf(text, sizeof text, "%scalibration: {}\n", minimal_with_defaults);
    st = load_text("calib_empty", text, &p, &err);
    CHECK(st == DCT_OK);
    if (st == DCT_OK) {
        CHECK(p->calibration.present);
        check_calibration_defaults(&p->calibration, 1.0, 0.8);
        dct_problem_free(p);
    } else {
        fprintf(stderr, "%s\n", err.message);
    }
}

/// Two defaults derive from other sections: the soft stick-slip scale from the metric's
/// hysteresis (1.0 when that is 0), the shift-time limit from the shift's give-up time.
static void calibration_defaults_should_follow_metrics_and_shift(void)
{
    static char text[sizeof minimal_with_defaults + 1024];
    dct_problem *p = NULL;
    dct_problem_error err = {{0}};
    snprintf(text, sizeof text, "%s  max_shift_time_s: 0.615\nmetrics: {stick_slip_hysteresis_radps: 2.385}\n",
             minimal_with_defaults);
    dct_status st = load_text("calib_derived", text, &p, &err);
    CHECK(st == DCT_OK);
    if (st == DCT_OK) {
        check_calibration_defaults(&p->calibration, 2.385, 0.615);
        dct_problem_free(p);
    } else {
        fprintf(stderr, "%s\n", err.message);
    }
    snprintf(text, sizeof text, "%smetrics: {stick_slip_hysteresis_radps: 0}\n", minimal_with_defaults);
    st = load_text("calib_hyst0", text, &p, &err);
    CHECK(st == DCT_OK);
    if (st == DCT_OK) {
        check_calibration_defaults(&p->calibration, 1.0, 0.8);
        dct_problem_free(p);
    } else {
        fprintf(stderr, "%s\n", err.message);
    }
}

/// A partial section keeps the defaults of the keys it leaves out; given values win,
/// including the extremes of their ranges.
static void calibration_should_keep_given_values_and_default_the_rest(void)
{
    static char text[sizeof minimal_with_defaults + 2048];
    snprintf(text, sizeof text,
             "%scalibration:\n"
             "  weights: {hub_speed_std: 0, shift_time: 0.385}\n"
             "  reference: {friction_loss_J: 2718.5}\n"
             "  limits: {max_shift_time_s: 2.0}\n"
             "  dense_grid: [2, 201]\n"
             "  life_points_km: [0, 12500, 37500, 87500, 150000, 225000, 262500, 312500.5]\n"
             "  method: nlopt:LN_BOBYQA\n"
             "  fidelity: full\n"
             "  max_evaluations: 100000\n"
             "  time_limit_s: 0.25\n"
             "  seed: 18446744073709551615\n"
             "  stick_slip_soft_scale_radps: 0.0625\n"
             "  failure_penalty: 37.5\n"
             "  table_prefix: Dq250_K2_%s\n",
             minimal_with_defaults, "abcdefghijklmnopqrstuv"); // 31 bytes in all, the most allowed
    dct_problem *p = NULL;
    dct_problem_error err = {{0}};
    dct_status st = load_text("calib_given", text, &p, &err);
    CHECK(st == DCT_OK);
    if (st != DCT_OK) {
        fprintf(stderr, "%s\n", err.message);
        return;
    }
    const dct_calibration_def *c = &p->calibration;
    CHECK(c->present);
    CHECK_NEAR(c->weights.hub_speed_std, 0.0, 0.0); // given 0 is kept
    CHECK_NEAR(c->weights.stick_slip, 0.2, 0.0);    // default
    CHECK_NEAR(c->weights.friction_loss, 0.2, 0.0); // default
    CHECK_NEAR(c->weights.shift_time, 0.385, 0.0);
    CHECK_NEAR(c->reference.hub_speed_std_rpm, 150.0, 0.0);
    CHECK_NEAR(c->reference.friction_loss_J, 2718.5, 0.0);
    CHECK_NEAR(c->limits.max_friction_loss_J, 6000.0, 0.0);
    CHECK_NEAR(c->limits.max_shift_time_s, 2.0, 0.0); // = shift.max_shift_time_s, allowed
    CHECK(c->dense_grid_count == 2 && c->dense_grid[0] == 2 && c->dense_grid[1] == 201);
    CHECK(c->life_point_count == 8);
    CHECK_NEAR(c->life_points_km[7], 312500.5, 0.0);
    CHECK(strcmp(c->method, "nlopt:LN_BOBYQA") == 0);
    CHECK(c->fidelity == DCT_CALIB_FIDELITY_FULL);
    CHECK(c->max_evaluations == 100000);
    CHECK_NEAR(c->time_limit_s, 0.25, 0.0);
    CHECK(c->seed == 18446744073709551615ul);
    CHECK_NEAR(c->stick_slip_soft_scale_radps, 0.0625, 0.0);
    CHECK_NEAR(c->failure_penalty, 37.5, 0.0);
    CHECK(strcmp(c->table_prefix, "Dq250_K2_abcdefghijklmnopqrstuv") == 0 && strlen(c->table_prefix) == 31);
    dct_problem_free(p);

    // The other method families, and the edges of the integer ranges.
    static const char *const accepted[] = {
        "method: grid", "method: ipopt", "method: nlopt", "max_evaluations: 4", "seed: 0", "table_prefix: x",
    };
    for (size_t i = 0; i < sizeof accepted / sizeof accepted[0]; ++i) {
        snprintf(text, sizeof text, "%scalibration: {%s}\n", minimal_with_defaults, accepted[i]);
        st = load_text("calib_accept", text, &p, &err);
        if (st != DCT_OK) {
            fprintf(stderr, "%s: %s\n", accepted[i], err.message);
        }
        CHECK(st == DCT_OK);
        dct_problem_free(p);
    }
}

/// Errors of the section that the corpus does not cover: each names the key and the value.
static void calibration_should_reject_bad_values(void)
{
    static const struct {
        const char *section;
        dct_status status;
        const char *message;
    } cases[] = {
        {"{seed: 18446744073709551616}", DCT_ERR_VALUE, "key 'calibration.seed': value '18446744073709551616'"},
        {"{seed: -1}", DCT_ERR_VALUE, "key 'calibration.seed': value '-1': expected a non-negative integer"},
        {"{fidelity: medium}", DCT_ERR_VALUE, "key 'calibration.fidelity': value 'medium': expected one of fast, full"},
        {"{max_evaluations: 100001}", DCT_ERR_VALUE, "value '100001': expected a value in [4, 100000]"},
        {"{time_limit_s: 0}", DCT_ERR_VALUE, "key 'calibration.time_limit_s': value '0': expected > 0"},
        {"{failure_penalty: -37.5}", DCT_ERR_VALUE, "key 'calibration.failure_penalty': value '-37.5': expected > 0"},
        {"{stick_slip_soft_scale_radps: 0}", DCT_ERR_VALUE, "key 'calibration.stick_slip_soft_scale_radps'"},
        {"{dense_grid: [25, 202]}", DCT_ERR_VALUE,
         "key 'calibration.dense_grid[1]': value '202': expected a value in [2, 201]"},
        {"{dense_grid: [25]}", DCT_ERR_VALUE, "key 'calibration.dense_grid': expected exactly 2 entries (got 1)"},
        {"{method: ''}", DCT_ERR_VALUE, "key 'calibration.method': value '': expected a non-empty string"},
        {"{method: NLOPT}", DCT_ERR_VALUE,
         "key 'calibration.method': value 'NLOPT': expected one of grid, grid:levels, ipopt"},
        {"{table_prefix: DCT-K2}", DCT_ERR_VALUE, "key 'calibration.table_prefix': value 'DCT-K2'"},
        {"{table_prefix: _DCT}", DCT_ERR_VALUE, "key 'calibration.table_prefix': value '_DCT'"},
        {"{weights: {hub_speed: 1}}", DCT_ERR_PARSE, "key 'calibration.weights.hub_speed': unknown key"},
        {"{life_points_km: [0, 5e4, 1e5, 1.5e5, 2e5, 2.5e5, -3e5]}", DCT_ERR_VALUE,
         "key 'calibration.life_points_km[6]'"},
        {"7", DCT_ERR_PARSE, "key 'calibration': value '7': expected a mapping"},
    };
    static char text[sizeof minimal_with_defaults + 1024];
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
        snprintf(text, sizeof text, "%scalibration: %s\n", minimal_with_defaults, cases[i].section);
        char path[256];
        tmp_path(path, sizeof path, "calib_bad");
        CHECK(write_file(path, text, strlen(text)) == 0);
        dct_problem *p = NULL;
        dct_problem_error err = {{0}};
        dct_status st = dct_problem_load(path, &p, &err);
        if (st != cases[i].status || strstr(err.message, cases[i].message) == NULL) {
            fprintf(stderr, "%s: got %s \"%s\"\n", cases[i].section, dct_status_name(st), err.message);
        }
        CHECK(st == cases[i].status);
        CHECK_STR_CONTAINS(err.message, cases[i].message);
        check_failed_load(path, p, &err);
        remove(path);
    }
    // Without a shift, the shift-time limit only has to be > 0: 5.5 s passes here and
    // would fail against the 2 s give-up time of a shift.
    FILE *f = fopen("problems/coupled_clutches.yaml", "rb");
    CHECK(f != NULL);
    if (f == NULL) {
        return;
    }
    static char cc[1 << 14];
    size_t n = fread(cc, 1, sizeof cc - 64, f);
    fclose(f);
    snprintf(cc + n, sizeof cc - n, "calibration: {limits: {max_shift_time_s: 5.5}}\n");
    dct_problem *p = NULL;
    dct_problem_error err = {{0}};
    dct_status st = load_text("calib_noshift", cc, &p, &err);
    CHECK(st == DCT_OK);
    if (st == DCT_OK) {
        CHECK_NEAR(p->calibration.limits.max_shift_time_s, 5.5, 0.0);
        dct_problem_free(p);
    } else {
        fprintf(stderr, "%s\n", err.message);
    }
    snprintf(text, sizeof text, "%scalibration: {limits: {max_shift_time_s: 5.5}}\n", minimal_with_defaults);
    st = load_text("calib_shift", text, &p, &err);
    CHECK(st == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(err.message, "value '5.5': expected a value in (0, 2] (at most shift.max_shift_time_s)");
}

/// Copies src to dst with the first `old` replaced by `new_text`; false if `old` is absent.
static bool replace_once(char *dst, size_t cap, const char *src, const char *old, const char *new_text)
{
    const char *hit = strstr(src, old);
    if (hit == NULL) {
        return false;
    }
    int n = snprintf(dst, cap, "%.*s%s%s", (int)(hit - src), src, new_text, hit + strlen(old));
    return n >= 0 && (size_t)n < cap;
}

/// A value the file gives explicitly wins over the default, even when it is 0.
static void problem_should_keep_explicit_values_equal_to_zero(void)
{
    enum {
        CAP = sizeof minimal_with_defaults + 1024
    };
    static char a[CAP], b[CAP];
    bool ok = replace_once(a, CAP, minimal_with_defaults, "double_pair_stiffness_n_per_m: 3e8}",
                           "double_pair_stiffness_n_per_m: 3e8, damping_ratio: 0}") &&
              replace_once(b, CAP, a, "rolling_resistance_coefficient: 0.01}",
                           "rolling_resistance_coefficient: 0.01, air_density_kg_m3: 0}") &&
              replace_once(a, CAP, b, "friction_faces: 2,", "friction_faces: 2, torque_arm_m: 0.123,") &&
              // an intervention block without `enabled` switches the intervention on
              replace_once(b, CAP, a, "  map: [",
                           "  intervention: {kp_nm_per_radps: 2.5, max_reduction_nm: 40, sync_time_s: 0.25}\n"
                           "  map: [") &&
              replace_once(a, CAP, b, "name: minimal\n",
                           "name: minimal\nsolver: {integrator_full: bdf, integrator_fast: adams}\n");
    CHECK(ok);
    if (!ok) {
        return;
    }
    dct_problem *p = NULL;
    dct_problem_error err = {{0}};
    dct_status st = load_text("zeros", a, &p, &err);
    CHECK(st == DCT_OK);
    if (st != DCT_OK) {
        fprintf(stderr, "%s\n", err.message);
        return;
    }
    CHECK_NEAR(p->meshes[0].damping_ratio, 0.0, 0.0);
    CHECK_NEAR(p->vehicle->air_density_kg_m3, 0.0, 0.0);
    CHECK_NEAR(p->clutches[0].torque_arm_m, 0.123, 0.0);                    // given
    CHECK_NEAR(p->clutches[1].torque_arm_m, 2.0 * 0.00175 / 0.0225, 1e-15); // computed
    CHECK(p->engine->intervention.enabled);
    CHECK_NEAR(p->engine->intervention.kp_nm_per_radps, 2.5, 0.0);
    CHECK_NEAR(p->engine->intervention.ki_nm_per_rad, 0.0, 0.0);
    CHECK(p->solver.integrator_full == DCT_INTEGRATOR_BDF);
    CHECK(p->solver.integrator_fast == DCT_INTEGRATOR_ADAMS);
    dct_problem_free(p);

    // The same block with enabled: false keeps the intervention off.
    CHECK(replace_once(b, CAP, a, "{kp_nm_per_radps: 2.5,", "{enabled: false, kp_nm_per_radps: 2.5,"));
    st = load_text("zeros_off", b, &p, &err);
    CHECK(st == DCT_OK);
    if (st == DCT_OK) {
        CHECK(!p->engine->intervention.enabled);
        dct_problem_free(p);
    } else {
        fprintf(stderr, "%s\n", err.message);
    }
}

static void problem_should_find_elements_by_name(void)
{
    dct_problem *p = NULL;
    dct_problem_error err = {{0}};
    CHECK(dct_problem_load("problems/sedan_dct6.yaml", &p, &err) == DCT_OK);
    if (p == NULL) {
        return;
    }
    CHECK(dct_problem_body_index(p, "engine") == 0);
    CHECK(dct_problem_body_index(p, "wheels") == 11);
    CHECK(dct_problem_body_index(p, "g2_wheel") == 7);
    CHECK(dct_problem_body_index(p, "Wheels") == -1);
    CHECK(dct_problem_body_index(p, "") == -1);
    CHECK(dct_problem_body_index(p, NULL) == -1);
    CHECK(dct_problem_clutch_index(p, "odd") == 0);
    CHECK(dct_problem_clutch_index(p, "even") == 1);
    CHECK(dct_problem_clutch_index(p, "wet_lining") == -1);
    CHECK(dct_problem_friction_index(p, "wet_lining") == 0);
    CHECK(dct_problem_friction_index(p, "odd") == -1);
    CHECK(dct_problem_body_index(NULL, "engine") == -1);
    CHECK(dct_problem_clutch_index(NULL, "odd") == -1);
    CHECK(dct_problem_friction_index(NULL, "wet_lining") == -1);
    dct_problem_free(p);
}

/// Asserts the invariants of every failed load: *out NULL, one line, starts with the path.
static void check_failed_load(const char *path, dct_problem *p, const dct_problem_error *err)
{
    CHECK(p == NULL);
    CHECK(strchr(err->message, '\n') == NULL);
    CHECK(strlen(err->message) < sizeof err->message);
    CHECK(strncmp(err->message, path, strlen(path)) == 0);
    CHECK_STR_CONTAINS(err->message, "expected");
}

static void problem_case(const char *path, const char *status, const char *substring, void *user)
{
    (void)user;
    static dct_problem not_written;
    dct_problem *p = &not_written; // must be overwritten with NULL
    dct_problem_error err = {{0}};
    dct_status st = dct_problem_load(path, &p, &err);
    if (strcmp(dct_status_name(st), status) != 0 || strstr(err.message, substring) == NULL) {
        fprintf(stderr, "%s: got %s \"%s\"; expected %s with \"%s\"\n", path, dct_status_name(st), err.message, status,
                substring);
    }
    CHECK(strcmp(dct_status_name(st), status) == 0);
    CHECK_STR_CONTAINS(err.message, substring);
    check_failed_load(path, p, &err);
    if (p != NULL && p != &not_written) {
        dct_problem_free(p);
    }
}

static void problem_should_reject_every_bad_file(void)
{
    static char tsv[1 << 16];
    if (!corpus_read(bad_dir, tsv, sizeof tsv)) {
        return;
    }
    unsigned cases = corpus_each(bad_dir, tsv, problem_case, NULL);
    CHECK(cases >= 20);

    // Every file of the corpus is listed, so none is silently left out.
    DIR *dir = opendir(bad_dir);
    CHECK(dir != NULL);
    if (dir == NULL) {
        return;
    }
    for (struct dirent *d = readdir(dir); d != NULL; d = readdir(dir)) {
        size_t n = strlen(d->d_name);
        if (n > 5 && strcmp(d->d_name + n - 5, ".yaml") == 0) {
            if (!corpus_lists(tsv, d->d_name)) {
                fprintf(stderr, "%s/%s is not listed in expected.tsv\n", bad_dir, d->d_name);
            }
            CHECK(corpus_lists(tsv, d->d_name));
        }
    }
    closedir(dir);
}

/// Writes prefix + `count` copies of `unit` + suffix to a /tmp file and checks the load fails.
static void check_huge(const char *tag, const char *prefix, const char *unit, size_t count, const char *suffix,
                       dct_status want, const char *want_substring)
{
    size_t len = strlen(prefix) + strlen(unit) * count + strlen(suffix);
    char *text = malloc(len + 1);
    CHECK(text != NULL);
    if (text == NULL) {
        return;
    }
    char *o = text;
    memcpy(o, prefix, strlen(prefix));
    o += strlen(prefix);
    for (size_t i = 0; i < count; ++i) {
        memcpy(o, unit, strlen(unit));
        o += strlen(unit);
    }
    memcpy(o, suffix, strlen(suffix) + 1);

    char path[256];
    tmp_path(path, sizeof path, tag);
    CHECK(write_file(path, text, len) == 0);
    free(text);
    dct_problem *p = NULL;
    dct_problem_error err = {{0}};
    dct_status st = dct_problem_load(path, &p, &err);
    remove(path);
    if (st != want || strstr(err.message, want_substring) == NULL) {
        fprintf(stderr, "%s: got %s \"%s\"\n", tag, dct_status_name(st), err.message);
    }
    CHECK(st == want);
    CHECK_STR_CONTAINS(err.message, want_substring);
    check_failed_load(path, p, &err);
    dct_problem_free(p);
}

static void problem_should_fail_cleanly_on_lines_of_several_megabytes(void)
{
    const size_t mb4 = (size_t)4 << 20;
    const char *bodies = "bodies:\n  - {name: a, inertia_kgm2: 1}\n";
    char prefix[512];
    // A 4 MB string value: longer than description may be.
    snprintf(prefix, sizeof prefix, "name: huge\n%sdescription: ", bodies);
    check_huge("long_string", prefix, "x", mb4, "\n", DCT_ERR_VALUE, "key 'description': value 'xxxx");
    // A 4 MB flow sequence of numbers: stopped by the node cap, not by memory.
    snprintf(prefix, sizeof prefix,
             "name: huge\n%smeshes:\n  - {name: m, driver: a, driven: a, driver_teeth: 20, driven_teeth: 20, "
             "normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 1, "
             "double_pair_stiffness_n_per_m: 1, te_amplitude_m: [0",
             bodies);
    check_huge("long_sequence", prefix, ", 0", mb4 / 3, "]}\n", DCT_ERR_PARSE, "YAML nodes");
    // A 4 MB unknown key (explicit "? key" form: libyaml limits implicit keys to 1024 bytes).
    snprintf(prefix, sizeof prefix, "name: huge\n%s? ", bodies);
    check_huge("long_key", prefix, "k", mb4, "\n: 1\n", DCT_ERR_PARSE, "key 'kkkk");
    snprintf(prefix, sizeof prefix, "name: huge\n%s", bodies);
    // A 4 MB line that is not YAML: a plain scalar with no ':' where a key should be.
    check_huge("long_garbage", prefix, "y", mb4, "\n", DCT_ERR_PARSE, "YAML syntax error");
    // 4 MB of '[': stopped at the nesting cap before libyaml's stacks grow with it.
    check_huge("deep_nesting", "name: huge\ndescription: ", "[", mb4, "\n", DCT_ERR_PARSE, "nesting deeper");
}

/// The example of docs/problem-format.md loads, so the documentation cannot drift.
static void problem_format_doc_example_should_load(void)
{
    FILE *f = fopen("docs/problem-format.md", "rb");
    CHECK(f != NULL);
    if (f == NULL) {
        return;
    }
    static char doc[1 << 17];
    size_t n = fread(doc, 1, sizeof doc - 1, f);
    fclose(f);
    doc[n] = '\0';
    char *start = strstr(doc, "```yaml\n");
    char *end = start != NULL ? strstr(start + 8, "\n```") : NULL;
    CHECK(start != NULL && end != NULL);
    if (start == NULL || end == NULL) {
        return;
    }
    end[1] = '\0';
    dct_problem *p = NULL;
    dct_problem_error err = {{0}};
    dct_status st = load_text("doc_example", start + 8, &p, &err);
    CHECK(st == DCT_OK);
    if (st != DCT_OK) {
        fprintf(stderr, "%s\n", err.message);
        return;
    }
    CHECK(p->body_count == 2 && p->clutch_count == 1 && p->torque_source_count == 1);
    CHECK_NEAR(p->solver.end_time_s, 0.5, 0.0);
    dct_problem_free(p);
}

static void problem_should_report_io_errors(void)
{
    dct_problem *p = NULL;
    dct_problem_error err = {{0}};
    const char *path = "tests/bad_problems/no_such_file.yaml";
    CHECK(dct_problem_load(path, &p, &err) == DCT_ERR_IO);
    check_failed_load(path, p, &err);
    CHECK_STR_CONTAINS(err.message, "cannot open");
    // A directory opens on Linux but cannot be read.
    CHECK(dct_problem_load("tests", &p, &err) == DCT_ERR_IO);
    check_failed_load("tests", p, &err);
}

static void problem_api_should_accept_null_where_documented(void)
{
    dct_problem_free(NULL);
    dct_problem *p = NULL;
    // err may be NULL: the status alone still says what happened.
    CHECK(dct_problem_load("tests/bad_problems/zero_inertia.yaml", &p, NULL) == DCT_ERR_VALUE);
    CHECK(p == NULL);
    CHECK(dct_problem_load("problems/coupled_clutches.yaml", &p, NULL) == DCT_OK);
    dct_problem_free(p);
}

int main(void)
{
    problem_should_load_sedan_dct6();
    problem_should_load_coupled_clutches();
    problem_should_apply_documented_defaults();
    problem_should_keep_explicit_values_equal_to_zero();
    problem_should_find_elements_by_name();
    problem_should_load_calibration_of_sedan_dct6();
    problem_without_calibration_should_get_the_defaults();
    calibration_defaults_should_follow_metrics_and_shift();
    calibration_should_keep_given_values_and_default_the_rest();
    calibration_should_reject_bad_values();
    problem_should_reject_every_bad_file();
    problem_should_fail_cleanly_on_lines_of_several_megabytes();
    problem_format_doc_example_should_load();
    problem_should_report_io_errors();
    problem_api_should_accept_null_where_documented();
    return check_report("test_problem");
}
