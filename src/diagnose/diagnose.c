// SPDX-License-Identifier: MIT
/// Sim-to-real gap diagnosis: residuals by phase and channel, the verdict from the hypotheses'
/// cross-validated scores (diagnose/hypotheses.c), the report (docs/diagnose.md).
#include "dctcal/diagnose.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "base/decimal.h"
#include "base/num_text.h"
#include "dctcal/friction.h"
#include "dctcal/fsutil.h"
#include "dctcal/plot.h"
#include "dctcal/sensor.h"
#include "dctcal/signal.h"
#include "dctcal/trace.h"
#include "diagnose/diag_impl.h"
#include "diagnose/hypotheses.h"
#include "diagnose/json_file.h"

static const char *const channel_names[DCT_DIAG_CHANNELS] = {"engine_speed_rpm",       "drum_speed_rpm",
                                                             "odd_hub_speed_rpm",      "even_hub_speed_rpm",
                                                             "output_shaft_speed_rpm", "vehicle_speed_kmh"};
static const char *const phase_names[DCT_DIAG_PHASES] = {"before", "torque", "inertia", "after"};

#define RPM_PER_RADPS 9.549296585513721 ///< 30 / pi
static const char *const band_names[DCT_DIAG_BANDS] = {"shuffle", "firing", "high"};

const char *dct_diag_channel_name(int c)
{
    return c >= 0 && c < DCT_DIAG_CHANNELS ? channel_names[c] : "?";
}
const char *dct_diag_phase_name(int p)
{
    return p >= 0 && p < DCT_DIAG_PHASES ? phase_names[p] : "?";
}
const char *dct_diag_band_name(int b)
{
    return b >= 0 && b < DCT_DIAG_BANDS ? band_names[b] : "?";
}

dct_diag_def dct_diag_def_default(void)
{
    dct_diag_def d;
    memset(&d, 0, sizeof d); // no progress callback
    d.fidelity = DCT_FIDELITY_FAST;
    d.fit_evaluations = 4 * DIAG_NUISANCE_COUNT; // four Gauss-Newton iterations
    d.min_effect_share = 0.25;
    d.significance = 0.05;
    d.same_class_cosine = 0.9;
    d.threads = 2;
    return d;
}

/* ---- simulated channels at the measured sample times ---- */

/* ---- phases, filters, statistics ---- */

/// The slip between channels a and b, despiked (a running median of three) and low-passed like
/// the residual (30 Hz) so that recorder noise does not move its threshold crossings; the filter
/// starts from the first value. The same filters run on measured and simulated channels, so
/// their delay cancels in the errors.
static double *smoothed_slip(const channels *c, int a, int b)
{
    size_t n = c->n;
    if (n < 2) return NULL;
    double *x = malloc(n * sizeof(double)), *y = malloc(n * sizeof(double));
    if (!x || !y) {
        free(x);
        free(y);
        return NULL;
    }
    // A running median of three first: one glitching sample (a sensor spike, at a low sample rate
    // a large part of the filter's window) is dropped instead of smeared over the next samples.
    for (size_t i = 0; i < n; ++i) y[i] = c->v[a][i] - c->v[b][i];
    for (size_t i = 0; i < n; ++i) {
        if (n < 3) {
            x[i] = y[i];
            continue;
        }
        size_t k = i == 0 ? 1 : (i + 1 == n ? n - 2 : i); // the ends take their neighbour's window
        double p = y[k - 1], q = y[k], r = y[k + 1];
        x[i] = fmax(fmin(p, q), fmin(fmax(p, q), r));
    }
    double fs = (double)(n - 1) / (c->t[n - 1] - c->t[0]), x0 = x[0];
    for (size_t i = 0; i < n; ++i) x[i] -= x0;
    diag_lowpass2(x, y, n, fs, fmin(30.0, 0.2 * fs));
    for (size_t i = 0; i < n; ++i) y[i] += x0;
    free(x);
    return y;
}

unsigned diag_phase_events(const channels *c, double band_rpm, double dwell_s, double starts[DCT_DIAG_PHASES + 1])
{
    double t_end = c->t[c->n - 1];
    starts[0] = c->t[0];
    starts[1] = c->t_command;
    starts[2] = NAN;
    starts[3] = NAN;
    starts[4] = t_end;
    double *off = smoothed_slip(c, 1, 2), *on = smoothed_slip(c, 1, 3);
    double t_enter = NAN;
    for (size_t i = 0; off && on && i < c->n; ++i) {
        if (c->t[i] <= c->t_command) continue;
        if (isnan(starts[2]) && fabs(off[i]) > DIAG_HANDOVER_SLIP_RPM) starts[2] = c->t[i];
        if (isnan(starts[2]) || c->t[i] <= starts[2] + 0.02) continue;
        if (!(fabs(on[i]) <= band_rpm)) {
            t_enter = NAN;
            continue;
        }
        if (isnan(t_enter)) t_enter = c->t[i];
        if (c->t[i] - t_enter >= dwell_s || i + 1 == c->n) {
            starts[3] = t_enter;
            break;
        }
    }
    free(off);
    free(on);
    unsigned found = (isnan(starts[2]) ? 0u : DIAG_FOUND_HANDOVER) | (isnan(starts[3]) ? 0u : DIAG_FOUND_SYNC);
    if (isnan(starts[2])) starts[2] = fmin(c->t_command + 0.1, t_end);
    if (isnan(starts[3])) starts[3] = t_end;
    return found;
}

static double map_time(double t, const double ms[], const double ss[])
{
    for (int p = 0; p < DCT_DIAG_PHASES; ++p) {
        if (t < ms[p + 1] || p == DCT_DIAG_PHASES - 1) {
            double span = ms[p + 1] - ms[p];
            double frac = span > 0 ? (t - ms[p]) / span : 0.0;
            return ss[p] + frac * (ss[p + 1] - ss[p]);
        }
    }
    return t;
}

static double interp_channel(const channels *c, int k, double t)
{
    return dct_interp1(c->t, c->v[k], c->n, t);
}

/// The damper twist-rate gap: RMS from the command on of the low-passed residual of engine -
/// drum speed (channels 0 and 1), over the noise of that difference. The twist rate is set by
/// the engine torque and the damper's characteristic, d/dt(T / k): a plant within its tolerance
/// scales it by a few per cent, while the absolute speeds it moves by far more (the inertia
/// phase starts and ends at other instants). A damper the model lacks changes its shape.
static double twist_gap(const channels *meas, double *const low[DCT_DIAG_CHANNELS], const double noise[])
{
    if (!low[0] || !low[1]) return 0.0;
    double sum = 0.0;
    long cnt = 0;
    for (size_t i = 0; i < meas->n; ++i) {
        if (meas->t[i] < meas->t_command) continue;
        double d = low[0][i] - low[1][i];
        sum += d * d;
        ++cnt;
    }
    double sigma = sqrt(noise[0] * noise[0] + noise[1] * noise[1]);
    return cnt ? sqrt(sum / (double)cnt) / sigma : 0.0;
}

/// The statistics of a replay against its record; *sim_sync_s (when not NULL): the replay's sync
/// time, NAN when it does not synchronise within the record.
static void compute_stats(const dct_model *model, const channels *meas, const channels *sim, dct_diag_stats *st,
                          double *sim_sync_s)
{
    memset(st, 0, sizeof *st);
    double ms[DCT_DIAG_PHASES + 1], ss[DCT_DIAG_PHASES + 1];
    double band_rpm = model->shift.sync_band_radps * RPM_PER_RADPS, dwell_s = model->shift.sync_dwell_s;
    st->measured_sync = diag_phase_events(meas, band_rpm, dwell_s, ms) & DIAG_FOUND_SYNC;
    bool sim_sync = diag_phase_events(sim, band_rpm, dwell_s, ss) & DIAG_FOUND_SYNC;
    if (sim_sync_s) *sim_sync_s = sim_sync ? ss[3] : NAN;
    for (int p = 0; p < DCT_DIAG_PHASES; ++p) st->event_error_s[p] = ss[p] - ms[p];
    if (!st->measured_sync) st->event_error_s[3] = NAN; // the record's end is no sync
    // A measured shift that does not synchronise before its record ends has no shift time.
    st->shift_time_error_s = st->measured_sync ? (ss[3] - ss[1]) - (ms[3] - ms[1]) : NAN;
    for (int k = 0; k < DCT_DIAG_CHANNELS; ++k) st->noise[k] = diag_noise_estimate(meas, k, meas->t_command);
    double sum_a[DCT_DIAG_PHASES][DCT_DIAG_CHANNELS] = {{0}}, sum_u[DCT_DIAG_PHASES][DCT_DIAG_CHANNELS] = {{0}};
    long cnt[DCT_DIAG_PHASES] = {0};
    size_t n = meas->n;
    double fs = (double)(n - 1) / (meas->t[n - 1] - meas->t[0]);
    double *res = malloc(n * sizeof(double)), *filt = malloc(n * sizeof(double));
    double *low[DCT_DIAG_CHANNELS] = {NULL};
    // The time-domain residual is taken below 30 Hz: above it (firing order, mesh ripple) the
    // phase of an oscillation is not reproducible, only its amplitude, compared per band below.
    for (int k = 0; k < DCT_DIAG_CHANNELS && res; ++k) {
        low[k] = malloc(n * sizeof(double));
        if (!low[k]) continue;
        for (size_t i = 0; i < n; ++i) res[i] = sim->v[k][i] - meas->v[k][i];
        diag_lowpass2(res, low[k], n, fs, fmin(30.0, 0.2 * fs));
    }
    st->twist_gap = twist_gap(meas, low, st->noise);
    for (size_t i = 0; i < n; ++i) {
        double t = meas->t[i];
        int p = 0;
        while (p < DCT_DIAG_PHASES - 1 && t >= ms[p + 1]) ++p;
        double ta = map_time(t, ms, ss);
        for (int k = 0; k < DCT_DIAG_CHANNELS; ++k) {
            double du = low[k] ? low[k][i] : sim->v[k][i] - meas->v[k][i];
            double da = interp_channel(sim, k, ta) - meas->v[k][i];
            sum_u[p][k] += du * du;
            sum_a[p][k] += da * da;
        }
        ++cnt[p];
    }
    for (int k = 0; k < DCT_DIAG_CHANNELS; ++k) free(low[k]);
    for (int k = 0; k < DCT_DIAG_CHANNELS && res && filt; ++k) {
        size_t i0 = 0;
        while (i0 < n && meas->t[i0] < meas->t_command - 0.05) ++i0;
        size_t m = n - i0;
        for (size_t i = 0; i < m; ++i) res[i] = sim->v[k][i0 + i] - meas->v[k][i0 + i];
        for (int b = 0; b < DCT_DIAG_BANDS; ++b) {
            diag_band_filter(b, res, filt, m, fs);
            double e = 0.0;
            for (size_t i = 0; i < m; ++i) e += filt[i] * filt[i];
            st->band_energy[b][k] = m ? e / (double)m : 0.0;
            if (b > 0) {
                // Amplitude of each signal in the band (not of their difference): phase-free.
                double es = 0.0, em = 0.0;
                for (size_t i = 0; i < m; ++i) res[i] = sim->v[k][i0 + i];
                diag_band_filter(b, res, filt, m, fs);
                for (size_t i = 0; i < m; ++i) es += filt[i] * filt[i];
                for (size_t i = 0; i < m; ++i) res[i] = meas->v[k][i0 + i];
                diag_band_filter(b, res, filt, m, fs);
                for (size_t i = 0; i < m; ++i) em += filt[i] * filt[i];
                st->band_amplitude_gap[b][k] = m ? fabs(sqrt(es / (double)m) - sqrt(em / (double)m)) : 0.0;
            }
        }
    }
    free(res);
    free(filt);
    double gap = 0.0;
    int terms = 0;
    for (int p = 0; p < DCT_DIAG_PHASES; ++p) {
        for (int k = 0; k < DCT_DIAG_CHANNELS; ++k) {
            st->rms[p][k] = cnt[p] ? sqrt(sum_a[p][k] / (double)cnt[p]) : 0.0;
            st->rms_unaligned[p][k] = cnt[p] ? sqrt(sum_u[p][k] / (double)cnt[p]) : 0.0;
            // Noise alone gives rms ~ sigma; a phase is flagged well above it.
            st->flagged[p][k] = st->rms_unaligned[p][k] > 4.0 * st->noise[k];
            if (p >= 1) { // from the command on: the shift and what follows it
                double z = st->rms_unaligned[p][k] / st->noise[k];
                gap += z * z;
                ++terms;
            }
        }
    }
    for (int b = 1; b < DCT_DIAG_BANDS; ++b) {
        for (int k = 0; k < 5; ++k) {
            double z = st->band_amplitude_gap[b][k] / st->noise[k];
            gap += z * z;
            ++terms;
        }
    }
    st->normalised_gap = terms ? sqrt(gap / terms) : 0.0;
}

dct_status dct_diag_shift_stats(const dct_model *model, const dct_measured *m, const dct_effects *fx,
                                const dct_diag_def *def, dct_diag_stats *out, char *err, size_t err_size)
{
    channels meas, sim;
    diag_measured_channels(m, &meas);
    dct_status st = diag_simulate_channels(model, m, fx, def->fidelity, NULL, &sim, err, err_size);
    if (st != DCT_OK) return st;
    double sim_sync_s;
    compute_stats(model, &meas, &sim, out, &sim_sync_s);
    diag_channels_free(&sim);
    // A record that shows no sync must last as long as the simulated shift does, or, when the
    // replay does not synchronise either, as long as the calibration's longest acceptable shift
    // (limits.max_shift_time_s): one cut before that is compared on a part of the shift only,
    // one that lasts shows a shift that failed.
    double record_end = meas.t[meas.n - 1];
    double longest = def->problem ? def->problem->calibration.limits.max_shift_time_s : model->shift.max_shift_time_s;
    double needed = isfinite(sim_sync_s) ? sim_sync_s + model->shift.sync_dwell_s : meas.t_command + longest;
    if (!out->measured_sync && record_end < needed) {
        snprintf(err, err_size,
                 "%s: the record ends %.3g s after the shift command, before the shift synchronises in it or in its "
                 "nominal replay: expected a record that covers the shift (at least %.3g s after the command)",
                 m->source_path, record_end - meas.t_command, needed - meas.t_command);
        return DCT_ERR_VALUE;
    }
    return DCT_OK;
}

/* ---- hypotheses ---- */

const char *dct_diag_nuisance_name(int i)
{
    const diag_nuisance_info *n = diag_nuisance_at(i);
    return n ? n->key : NULL;
}

double dct_diag_nuisance_factor(int i, double u)
{
    return diag_nuisance_at(i) ? diag_nuisance_factor(i, u) : NAN;
}

typedef struct progress_ctx progress_ctx;
static void report_progress(progress_ctx *pc, const char *what);

/// Residual signature of a hypothesis: its simulated channels minus the nuisance-only model's,
/// on one shift (NULL when a replay fails).
static double *signature(const dct_model *model, const dct_measured *m, const dct_diag_def *def,
                         const diag_hypothesis *none, const diag_hypothesis *h, size_t *len)
{
    channels a, b;
    char err[256];
    if (diag_hypothesis_channels(model, def->problem, m, none, def, &a, err, sizeof err) != DCT_OK) return NULL;
    if (diag_hypothesis_channels(model, def->problem, m, h, def, &b, err, sizeof err) != DCT_OK) {
        diag_channels_free(&a);
        return NULL;
    }
    size_t n = a.n * 5;
    double *sig = malloc(n * sizeof(double));
    for (size_t i = 0; sig && i < a.n; ++i) {
        for (int k = 0; k < 5; ++k) sig[i * 5 + (size_t)k] = b.v[k][i] - a.v[k][i];
    }
    diag_channels_free(&a);
    diag_channels_free(&b);
    *len = n;
    return sig;
}

static double cosine(const double *x, const double *y, size_t n)
{
    double xy = 0, xx = 0, yy = 0;
    for (size_t i = 0; i < n; ++i) {
        xy += x[i] * y[i];
        xx += x[i] * x[i];
        yy += y[i] * y[i];
    }
    return xx > 0 && yy > 0 ? xy / sqrt(xx * yy) : 0.0;
}

/// The ranking: hypotheses that pass the test and the share first, then the rest, each by
/// evidence against none (none itself has 0).
static int cmp_rank(const void *a, const void *b)
{
    const dct_diag_candidate *x = a, *y = b;
    if (x->named != y->named) return x->named ? -1 : 1;
    return (x->evidence < y->evidence) - (x->evidence > y->evidence);
}

void dct_diag_window(const dct_model *model, const dct_measured *m, double *from_s, double *to_s)
{
    double max_shift = model->shift.present ? model->shift.max_shift_time_s : 0.0;
    *from_s = m->shift_command_s - DCT_DIAG_WINDOW_BEFORE_S;
    *to_s = m->shift_command_s + max_shift + DCT_DIAG_WINDOW_AFTER_S;
}

/// Every life stage of friction fd, "a, b, c", for a message.
static void stage_list(const dct_friction_def *fd, char *out, size_t size)
{
    size_t used = 0;
    out[0] = '\0';
    for (unsigned i = 0; i < fd->stage_count && used < size; ++i) {
        int w = snprintf(out + used, size - used, "%s%s", i ? ", " : "", fd->stages[i].name);
        used += w > 0 ? (size_t)w : 0;
    }
}

/// What the diagnosis reads from a record, there before anything is replayed: enough samples
/// before the shift command for the noise estimate of every channel (diag_noise_estimate), and
/// the handover (the off-going clutch slipping) after it. A record cut before the handover would
/// be replayed and scored on the time before the shift alone.
static dct_status check_record_covers_shift(const dct_model *model, const dct_measured *m, char *err, size_t err_size)
{
    channels c;
    diag_measured_channels(m, &c);
    size_t before = 0;
    while (before < c.n && c.t[before] < c.t_command) ++before;
    if (before < DCT_DIAG_NOISE_SAMPLES) {
        snprintf(err, err_size,
                 "%s: %zu samples before the shift command at %g s: expected at least %d (the noise of every channel "
                 "is estimated there, docs/diagnose.md)",
                 m->source_path, before, c.t_command, DCT_DIAG_NOISE_SAMPLES);
        return DCT_ERR_VALUE;
    }
    // The replay starts from the recorded vehicle speed: an upshift under way moves forward.
    if (!(m->vehicle_speed_kmh[0] > 0.0)) {
        snprintf(err, err_size,
                 "%s: vehicle_speed_kmh at the first sample is %g: expected a forward speed (> 0 km/h) for the "
                 "replay's start (docs/diagnose.md)",
                 m->source_path, m->vehicle_speed_kmh[0]);
        return DCT_ERR_VALUE;
    }
    double starts[DCT_DIAG_PHASES + 1];
    unsigned found =
        diag_phase_events(&c, model->shift.sync_band_radps * RPM_PER_RADPS, model->shift.sync_dwell_s, starts);
    if (!(found & DIAG_FOUND_HANDOVER)) {
        snprintf(err, err_size,
                 "%s: no handover between the shift command at %g s and the end of the record at %g s (the "
                 "off-going clutch never slips by %g rpm): expected a record of the shift (docs/diagnose.md)",
                 m->source_path, c.t_command, c.t[c.n - 1], DIAG_HANDOVER_SLIP_RPM);
        return DCT_ERR_VALUE;
    }
    return DCT_OK;
}

dct_status dct_diag_check_shift(const dct_model *model, const dct_measured *m, char *err, size_t err_size)
{
    for (int c = 0; m->stage && c < model->clutch_count; ++c) { // no stage given: identify finds it
        const dct_friction_def *fd = &model->frictions[model->clutches[c].friction];
        dct_friction_params fp;
        if (dct_friction_for_stage(fd, m->stage, &fp) != DCT_OK) {
            char stages[512], shown[4 * 64 + 8]; // the stage echoed with its control characters escaped
            stage_list(fd, stages, sizeof stages);
            snprintf(err, err_size, "%s: key 'stage': value \"%s\": expected a life stage of friction '%s' (%s)",
                     m->sidecar_path, dct_text_shown(shown, sizeof shown, m->stage, strlen(m->stage), 64), fd->name,
                     stages);
            return DCT_ERR_VALUE;
        }
    }
    dct_status st = check_record_covers_shift(model, m, err, err_size);
    if (st != DCT_OK) return st;
    const dct_model_shift *sh = &model->shift;
    if (!sh->present) return DCT_OK;
    if (!(m->rise_rate_bar_per_s >= sh->rise_rate_bar_per_s.min &&
          m->rise_rate_bar_per_s <= sh->rise_rate_bar_per_s.max)) {
        snprintf(err, err_size,
                 "%s: key 'rise_rate_bar_per_s': value %.6g: expected the problem's range [%g, %g] bar/s",
                 m->sidecar_path, m->rise_rate_bar_per_s, sh->rise_rate_bar_per_s.min, sh->rise_rate_bar_per_s.max);
        return DCT_ERR_VALUE;
    }
    if (!(m->max_pressure_bar >= sh->max_pressure_bar.min && m->max_pressure_bar <= sh->max_pressure_bar.max)) {
        snprintf(err, err_size, "%s: key 'max_pressure_bar': value %.6g: expected the problem's range [%g, %g] bar",
                 m->sidecar_path, m->max_pressure_bar, sh->max_pressure_bar.min, sh->max_pressure_bar.max);
        return DCT_ERR_VALUE;
    }
    return DCT_OK;
}

/// Progress, one call at a time (the fits report from their threads).
typedef struct progress_ctx {
    const dct_diag_def *def;
    pthread_mutex_t lock;
    unsigned done, total;
} progress_ctx;

static void report_progress(progress_ctx *pc, const char *what)
{
    if (!pc->def->progress) return;
    pthread_mutex_lock(&pc->lock);
    ++pc->done;
    pc->def->progress(pc->def->progress_user, what, pc->done, pc->total);
    pthread_mutex_unlock(&pc->lock);
}

/// Every shift passes dct_diag_check_shift and replays, before anything is fitted.
static dct_status check_every_shift(const dct_model *model, dct_measured *const *shifts, size_t shift_count,
                                    const dct_diag_def *def, char *err, size_t err_size)
{
    for (size_t i = 0; i < shift_count; ++i) {
        if (shifts[i]->at_life != shifts[0]->at_life ||
            (shifts[0]->at_life && shifts[i]->life_km != shifts[0]->life_km)) {
            snprintf(err, err_size, "the shifts are replayed at different clutch lives: one life for every shift");
            return DCT_ERR_VALUE;
        }
        if (!shifts[i]->stage && !shifts[i]->at_life) {
            snprintf(err, err_size,
                     "%s: key 'stage' is missing: the diagnosis replays at a life stage (dctcal diagnose identifies "
                     "it first: dct_identify)",
                     shifts[i]->sidecar_path);
            return DCT_ERR_VALUE;
        }
        dct_status s = dct_diag_check_shift(model, shifts[i], err, err_size);
        if (s != DCT_OK) return s;
    }
    for (size_t i = 0; i < shift_count; ++i) {
        dct_diag_stats st;
        dct_status s = dct_diag_shift_stats(model, shifts[i], NULL, def, &st, err, err_size);
        if (s != DCT_OK) return s;
    }
    return DCT_OK;
}

static const dct_diag_candidate *find_candidate(const dct_diag_report *r, const char *name)
{
    for (size_t k = 0; k < r->candidate_count; ++k)
        if (strcmp(r->candidates[k].name, name) == 0) return &r->candidates[k];
    return NULL;
}

/// The standard normal's upper quantile at level alpha (bisection on erfc).
static double normal_upper(double alpha)
{
    double lo = 0.0, hi = 10.0;
    for (int i = 0; i < 80; ++i) {
        double mid = 0.5 * (lo + hi);
        if (0.5 * erfc(mid / sqrt(2.0)) > alpha)
            lo = mid;
        else
            hi = mid;
    }
    return 0.5 * (lo + hi);
}

double diag_chi2_upper(unsigned k, double alpha)
{
    double z = normal_upper(alpha), v = 2.0 / (9.0 * (double)k);
    double c = 1.0 - v + z * sqrt(v);
    return (double)k * c * c * c;
}

/// The held-out likelihood-ratio statistic of h against none (docs/diagnose.md "The test"):
/// 2 log Lambda = sum over folds f and residual blocks b of N_eff,f,b ln(SS_none,f,b / SS_h,f,b):
/// each block (a channel's low-passed residual, a band envelope) Gaussian with its own variance,
/// its values counted by its length over its correlation length.
static double evidence(const diag_hypotheses *hy, const diag_hypothesis *none, const diag_hypothesis *h)
{
    double e = 0.0;
    if (!isfinite(none->heldout_gap)) return -INFINITY; // nothing to compare with
    for (size_t f = 0; f < hy->folds; ++f) {
        for (int b = 0; b < DIAG_BLOCKS; ++b) {
            double a = none->fold_block_ss[f][b], c = h->fold_block_ss[f][b];
            if (!isfinite(h->heldout_gap) || !(c >= 0.0)) return -INFINITY;
            if (a > 0.0 && c > 0.0) e += hy->fold_block_neff[f][b] * log(a / c);
        }
    }
    return e;
}

/// The largest share of the nuisance-only held-out gap h removes in one block whose residual is
/// above the noise (RMS over 1 in units of the channel's noise); *block receives its index.
static double block_share(const diag_hypotheses *hy, const diag_hypothesis *none, const diag_hypothesis *h, int *block)
{
    double best = 0.0;
    *block = -1;
    for (int b = 0; b < DIAG_BLOCKS; ++b) {
        double a = 0.0, c = 0.0, n = 0.0;
        for (size_t f = 0; f < hy->folds; ++f) {
            a += none->fold_block_ss[f][b];
            c += h->fold_block_ss[f][b];
            n += none->fold_block_n[f][b];
        }
        if (!(n > 0.0) || !(sqrt(a / n) > 1.0) || !isfinite(c)) continue;
        double share = 1.0 - sqrt(c / a);
        if (share > best) {
            best = share;
            *block = b;
        }
    }
    return best;
}

/// Degrees of freedom a hypothesis adds to the nuisance-only model.
static unsigned added_parameters(const dct_diag_candidate *c)
{
    return strcmp(c->name, "sensor_delay") == 0 ? 2u : c->param_count;
}

/// Candidates whose effect on the signals points the same way as the best one's cannot be
/// told apart: they join its class and out->same_class.
static void group_same_class(const dct_model *model, const dct_measured *first, const dct_diag_def *def,
                             const diag_hypotheses *hy, dct_diag_report *out)
{
    const dct_diag_candidate *best = &out->candidates[0];
    const diag_hypothesis *none = &hy->list[0], *hb = NULL;
    for (size_t k = 0; k < hy->count; ++k)
        if (strcmp(hy->list[k].name, best->name) == 0) hb = &hy->list[k];
    if (!hb || hb == none) return;
    size_t sig_len = 0;
    double *sig_best = signature(model, first, def, none, hb, &sig_len);
    size_t pos = 0;
    for (size_t k = 1; k < out->candidate_count && sig_best; ++k) {
        dct_diag_candidate *c = &out->candidates[k];
        const diag_hypothesis *hc = NULL;
        for (size_t j = 0; j < hy->count; ++j)
            if (strcmp(hy->list[j].name, c->name) == 0) hc = &hy->list[j];
        if (!hc || hc == none || c->block_share < def->min_effect_share) continue;
        size_t len = 0;
        double *sig = signature(model, first, def, none, hc, &len);
        if (sig && len == sig_len) {
            c->signature_cosine = cosine(sig_best, sig, len);
            if (c->signature_cosine >= def->same_class_cosine) {
                c->class_id = best->class_id;
                int w = snprintf(out->same_class + pos, sizeof out->same_class - pos, "%s%s", pos ? ", " : "", c->name);
                if (w > 0) pos += (size_t)w;
            }
        }
        free(sig);
    }
    out->candidates[0].signature_cosine = sig_best ? 1.0 : 0.0;
    free(sig_best);
}

/// The verdict (docs/diagnose.md "The test and the decision"): the named candidate ranked first
/// (it lowers the pooled held-out gap, passes the held-out test and removes min_effect_share of
/// the nuisance-only gap in one block); else unknown when the nuisance-only fit strains against
/// its documented bounds (or its held-out replay failed); else none.
static void decide(const dct_diag_def *def, const diag_hypotheses *hy, dct_diag_report *out)
{
    const diag_hypothesis *none = &hy->list[0];
    out->gap_nuisance = none->heldout_gap;
    memcpy(out->fold_gap_none, none->fold_gap, sizeof out->fold_gap_none);
    // The nuisance-only model's generalisation excess per fold: how much worse it predicts a
    // shift it was not fitted on than it fits the ones it was; its mean and standard error.
    size_t folds = hy->folds;
    double e_mean = 0.0, e_var = 0.0;
    for (size_t f = 0; f < folds; ++f) e_mean += (none->fold_gap[f] - none->fold_train_gap[f]) / (double)folds;
    for (size_t f = 0; folds > 1 && f < folds; ++f)
        e_var += pow(none->fold_gap[f] - none->fold_train_gap[f] - e_mean, 2) / (double)(folds - 1);
    out->generalisation_excess = e_mean;
    out->scatter_gap = folds > 1 ? sqrt(e_var / (double)folds) : 0.0;
    // Named: the strongest evidence among the hypotheses that pass the test and remove the
    // stated share of the nuisance-only gap where they act (in one block).
    const dct_diag_candidate *named = out->candidate_count && out->candidates[0].named ? &out->candidates[0] : NULL;
    const dct_diag_candidate *chosen = named ? named : find_candidate(out, "none");
    if (!chosen) return; // none is always a candidate
    memcpy(out->nuisance, chosen->nuisance, sizeof out->nuisance);
    memcpy(out->fold_gap_after, chosen->fold_gap, sizeof out->fold_gap_after);
    out->gap_after = chosen->heldout_gap;
    out->shrink_fraction = out->gap_before > 0 ? 1.0 - out->gap_after / out->gap_before : 0.0;
    out->effect_share = named ? named->effect_share : 0.0;
    // Structured: the nuisance-only model reaches the data only by holding plant parameters at
    // their documented bounds, and widening them would fit significantly better.
    out->nuisance_at_bound = hy->at_bound;
    out->strain_evidence = hy->strain_evidence;
    out->none_moved = hy->none_moved;
    double allowed = hy->at_bound ? diag_chi2_upper(hy->at_bound, def->significance) : INFINITY;
    // A failed held-out replay of none is structure no hypothesis explains.
    bool structured =
        !isfinite(none->heldout_gap) || (none->heldout_gap > hy->noise_gap && hy->strain_evidence > allowed);
    if (named) {
        snprintf(out->effect, sizeof out->effect, "%.47s", named->name);
        out->param_count = named->param_count;
        memcpy(out->params, named->params, sizeof out->params);
        snprintf(out->channel, sizeof out->channel, "%s", named->channel);
        // The margin to the best (lowest held-out gap) hypothesis of another class.
        double margin = 1.0;
        for (size_t k = 0; k < out->candidate_count; ++k) {
            const dct_diag_candidate *c = &out->candidates[k];
            if (c != named && c->class_id != named->class_id && strcmp(c->name, "none") != 0)
                margin = fmin(margin, (c->heldout_gap - named->heldout_gap) / fmax(named->heldout_gap, 1e-9));
        }
        out->confidence = fmin(1.0, named->effect_share) * (1.0 - exp(-fmax(margin, 0.0) / 0.1));
    } else if (!structured) {
        snprintf(out->effect, sizeof out->effect, "none");
        // How far the strain stays below its critical value (1 with no parameter at a bound).
        out->confidence =
            isfinite(allowed) ? fmax(0.0, fmin(1.0, 0.5 + 0.5 * (1.0 - hy->strain_evidence / allowed))) : 1.0;
    } else {
        snprintf(out->effect, sizeof out->effect, "unknown");
        out->confidence = fmin(1.0, 1.0 - allowed / hy->strain_evidence);
    }
    if (!named) out->same_class[0] = '\0'; // a class is only named with an effect
}

/// The hypotheses' outcomes as the report's candidates: named ones first, then by evidence.
static void fill_candidates(const dct_diag_def *def, const diag_hypotheses *hy, dct_diag_report *out)
{
    const diag_hypothesis *none = &hy->list[0];
    out->candidate_count = hy->count;
    for (size_t k = 0; k < hy->count; ++k) {
        const diag_hypothesis *h = &hy->list[k];
        dct_diag_candidate *c = &out->candidates[k];
        memset(c, 0, sizeof *c);
        snprintf(c->name, sizeof c->name, "%s", h->name);
        c->param_count = strcmp(h->name, "none") == 0 ? 0 : h->param_count;
        memcpy(c->params, h->params, sizeof c->params);
        if (strcmp(h->name, "sensor_delay") == 0 && h->delay_channel >= 0)
            snprintf(c->channel, sizeof c->channel, "%s", channel_names[h->delay_channel]);
        for (int n = 0; n < DCT_DIAG_NUISANCE; ++n) c->nuisance[n] = diag_nuisance_factor(n, h->u[n]);
        c->train_gap = h->train_gap;
        c->refitted = h->refitted;
        memcpy(c->fold_gap, h->fold_gap, sizeof c->fold_gap);
        memcpy(c->fold_train_gap, h->fold_train_gap, sizeof c->fold_train_gap);
        c->heldout_gap = h->heldout_gap;
        // Without a held-out replay of none (it failed on some shift) nothing can be compared.
        bool comparable = isfinite(none->heldout_gap);
        c->score = comparable ? h->heldout_gap / fmax(none->heldout_gap, 1e-12) : NAN;
        c->effect_share = comparable ? 1.0 - c->score : NAN;
        c->evidence = evidence(hy, none, h);
        int block;
        c->block_share = block_share(hy, none, h, &block);
        if (block >= 0) diag_block_name(block, c->block, sizeof c->block);
        // Named only if it predicts the held-out shifts better overall, passes the test and
        // removes the stated share where it acts.
        c->named = k > 0 && comparable && c->effect_share > 0.0 &&
                   c->evidence > diag_chi2_upper(added_parameters(c), def->significance) &&
                   c->block_share >= def->min_effect_share;
        c->class_id = (int)k;
    }
    qsort(out->candidates, hy->count, sizeof out->candidates[0], cmp_rank);
}

/// Simulated channels of shift m under the named candidate of the report (NULL: nominal).
static dct_status candidate_channels(const dct_model *model, const dct_diag_def *def, const diag_hypotheses *hy,
                                     const char *name, const dct_measured *m, channels *out, char *err, size_t err_size)
{
    for (size_t k = 0; name && k < hy->count; ++k) {
        if (strcmp(hy->list[k].name, name) == 0)
            return diag_hypothesis_channels(model, def->problem, m, &hy->list[k], def, out, err, err_size);
    }
    return diag_simulate_channels(model, m, NULL, def->fidelity, NULL, out, err, err_size);
}

/// The statistics of shift m: nominal into *before, under the named hypothesis into *after.
static void shift_before_after(const dct_model *model, const dct_diag_def *def, const diag_hypotheses *hy,
                               const char *name, const dct_measured *m, dct_diag_stats *before, dct_diag_stats *after,
                               char *err, size_t err_size)
{
    channels meas, a, b;
    diag_measured_channels(m, &meas);
    memset(before, 0, sizeof *before);
    memset(after, 0, sizeof *after);
    if (candidate_channels(model, def, hy, NULL, m, &a, err, err_size) == DCT_OK) {
        compute_stats(model, &meas, &a, before, NULL);
        diag_channels_free(&a);
    }
    if (candidate_channels(model, def, hy, name, m, &b, err, err_size) == DCT_OK) {
        compute_stats(model, &meas, &b, after, NULL);
        diag_channels_free(&b);
    }
}

/// Where the nominal model departs most (on the last shift), its before/after statistics, and
/// the mean shift-time errors over every shift, nominal and under the verdict's hypothesis.
static void where_and_shift_times(const dct_model *model, dct_measured *const *shifts, size_t n,
                                  const dct_diag_def *def, const diag_hypotheses *hy, const char *name,
                                  dct_diag_report *out, char *err, size_t err_size)
{
    double e_before = 0.0, e_after = 0.0;
    size_t timed = 0;
    out->unsynchronised_shifts = 0;
    for (size_t i = 0; i < n; ++i) {
        dct_diag_stats a, b;
        shift_before_after(model, def, hy, name, shifts[i], &a, &b, err, err_size);
        if (isfinite(a.shift_time_error_s) && isfinite(b.shift_time_error_s)) {
            e_before += fabs(a.shift_time_error_s);
            e_after += fabs(b.shift_time_error_s);
            ++timed;
        } else {
            ++out->unsynchronised_shifts;
        }
        if (i + 1 == n) {
            out->before = a;
            out->after = b;
        }
    }
    // Over the shifts that synchronise in their records (none: no shift-time error).
    out->shift_time_error_before_s = timed ? e_before / (double)timed : NAN;
    out->shift_time_error_after_s = timed ? e_after / (double)timed : NAN;
    out->twist_gap_before = out->before.twist_gap;
    out->twist_gap_after = out->after.twist_gap;
    double worst = -1.0;
    for (int p = 1; p < DCT_DIAG_PHASES; ++p) {
        for (int k = 0; k < DCT_DIAG_CHANNELS; ++k) {
            double z = out->before.rms_unaligned[p][k] / out->before.noise[k];
            if (z > worst) {
                worst = z;
                snprintf(out->where_phase, sizeof out->where_phase, "%s", phase_names[p]);
                snprintf(out->where_channel, sizeof out->where_channel, "%s", channel_names[k]);
            }
        }
    }
}

static void diag_step(void *user, const char *what)
{
    report_progress(user, what);
}

dct_status dct_diagnose(const dct_model *model, dct_measured *const *shifts, size_t shift_count,
                        const dct_diag_def *def, dct_diag_report *out, char *err, size_t err_size)
{
    memset(out, 0, sizeof *out);
    if (shift_count == 0 || !model->shift.present) {
        snprintf(err, err_size, "no measured shift, or the problem has no shift");
        return DCT_ERR_VALUE;
    }
    dct_status st = check_every_shift(model, shifts, shift_count, def, err, err_size);
    if (st != DCT_OK) return st;
    progress_ctx pc = {def, PTHREAD_MUTEX_INITIALIZER, 0, diag_hypotheses_steps(def, shifts) + 1};
    report_progress(&pc, "every shift replays");
    diag_hypotheses *hy = calloc(1, sizeof *hy);
    if (!hy) return DCT_ERR_NOMEM;
    st = diag_hypotheses_run(model, def->problem, shifts, shift_count, def, diag_step, &pc, hy, err, err_size);
    if (st != DCT_OK) {
        free(hy);
        return st;
    }
    out->shift_count = shift_count;
    out->at_life = shifts[0]->at_life;
    out->life_km = out->at_life ? shifts[0]->life_km : NAN;
    if (out->at_life) {
        snprintf(out->stage, sizeof out->stage, "%s", "");
        snprintf(out->stage_source, sizeof out->stage_source, "--life-km");
    } else {
        snprintf(out->stage, sizeof out->stage, "%s", shifts[0]->stage);
        for (size_t i = 1; i < shift_count; ++i)
            if (strcmp(shifts[i]->stage, shifts[0]->stage) != 0) snprintf(out->stage, sizeof out->stage, "mixed");
        snprintf(out->stage_source, sizeof out->stage_source, "sidecars");
    }
    out->folds = hy->folds;
    out->holdout = shift_count >= 2;
    out->heldout_count = out->holdout ? (shift_count + hy->folds - 1) / hy->folds : 1;
    out->train_count = out->holdout ? shift_count - out->heldout_count : 1;
    out->simulations = hy->simulations;
    out->noise_gap = hy->noise_gap;
    out->gap_before = hy->nominal_gap;
    fill_candidates(def, hy, out);
    group_same_class(model, shifts[0], def, hy, out);
    decide(def, hy, out);
    where_and_shift_times(model, shifts, shift_count, def, hy,
                          strcmp(out->effect, "none") == 0 || strcmp(out->effect, "unknown") == 0 ? "none"
                                                                                                  : out->effect,
                          out, err, err_size);
    out->simulations = hy->simulations;
    free(hy);
    return DCT_OK;
}

/* ---- report ---- */

/// The hypothesis a report's candidate stands for (to re-simulate it for the pictures).
static diag_hypothesis hypothesis_of(const dct_diag_candidate *c)
{
    diag_hypothesis h;
    memset(&h, 0, sizeof h);
    snprintf(h.name, sizeof h.name, "%s", c->name);
    h.effect = dct_effect_find(c->name);
    h.param_count = c->param_count;
    memcpy(h.params, c->params, sizeof h.params);
    h.delay_channel = -1;
    for (int k = 0; k < DCT_DIAG_CHANNELS; ++k)
        if (c->channel[0] && strcmp(c->channel, channel_names[k]) == 0) h.delay_channel = k;
    for (int n = 0; n < DIAG_NUISANCE_COUNT; ++n)
        h.u[n] = c->nuisance[n] > 0.0 ? log(c->nuisance[n]) / log(diag_nuisance_at(n)->max_factor) : 0.0;
    return h;
}

static json_t *nuisance_json(const double *factors, int *ok)
{
    json_t *o = json_object();
    for (int n = 0; n < DCT_DIAG_NUISANCE; ++n)
        *ok &= dct_json_set(o, dct_diag_nuisance_name(n), dct_json_real(factors[n], 6));
    return o;
}

static json_t *folds_json(const double *gaps, size_t folds, int *ok)
{
    json_t *a = json_array();
    for (size_t f = 0; f < folds; ++f) *ok &= json_array_append_new(a, dct_json_real(gaps[f], 6)) == 0;
    return a;
}

/// diagnosis.json (docs/diagnose.md): the verdict, the gaps and the ranking; NULL when
/// memory runs out.
static json_t *diagnosis_json(const dct_diag_def *def, const dct_diag_report *r)
{
    json_t *root = json_object(), *where = json_object(), *params = json_object(), *ranking = json_array();
    int ok = dct_json_set(where, "phase", dct_json_text(r->where_phase));
    ok &= dct_json_set(where, "channel", dct_json_text(r->where_channel));
    const dct_effect_info *ei = dct_effect_find(r->effect);
    for (unsigned p = 0; ei && p < r->param_count; ++p) {
        ok &= dct_json_set(params, ei->params[p].key, dct_json_real(r->params[p], 6));
    }
    if (strcmp(r->effect, "sensor_delay") == 0) {
        ok &= dct_json_set(params, "channel", dct_json_text(r->channel));
        ok &= dct_json_set(params, "delay_s", dct_json_real(r->params[0], 6));
    }
    for (size_t k = 0; k < r->candidate_count; ++k) {
        const dct_diag_candidate *c = &r->candidates[k];
        json_t *row = json_object(), *values = json_array();
        ok &= dct_json_set(row, "effect", dct_json_text(c->name));
        ok &= dct_json_set(row, "score", dct_json_real(c->score, 6));
        ok &= dct_json_set(row, "train_gap", dct_json_real(c->train_gap, 6));
        ok &= dct_json_set(row, "heldout_gap", dct_json_real(c->heldout_gap, 6));
        ok &= dct_json_set(row, "fold_gaps", folds_json(c->fold_gap, r->folds, &ok));
        ok &= dct_json_set(row, "fold_train_gaps", folds_json(c->fold_train_gap, r->folds, &ok));
        ok &= dct_json_set(row, "effect_share", dct_json_real(c->effect_share, 6));
        ok &= dct_json_set(row, "evidence", dct_json_real(c->evidence, 6));
        ok &= dct_json_set(row, "block_share", dct_json_real(c->block_share, 6));
        ok &= dct_json_set(row, "block", dct_json_text(c->block));
        ok &= dct_json_set(row, "class", json_integer(c->class_id));
        ok &= dct_json_set(row, "signature_cosine", dct_json_real(c->signature_cosine, 4));
        ok &= dct_json_set(row, "refitted", json_boolean(c->refitted));
        for (unsigned p = 0; p < c->param_count; ++p)
            ok &= json_array_append_new(values, dct_json_real(c->params[p], 6)) == 0;
        ok &= dct_json_set(row, "parameters", values);
        if (c->channel[0]) ok &= dct_json_set(row, "channel", dct_json_text(c->channel));
        ok &= dct_json_set(row, "nuisance", nuisance_json(c->nuisance, &ok));
        ok &= json_array_append_new(ranking, row) == 0;
    }
    ok &= dct_json_set(root, "where", where);
    ok &= dct_json_set(root, "effect", dct_json_text(r->effect));
    ok &= dct_json_set(root, "stage", r->at_life ? json_null() : dct_json_text(r->stage));
    ok &= dct_json_set(root, "life_km", r->at_life ? dct_json_real(r->life_km, 10) : json_null());
    ok &= dct_json_set(root, "stage_source", dct_json_text(r->stage_source));
    ok &= dct_json_set(root, "same_class", dct_json_text(r->same_class));
    ok &= dct_json_set(root, "confidence", dct_json_real(r->confidence, 4));
    ok &= dct_json_set(root, "parameters", params);
    ok &= dct_json_set(root, "nuisance", nuisance_json(r->nuisance, &ok));
    ok &= dct_json_set(root, "gap_before", dct_json_real(r->gap_before, 6));
    ok &= dct_json_set(root, "gap_nuisance", dct_json_real(r->gap_nuisance, 6));
    ok &= dct_json_set(root, "gap_after", dct_json_real(r->gap_after, 6));
    ok &= dct_json_set(root, "shrink_fraction", dct_json_real(r->shrink_fraction, 6));
    ok &= dct_json_set(root, "effect_share", dct_json_real(r->effect_share, 6));
    ok &= dct_json_set(root, "noise_gap", dct_json_real(r->noise_gap, 6));
    ok &= dct_json_set(root, "generalisation_excess", dct_json_real(r->generalisation_excess, 6));
    ok &= dct_json_set(root, "scatter_gap", dct_json_real(r->scatter_gap, 6));
    ok &= dct_json_set(root, "nuisance_at_bound", json_integer((json_int_t)r->nuisance_at_bound));
    ok &= dct_json_set(root, "strain_evidence", dct_json_real(r->strain_evidence, 6));
    ok &= dct_json_set(root, "none_moved", json_boolean(r->none_moved));
    ok &= dct_json_set(root, "fold_gaps_nuisance", folds_json(r->fold_gap_none, r->folds, &ok));
    ok &= dct_json_set(root, "fold_gaps_after", folds_json(r->fold_gap_after, r->folds, &ok));
    ok &= dct_json_set(root, "twist_gap_before", dct_json_real(r->twist_gap_before, 6));
    ok &= dct_json_set(root, "twist_gap_after", dct_json_real(r->twist_gap_after, 6));
    ok &= dct_json_set(root, "shift_time_error_before_s", dct_json_real(r->shift_time_error_before_s, 6));
    ok &= dct_json_set(root, "shift_time_error_after_s", dct_json_real(r->shift_time_error_after_s, 6));
    ok &= dct_json_set(root, "unsynchronised_shifts", json_integer((json_int_t)r->unsynchronised_shifts));
    ok &= dct_json_set(root, "shifts", json_integer((json_int_t)r->shift_count));
    ok &= dct_json_set(root, "folds", json_integer((json_int_t)r->folds));
    ok &= dct_json_set(root, "training_shifts", json_integer((json_int_t)r->train_count));
    ok &= dct_json_set(root, "heldout_shifts", json_integer((json_int_t)r->heldout_count));
    ok &= dct_json_set(root, "holdout", json_boolean(r->holdout));
    ok &= dct_json_set(root, "simulations", json_integer((json_int_t)r->simulations));
    // The settings the verdict depends on, so that a diagnosis.json says how it was made.
    json_t *settings = json_object();
    ok &= dct_json_set(settings, "fidelity", dct_json_text(def->fidelity == DCT_FIDELITY_FULL ? "full" : "fast"));
    ok &= dct_json_set(settings, "fit_evaluations", json_integer((json_int_t)def->fit_evaluations));
    ok &= dct_json_set(settings, "refit_effects", json_integer((json_int_t)def->refit_effects));
    ok &= dct_json_set(root, "settings", settings);
    ok &= dct_json_set(root, "ranking", ranking);
    if (!ok) {
        json_decref(root);
        return NULL;
    }
    return root;
}

/// overlay.dat and overlay.png: measured, nominal and under the verdict's hypothesis (none's
/// nuisance fit for none and unknown), on the last shift. A picture that cannot be drawn fails
/// the run (docs/outputs.md): a report must not link a stale one from an earlier run.
static dct_status write_overlay(const dct_model *model, const dct_measured *m, const dct_diag_def *def,
                                const dct_diag_report *r, const char *dir, char *err, size_t err_size)
{
    const dct_diag_candidate *c = find_candidate(r, strcmp(r->effect, "unknown") == 0 ? "none" : r->effect);
    if (!c) return DCT_OK;
    dct_status st = DCT_OK;
    diag_hypothesis h = hypothesis_of(c);
    channels sim0, sim1;
    bool have = diag_simulate_channels(model, m, NULL, def->fidelity, NULL, &sim0, err, err_size) == DCT_OK;
    bool have1 = have && diag_hypothesis_channels(model, def->problem, m, &h, def, &sim1, err, err_size) == DCT_OK;
    if (have1) {
        char dat[4096];
        dct_atomic_file f;
        if (dct_atomic_open(&f, dct_path_join(dat, sizeof dat, dir, "overlay.dat")) == DCT_OK) {
            for (size_t i = 0; i < m->sample_count; ++i) {
                fprintf(f.fp, "%.6f %.3f %.3f %.3f %.3f %.3f %.3f %.3f %.3f %.3f\n", m->time_s[i], m->drum_speed_rpm[i],
                        m->even_hub_speed_rpm[i], sim0.v[1][i], sim0.v[3][i], sim1.v[1][i], sim1.v[3][i],
                        m->engine_speed_rpm[i], sim0.v[0][i], sim1.v[0][i]);
            }
            if (dct_atomic_commit(&f) != DCT_OK) st = DCT_ERR_IO;
        } else {
            st = DCT_ERR_IO;
        }
        if (st != DCT_OK) snprintf(err, err_size, "cannot write %s", dat);
        dct_plot *p = st == DCT_OK ? dct_plot_create(1100, 760) : NULL;
        if (st == DCT_OK && !p) st = DCT_ERR_NOMEM;
        if (p) {
            char title[256];
            bool plain = strcmp(r->effect, "unknown") == 0 || strcmp(r->effect, "none") == 0;
            snprintf(title, sizeof title, "last shift: measured, nominal model, and %s%s (fitted on every shift)",
                     plain ? "the nuisance parameters alone" : r->effect, plain ? "" : " with the nuisance parameters");
            dct_plot_cmd(p,
                         "set title %s\nset xlabel 'time (s)'\nset ylabel 'speed (rpm)'\nset key below\nset grid\n"
                         "plot 'overlay.dat' u 1:8 w l lw 2 lc rgb '#2ca02c' t 'engine measured',"
                         " '' u 1:9 w l dt 2 lc rgb '#2ca02c' t 'engine nominal',"
                         " '' u 1:10 w l lc rgb '#98df8a' t 'engine fitted',"
                         " '' u 1:2 w l lw 2 lc rgb '#1f77b4' t 'drum measured', '' u 1:4 w l dt 2 lc "
                         "rgb '#1f77b4' t 'drum nominal',"
                         " '' u 1:6 w l lc rgb '#17becf' t 'drum fitted', '' u 1:3 w l lw 2 lc rgb '#d62728' t "
                         "'even hub measured',"
                         " '' u 1:5 w l dt 2 lc rgb '#d62728' t 'even hub nominal', '' u 1:7 w l lc rgb '#ff7f0e' t "
                         "'even hub fitted'\n",
                         dct_plot_label(p, title));
            st = dct_plot_run(p, dir, "overlay.png", err, err_size);
            dct_plot_destroy(p);
        }
        diag_channels_free(&sim1);
    } else {
        st = DCT_ERR_VALUE; // err says which replay failed
    }
    if (have) diag_channels_free(&sim0);
    return st;
}

/// report.md's tables: the residual by phase and by band of the last shift (nominal model),
/// the nuisance parameters and the candidates. A number that does not exist (a replay that
/// failed leaves an infinite gap, a comparison with it no evidence) is "—" (dct_num).
static void write_report_tables(FILE *fp, const dct_diag_report *r)
{
    fprintf(fp, "## Where: residual by phase (last shift, nominal model, aligned at the phase events)\n\n| phase | "
                "start error (ms) |");
    for (int k = 0; k < DCT_DIAG_CHANNELS; ++k) fprintf(fp, " %s |", channel_names[k]);
    fprintf(fp, "\n|---|---|");
    for (int k = 0; k < DCT_DIAG_CHANNELS; ++k) fprintf(fp, "---|");
    fprintf(fp, "\n");
    for (int p = 0; p < DCT_DIAG_PHASES; ++p) {
        if (isfinite(r->before.event_error_s[p]))
            fprintf(fp, "| %s | %.1f |", phase_names[p], 1e3 * r->before.event_error_s[p]);
        else
            fprintf(fp, "| %s | — (no sync in the record) |", phase_names[p]);
        for (int k = 0; k < DCT_DIAG_CHANNELS; ++k) {
            fprintf(fp, " %.2f -> %.2f%s |", r->before.rms[p][k], r->after.rms[p][k],
                    r->before.flagged[p][k] ? " **!**" : "");
        }
        fprintf(fp, "\n");
    }
    fprintf(fp, "\nbefore -> after (the verdict's hypothesis). **!** = unaligned RMS above 4x the channel's noise "
                "(noise alone gives about 1x). Noise estimates:");
    for (int k = 0; k < DCT_DIAG_CHANNELS; ++k) fprintf(fp, " %s %.2f;", channel_names[k], r->before.noise[k]);
    fprintf(fp, "\n\n## Residual energy by band (from the command on), before -> after\n\n| band |");
    for (int k = 0; k < DCT_DIAG_CHANNELS; ++k) fprintf(fp, " %s |", channel_names[k]);
    fprintf(fp, "\n|---|");
    for (int k = 0; k < DCT_DIAG_CHANNELS; ++k) fprintf(fp, "---|");
    fprintf(fp, "\n");
    for (int b = 0; b < DCT_DIAG_BANDS; ++b) {
        fprintf(fp, "| %s |", band_names[b]);
        for (int k = 0; k < DCT_DIAG_CHANNELS; ++k)
            fprintf(fp, " %.3g -> %.3g |", r->before.band_energy[b][k], r->after.band_energy[b][k]);
        fprintf(fp, "\n");
    }
    fprintf(fp, "\n## Nuisance parameters of the verdict's fit (factor on the nominal value)\n\n| parameter | factor | "
                "range |\n|---|---|---|\n");
    for (int n = 0; n < DCT_DIAG_NUISANCE; ++n) {
        const diag_nuisance_info *ni = diag_nuisance_at(n);
        fprintf(fp, "| %s | %.4f | %.3f .. %.3f |\n", ni->key, r->nuisance[n], 1.0 / ni->max_factor, ni->max_factor);
    }
    fprintf(fp,
            "\n## Candidates (held-out gap by cross-validation over %zu folds)\n\n"
            "| rank | hypothesis | held-out gap | per fold | effect share | evidence (2 log LR) | largest block "
            "share | training gap | class | parameters |\n|---|---|---|---|---|---|---|---|---|---|\n",
            r->folds);
    for (size_t k = 0; k < r->candidate_count; ++k) {
        const dct_diag_candidate *c = &r->candidates[k];
        fprintf(fp, "| %zu | %s | %s |", k + 1, c->name, dct_num(c->heldout_gap, 3).s);
        for (size_t f = 0; f < r->folds; ++f) fprintf(fp, " %s", dct_num(c->fold_gap[f], 2).s);
        fprintf(fp, " | %s | %s | %s%s%s%s | %s | %d |", dct_num(c->effect_share, 3).s, dct_num(c->evidence, 1).s,
                dct_num(c->block_share, 2).s, c->block[0] ? " (" : "", c->block, c->block[0] ? ")" : "",
                dct_num(c->train_gap, 3).s, c->class_id);
        for (unsigned p = 0; p < c->param_count; ++p) fprintf(fp, " %.4g", c->params[p]);
        if (c->channel[0]) fprintf(fp, " (%s)", c->channel);
        fprintf(fp, " |\n");
    }
    fprintf(fp, "\n\u2014 = none: that replay failed, so there is no gap or evidence to show.\n");
}

/// report.md: the verdict and its numbers, then the tables.
static void write_report_md(FILE *fp, const dct_diag_report *r)
{
    const dct_effect_info *ei = dct_effect_find(r->effect);
    fprintf(fp, "# Sim-to-real gap diagnosis\n\n");
    if (r->at_life)
        fprintf(fp, "Replayed with the friction law of the clutch life **%.0f km** (--life-km).\n\n", r->life_km);
    else
        fprintf(fp, "Replayed at the life stage **%s** (from the %s).\n\n", r->stage, r->stage_source);
    fprintf(fp, "**Verdict: %s** (confidence %.2f)%s%s\n\n", r->effect, r->confidence,
            r->same_class[0] ? "; cannot be told apart from: " : "", r->same_class);
    if (!r->holdout) {
        fprintf(fp, "Only one measured shift was given: no hold-out was possible, so the hypotheses were fitted and "
                    "scored on the same shift. A hypothesis with more parameters can then look better than it is; "
                    "give two or more shifts for a held-out answer.\n\n");
    }
    fprintf(fp, "- where: phase **%s**, channel **%s** (the nominal model's largest residual over noise)\n",
            r->where_phase, r->where_channel);
    fprintf(fp,
            "- normalised gap (RMS residual / sensor noise): nominal model %s; nuisance only, held out %s; "
            "the verdict's hypothesis, held out %s\n",
            dct_num(r->gap_before, 2).s, dct_num(r->gap_nuisance, 2).s, dct_num(r->gap_after, 2).s);
    fprintf(fp,
            "- how far: the gap shrinks by %s %% from the nominal model; the effect's own share (nuisance only "
            "-> nuisance + effect) is %s %%\n",
            dct_num(100.0 * r->shrink_fraction, 0).s, dct_num(100.0 * r->effect_share, 0).s);
    fprintf(fp,
            "- the data's floor: recorder noise alone %s; the nuisance-only model predicts a held-out shift %s "
            "worse than it fits its training shifts (standard error over the folds %s)\n",
            dct_num(r->noise_gap, 2).s, dct_num(r->generalisation_excess, 2).s, dct_num(r->scatter_gap, 2).s);
    fprintf(fp, "- nuisance strain: %u parameter(s) held at a bound; widening them: 2 log LR = %s\n",
            r->nuisance_at_bound, dct_num(r->strain_evidence, 1).s);
    if (r->none_moved)
        fprintf(fp, "- the nuisance-only fit moved to a better basin that an effect's re-fit found "
                    "(docs/diagnose.md \"Re-fitted joint fit\")\n");
    if (isfinite(r->shift_time_error_before_s))
        fprintf(fp, "- shift-time error (mean |error| over the synchronised shifts): nominal %.1f ms, fitted %.1f ms\n",
                1e3 * r->shift_time_error_before_s, 1e3 * r->shift_time_error_after_s);
    if (r->unsynchronised_shifts)
        fprintf(fp,
                "- %zu of the %zu measured shifts do not synchronise before their records end: they have no "
                "shift-time error\n",
                r->unsynchronised_shifts, r->shift_count);
    if (ei) {
        fprintf(fp, "- fitted parameters:");
        for (unsigned p = 0; p < r->param_count; ++p)
            fprintf(fp, " %s = %.4g %s;", ei->params[p].key, r->params[p], ei->params[p].unit);
        fprintf(fp, "\n");
    } else if (strcmp(r->effect, "sensor_delay") == 0) {
        fprintf(fp, "- fitted: channel %s lags by %.1f ms\n", r->channel, 1e3 * r->params[0]);
    }
    fprintf(fp, "- shifts: %zu, %zu cross-validation folds, %u replays\n\n![overlay](overlay.png)\n\n", r->shift_count,
            r->folds, r->simulations);
    write_report_tables(fp, r);
}

const char *const dct_diag_result_names[] = {"diagnosis.json", "report.md", "overlay.png", "overlay.dat", NULL};

dct_status dct_diag_write(const dct_model *model, dct_measured *const *shifts, size_t shift_count,
                          const dct_diag_def *def, const dct_diag_report *r, const char *dir, char *err,
                          size_t err_size)
{
    if (dct_mkdirs(dir) != DCT_OK) {
        snprintf(err, err_size, "cannot create %s", dir);
        return DCT_ERR_IO;
    }
    char path[4096];
    dct_status st =
        dct_json_file_write(dct_path_join(path, sizeof path, dir, "diagnosis.json"), diagnosis_json(def, r), 6);
    if (st != DCT_OK) {
        snprintf(err, err_size, st == DCT_ERR_NOMEM ? "out of memory writing %s" : "cannot write %s", path);
        return st;
    }
    st = write_overlay(model, shifts[shift_count - 1], def, r, dir, err, err_size);
    if (st != DCT_OK) return st;
    dct_atomic_file f;
    if (dct_atomic_open(&f, dct_path_join(path, sizeof path, dir, "report.md")) != DCT_OK) {
        snprintf(err, err_size, "cannot write %s", path);
        return DCT_ERR_IO;
    }
    write_report_md(f.fp, r);
    if (dct_atomic_commit(&f) != DCT_OK) {
        snprintf(err, err_size, "cannot write %s", path);
        return DCT_ERR_IO;
    }
    return DCT_OK;
}
