// SPDX-License-Identifier: MIT
// Every report a reader reads writes a number that does not exist (a failed replay's infinite
// gap, a score over no cases, a failed simulation's NAN metrics) as "—" in markdown and as an
// empty field in CSV, never inf or nan (base/num_text.h): blindtest.md/.csv,
// recalibration.md and identify.md from crafted results. diagnose's report.md is
// tests/test_diagnose_report.c.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <unistd.h>

#include "base/num_text.h"
#include "check.h"
#include "dctcal/blindtest.h"
#include "dctcal/identify.h"
#include "dctcal/measured.h"
#include "dctcal/model.h"
#include "dctcal/problem.h"
#include "dctcal/recalibrate.h"
#include "dctcal/synth.h"
#include "report_text.h"

/// Reads dir/name, checks it for inf/nan and for `want`, removes it.
static void check_file(const char *dir, const char *name, const char *want)
{
    char path[512];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    char *s = report_slurp(path);
    CHECK(s != NULL);
    if (s) {
        if (report_has_non_finite(s)) fprintf(stderr, "%s holds inf or nan:\n%s\n", name, s);
        CHECK(!report_has_non_finite(s));
        if (want && !strstr(s, want)) fprintf(stderr, "%s lacks \"%s\"\n", name, want);
        CHECK(!want || strstr(s, want) != NULL);
    }
    free(s);
    unlink(path);
}

static void the_helper(void)
{
    CHECK(strcmp(dct_num(1.25, 1).s, "1.2") == 0 || strcmp(dct_num(1.25, 1).s, "1.3") == 0);
    CHECK(strcmp(dct_num(INFINITY, 2).s, "\u2014") == 0);
    CHECK(strcmp(dct_num(-INFINITY, 2).s, "\u2014") == 0);
    CHECK(strcmp(dct_num(NAN, 0).s, "\u2014") == 0);
    CHECK(strcmp(dct_num_or(NAN, 4, "").s, "") == 0);
    // A huge finite number is written whole, not cut to a shorter (wrong) one.
    char want[400];
    snprintf(want, sizeof want, "%.3f", 1e300);
    CHECK(strcmp(dct_num(1e300, 3).s, want) == 0);
}

/// A blind check with no case of most kinds (every ratio 0/0, no median) and a case whose
/// replays failed.
static void blindtest_report(const char *dir)
{
    dct_blind_summary *sum = calloc(1, sizeof *sum);
    dct_blind_scores sc = {0};
    sc.median_shrink = NAN;
    sum->case_count = 1;
    sum->control = DCT_SHIFT_CONTROL_PAPER;
    sum->plant = DCT_PLANT_OWN;
    dct_blind_case *c = &sum->cases[0];
    snprintf(c->truth, sizeof c->truth, "none");
    snprintf(c->truth_class, sizeof c->truth_class, "none");
    snprintf(c->spec, sizeof c->spec, "none");
    snprintf(c->verdict, sizeof c->verdict, "none");
    c->done = true;
    c->confidence = 0.5;
    c->gap_before = 3.0;
    c->gap_after = INFINITY;
    c->shrink = -INFINITY;
    c->twist_before = NAN;
    c->twist_after = INFINITY;
    sc.none_cases = 1;
    dct_blind_def def = dct_blind_def_default();
    CHECK(dct_blind_write_report(sum, &sc, &def, "problems/sedan_dct6.yaml", dir, dir) == DCT_OK);
    check_file(dir, "blindtest.md", "| top-1, single effects (0 cases) | \u2014 |");
    check_file(dir, "blindtest.csv", ",3.0000,,,,,");
    free(sum);
}

/// A recalibration whose diagnosis's held-out replays failed and whose entries' simulations
/// failed (metrics NAN).
static void recalibrate_report(const char *dir)
{
    dct_identify_report *id = calloc(1, sizeof *id);
    dct_diag_report *dg = calloc(1, sizeof *dg);
    snprintf(id->stage, sizeof id->stage, "early");
    id->life_low_km = 10000.0;
    id->life_high_km = 30000.0;
    snprintf(dg->effect, sizeof dg->effect, "unknown");
    dg->holdout = true;
    dg->gap_before = 12.5;
    dg->gap_after = INFINITY;
    for (int i = 0; i < DCT_DIAG_NUISANCE; ++i) dg->nuisance[i] = 1.0;
    dct_recal_vehicle v = {0};
    v.identify = id;
    v.diagnosis = dg;
    v.life_km = 20000.0;
    v.input_torque_nm = 150.0;
    v.entry_torque_nm = 150.0;
    v.throttle = 0.5;
    v.level = v.fall = v.gradient = 1.0;
    v.fall_reduced_from = NAN;
    dct_recal_entry nom;
    memset(&nom, 0, sizeof nom);
    nom.x[0] = 20.0;
    nom.x[1] = 8.0;
    dct_recal_entry rec = nom;
    nom.on_vehicle.cost = rec.on_vehicle.cost = nom.on_nominal.cost = rec.on_nominal.cost = 1e3;
    nom.on_vehicle.hub_speed_std_rpm = nom.on_vehicle.friction_loss_j = nom.on_vehicle.shift_time_s = NAN;
    rec.on_vehicle.hub_speed_std_rpm = rec.on_vehicle.friction_loss_j = rec.on_vehicle.shift_time_s = NAN;
    char err[512];
    dct_status st = dct_recal_write_report(&v, &nom, &rec, NULL, "problems/sedan_dct6.yaml", dir, err, sizeof err);
    if (st != DCT_OK) fprintf(stderr, "dct_recal_write_report: %s\n", err);
    CHECK(st == DCT_OK);
    check_file(dir, "recalibration.md", "held out after the fit \u2014");
    char path[512];
    snprintf(path, sizeof path, "%s/recalibration.json", dir);
    unlink(path);
    free(id);
    free(dg);
}

/// identify.md of a stage look whose replay failed at one stage (INFINITY: no replay).
static void identify_report(const char *dir)
{
    const char *problem_path = "problems/sedan_dct6.yaml";
    dct_problem *problem = NULL;
    dct_problem_error pe;
    char err[1024], prefix[300], csv[320], out[320];
    CHECK(dct_problem_load(problem_path, &problem, &pe) == DCT_OK);
    dct_model *model = problem ? dct_model_create(problem, err, sizeof err) : NULL;
    CHECK(model != NULL);
    dct_synth_def sd = dct_synth_def_default();
    sd.fidelity = DCT_FIDELITY_FAST;
    snprintf(prefix, sizeof prefix, "%s/shift", dir);
    snprintf(csv, sizeof csv, "%s.csv", prefix);
    snprintf(out, sizeof out, "%s/identify", dir);
    CHECK(dct_synth_write(problem_path, &sd, prefix, err, sizeof err) == DCT_OK);
    dct_measured *m = NULL;
    CHECK(dct_measured_load(csv, &m, err, sizeof err) == DCT_OK);
    if (model && m) {
        dct_identify_report *r = calloc(1, sizeof *r);
        r->shift_count = 1;
        snprintf(r->clutch, sizeof r->clutch, "even");
        snprintf(r->friction, sizeof r->friction, "paper");
        snprintf(r->reference_stage, sizeof r->reference_stage, "early");
        snprintf(r->stage, sizeof r->stage, "early");
        snprintf(r->looks[0].stage, sizeof r->looks[0].stage, "early");
        r->looks[0].gap = 2.5;
        snprintf(r->looks[1].stage, sizeof r->looks[1].stage, "final");
        r->looks[1].gap = INFINITY;
        r->look_count = 2;
        snprintf(r->alt_stage, sizeof r->alt_stage, "final");
        r->alt_gap = INFINITY;
        r->alt_evidence = INFINITY;
        r->mu_s = r->mu_s_low = r->mu_s_high = 0.13;
        r->life_km = r->life_low_km = r->life_high_km = 20000.0;
        r->given_agrees = -1;
        r->gap = 2.5;
        for (int i = 0; i < DCT_DIAG_NUISANCE; ++i) r->nuisance[i] = 1.0;
        dct_diag_def def = dct_diag_def_default();
        def.problem = problem;
        dct_measured *shifts[1] = {m};
        dct_status st = dct_identify_write(model, shifts, 1, &def, r, out, err, sizeof err);
        if (st != DCT_OK) fprintf(stderr, "dct_identify_write: %s\n", err);
        CHECK(st == DCT_OK);
        check_file(out, "identify.md", "| final | \u2014 |");
        const char *files[] = {"identify.json", "friction.png", "friction.dat", "curves.dat"};
        for (int k = 0; k < 4; ++k) {
            char path[400];
            snprintf(path, sizeof path, "%s/%s", out, files[k]);
            unlink(path);
        }
        rmdir(out);
        free(r);
    }
    dct_measured_free(m);
    dct_model_destroy(model);
    dct_problem_free(problem);
    report_unlink_synth(prefix);
}

int main(void)
{
    char dir[] = "/tmp/dctcal_test_report_numbers_XXXXXX";
    if (!mkdtemp(dir)) return 1;
    the_helper();
    blindtest_report(dir);
    recalibrate_report(dir);
    identify_report(dir);
    rmdir(dir);
    return check_report("test_report_numbers");
}
