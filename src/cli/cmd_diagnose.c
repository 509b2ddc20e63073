// SPDX-License-Identifier: MIT
/// dctcal diagnose: where the model departs from measured shifts, and which effect explains it.
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "cli/cli.h"
#include "dctcal/diagnose.h"
#include "dctcal/identify.h"
#include "dctcal/measured.h"
#include "dctcal/outputs.h"

const cli_option cli_diagnose_options[] = {
    {"out", true},     {"fidelity", true}, {"threads", true}, {"fit-evaluations", true},
    {"life-km", true}, {"refit", true},    {"quiet", false},  {NULL, false}};

const char cli_diagnose_help[] =
    "usage: dctcal diagnose PROBLEM.yaml MEASURED.csv [MORE.csv ...] --out DIR\n"
    "\n"
    "Replays each measured shift through the model (its commanded pressures, reported engine\n"
    "torque and start speed), says where the simulation departs from it (phase and channel),\n"
    "fits the plant's nuisance parameters (inertias, stiffnesses, damping, friction level and\n"
    "shape, engine torque, road load, speed gain) alone and with every candidate effect of the\n"
    "library (docs/effects.md) and a sensor time offset, scores each by cross-validation over\n"
    "the shifts (one held out per fold), names an effect only when it passes a held-out\n"
    "likelihood-ratio test and removes 25 % of the gap where it acts, else says none or\n"
    "unknown (docs/diagnose.md), and writes DIR/diagnosis.json and\n"
    "DIR/report.md (with DIR/overlay.png). Each CSV needs its sidecar (same name, .json);\n"
    "the format is docs/measured-format.md. Any other file beside them is not read.\n"
    "No --shift-control: the replay drives the clutches with the recorded commands, bypassing\n"
    "the shift controller, so its mode (shift.control) does not enter the diagnosis.\n"
    "\n"
    "options: --fidelity fast|full (default fast), --threads N (default 2),\n"
    "         --fit-evaluations N (the nuisance fit's simulations per shift, default 48: four\n"
    "         Gauss-Newton iterations of 12; below 12 only the coarse friction look), --quiet,\n"
    "         --life-km KM (replay every shift with the friction law of that clutch life,\n"
    "         0..1e7, instead of its sidecar's stage: the life `dctcal recalibrate` writes a\n"
    "         vehicle's problem for, in its recalibration.json),\n"
    "         --refit N (0..12, default 3; 0 = off: when the nuisance-only fit holds parameters\n"
    "         at their bounds and wants them wider, fit the nuisance again with each of the N\n"
    "         effects that fit best at the nominal plant; about 65 more replays per shift each;\n"
    "         docs/diagnose.md \"Re-fitted joint fit\")\n";

/// Shifts whose sidecar gives no stage are replayed at the stage dctcal identify finds: one
/// estimate from every shift given (docs/identify.md). Returns an exit code.
static int stage_from_identify(const dct_model *model, dct_measured **shifts, size_t n, const dct_diag_def *def,
                               bool quiet, int *identified)
{
    *identified = 0;
    size_t missing = 0;
    for (size_t i = 0; i < n; ++i) missing += shifts[i]->stage == NULL;
    if (missing == 0) return DCT_EXIT_OK;
    dct_identify_report *r = calloc(1, sizeof *r);
    if (!r) return DCT_EXIT_FAILURE;
    char err[1024];
    if (!quiet) // said first: the identification's progress lines follow
        cli_error("diagnose: %zu sidecar%s no stage: identifying the life stage from every shift (dctcal identify)\n",
                  missing, missing == 1 ? " gives" : "s give");
    dct_status st = dct_identify(model, shifts, n, def, r, err, sizeof err);
    int rc = DCT_EXIT_OK;
    if (st != DCT_OK) {
        cli_error("dctcal diagnose: identifying the life stage: %s\n", err);
        rc = st == DCT_ERR_VALUE ? DCT_EXIT_INPUT : DCT_EXIT_FAILURE;
    }
    // A sidecar whose stage the data contradict is said (its shift keeps its stage).
    const dct_friction_def *fd = &model->frictions[model->clutches[model->on_coming_clutch].friction];
    for (size_t i = 0; rc == DCT_EXIT_OK && i < n; ++i) {
        for (unsigned s = 0; shifts[i]->stage && s < fd->stage_count; ++s) {
            const dct_friction_stage_def *st_def = &fd->stages[s];
            if (strcmp(st_def->name, shifts[i]->stage) == 0 &&
                (st_def->life_start_km > r->life_high_km || st_def->life_end_km < r->life_low_km)) {
                cli_error("dctcal diagnose: warning: %s gives stage %s, but the shifts identify %s (%.0f .. %.0f km): "
                          "it is replayed at its sidecar's stage\n",
                          shifts[i]->sidecar_path, shifts[i]->stage, r->stage, r->life_low_km, r->life_high_km);
            }
        }
    }
    for (size_t i = 0; rc == DCT_EXIT_OK && i < n; ++i) {
        if (shifts[i]->stage) continue;
        shifts[i]->stage = strdup(r->stage);
        if (!shifts[i]->stage) rc = DCT_EXIT_FAILURE;
    }
    if (rc == DCT_EXIT_OK && !quiet) {
        cli_error("dctcal diagnose: %zu sidecar%s no stage: replaying %s at the identified stage %s (life %.0f km, "
                  "95 %% interval %.0f .. %.0f km; dctcal identify)\n",
                  missing, missing == 1 ? " gives" : "s give", missing == 1 ? "its shift" : "their shifts", r->stage,
                  r->life_km, r->life_low_km, r->life_high_km);
    }
    *identified = rc == DCT_EXIT_OK ? (missing == n ? 2 : 1) : 0;
    free(r);
    return rc;
}

int cmd_diagnose(const cli_args *a)
{
    const char *out = cli_get(a, "out");
    if (!cli_out_dir_ok("diagnose", out)) return DCT_EXIT_USAGE;
    dct_diag_def def;
    if (!cli_fit_options(a, &def)) return DCT_EXIT_USAGE;
    def.refit_effects = DCT_DIAG_CLI_REFIT;
    if (!cli_unsigned(a, "refit", 0, 12, &def.refit_effects)) return DCT_EXIT_USAGE;
    double life_km = NAN;
    if (!cli_double_in(a, "life-km", 0.0, CLI_MAX_LIFE_KM, "km", &life_km)) return DCT_EXIT_USAGE;
    size_t n = (size_t)a->positional_count - 1;
    const char *const *paths = a->positional + 1;
    if (!cli_measured_distinct("diagnose", paths, n)) return DCT_EXIT_USAGE;
    bool quiet = cli_flag(a, "quiet");
    cli_fit_progress progress;
    if (!quiet) cli_fit_progress_on(&def, &progress, "diagnose");
    dct_problem *problem = NULL;
    dct_model *model = NULL;
    int rc = cli_load_problem(a->positional[0], &problem, &model);
    if (rc != DCT_EXIT_OK) return rc;
    dct_measured **shifts = NULL;
    char err[1024];
    rc = cli_measured_load("diagnose", model, paths, n, quiet, &shifts);
    if (rc == DCT_EXIT_OK) rc = cli_results_clear_of_inputs("diagnose", out, NULL, dct_diag_result_names);
    def.problem = problem; // the nuisance models are compiled from it
    int identified = 0;    // 0: every stage from the sidecars, 1: some identified, 2: all
    for (size_t i = 0; rc == DCT_EXIT_OK && isfinite(life_km) && i < n; ++i) {
        shifts[i]->at_life = true; // the life replaces every sidecar's stage: nothing to identify
        shifts[i]->life_km = life_km;
    }
    if (rc == DCT_EXIT_OK && !isfinite(life_km)) rc = stage_from_identify(model, shifts, n, &def, quiet, &identified);
    dct_diag_report *rep = rc == DCT_EXIT_OK ? calloc(1, sizeof *rep) : NULL;
    if (rc == DCT_EXIT_OK && !rep) rc = DCT_EXIT_FAILURE;
    dct_outputs outs;
    memset(&outs, 0, sizeof outs);
    if (rc == DCT_EXIT_OK && dct_outputs_begin(&outs, out, err, sizeof err) != DCT_OK) {
        cli_error("dctcal diagnose: %s\n", err);
        rc = DCT_EXIT_FAILURE;
    }
    if (rc == DCT_EXIT_OK) {
        dct_status st = dct_diagnose(model, shifts, n, &def, rep, err, sizeof err);
        if (st == DCT_OK && identified)
            snprintf(rep->stage_source, sizeof rep->stage_source, "%s",
                     identified == 2 ? "identified" : "sidecars and identified");
        if (st == DCT_OK) st = dct_diag_write(model, shifts, n, &def, rep, outs.stage, err, sizeof err);
        if (st == DCT_OK) st = dct_outputs_commit(&outs, err, sizeof err);
        if (st != DCT_OK) {
            cli_error("dctcal diagnose: %s\n", err);
            rc = st == DCT_ERR_VALUE ? DCT_EXIT_INPUT : cli_commit_exit(st);
        } else if (!quiet) {
            char times[64] = "no shift synchronises in its record";
            if (isfinite(rep->shift_time_error_before_s))
                snprintf(times, sizeof times, "%.1f -> %.1f ms", 1e3 * rep->shift_time_error_before_s,
                         1e3 * rep->shift_time_error_after_s);
            cli_say("effect: %s (confidence %.2f)%s%s; where: %s / %s; held-out gap %.2f -> %.2f (shrink %.0f %%); "
                    "shift-time error %s\nwrote %s/diagnosis.json and %s/report.md\n",
                    rep->effect, rep->confidence, rep->same_class[0] ? ", same class as " : "", rep->same_class,
                    rep->where_phase, rep->where_channel, rep->gap_before, rep->gap_after, 100.0 * rep->shrink_fraction,
                    times, cli_path_shown(out), cli_path_shown(out));
            if (rep->unsynchronised_shifts)
                cli_say("warning: %zu of %zu measured shifts do not synchronise before their records end (see the "
                        "report)\n",
                        rep->unsynchronised_shifts, rep->shift_count);
            if (!rep->holdout) cli_say("warning: one shift only: no hold-out was possible (see the report)\n");
        }
    }
    dct_outputs_abort(&outs);
    free(rep);
    cli_measured_free(shifts, n);
    dct_model_destroy(model);
    dct_problem_free(problem);
    return rc;
}

/* ---- blindtest ---- */

#include "dctcal/blindtest.h"
#include "dctcal/fsutil.h"

const cli_option cli_blindtest_options[] = {{"cases", true},
                                            {"seed", true},
                                            {"out", true},
                                            {"shifts", true},
                                            {"perturb", true},
                                            {"noise-rpm", true},
                                            {"fit-evaluations", true},
                                            {"threads", true},
                                            {"quiet", false},
                                            {"refit", true},
                                            {"shift-control", true},
                                            {"plant", true},
                                            {NULL, false}};

const char cli_blindtest_help[] =
    "usage: dctcal blindtest PROBLEM.yaml [--cases N] [--seed K] [--threads N]\n"
    "                        [--shift-control paper|coordinated] [--plant own|foreign] --out DIR\n"
    "\n"
    "For each case draws an effect class (every library effect, none, two effects at once, and\n"
    "an effect kept outside the candidate library), synthesises training and held-out shifts at\n"
    "several operating points with a perturbed plant, runs the diagnosis without the truth and\n"
    "scores it. Writes DIR/blindtest.md and DIR/blindtest.csv (the synthetic shifts in DIR/cases/).\n"
    "--plant foreign makes each case's shifts with its own foreign variant of the vehicle (up to\n"
    "20 % off in its parameters, another damping, lumping and shaft compliance, piston path and\n"
    "recorder; docs/blindtest.md), so the check is not run on the model the diagnosis fits; the\n"
    "report names the plant and each case's variant seed. Default --plant own: dctcal's own plant\n"
    "perturbed by --perturb (not with --plant foreign).\n"
    "\n"
    "options: --cases N (default 30), --seed K (default 1), --shifts N per case (default 3),\n"
    "         --perturb F (default 0.05), --noise-rpm N (default 2), --fit-evaluations N (default 48),\n"
    "         --threads N candidate fits in parallel (default 2), --refit N (0..12, default 3:\n"
    "         the diagnosis's re-fitted joint fit, as in dctcal diagnose --refit),\n"
    "         --shift-control M the shift control of every synthesised shift (paper|coordinated;\n"
    "         default: the problem's shift.control; the diagnosis replays the recorded commands),\n"
    "         --quiet (no progress lines and no summary)\n";

static void blind_progress(void *user, unsigned done, unsigned total, const dct_blind_case *c)
{
    if (*(const bool *)user) return;
    cli_error("case %u/%u: truth %-36s verdict %-20s %s (gap %.1f -> %.1f, twist %.1f -> %.1f)%s%s\n", done, total,
              c->truth, c->done ? c->verdict : "-", c->done ? (c->correct ? "correct" : "wrong") : "not run",
              c->gap_before, c->gap_after, c->twist_before, c->twist_after, c->note[0] ? " " : "", c->note);
}

static double ratio(unsigned a, unsigned b)
{
    return b ? (double)a / (double)b : NAN;
}

int cmd_blindtest(const cli_args *a)
{
    dct_status commit_st = DCT_OK;
    const char *out = cli_get(a, "out");
    if (!cli_out_dir_ok("blindtest", out)) return DCT_EXIT_USAGE;
    dct_blind_def def = dct_blind_def_default();
    def.diag.refit_effects = DCT_DIAG_CLI_REFIT;
    long long seed = 1;
    if (!cli_unsigned(a, "cases", 1, DCT_BLIND_MAX_CASES, &def.cases) || !cli_long(a, "seed", 0, LLONG_MAX, &seed) ||
        !cli_unsigned(a, "shifts", 1, 8, &def.shifts_per_case) ||
        !cli_unsigned(a, "fit-evaluations", 5, 500, &def.diag.fit_evaluations) ||
        !cli_unsigned(a, "refit", 0, 12, &def.diag.refit_effects) ||
        !cli_unsigned(a, "threads", 1, 8, &def.diag.threads) ||
        !cli_double_in(a, "perturb", 0.0, CLI_MAX_PERTURB, "(fraction)", &def.perturb_fraction) ||
        !cli_double_in(a, "noise-rpm", 0.0, CLI_MAX_NOISE_RPM, "rpm", &def.noise_rpm) ||
        !cli_shift_control(a, &def.control) || !cli_plant(a, &def.plant, NULL)) {
        return DCT_EXIT_USAGE;
    }
    def.seed = (uint64_t)seed;
    bool quiet = cli_flag(a, "quiet");
    def.progress = blind_progress;
    def.progress_user = &quiet;
    // The problem's faults (exit 3) are found before the output folder is made.
    dct_problem *problem = NULL;
    dct_model *model = NULL;
    int load_rc = cli_load_problem(a->positional[0], &problem, &model);
    dct_model_destroy(model);
    dct_problem_free(problem);
    if (load_rc != DCT_EXIT_OK) return load_rc;
    char err[512];
    dct_outputs outs;
    dct_blind_summary *sum = calloc(1, sizeof *sum);
    if (!sum || dct_outputs_begin(&outs, out, err, sizeof err) != DCT_OK) {
        cli_error("dctcal blindtest: %s\n", sum ? err : "out of memory");
        free(sum);
        return DCT_EXIT_FAILURE;
    }
    dct_status st = dct_blindtest_run(a->positional[0], &def, outs.stage, sum, err, sizeof err);
    if (st != DCT_OK) {
        cli_error("dctcal blindtest: %s\n", err);
        dct_outputs_abort(&outs);
        free(sum);
        return st == DCT_ERR_PARSE || st == DCT_ERR_VALUE ? DCT_EXIT_INPUT : DCT_EXIT_FAILURE;
    }
    dct_blind_scores sc;
    dct_blind_score(sum, &sc);
    int rc = dct_blind_write_report(sum, &sc, &def, a->positional[0], out, outs.stage) == DCT_OK ? DCT_EXIT_OK
                                                                                                 : DCT_EXIT_FAILURE;
    if (rc == DCT_EXIT_OK && (commit_st = dct_outputs_commit(&outs, err, sizeof err)) != DCT_OK) {
        cli_error("dctcal blindtest: %s\n", err);
        rc = cli_commit_exit(commit_st);
    } else if (rc != DCT_EXIT_OK) {
        cli_error("dctcal blindtest: cannot write the results in %s\n", cli_path_shown(out));
    }
    dct_outputs_abort(&outs);
    if (rc == DCT_EXIT_OK && !quiet) {
        // A score over no case is "n/a", not nan.
        char top1[16], alarms[16], outside[16], shrink[16];
        snprintf(top1, sizeof top1, sc.separable ? "%.2f" : "n/a", ratio(sc.top1_separable, sc.separable));
        snprintf(alarms, sizeof alarms, sc.none_cases ? "%.2f" : "n/a", ratio(sc.false_alarms, sc.none_cases));
        snprintf(outside, sizeof outside, sc.outside_cases ? "%.2f" : "n/a",
                 ratio(sc.outside_unknown, sc.outside_cases));
        snprintf(shrink, sizeof shrink, isfinite(sc.median_shrink) ? "%.2f" : "n/a", sc.median_shrink);
        cli_say("top-1 (separable) %s over %u, false alarms %s over %u, outside-library unknown %s over %u, "
                "median shrink %s\nwrote %s/blindtest.md\n",
                top1, sc.separable, alarms, sc.none_cases, outside, sc.outside_cases, shrink, cli_path_shown(out));
    }
    free(sum);
    return rc;
}
