// SPDX-License-Identifier: MIT
/// dctcal diagnose: where the model departs from measured shifts, and which effect explains it.
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "dctcal/diagnose.h"
#include "dctcal/measured.h"

static const char *const diagnose_known[] = {"out", "fidelity", "threads", "fit-evaluations", "quiet", "help", NULL};
static const char *const diagnose_flags[] = {"quiet", "help", NULL};

static void diagnose_usage(FILE *out)
{
    fprintf(out,
            "usage: dctcal diagnose PROBLEM.yaml MEASURED.csv [MORE.csv ...] --out DIR\n"
            "\n"
            "Replays each measured shift through the model (its commanded pressures, reported engine\n"
            "torque and start speed), says where the simulation departs from it (phase and channel),\n"
            "fits every candidate effect of the library (docs/effects.md) on the training shifts and\n"
            "scores it on the held-out ones (the last third), and writes DIR/diagnosis.json and\n"
            "DIR/report.md (with DIR/overlay.png). Each CSV needs its sidecar (same name, .json);\n"
            "the format is docs/measured-format.md. Any other file beside them is not read.\n"
            "\n"
            "options: --fidelity fast|full (default fast), --threads N (default 2),\n"
            "         --fit-evaluations N (default 24), --quiet\n");
}

int cmd_diagnose(int argc, char **argv)
{
    cli_args a;
    if (!cli_parse(argc, argv, diagnose_flags, &a)) return DCT_EXIT_USAGE;
    if (cli_flag(&a, "help")) {
        diagnose_usage(stdout);
        return DCT_EXIT_OK;
    }
    if (!cli_check_known(&a, diagnose_known)) return DCT_EXIT_USAGE;
    const char *out = cli_get(&a, "out");
    if (a.positional_count < 2 || !out) {
        diagnose_usage(stderr);
        return DCT_EXIT_USAGE;
    }
    dct_diag_def def = dct_diag_def_default();
    const char *fid = cli_get(&a, "fidelity");
    if (fid && strcmp(fid, "full") == 0) def.fidelity = DCT_FIDELITY_FULL;
    else if (fid && strcmp(fid, "fast") != 0) {
        fprintf(stderr, "dctcal diagnose: --fidelity '%s': expected full or fast\n", fid);
        return DCT_EXIT_USAGE;
    }
    double v = def.threads;
    if (!cli_double(&a, "threads", &v) || v < 1 || v > 8) {
        fprintf(stderr, "dctcal diagnose: --threads: expected 1..8\n");
        return DCT_EXIT_USAGE;
    }
    def.threads = (unsigned)v;
    v = def.fit_evaluations;
    if (!cli_double(&a, "fit-evaluations", &v) || v < 5 || v > 500) {
        fprintf(stderr, "dctcal diagnose: --fit-evaluations: expected 5..500\n");
        return DCT_EXIT_USAGE;
    }
    def.fit_evaluations = (unsigned)v;
    dct_problem *problem = NULL;
    dct_model *model = NULL;
    int rc = cli_load_problem(a.positional[0], &problem, &model);
    if (rc != DCT_EXIT_OK) return rc;
    size_t n = (size_t)a.positional_count - 1;
    dct_measured *shifts[15] = {0};
    char err[1024];
    for (size_t i = 0; i < n && rc == DCT_EXIT_OK; ++i) {
        if (dct_measured_load(a.positional[i + 1], &shifts[i], err, sizeof err) != DCT_OK) {
            fprintf(stderr, "dctcal diagnose: %s\n", err);
            rc = DCT_EXIT_INPUT;
        }
    }
    dct_diag_report *rep = rc == DCT_EXIT_OK ? calloc(1, sizeof *rep) : NULL;
    if (rc == DCT_EXIT_OK && !rep) rc = DCT_EXIT_FAILURE;
    if (rc == DCT_EXIT_OK) {
        dct_status st = dct_diagnose(model, shifts, n, &def, rep, err, sizeof err);
        if (st == DCT_OK) st = dct_diag_write(model, shifts, n, &def, rep, out, err, sizeof err);
        if (st != DCT_OK) {
            fprintf(stderr, "dctcal diagnose: %s\n", err);
            rc = st == DCT_ERR_VALUE ? DCT_EXIT_INPUT : DCT_EXIT_FAILURE;
        } else if (!cli_flag(&a, "quiet")) {
            printf("effect: %s (confidence %.2f)%s%s; where: %s / %s; held-out gap %.2f -> %.2f (shrink %.0f %%); "
                   "shift-time error %.1f -> %.1f ms\nwrote %s/diagnosis.json and %s/report.md\n",
                   rep->effect, rep->confidence, rep->same_class[0] ? ", same class as " : "", rep->same_class,
                   rep->where_phase, rep->where_channel, rep->gap_before, rep->gap_after, 100.0 * rep->shrink_fraction,
                   1e3 * rep->shift_time_error_before_s, 1e3 * rep->shift_time_error_after_s, out, out);
            if (!rep->holdout) printf("warning: one shift only: no hold-out was possible (see the report)\n");
        }
    }
    free(rep);
    for (size_t i = 0; i < n; ++i) dct_measured_free(shifts[i]);
    dct_model_destroy(model);
    dct_problem_free(problem);
    return rc;
}
