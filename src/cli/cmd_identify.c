// SPDX-License-Identifier: MIT
/// dctcal identify: the clutch's friction state from measured shifts, placed on the life axis.
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cli/cli.h"
#include "dctcal/identify.h"
#include "dctcal/outputs.h"

const cli_option cli_identify_options[] = {
    {"out", true}, {"fidelity", true}, {"threads", true}, {"fit-evaluations", true}, {"quiet", false}, {NULL, false}};

const char cli_identify_help[] =
    "usage: dctcal identify PROBLEM.yaml MEASURED.csv [MORE.csv ...] --out DIR\n"
    "\n"
    "Estimates the on-coming clutch's friction state from measured shifts: replays them at every\n"
    "life stage of its friction model with a coarse look over the friction shape, fits the plant's\n"
    "nuisance parameters (those of dctcal diagnose) from the best stage, and gives the static\n"
    "coefficient and the gradient at lock-up with 95 % intervals from the fit's covariance.\n"
    "The static coefficient is placed on the friction's life law: the life in km with its\n"
    "interval, and the stage. The sidecars' stage is optional and not used by the estimate;\n"
    "when given, the report says whether the data agree with it (docs/identify.md).\n"
    "Writes DIR/identify.json, DIR/identify.md and DIR/friction.png (the friction the recordings\n"
    "imply and the fitted law against slip speed). The format is docs/measured-format.md.\n"
    "\n"
    "options: --fidelity fast|full (default fast), --threads N (default 2),\n"
    "         --fit-evaluations N (the fit's simulations per shift, default 48), --quiet\n";

int cmd_identify(const cli_args *a)
{
    const char *out = cli_get(a, "out");
    if (!cli_out_dir_ok("identify", out)) return DCT_EXIT_USAGE;
    dct_diag_def def;
    if (!cli_fit_options(a, &def)) return DCT_EXIT_USAGE;
    size_t n = (size_t)a->positional_count - 1;
    const char *const *paths = a->positional + 1;
    if (!cli_measured_distinct("identify", paths, n)) return DCT_EXIT_USAGE;
    bool quiet = cli_flag(a, "quiet");
    cli_fit_progress progress;
    if (!quiet) cli_fit_progress_on(&def, &progress, "identify");
    dct_problem *problem = NULL;
    dct_model *model = NULL;
    int rc = cli_load_problem(a->positional[0], &problem, &model);
    if (rc != DCT_EXIT_OK) return rc;
    dct_measured **shifts = NULL;
    rc = cli_measured_load("identify", model, paths, n, quiet, &shifts);
    if (rc == DCT_EXIT_OK) rc = cli_results_clear_of_inputs("identify", out, NULL, dct_identify_result_names);
    def.problem = problem;
    dct_identify_report *rep = rc == DCT_EXIT_OK ? calloc(1, sizeof *rep) : NULL;
    if (rc == DCT_EXIT_OK && !rep) rc = DCT_EXIT_FAILURE;
    char err[1024];
    dct_outputs outs;
    memset(&outs, 0, sizeof outs);
    if (rc == DCT_EXIT_OK && dct_outputs_begin(&outs, out, err, sizeof err) != DCT_OK) {
        cli_error("dctcal identify: %s\n", err);
        rc = DCT_EXIT_FAILURE;
    }
    if (rc == DCT_EXIT_OK) {
        if (!quiet)
            cli_error("identify: replaying %zu shift%s at every life stage, then the fit\n", n, n == 1 ? "" : "s");
        dct_status st = dct_identify(model, shifts, n, &def, rep, err, sizeof err);
        if (st == DCT_OK) st = dct_identify_write(model, shifts, n, &def, rep, outs.stage, err, sizeof err);
        if (st == DCT_OK) st = dct_outputs_commit(&outs, err, sizeof err);
        if (st != DCT_OK) {
            cli_error("dctcal identify: %s\n", err);
            rc = st == DCT_ERR_VALUE ? DCT_EXIT_INPUT : cli_commit_exit(st);
        } else if (!quiet) {
            cli_say("stage: %s; life %.0f km (95 %% %.0f .. %.0f); mu_s %.4f (%.4f .. %.4f); gradient %.5f 1/(m/s) "
                    "(%.5f .. %.5f)%s\nwrote %s/identify.json, %s/identify.md and friction.png\n",
                    rep->stage, rep->life_km, rep->life_low_km, rep->life_high_km, rep->mu_s, rep->mu_s_low,
                    rep->mu_s_high, rep->gradient_per_mps, rep->gradient_low_per_mps, rep->gradient_high_per_mps,
                    rep->given_agrees < 0 ? ""
                    : rep->given_agrees   ? "; agrees with the sidecars' stage"
                                          : "; does NOT agree with the sidecars' stage",
                    cli_path_shown(out), cli_path_shown(out));
            if (!rep->mu_s_constrained || !rep->gradient_constrained)
                cli_say("warning: the data do not constrain %s: its interval is at least as wide as the friction "
                        "ranges' own (identify.md)\n",
                        !rep->mu_s_constrained && !rep->gradient_constrained ? "mu_s nor the gradient"
                        : !rep->mu_s_constrained                             ? "mu_s"
                                                                             : "the gradient");
        }
    }
    dct_outputs_abort(&outs);
    free(rep);
    cli_measured_free(shifts, n);
    dct_model_destroy(model);
    dct_problem_free(problem);
    return rc;
}
