// SPDX-License-Identifier: MIT
/// dctcal synth: synthetic "measured" shifts from the plant with effects switched on.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "dctcal/synth.h"

static const char *const synth_known[] = {"stage", "rise-rate", "max-pressure", "effect", "noise-rpm", "sample-hz",
                                          "seed", "perturb", "fidelity", "out", "quiet", "help", NULL};
static const char *const synth_flags[] = {"quiet", "help", NULL};

static void synth_usage(FILE *out)
{
    fprintf(out,
            "usage: dctcal synth PROBLEM.yaml --out PREFIX [--stage S] [--rise-rate R] [--max-pressure P]\n"
            "                    [--effect NAME[:key=val,...]]... [--noise-rpm N] [--sample-hz F] [--seed K]\n"
            "                    [--perturb FRACTION] [--fidelity full|fast]\n"
            "\n"
            "Simulates the problem's shift with the given effects switched on and records it like a\n"
            "vehicle data recorder (anti-alias filter, sampling at F Hz, Gaussian speed noise of N rpm,\n"
            "the engine torque held at a 10 ms bus rate). Writes PREFIX.csv and PREFIX.json in the\n"
            "measured-shift format (docs/measured-format.md) and the injected truth in\n"
            "PREFIX.truth.json, which dctcal diagnose never reads.\n"
            "\n"
            "effects (docs/effects.md): hydraulic_lag, pressure_overshoot, kiss_offset, thermal_friction,\n"
            "clutch_drag, gear_backlash, firing_pulsation, intervention_delay, damper_two_stage,\n"
            "sensor_offset:channel=COLUMN,s=SECONDS\n"
            "defaults: --noise-rpm 2, --sample-hz 500, --seed 1, no perturbation, full fidelity\n");
}

int cmd_synth(int argc, char **argv)
{
    cli_args a;
    if (!cli_parse(argc, argv, synth_flags, &a)) return DCT_EXIT_USAGE;
    if (cli_flag(&a, "help")) {
        synth_usage(stdout);
        return DCT_EXIT_OK;
    }
    if (!cli_check_known(&a, synth_known)) return DCT_EXIT_USAGE;
    const char *prefix = cli_get(&a, "out");
    if (a.positional_count != 1 || !prefix) {
        synth_usage(stderr);
        return DCT_EXIT_USAGE;
    }
    dct_synth_def def = dct_synth_def_default();
    def.stage = cli_get(&a, "stage");
    double seed = 1.0;
    if (!cli_double(&a, "rise-rate", &def.rise_rate_bar_per_s) || !cli_double(&a, "max-pressure", &def.max_pressure_bar) ||
        !cli_double(&a, "noise-rpm", &def.noise_rpm) || !cli_double(&a, "sample-hz", &def.sample_hz) ||
        !cli_double(&a, "seed", &seed) || !cli_double(&a, "perturb", &def.perturb_fraction) ||
        !cli_effects(&a, &def.effects, &def.sensor_offset)) {
        return DCT_EXIT_USAGE;
    }
    if (def.noise_rpm < 0.0 || def.sample_hz < 50.0 || def.sample_hz > 20000.0 || seed < 0.0 || seed != floor(seed) ||
        def.perturb_fraction < 0.0 || def.perturb_fraction > 0.3) {
        fprintf(stderr, "dctcal synth: expected --noise-rpm >= 0, 50 <= --sample-hz <= 20000, a whole --seed >= 0, "
                        "0 <= --perturb <= 0.3\n");
        return DCT_EXIT_USAGE;
    }
    def.seed = (uint64_t)seed;
    const char *fid = cli_get(&a, "fidelity");
    if (fid && strcmp(fid, "fast") == 0) def.fidelity = DCT_FIDELITY_FAST;
    else if (fid && strcmp(fid, "full") != 0) {
        fprintf(stderr, "dctcal synth: --fidelity '%s': expected full or fast\n", fid);
        return DCT_EXIT_USAGE;
    }
    const char *specs[16];
    int n = cli_get_all(&a, "effect", specs, 16);
    char names[1024] = "";
    for (int i = 0; i < n; ++i) {
        size_t used = strlen(names);
        snprintf(names + used, sizeof names - used, "%s%s", i ? " + " : "", specs[i]);
    }
    def.effect_names = n ? names : "none";
    // The problem is read here first so that its faults (exit 3) and names the command line
    // gives that it lacks (exit 2) are told apart before the run.
    dct_problem *problem = NULL;
    dct_model *model = NULL;
    int rc = cli_load_problem(a.positional[0], &problem, &model);
    if (rc != DCT_EXIT_OK) return rc;
    bool fits = cli_options_fit_problem("synth", a.positional[0], problem, def.stage, def.rise_rate_bar_per_s,
                                        def.max_pressure_bar);
    dct_model_destroy(model);
    dct_problem_free(problem);
    if (!fits) return DCT_EXIT_USAGE;
    char err[1024];
    dct_status st = dct_synth_write(a.positional[0], &def, prefix, err, sizeof err);
    if (st != DCT_OK) {
        fprintf(stderr, "dctcal synth: %s\n", err);
        bool file_at_fault = st == DCT_ERR_PARSE || st == DCT_ERR_VALUE || st == DCT_ERR_REFERENCE;
        return file_at_fault ? DCT_EXIT_INPUT : DCT_EXIT_FAILURE;
    }
    if (!cli_flag(&a, "quiet")) {
        printf("wrote %s.csv, %s.json and %s.truth.json (effects: %s)\n", prefix, prefix, prefix, def.effect_names);
    }
    return DCT_EXIT_OK;
}
