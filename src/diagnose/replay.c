// SPDX-License-Identifier: MIT
/// A measured shift's replay through the model, the recorder-like filters and the noise
/// estimate the diagnosis compares with (docs/diagnose.md "Replay").
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dctcal/sensor.h"
#include "dctcal/trace.h"
#include "diagnose/diag_impl.h"

/// Channels of one shift, on the measured time stamps.

void diag_channels_free(channels *c)
{
    free(c->t);
    for (int k = 0; k < DCT_DIAG_CHANNELS; ++k) free(c->v[k]);
    memset(c, 0, sizeof *c);
}

bool diag_channels_alloc(channels *c, size_t n)
{
    memset(c, 0, sizeof *c);
    c->n = n;
    c->t = malloc(n * sizeof(double));
    bool ok = c->t != NULL;
    for (int k = 0; k < DCT_DIAG_CHANNELS; ++k) {
        c->v[k] = malloc(n * sizeof(double));
        ok = ok && c->v[k];
    }
    if (!ok) diag_channels_free(c);
    return ok;
}

void diag_measured_channels(const dct_measured *m, channels *c)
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

/// The vehicle's recording gains its problem file gives (docs/problem-format.md: the engine's
/// torque over its report, the speed reading over the true speed); 1 without an engine or a vehicle.
static double reported_torque_factor(const dct_model *model)
{
    double f = model->engine_body >= 0 ? model->engine.reported_torque_factor : 1.0;
    return f > 0.0 ? f : 1.0;
}

static double speed_reading_gain(const dct_model *model)
{
    double g = model->vehicle.speed_reading_gain;
    return g > 0.0 ? g : 1.0;
}

dct_status diag_replay_run(const dct_model *model, const dct_measured *m, const dct_effects *fx, dct_fidelity fid,
                           const diag_run_adjust *adj, dct_sim_result *r, char *err, size_t err_size)
{
    if (!(adj && adj->stage) && !m->stage && !m->at_life) { // never the first stage by default
        snprintf(err, err_size, "%s: no life stage to replay at (the sidecar gives none)",
                 m->sidecar_path ? m->sidecar_path : "shift");
        return DCT_ERR_VALUE;
    }
    int odd = dct_model_clutch_by_name(model, "odd", model->off_going_clutch);
    int even = dct_model_clutch_by_name(model, "even", model->on_coming_clutch);
    double t0 = m->time_s[0];
    double *t_rel = malloc(m->sample_count * sizeof(double));
    if (!t_rel) return DCT_ERR_NOMEM;
    for (size_t i = 0; i < m->sample_count; ++i) t_rel[i] = m->time_s[i] - t0;
    dct_replay rp;
    memset(&rp, 0, sizeof rp);
    rp.sample_count = m->sample_count;
    rp.time_s = t_rel;
    if (odd >= 0 && odd < DCT_MAX_REPLAY_CLUTCHES) rp.pressure_cmd_bar[odd] = m->odd_pressure_cmd_bar;
    if (even >= 0 && even < DCT_MAX_REPLAY_CLUTCHES) rp.pressure_cmd_bar[even] = m->even_pressure_cmd_bar;
    double torque_scale = (adj ? adj->engine_torque_scale : 1.0) * reported_torque_factor(model);
    double gain = (adj ? adj->vehicle_speed_gain : 1.0) * speed_reading_gain(model);
    double *torque = NULL;
    if (m->engine_torque_nm && torque_scale != 1.0) {
        torque = malloc(m->sample_count * sizeof(double));
        if (!torque) {
            free(t_rel);
            return DCT_ERR_NOMEM;
        }
        for (size_t i = 0; i < m->sample_count; ++i) torque[i] = torque_scale * m->engine_torque_nm[i];
    }
    rp.engine_torque_nm = torque ? torque : m->engine_torque_nm;
    rp.shift_command_s = m->shift_command_s - t0;
    // A speed sensor's gain error: the car's own speed is the reading over the gain.
    rp.initial_vehicle_speed_kmh = m->vehicle_speed_kmh[0] / gain;
    dct_run_options opt = dct_run_options_default();
    opt.stage = adj && adj->stage ? adj->stage : m->stage;
    if (!(adj && adj->stage) && m->at_life) { // the law of that life, between the stages
        opt.stage = NULL;
        opt.life_km = m->life_km;
    }
    opt.rise_rate_bar_per_s = m->rise_rate_bar_per_s;
    opt.max_pressure_bar = m->max_pressure_bar;
    opt.fidelity = fid;
    opt.replay = &rp;
    opt.wall_time_limit_s = 60.0;
    if (fx) opt.effects = *fx;
    if (adj && isfinite(adj->damping_scale)) opt.damping_scale = adj->damping_scale;
    dct_status st = dct_sim_run(model, &opt, r); // the replay's inputs are read during the run only
    free(torque);
    free(t_rel);
    if (st != DCT_OK) {
        snprintf(err, err_size, "replay of %s failed: %s", m->source_path ? m->source_path : "shift", r->message);
    }
    return st;
}

/// Replays the measured inputs through the model with effects fx; the simulated channels
/// are filtered like the recorder and sampled at the measured times.
dct_status diag_simulate_channels(const dct_model *model, const dct_measured *m, const dct_effects *fx,
                                  dct_fidelity fid, const diag_run_adjust *adj, channels *out, char *err,
                                  size_t err_size)
{
    int odd = dct_model_clutch_by_name(model, "odd", model->off_going_clutch);
    int even = dct_model_clutch_by_name(model, "even", model->on_coming_clutch);
    double t0 = m->time_s[0];
    double gain = (adj ? adj->vehicle_speed_gain : 1.0) * speed_reading_gain(model);
    double *t_rel = malloc(m->sample_count * sizeof(double));
    dct_sim_result *r = dct_sim_result_create();
    if (!t_rel || !r) {
        free(t_rel);
        dct_sim_result_destroy(r);
        return DCT_ERR_NOMEM;
    }
    for (size_t i = 0; i < m->sample_count; ++i) t_rel[i] = m->time_s[i] - t0;
    dct_status st = diag_replay_run(model, m, fx, fid, adj, r, err, err_size);
    dct_trace *rec = NULL;
    if (st == DCT_OK) {
        double cutoff = fmin(model->metrics.sensor_cutoff_hz, 0.3 * m->sample_rate_hz);
        st = dct_sensor_view(r->trace, m->sample_rate_hz, cutoff, &rec);
        if (st != DCT_OK)
            snprintf(err, err_size, "replay of %s failed: the sensor view", m->source_path ? m->source_path : "shift");
    }
    if (st != DCT_OK) {
        dct_sim_result_destroy(r);
        free(t_rel);
        return st;
    }
    if (!diag_channels_alloc(out, m->sample_count)) {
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
    // The vehicle's lagging channel (the problem's `recording`): its sensor shows the value of
    // delay_s ago, so the simulation is read that much earlier there.
    int lagging = (int)model->recording.delay_channel - 1;
    for (size_t i = 0; i < m->sample_count; ++i) {
        out->t[i] = m->time_s[i];
        for (int k = 0; k < DCT_DIAG_CHANNELS; ++k) {
            double lag = k == lagging ? model->recording.delay_s : 0.0;
            out->v[k][i] = dct_trace_interp(rec, (size_t)cols[k], t_rel[i] - lag);
        }
        out->v[5][i] *= gain;
    }
    out->t_command = r->t_command_s + t0;
    free(t_rel);
    out->synchronised = r->synchronised;
    dct_trace_destroy(rec);
    dct_sim_result_destroy(r);
    return DCT_OK;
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

void diag_lowpass2(const double *x, double *y, size_t n, double fs, double f0)
{
    double w = 2.0 * 3.141592653589793 * f0 / fs, alpha = sin(w) / (2.0 * 0.7071), cw = cos(w), a0 = 1.0 + alpha;
    biquad(x, y, n, (1.0 - cw) / 2.0 / a0, (1.0 - cw) / a0, (1.0 - cw) / 2.0 / a0, -2.0 * cw / a0, (1.0 - alpha) / a0);
}

static void highpass(const double *x, double *y, size_t n, double fs, double f0)
{
    double w = 2.0 * 3.141592653589793 * f0 / fs, alpha = sin(w) / (2.0 * 0.7071), cw = cos(w), a0 = 1.0 + alpha;
    biquad(x, y, n, (1.0 + cw) / 2.0 / a0, -(1.0 + cw) / a0, (1.0 + cw) / 2.0 / a0, -2.0 * cw / a0, (1.0 - alpha) / a0);
}

void diag_band_filter(int b, const double *x_in, double *y, size_t n, double fs)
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
double diag_noise_estimate(const channels *m, int k, double t_command)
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
