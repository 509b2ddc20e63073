// SPDX-License-Identifier: MIT
/// Shift-quality metrics (paper section 4, eq. 51-52); every definition is in
/// docs/metrics.md and this file computes exactly those.
#include "dctcal/metrics.h"

#include "dctcal/fsutil.h"

#include "base/json_number.h"

#include <assert.h>
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/// Hysteresis values of the stick-slip sensitivity table (rad/s).
static const double sensitivity_hysteresis_radps[DCT_METRICS_SENSITIVITY_POINTS] = {0.0, 0.25, 0.5,
                                                                                    1.0, 2.0, 5.0};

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
static size_t grid_window(const dct_trace *trace, int time_col, int value_col, double dt, double t_lo,
                          double t_hi, double *t_out, double *v_out)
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

static void metrics_clear(dct_metrics *m)
{
    memset(m, 0, sizeof *m);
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

    if (model->problem == NULL) {
        return DCT_ERR_VALUE;
    }
    double hysteresis = model->problem->metrics.stick_slip_hysteresis_radps;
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
    double dt = model->problem->solver.output_interval_s;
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

    /* Eq. (51) as read in docs/metrics.md: hub speed about its LS trend. */
    size_t n = grid_window(trace, time_col, hub_col, dt, result->t_command_s, result->t_end_s, ts, vs);
    out->hub_speed_std_rpm = dct_metrics_detrended_std(ts, vs, n);

    /* End-of-shift slip: the micro-slip the clutch runs in after synchronisation. */
    if (out->synchronised) {
        n = grid_window(trace, time_col, slip_col, dt, result->t_sync_s, result->t_end_s, ts, vs);
        if (n > 0) {
            double sum = 0.0;
            for (size_t i = 0; i < n; ++i) {
                sum += fabs(vs[i]);
            }
            out->end_slip_rpm = sum / (double)n;
        }
    }
    free(ts);
    free(vs);
    return DCT_OK;
}

/* ---- metrics.json ------------------------------------------------------- */

typedef struct json_writer {
    FILE *f;
    int failed;
    int depth;
    int first; ///< no member written yet at the current depth
} json_writer;

static void jw_printf(json_writer *w, const char *fmt, ...)
{
    if (w->failed) {
        return;
    }
    va_list ap;
    va_start(ap, fmt);
    if (vfprintf(w->f, fmt, ap) < 0) {
        w->failed = 1;
    }
    va_end(ap);
}

static void jw_string(json_writer *w, const char *s)
{
    if (s == NULL) {
        jw_printf(w, "null");
        return;
    }
    jw_printf(w, "\"");
    for (const unsigned char *p = (const unsigned char *)s; *p != '\0'; ++p) {
        switch (*p) {
        case '"':
            jw_printf(w, "\\\"");
            break;
        case '\\':
            jw_printf(w, "\\\\");
            break;
        case '\b':
            jw_printf(w, "\\b");
            break;
        case '\f':
            jw_printf(w, "\\f");
            break;
        case '\n':
            jw_printf(w, "\\n");
            break;
        case '\r':
            jw_printf(w, "\\r");
            break;
        case '\t':
            jw_printf(w, "\\t");
            break;
        default:
            if (*p < 0x20 || *p == 0x7f) {
                jw_printf(w, "\\u%04x", (unsigned)*p);
            } else {
                jw_printf(w, "%c", (char)*p); /* UTF-8 bytes pass through */
            }
        }
    }
    jw_printf(w, "\"");
}

static void jw_key(json_writer *w, const char *key)
{
    jw_printf(w, "%s\n%*s", w->first ? "" : ",", 2 * w->depth, "");
    w->first = 0;
    jw_string(w, key);
    jw_printf(w, ": ");
}

static void jw_number(json_writer *w, double v)
{
    /* JSON has no NaN/Infinity: an undefined metric is null. 17 digits round-trip. */
    jw_printf(w, "%s", dct_json_number(v, 17).text);
}

static void jw_num(json_writer *w, const char *key, double v)
{
    jw_key(w, key);
    jw_number(w, v);
}

static void jw_long(json_writer *w, const char *key, long long v, int valid)
{
    jw_key(w, key);
    if (valid) {
        jw_printf(w, "%lld", v);
    } else {
        jw_printf(w, "null");
    }
}

static void jw_str(json_writer *w, const char *key, const char *s)
{
    jw_key(w, key);
    jw_string(w, s);
}

static void jw_open(json_writer *w, const char *key, char bracket)
{
    if (key != NULL) {
        jw_key(w, key);
    } else if (w->depth > 0) {
        jw_printf(w, "%s\n%*s", w->first ? "" : ",", 2 * w->depth, "");
        w->first = 0;
    }
    jw_printf(w, "%c", bracket);
    w->depth++;
    w->first = 1;
}

static void jw_close(json_writer *w, char bracket)
{
    w->depth--;
    if (!w->first) {
        jw_printf(w, "\n%*s", 2 * w->depth, "");
    }
    jw_printf(w, "%c", bracket);
    w->first = 0;
}

typedef struct json_ctx {
    const dct_metrics *m;
    const dct_sim_result *r;
    const char *problem, *stage, *fidelity;
} json_ctx;

static int json_emit(FILE *f, const json_ctx *c)
{
    const dct_metrics *m = c->m;
    const dct_sim_result *r = c->r;
    double nan = NAN;
    json_writer w = {.f = f, .failed = 0, .depth = 0, .first = 1};

    jw_open(&w, NULL, '{');
    jw_str(&w, "problem", c->problem);
    jw_str(&w, "stage", c->stage);
    jw_str(&w, "fidelity", c->fidelity);
    jw_str(&w, "status", r != NULL ? dct_status_name(r->status) : NULL);
    jw_str(&w, "message", r != NULL ? r->message : NULL);
    jw_key(&w, "synchronised");
    jw_printf(&w, "%s", m->synchronised ? "true" : "false");

    jw_num(&w, "shift_time_s", m->shift_time_s);
    jw_num(&w, "hub_speed_std_rpm", m->hub_speed_std_rpm);
    jw_long(&w, "stick_slip_count", m->stick_slip_count, 1);
    jw_num(&w, "stick_slip_soft", m->stick_slip_soft);
    jw_num(&w, "stick_slip_hysteresis_radps", m->hysteresis_radps);
    jw_long(&w, "raw_lock_to_slip", m->raw_lock_to_slip, 1);
    jw_open(&w, "stick_slip_sensitivity", '[');
    for (int i = 0; i < DCT_METRICS_SENSITIVITY_POINTS; ++i) {
        jw_open(&w, NULL, '{');
        jw_num(&w, "hysteresis_radps", m->sensitivity_hysteresis_radps[i]);
        jw_long(&w, "count", m->sensitivity_count[i], 1);
        jw_close(&w, '}');
    }
    jw_close(&w, ']');
    jw_num(&w, "friction_loss_J", m->friction_loss_j);
    jw_num(&w, "end_slip_rpm", m->end_slip_rpm);
    jw_num(&w, "micro_slip_threshold_Nm", m->micro_slip_threshold_nm);
    jw_num(&w, "window_start_s", m->window_start_s);
    jw_num(&w, "window_end_s", m->window_end_s);

    /* Key instants and effective inputs of the run. */
    jw_num(&w, "t_command_s", r != NULL ? r->t_command_s : nan);
    jw_num(&w, "t_sync_s", r != NULL ? r->t_sync_s : nan);
    jw_num(&w, "t_end_s", r != NULL ? r->t_end_s : nan);
    jw_num(&w, "rise_rate_bar_per_s", r != NULL ? r->rise_rate_bar_per_s : nan);
    jw_num(&w, "max_pressure_bar", r != NULL ? r->max_pressure_bar : nan);
    jw_num(&w, "mu_s", r != NULL ? r->mu_s : nan);
    jw_num(&w, "k_per_mps", r != NULL ? r->k_per_mps : nan);
    jw_num(&w, "mu_k", r != NULL ? r->mu_k : nan);
    jw_num(&w, "alpha_s_per_m", r != NULL ? r->alpha_s_per_m : nan);

    jw_open(&w, "solver", '{');
    jw_long(&w, "steps", r != NULL ? r->steps : 0, r != NULL);
    jw_long(&w, "rhs_evals", r != NULL ? r->rhs_evals : 0, r != NULL);
    jw_long(&w, "jac_evals", r != NULL ? r->jac_evals : 0, r != NULL);
    jw_long(&w, "root_events", r != NULL ? r->root_events : 0, r != NULL);
    jw_long(&w, "reinits", r != NULL ? r->reinits : 0, r != NULL);
    jw_num(&w, "wall_time_s", r != NULL ? r->wall_time_s : nan);
    jw_num(&w, "max_mesh_frequency_hz", r != NULL ? r->max_mesh_frequency_hz : nan);
    jw_close(&w, '}');

    const dct_energy *e = r != NULL ? &r->energy : NULL;
    jw_open(&w, "energy", '{');
    jw_num(&w, "source_work_J", e != NULL ? e->source_work_j : nan);
    jw_num(&w, "kinetic_start_J", e != NULL ? e->kinetic_start_j : nan);
    jw_num(&w, "kinetic_end_J", e != NULL ? e->kinetic_end_j : nan);
    jw_num(&w, "potential_start_J", e != NULL ? e->potential_start_j : nan);
    jw_num(&w, "potential_end_J", e != NULL ? e->potential_end_j : nan);
    jw_num(&w, "damping_J", e != NULL ? e->damping_j : nan);
    jw_num(&w, "friction_J", e != NULL ? e->friction_j : nan);
    jw_num(&w, "road_J", e != NULL ? e->road_j : nan);
    jw_num(&w, "constraint_J", e != NULL ? e->constraint_j : nan);
    jw_close(&w, '}');

    jw_close(&w, '}');
    jw_printf(&w, "\n");
    return w.failed ? -1 : 0;
}

/// Same rule as dct_trace_write_csv: temporary file next to the target, every write
/// checked, fflush + fsync, rename over the target; on failure the temporary goes.
static dct_status write_atomically(const char *path, const json_ctx *ctx)
{
    if (path == NULL || path[0] == '\0') {
        return DCT_ERR_IO;
    }
    dct_atomic_file f;
    if (dct_atomic_open(&f, path) != DCT_OK) {
        return DCT_ERR_IO;
    }
    if (json_emit(f.fp, ctx) != 0) {
        dct_atomic_abort(&f);
        return DCT_ERR_IO;
    }
    return dct_atomic_commit(&f);
}

dct_status dct_metrics_write_json(const dct_metrics *m, const dct_sim_result *r, const char *problem_name,
                                  const char *stage, const char *fidelity, const char *path)
{
    assert(m != NULL);
    json_ctx ctx = {.m = m, .r = r, .problem = problem_name, .stage = stage, .fidelity = fidelity};
    return write_atomically(path, &ctx);
}
