// SPDX-License-Identifier: MIT
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"

bool cli_parse(int argc, char **argv, const char *const *flags, cli_args *out)
{
    memset(out, 0, sizeof *out);
    out->command = argv[0];
    for (int i = 1; i < argc; ++i) {
        const char *arg = argv[i];
        if (strncmp(arg, "--", 2) != 0 || strlen(arg) == 2) {
            if (out->positional_count == 16) {
                fprintf(stderr, "dctcal %s: too many arguments\n", out->command);
                return false;
            }
            out->positional[out->positional_count++] = arg;
            continue;
        }
        if (out->option_count == 32) {
            fprintf(stderr, "dctcal %s: too many options\n", out->command);
            return false;
        }
        const char *key = arg + 2;
        bool is_flag = false;
        for (const char *const *f = flags; f && *f; ++f) {
            if (strcmp(*f, key) == 0) {
                is_flag = true;
            }
        }
        out->keys[out->option_count] = key;
        if (!is_flag) {
            if (i + 1 >= argc) {
                fprintf(stderr, "dctcal %s: option --%s needs a value\n", out->command, key);
                return false;
            }
            out->values[out->option_count] = argv[++i];
        }
        ++out->option_count;
    }
    return true;
}

const char *cli_get(const cli_args *a, const char *key)
{
    const char *v = NULL;
    for (int i = 0; i < a->option_count; ++i) {
        if (strcmp(a->keys[i], key) == 0) {
            v = a->values[i];
        }
    }
    return v;
}

bool cli_flag(const cli_args *a, const char *key)
{
    for (int i = 0; i < a->option_count; ++i) {
        if (strcmp(a->keys[i], key) == 0) {
            return true;
        }
    }
    return false;
}

bool cli_check_known(const cli_args *a, const char *const *known)
{
    bool ok = true;
    for (int i = 0; i < a->option_count; ++i) {
        bool found = false;
        for (const char *const *k = known; *k; ++k) {
            found = found || strcmp(*k, a->keys[i]) == 0;
        }
        if (!found) {
            fprintf(stderr, "dctcal %s: unknown option --%s (see dctcal %s --help)\n", a->command, a->keys[i],
                    a->command);
            ok = false;
        }
    }
    return ok;
}

bool cli_double(const cli_args *a, const char *key, double *out)
{
    const char *v = cli_get(a, key);
    if (!v) {
        return true;
    }
    char *end = NULL;
    double x = strtod(v, &end);
    if (end == v || *end != '\0' || !isfinite(x)) {
        fprintf(stderr, "dctcal %s: --%s '%s': expected a finite number\n", a->command, key, v);
        return false;
    }
    *out = x;
    return true;
}

int cli_load_problem(const char *path, dct_problem **problem, dct_model **model)
{
    dct_problem_error err;
    dct_status st = dct_problem_load(path, problem, &err);
    if (st != DCT_OK) {
        fprintf(stderr, "dctcal: %s\n", err.message);
        return DCT_EXIT_INPUT;
    }
    char msg[512];
    *model = dct_model_create(*problem, msg, sizeof msg);
    if (!*model) {
        bool names_file = strncmp(msg, path, strlen(path)) == 0; // a key message names it already
        fprintf(stderr, "dctcal: %s%s%s\n", names_file ? "" : path, names_file ? "" : ": ", msg);
        dct_problem_free(*problem);
        *problem = NULL;
        return DCT_EXIT_INPUT;
    }
    return DCT_EXIT_OK;
}

bool cli_run_options(const cli_args *a, const dct_problem *problem, dct_run_options *opt)
{
    *opt = dct_run_options_default();
    opt->stage = cli_get(a, "stage");
    if (!cli_double(a, "life-km", &opt->life_km) || !cli_double(a, "rise-rate", &opt->rise_rate_bar_per_s) ||
        !cli_double(a, "max-pressure", &opt->max_pressure_bar)) {
        return false;
    }
    double engagements = NAN;
    if (!cli_double(a, "life-engagements", &engagements)) {
        return false;
    }
    if (!isnan(engagements)) {
        if (!isnan(opt->life_km)) {
            fprintf(stderr, "dctcal %s: give --life-km or --life-engagements, not both\n", a->command);
            return false;
        }
        opt->life_km = engagements / problem->metrics.engagements_per_km;
    }
    if (!isnan(opt->life_km) && opt->stage) {
        fprintf(stderr, "dctcal %s: give --stage or a life position, not both\n", a->command);
        return false;
    }
    if (!isnan(opt->life_km) && opt->life_km < 0.0) {
        fprintf(stderr, "dctcal %s: life %.6g km: expected >= 0\n", a->command, opt->life_km);
        return false;
    }
    const char *fid = cli_get(a, "fidelity");
    if (fid) {
        if (strcmp(fid, "full") == 0) {
            opt->fidelity = DCT_FIDELITY_FULL;
        } else if (strcmp(fid, "fast") == 0) {
            opt->fidelity = DCT_FIDELITY_FAST;
        } else {
            fprintf(stderr, "dctcal %s: --fidelity '%s': expected full or fast\n", a->command, fid);
            return false;
        }
    }
    const char *fr = cli_get(a, "friction");
    if (fr) {
        if (strcmp(fr, "events") == 0) {
            opt->friction_mode = DCT_FRICTION_EVENTS;
        } else if (strcmp(fr, "regularised") == 0) {
            opt->friction_mode = DCT_FRICTION_REGULARISED;
        } else {
            fprintf(stderr, "dctcal %s: --friction '%s': expected events or regularised\n", a->command, fr);
            return false;
        }
    }
    if (!cli_double(a, "regularisation", &opt->regularisation_radps)) {
        return false;
    }
    if (!(opt->regularisation_radps > 0.0)) {
        fprintf(stderr, "dctcal %s: --regularisation: expected > 0 rad/s\n", a->command);
        return false;
    }
    return true;
}

int cli_get_all(const cli_args *a, const char *key, const char **values, int max)
{
    int n = 0;
    for (int i = 0; i < a->option_count && n < max; ++i) {
        if (strcmp(a->keys[i], key) == 0) {
            values[n++] = a->values[i];
        }
    }
    return n;
}

bool cli_effects(const cli_args *a, dct_effects *fx, dct_sensor_offset *so)
{
    const char *specs[16];
    int n = cli_get_all(a, "effect", specs, 16);
    for (int i = 0; i < n; ++i) {
        char err[256];
        if (dct_effects_apply_spec(specs[i], fx, so, err, sizeof err) != DCT_OK) {
            fprintf(stderr, "dctcal %s: --effect %s: %s\n", a->command, specs[i], err);
            return false;
        }
    }
    return true;
}
