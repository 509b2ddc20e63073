// SPDX-License-Identifier: MIT
/// Sim-to-real gap diagnosis: residuals by phase and channel, candidate effects fitted
/// with NLopt on training shifts and scored on held-out shifts (docs/diagnose.md).
#include "dctcal/diagnose.h"

#include <math.h>
#include <nlopt.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "base/decimal.h"
#include "dctcal/friction.h"
#include "dctcal/fsutil.h"
#include "dctcal/plot.h"
#include "dctcal/sensor.h"
#include "dctcal/signal.h"
#include "dctcal/trace.h"
#include "diagnose/json_file.h"

static const char *const channel_names[DCT_DIAG_CHANNELS] = {"engine_speed_rpm",       "drum_speed_rpm",
                                                             "odd_hub_speed_rpm",      "even_hub_speed_rpm",
                                                             "output_shaft_speed_rpm", "vehicle_speed_kmh"};
static const char *const phase_names[DCT_DIAG_PHASES] = {"before", "torque", "inertia", "after"};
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
    d.fit_evaluations = 24;
    d.complexity_penalty = 0.02;
    d.none_gap = 13.0; // a ±5 % perturbed plant with no effect gives about 9 (results/blindtest/blindtest.md)
    // The twist-rate gap of a ±5 % plant with no effect stays below 3.2 (600 calibration shifts,
    // seeds other than the blind check's); 5 leaves a margin of 1.5 (docs/diagnose.md).
    d.none_twist_gap = 5.0;
    d.min_shrink = 0.35;
    d.same_class_cosine = 0.9;
    d.threads = 2;
    return d;
}

/* ---- simulated channels at the measured sample times ---- */

/// Channels of one shift, on the measured time stamps.
typedef struct channels {
    size_t n;
    double *t;
    double *v[DCT_DIAG_CHANNELS];
    double t_command;
    bool synchronised;
} channels;

static void channels_free(channels *c)
{
    free(c->t);
    for (int k = 0; k < DCT_DIAG_CHANNELS; ++k) free(c->v[k]);
    memset(c, 0, sizeof *c);
}

static bool channels_alloc(channels *c, size_t n)
{
    memset(c, 0, sizeof *c);
    c->n = n;
    c->t = malloc(n * sizeof(double));
    bool ok = c->t != NULL;
    for (int k = 0; k < DCT_DIAG_CHANNELS; ++k) {
        c->v[k] = malloc(n * sizeof(double));
        ok = ok && c->v[k];
    }
    if (!ok) channels_free(c);
    return ok;
}

static void measured_channels(const dct_measured *m, channels *c)
{
    // Borrowed views: freed by the caller only for simulated channels.
    c->n = m->sample_count;
    c->t = m->time_s;
    c->v[0] = m->engine_speed_rpm;
    c->v[1] = m->drum_speed_rpm;
    c->v[2] = m->odd_hub_speed_rpm;
    c->v[3] = m->even_hub_speed_rpm;
    c->v[4] = m->output_shaft_speed_rpm;
    c->v[5] = m->vehicle_speed_kmh;
    c->t_command = m->shift_command_s;
    c->synchronised = true;
}

/// Replays the measured inputs through the model with effects fx; the simulated channels
/// are filtered like the recorder and sampled at the measured times.
static dct_status simulate_channels(const dct_model *model, const dct_measured *m, const dct_effects *fx,
                                    dct_fidelity fid, channels *out, char *err, size_t err_size)
{
    int odd = dct_model_clutch_by_name(model, "odd", model->off_going_clutch);
    int even = dct_model_clutch_by_name(model, "even", model->on_coming_clutch);
    // The simulation starts at 0: the recording's own clock is shifted to match.
    double t0 = m->time_s[0];
    double *t_rel = malloc(m->sample_count * sizeof(double));
    if (!t_rel) return DCT_ERR_NOMEM;
    for (size_t i = 0; i < m->sample_count; ++i) t_rel[i] = m->time_s[i] - t0;
    dct_replay rp;
    memset(&rp, 0, sizeof rp);
    rp.sample_count = m->sample_count;
    rp.time_s = t_rel;
    if (odd < DCT_MAX_REPLAY_CLUTCHES) rp.pressure_cmd_bar[odd] = m->odd_pressure_cmd_bar;
    if (even < DCT_MAX_REPLAY_CLUTCHES) rp.pressure_cmd_bar[even] = m->even_pressure_cmd_bar;
    rp.engine_torque_nm = m->engine_torque_nm;
    rp.shift_command_s = m->shift_command_s - t0;
    rp.initial_vehicle_speed_kmh = m->vehicle_speed_kmh[0];
    dct_run_options opt = dct_run_options_default();
    opt.stage = m->stage;
    opt.rise_rate_bar_per_s = m->rise_rate_bar_per_s;
    opt.max_pressure_bar = m->max_pressure_bar;
    opt.fidelity = fid;
    opt.replay = &rp;
    opt.wall_time_limit_s = 60.0;
    if (fx) opt.effects = *fx;
    dct_sim_result *r = dct_sim_result_create();
    if (!r) {
        free(t_rel);
        return DCT_ERR_NOMEM;
    }
    dct_status st = dct_sim_run(model, &opt, r);
    dct_trace *rec = NULL;
    if (st == DCT_OK) {
        double cutoff = fmin(model->metrics.sensor_cutoff_hz, 0.3 * m->sample_rate_hz);
        st = dct_sensor_view(r->trace, m->sample_rate_hz, cutoff, &rec);
    }
    if (st != DCT_OK) {
        snprintf(err, err_size, "replay of %s failed: %s", m->source_path ? m->source_path : "shift", r->message);
        dct_sim_result_destroy(r);
        free(t_rel);
        return st;
    }
    if (!channels_alloc(out, m->sample_count)) {
        dct_trace_destroy(rec);
        dct_sim_result_destroy(r);
        free(t_rel);
        return DCT_ERR_NOMEM;
    }
    char names[DCT_DIAG_CHANNELS][96];
    snprintf(names[0], 96, "%s_speed_rpm", model->bodies[model->engine_body].name);
    snprintf(names[1], 96, "%s_speed_rpm", model->bodies[model->clutches[odd].a].name);
    snprintf(names[2], 96, "%s_speed_rpm", model->bodies[model->clutches[odd].b].name);
    snprintf(names[3], 96, "%s_speed_rpm", model->bodies[model->clutches[even].b].name);
    snprintf(names[4], 96, "%s_speed_rpm", model->bodies[dct_model_output_shaft_body(model)].name);
    snprintf(names[5], 96, "vehicle_speed_kmh");
    int cols[DCT_DIAG_CHANNELS];
    for (int k = 0; k < DCT_DIAG_CHANNELS; ++k) cols[k] = dct_trace_column(rec, names[k]);
    for (size_t i = 0; i < m->sample_count; ++i) {
        out->t[i] = m->time_s[i];
        for (int k = 0; k < DCT_DIAG_CHANNELS; ++k) out->v[k][i] = dct_trace_interp(rec, (size_t)cols[k], t_rel[i]);
    }
    out->t_command = r->t_command_s + t0;
    free(t_rel);
    out->synchronised = r->synchronised;
    dct_trace_destroy(rec);
    dct_sim_result_destroy(r);
    return DCT_OK;
}

/* ---- phases, filters, statistics ---- */

/// Phase starts from slip-speed events: [t0, command, off-going slips, on-coming synchronises].
static void phase_events(const channels *c, double starts[DCT_DIAG_PHASES + 1])
{
    double t_end = c->t[c->n - 1];
    starts[0] = c->t[0];
    starts[1] = c->t_command;
    starts[2] = NAN;
    starts[3] = NAN;
    starts[4] = t_end;
    for (size_t i = 0; i < c->n; ++i) {
        if (c->t[i] <= c->t_command) continue;
        if (isnan(starts[2]) && fabs(c->v[1][i] - c->v[2][i]) > 40.0) starts[2] = c->t[i];
        if (!isnan(starts[2]) && c->t[i] > starts[2] + 0.02 && fabs(c->v[1][i] - c->v[3][i]) < 25.0) {
            starts[3] = c->t[i];
            break;
        }
    }
    if (isnan(starts[2])) starts[2] = fmin(c->t_command + 0.1, t_end);
    if (isnan(starts[3])) starts[3] = t_end;
}

/// RBJ biquad (transposed direct form II), run causally over x into y.
static void biquad(const double *x, double *y, size_t n, double b0, double b1, double b2, double a1, double a2)
{
    double z1 = 0.0, z2 = 0.0;
    for (size_t i = 0; i < n; ++i) {
        double out = b0 * x[i] + z1;
        z1 = b1 * x[i] - a1 * out + z2;
        z2 = b2 * x[i] - a2 * out;
        y[i] = out;
    }
}

static void bandpass(const double *x, double *y, size_t n, double fs, double f0, double q)
{
    double w = 2.0 * 3.141592653589793 * f0 / fs, alpha = sin(w) / (2.0 * q), a0 = 1.0 + alpha;
    biquad(x, y, n, alpha / a0, 0.0, -alpha / a0, -2.0 * cos(w) / a0, (1.0 - alpha) / a0);
}

static void lowpass2(const double *x, double *y, size_t n, double fs, double f0)
{
    double w = 2.0 * 3.141592653589793 * f0 / fs, alpha = sin(w) / (2.0 * 0.7071), cw = cos(w), a0 = 1.0 + alpha;
    biquad(x, y, n, (1.0 - cw) / 2.0 / a0, (1.0 - cw) / a0, (1.0 - cw) / 2.0 / a0, -2.0 * cw / a0, (1.0 - alpha) / a0);
}

static void highpass(const double *x, double *y, size_t n, double fs, double f0)
{
    double w = 2.0 * 3.141592653589793 * f0 / fs, alpha = sin(w) / (2.0 * 0.7071), cw = cos(w), a0 = 1.0 + alpha;
    biquad(x, y, n, (1.0 + cw) / 2.0 / a0, -(1.0 + cw) / a0, (1.0 + cw) / 2.0 / a0, -2.0 * cw / a0, (1.0 - alpha) / a0);
}

static void band_filter(int b, const double *x_in, double *y, size_t n, double fs)
{
    // Filters start from rest: remove the first value so a 2000 rpm step is not filtered.
    double *x = malloc((n ? n : 1) * sizeof(double));
    if (!x) {
        for (size_t i = 0; i < n; ++i) y[i] = 0.0;
        return;
    }
    for (size_t i = 0; i < n; ++i) x[i] = x_in[i] - x_in[0];
    if (b == 0)
        bandpass(x, y, n, fs, 4.0, 0.7); // driveline shuffle
    else if (b == 1)
        bandpass(x, y, n, fs, fmin(90.0, 0.35 * fs), 1.0); // firing order at ~2500 rpm
    else
        highpass(x, y, n, fs, fmin(150.0, 0.4 * fs)); // mesh and sensor
    free(x);
}

/// Noise of a measured channel: the second difference of white noise has variance 6 sigma^2;
/// taken before the shift, where the signal is smooth, with a floor for quantisation.
static double noise_estimate(const channels *m, int k, double t_command)
{
    double sum = 0.0;
    long n = 0;
    for (size_t i = 1; i + 1 < m->n && m->t[i + 1] < t_command; ++i) {
        double d2 = m->v[k][i + 1] - 2.0 * m->v[k][i] + m->v[k][i - 1];
        sum += d2 * d2;
        ++n;
    }
    double sigma = n > 5 ? sqrt(sum / (double)n / 6.0) : 1.0;
    double floor_v = k == 5 ? 0.01 : 0.5;
    return fmax(sigma, floor_v);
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

static void compute_stats(const channels *meas, const channels *sim, dct_diag_stats *st)
{
    memset(st, 0, sizeof *st);
    double ms[DCT_DIAG_PHASES + 1], ss[DCT_DIAG_PHASES + 1];
    phase_events(meas, ms);
    phase_events(sim, ss);
    for (int p = 0; p < DCT_DIAG_PHASES; ++p) st->event_error_s[p] = ss[p] - ms[p];
    st->shift_time_error_s = (ss[3] - ss[1]) - (ms[3] - ms[1]);
    for (int k = 0; k < DCT_DIAG_CHANNELS; ++k) st->noise[k] = noise_estimate(meas, k, meas->t_command);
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
        lowpass2(res, low[k], n, fs, fmin(30.0, 0.2 * fs));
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
            band_filter(b, res, filt, m, fs);
            double e = 0.0;
            for (size_t i = 0; i < m; ++i) e += filt[i] * filt[i];
            st->band_energy[b][k] = m ? e / (double)m : 0.0;
            if (b > 0) {
                // Amplitude of each signal in the band (not of their difference): phase-free.
                double es = 0.0, em = 0.0;
                for (size_t i = 0; i < m; ++i) res[i] = sim->v[k][i0 + i];
                band_filter(b, res, filt, m, fs);
                for (size_t i = 0; i < m; ++i) es += filt[i] * filt[i];
                for (size_t i = 0; i < m; ++i) res[i] = meas->v[k][i0 + i];
                band_filter(b, res, filt, m, fs);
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
    measured_channels(m, &meas);
    dct_status st = simulate_channels(model, m, fx, def->fidelity, &sim, err, err_size);
    if (st != DCT_OK) return st;
    compute_stats(&meas, &sim, out);
    channels_free(&sim);
    return DCT_OK;
}

/* ---- candidate fitting ---- */

typedef struct fit_job {
    const dct_model *model;
    dct_measured *const *train;
    size_t train_count;
    const dct_diag_def *def;
    const dct_effect_info *effect; ///< NULL = none
    double params[DCT_EFFECT_MAX_PARAMS];
    double best_gap;
    unsigned evals;
} fit_job;

static void params_to_effects(const dct_effect_info *e, const double *u, dct_effects *fx)
{
    memset(fx, 0, sizeof *fx);
    if (!e) return;
    char spec[64], err[128];
    snprintf(spec, sizeof spec, "%s", e->name);
    dct_effects_apply_spec(spec, fx, NULL, err, sizeof err); // companions (e.g. thermal conductance)
    for (unsigned p = 0; p < e->param_count; ++p) {
        double lo = e->params[p].min, hi = e->params[p].max;
        dct_effect_set(e, p, lo + u[p] * (hi - lo), fx);
    }
}

/// Root-mean-square normalised gap over a set of shifts; *twist (if given) receives the
/// root-mean-square twist-rate gap.
static double gap_over(const dct_model *model, dct_measured *const *shifts, size_t n, const dct_effects *fx,
                       const dct_diag_def *def, double *twist)
{
    double sum = 0.0, sum_tw = 0.0;
    if (twist) *twist = 1e6;
    for (size_t i = 0; i < n; ++i) {
        dct_diag_stats st;
        char err[256];
        if (dct_diag_shift_stats(model, shifts[i], fx, def, &st, err, sizeof err) != DCT_OK) {
            return 1e6; // a failed replay is as bad as it gets
        }
        sum += st.normalised_gap * st.normalised_gap;
        sum_tw += st.twist_gap * st.twist_gap;
    }
    if (twist) *twist = sqrt(sum_tw / (double)n);
    return sqrt(sum / (double)n);
}

static double fit_objective(unsigned n, const double *u, double *grad, void *data)
{
    (void)n;
    (void)grad;
    fit_job *j = data;
    dct_effects fx;
    params_to_effects(j->effect, u, &fx);
    double g = gap_over(j->model, j->train, j->train_count, &fx, j->def, NULL);
    ++j->evals;
    if (g < j->best_gap) {
        j->best_gap = g;
        for (unsigned p = 0; p < n; ++p) j->params[p] = u[p];
    }
    return g;
}

static void run_fit(fit_job *j)
{
    j->best_gap = INFINITY;
    j->evals = 0;
    if (!j->effect) {
        j->best_gap = gap_over(j->model, j->train, j->train_count, NULL, j->def, NULL);
        return;
    }
    unsigned k = j->effect->param_count;
    double u[DCT_EFFECT_MAX_PARAMS] = {0}, lo[DCT_EFFECT_MAX_PARAMS] = {0}, hi[DCT_EFFECT_MAX_PARAMS] = {0};
    for (unsigned p = 0; p < k; ++p) {
        const dct_effect_param *pp = &j->effect->params[p];
        u[p] = (pp->typical - pp->min) / (pp->max - pp->min);
        lo[p] = 0.0;
        hi[p] = 1.0;
    }
    // A coarse look along the first parameter first, so the local fit starts in the right basin.
    double best_u0 = u[0], best = INFINITY;
    for (int s = 0; s < 4; ++s) {
        double trial[DCT_EFFECT_MAX_PARAMS];
        memcpy(trial, u, sizeof trial);
        trial[0] = (s + 0.5) / 4.0;
        double g = fit_objective(k, trial, NULL, j);
        if (g < best) {
            best = g;
            best_u0 = trial[0];
        }
    }
    u[0] = best_u0;
    nlopt_opt o = nlopt_create(k == 1 ? NLOPT_LN_COBYLA : NLOPT_LN_BOBYQA, k);
    if (!o) return;
    nlopt_set_lower_bounds(o, lo);
    nlopt_set_upper_bounds(o, hi);
    nlopt_set_min_objective(o, fit_objective, j);
    nlopt_set_maxeval(o, (int)(j->def->fit_evaluations > 4 ? j->def->fit_evaluations - 4 : 1));
    nlopt_set_xtol_abs1(o, 1e-3);
    double step[DCT_EFFECT_MAX_PARAMS];
    for (unsigned p = 0; p < k; ++p) step[p] = 0.12;
    nlopt_set_initial_step(o, step);
    double f;
    nlopt_optimize(o, u, &f); // the best point is tracked by fit_objective
    nlopt_destroy(o);
}

typedef struct progress_ctx progress_ctx;
static void report_progress(progress_ctx *pc, const char *what);

typedef struct fit_pool {
    fit_job *jobs;
    size_t count, next;
    pthread_mutex_t lock;
    progress_ctx *progress;
} fit_pool;

static void *fit_worker(void *arg)
{
    fit_pool *pool = arg;
    for (;;) {
        pthread_mutex_lock(&pool->lock);
        size_t k = pool->next < pool->count ? pool->next++ : pool->count;
        pthread_mutex_unlock(&pool->lock);
        if (k >= pool->count) return NULL;
        run_fit(&pool->jobs[k]);
        char what[96];
        snprintf(what, sizeof what, "candidate %s fitted", pool->jobs[k].effect ? pool->jobs[k].effect->name : "none");
        report_progress(pool->progress, what);
    }
}

/// Residual signature of an effect: simulated channels with it minus without it, on one shift.
static double *signature(const dct_model *model, const dct_measured *m, const dct_effects *fx, const dct_diag_def *def,
                         size_t *len)
{
    channels a, b;
    char err[256];
    if (simulate_channels(model, m, NULL, def->fidelity, &a, err, sizeof err) != DCT_OK) return NULL;
    if (simulate_channels(model, m, fx, def->fidelity, &b, err, sizeof err) != DCT_OK) {
        channels_free(&a);
        return NULL;
    }
    size_t n = a.n * 5;
    double *sig = malloc(n * sizeof(double));
    for (size_t i = 0; sig && i < a.n; ++i) {
        for (int k = 0; k < 5; ++k) sig[i * 5 + (size_t)k] = b.v[k][i] - a.v[k][i];
    }
    channels_free(&a);
    channels_free(&b);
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

static int cmp_score(const void *a, const void *b)
{
    const dct_diag_candidate *x = a, *y = b;
    return (x->score > y->score) - (x->score < y->score);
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

dct_status dct_diag_check_shift(const dct_model *model, const dct_measured *m, char *err, size_t err_size)
{
    for (int c = 0; c < model->clutch_count; ++c) {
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

/// The shifts split for the diagnosis: with 2 or more, the last third (at least one) is held out.
typedef struct shift_sets {
    dct_measured *const *train;
    dct_measured *const *held;
    size_t train_count, held_count;
} shift_sets;

static shift_sets split_shifts(dct_measured *const *shifts, size_t shift_count, dct_diag_report *out)
{
    out->shift_count = shift_count;
    out->holdout = shift_count >= 2;
    size_t held = out->holdout ? (shift_count + 2) / 3 : 1;
    size_t train = out->holdout ? shift_count - held : 1;
    out->train_count = train;
    out->heldout_count = held;
    return (shift_sets){shifts, out->holdout ? shifts + train : shifts, train, held};
}

/// Every shift passes dct_diag_check_shift and replays, before anything is fitted.
static dct_status check_every_shift(const dct_model *model, dct_measured *const *shifts, size_t shift_count,
                                    const dct_diag_def *def, char *err, size_t err_size)
{
    for (size_t i = 0; i < shift_count; ++i) {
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

/// One fit job per candidate: none, then every candidate effect of the library that the
/// replay can miss. Returns the number of jobs.
static size_t candidate_jobs(const dct_model *model, const shift_sets *s, const dct_diag_def *def,
                             fit_job jobs[DCT_DIAG_MAX_CANDIDATES])
{
    size_t nj = 0;
    jobs[nj++] = (fit_job){model, s->train, s->train_count, def, NULL, {0}, 0, 0};
    for (size_t e = 0; e < dct_effect_count() && nj < DCT_DIAG_MAX_CANDIDATES; ++e) {
        const dct_effect_info *ei = dct_effect_at(e);
        // An effect that acts only through the engine torque is in the recording when the
        // reported torque is replayed: it cannot be what the replay misses.
        bool explained = ei->acts_through_engine_torque && s->train[0]->engine_torque_nm;
        if (ei->candidate && !explained) jobs[nj++] = (fit_job){model, s->train, s->train_count, def, ei, {0}, 0, 0};
    }
    return nj;
}

/// Fits every job, def->threads at a time (at most 8).
static void run_fits(fit_job *jobs, size_t nj, const dct_diag_def *def, progress_ctx *pc)
{
    fit_pool pool = {jobs, nj, 0, PTHREAD_MUTEX_INITIALIZER, pc};
    unsigned nt = def->threads ? def->threads : 1;
    pthread_t th[8];
    unsigned started = 0;
    for (unsigned i = 0; i < nt && i < 8; ++i) {
        if (pthread_create(&th[i], NULL, fit_worker, &pool) == 0) ++started;
    }
    if (started == 0) fit_worker(&pool);
    for (unsigned i = 0; i < started; ++i) pthread_join(th[i], NULL);
}

/// Scores the fitted candidates on the held-out shifts into out->candidates, best first;
/// *gap_none and *twist_none receive the held-out gaps of the nominal model.
static void score_candidates(const dct_model *model, const shift_sets *s, const dct_diag_def *def, const fit_job *jobs,
                             size_t nj, dct_diag_report *out, double *gap_none, double *twist_none)
{
    *gap_none = gap_over(model, s->held, s->held_count, NULL, def, twist_none);
    for (size_t k = 0; k < nj; ++k) {
        dct_diag_candidate *c = &out->candidates[k];
        const dct_effect_info *ei = jobs[k].effect;
        snprintf(c->name, sizeof c->name, "%s", ei ? ei->name : "none");
        c->param_count = ei ? ei->param_count : 0;
        dct_effects fx;
        params_to_effects(ei, jobs[k].params, &fx);
        for (unsigned p = 0; p < c->param_count; ++p) c->params[p] = dct_effect_get(ei, p, &fx);
        c->train_gap = jobs[k].best_gap;
        c->heldout_twist_gap = *twist_none;
        c->heldout_gap = ei ? gap_over(model, s->held, s->held_count, &fx, def, &c->heldout_twist_gap) : *gap_none;
        c->score = c->heldout_gap / fmax(*gap_none, 1e-9) + def->complexity_penalty * c->param_count;
        c->class_id = (int)k;
    }
    out->candidate_count = nj;
    qsort(out->candidates, nj, sizeof out->candidates[0], cmp_score);
}

/// The effects of candidate `name` (effect ei) with the given parameter values; none when
/// ei is NULL.
static void candidate_effects(const dct_effect_info *ei, const char *name, const double *params, unsigned n,
                              dct_effects *fx)
{
    memset(fx, 0, sizeof *fx);
    if (!ei) return;
    char spec[64], e2[128];
    snprintf(spec, sizeof spec, "%.47s", name);
    dct_effects_apply_spec(spec, fx, NULL, e2, sizeof e2); // companions (e.g. thermal conductance)
    for (unsigned p = 0; p < n; ++p) dct_effect_set(ei, p, params[p], fx);
}

/// Candidates whose effect on the signals points the same way as the best one's cannot be
/// told apart: they join its class and out->same_class. *fx_best receives the best
/// candidate's effects; returns its library entry (NULL for none).
static const dct_effect_info *group_same_class(const dct_model *model, const dct_measured *first_train,
                                               const dct_diag_def *def, double gap_none, dct_diag_report *out,
                                               dct_effects *fx_best)
{
    const dct_diag_candidate *best = &out->candidates[0];
    const dct_effect_info *best_info = dct_effect_find(best->name);
    candidate_effects(best_info, best->name, best->params, best->param_count, fx_best);
    size_t sig_len = 0;
    double *sig_best = best_info ? signature(model, first_train, fx_best, def, &sig_len) : NULL;
    int class_of_best = best->class_id;
    size_t pos = 0;
    for (size_t k = 1; k < out->candidate_count && sig_best; ++k) {
        dct_diag_candidate *c = &out->candidates[k];
        const dct_effect_info *ci = dct_effect_find(c->name);
        if (!ci) continue;
        dct_effects fx;
        candidate_effects(ci, c->name, c->params, c->param_count, &fx);
        size_t len = 0;
        double *sig = signature(model, first_train, &fx, def, &len);
        if (sig && len == sig_len) {
            c->signature_cosine = cosine(sig_best, sig, len);
            double shrink_c = 1.0 - c->heldout_gap / fmax(gap_none, 1e-9);
            if (c->signature_cosine >= def->same_class_cosine && shrink_c >= 0.8 * def->min_shrink) {
                c->class_id = class_of_best;
                int w = snprintf(out->same_class + pos, sizeof out->same_class - pos, "%s%s", pos ? ", " : "", c->name);
                if (w > 0) pos += (size_t)w;
            }
        }
        free(sig);
    }
    out->candidates[0].signature_cosine = sig_best ? 1.0 : 0.0;
    free(sig_best);
    return best_info;
}

/// The verdict: none, unknown or the best candidate, with its confidence.
static void decide(const dct_diag_def *def, double gap_none, double twist_none, dct_diag_report *out)
{
    const dct_diag_candidate *best = &out->candidates[0];
    out->gap_before = gap_none;
    out->gap_after = best->heldout_gap;
    out->shrink_fraction = gap_none > 0 ? 1.0 - best->heldout_gap / gap_none : 0.0;
    out->twist_gap_before = twist_none;
    out->twist_gap_after = best->heldout_twist_gap;
    double margin = 1.0;
    for (size_t k = 1; k < out->candidate_count; ++k) {
        if (out->candidates[k].class_id != best->class_id) {
            margin = (out->candidates[k].score - best->score) / fmax(best->score, 1e-9);
            break;
        }
    }
    // None: both the overall gap and the damper twist-rate gap are what noise and the plant
    // tolerance give (the twist catches a gap the overall RMS hides under the tolerance).
    double none_ratio = fmax(gap_none / def->none_gap, twist_none / def->none_twist_gap);
    if (none_ratio < 1.0) {
        snprintf(out->effect, sizeof out->effect, "none");
        out->confidence = fmin(1.0, fmax(0.0, 1.0 - none_ratio) + 0.5);
        out->gap_after = gap_none;
        out->twist_gap_after = twist_none;
        out->shrink_fraction = 0.0;
    } else if (strcmp(best->name, "none") == 0 || out->shrink_fraction < def->min_shrink) {
        snprintf(out->effect, sizeof out->effect, "unknown");
        out->confidence = fmin(1.0, fmax(0.0, 1.0 - out->shrink_fraction / def->min_shrink));
    } else {
        snprintf(out->effect, sizeof out->effect, "%.47s", best->name);
        out->param_count = best->param_count;
        memcpy(out->params, best->params, sizeof out->params);
        out->confidence = fmin(1.0, fmax(0.0, out->shrink_fraction)) * (1.0 - exp(-margin / 0.1));
    }
    if (strcmp(out->effect, "none") == 0 || strcmp(out->effect, "unknown") == 0) {
        out->same_class[0] = '\0'; // a class is only named with an effect
    }
}

/// Where the nominal model departs most, the before/after statistics of the first held-out
/// shift, and the held-out shift-time errors, without and with fx_after (the verdict's effects).
static void held_out_statistics(const dct_model *model, const shift_sets *s, const dct_diag_def *def,
                                const dct_effects *fx_after, dct_diag_report *out, char *err, size_t err_size)
{
    dct_diag_shift_stats(model, s->held[0], NULL, def, &out->before, err, err_size);
    dct_diag_shift_stats(model, s->held[0], fx_after, def, &out->after, err, err_size);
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
    double e_before = 0.0, e_after = 0.0;
    const size_t held = s->held_count;
    for (size_t i = 0; i < held; ++i) {
        dct_diag_stats a, b;
        if (dct_diag_shift_stats(model, s->held[i], NULL, def, &a, err, err_size) == DCT_OK &&
            dct_diag_shift_stats(model, s->held[i], fx_after, def, &b, err, err_size) == DCT_OK) {
            e_before += fabs(a.shift_time_error_s) / (double)held;
            e_after += fabs(b.shift_time_error_s) / (double)held;
        }
    }
    out->shift_time_error_before_s = e_before;
    out->shift_time_error_after_s = e_after;
}

dct_status dct_diagnose(const dct_model *model, dct_measured *const *shifts, size_t shift_count,
                        const dct_diag_def *def, dct_diag_report *out, char *err, size_t err_size)
{
    memset(out, 0, sizeof *out);
    if (shift_count == 0 || !model->shift.present) {
        snprintf(err, err_size, "no measured shift, or the problem has no shift");
        return DCT_ERR_VALUE;
    }
    const shift_sets sets = split_shifts(shifts, shift_count, out);
    dct_status st = check_every_shift(model, shifts, shift_count, def, err, err_size);
    if (st != DCT_OK) return st;
    fit_job jobs[DCT_DIAG_MAX_CANDIDATES];
    size_t nj = candidate_jobs(model, &sets, def, jobs);
    progress_ctx pc = {def, PTHREAD_MUTEX_INITIALIZER, 0, (unsigned)nj + 2};
    report_progress(&pc, "every shift replays");
    run_fits(jobs, nj, def, &pc);

    double gap_none, twist_none;
    score_candidates(model, &sets, def, jobs, nj, out, &gap_none, &twist_none);
    dct_effects fx_best;
    const dct_effect_info *best_info = group_same_class(model, sets.train[0], def, gap_none, out, &fx_best);
    decide(def, gap_none, twist_none, out);
    dct_effects fx_after;
    memset(&fx_after, 0, sizeof fx_after);
    if (best_info && strcmp(out->effect, out->candidates[0].name) == 0) fx_after = fx_best;
    held_out_statistics(model, &sets, def, &fx_after, out, err, err_size);
    report_progress(&pc, "held-out shifts scored");
    return DCT_OK;
}

/* ---- report ---- */

/// diagnosis.json (docs/diagnose.md): the verdict, the gaps and the ranking; NULL when
/// memory runs out.
static json_t *diagnosis_json(const dct_diag_report *r)
{
    json_t *root = json_object(), *where = json_object(), *params = json_object(), *ranking = json_array();
    int ok = dct_json_set(where, "phase", dct_json_text(r->where_phase));
    ok &= dct_json_set(where, "channel", dct_json_text(r->where_channel));
    const dct_effect_info *ei = dct_effect_find(r->effect);
    for (unsigned p = 0; ei && p < r->param_count; ++p) {
        ok &= dct_json_set(params, ei->params[p].key, dct_json_real(r->params[p], 6));
    }
    for (size_t k = 0; k < r->candidate_count; ++k) {
        const dct_diag_candidate *c = &r->candidates[k];
        json_t *row = json_object(), *values = json_array();
        ok &= dct_json_set(row, "effect", dct_json_text(c->name));
        ok &= dct_json_set(row, "score", dct_json_real(c->score, 6));
        ok &= dct_json_set(row, "train_gap", dct_json_real(c->train_gap, 6));
        ok &= dct_json_set(row, "heldout_gap", dct_json_real(c->heldout_gap, 6));
        ok &= dct_json_set(row, "class", json_integer(c->class_id));
        ok &= dct_json_set(row, "signature_cosine", dct_json_real(c->signature_cosine, 4));
        for (unsigned p = 0; p < c->param_count; ++p)
            ok &= json_array_append_new(values, dct_json_real(c->params[p], 6)) == 0;
        ok &= dct_json_set(row, "parameters", values);
        ok &= json_array_append_new(ranking, row) == 0;
    }
    ok &= dct_json_set(root, "where", where);
    ok &= dct_json_set(root, "effect", dct_json_text(r->effect));
    ok &= dct_json_set(root, "same_class", dct_json_text(r->same_class));
    ok &= dct_json_set(root, "confidence", dct_json_real(r->confidence, 4));
    ok &= dct_json_set(root, "parameters", params);
    ok &= dct_json_set(root, "gap_before", dct_json_real(r->gap_before, 6));
    ok &= dct_json_set(root, "gap_after", dct_json_real(r->gap_after, 6));
    ok &= dct_json_set(root, "shrink_fraction", dct_json_real(r->shrink_fraction, 6));
    ok &= dct_json_set(root, "twist_gap_before", dct_json_real(r->twist_gap_before, 6));
    ok &= dct_json_set(root, "twist_gap_after", dct_json_real(r->twist_gap_after, 6));
    ok &= dct_json_set(root, "shift_time_error_before_s", dct_json_real(r->shift_time_error_before_s, 6));
    ok &= dct_json_set(root, "shift_time_error_after_s", dct_json_real(r->shift_time_error_after_s, 6));
    ok &= dct_json_set(root, "shifts", json_integer((json_int_t)r->shift_count));
    ok &= dct_json_set(root, "training_shifts", json_integer((json_int_t)r->train_count));
    ok &= dct_json_set(root, "heldout_shifts", json_integer((json_int_t)r->heldout_count));
    ok &= dct_json_set(root, "holdout", json_boolean(r->holdout));
    ok &= dct_json_set(root, "ranking", ranking);
    if (!ok) {
        json_decref(root);
        return NULL;
    }
    return root;
}

/// overlay.dat and overlay.png: measured, nominal and with the verdict's effect, on the first
/// held-out shift. The picture is optional: without gnuplot the report is still written.
static void write_overlay(const dct_model *model, const dct_measured *m, const dct_diag_def *def,
                          const dct_diag_report *r, const char *dir, char *err, size_t err_size)
{
    const dct_effect_info *ei = dct_effect_find(r->effect);
    channels sim0, sim1;
    dct_effects fx;
    candidate_effects(ei, r->effect, r->params, r->param_count, &fx);
    bool have = simulate_channels(model, m, NULL, def->fidelity, &sim0, err, err_size) == DCT_OK;
    bool have1 = have && simulate_channels(model, m, &fx, def->fidelity, &sim1, err, err_size) == DCT_OK;
    if (have1) {
        char dat[4096];
        dct_atomic_file f;
        if (dct_atomic_open(&f, dct_path_join(dat, sizeof dat, dir, "overlay.dat")) == DCT_OK) {
            for (size_t i = 0; i < m->sample_count; ++i) {
                fprintf(f.fp, "%.6f %.3f %.3f %.3f %.3f %.3f %.3f\n", m->time_s[i], m->drum_speed_rpm[i],
                        m->even_hub_speed_rpm[i], sim0.v[1][i], sim0.v[3][i], sim1.v[1][i], sim1.v[3][i]);
            }
            dct_atomic_commit(&f);
        }
        dct_plot *p = dct_plot_create(1100, 700);
        if (p) {
            char title[256];
            snprintf(title, sizeof title, "measured vs simulated (first held-out shift): nominal and with %s",
                     r->effect);
            dct_plot_cmd(p,
                         "set title %s\nset xlabel 'time (s)'\nset ylabel 'speed (rpm)'\nset key below\nset grid\n"
                         "plot 'overlay.dat' u 1:2 w l lw 2 lc rgb '#1f77b4' t 'drum measured', '' u 1:4 w l dt 2 lc "
                         "rgb '#1f77b4' t 'drum nominal',"
                         " '' u 1:6 w l lc rgb '#17becf' t 'drum with effect', '' u 1:3 w l lw 2 lc rgb '#d62728' t "
                         "'even hub measured',"
                         " '' u 1:5 w l dt 2 lc rgb '#d62728' t 'even hub nominal', '' u 1:7 w l lc rgb '#ff7f0e' t "
                         "'even hub with effect'\n",
                         dct_plot_label(p, title));
            dct_plot_run(p, dir, "overlay.png", err, err_size);
            dct_plot_destroy(p);
        }
        channels_free(&sim1);
    }
    if (have) channels_free(&sim0);
}

/// report.md's tables: the residual by phase and by band of the first held-out shift
/// (nominal model) and the candidates.
static void write_report_tables(FILE *fp, const dct_diag_def *def, const dct_diag_report *r)
{
    fprintf(fp, "## Residual by phase (first held-out shift, nominal model, aligned at the phase events)\n\n| phase | "
                "start error (ms) |");
    for (int k = 0; k < DCT_DIAG_CHANNELS; ++k) fprintf(fp, " %s |", channel_names[k]);
    fprintf(fp, "\n|---|---|");
    for (int k = 0; k < DCT_DIAG_CHANNELS; ++k) fprintf(fp, "---|");
    fprintf(fp, "\n");
    for (int p = 0; p < DCT_DIAG_PHASES; ++p) {
        fprintf(fp, "| %s | %.1f |", phase_names[p], 1e3 * r->before.event_error_s[p]);
        for (int k = 0; k < DCT_DIAG_CHANNELS; ++k) {
            fprintf(fp, " %.2f%s |", r->before.rms[p][k], r->before.flagged[p][k] ? " **!**" : "");
        }
        fprintf(fp, "\n");
    }
    fprintf(fp, "\n**!** = unaligned RMS above 4x the channel's noise (noise alone gives about 1x). Noise estimates:");
    for (int k = 0; k < DCT_DIAG_CHANNELS; ++k) fprintf(fp, " %s %.2f;", channel_names[k], r->before.noise[k]);
    fprintf(fp, "\n\n## Residual energy by band (nominal model, from the command on)\n\n| band |");
    for (int k = 0; k < DCT_DIAG_CHANNELS; ++k) fprintf(fp, " %s |", channel_names[k]);
    fprintf(fp, "\n|---|");
    for (int k = 0; k < DCT_DIAG_CHANNELS; ++k) fprintf(fp, "---|");
    fprintf(fp, "\n");
    for (int b = 0; b < DCT_DIAG_BANDS; ++b) {
        fprintf(fp, "| %s |", band_names[b]);
        for (int k = 0; k < DCT_DIAG_CHANNELS; ++k) fprintf(fp, " %.3g |", r->before.band_energy[b][k]);
        fprintf(fp, "\n");
    }
    fprintf(fp,
            "\n## Candidates (score = held-out gap / nominal gap + %.2f per parameter)\n\n"
            "| rank | effect | score | training gap | held-out gap | class | signature cosine | parameters |\n"
            "|---|---|---|---|---|---|---|---|\n",
            def->complexity_penalty);
    for (size_t k = 0; k < r->candidate_count; ++k) {
        const dct_diag_candidate *c = &r->candidates[k];
        fprintf(fp, "| %zu | %s | %.4f | %.3f | %.3f | %d | %.3f |", k + 1, c->name, c->score, c->train_gap,
                c->heldout_gap, c->class_id, c->signature_cosine);
        for (unsigned p = 0; p < c->param_count; ++p) fprintf(fp, " %.4g", c->params[p]);
        fprintf(fp, " |\n");
    }
}

/// report.md: the verdict and its numbers, then the tables.
static void write_report_md(FILE *fp, const dct_diag_def *def, const dct_diag_report *r)
{
    const dct_effect_info *ei = dct_effect_find(r->effect);
    fprintf(fp, "# Sim-to-real gap diagnosis\n\n");
    fprintf(fp, "**Verdict: %s** (confidence %.2f)%s%s\n\n", r->effect, r->confidence,
            r->same_class[0] ? "; cannot be told apart from: " : "", r->same_class);
    if (!r->holdout) {
        fprintf(fp, "Only one measured shift was given: no hold-out was possible, so the candidates were fitted and "
                    "scored on the same shift. A candidate with more parameters can then look better than it is; "
                    "give two or more shifts for a held-out answer.\n\n");
    }
    fprintf(fp, "- where: phase **%s**, channel **%s**\n", r->where_phase, r->where_channel);
    fprintf(fp, "- normalised gap (held-out, RMS residual / sensor noise): before %.2f, after %.2f, shrink %.0f %%\n",
            r->gap_before, r->gap_after, 100.0 * r->shrink_fraction);
    fprintf(fp,
            "- damper twist-rate gap (held-out, engine - drum speed residual / its noise): before %.2f, after %.2f "
            "(none below %.1f)\n",
            r->twist_gap_before, r->twist_gap_after, def->none_twist_gap);
    fprintf(fp, "- shift-time error (held-out mean |error|): before %.1f ms, after %.1f ms\n",
            1e3 * r->shift_time_error_before_s, 1e3 * r->shift_time_error_after_s);
    if (ei) {
        fprintf(fp, "- fitted parameters:");
        for (unsigned p = 0; p < r->param_count; ++p)
            fprintf(fp, " %s = %.4g %s;", ei->params[p].key, r->params[p], ei->params[p].unit);
        fprintf(fp, "\n");
    }
    fprintf(fp, "- shifts: %zu (%zu training, %zu held out)\n\n![overlay](overlay.png)\n\n", r->shift_count,
            r->train_count, r->heldout_count);
    write_report_tables(fp, def, r);
}

dct_status dct_diag_write(const dct_model *model, dct_measured *const *shifts, size_t shift_count,
                          const dct_diag_def *def, const dct_diag_report *r, const char *dir, char *err,
                          size_t err_size)
{
    (void)shift_count;
    if (dct_mkdirs(dir) != DCT_OK) {
        snprintf(err, err_size, "cannot create %s", dir);
        return DCT_ERR_IO;
    }
    char path[4096];
    dct_status st = dct_json_file_write(dct_path_join(path, sizeof path, dir, "diagnosis.json"), diagnosis_json(r), 6);
    if (st != DCT_OK) {
        snprintf(err, err_size, st == DCT_ERR_NOMEM ? "out of memory writing %s" : "cannot write %s", path);
        return st;
    }
    write_overlay(model, r->holdout ? shifts[r->train_count] : shifts[0], def, r, dir, err, err_size);
    dct_atomic_file f;
    if (dct_atomic_open(&f, dct_path_join(path, sizeof path, dir, "report.md")) != DCT_OK) {
        snprintf(err, err_size, "cannot write %s", path);
        return DCT_ERR_IO;
    }
    write_report_md(f.fp, def, r);
    if (dct_atomic_commit(&f) != DCT_OK) {
        snprintf(err, err_size, "cannot write %s", path);
        return DCT_ERR_IO;
    }
    return DCT_OK;
}
