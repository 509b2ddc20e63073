// SPDX-License-Identifier: MIT
/// Shift-quality metrics (paper section 4, eq. 51-52); every definition is in
/// docs/metrics.md and this file computes exactly those.
#include "dctcal/metrics.h"

#include "dctcal/fsutil.h"

#include "base/json.h"
#include "metrics/phenomena.h"

#include <assert.h>
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/// Hysteresis values of the stick-slip sensitivity table (rad/s).
static const double sensitivity_hysteresis_radps[DCT_METRICS_SENSITIVITY_POINTS] = {0.0, 0.25, 0.5, 1.0, 2.0, 5.0};

/// A row is on the output grid when its time is within this fraction of the output
/// interval of t0 + k*interval; the same tolerance widens the window edges.
#define METRICS_GRID_TOL 1e-3

double dct_metrics_detrended_std(const double *t, const double *y, size_t n)
{
    if (n < 3) {
        return NAN;
    }
    assert(t != NULL && y != NULL);
    /* Centre first: hub speeds are ~1e3 rpm with ripple of ~1 rpm and times are
       offset from zero, so raw sums of t^2 and t*y would cancel catastrophically. */
    double t_mean = 0.0, y_mean = 0.0;
    for (size_t i = 0; i < n; ++i) {
        t_mean += t[i];
        y_mean += y[i];
    }
    t_mean /= (double)n;
    y_mean /= (double)n;
    double stt = 0.0, sty = 0.0;
    for (size_t i = 0; i < n; ++i) {
        double dt = t[i] - t_mean, dy = y[i] - y_mean;
        stt += dt * dt;
        sty += dt * dy;
    }
    if (!(stt > 0.0)) {
        return NAN; /* all t equal (no line is defined), or NaN input */
    }
    double slope = sty / stt;
    /* Residuals formed explicitly (not Syy - slope*Sty), which would cancel when the
       trend dominates the ripple. */
    double ss = 0.0;
    for (size_t i = 0; i < n; ++i) {
        double r = (y[i] - y_mean) - slope * (t[i] - t_mean);
        ss += r * r;
    }
    return sqrt(ss / (double)n);
}

/// Collects the (time, value) pairs of grid rows with time in [t_lo, t_hi] (both
/// widened by the grid tolerance). Grid rows: time within tol of t0 + k*dt, t0 the
/// first row's time, and only the first row of each k (an event at a grid instant
/// repeats the time stamp; events between grid instants are off the grid).
static size_t grid_window(const dct_trace *trace, int time_col, int value_col, double dt, double t_lo, double t_hi,
                          double *t_out, double *v_out)
{
    size_t n = 0;
    if (trace->row_count == 0) {
        return 0;
    }
    double tol = METRICS_GRID_TOL * dt;
    double t0 = dct_trace_at(trace, 0, (size_t)time_col);
    long long last_k = -1;
    for (size_t r = 0; r < trace->row_count; ++r) {
        double t = dct_trace_at(trace, r, (size_t)time_col);
        if (!isfinite(t)) {
            continue;
        }
        double kf = nearbyint((t - t0) / dt);
        if (kf < 0.0 || kf > 9e15 || fabs(t - (t0 + kf * dt)) > tol) {
            continue; /* off the grid: an event row */
        }
        long long k = (long long)kf;
        if (k <= last_k) {
            continue; /* repeated grid instant */
        }
        last_k = k;
        if (t < t_lo - tol || t > t_hi + tol) {
            continue;
        }
        t_out[n] = t;
        v_out[n] = dct_trace_at(trace, r, (size_t)value_col);
        ++n;
    }
    return n;
}

static unsigned count_episodes(const dct_sim_result *result, double hysteresis_radps)
{
    assert(result->episode_count == 0 || result->episodes != NULL);
    unsigned count = 0;
    for (size_t i = 0; i < result->episode_count; ++i) {
        if (result->episodes[i].peak_slip_radps >= hysteresis_radps && count < UINT_MAX) {
            ++count;
        }
    }
    return count;
}

static void phenomena_clear(dct_metrics *m)
{
    m->self_excitation_rpm = m->shuffle_rpm = m->handover_share_min = NAN;
    m->tie_up_nm = m->tie_up_j = m->mesh_dynamic_factor_max = m->min_hub_speed_rpm = NAN;
    m->mesh_local_factor_max = m->hub_speed_dip_rpm = NAN;
    m->vehicle_accel_before_mps2 = m->vehicle_accel_peak_mps2 = NAN;
    for (int g = 0; g < DCT_METRICS_MAX_MESHES; ++g) {
        m->mesh_dynamic_factor[g] = m->mesh_local_factor[g] = NAN;
        m->mesh_separations[g] = -1;
    }
    m->slip_reversal = -1;
}

/// A run that did not synchronise has no metric (docs/metrics.md): only the counters that
/// say why stay (raw_lock_to_slip, the sensitivity table is cleared with the count).
static void blank_unsynchronised(dct_metrics *m)
{
    m->shift_time_s = m->hub_speed_std_rpm = m->friction_loss_j = m->end_slip_rpm = NAN;
    m->stick_slip_soft = NAN;
    m->stick_slip_count = 0;
    for (int i = 0; i < DCT_METRICS_SENSITIVITY_POINTS; ++i) {
        m->sensitivity_count[i] = 0;
    }
    phenomena_clear(m);
}

static void metrics_clear(dct_metrics *m)
{
    memset(m, 0, sizeof *m);
    phenomena_clear(m);
    m->synchronised = false;
    m->shift_time_s = NAN;
    m->hub_speed_std_rpm = NAN;
    m->friction_loss_j = NAN;
    m->end_slip_rpm = NAN;
    m->micro_slip_threshold_nm = NAN;
    m->window_start_s = NAN;
    m->window_end_s = NAN;
    m->hysteresis_radps = NAN;
    for (int i = 0; i < DCT_METRICS_SENSITIVITY_POINTS; ++i) {
        m->sensitivity_hysteresis_radps[i] = sensitivity_hysteresis_radps[i];
    }
}

dct_status dct_metrics_compute(const dct_model *model, const dct_sim_result *result, dct_metrics *out)
{
    assert(model != NULL && result != NULL && out != NULL);
    metrics_clear(out);

    /* Quantities that need no trace first, so a caller gets them even when the
       trace-based ones fail. */
    out->window_start_s = result->t_command_s;
    out->window_end_s = result->t_end_s;
    out->synchronised = result->synchronised && isfinite(result->t_sync_s) && isfinite(result->t_command_s);
    out->shift_time_s = out->synchronised ? result->t_sync_s - result->t_command_s : NAN;
    out->micro_slip_threshold_nm = result->micro_slip_threshold_nm;
    out->raw_lock_to_slip = result->raw_lock_to_slip > UINT_MAX ? UINT_MAX : (unsigned)result->raw_lock_to_slip;
    for (int i = 0; i < DCT_METRICS_SENSITIVITY_POINTS; ++i) {
        out->sensitivity_count[i] = count_episodes(result, sensitivity_hysteresis_radps[i]);
    }

    if (model->clutch_count < 0 ||
        (size_t)model->clutch_count > sizeof result->friction_loss_j / sizeof result->friction_loss_j[0]) {
        return DCT_ERR_VALUE;
    }
    /* Eq. (52) for each clutch, integrated by the simulator as a quadrature; the
       metric is the sum over both (all) clutches. */
    double loss = 0.0;
    for (int c = 0; c < model->clutch_count; ++c) {
        loss += result->friction_loss_j[c];
    }
    out->friction_loss_j = loss;

    double hysteresis = model->metrics.stick_slip_hysteresis_radps;
    if (!(hysteresis >= 0.0) || !isfinite(hysteresis)) {
        return DCT_ERR_VALUE;
    }
    out->hysteresis_radps = hysteresis;
    out->stick_slip_count = count_episodes(result, hysteresis);
    // Smooth surrogate for the optimisers: each episode counts p^2/(p^2 + h^2), so an
    // episode that appears with a tiny peak adds almost nothing (continuous in the inputs).
    double h = hysteresis > 0.0 ? hysteresis : 1.0;
    out->stick_slip_soft = 0.0;
    for (size_t e = 0; e < result->episode_count; ++e) {
        double pk = result->episodes[e].peak_slip_radps;
        out->stick_slip_soft += pk * pk / (pk * pk + h * h);
    }

    if (model->on_coming_clutch < 0 || model->on_coming_clutch >= model->clutch_count) {
        return DCT_ERR_VALUE;
    }
    const dct_model_clutch *on = &model->clutches[model->on_coming_clutch];
    if (on->b < 0 || on->b >= model->body_count) {
        return DCT_ERR_VALUE;
    }
    double dt = model->solver.output_interval_s;
    if (!(dt > 0.0) || !isfinite(dt)) {
        return DCT_ERR_VALUE;
    }
    const dct_trace *trace = result->trace;
    if (trace == NULL) {
        return DCT_ERR_VALUE;
    }
    if (!isfinite(result->t_command_s) || !isfinite(result->t_end_s) || result->t_end_s < result->t_command_s) {
        return DCT_ERR_VALUE;
    }

    char name[DCT_NAME_MAX + 32];
    int time_col = dct_trace_column(trace, "time_s");
    snprintf(name, sizeof name, "%s_speed_rpm", model->bodies[on->b].name);
    int hub_col = dct_trace_column(trace, name);
    snprintf(name, sizeof name, "%s_slip_rpm", on->name);
    int slip_col = dct_trace_column(trace, name);
    if (time_col < 0 || hub_col < 0 || slip_col < 0) {
        return DCT_ERR_VALUE;
    }

    size_t cap = trace->row_count > 0 ? trace->row_count : 1;
    double *ts = malloc(cap * sizeof *ts);
    double *vs = malloc(cap * sizeof *vs);
    if (ts == NULL || vs == NULL) {
        free(ts);
        free(vs);
        return DCT_ERR_NOMEM;
    }

    /* Eq. (51) as read in docs/metrics.md: hub speed about its LS trend, over the command
       to the post-shift time after synchronisation (the run itself lasts longer when the
       shuffle window does). */
    double t_hi =
        out->synchronised ? fmin(result->t_sync_s + model->shift.post_shift_time_s, result->t_end_s) : result->t_end_s;
    out->window_end_s = t_hi;
    size_t n = grid_window(trace, time_col, hub_col, dt, result->t_command_s, t_hi, ts, vs);
    out->hub_speed_std_rpm = dct_metrics_detrended_std(ts, vs, n);

    /* End-of-shift slip: the micro-slip the clutch runs in after synchronisation. */
    dct_status st = DCT_OK;
    if (out->synchronised) {
        n = grid_window(trace, time_col, slip_col, dt, result->t_sync_s, t_hi, ts, vs);
        if (n > 0) {
            double sum = 0.0;
            for (size_t i = 0; i < n; ++i) {
                sum += fabs(vs[i]);
            }
            out->end_slip_rpm = sum / (double)n;
        }
        size_t *grid = malloc(cap * sizeof *grid);
        st = grid != NULL ? DCT_OK : DCT_ERR_NOMEM;
        if (grid != NULL) {
            size_t ng = dct_metrics_grid_rows(trace, time_col, dt, grid);
            st = dct_metrics_phenomena(model, result, grid, ng, t_hi, out);
        }
        free(grid);
    } else {
        blank_unsynchronised(out);
    }
    free(ts);
    free(vs);
    return st;
}

/* ---- metrics.json ------------------------------------------------------- */

/// Significant digits of every number (17: a double round-trips).
#define METRICS_JSON_DIGITS 17

static json_t *num(double v)
{
    return dct_json_real(v, METRICS_JSON_DIGITS);
}

/// A counter of the run, or null without a run.
static json_t *count_or_null(const dct_sim_result *r, long long v)
{
    return r != NULL ? json_integer(v) : json_null();
}

/// The metrics that separate the phenomena (docs/metrics.md): null when not synchronised.
static int add_phenomena(json_t *o, const dct_metrics *m)
{
    int ok = 1;
    ok &= dct_json_set(o, "self_excitation_rpm", num(m->self_excitation_rpm));
    ok &= dct_json_set(o, "shuffle_rpm", num(m->shuffle_rpm));
    ok &= dct_json_set(o, "handover_share_min", num(m->handover_share_min));
    ok &= dct_json_set(o, "tie_up_Nm", num(m->tie_up_nm));
    ok &= dct_json_set(o, "tie_up_J", num(m->tie_up_j));
    json_t *meshes = json_object();
    ok &= dct_json_set(o, "mesh_dynamic_factor", meshes);
    for (int g = 0; ok && g < m->mesh_count; ++g) {
        ok &= dct_json_set(meshes, m->mesh_names[g], num(m->mesh_dynamic_factor[g]));
    }
    ok &= dct_json_set(o, "mesh_dynamic_factor_max", num(m->mesh_dynamic_factor_max));
    json_t *local = json_object(), *separations = json_object();
    ok &= dct_json_set(o, "mesh_local_factor", local);
    for (int g = 0; ok && g < m->mesh_count; ++g) {
        ok &= dct_json_set(local, m->mesh_names[g], num(m->mesh_local_factor[g]));
    }
    ok &= dct_json_set(o, "mesh_local_factor_max", num(m->mesh_local_factor_max));
    ok &= dct_json_set(o, "mesh_separations", separations);
    for (int g = 0; ok && g < m->mesh_count; ++g) {
        int s = m->mesh_separations[g];
        ok &= dct_json_set(separations, m->mesh_names[g], s < 0 ? json_null() : json_integer(s));
    }
    ok &= dct_json_set(o, "min_hub_speed_rpm", num(m->min_hub_speed_rpm));
    ok &= dct_json_set(o, "hub_speed_dip_rpm", num(m->hub_speed_dip_rpm));
    ok &= dct_json_set(o, "vehicle_accel_before_mps2", num(m->vehicle_accel_before_mps2));
    ok &= dct_json_set(o, "vehicle_accel_peak_mps2", num(m->vehicle_accel_peak_mps2));
    ok &= dct_json_set(o, "slip_reversal", m->slip_reversal < 0 ? json_null() : json_boolean(m->slip_reversal));
    return ok;
}

/// The synchronisation record of the run (docs/metrics.md, "Synchronisation"): the rule,
/// the counters and why it did not synchronise; null without a run.
static int add_sync(json_t *o, const dct_sim_result *r)
{
    double nan = NAN;
    int ok = 1;
    ok &= dct_json_set(o, "sync_reason", dct_json_text(r != NULL && r->sync_reason[0] ? r->sync_reason : NULL));
    ok &= dct_json_set(o, "sync_band_rpm", num(r != NULL ? r->sync_band_rpm : nan));
    ok &= dct_json_set(o, "sync_dwell_s", num(r != NULL ? r->sync_dwell_s : nan));
    ok &= dct_json_set(o, "t_sync_confirmed_s", num(r != NULL ? r->t_sync_confirmed_s : nan));
    ok &= dct_json_set(o, "t_slip_end_s", num(r != NULL ? r->t_slip_end_s : nan));
    ok &= dct_json_set(o, "band_entries", count_or_null(r, r != NULL ? r->band_entries : 0));
    ok &= dct_json_set(o, "band_exits", count_or_null(r, r != NULL ? r->band_exits : 0));
    ok &= dct_json_set(o, "slip_reversal_count", count_or_null(r, r != NULL ? r->slip_reversals : 0));
    ok &= dct_json_set(o, "t_first_reversal_s", num(r != NULL ? r->t_first_reversal_s : nan));
    ok &= dct_json_set(o, "longest_band_stay_s", num(r != NULL ? r->longest_band_stay_s : nan));
    return ok;
}

/// The metrics proper: the shift-quality values and the stick-slip sensitivity table.
static int add_metrics(json_t *o, const dct_metrics *m)
{
    int ok = 1;
    ok &= dct_json_set(o, "synchronised", json_boolean(m->synchronised));
    ok &= dct_json_set(o, "shift_time_s", num(m->shift_time_s));
    ok &= dct_json_set(o, "hub_speed_std_rpm", num(m->hub_speed_std_rpm));
    // A count is a metric too: null when the run did not synchronise.
    ok &= dct_json_set(o, "stick_slip_count", m->synchronised ? json_integer(m->stick_slip_count) : json_null());
    ok &= dct_json_set(o, "stick_slip_soft", num(m->stick_slip_soft));
    ok &= dct_json_set(o, "stick_slip_hysteresis_radps", num(m->hysteresis_radps));
    ok &= dct_json_set(o, "raw_lock_to_slip", json_integer(m->raw_lock_to_slip));
    json_t *table = json_array();
    ok &= dct_json_set(o, "stick_slip_sensitivity", table);
    for (int i = 0; ok && i < DCT_METRICS_SENSITIVITY_POINTS; ++i) {
        json_t *row = json_object();
        ok &= dct_json_set(row, "hysteresis_radps", num(m->sensitivity_hysteresis_radps[i]));
        ok &= dct_json_set(row, "count", m->synchronised ? json_integer(m->sensitivity_count[i]) : json_null());
        ok &= row != NULL && json_array_append_new(table, row) == 0;
    }
    ok &= dct_json_set(o, "friction_loss_J", num(m->friction_loss_j));
    ok &= dct_json_set(o, "end_slip_rpm", num(m->end_slip_rpm));
    ok &= dct_json_set(o, "micro_slip_threshold_Nm", num(m->micro_slip_threshold_nm));
    ok &= dct_json_set(o, "window_start_s", num(m->window_start_s));
    ok &= dct_json_set(o, "window_end_s", num(m->window_end_s));
    return ok && add_phenomena(o, m);
}

/// Key instants and effective inputs of the run, its solver statistics and energy ledger
/// (null without a run).
static int add_run(json_t *o, const dct_sim_result *r)
{
    double nan = NAN;
    int ok = 1;
    ok &= dct_json_set(o, "t_command_s", num(r != NULL ? r->t_command_s : nan));
    ok &= dct_json_set(o, "t_sync_s", num(r != NULL ? r->t_sync_s : nan));
    ok &= dct_json_set(o, "t_end_s", num(r != NULL ? r->t_end_s : nan));
    ok &= dct_json_set(o, "rise_rate_bar_per_s", num(r != NULL ? r->rise_rate_bar_per_s : nan));
    ok &= dct_json_set(o, "max_pressure_bar", num(r != NULL ? r->max_pressure_bar : nan));
    ok &= dct_json_set(o, "mu_s", num(r != NULL ? r->mu_s : nan));
    ok &= dct_json_set(o, "k_per_mps", num(r != NULL ? r->k_per_mps : nan));
    ok &= dct_json_set(o, "mu_k", num(r != NULL ? r->mu_k : nan));
    ok &= dct_json_set(o, "alpha_s_per_m", num(r != NULL ? r->alpha_s_per_m : nan));
    ok &= add_sync(o, r);

    json_t *solver = json_object();
    ok &= dct_json_set(o, "solver", solver);
    ok &= dct_json_set(solver, "steps", count_or_null(r, r != NULL ? r->steps : 0));
    ok &= dct_json_set(solver, "rhs_evals", count_or_null(r, r != NULL ? r->rhs_evals : 0));
    ok &= dct_json_set(solver, "jac_evals", count_or_null(r, r != NULL ? r->jac_evals : 0));
    ok &= dct_json_set(solver, "root_events", count_or_null(r, r != NULL ? r->root_events : 0));
    ok &= dct_json_set(solver, "root_evals", count_or_null(r, r != NULL ? r->root_evals : 0));
    ok &= dct_json_set(solver, "err_test_fails", count_or_null(r, r != NULL ? r->err_test_fails : 0));
    ok &= dct_json_set(solver, "nonlin_conv_fails", count_or_null(r, r != NULL ? r->nonlin_conv_fails : 0));
    ok &= dct_json_set(solver, "reinits", count_or_null(r, r != NULL ? r->reinits : 0));
    ok &= dct_json_set(solver, "wall_time_s", num(r != NULL ? r->wall_time_s : nan));
    ok &= dct_json_set(solver, "max_mesh_frequency_hz", num(r != NULL ? r->max_mesh_frequency_hz : nan));

    const dct_energy *e = r != NULL ? &r->energy : NULL;
    json_t *energy = json_object();
    ok &= dct_json_set(o, "energy", energy);
    ok &= dct_json_set(energy, "source_work_J", num(e != NULL ? e->source_work_j : nan));
    ok &= dct_json_set(energy, "kinetic_start_J", num(e != NULL ? e->kinetic_start_j : nan));
    ok &= dct_json_set(energy, "kinetic_end_J", num(e != NULL ? e->kinetic_end_j : nan));
    ok &= dct_json_set(energy, "potential_start_J", num(e != NULL ? e->potential_start_j : nan));
    ok &= dct_json_set(energy, "potential_end_J", num(e != NULL ? e->potential_end_j : nan));
    ok &= dct_json_set(energy, "damping_J", num(e != NULL ? e->damping_j : nan));
    ok &= dct_json_set(energy, "friction_J", num(e != NULL ? e->friction_j : nan));
    ok &= dct_json_set(energy, "road_J", num(e != NULL ? e->road_j : nan));
    ok &= dct_json_set(energy, "constraint_J", num(e != NULL ? e->constraint_j : nan));
    return ok;
}

/// The run's friction law, damping factor and time at the friction floor (issue 11: no floor
/// decides a result; null without a run).
static int add_friction_and_damping(json_t *o, const dct_sim_result *r)
{
    int ok = 1;
    ok &= dct_json_set(o, "friction_law", dct_json_text(r != NULL && r->friction_law[0] ? r->friction_law : NULL));
    ok &= dct_json_set(o, "damping_scale", num(r != NULL ? r->damping_scale : NAN));
    ok &= dct_json_set(o, "mu_floor_time_s", num(r != NULL ? r->mu_floor_time_s : NAN));
    return ok;
}

dct_status dct_metrics_write_json(const dct_metrics *m, const dct_sim_result *r, const char *problem_name,
                                  const char *stage, const char *fidelity, const char *path)
{
    assert(m != NULL);
    if (path == NULL || path[0] == '\0') {
        return DCT_ERR_IO;
    }
    json_t *o = json_object();
    int ok = o != NULL;
    ok &= dct_json_set(o, "problem", dct_json_text(problem_name));
    ok &= dct_json_set(o, "stage", dct_json_text(stage));
    ok &= dct_json_set(o, "fidelity", dct_json_text(fidelity));
    ok &= dct_json_set(o, "status", dct_json_text(r != NULL ? dct_status_name(r->status) : NULL));
    ok &= dct_json_set(o, "message", dct_json_text(r != NULL ? r->message : NULL));
    ok = ok && add_metrics(o, m) && add_run(o, r) && add_friction_and_damping(o, r);
    dct_status st = DCT_ERR_IO;
    dct_atomic_file f;
    // Same rule as dct_trace_write_csv: a temporary file next to the target, renamed over
    // it when complete; on failure the temporary goes and the target is untouched.
    if (ok && dct_atomic_open(&f, path) == DCT_OK) {
        if (json_dumpf(o, f.fp, JSON_INDENT(2) | JSON_REAL_PRECISION(METRICS_JSON_DIGITS)) == 0 &&
            fputc('\n', f.fp) != EOF) {
            st = dct_atomic_commit(&f);
        } else {
            dct_atomic_abort(&f);
        }
    }
    json_decref(o);
    return st;
}
