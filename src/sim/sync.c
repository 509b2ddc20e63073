// SPDX-License-Identifier: MIT
/// Honest synchronisation: the candidate/confirm logic of docs/metrics.md ("Synchronisation").
#include "sim/sync.h"

#include <math.h>
#include <stdio.h>

#include "sim/sim_impl.h"

static const double to_rpm = 30.0 / 3.14159265358979323846;

void dct_sync_init(dct_sync_tracker *z, double band_radps, double dwell_s)
{
    *z = (dct_sync_tracker){0};
    z->band_radps = band_radps;
    z->dwell_s = dwell_s;
    z->t_enter_s = NAN;
    z->t_sync_s = NAN;
    z->t_first_reversal_s = NAN;
    z->min_slip_radps = INFINITY;
    z->t_min_slip_s = NAN;
}

void dct_sync_arm(dct_sync_tracker *z, double t)
{
    (void)t;
    z->armed = !z->confirmed;
}

void dct_sync_observe(dct_sync_tracker *z, double t, bool inside, double slip_drive_radps, bool reversed)
{
    if (!z->armed || z->confirmed) {
        return;
    }
    if (reversed && !z->reversed) {
        ++z->reversals;
        if (isnan(z->t_first_reversal_s)) {
            z->t_first_reversal_s = t;
        }
    }
    z->reversed = reversed;
    if (z->entries == 0 && !inside && isfinite(slip_drive_radps) && slip_drive_radps < z->min_slip_radps) {
        z->min_slip_radps = slip_drive_radps;
        z->t_min_slip_s = t;
    }
    if (inside && !z->inside) {
        z->t_enter_s = t;
        ++z->entries;
    } else if (!inside && z->inside) {
        double stay = t - z->t_enter_s;
        z->longest_stay_s = stay > z->longest_stay_s ? stay : z->longest_stay_s;
        z->t_enter_s = NAN;
        ++z->exits;
    }
    z->inside = inside;
}

double dct_sync_next_event(const dct_sync_tracker *z)
{
    if (!z->armed || z->confirmed || !z->inside) {
        return INFINITY;
    }
    return z->t_enter_s + z->dwell_s;
}

bool dct_sync_confirm(dct_sync_tracker *z, double t)
{
    double due = dct_sync_next_event(z);
    if (!(t >= due - 1e-12 * fmax(1.0, fabs(due)))) {
        return false;
    }
    z->confirmed = true;
    z->armed = false;
    z->t_sync_s = z->t_enter_s;
    z->longest_stay_s = fmax(z->longest_stay_s, t - z->t_enter_s);
    return true;
}

void dct_sync_give_up(dct_sync_tracker *z, double t)
{
    if (z->armed && z->inside && !z->confirmed) {
        z->longest_stay_s = fmax(z->longest_stay_s, t - z->t_enter_s);
    }
    z->armed = false;
}

void dct_sync_reason(const dct_sync_tracker *z, size_t stick_slips, double give_up_s, char *buf, size_t size)
{
    if (size == 0) {
        return;
    }
    buf[0] = '\0';
    if (z->confirmed) {
        return;
    }
    double band_rpm = z->band_radps * to_rpm;
    int n = 0;
    if (z->entries == 0) {
        n = snprintf(buf, size,
                     "the slip never entered the %.4g rpm band within %.4g s (minimum %.4g rpm at t = %.4f s)",
                     band_rpm, give_up_s, z->min_slip_radps * to_rpm, z->t_min_slip_s);
    } else {
        n = snprintf(buf, size, "the slip entered the %.4g rpm band %u times but never stayed %.4g s (longest %.4g ms)",
                     band_rpm, z->entries, z->dwell_s, z->longest_stay_s * 1e3);
    }
    if (n < 0 || (size_t)n >= size) {
        return;
    }
    if (z->reversals > 0) {
        int m = snprintf(buf + n, size - (size_t)n, "; slip reversal at t = %.4f s (hub overtook the drum, %u times)",
                         z->t_first_reversal_s, z->reversals);
        if (m < 0 || (size_t)m >= size - (size_t)n) {
            return;
        }
        n += m;
    }
    if (stick_slips >= 2) {
        snprintf(buf + n, size - (size_t)n, "; %zu stick-slip break-aways: stick-slip limit cycle", stick_slips);
    }
}

/* ---- driven by the simulator ---- */

static double oncoming_slip(const dct_sim *s, const double *y)
{
    const dct_model_clutch *cl = &s->model->clutches[s->model->on_coming_clutch];
    return y[2 * cl->b + 1] - y[2 * cl->a + 1];
}

void dct_sync_start(dct_sim *s, dct_sim_result *r)
{
    const dct_model_shift *sh = &s->model->shift;
    dct_sync_init(&s->sync, sh->sync_band_radps, sh->sync_dwell_s);
    r->sync_band_rpm = sh->present ? sh->sync_band_radps * to_rpm : NAN;
    r->sync_dwell_s = sh->present ? sh->sync_dwell_s : NAN;
}

void dct_sync_roots(const dct_sim *s, const double *y, double *g)
{
    const dct_model *m = s->model;
    g[0] = g[1] = 1.0;
    if (!s->sync.armed || s->sync.confirmed || m->on_coming_clutch < 0) {
        return;
    }
    int on = m->on_coming_clutch;
    double w_rel = oncoming_slip(s, y);
    if (s->opt.friction_mode == DCT_FRICTION_REGULARISED) {
        g[0] = w_rel + s->sync.band_radps;
        g[1] = m->clutches[on].lock_tolerance_radps - w_rel;
    } else if (s->plant.mode[on] == DCT_CLUTCH_SLIP_BWD) {
        g[0] = w_rel + s->sync.band_radps; // > 0 inside: w_rel = -s, s the drive-sense slip
    }
}

/// 1 inside, 0 outside, -1 within 1e-6 of an edge (the edge's root decides, so a state
/// that sits on the edge keeps what the root said). `dir` is the root's report (+1 the
/// function rose through 0: the condition became true; -1 it fell; 0 no root here).
static int edge_state(double g, double scale, int dir)
{
    if (dir != 0) {
        return dir > 0 ? 1 : 0;
    }
    return g > 1e-6 * scale ? 1 : g < -1e-6 * scale ? 0 : -1;
}

/// Whether the on-coming slip is inside the band at (t, y) (same encoding as edge_state);
/// writes the drive-sense slip and whether it slips in reverse.
static int sync_inside(dct_sim *s, double t, const double *y, const int *found, double *slip_drive, bool *reversed)
{
    int on = s->model->on_coming_clutch;
    double w = oncoming_slip(s, y);
    double band = s->sync.band_radps, tol = s->model->clutches[on].lock_tolerance_radps;
    *slip_drive = -w;
    int lower = edge_state(w + band, band, found ? found[0] : 0);
    if (s->opt.friction_mode == DCT_FRICTION_REGULARISED) {
        int upper = edge_state(tol - w, tol, found ? found[1] : 0);
        *reversed = upper == 0;
        if (dct_sim_eval(s, t, y, NULL) < 0 || !(s->out.clutch_engage[on] > 0.0) || lower == 0 || upper == 0) {
            return 0;
        }
        return lower == 1 && upper == 1 ? 1 : -1;
    }
    int mode = s->plant.mode[on];
    *reversed = mode == DCT_CLUTCH_SLIP_FWD;
    if (mode == DCT_CLUTCH_LOCKED) {
        return 1; // stick is inside
    }
    return mode == DCT_CLUTCH_SLIP_BWD ? lower : 0; // free or reversed: outside
}

void dct_sync_observe_state(dct_sim *s, double t, const double *y, const int *found)
{
    if (!s->sync.armed || s->sync.confirmed || s->model->on_coming_clutch < 0) {
        return;
    }
    double slip = 0.0;
    bool reversed = false;
    int in = sync_inside(s, t, y, found, &slip, &reversed);
    dct_sync_observe(&s->sync, t, in < 0 ? s->sync.inside : in == 1, slip, reversed);
}

bool dct_sync_confirm_run(dct_sim *s, dct_sim_result *r, double t)
{
    if (!dct_sync_confirm(&s->sync, t)) {
        return false;
    }
    r->synchronised = true;
    r->t_sync_s = s->sync.t_sync_s;
    r->t_sync_confirmed_s = t;
    return true;
}

void dct_sync_finish(dct_sim *s, dct_sim_result *r, double t, bool replay)
{
    dct_sync_give_up(&s->sync, t);
    const dct_sync_tracker *z = &s->sync;
    r->band_entries = z->entries;
    r->band_exits = z->exits;
    r->slip_reversals = z->reversals;
    r->t_first_reversal_s = z->t_first_reversal_s;
    r->longest_band_stay_s = z->longest_stay_s;
    r->sync_reason[0] = '\0';
    if (s->ctl.active && !isnan(r->t_command_s) && !r->synchronised) {
        double give_up = replay ? t - r->t_command_s : s->model->shift.max_shift_time_s;
        dct_sync_reason(z, r->raw_lock_to_slip, give_up, r->sync_reason, sizeof r->sync_reason);
    }
}
