// SPDX-License-Identifier: MIT
/// dctcal synth: the plant (with effects) recorded like a vehicle data recorder.
#include "dctcal/synth.h"
#include "diagnose/rng.h"

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dctcal/fsutil.h"
#include "dctcal/interp.h"
#include "dctcal/model.h"
#include "dctcal/sensor.h"
#include "dctcal/trace.h"
#include "diagnose/json_file.h"
#include "diagnose/variant_json.h"

dct_synth_def dct_synth_def_default(void)
{
    dct_synth_def d;
    memset(&d, 0, sizeof d);
    d.rise_rate_bar_per_s = NAN;
    d.max_pressure_bar = NAN;
    d.life_km = NAN;
    d.noise_rpm = 2.0;
    d.sample_hz = 500.0;
    d.seed = 1;
    d.fidelity = DCT_FIDELITY_FULL;
    d.control = DCT_SHIFT_CONTROL_COUNT;
    return d;
}

static double uniform01(uint64_t *s)
{
    return ((double)(diag_rng_next(s) >> 11) + 0.5) / 9007199254740992.0;
}

static double gaussian(uint64_t *s)
{
    double u1 = uniform01(s), u2 = uniform01(s);
    return sqrt(-2.0 * log(u1)) * cos(6.283185307179586 * u2);
}

enum {
    CH_COUNT = 12
};
static const char *const channel_names[CH_COUNT] = {"time_s",
                                                    "engine_speed_rpm",
                                                    "drum_speed_rpm",
                                                    "odd_hub_speed_rpm",
                                                    "even_hub_speed_rpm",
                                                    "odd_pressure_cmd_bar",
                                                    "even_pressure_cmd_bar",
                                                    "output_shaft_speed_rpm",
                                                    "vehicle_speed_kmh",
                                                    "odd_pressure_bar",
                                                    "even_pressure_bar",
                                                    "engine_torque_Nm"};

/// The problem at problem_path, its inertias and stiffnesses perturbed by def->perturb_fraction
/// (a slightly different car from the nominal model: no diagnosis fits it exactly), and its
/// model, and the nominal car's model in *nominal_out (the one the TCU was calibrated on; NULL
/// when nothing is perturbed). def->control, unless COUNT, replaces the shift's control mode of
/// both (the TCU runs one mode on the car and on its model). *rng advances by one draw per
/// perturbed value.
static dct_status load_plant(const char *problem_path, const dct_synth_def *def, uint64_t *rng, dct_problem **p_out,
                             dct_model **m_out, dct_model **nominal_out, char *err, size_t err_size)
{
    *nominal_out = NULL;
    dct_problem *p = NULL;
    dct_problem_error perr;
    if (dct_problem_load(problem_path, &p, &perr) != DCT_OK) {
        snprintf(err, err_size, "%s", perr.message);
        return DCT_ERR_PARSE;
    }
    if (!p->shift || !p->engine || !p->vehicle) {
        snprintf(err, err_size, "%s: synth needs a shift, an engine and a vehicle", problem_path);
        dct_problem_free(p);
        return DCT_ERR_VALUE;
    }
    if (def->control != DCT_SHIFT_CONTROL_COUNT) {
        p->shift->control = def->control;
    }
    char msg[256];
    const dct_plant_variant *v = def->variant;
    if (v && (def->perturb_fraction > 0.0 || v->body_count != p->body_count || v->shaft_count != p->shaft_count ||
              v->mesh_count != p->mesh_count || v->friction_count != p->friction_count)) {
        snprintf(err, err_size, "%s: %s", problem_path,
                 def->perturb_fraction > 0.0 ? "a foreign plant variant and --perturb exclude each other"
                                             : "the plant variant was made for a problem of another layout");
        dct_problem_free(p);
        return DCT_ERR_VALUE;
    }
    if (def->perturb_fraction > 0.0 || v) {
        *nominal_out = dct_model_create(p, msg, sizeof msg);
        if (!*nominal_out) {
            snprintf(err, err_size, "%s: %s", problem_path, msg);
            dct_problem_free(p);
            return DCT_ERR_VALUE;
        }
        if (v) dct_plant_variant_apply(v, p); // its own stream: the noise seed's draws stay as they are
        for (unsigned i = 0; i < p->body_count && !v; ++i) {
            p->bodies[i].inertia_kgm2 *= 1.0 + def->perturb_fraction * (2.0 * uniform01(rng) - 1.0);
        }
        for (unsigned i = 0; i < p->shaft_count && !v; ++i) {
            p->shafts[i].stiffness_nm_per_rad *= 1.0 + def->perturb_fraction * (2.0 * uniform01(rng) - 1.0);
        }
    }
    dct_model *m = dct_model_create(p, msg, sizeof msg);
    if (!m) {
        snprintf(err, err_size, "%s: %s", problem_path, msg);
        dct_model_destroy(*nominal_out);
        *nominal_out = NULL;
        dct_problem_free(p);
        return DCT_ERR_VALUE;
    }
    *p_out = p;
    *m_out = m;
    return DCT_OK;
}

/// Simulates the shift into r and records it like a data recorder into *rec.
static dct_status simulate_recording(const dct_model *m, const dct_model *nominal, const dct_problem *p,
                                     const dct_synth_def *def, dct_sim_result *r, dct_trace **rec, char *err,
                                     size_t err_size)
{
    dct_run_options opt = dct_run_options_default();
    opt.tcu_model = nominal;
    opt.stage = def->stage;
    opt.life_km = def->life_km;
    opt.rise_rate_bar_per_s = def->rise_rate_bar_per_s;
    opt.max_pressure_bar = def->max_pressure_bar;
    opt.fidelity = def->fidelity;
    opt.effects = def->effects;
    if (def->variant) dct_plant_variant_run_options(def->variant, &opt);
    dct_status st = dct_sim_run(m, &opt, r);
    if (st != DCT_OK) {
        snprintf(err, err_size, "simulation failed: %s", r->message);
    } else if (isnan(r->t_command_s)) {
        snprintf(err, err_size, "the shift command never came");
        st = DCT_ERR_NOT_SYNCED;
    } else {
        double cutoff_hz = def->variant ? def->variant->recorder_cutoff_hz : p->metrics.sensor_cutoff_hz;
        double cutoff = fmin(cutoff_hz, 0.3 * def->sample_hz);
        st = dct_sensor_view(r->trace, def->sample_hz, cutoff, rec);
        if (st != DCT_OK)
            snprintf(err, err_size, "sensor view failed (sample %g Hz, cutoff %g Hz)", def->sample_hz, cutoff);
    }
    return st;
}

/// The recording's column of each measured-format channel (channel_names order).
static void recording_columns(const dct_model *m, const dct_trace *rec, int cols[CH_COUNT])
{
    int odd = dct_model_clutch_by_name(m, "odd", m->off_going_clutch),
        even = dct_model_clutch_by_name(m, "even", m->on_coming_clutch);
    char col_names[CH_COUNT][96];
    snprintf(col_names[1], 96, "%s_speed_rpm", m->bodies[m->engine_body].name);
    snprintf(col_names[2], 96, "%s_speed_rpm", m->bodies[m->clutches[odd].a].name);
    snprintf(col_names[3], 96, "%s_speed_rpm", m->bodies[m->clutches[odd].b].name);
    snprintf(col_names[4], 96, "%s_speed_rpm", m->bodies[m->clutches[even].b].name);
    snprintf(col_names[5], 96, "%s_pressure_cmd_bar", m->clutches[odd].name);
    snprintf(col_names[6], 96, "%s_pressure_cmd_bar", m->clutches[even].name);
    snprintf(col_names[7], 96, "%s_speed_rpm", m->bodies[dct_model_output_shaft_body(m)].name);
    snprintf(col_names[8], 96, "vehicle_speed_kmh");
    snprintf(col_names[9], 96, "%s_pressure_bar", m->clutches[odd].name);
    snprintf(col_names[10], 96, "%s_pressure_bar", m->clutches[even].name);
    snprintf(col_names[11], 96, "engine_torque_nm");
    cols[0] = 0;
    for (int k = 1; k < CH_COUNT; ++k) cols[k] = dct_trace_column(rec, col_names[k]);
}

/// The variant's sensors on the recording (docs/blindtest.md): a further first-order digital
/// low-pass on the speed channels (bilinear, K = tan(pi fc / fs), starting in steady state), the
/// speed-sensor gains and the engine's torque-report gain. Changes rec in place.
static void variant_sensors(dct_trace *rec, const int cols[CH_COUNT], const dct_plant_variant *v, double sample_hz)
{
    static const int speed_channel[DCT_VARIANT_SPEED_COUNT] = {1, 2, 3, 4, 7, 8};
    const size_t nc = rec->column_count;
    for (int g = 0; g < DCT_VARIANT_SPEED_COUNT; ++g) {
        int c = cols[speed_channel[g]];
        bool seen = false; // a column two channels share is processed once
        for (int h = 0; h < g; ++h) seen = seen || cols[speed_channel[h]] == c;
        if (c < 0 || seen) continue;
        double *x = rec->values + c;
        if (v->extra_filter_hz > 0.0 && v->extra_filter_hz < 0.4 * sample_hz && rec->row_count > 0) {
            double k = tan(3.141592653589793 * v->extra_filter_hz / sample_hz), prev_in = x[0], prev_out = x[0];
            for (size_t i = 0; i < rec->row_count; ++i) {
                double in = x[i * nc];
                prev_out = (k * (in + prev_in) - (k - 1.0) * prev_out) / (k + 1.0);
                prev_in = in;
                x[i * nc] = prev_out;
            }
        }
        for (size_t i = 0; i < rec->row_count; ++i) x[i * nc] *= v->speed_gain[g];
    }
    if (cols[11] >= 0) {
        for (size_t i = 0; i < rec->row_count; ++i) rec->values[i * nc + (size_t)cols[11]] *= v->torque_report_gain;
    }
}

/// A value at a sensor's resolution q (0 = exact).
static double quantise(double value, double q)
{
    return q > 0.0 ? q * round(value / q) : value;
}

/// The data rows of PREFIX.csv: sensor offset, noise and the torque held on its bus; false
/// when a value is not finite (a recording has no inf or nan).
static bool write_rows(FILE *fp, const dct_trace *rec, const int cols[CH_COUNT], const dct_synth_def *def,
                       uint64_t *rng)
{
    double bus_s = 0.01, held_torque = 0.0, next_bus = -1.0;
    const double speed_q = def->variant ? def->variant->speed_quantum_rpm : 0.0,
                 torque_q = def->variant ? def->variant->torque_quantum_nm : 0.0;
    bool non_finite = false;
    for (size_t i = 0; i < rec->row_count; ++i) {
        double t = dct_trace_at(rec, i, 0);
        fprintf(fp, "%.9f", t);
        for (int k = 1; k < CH_COUNT; ++k) {
            double v;
            if (def->sensor_offset.channel[0] && strcmp(channel_names[k], def->sensor_offset.channel) == 0) {
                v = dct_trace_interp(rec, (size_t)cols[k], t - def->sensor_offset.offset_s); // this channel lags
            } else {
                v = dct_trace_at(rec, i, (size_t)cols[k]);
            }
            if (k == 11) {
                // The engine controller reports its torque on a 10 ms bus: held between messages.
                if (t >= next_bus) {
                    held_torque = quantise(v, torque_q);
                    next_bus = (next_bus < 0 ? t : next_bus) + bus_s;
                }
                v = held_torque;
            } else if (k <= 4 || k == 7) {
                v = quantise(v + def->noise_rpm * gaussian(rng), speed_q);
            } else if (k == 8) {
                v += 0.01 * def->noise_rpm * gaussian(rng);
            } else if (k >= 9) {
                v += (def->noise_rpm > 0 ? 0.01 : 0.0) * gaussian(rng);
            }
            non_finite = non_finite || !isfinite(v);
            fprintf(fp, ",%.6f", v);
        }
        fprintf(fp, "\n");
    }
    return !non_finite;
}

/// The vehicle's own recording gains from its problem file (docs/problem-format.md): the speed
/// reading times vehicle.speed_reading_gain, the reported torque over engine.reported_torque_factor.
static void problem_sensors(const dct_model *m, dct_trace *rec, const int cols[CH_COUNT])
{
    const size_t nc = rec->column_count;
    double gain = m->vehicle.speed_reading_gain > 0.0 ? m->vehicle.speed_reading_gain : 1.0;
    double report =
        m->engine_body >= 0 && m->engine.reported_torque_factor > 0.0 ? m->engine.reported_torque_factor : 1.0;
    for (size_t i = 0; cols[8] >= 0 && gain != 1.0 && i < rec->row_count; ++i)
        rec->values[i * nc + (size_t)cols[8]] *= gain;
    for (size_t i = 0; cols[11] >= 0 && report != 1.0 && i < rec->row_count; ++i)
        rec->values[i * nc + (size_t)cols[11]] /= report;
    // The lagging channel (`recording`): each sample shows the value of delay_s before it.
    static const int speed_channel[DCT_RECORDING_CHANNEL_COUNT] = {-1, 1, 2, 3, 4, 7, 8};
    int lagging = speed_channel[m->recording.delay_channel];
    if (lagging < 0 || cols[lagging] < 0 || m->recording.delay_s <= 0.0 || rec->row_count < 2) return;
    size_t c = (size_t)cols[lagging];
    double *t = malloc(rec->row_count * sizeof *t), *x = malloc(rec->row_count * sizeof *x);
    for (size_t i = 0; t && x && i < rec->row_count; ++i) {
        t[i] = rec->values[i * nc];
        x[i] = rec->values[i * nc + c];
    }
    for (size_t i = 0; t && x && i < rec->row_count; ++i)
        rec->values[i * nc + c] = dct_interp1(t, x, rec->row_count, t[i] - m->recording.delay_s);
    free(t);
    free(x);
}

/// PREFIX.csv: the recording in the measured-shift format.
static dct_status write_csv(const dct_model *m, dct_trace *rec, const dct_synth_def *def, uint64_t *rng,
                            const char *prefix, char *err, size_t err_size)
{
    int cols[CH_COUNT];
    recording_columns(m, rec, cols);
    problem_sensors(m, rec, cols);
    if (def->variant) variant_sensors(rec, cols, def->variant, def->sample_hz);
    char path[4096];
    snprintf(path, sizeof path, "%s.csv", prefix);
    dct_atomic_file f;
    if (dct_atomic_open(&f, path) != DCT_OK) {
        snprintf(err, err_size, "cannot write %s", path);
        return DCT_ERR_IO;
    }
    for (int k = 0; k < CH_COUNT; ++k) fprintf(f.fp, "%s%s", k ? "," : "", channel_names[k]);
    fprintf(f.fp, "\n");
    if (!write_rows(f.fp, rec, cols, def, rng)) {
        dct_atomic_abort(&f);
        snprintf(err, err_size, "the simulated recording holds a value that is not finite: %s not written", path);
        return DCT_ERR_SOLVER;
    }
    if (dct_atomic_commit(&f) != DCT_OK) {
        snprintf(err, err_size, "cannot write %s", path);
        return DCT_ERR_IO;
    }
    return DCT_OK;
}

/// The fewest significant digits (1..17) that read back as exactly v.
static int shortest_digits(double v)
{
    char text[40];
    for (int p = 1; p < 17; ++p) {
        snprintf(text, sizeof text, "%.*g", p, v);
        if (strtod(text, NULL) == v) return p;
    }
    return 17;
}

/// The stage the sidecar names: the one given, or the stage whose life range holds life_km.
static const char *sidecar_stage(const dct_problem *p, const dct_synth_def *def)
{
    const dct_friction_def *fd = &p->frictions[0];
    if (!isnan(def->life_km)) {
        for (unsigned s = 0; s < fd->stage_count; ++s) {
            const dct_friction_stage_def *st = &fd->stages[s];
            if (def->life_km >= st->life_start_km && def->life_km <= st->life_end_km) return st->name;
        }
    }
    return def->stage ? def->stage : fd->stages[0].name;
}

/// PREFIX.json, the sidecar. A non-finite value becomes null, which the measured-shift reader
/// refuses.
static dct_status write_sidecar(const dct_problem *p, const dct_synth_def *def, const dct_sim_result *r,
                                const char *prefix, char *err, size_t err_size)
{
    const double command_s = round(r->t_command_s * 1e6) / 1e6; // to the microsecond, as before
    json_t *root = json_object();
    int ok = dct_json_set(root, "stage", dct_json_text(sidecar_stage(p, def)));
    ok &= dct_json_set(root, "rise_rate_bar_per_s", dct_json_real(r->rise_rate_bar_per_s, 10));
    ok &= dct_json_set(root, "max_pressure_bar", dct_json_real(r->max_pressure_bar, 10));
    ok &= dct_json_set(root, "throttle", dct_json_real(p->shift->throttle, 10));
    ok &= dct_json_set(root, "shift_command_s", dct_json_real(command_s, 0)); // every digit it needs
    if (!ok) {
        json_decref(root);
        root = NULL;
    }
    // 10 digits, or more when the command time needs them to read back exactly.
    const int digits = isfinite(command_s) ? shortest_digits(command_s) : 10;
    const int precision = digits > 10 ? digits : 10;
    char path[4096];
    snprintf(path, sizeof path, "%s.json", prefix);
    dct_status st = dct_json_file_write(path, root, precision);
    if (st != DCT_OK) snprintf(err, err_size, "cannot write %s", path);
    return st;
}

/// The run's shift instants, for a foreign plant's truth file (the variant must still shift).
static json_t *shift_json(const dct_sim_result *r)
{
    json_t *o = json_object();
    int ok = dct_json_set(o, "synchronised", json_boolean(r->synchronised));
    ok &= dct_json_set(o, "t_command_s", dct_json_real(r->t_command_s, 10));
    ok &= dct_json_set(o, "t_inertia_start_s", dct_json_real(r->t_inertia_start_s, 10));
    ok &= dct_json_set(o, "t_sync_s", dct_json_real(r->t_sync_s, 10));
    if (!ok) {
        json_decref(o);
        return NULL;
    }
    return o;
}

/// PREFIX.truth.json: what was injected, which the diagnosis never reads; with a foreign plant
/// its variant (`nominal`: the problem's element names) and the run's shift instants.
static json_t *truth_json(const dct_synth_def *def, dct_shift_control control, const dct_problem *nominal,
                          const dct_sim_result *r)
{
    json_t *root = json_object(), *params = json_object(), *offset = json_object();
    int ok = dct_json_set(root, "effects", dct_json_text(def->effect_names ? def->effect_names : "none"));
    // JSON readers hold integers to 2^63 - 1 (dctcal synth takes --seed up to that).
    ok &= dct_json_set(root, "seed",
                       def->seed <= (uint64_t)INT64_MAX ? json_integer((json_int_t)def->seed)
                                                        : json_real((double)def->seed));
    ok &= dct_json_set(root, "life_km", isnan(def->life_km) ? json_null() : dct_json_real(def->life_km, 10));
    ok &= dct_json_set(root, "noise_rpm", dct_json_real(def->noise_rpm, 6));
    ok &= dct_json_set(root, "sample_hz", dct_json_real(def->sample_hz, 6));
    ok &= dct_json_set(root, "perturb_fraction", dct_json_real(def->perturb_fraction, 6));
    ok &= dct_json_set(root, "fidelity", dct_json_text(def->fidelity == DCT_FIDELITY_FULL ? "full" : "fast"));
    ok &= dct_json_set(root, "shift_control",
                       dct_json_text(control == DCT_SHIFT_CONTROL_PAPER ? "paper" : "coordinated"));
    // The plant's effects: the problem file's with the injected ones on top (docs/effects.md).
    dct_effects fx = dct_effects_overlay(&nominal->effects, &def->effects);
    char from_problem[512] = "";
    for (size_t e = 0; e < dct_effect_count(); ++e) {
        const dct_effect_info *ei = dct_effect_at(e);
        if (dct_effect_active(ei, &nominal->effects)) {
            size_t used = strlen(from_problem);
            snprintf(from_problem + used, sizeof from_problem - used, "%s%s", used ? "," : "", ei->name);
        }
        if (dct_effect_get(ei, 0, &fx) == 0.0) {
            continue; // not injected (effects can share a plant field, e.g. the actuator lag)
        }
        for (unsigned k = 0; k < ei->param_count; ++k) {
            double v = dct_effect_get(ei, k, &fx);
            if (v != 0.0) {
                char key[160];
                snprintf(key, sizeof key, "%s.%s", ei->name, ei->params[k].key);
                ok &= dct_json_set(params, key, dct_json_real(v, 10));
            }
        }
    }
    ok &= dct_json_set(root, "parameters", params);
    if (from_problem[0]) { // only then: the truth file of a problem without effects is unchanged
        ok &= dct_json_set(root, "problem_effects", dct_json_text(from_problem));
    }
    ok &= dct_json_set(offset, "channel", dct_json_text(def->sensor_offset.channel));
    ok &=
        dct_json_set(offset, "s", dct_json_real(def->sensor_offset.channel[0] ? def->sensor_offset.offset_s : 0.0, 6));
    ok &= dct_json_set(root, "sensor_offset", offset);
    if (def->variant) {
        ok &= dct_json_set(root, "plant", dct_plant_variant_json(def->variant, nominal));
        ok &= dct_json_set(root, "shift", shift_json(r));
    }
    if (!ok) {
        json_decref(root);
        return NULL;
    }
    return root;
}

dct_status dct_synth_write(const char *problem_path, const dct_synth_def *def, const char *prefix, char *err,
                           size_t err_size)
{
    uint64_t rng = def->seed * 0x2545F4914F6CDD1DULL + 17;
    dct_problem *p = NULL;
    dct_model *m = NULL, *nominal = NULL;
    dct_status st = load_plant(problem_path, def, &rng, &p, &m, &nominal, err, err_size);
    if (st != DCT_OK) return st;
    dct_sim_result *r = dct_sim_result_create();
    dct_trace *rec = NULL;
    st = r ? simulate_recording(m, nominal, p, def, r, &rec, err, err_size) : DCT_ERR_NOMEM;
    if (!r) snprintf(err, err_size, "simulation failed: out of memory");
    if (st == DCT_OK) st = write_csv(m, rec, def, &rng, prefix, err, err_size);
    if (st == DCT_OK) st = write_sidecar(p, def, r, prefix, err, err_size);
    if (st == DCT_OK) {
        char path[4096];
        snprintf(path, sizeof path, "%s.truth.json", prefix);
        st = dct_json_file_write(path, truth_json(def, p->shift->control, p, r), 10);
        if (st != DCT_OK) snprintf(err, err_size, "cannot write %s", path);
    }
    dct_trace_destroy(rec);
    dct_sim_result_destroy(r);
    dct_model_destroy(m);
    dct_model_destroy(nominal);
    dct_problem_free(p);
    return st;
}
