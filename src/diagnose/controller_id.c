// SPDX-License-Identifier: MIT
/// A vehicle's own shift controller from its logged commands and engine torque
/// (docs/controller-id.md). Each shift is read on its own (the off-going plateau and ramp, the
/// on-coming pulse, kiss command and ramp, the torque reduction's timing and depth); the
/// controller is the median over the shifts, and it is open loop when those shared values
/// rebuild every shift's commands within what the sampling resolves.
#include "dctcal/controller_id.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dctcal/signal.h"

/// A reduction shallower than this share of the map torque is not told from the map's own
/// error (the map read at a noisy engine speed, the engine's own lag).
#define MIN_TORQUE_FRACTION 0.02
/// Longest restore ramp searched, s (a TCU hands the torque back within a shift's length).
#define MAX_RESTORE_S 0.5

typedef struct series {
    const double *t, *p_off, *p_on, *torque, *rpm;
    size_t n;
    size_t i_cmd; ///< first sample at or after the command
    double t_cmd, dt;
} series;

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/// Median and spread (max - min) of the finite values of v (NAN, 0 when none).
static dct_controller_quantity pool(const double *v, size_t n)
{
    double tmp[DCT_CONTROLLER_ID_MAX_SHIFTS];
    size_t k = 0;
    for (size_t i = 0; i < n; ++i) {
        if (isfinite(v[i])) tmp[k++] = v[i];
    }
    dct_controller_quantity q = {NAN, 0.0};
    if (k == 0) return q;
    qsort(tmp, k, sizeof *tmp, cmp_double);
    q.value = k % 2 ? tmp[k / 2] : 0.5 * (tmp[k / 2 - 1] + tmp[k / 2]);
    q.spread = tmp[k - 1] - tmp[0];
    return q;
}

/// Least-squares line p = b0 + b1 t over the samples idx[0..m). False when m < 3.
static bool fit_line(const double *t, const double *p, const size_t *idx, size_t m, double *b0, double *b1)
{
    if (m < 3) return false;
    double st = 0, sp = 0;
    for (size_t k = 0; k < m; ++k) {
        st += t[idx[k]];
        sp += p[idx[k]];
    }
    double tm = st / (double)m, pm = sp / (double)m, stt = 0, stp = 0;
    for (size_t k = 0; k < m; ++k) {
        double dt = t[idx[k]] - tm;
        stt += dt * dt;
        stp += dt * (p[idx[k]] - pm);
    }
    if (!(stt > 0.0)) return false;
    *b1 = stp / stt;
    *b0 = pm - *b1 * tm;
    return true;
}

/// Two levels are the same command within `rel` of their size.
static bool same_level(double a, double b, double rel)
{
    return fabs(a - b) <= rel * fmax(1.0, fmax(fabs(a), fabs(b)));
}

/// Time at which v crosses thr between samples i - 1 and i (linear), t[i] when i is the first.
static double crossing(const series *s, const double *v, size_t i, double thr)
{
    if (i == 0 || v[i] == v[i - 1]) return s->t[i];
    double w = (thr - v[i - 1]) / (v[i] - v[i - 1]);
    w = w < 0.0 ? 0.0 : w > 1.0 ? 1.0 : w;
    return s->t[i - 1] + w * (s->t[i] - s->t[i - 1]);
}

/// Median of v over the samples [i0, i1) (NAN when empty); scratch holds i1 - i0 values.
static double median_of(const double *v, size_t i0, size_t i1, double *scratch)
{
    if (i1 <= i0) return NAN;
    memcpy(scratch, v + i0, (i1 - i0) * sizeof *v);
    qsort(scratch, i1 - i0, sizeof *scratch, cmp_double);
    size_t m = i1 - i0;
    return m % 2 ? scratch[m / 2] : 0.5 * (scratch[m / 2 - 1] + scratch[m / 2]);
}

/// The off-going command of one shift: holding level, plateau, ramp. Levels are medians of flat
/// samples and times come from the ramp's line, so a recorder's anti-alias filter (its ringing at
/// an edge) does not move them. False with a reason.
static bool read_off_going(const series *s, size_t *idx, double *scratch, dct_controller_shift_id *o, char *why,
                           size_t why_size)
{
    size_t i_pre = s->i_cmd;
    while (i_pre > 0 && s->t[i_pre - 1] >= s->t_cmd - 0.05) --i_pre;
    o->holding_pressure_bar = median_of(s->p_off, i_pre, s->i_cmd, scratch); // make_series: i_cmd >= 1
    double hold = o->holding_pressure_bar;
    size_t i_end = s->i_cmd;
    while (i_end < s->n && s->p_off[i_end] > 0.1 * hold) ++i_end;
    if (i_end >= s->n) {
        snprintf(why, why_size, "the off-going command does not ramp down to 0 after the command");
        return false;
    }
    // The plateau after the command (a step's level, or holding until a late release): the samples
    // flat on both sides (the printed digits), past the step's edge and its ringing.
    size_t k = 0, i_last_flat = s->i_cmd;
    for (size_t i = s->i_cmd + 1; i + 1 < i_end; ++i) {
        if (same_level(s->p_off[i], s->p_off[i - 1], 1e-4) && same_level(s->p_off[i], s->p_off[i + 1], 1e-4)) {
            scratch[k++] = s->p_off[i];
            i_last_flat = i;
        }
    }
    double p0 = hold;
    if (k >= 3) {
        qsort(scratch, k, sizeof *scratch, cmp_double);
        p0 = k % 2 ? scratch[k / 2] : 0.5 * (scratch[k / 2 - 1] + scratch[k / 2]);
    }
    // The ramp's interior: 10..90 % of that level, after the plateau, before the ramp ends.
    size_t m = 0;
    for (size_t i = i_last_flat; i < i_end; ++i) {
        if (s->p_off[i] > 0.1 * p0 && s->p_off[i] < 0.9 * p0) idx[m++] = i;
    }
    double b0 = 0, b1 = 0;
    if (!fit_line(s->t, s->p_off, idx, m, &b0, &b1) || !(b1 < 0.0)) {
        snprintf(why, why_size, "the off-going command does not ramp down to 0 after the command");
        return false;
    }
    o->release_rate_bar_per_s = -b1;
    // A step below holding larger than one sample's ramp travel (a smaller one is not told from none).
    if (hold - p0 <= o->release_rate_bar_per_s * s->dt + 1e-4 * hold) p0 = hold;
    o->step_pressure_bar = p0;
    o->release_delay_s = fmax(0.0, (p0 - b0) / b1 - s->t_cmd);
    return true;
}

/// The on-coming command of one shift: pulse (between the crossings of its half levels, so a
/// recorder's delay cancels), kiss command, ramp (its line at the kiss command is the fill end).
static bool read_on_coming(const series *s, double max_bar, double kiss_model, size_t *idx, double *scratch,
                           dct_controller_shift_id *o, char *why, size_t why_size)
{
    // The pulse ends where the command falls below the midpoint of its peak so far and the kiss point.
    double peak = 0.0;
    size_t i_fall = s->i_cmd;
    for (; i_fall < s->n; ++i_fall) {
        peak = fmax(peak, s->p_on[i_fall]);
        if (peak > kiss_model && s->p_on[i_fall] < 0.5 * (peak + kiss_model)) break;
    }
    if (i_fall >= s->n) {
        snprintf(why, why_size, "no on-coming fill pulse above the kiss point after the command");
        return false;
    }
    size_t i_rise = s->i_cmd;
    while (i_rise < i_fall && s->p_on[i_rise] < 0.5 * peak) ++i_rise;
    o->fill_pressure_bar = median_of(s->p_on, i_rise, i_fall, scratch);
    // The edges' half-level crossings, interpolated between samples: a recorder's delay cancels.
    double thr_rise = 0.5 * o->fill_pressure_bar, thr_fall = 0.5 * (o->fill_pressure_bar + kiss_model);
    i_rise = s->i_cmd;
    while (i_rise < i_fall && s->p_on[i_rise] < thr_rise) ++i_rise;
    while (i_fall < s->n - 1 && s->p_on[i_fall] >= thr_fall) ++i_fall;
    double t_rise = crossing(s, s->p_on, i_rise, thr_rise), t_fall = crossing(s, s->p_on, i_fall, thr_fall);
    o->fill_pulse_time_s = t_fall - t_rise;
    // The recorder's settling after a step: the samples from the leading edge until the pulse stays
    // at its level (the printed digits); 0 for a recorder that logs the command as it was.
    size_t j = i_fall;
    while (j > i_rise && same_level(s->p_on[j - 1], o->fill_pressure_bar, 1e-3)) --j;
    o->edge_guard_s = (double)(j - i_rise) * s->dt;
    double kiss = o->fill_pressure_bar; // refined below from the samples before the ramp
    size_t m = 0, i_first = s->n;
    for (size_t k = i_fall; k < s->n; ++k) {
        double p = s->p_on[k];
        if (p >= kiss_model + 0.9 * (max_bar - kiss_model)) break;
        if (p > kiss_model + 0.1 * (max_bar - kiss_model) && k > i_fall + 1 && s->p_on[k] > s->p_on[k - 1]) {
            i_first = k < i_first ? k : i_first;
            idx[m++] = k;
        }
    }
    double b0 = 0, b1 = 0;
    if (!fit_line(s->t, s->p_on, idx, m, &b0, &b1) || !(b1 > 0.0)) {
        snprintf(why, why_size, "the on-coming command does not ramp up after the fill pulse");
        return false;
    }
    // The kiss command: the median of the samples after the pulse's edge before the ramp's line
    // leaves it (twice: the line's start depends on the level).
    double low = kiss_model + 0.1 * (max_bar - kiss_model);
    kiss = kiss_model;
    for (int pass = 0; pass < 2; ++pass) {
        double t_leave = (kiss - b0) / b1;
        size_t k = 0;
        for (size_t i = i_fall; i < i_first && s->t[i] < t_leave; ++i) {
            if (s->p_on[i] < low) scratch[k++] = s->p_on[i];
        }
        if (k == 0) {
            kiss = b0 + b1 * s->t[i_fall]; // no level between: the ramp starts at the pulse's end
            break;
        }
        qsort(scratch, k, sizeof *scratch, cmp_double);
        kiss = k % 2 ? scratch[k / 2] : 0.5 * (scratch[k / 2 - 1] + scratch[k / 2]);
    }
    o->kiss_command_bar = kiss;
    o->ramp_rate_bar_per_s = b1;
    o->fill_time_s = (kiss - b0) / b1 - s->t_cmd;
    return true;
}

/// The paper controller's commands (src/control/control.c) with the identified values, at t.
static void rebuild_commands(const dct_controller_id *id, double t_cmd, double rise, double max_bar, double t,
                             double *off, double *on)
{
    double hold = id->holding_pressure_bar.value;
    if (t < t_cmd) {
        *off = hold;
        *on = 0.0;
        return;
    }
    double p0 = id->off_going_step ? id->step_pressure_bar.value : hold;
    double t_rel = t_cmd + id->release_delay_s.value;
    double p = t >= t_rel ? p0 - id->release_rate_bar_per_s.value * (t - t_rel) : p0;
    *off = p > 0.0 ? p : 0.0;
    double t_fill = t_cmd + id->fill_time_s.value;
    if (t < t_cmd + id->fill_pulse_time_s.value) {
        *on = id->fill_pressure_bar.value;
    } else if (t < t_fill) {
        *on = id->model_kiss_bar;
    } else {
        double q = id->model_kiss_bar + rise * (t - t_fill);
        *on = q < max_bar ? q : max_bar;
    }
}

/* ---------------------------------------------------------------------------------------- */
/* Engine torque                                                                             */
/* ---------------------------------------------------------------------------------------- */

typedef struct torque_work {
    const series *s;
    double tau_s;
    double *map;   ///< engine map at the logged speed, each sample
    size_t *bus;   ///< index of the bus instant each logged sample holds
    double *lag_a; ///< lag of the map (from the logged start), held
    double *lag_b; ///< lag of map x s(t), held (scratch)
    double *raw;   ///< scratch: the unheld lag
    double *decay; ///< exp(-(t[i] - t[i-1]) / tau), each sample
} torque_work;

/// Share taken off at t: 1 from t_on until t_s, then a ramp to 0 over r (t_s NAN: no restore).
static double reduction_shape(double t, double t_on, double t_s, double r)
{
    if (t < t_on) return 0.0;
    if (!(t >= t_s)) return 1.0;
    if (r > 0.0 && t < t_s + r) return 1.0 - (t - t_s) / r;
    return 0.0;
}

/// lag_b over [i0, i1): the first-order lag of map x shape, then held as the bus holds it.
/// The shape is 0 before the command (t_on >= t[i0]), so the lag starts from 0 there.
static void lag_reduction(torque_work *w, size_t i0, size_t i1, double t_on, double t_s, double r)
{
    const series *s = w->s;
    double x = 0.0;
    for (size_t i = w->bus[i0]; i <= i0; ++i) w->raw[i] = 0.0;
    for (size_t i = i0 + 1; i < i1; ++i) {
        double u = w->map[i - 1] * reduction_shape(s->t[i - 1], t_on, t_s, r);
        x = u + (x - u) * w->decay[i];
        w->raw[i] = x;
    }
    for (size_t i = i0; i < i1; ++i) w->lag_b[i] = w->raw[w->bus[i]];
}

/// Best share f over [i0, i1) for lag_b (least squares) and its sum of squares.
static double fit_fraction(const torque_work *w, size_t i0, size_t i1, double *f)
{
    double sab = 0, sbb = 0;
    for (size_t i = i0; i < i1; ++i) {
        sab += (w->lag_a[i] - w->s->torque[i]) * w->lag_b[i];
        sbb += w->lag_b[i] * w->lag_b[i];
    }
    *f = sbb > 0.0 ? sab / sbb : 0.0;
    double sse = 0;
    for (size_t i = i0; i < i1; ++i) {
        double e = w->lag_a[i] - *f * w->lag_b[i] - w->s->torque[i];
        sse += e * e;
    }
    return sse;
}

/// The held lag of the map, and the ratio crossings: t_a (reduction seen), t_b (restored).
static void torque_prepare(torque_work *w, double throttle, const dct_engine_def *engine)
{
    const series *s = w->s;
    size_t last = 0;
    for (size_t i = 0; i < s->n; ++i) {
        w->map[i] = dct_engine_map_torque(engine, throttle, s->rpm[i]);
        if (i == 0 || s->torque[i] != s->torque[i - 1]) last = i;
        w->bus[i] = last;
    }
    double x = s->torque[0];
    w->raw[0] = x;
    w->decay[0] = 1.0;
    for (size_t i = 1; i < s->n; ++i) {
        double u = w->map[i - 1];
        w->decay[i] = exp(-(s->t[i] - s->t[i - 1]) / w->tau_s);
        x = u + (x - u) * w->decay[i];
        w->raw[i] = x;
    }
    for (size_t i = 0; i < s->n; ++i) w->lag_a[i] = w->raw[w->bus[i]];
}

/// The reduction of one shift: delay, fraction, restore start and time. False when none is seen.
static bool read_torque(torque_work *w, dct_controller_shift_id *o)
{
    const series *s = w->s;
    double rho_min = 1.0;
    for (size_t i = s->i_cmd; i < s->n; ++i) rho_min = fmin(rho_min, s->torque[i] / w->lag_a[i]);
    double f0 = 1.0 - rho_min;
    if (!(f0 > MIN_TORQUE_FRACTION)) return false;
    double half = 1.0 - 0.5 * f0;
    size_t a = s->i_cmd, b = s->n;
    while (a < s->n && s->torque[a] / w->lag_a[a] >= half) ++a;
    for (size_t i = a; i < s->n; ++i) {
        if (s->torque[i] / w->lag_a[i] > half) {
            b = i;
            break;
        }
    }
    // Onset: the delay on the sample grid, fitted before the restore.
    size_t tail = (size_t)ceil(5.0 * w->tau_s / s->dt);
    size_t i1 = b < s->n ? (b > tail ? b - tail : b) : s->n;
    i1 = i1 > a + tail ? a + tail : i1;
    if (i1 <= s->i_cmd + 3) i1 = a + 1 < s->n ? a + 1 : s->n;
    double best = INFINITY, best_d = 0.0, f = 0.0;
    for (size_t k = s->i_cmd; k <= a; ++k) {
        double t_on = s->t[k];
        lag_reduction(w, s->i_cmd, i1, t_on, NAN, 0.0);
        double sse = fit_fraction(w, s->i_cmd, i1, &f);
        if (sse < best) {
            best = sse;
            best_d = t_on - s->t_cmd;
        }
    }
    o->torque_delay_s = best_d;
    double t_on = s->t_cmd + best_d;
    o->torque_restore_start_s = o->torque_restore_time_s = NAN;
    if (b < s->n) {
        // Restore: start and ramp length, coarse (5 samples) then fine, over the whole record.
        double tb = s->t[b], best_s = tb, best_r = 0.0;
        best = INFINITY;
        for (int pass = 0; pass < 2; ++pass) {
            double step = pass == 0 ? 5.0 * s->dt : s->dt;
            double lo_s = pass == 0 ? tb - 5.0 * w->tau_s - MAX_RESTORE_S : best_s - 5.0 * s->dt;
            double hi_s = pass == 0 ? tb : best_s + 5.0 * s->dt;
            double lo_r = pass == 0 ? 0.0 : fmax(0.0, best_r - 5.0 * s->dt);
            double hi_r = pass == 0 ? MAX_RESTORE_S : best_r + 5.0 * s->dt;
            double c_s = best_s, c_r = best_r;
            for (double ts = fmax(lo_s, t_on); ts <= hi_s + 1e-12; ts += step) {
                for (double r = lo_r; r <= hi_r + 1e-12 && ts + 0.5 * r <= tb; r += step) {
                    lag_reduction(w, s->i_cmd, s->n, t_on, ts, r);
                    double sse = fit_fraction(w, s->i_cmd, s->n, &f);
                    if (sse < best) {
                        best = sse;
                        c_s = ts;
                        c_r = r;
                    }
                }
            }
            best_s = c_s;
            best_r = c_r;
        }
        o->torque_restore_start_s = best_s;
        o->torque_restore_time_s = best_r;
    }
    double restore = isnan(o->torque_restore_time_s) ? 0.0 : o->torque_restore_time_s;
    lag_reduction(w, s->i_cmd, s->n, t_on, o->torque_restore_start_s, restore);
    fit_fraction(w, s->i_cmd, s->n, &f);
    o->torque_fraction = f;
    return true;
}

/// RMS of the reconstructed torque with the pooled values (the shift's own restore start),
/// and the logging step: RMS change from one bus value to the next, from the command on.
static void torque_rms(torque_work *w, const dct_controller_id *id, dct_controller_shift_id *o)
{
    const series *s = w->s;
    double restore = isnan(id->torque_restore_time_s.value) ? 0.0 : id->torque_restore_time_s.value;
    lag_reduction(w, s->i_cmd, s->n, s->t_cmd + id->torque_delay_s.value, o->torque_restore_start_s, restore);
    double se = 0, sd = 0;
    size_t n = 0, nd = 0;
    for (size_t i = s->i_cmd; i < s->n; ++i, ++n) {
        double e = w->lag_a[i] - id->torque_fraction.value * w->lag_b[i] - s->torque[i];
        se += e * e;
        if (i > s->i_cmd && w->bus[i] == i) {
            double d = s->torque[i] - s->torque[i - 1];
            sd += d * d;
            ++nd;
        }
    }
    o->rms_torque_nm = n ? sqrt(se / (double)n) : NAN;
    o->bound_torque_nm = nd ? sqrt(sd / (double)nd) : NAN;
}

/* ---------------------------------------------------------------------------------------- */
/* The identification                                                                       */
/* ---------------------------------------------------------------------------------------- */

static bool make_series(const dct_model *model, const dct_measured *ms, series *s, char *err, size_t err_size)
{
    char name[2][DCT_NAME_MAX + 24];
    const int clutch[2] = {model->off_going_clutch, model->on_coming_clutch};
    const double *col[2];
    for (int k = 0; k < 2; ++k) {
        snprintf(name[k], sizeof name[k], "%s_pressure_cmd_bar", model->clutches[clutch[k]].name);
        col[k] = dct_measured_column(ms, name[k]);
        if (!col[k]) {
            snprintf(err, err_size, "%s: no column '%s' (the command of clutch '%s')", ms->source_path, name[k],
                     model->clutches[clutch[k]].name);
            return false;
        }
    }
    *s = (series){.t = ms->time_s,
                  .p_off = col[0],
                  .p_on = col[1],
                  .torque = ms->engine_torque_nm,
                  .rpm = ms->engine_speed_rpm,
                  .n = ms->sample_count,
                  .t_cmd = ms->shift_command_s,
                  .dt = 1.0 / ms->sample_rate_hz};
    double eps = 1e-6 * s->dt;
    while (s->i_cmd < s->n && s->t[s->i_cmd] < s->t_cmd - eps) ++s->i_cmd;
    if (s->i_cmd == 0 || s->i_cmd + 3 >= s->n) {
        snprintf(err, err_size, "%s: the shift command at %g s leaves no samples before or after it", ms->source_path,
                 s->t_cmd);
        return false;
    }
    return true;
}

static void pool_all(dct_controller_id *id)
{
    size_t n = id->shift_count;
    double v[13][DCT_CONTROLLER_ID_MAX_SHIFTS];
    for (size_t i = 0; i < n; ++i) {
        const dct_controller_shift_id *o = &id->shifts[i];
        const double row[13] = {o->holding_pressure_bar,
                                o->step_pressure_bar,
                                o->release_delay_s,
                                o->release_rate_bar_per_s,
                                o->fill_pressure_bar,
                                o->fill_pulse_time_s,
                                o->fill_time_s,
                                o->kiss_command_bar,
                                o->torque_fraction,
                                o->torque_delay_s,
                                o->torque_restore_time_s,
                                0,
                                0};
        for (int k = 0; k < 13; ++k) v[k][i] = row[k];
    }
    dct_controller_quantity *q[11] = {
        &id->holding_pressure_bar, &id->step_pressure_bar, &id->release_delay_s,      &id->release_rate_bar_per_s,
        &id->fill_pressure_bar,    &id->fill_pulse_time_s, &id->fill_time_s,          &id->kiss_command_bar,
        &id->torque_fraction,      &id->torque_delay_s,    &id->torque_restore_time_s};
    for (int k = 0; k < 11; ++k) *q[k] = pool(v[k], n);
}

/// The commands' RMS against the pooled controller, per shift, and the open-loop verdict.
static void judge_commands(dct_controller_id *id, const series *ss, dct_measured *const *shifts)
{
    for (size_t k = 0; k < id->shift_count; ++k) {
        const series *s = &ss[k];
        dct_controller_shift_id *o = &id->shifts[k];
        double rise = shifts[k]->rise_rate_bar_per_s, pmax = shifts[k]->max_pressure_bar;
        double e_off = 0, e_on = 0;
        size_t n = 0;
        // Away from the recorder's settling after the two step edges (command, pulse end).
        double guard = id->shifts[k].edge_guard_s, t_pulse = s->t_cmd + id->fill_pulse_time_s.value;
        for (size_t i = s->i_cmd; i < s->n; ++i) {
            if (s->t[i] < s->t_cmd + guard || (s->t[i] >= t_pulse && s->t[i] < t_pulse + guard)) continue;
            ++n;
            double off, on;
            rebuild_commands(id, s->t_cmd, rise, pmax, s->t[i], &off, &on);
            e_off += (off - s->p_off[i]) * (off - s->p_off[i]);
            e_on += (on - s->p_on[i]) * (on - s->p_on[i]);
        }
        o->rms_off_bar = sqrt(e_off / (double)n);
        o->rms_on_bar = sqrt(e_on / (double)n);
        // One sample's ramp travel (a kink inside a sample), plus one mis-timed sample of the
        // pulse's edge; the printed digits (1e-4 relative) of the levels.
        o->bound_off_bar = id->release_rate_bar_per_s.value * s->dt + 1e-4 * id->holding_pressure_bar.value;
        o->bound_on_bar =
            rise * s->dt + fabs(id->fill_pressure_bar.value - id->model_kiss_bar) / sqrt((double)n) + 1e-4 * pmax;
        id->rms_off_bar = fmax(id->rms_off_bar, o->rms_off_bar);
        id->rms_on_bar = fmax(id->rms_on_bar, o->rms_on_bar);
        if (id->open_loop && o->rms_off_bar > o->bound_off_bar) {
            id->open_loop = false;
            snprintf(id->reason, sizeof id->reason,
                     "shift %zu (%s): the off-going command is not one fixed-rate release shared by every shift "
                     "(RMS %.4g bar against the shared profile, above one sample's ramp travel %.4g bar)",
                     k + 1, shifts[k]->source_path, o->rms_off_bar, o->bound_off_bar);
        } else if (id->open_loop && o->rms_on_bar > o->bound_on_bar) {
            id->open_loop = false;
            snprintf(id->reason, sizeof id->reason,
                     "shift %zu (%s): the on-coming command is not the shared fill pulse and a ramp at the "
                     "sidecar's rise rate from the kiss point (RMS %.4g bar, bound %.4g bar)",
                     k + 1, shifts[k]->source_path, o->rms_on_bar, o->bound_on_bar);
        }
    }
}

/// The torque reduction of every shift, pooled, and each shift's RMS against the pooled values.
static void identify_torque(const dct_model *model, dct_measured *const *shifts, const series *ss,
                            dct_controller_id *id)
{
    size_t n_max = 0, seen = 0;
    for (size_t k = 0; k < id->shift_count; ++k) {
        if (!ss[k].torque) {
            snprintf(id->torque_reason, sizeof id->torque_reason,
                     "no engine_torque_Nm column in %s: the torque reduction is not identified",
                     shifts[k]->source_path);
            return;
        }
        n_max = ss[k].n > n_max ? ss[k].n : n_max;
    }
    if (model->engine_body < 0) {
        snprintf(id->torque_reason, sizeof id->torque_reason, "the problem has no engine");
        return;
    }
    double *buf = malloc(5 * n_max * sizeof(double));
    size_t *bus = malloc(n_max * sizeof(size_t));
    if (!buf || !bus) {
        snprintf(id->torque_reason, sizeof id->torque_reason, "out of memory");
        free(buf);
        free(bus);
        return;
    }
    torque_work w = {.tau_s = model->engine.torque_time_constant_s,
                     .map = buf,
                     .lag_a = buf + n_max,
                     .lag_b = buf + 2 * n_max,
                     .raw = buf + 3 * n_max,
                     .decay = buf + 4 * n_max,
                     .bus = bus};
    for (size_t k = 0; k < id->shift_count; ++k) {
        w.s = &ss[k];
        torque_prepare(&w, shifts[k]->throttle, &model->engine);
        dct_controller_shift_id *o = &id->shifts[k];
        if (read_torque(&w, o)) {
            ++seen;
        } else {
            o->torque_fraction = o->torque_delay_s = o->torque_restore_start_s = o->torque_restore_time_s = NAN;
        }
    }
    if (seen < id->shift_count) {
        snprintf(id->torque_reason, sizeof id->torque_reason,
                 "%zu of %zu shifts show no torque reduction deeper than %g of the map torque", id->shift_count - seen,
                 id->shift_count, MIN_TORQUE_FRACTION);
    } else {
        id->torque_identified = true;
    }
    pool_all(id);
    for (size_t k = 0; k < id->shift_count && id->torque_identified; ++k) {
        w.s = &ss[k];
        torque_prepare(&w, shifts[k]->throttle, &model->engine);
        torque_rms(&w, id, &id->shifts[k]);
        id->rms_torque_nm = fmax(id->rms_torque_nm, id->shifts[k].rms_torque_nm);
    }
    free(buf);
    free(bus);
}

dct_status dct_controller_identify(const dct_model *model, dct_measured *const *shifts, size_t shift_count,
                                   dct_controller_id *out, char *err, size_t err_size)
{
    memset(out, 0, sizeof *out);
    if (!model->shift.present || model->off_going_clutch < 0 || model->on_coming_clutch < 0) {
        snprintf(err, err_size, "the problem has no shift: no controller to identify");
        return DCT_ERR_VALUE;
    }
    if (shift_count == 0 || shift_count > DCT_CONTROLLER_ID_MAX_SHIFTS) {
        snprintf(err, err_size, "%zu shifts: expected 1..%d", shift_count, DCT_CONTROLLER_ID_MAX_SHIFTS);
        return DCT_ERR_VALUE;
    }
    series ss[DCT_CONTROLLER_ID_MAX_SHIFTS];
    size_t n_max = 0;
    for (size_t k = 0; k < shift_count; ++k) {
        if (!make_series(model, shifts[k], &ss[k], err, err_size)) return DCT_ERR_VALUE;
        n_max = ss[k].n > n_max ? ss[k].n : n_max;
    }
    size_t *idx = malloc(n_max * sizeof *idx);
    double *scratch = malloc(n_max * sizeof *scratch);
    if (!idx || !scratch) {
        free(idx);
        free(scratch);
        snprintf(err, err_size, "out of memory");
        return DCT_ERR_NOMEM;
    }
    out->shift_count = shift_count;
    out->open_loop = true;
    out->model_kiss_bar = model->clutches[model->on_coming_clutch].kiss_point_bar;
    for (size_t k = 0; k < shift_count; ++k) {
        dct_controller_shift_id *o = &out->shifts[k];
        char why[200] = "";
        bool ok =
            read_off_going(&ss[k], idx, scratch, o, why, sizeof why) &&
            read_on_coming(&ss[k], shifts[k]->max_pressure_bar, out->model_kiss_bar, idx, scratch, o, why, sizeof why);
        if (!ok && out->open_loop) {
            out->open_loop = false;
            snprintf(out->reason, sizeof out->reason, "shift %zu (%s): %s", k + 1, shifts[k]->source_path, why);
        }
    }
    free(idx);
    free(scratch);
    pool_all(out);
    out->off_going_step = out->holding_pressure_bar.value - out->step_pressure_bar.value >
                          out->release_rate_bar_per_s.value * ss[0].dt + 1e-4 * out->holding_pressure_bar.value;
    if (out->open_loop) {
        judge_commands(out, ss, shifts);
    }
    identify_torque(model, shifts, ss, out);
    return DCT_OK;
}

dct_status dct_controller_id_keys(const dct_controller_id *id, bool has_engine, bool has_intervention,
                                  dct_controller_key_fn key, void *ctx)
{
    if (!id->open_loop) {
        return DCT_ERR_VALUE;
    }
    key(ctx, "shift.control", NAN, "paper");
    key(ctx, "shift.holding_pressure_bar", id->holding_pressure_bar.value, NULL);
    key(ctx, "shift.off_going_step", NAN, id->off_going_step ? "true" : "false");
    key(ctx, "shift.off_going_release_delay_s", id->release_delay_s.value, NULL);
    key(ctx, "shift.off_going_release_rate_bar_per_s", id->release_rate_bar_per_s.value, NULL);
    key(ctx, "shift.fill_pressure_bar", id->fill_pressure_bar.value, NULL);
    key(ctx, "shift.fill_time_s", id->fill_time_s.value, NULL);
    key(ctx, "shift.fill_pulse_time_s", fmin(id->fill_pulse_time_s.value, id->fill_time_s.value), NULL);
    if (!id->torque_identified || !has_engine) {
        return DCT_OK;
    }
    key(ctx, "engine.torque_reduction.enabled", NAN, "true");
    key(ctx, "engine.torque_reduction.fraction", id->torque_fraction.value, NULL);
    key(ctx, "engine.torque_reduction.delay_s", id->torque_delay_s.value, NULL);
    key(ctx, "engine.torque_reduction.restore_time_s",
        isfinite(id->torque_restore_time_s.value) ? id->torque_restore_time_s.value : 0.0, NULL);
    if (has_intervention) {
        key(ctx, "engine.intervention.enabled", NAN, "false"); // the logs' cut replaces dctcal's
    }
    return DCT_OK;
}
