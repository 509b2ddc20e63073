// SPDX-License-Identifier: MIT
/// dctcal synth: synthetic "measured" shifts from the plant with effects switched on.
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli/cli.h"
#include "dctcal/fsutil.h"
#include "dctcal/outputs.h"
#include "dctcal/synth.h"

/// The longest NAME of --out DIR/NAME: NAME.truth.json.tmpXXXXXX is a valid file name.
#define SYNTH_NAME_MAX (255 - 21)

const cli_option cli_synth_options[] = {
    {"stage", true},         {"life-km", true},   {"rise-rate", true},    {"max-pressure", true},
    {"effect", true},        {"noise-rpm", true}, {"sample-hz", true},    {"seed", true},
    {"perturb", true},       {"fidelity", true},  {"out", true},          {"quiet", false},
    {"shift-control", true}, {"plant", true},     {"variant-seed", true}, {NULL, false}};

const char cli_synth_help[] =
    "usage: dctcal synth PROBLEM.yaml --out PREFIX [--stage S | --life-km X] [--rise-rate R] [--max-pressure P]\n"
    "                    [--effect NAME[:key=val,...]]... [--noise-rpm N] [--sample-hz F] [--seed K]\n"
    "                    [--perturb FRACTION] [--fidelity full|fast] [--shift-control paper|coordinated]\n"
    "                    [--plant own|foreign] [--variant-seed K]\n"
    "\n"
    "Simulates the problem's shift with the given effects switched on and records it like a\n"
    "vehicle data recorder (anti-alias filter, sampling at F Hz, Gaussian speed noise of N rpm,\n"
    "the engine torque held at a 10 ms bus rate). Writes PREFIX.csv and PREFIX.json in the\n"
    "measured-shift format (docs/measured-format.md) and the injected truth in\n"
    "PREFIX.truth.json, which dctcal diagnose never reads. --shift-control sets the TCU's shift\n"
    "control mode (default: the problem's shift.control); the truth file records the one used.\n"
    "--plant foreign makes the data with foreign plant variant K (--variant-seed, default 1): a\n"
    "structurally different healthy car of the same vehicle, up to 20 % off in its parameters, with\n"
    "another damping, lumping and shaft compliance, piston path and recorder (docs/blindtest.md);\n"
    "the truth file records every drawn value. --plant own (default): the problem's own plant.\n"
    "--life-km X makes the clutch's friction that of life X km (the friction's life law; the\n"
    "sidecar names the stage whose range holds X, the truth file the life), instead of --stage.\n"
    "\n"
    "effects (docs/effects.md): hydraulic_lag, pressure_overshoot, kiss_offset, thermal_friction,\n"
    "clutch_drag, gear_backlash, firing_pulsation, intervention_delay, damper_two_stage,\n"
    "sensor_offset:channel=COLUMN,s=SECONDS\n"
    "defaults: --noise-rpm 2, --sample-hz 500, --seed 1, no perturbation, full fidelity\n"
    "ranges: --noise-rpm 0..200, --sample-hz 50..20000, --seed 0..9223372036854775807,\n"
    "        --perturb 0..0.3 (not with --plant foreign), --variant-seed 0..9223372036854775807\n"
    "        (only with --plant foreign); --effect repeats, every other option at most once;\n"
    "        --quiet: no summary line\n";

/// "a + b + c": every --effect, for the truth file (any number, any length).
static char *join_effects(const char **specs, size_t n)
{
    size_t size = 1;
    for (size_t i = 0; i < n; ++i) size += strlen(specs[i]) + 3;
    char *names = malloc(size);
    if (!names) {
        cli_error("dctcal synth: out of memory\n");
        return NULL;
    }
    names[0] = '\0';
    for (size_t i = 0, used = 0; i < n; ++i) {
        used += (size_t)snprintf(names + used, size - used, "%s%s", i ? " + " : "", specs[i]);
    }
    return names;
}

int cmd_synth(const cli_args *a)
{
    const char *prefix = cli_get(a, "out");
    dct_synth_def def = dct_synth_def_default();
    def.stage = cli_get(a, "stage");
    long long seed = 1;
    // Each number within its physical range (docs/cli.md#numeric-options); the rise rate and
    // pressure then within the problem's ranges (cli_options_fit_problem below).
    if (!cli_double_in(a, "rise-rate", CLI_MIN_CONTROL, CLI_MAX_RISE_RATE, "bar/s", &def.rise_rate_bar_per_s) ||
        !cli_double_in(a, "max-pressure", CLI_MIN_CONTROL, CLI_MAX_PRESSURE, "bar", &def.max_pressure_bar) ||
        !cli_double_in(a, "noise-rpm", 0.0, CLI_MAX_NOISE_RPM, "rpm", &def.noise_rpm) ||
        !cli_double_in(a, "sample-hz", 50.0, 20000.0, "Hz", &def.sample_hz) ||
        !cli_long(a, "seed", 0, LLONG_MAX, &seed) ||
        !cli_double_in(a, "perturb", 0.0, CLI_MAX_PERTURB, "(fraction)", &def.perturb_fraction) ||
        !cli_double_in(a, "life-km", 0.0, CLI_MAX_LIFE_KM, "km", &def.life_km) ||
        !cli_effects(a, &def.effects, &def.sensor_offset)) {
        return DCT_EXIT_USAGE;
    }
    def.seed = (uint64_t)seed;
    if (def.stage && !isnan(def.life_km)) {
        cli_error("dctcal synth: --stage and --life-km both given: expected one (a stage, or a life position "
                  "whose friction the life law interpolates)\n");
        return DCT_EXIT_USAGE;
    }
    dct_plant_mode plant = DCT_PLANT_OWN;
    uint64_t variant_seed = 1;
    if (!cli_fidelity(a, &def.fidelity) || !cli_shift_control(a, &def.control) ||
        !cli_plant(a, &plant, &variant_seed)) {
        return DCT_EXIT_USAGE;
    }
    const char **specs = NULL;
    size_t n = 0;
    char *names = NULL;
    if (!cli_get_all(a, "effect", &specs, &n) || !(names = join_effects(specs, n))) {
        free(specs);
        return DCT_EXIT_FAILURE;
    }
    free(specs);
    def.effect_names = n ? names : "none";
    // The problem is read here first so that its faults (exit 3) and names the command line
    // gives that it lacks (exit 2) are told apart before the run.
    dct_problem *problem = NULL;
    dct_model *model = NULL;
    int rc = cli_load_problem(a->positional[0], &problem, &model);
    if (rc != DCT_EXIT_OK) {
        free(names);
        return rc;
    }
    bool fits = cli_options_fit_problem("synth", a->positional[0], problem, def.stage, def.rise_rate_bar_per_s,
                                        def.max_pressure_bar);
    dct_plant_variant variant;
    if (fits && plant == DCT_PLANT_FOREIGN) {
        if (dct_plant_variant_draw(problem, variant_seed, &variant) != DCT_OK) {
            cli_error("dctcal synth: %s: --plant foreign: the problem has more elements than a variant holds\n",
                      a->positional[0]);
            dct_model_destroy(model);
            dct_problem_free(problem);
            free(names);
            return DCT_EXIT_INPUT;
        }
        def.variant = &variant;
    }
    dct_model_destroy(model);
    dct_problem_free(problem);
    if (!fits) {
        free(names);
        return DCT_EXIT_USAGE;
    }
    // PREFIX = DIR/NAME: the files are staged and committed into DIR together.
    const char *slash = strrchr(prefix, '/');
    const char *base = slash ? slash + 1 : prefix;
    if (!base[0] || strcmp(base, ".") == 0 || strcmp(base, "..") == 0) {
        cli_error("dctcal synth: --out '%s': expected a file name prefix (DIR/NAME), not a folder\n",
                  cli_path_shown(prefix));
        free(names);
        return DCT_EXIT_USAGE;
    }
    // The longest file is NAME.truth.json, written as NAME.truth.json.tmpXXXXXX (NAME_MAX 255).
    if (strlen(base) > SYNTH_NAME_MAX) {
        cli_error("dctcal synth: --out '%.200s...': expected a file name prefix of at most %d characters (got %zu)\n",
                  cli_path_shown(prefix), SYNTH_NAME_MAX, strlen(base));
        free(names);
        return DCT_EXIT_USAGE;
    }
    char dir[DCT_PATH_MAX], err[1024], staged[DCT_PATH_MAX];
    size_t dir_len = slash ? (slash == prefix ? 1 : (size_t)(slash - prefix)) : 1;
    if (dir_len >= sizeof dir) dir_len = 0; // refused just below, never cut
    snprintf(dir, sizeof dir, "%.*s", (int)dir_len, slash ? prefix : ".");
    if (!cli_out_dir_ok("synth", dir)) {
        free(names);
        return DCT_EXIT_USAGE;
    }
    dct_outputs outs;
    if (dct_outputs_begin(&outs, dir, err, sizeof err) != DCT_OK) {
        cli_error("dctcal synth: %s\n", err);
        free(names);
        return DCT_EXIT_FAILURE;
    }
    dct_status st =
        dct_synth_write(a->positional[0], &def, dct_outputs_path(&outs, base, staged, sizeof staged), err, sizeof err);
    if (st == DCT_OK) st = dct_outputs_commit(&outs, err, sizeof err);
    dct_outputs_abort(&outs);
    if (st != DCT_OK) {
        cli_error("dctcal synth: %s\n", err);
        free(names);
        bool file_at_fault = st == DCT_ERR_PARSE || st == DCT_ERR_VALUE || st == DCT_ERR_REFERENCE;
        return file_at_fault ? DCT_EXIT_INPUT : cli_commit_exit(st);
    }
    if (!cli_flag(a, "quiet")) {
        cli_say("wrote %s.csv, %s.json and %s.truth.json (effects: %s%s)\n", cli_path_shown(prefix),
                cli_path_shown(prefix), cli_path_shown(prefix), def.effect_names, def.variant ? "; foreign plant" : "");
    }
    free(names);
    return DCT_EXIT_OK;
}
