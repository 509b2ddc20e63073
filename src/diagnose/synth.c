// SPDX-License-Identifier: MIT
/// dctcal synth: the plant (with effects) recorded like a vehicle data recorder.
#include "dctcal/synth.h"

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "base/json_number.h"
#include "dctcal/fsutil.h"
#include "dctcal/model.h"
#include "dctcal/sensor.h"
#include "dctcal/trace.h"

/// A number of a JSON file: null when not finite (json_number.h).
#define JNUM(v, digits) dct_json_number((v), (digits)).text

dct_synth_def dct_synth_def_default(void)
{
    dct_synth_def d;
    memset(&d, 0, sizeof d);
    d.rise_rate_bar_per_s = NAN;
    d.max_pressure_bar = NAN;
    d.noise_rpm = 2.0;
    d.sample_hz = 500.0;
    d.seed = 1;
    d.fidelity = DCT_FIDELITY_FULL;
    return d;
}

/// splitmix64: small, seedable, the same on every platform.
static uint64_t next_u64(uint64_t *s)
{
    uint64_t z = (*s += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}

static double uniform01(uint64_t *s)
{
    return ((double)(next_u64(s) >> 11) + 0.5) / 9007199254740992.0;
}

static double gaussian(uint64_t *s)
{
    double u1 = uniform01(s), u2 = uniform01(s);
    return sqrt(-2.0 * log(u1)) * cos(6.283185307179586 * u2);
}

enum { CH_COUNT = 12 };
static const char *const channel_names[CH_COUNT] = {
    "time_s", "engine_speed_rpm", "drum_speed_rpm", "odd_hub_speed_rpm", "even_hub_speed_rpm",
    "odd_pressure_cmd_bar", "even_pressure_cmd_bar", "output_shaft_speed_rpm", "vehicle_speed_kmh",
    "odd_pressure_bar", "even_pressure_bar", "engine_torque_Nm"};

dct_status dct_synth_write(const char *problem_path, const dct_synth_def *def, const char *prefix, char *err,
                           size_t err_size)
{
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
    uint64_t rng = def->seed * 0x2545F4914F6CDD1DULL + 17;
    // A slightly different car from the nominal model: no diagnosis fits it exactly.
    if (def->perturb_fraction > 0.0) {
        for (unsigned i = 0; i < p->body_count; ++i) {
            p->bodies[i].inertia_kgm2 *= 1.0 + def->perturb_fraction * (2.0 * uniform01(&rng) - 1.0);
        }
        for (unsigned i = 0; i < p->shaft_count; ++i) {
            p->shafts[i].stiffness_nm_per_rad *= 1.0 + def->perturb_fraction * (2.0 * uniform01(&rng) - 1.0);
        }
    }
    char msg[256];
    dct_model *m = dct_model_create(p, msg, sizeof msg);
    if (!m) {
        snprintf(err, err_size, "%s: %s", problem_path, msg);
        dct_problem_free(p);
        return DCT_ERR_VALUE;
    }
    dct_run_options opt = dct_run_options_default();
    opt.stage = def->stage;
    opt.rise_rate_bar_per_s = def->rise_rate_bar_per_s;
    opt.max_pressure_bar = def->max_pressure_bar;
    opt.fidelity = def->fidelity;
    opt.effects = def->effects;
    dct_sim_result *r = dct_sim_result_create();
    dct_status st = r ? dct_sim_run(m, &opt, r) : DCT_ERR_NOMEM;
    dct_trace *rec = NULL;
    if (st != DCT_OK) {
        snprintf(err, err_size, "simulation failed: %s", r ? r->message : "out of memory");
    } else if (isnan(r->t_command_s)) {
        snprintf(err, err_size, "the shift command never came");
        st = DCT_ERR_NOT_SYNCED;
    } else {
        double cutoff = fmin(p->metrics.sensor_cutoff_hz, 0.3 * def->sample_hz);
        st = dct_sensor_view(r->trace, def->sample_hz, cutoff, &rec);
        if (st != DCT_OK) snprintf(err, err_size, "sensor view failed (sample %g Hz, cutoff %g Hz)", def->sample_hz, cutoff);
    }
    char path[4096];
    if (st == DCT_OK) {
        int odd = dct_model_clutch_by_name(m, "odd", m->off_going_clutch), even = dct_model_clutch_by_name(m, "even", m->on_coming_clutch);
        char col_names[CH_COUNT][96];
        snprintf(col_names[1], 96, "%s_speed_rpm", m->bodies[m->engine_body].name);
        snprintf(col_names[2], 96, "%s_speed_rpm", m->bodies[m->clutches[odd].a].name);
        snprintf(col_names[3], 96, "%s_speed_rpm", m->bodies[m->clutches[odd].b].name);
        snprintf(col_names[4], 96, "%s_speed_rpm", m->bodies[m->clutches[even].b].name);
        snprintf(col_names[5], 96, "%s_pressure_cmd_bar", m->clutches[odd].name);
        snprintf(col_names[6], 96, "%s_pressure_cmd_bar", m->clutches[even].name);
        snprintf(col_names[7], 96, "%s_speed_rpm", m->bodies[dct_model_output_body(m)].name);
        snprintf(col_names[8], 96, "vehicle_speed_kmh");
        snprintf(col_names[9], 96, "%s_pressure_bar", m->clutches[odd].name);
        snprintf(col_names[10], 96, "%s_pressure_bar", m->clutches[even].name);
        snprintf(col_names[11], 96, "engine_torque_nm");
        int cols[CH_COUNT];
        cols[0] = 0;
        for (int k = 1; k < CH_COUNT; ++k) cols[k] = dct_trace_column(rec, col_names[k]);
        dct_atomic_file f;
        snprintf(path, sizeof path, "%s.csv", prefix);
        if (dct_atomic_open(&f, path) != DCT_OK) {
            snprintf(err, err_size, "cannot write %s", path);
            st = DCT_ERR_IO;
        } else {
            for (int k = 0; k < CH_COUNT; ++k) fprintf(f.fp, "%s%s", k ? "," : "", channel_names[k]);
            fprintf(f.fp, "\n");
            double bus_s = 0.01, held_torque = 0.0, next_bus = -1.0;
            bool non_finite = false; // never written: a recording has no inf or nan
            for (size_t i = 0; i < rec->row_count; ++i) {
                double t = dct_trace_at(rec, i, 0);
                fprintf(f.fp, "%.9f", t);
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
                            held_torque = v;
                            next_bus = (next_bus < 0 ? t : next_bus) + bus_s;
                        }
                        v = held_torque;
                    } else if (k <= 4 || k == 7) {
                        v += def->noise_rpm * gaussian(&rng);
                    } else if (k == 8) {
                        v += 0.01 * def->noise_rpm * gaussian(&rng);
                    } else if (k >= 9) {
                        v += (def->noise_rpm > 0 ? 0.01 : 0.0) * gaussian(&rng);
                    }
                    non_finite = non_finite || !isfinite(v);
                    fprintf(f.fp, ",%.6f", v);
                }
                fprintf(f.fp, "\n");
            }
            if (non_finite) {
                dct_atomic_abort(&f);
                snprintf(err, err_size, "the simulated recording holds a value that is not finite: %s not written", path);
                st = DCT_ERR_SOLVER;
            } else if (dct_atomic_commit(&f) != DCT_OK) {
                snprintf(err, err_size, "cannot write %s", path);
                st = DCT_ERR_IO;
            }
        }
    }
    if (st == DCT_OK) {
        dct_atomic_file f;
        snprintf(path, sizeof path, "%s.json", prefix);
        const char *stage_raw = def->stage ? def->stage : p->frictions[0].stages[0].name;
        char stage[160];
        size_t w = 0;
        for (const char *c = stage_raw; *c && w + 2 < sizeof stage; ++c) { // JSON string escape
            if (*c == '"' || *c == '\\') stage[w++] = '\\';
            stage[w++] = *c;
        }
        stage[w] = '\0';
        if (dct_atomic_open(&f, path) == DCT_OK) {
            // A non-finite value becomes null, which the measured-shift reader refuses.
            fprintf(f.fp, "{\n  \"stage\": \"%s\",\n  \"rise_rate_bar_per_s\": %s,\n  \"max_pressure_bar\": %s,\n"
                          "  \"throttle\": %s,\n  \"shift_command_s\": %s\n}\n",
                    stage, JNUM(r->rise_rate_bar_per_s, 10), JNUM(r->max_pressure_bar, 10), JNUM(p->shift->throttle, 10),
                    JNUM(round(r->t_command_s * 1e6) / 1e6, 0)); // to the microsecond, as before
            st = dct_atomic_commit(&f);
        } else {
            st = DCT_ERR_IO;
        }
        if (st != DCT_OK) snprintf(err, err_size, "cannot write %s", path);
    }
    if (st == DCT_OK) {
        // The truth goes to its own file, which the diagnosis never reads.
        dct_atomic_file f;
        snprintf(path, sizeof path, "%s.truth.json", prefix);
        if (dct_atomic_open(&f, path) == DCT_OK) {
            fprintf(f.fp, "{\n  \"effects\": \"%s\",\n  \"seed\": %llu,\n  \"noise_rpm\": %s,\n  \"sample_hz\": %s,\n"
                          "  \"perturb_fraction\": %s,\n  \"fidelity\": \"%s\",\n  \"parameters\": {",
                    def->effect_names ? def->effect_names : "none", (unsigned long long)def->seed, JNUM(def->noise_rpm, 6),
                    JNUM(def->sample_hz, 6), JNUM(def->perturb_fraction, 6),
                    def->fidelity == DCT_FIDELITY_FULL ? "full" : "fast");
            int first = 1;
            for (size_t e = 0; e < dct_effect_count(); ++e) {
                const dct_effect_info *ei = dct_effect_at(e);
                if (dct_effect_get(ei, 0, &def->effects) == 0.0) {
                    continue; // not injected (effects can share a plant field, e.g. the actuator lag)
                }
                for (unsigned k = 0; k < ei->param_count; ++k) {
                    double v = dct_effect_get(ei, k, &def->effects);
                    if (v != 0.0) {
                        fprintf(f.fp, "%s\n    \"%s.%s\": %s", first ? "" : ",", ei->name, ei->params[k].key, JNUM(v, 10));
                        first = 0;
                    }
                }
            }
            fprintf(f.fp, "\n  },\n  \"sensor_offset\": {\"channel\": \"%s\", \"s\": %s}\n}\n", def->sensor_offset.channel,
                    JNUM(def->sensor_offset.channel[0] ? def->sensor_offset.offset_s : 0.0, 6));
            st = dct_atomic_commit(&f);
        } else {
            st = DCT_ERR_IO;
        }
        if (st != DCT_OK) snprintf(err, err_size, "cannot write %s", path);
    }
    dct_trace_destroy(rec);
    dct_sim_result_destroy(r);
    dct_model_destroy(m);
    dct_problem_free(p);
    return st;
}
