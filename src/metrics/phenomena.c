// SPDX-License-Identifier: MIT
/// The metrics that separate the phenomena; each definition and window is in docs/metrics.md
/// ("Metrics that separate the phenomena") and this file computes exactly those.
#include "metrics/phenomena.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "metrics/filter.h"

/// Series the filters see start this long before the command, and each end is padded by
/// as much odd reflection (docs/metrics.md, "Filters").
#define PHEN_FILTER_LEAD_S 0.1
/// Centred average of the torques in the handover share: removes the >= 68 Hz hub ripple,
/// keeps a hole longer than a period of the slipping shuffle (116 ms).
#define PHEN_HANDOVER_AVERAGE_S 0.01
/// Pre-shift averaging time of the off-going torque and its share.
#define PHEN_PRESHIFT_S 0.05
/// Span of the centred difference of the vehicle speed in the shunt metric.
#define PHEN_ACCEL_SPAN_S 0.01
#define PHEN_GRID_TOL     1e-3
#define PHEN_PI           3.14159265358979323846

size_t dct_metrics_grid_rows(const dct_trace *trace, int time_col, double dt_s, size_t *idx)
{
    size_t n = 0;
    if (trace->row_count == 0) {
        return 0;
    }
    double tol = PHEN_GRID_TOL * dt_s;
    double t0 = dct_trace_at(trace, 0, (size_t)time_col);
    long long last_k = -1;
    for (size_t r = 0; r < trace->row_count; ++r) {
        double t = dct_trace_at(trace, r, (size_t)time_col);
        double kf = nearbyint((t - t0) / dt_s);
        if (!isfinite(t) || kf < 0.0 || kf > 9e15 || fabs(t - (t0 + kf * dt_s)) > tol) {
            continue; /* an event row */
        }
        if ((long long)kf <= last_k) {
            continue; /* repeated grid instant */
        }
        last_k = (long long)kf;
        idx[n++] = r;
    }
    return n;
}

/// What every phenomenon reads: the grid series of the run and its key instants.
typedef struct phen_ctx {
    const dct_model *model;
    const dct_sim_result *r;
    const dct_trace *tr;
    const size_t *grid;
    size_t n;
    double dt, tol;
    double *t;     ///< grid times
    double *a, *b; ///< scratch, n each
} phen_ctx;

static int column(const phen_ctx *c, const char *fmt, const char *name)
{
    char buf[DCT_NAME_MAX + 32];
    snprintf(buf, sizeof buf, fmt, name);
    return dct_trace_column(c->tr, buf);
}

static void gather(const phen_ctx *c, int col, double *out)
{
    for (size_t i = 0; i < c->n; ++i) {
        out[i] = dct_trace_at(c->tr, c->grid[i], (size_t)col);
    }
}

/// First grid index with t >= lo (widened by the grid tolerance), n if none.
static size_t first_at(const phen_ctx *c, double lo)
{
    size_t i = 0;
    while (i < c->n && c->t[i] < lo - c->tol) ++i;
    return i;
}

/// One past the last grid index with t <= hi (widened).
static size_t end_at(const phen_ctx *c, double hi)
{
    size_t i = c->n;
    while (i > 0 && c->t[i - 1] > hi + c->tol) --i;
    return i;
}

/// Centred moving average over 2h+1 samples (fewer at the ends), by prefix sums.
static void moving_average(const double *x, size_t n, size_t h, double *out)
{
    double *cum = malloc((n + 1) * sizeof *cum);
    if (cum == NULL) {
        for (size_t i = 0; i < n; ++i) out[i] = NAN;
        return;
    }
    cum[0] = 0.0;
    for (size_t i = 0; i < n; ++i) cum[i + 1] = cum[i] + x[i];
    for (size_t i = 0; i < n; ++i) {
        size_t lo = i > h ? i - h : 0, hi = i + h + 1 < n ? i + h + 1 : n;
        out[i] = (cum[hi] - cum[lo]) / (double)(hi - lo);
    }
    free(cum);
}

/// The on-coming hub speed of [t_cmd - lead, run end] filtered zero-phase by each of the
/// `k` sections; returns the first index of that series in the grid (series in c->a).
static size_t filtered_hub(phen_ctx *c, const dct_filter_kind *kind, const double *fc, int k)
{
    const dct_model *m = c->model;
    int col = column(c, "%s_speed_rpm", m->bodies[m->clutches[m->on_coming_clutch].b].name);
    size_t i0 = first_at(c, c->r->t_command_s - PHEN_FILTER_LEAD_S);
    if (col < 0 || c->n - i0 < 2) {
        return c->n;
    }
    gather(c, col, c->b);
    size_t len = c->n - i0, pad = (size_t)lround(PHEN_FILTER_LEAD_S / c->dt);
    memcpy(c->a, c->b + i0, len * sizeof *c->a);
    for (int j = 0; j < k; ++j) {
        if (dct_filter_zero_phase(c->a, len, kind[j], fc[j], c->dt, pad) != DCT_OK) {
            return c->n;
        }
    }
    return i0;
}

/// sqrt2 x RMS of the hub speed high-passed, over [max(t_inertia, t_sync - W), t_sync]:
/// the amplitude of a sine, the growth of a self-excited hub mode in the last of the slip.
static double self_excitation(phen_ctx *c)
{
    const dct_metrics_def *md = &c->model->metrics;
    dct_filter_kind kind = DCT_FILTER_HIGHPASS;
    size_t i0 = filtered_hub(c, &kind, &md->self_excitation_highpass_hz, 1);
    if (i0 >= c->n) {
        return NAN;
    }
    double lo = c->r->t_sync_s - md->self_excitation_window_s;
    if (isfinite(c->r->t_inertia_start_s) && c->r->t_inertia_start_s > lo) {
        lo = c->r->t_inertia_start_s;
    }
    size_t a = first_at(c, lo), b = end_at(c, c->r->t_sync_s);
    double ss = 0.0;
    size_t cnt = 0;
    for (size_t i = a > i0 ? a : i0; i < b; ++i, ++cnt) {
        ss += c->a[i - i0] * c->a[i - i0];
    }
    return cnt > 0 ? sqrt(2.0 * ss / (double)cnt) : NAN;
}

/// Half the peak-to-peak of the hub speed band-passed (high-pass, then low-pass), over
/// [t_sync, t_sync + W]: the post-lock (or micro-slip) shuffle.
static double shuffle(phen_ctx *c)
{
    const dct_metrics_def *md = &c->model->metrics;
    dct_filter_kind kind[2] = {DCT_FILTER_HIGHPASS, DCT_FILTER_LOWPASS};
    size_t i0 = filtered_hub(c, kind, md->shuffle_band_hz, 2);
    if (i0 >= c->n) {
        return NAN;
    }
    size_t a = first_at(c, c->r->t_sync_s), b = end_at(c, c->r->t_sync_s + md->shuffle_window_s);
    double lo = INFINITY, hi = -INFINITY;
    for (size_t i = a > i0 ? a : i0; i < b; ++i) {
        lo = fmin(lo, c->a[i - i0]);
        hi = fmax(hi, c->a[i - i0]);
    }
    return hi >= lo ? 0.5 * (hi - lo) : NAN;
}

/// The off-going clutch opens: its first FREE event after the command, else the start of
/// the inertia phase (its kiss point; the regularised law has no modes).
static double off_going_open_s(const phen_ctx *c)
{
    const dct_sim_result *r = c->r;
    for (size_t e = 0; e < r->event_count; ++e) {
        const dct_sim_event *ev = &r->events[e];
        if (ev->clutch == c->model->off_going_clutch && ev->mode_after == DCT_CLUTCH_FREE &&
            ev->time_s >= r->t_command_s) {
            return ev->time_s;
        }
    }
    return r->t_inertia_start_s;
}

/// Sense of the off-going's pre-shift drive torque, its mean carried torque in that sense
/// and its mean share of the engine torque, over the 50 ms before the command.
static bool preshift(const phen_ctx *c, const double *t_off, const double *t_eng, double *sigma, double *t_pre,
                     double *share_pre)
{
    size_t a = first_at(c, c->r->t_command_s - PHEN_PRESHIFT_S), b = first_at(c, c->r->t_command_s);
    if (b <= a) {
        return false;
    }
    double sum = 0.0;
    for (size_t i = a; i < b; ++i) sum += t_off[i];
    *sigma = sum >= 0.0 ? 1.0 : -1.0;
    *t_pre = *sigma * sum / (double)(b - a);
    double share = 0.0;
    for (size_t i = a; i < b; ++i) share += *sigma * t_off[i] / t_eng[i];
    *share_pre = share / (double)(b - a);
    return *t_pre > 0.0 && *share_pre > 0.0 && isfinite(*share_pre);
}

/// Handover share (window from the off-going at 95 % to 5 % of its pre-shift torque, all
/// torques 10 ms averages) and tie-up (off-going torque against its pre-shift sense before
/// it opens, and the friction work then).
static void handover(phen_ctx *c, dct_metrics *out)
{
    const dct_model *m = c->model;
    int off = column(c, "%s_torque_nm", m->clutches[m->off_going_clutch].name);
    int on = column(c, "%s_torque_nm", m->clutches[m->on_coming_clutch].name);
    int eng = dct_trace_column(c->tr, "engine_torque_nm");
    int off_slip = column(c, "%s_slip_rpm", m->clutches[m->off_going_clutch].name);
    if (off < 0 || on < 0 || eng < 0 || off_slip < 0) {
        return;
    }
    size_t n = c->n;
    double *raw = malloc(4 * n * sizeof *raw);
    if (raw == NULL) {
        return;
    }
    double *t_off = raw, *t_eng = raw + n, *avg_off = raw + 2 * n, *avg_sum = raw + 3 * n;
    gather(c, off, t_off);
    gather(c, eng, t_eng);
    double sigma = 1.0, t_pre = NAN, share_pre = NAN;
    if (preshift(c, t_off, t_eng, &sigma, &t_pre, &share_pre)) {
        size_t h = (size_t)lround(0.5 * PHEN_HANDOVER_AVERAGE_S / c->dt);
        gather(c, on, c->a);
        for (size_t i = 0; i < n; ++i) c->a[i] += t_off[i];
        moving_average(c->a, n, h, avg_sum);
        moving_average(t_off, n, h, avg_off);
        moving_average(t_eng, n, h, c->b);
        size_t i = first_at(c, c->r->t_command_s);
        while (i < n && sigma * avg_off[i] > 0.95 * t_pre) ++i;
        double worst = INFINITY;
        for (; i < n; ++i) {
            worst = fmin(worst, sigma * avg_sum[i] / c->b[i] / share_pre);
            if (sigma * avg_off[i] <= 0.05 * t_pre) {
                break;
            }
        }
        out->handover_share_min = isfinite(worst) ? worst : NAN;
    }
    gather(c, off_slip, c->b);
    size_t a = first_at(c, c->r->t_command_s), b = end_at(c, off_going_open_s(c));
    double tie = 0.0, work = 0.0;
    for (size_t i = a; i < b; ++i) {
        tie = fmax(tie, -sigma * t_off[i]);
        if (i > a && -sigma * t_off[i] > 0.0 && -sigma * t_off[i - 1] > 0.0) {
            double p0 = fabs(t_off[i - 1] * c->b[i - 1]), p1 = fabs(t_off[i] * c->b[i]);
            work += 0.5 * (p0 + p1) * (c->t[i] - c->t[i - 1]) * PHEN_PI / 30.0;
        }
    }
    out->tie_up_nm = b > a ? tie : NAN;
    out->tie_up_j = b > a ? work : NAN;
    free(raw);
}

/// A mesh is loaded where its mean force is at least this share of its own peak mean force in
/// the window; below it the ratio F/MA(F) measures the rattle of an unloaded mesh (the idle
/// path's drag, docs/model.md 2.2), not the dynamic load of a loaded one.
#define PHEN_MESH_LOADED_SHARE 0.25

/// Local factor (max |F|/|MA| at loaded samples) and separations (F leaves the flank that MA
/// loads, at loaded samples) of one mesh over grid indices [a, b); pk_avg = max |MA| there.
static void mesh_local(const double *f, const double *ma, size_t a, size_t b, double pk_avg, double *local,
                       int *separations)
{
    double thr = PHEN_MESH_LOADED_SHARE * pk_avg, worst = -INFINITY;
    int count = 0;
    for (size_t i = a; i < b; ++i) {
        if (!(fabs(ma[i]) >= thr)) {
            continue;
        }
        worst = fmax(worst, fabs(f[i]) / fabs(ma[i]));
        double sigma = ma[i] > 0.0 ? 1.0 : -1.0; /* the drive flank of the mean load */
        if (i > a && sigma * f[i - 1] >= 0.0 && sigma * f[i] < 0.0) {
            ++count;
        }
    }
    *local = pk_avg > 0.0 && isfinite(worst) ? worst : NAN;
    *separations = isfinite(*local) ? count : -1;
}

/// Per mesh, in [t_cmd, window end]: peak |F| over the peak |centred moving average of F|
/// (the factor), the local factor and the tooth separations of the loaded mesh.
static void mesh_factors(phen_ctx *c, double window_end_s, dct_metrics *out)
{
    const dct_model *m = c->model;
    size_t h = (size_t)lround(0.5 * m->metrics.mesh_average_window_s / c->dt);
    size_t a = first_at(c, c->r->t_command_s), b = end_at(c, window_end_s);
    out->mesh_count = m->mesh_count < DCT_METRICS_MAX_MESHES ? m->mesh_count : DCT_METRICS_MAX_MESHES;
    double worst = -INFINITY, worst_local = -INFINITY;
    for (int g = 0; g < out->mesh_count; ++g) {
        snprintf(out->mesh_names[g], DCT_NAME_MAX, "%s", m->meshes[g].name);
        int col = column(c, "%s_mesh_force_n", m->meshes[g].name);
        if (col < 0 || b <= a) {
            continue;
        }
        gather(c, col, c->b);
        moving_average(c->b, c->n, h, c->a);
        double pk = 0.0, pk_avg = 0.0;
        for (size_t i = a; i < b; ++i) {
            pk = fmax(pk, fabs(c->b[i]));
            pk_avg = fmax(pk_avg, fabs(c->a[i]));
        }
        out->mesh_dynamic_factor[g] = pk_avg > 0.0 ? pk / pk_avg : NAN;
        worst = fmax(worst, out->mesh_dynamic_factor[g]);
        mesh_local(c->b, c->a, a, b, pk_avg, &out->mesh_local_factor[g], &out->mesh_separations[g]);
        worst_local = fmax(worst_local, out->mesh_local_factor[g]);
    }
    out->mesh_dynamic_factor_max = isfinite(worst) ? worst : NAN;
    out->mesh_local_factor_max = isfinite(worst_local) ? worst_local : NAN;
}

/// Lowest speed of either hub and its largest drop below its own centred moving average
/// (the mesh window) in [t_cmd, window end]: before the command a hub only runs at the
/// schedule speed the car accelerates from, so the whole-run minimum is the start speed.
/// Then whether the on-coming slipped in reverse (event into SLIP_FWD, or grid slip above
/// +lock tolerance) after the off-going opened.
static void kinematics(phen_ctx *c, double window_end_s, dct_metrics *out)
{
    const dct_model *m = c->model;
    size_t h = (size_t)lround(0.5 * m->metrics.mesh_average_window_s / c->dt);
    size_t a = first_at(c, c->r->t_command_s), b = end_at(c, window_end_s);
    double lo = INFINITY, dip = -INFINITY;
    int clutches[2] = {m->off_going_clutch, m->on_coming_clutch};
    for (int k = 0; k < 2; ++k) {
        int col = column(c, "%s_speed_rpm", m->bodies[m->clutches[clutches[k]].b].name);
        if (col < 0) {
            continue;
        }
        gather(c, col, c->a);
        moving_average(c->a, c->n, h, c->b);
        for (size_t i = a; i < b; ++i) {
            lo = fmin(lo, c->a[i]);
            dip = fmax(dip, c->b[i] - c->a[i]);
        }
    }
    out->min_hub_speed_rpm = isfinite(lo) ? lo : NAN;
    out->hub_speed_dip_rpm = isfinite(dip) ? dip : NAN;
    double t_open = off_going_open_s(c);
    int slip = column(c, "%s_slip_rpm", m->clutches[m->on_coming_clutch].name);
    if (!isfinite(t_open) || slip < 0) {
        return;
    }
    out->slip_reversal = 0;
    for (size_t e = 0; e < c->r->event_count; ++e) {
        const dct_sim_event *ev = &c->r->events[e];
        if (ev->clutch == m->on_coming_clutch && ev->mode_after == DCT_CLUTCH_SLIP_FWD && ev->time_s > t_open) {
            out->slip_reversal = 1;
        }
    }
    gather(c, slip, c->a);
    double tol_rpm = m->clutches[m->on_coming_clutch].lock_tolerance_radps * 30.0 / PHEN_PI;
    for (size_t i = first_at(c, t_open); i < c->n; ++i) {
        if (c->t[i] > t_open + c->tol && c->a[i] > tol_rpm) {
            out->slip_reversal = 1;
        }
    }
}

/// The longitudinal shunt a driver feels: the vehicle's acceleration (a centred difference of
/// the vehicle speed over PHEN_ACCEL_SPAN_S, which passes the 8.6 Hz shuffle and removes the
/// mesh ripple) before the command (mean over PHEN_PRESHIFT_S) and its peak in
/// [t_command, window_end]. The inertia-phase torque is the on-coming capacity at the ramp
/// pressure, so this is where the calibrated profile's harshness shows (docs/metrics.md).
static void vehicle_shunt(phen_ctx *c, double window_end_s, dct_metrics *out)
{
    int col = dct_trace_column(c->tr, "vehicle_speed_kmh");
    double tc = c->r->t_command_s;
    if (col < 0 || !isfinite(tc)) {
        return;
    }
    gather(c, col, c->a);
    size_t h = (size_t)lround(0.5 * PHEN_ACCEL_SPAN_S / c->dt);
    if (h == 0) {
        h = 1;
    }
    size_t a = first_at(c, tc), b = end_at(c, window_end_s), p = first_at(c, tc - PHEN_PRESHIFT_S);
    if (a < h || b + h > c->n || b <= a) {
        return;
    }
    double peak = -INFINITY, pre = 0.0;
    for (size_t i = p; i < b; ++i) {
        double acc = (c->a[i + h] - c->a[i - h]) / 3.6 / (c->t[i + h] - c->t[i - h]);
        if (i < a) {
            pre += acc / (double)(a - p);
        } else {
            peak = fmax(peak, acc);
        }
    }
    out->vehicle_accel_before_mps2 = a > p ? pre : NAN;
    out->vehicle_accel_peak_mps2 = peak;
}

dct_status dct_metrics_phenomena(const dct_model *model, const dct_sim_result *r, const size_t *grid, size_t n,
                                 double window_end_s, dct_metrics *out)
{
    double *buf = malloc(3 * (n > 0 ? n : 1) * sizeof *buf);
    if (buf == NULL) {
        return DCT_ERR_NOMEM;
    }
    int time_col = dct_trace_column(r->trace, "time_s");
    phen_ctx c = {model,
                  r,
                  r->trace,
                  grid,
                  n,
                  model->solver.output_interval_s,
                  PHEN_GRID_TOL * model->solver.output_interval_s,
                  buf,
                  buf + n,
                  buf + 2 * n};
    for (size_t i = 0; i < n; ++i) c.t[i] = dct_trace_at(r->trace, grid[i], (size_t)time_col);
    out->self_excitation_rpm = self_excitation(&c);
    out->shuffle_rpm = shuffle(&c);
    if (model->off_going_clutch >= 0 && model->off_going_clutch < model->clutch_count) {
        handover(&c, out);
        kinematics(&c, window_end_s, out);
    }
    mesh_factors(&c, window_end_s, out);
    vehicle_shunt(&c, window_end_s, out);
    free(buf);
    return DCT_OK;
}
