// SPDX-License-Identifier: MIT
// Pass 3a of the problem loader (problem_impl.h): the defaults of the optional keys the
// file did not give (docs/problem-format.md lists them).
#include <assert.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "problem/problem_impl.h"

static void default_range(dct_control_range *r, const key_map *km, const char *path)
{
    if (!dct_problem_key_map_has(km, "%s.nominal", path)) {
        r->nominal = 0.5 * (r->min + r->max);
    }
    if (!dct_problem_key_map_has(km, "%s.levels", path)) {
        r->levels[0] = r->min;
        r->levels[1] = r->nominal;
        r->levels[2] = r->max;
        r->level_count = 3;
    }
}

/// Defaults of the shift-control keys (docs/model.md "Coordinated handover" derives each).
static void default_shift_control(dct_shift_def *s, const key_map *km)
{
    if (!dct_problem_key_map_has(km, "shift.control")) {
        s->control = DCT_SHIFT_CONTROL_COORDINATED;
    }
    if (!dct_problem_key_map_has(km, "shift.tie_up_margin")) {
        s->tie_up_margin = 0.1;
    }
    dct_slip_control_def *sc = &s->slip_control;
    if (!dct_problem_key_map_has(km, "shift.slip_control.crossover_radps")) {
        sc->crossover_radps = 12.0;
    }
    if (!dct_problem_key_map_has(km, "shift.slip_control.accel_filter_s")) {
        sc->accel_filter_s = 0.02;
    }
    if (!dct_problem_key_map_has(km, "shift.slip_control.target_rpm")) {
        sc->target_rpm = 25.0;
    }
    if (!dct_problem_key_map_has(km, "shift.slip_control.band_rpm")) {
        sc->band_rpm = 50.0;
    }
    if (!dct_problem_key_map_has(km, "shift.slip_control.approach_time_s")) {
        sc->approach_time_s = 0.07;
    }
}

/// Life axis of the calibration tables when the file gives none: every 25 000 km up to
/// 300 000 km, the end of the last friction stage of the reference problem. The friction
/// changes between the first and last stage midpoints, so the table resolves that range
/// (points on the end plateaus share one search, docs/calibration.md).
static const double default_life_points_km[] = {0.0,      25000.0,  50000.0,  75000.0,  100000.0, 125000.0, 150000.0,
                                                175000.0, 200000.0, 225000.0, 250000.0, 275000.0, 300000.0};

/// Defaults of the cost terms beyond the paper's four: weight 0, so the cost stays the
/// paper's unless the file asks for them; the references are the micro-slip band's half
/// width (25 rpm) and its width (50 rpm), the sizes that matter for the end state.
static void default_calibration_extra(dct_calibration_def *c, const key_map *km)
{
    if (!dct_problem_key_map_has(km, "calibration.reference.self_excitation_rpm")) {
        c->reference.self_excitation_rpm = 25.0;
    }
    if (!dct_problem_key_map_has(km, "calibration.reference.shuffle_rpm")) {
        c->reference.shuffle_rpm = 50.0;
    }
}

/// Defaults of the metrics added for issue 11 and of the synchronisation rule
/// (docs/metrics.md, "Synchronisation" and "Metrics that separate the phenomena").
static void default_sync_metrics(dct_problem *p, const key_map *km)
{
    if (p->shift != NULL) {
        if (!dct_problem_key_map_has(km, "shift.sync_band_rpm")) {
            p->shift->sync_band_rpm = 50.0;
        }
        if (!dct_problem_key_map_has(km, "shift.sync_dwell_s")) {
            p->shift->sync_dwell_s = 0.2;
        }
    }
    dct_metrics_def *mt = &p->metrics;
    if (!dct_problem_key_map_has(km, "metrics.self_excitation_highpass_hz")) {
        mt->self_excitation_highpass_hz = 25.0;
    }
    if (!dct_problem_key_map_has(km, "metrics.self_excitation_window_s")) {
        mt->self_excitation_window_s = 0.1;
    }
    if (!dct_problem_key_map_has(km, "metrics.shuffle_band_hz")) {
        mt->shuffle_band_hz[0] = 1.5;
        mt->shuffle_band_hz[1] = 12.0;
        mt->shuffle_band_count = 2;
    }
    if (!dct_problem_key_map_has(km, "metrics.shuffle_window_s")) {
        mt->shuffle_window_s = 0.5;
    }
    if (!dct_problem_key_map_has(km, "metrics.mesh_average_window_s")) {
        mt->mesh_average_window_s = 0.05;
    }
}

/// Each torque level's reference and limit defaults to the calibration section's, key by key.
static void default_calibration_levels(dct_calibration_def *c, const key_map *km)
{
    if (!dct_problem_key_map_has(km, "calibration.torque_reserve_factor")) {
        c->torque_reserve_factor = 1.2;
    }
    if (!dct_problem_key_map_has(km, "calibration.smoothing_weight")) {
        c->smoothing_weight = 0.02;
    }
    if (!dct_problem_key_map_has(km, "calibration.warm_start")) {
        c->warm_start = false; // opt-in (results/bench_calibrate.md, "Fewer simulations")
    }
    if (!dct_problem_key_map_has(km, "calibration.noise_stop")) {
        c->noise_stop = false;
    }
    if (!dct_problem_key_map_has(km, "calibration.cost_noise_rel")) {
        c->cost_noise_rel = NAN; // the search fidelity's own (dct_calib_cost_noise_rel)
    }
    for (unsigned i = 0; i < c->torque_level_count; ++i) {
        dct_calibration_level *l = &c->torque_levels[i];
        const dct_calibration_reference *r = &c->reference;
        if (!dct_problem_key_map_has(km, "calibration.torque_levels[%u].reference.hub_speed_std_rpm", i)) {
            l->reference.hub_speed_std_rpm = r->hub_speed_std_rpm;
        }
        if (!dct_problem_key_map_has(km, "calibration.torque_levels[%u].reference.stick_slip_count", i)) {
            l->reference.stick_slip_count = r->stick_slip_count;
        }
        if (!dct_problem_key_map_has(km, "calibration.torque_levels[%u].reference.friction_loss_J", i)) {
            l->reference.friction_loss_J = r->friction_loss_J;
        }
        if (!dct_problem_key_map_has(km, "calibration.torque_levels[%u].reference.shift_time_s", i)) {
            l->reference.shift_time_s = r->shift_time_s;
        }
        if (!dct_problem_key_map_has(km, "calibration.torque_levels[%u].reference.self_excitation_rpm", i)) {
            l->reference.self_excitation_rpm = r->self_excitation_rpm;
        }
        if (!dct_problem_key_map_has(km, "calibration.torque_levels[%u].reference.shuffle_rpm", i)) {
            l->reference.shuffle_rpm = r->shuffle_rpm;
        }
        if (!dct_problem_key_map_has(km, "calibration.torque_levels[%u].limits.max_friction_loss_J", i)) {
            l->limits.max_friction_loss_J = c->limits.max_friction_loss_J;
        }
        if (!dct_problem_key_map_has(km, "calibration.torque_levels[%u].limits.max_shift_time_s", i)) {
            l->limits.max_shift_time_s = c->limits.max_shift_time_s;
        }
    }
}

/// Defaults of the calibration section, key by key: a partial section keeps the
/// defaults of the keys it leaves out. Runs after the metrics and shift defaults,
/// because two defaults derive from them.
static void default_calibration(dct_problem *p, const key_map *km)
{
    dct_calibration_def *c = &p->calibration;
    c->present = dct_problem_key_map_has(km, "calibration");

    dct_calibration_weights *w = &c->weights;
    if (!dct_problem_key_map_has(km, "calibration.weights.hub_speed_std")) {
        w->hub_speed_std = 0.4;
    }
    if (!dct_problem_key_map_has(km, "calibration.weights.stick_slip")) {
        w->stick_slip = 0.2;
    }
    if (!dct_problem_key_map_has(km, "calibration.weights.friction_loss")) {
        w->friction_loss = 0.2;
    }
    if (!dct_problem_key_map_has(km, "calibration.weights.shift_time")) {
        w->shift_time = 0.2;
    }

    dct_calibration_reference *r = &c->reference;
    if (!dct_problem_key_map_has(km, "calibration.reference.hub_speed_std_rpm")) {
        r->hub_speed_std_rpm = 150.0;
    }
    if (!dct_problem_key_map_has(km, "calibration.reference.stick_slip_count")) {
        r->stick_slip_count = 5.0;
    }
    if (!dct_problem_key_map_has(km, "calibration.reference.friction_loss_J")) {
        r->friction_loss_J = 3000.0;
    }
    if (!dct_problem_key_map_has(km, "calibration.reference.shift_time_s")) {
        r->shift_time_s = 0.4;
    }
    default_calibration_extra(c, km);

    dct_calibration_limits *l = &c->limits;
    if (!dct_problem_key_map_has(km, "calibration.limits.max_friction_loss_J")) {
        l->max_friction_loss_J = 6000.0;
    }
    if (!dct_problem_key_map_has(km, "calibration.limits.max_shift_time_s")) {
        // A default must not make a valid file invalid: a shift that gives up before
        // 0.8 s caps the limit at its own give-up time.
        l->max_shift_time_s = 0.8;
        if (p->shift != NULL && p->shift->max_shift_time_s < l->max_shift_time_s) {
            l->max_shift_time_s = p->shift->max_shift_time_s;
        }
    }

    if (!dct_problem_key_map_has(km, "calibration.dense_grid")) {
        c->dense_grid[0] = 25;
        c->dense_grid[1] = 25;
        c->dense_grid_count = 2;
    }
    if (!dct_problem_key_map_has(km, "calibration.life_points_km")) {
        enum {
            N = sizeof default_life_points_km / sizeof default_life_points_km[0]
        };
        static_assert(N <= DCT_CALIBRATION_MAX_LIFE_POINTS, "default life axis fits the inline array");
        memcpy(c->life_points_km, default_life_points_km, sizeof default_life_points_km);
        c->life_point_count = N;
    }
    if (!dct_problem_key_map_has(km, "calibration.method")) {
        snprintf(c->method, sizeof c->method, "%s", "nlopt");
    }
    if (!dct_problem_key_map_has(km, "calibration.fidelity")) {
        c->fidelity = DCT_CALIB_FIDELITY_FAST;
    }
    if (!dct_problem_key_map_has(km, "calibration.max_evaluations")) {
        c->max_evaluations = 60;
    }
    if (!dct_problem_key_map_has(km, "calibration.time_limit_s")) {
        c->time_limit_s = 900.0;
    }
    if (!dct_problem_key_map_has(km, "calibration.seed")) {
        c->seed = 20201ul;
    }
    if (!dct_problem_key_map_has(km, "calibration.stick_slip_soft_scale_radps")) {
        // The soft count of the smooth cost uses the same slip scale as the hard count.
        double h = p->metrics.stick_slip_hysteresis_radps;
        c->stick_slip_soft_scale_radps = h != 0.0 ? h : 1.0;
    }
    if (!dct_problem_key_map_has(km, "calibration.failure_penalty")) {
        c->failure_penalty = 100.0;
    }
    if (!dct_problem_key_map_has(km, "calibration.table_prefix")) {
        snprintf(c->table_prefix, sizeof c->table_prefix, "%s", "DCT");
    }
    default_calibration_levels(c, km);
}

/// Fills optional keys the file did not give (docs/problem-format.md lists them).
/// libcyaml leaves absent keys zero, so only non-zero defaults are written here.
void dct_problem_apply_defaults(dct_problem *p, const key_map *km)
{
    for (unsigned i = 0; i < p->friction_count; ++i) {
        dct_friction_def *f = &p->frictions[i];
        if (!dct_problem_key_map_has(km, "frictions[%u].peak", i)) {
            f->peak = 1.0;
        }
        if (!dct_problem_key_map_has(km, "frictions[%u].mu_min", i)) {
            f->mu_min = 0.02;
        }
        for (unsigned s = 0; s < f->stage_count; ++s) {
            if (!dct_problem_key_map_has(km, "frictions[%u].stages[%u].mu_k", i, s)) {
                f->stages[s].mu_k = f->stages[s].mu_s;
            }
        }
    }
    for (unsigned i = 0; i < p->clutch_count; ++i) {
        dct_clutch_def *c = &p->clutches[i];
        if (!dct_problem_key_map_has(km, "clutches[%u].lock_tolerance_radps", i)) {
            c->lock_tolerance_radps = 0.5;
        }
        if (!dct_problem_key_map_has(km, "clutches[%u].max_line_pressure_bar", i)) {
            c->max_line_pressure_bar = 10.0;
        }
        // torque_arm_m for pressure actuation is derived during validation, after the
        // geometry is known to be sound.
    }
    for (unsigned i = 0; i < p->mesh_count; ++i) {
        dct_mesh_def *m = &p->meshes[i];
        if (!dct_problem_key_map_has(km, "meshes[%u].harmonics", i)) {
            m->harmonics = 7;
        }
        if (!dct_problem_key_map_has(km, "meshes[%u].damping_ratio", i)) {
            m->damping_ratio = 0.07;
        }
    }
    if (p->engine != NULL) {
        if (!dct_problem_key_map_has(km, "engine.torque_time_constant_s")) {
            p->engine->torque_time_constant_s = 0.05;
        }
        if (!dct_problem_key_map_has(km, "engine.reported_torque_factor")) {
            p->engine->reported_torque_factor = 1.0;
        }
        // Giving an intervention block switches the intervention on unless it says enabled: false.
        if (!dct_problem_key_map_has(km, "engine.intervention.enabled")) {
            p->engine->intervention.enabled = dct_problem_key_map_has(km, "engine.intervention");
        }
        // The same for the open-loop reduction; it takes off nothing unless told.
        if (!dct_problem_key_map_has(km, "engine.torque_reduction.enabled")) {
            p->engine->torque_reduction.enabled = dct_problem_key_map_has(km, "engine.torque_reduction");
        }
    }
    if (p->vehicle != NULL) {
        if (!dct_problem_key_map_has(km, "vehicle.air_density_kg_m3")) {
            p->vehicle->air_density_kg_m3 = 1.206;
        }
        if (!dct_problem_key_map_has(km, "vehicle.gravity_m_s2")) {
            p->vehicle->gravity_m_s2 = 9.81;
        }
        if (!dct_problem_key_map_has(km, "vehicle.speed_reading_gain")) {
            p->vehicle->speed_reading_gain = 1.0;
        }
    }
    if (p->shift != NULL) {
        dct_shift_def *s = p->shift;
        if (!dct_problem_key_map_has(km, "shift.off_going_step_margin")) {
            s->off_going_step_margin = 1.3;
        }
        // The paper's profile: the pulse fills the whole fill time, the release starts at its end.
        if (!dct_problem_key_map_has(km, "shift.fill_pulse_time_s")) {
            s->fill_pulse_time_s = s->fill_time_s;
        }
        if (!dct_problem_key_map_has(km, "shift.off_going_release_delay_s")) {
            s->off_going_release_delay_s = s->fill_time_s;
        }
        if (!dct_problem_key_map_has(km, "shift.off_going_step")) {
            s->off_going_step = true;
        }
        if (!dct_problem_key_map_has(km, "shift.settle_time_s")) {
            s->settle_time_s = 0.3;
        }
        if (!dct_problem_key_map_has(km, "shift.post_shift_time_s")) {
            s->post_shift_time_s = 0.3;
        }
        if (!dct_problem_key_map_has(km, "shift.max_shift_time_s")) {
            s->max_shift_time_s = 2.0;
        }
        default_range(&s->rise_rate_bar_per_s, km, "shift.rise_rate_bar_per_s");
        default_range(&s->max_pressure_bar, km, "shift.max_pressure_bar");
        default_shift_control(s, km);
    }
    if (!dct_problem_key_map_has(km, "initial.mode")) {
        p->initial.mode = DCT_INITIAL_EXPLICIT;
    }
    dct_solver_def *sv = &p->solver;
    if (!dct_problem_key_map_has(km, "solver.integrator_full")) {
        sv->integrator_full = DCT_INTEGRATOR_ADAMS;
    }
    if (!dct_problem_key_map_has(km, "solver.integrator_fast")) {
        sv->integrator_fast = DCT_INTEGRATOR_BDF;
    }
    if (!dct_problem_key_map_has(km, "solver.rtol")) {
        sv->rtol = 1e-6;
    }
    if (!dct_problem_key_map_has(km, "solver.atol_angle_rad")) {
        sv->atol_angle_rad = 1e-8;
    }
    if (!dct_problem_key_map_has(km, "solver.atol_speed_radps")) {
        sv->atol_speed_radps = 1e-6;
    }
    if (!dct_problem_key_map_has(km, "solver.atol_displacement_m")) {
        sv->atol_displacement_m = 1e-10;
    }
    if (!dct_problem_key_map_has(km, "solver.output_interval_s")) {
        sv->output_interval_s = 2e-4;
    }
    if (!dct_problem_key_map_has(km, "solver.end_time_s")) {
        sv->end_time_s = 1.0;
    }
    if (!dct_problem_key_map_has(km, "solver.erk_method")) {
        sv->erk_method = DCT_ERK_CASH_KARP_6_4_5;
    }
    if (!dct_problem_key_map_has(km, "solver.full_tolerance_factor")) {
        sv->full_tolerance_factor = 1.0;
    }
    if (!dct_problem_key_map_has(km, "solver.max_steps")) {
        sv->max_steps = 500000;
    }
    if (!dct_problem_key_map_has(km, "solver.lock_stabilisation_s")) {
        sv->lock_stabilisation_s = 1e-3;
    }
    if (!dct_problem_key_map_has(km, "solver.damping_scale")) {
        sv->damping_scale = 1.0;
    }
    dct_metrics_def *mt = &p->metrics;
    if (!dct_problem_key_map_has(km, "metrics.stick_slip_hysteresis_radps")) {
        mt->stick_slip_hysteresis_radps = 1.0;
    }
    if (!dct_problem_key_map_has(km, "metrics.sensor_sample_hz")) {
        mt->sensor_sample_hz = 500.0;
    }
    if (!dct_problem_key_map_has(km, "metrics.sensor_cutoff_hz")) {
        mt->sensor_cutoff_hz = 150.0;
    }
    if (!dct_problem_key_map_has(km, "metrics.engagements_per_km")) {
        mt->engagements_per_km = 4.805;
    }
    default_sync_metrics(p, km);
    default_calibration(p, km);
}
