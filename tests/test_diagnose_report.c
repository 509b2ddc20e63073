// SPDX-License-Identifier: MIT
// A diagnosis whose held-out replays failed (infinite gaps, no evidence) is written with "—"
// where there is no number: report.md never shows inf or nan, and diagnosis.json has null
// there (docs/diagnose.md "Outputs"); a none that moved to a re-fit's basin is said in both, and
// every candidate says whether it was re-fitted. The report is written from a crafted result on
// a real model and a recorded shift, so the overlay is drawn as in a run.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <unistd.h>

#include "check.h"
#include "dctcal/diagnose.h"
#include "dctcal/measured.h"
#include "dctcal/model.h"
#include "dctcal/problem.h"
#include "dctcal/synth.h"
#include "report_text.h"

int main(void)
{
    char dir[] = "/tmp/dctcal_test_diag_report_XXXXXX";
    if (!mkdtemp(dir)) return 1;
    const char *problem_path = "problems/sedan_dct6.yaml";
    dct_problem *problem = NULL;
    dct_problem_error pe;
    char err[1024], prefix[256], csv[300], out[300], path[400];
    CHECK(dct_problem_load(problem_path, &problem, &pe) == DCT_OK);
    dct_model *model = problem ? dct_model_create(problem, err, sizeof err) : NULL;
    CHECK(model != NULL);
    dct_synth_def sd = dct_synth_def_default();
    sd.fidelity = DCT_FIDELITY_FAST;
    snprintf(prefix, sizeof prefix, "%s/shift", dir);
    snprintf(csv, sizeof csv, "%s.csv", prefix);
    snprintf(out, sizeof out, "%s/diagnosis", dir);
    CHECK(dct_synth_write(problem_path, &sd, prefix, err, sizeof err) == DCT_OK);
    dct_measured *m = NULL;
    CHECK(dct_measured_load(csv, &m, err, sizeof err) == DCT_OK);
    if (model && m) {
        // Two folds, both hypotheses' held-out replays failed: what diagnose records then.
        dct_diag_report *r = calloc(1, sizeof *r);
        r->shift_count = 2;
        r->folds = 2;
        r->holdout = true;
        snprintf(r->where_phase, sizeof r->where_phase, "inertia");
        snprintf(r->where_channel, sizeof r->where_channel, "even_hub_speed_rpm");
        snprintf(r->effect, sizeof r->effect, "unknown");
        snprintf(r->stage, sizeof r->stage, "early");
        snprintf(r->stage_source, sizeof r->stage_source, "sidecars");
        r->life_km = NAN;
        for (int n = 0; n < DCT_DIAG_NUISANCE; ++n) r->nuisance[n] = 1.0;
        r->gap_before = 12.5;
        r->gap_nuisance = r->gap_after = INFINITY;
        r->shrink_fraction = r->effect_share = -INFINITY;
        r->generalisation_excess = r->scatter_gap = NAN;
        r->strain_evidence = NAN;
        r->none_moved = true; // none took a re-fit's basin (--refit): report.md says so
        const char *names[] = {"none", "hydraulic_lag"};
        for (int k = 0; k < 2; ++k) {
            dct_diag_candidate *c = &r->candidates[k];
            snprintf(c->name, sizeof c->name, "%s", names[k]);
            c->param_count = (unsigned)k * 2;
            for (int n = 0; n < DCT_DIAG_NUISANCE; ++n) c->nuisance[n] = 1.0;
            c->heldout_gap = c->train_gap = INFINITY;
            c->fold_gap[0] = c->fold_gap[1] = INFINITY;
            c->effect_share = NAN;
            c->evidence = -INFINITY;
            c->block_share = NAN;
            c->params[0] = 0.02;
            c->params[1] = 0.005;
            c->refitted = k == 1;
        }
        r->candidate_count = 2;
        dct_diag_def def = dct_diag_def_default();
        def.problem = problem;
        dct_measured *shifts[1] = {m};
        dct_status st = dct_diag_write(model, shifts, 1, &def, r, out, err, sizeof err);
        if (st != DCT_OK) fprintf(stderr, "dct_diag_write: %s\n", err);
        CHECK(st == DCT_OK);
        snprintf(path, sizeof path, "%s/report.md", out);
        char *md = report_slurp(path);
        CHECK(md != NULL);
        if (md) {
            CHECK(!report_has_non_finite(md));
            CHECK(strstr(md, "nuisance only, held out \u2014") != NULL);
            CHECK(strstr(md, "| 1 | none | \u2014 | \u2014 \u2014 |") != NULL);
            CHECK(strstr(md, "nominal model 12.50") != NULL);
            CHECK(strstr(md, "the nuisance-only fit moved to a better basin") != NULL);
        }
        free(md);
        snprintf(path, sizeof path, "%s/diagnosis.json", out);
        char *js = report_slurp(path);
        CHECK(js != NULL);
        if (js) {
            CHECK(!report_has_non_finite(js));
            CHECK(strstr(js, "\"gap_nuisance\": null") != NULL);
            CHECK(strstr(js, "\"none_moved\": true") != NULL);
            CHECK(strstr(js, "\"refitted\": false") != NULL && strstr(js, "\"refitted\": true") != NULL);
        }
        free(js);
        free(r);
        const char *files[] = {"report.md", "diagnosis.json", "overlay.png", "overlay.dat"};
        for (int k = 0; k < 4; ++k) {
            snprintf(path, sizeof path, "%s/%s", out, files[k]);
            unlink(path);
        }
        rmdir(out);
    }
    dct_measured_free(m);
    dct_model_destroy(model);
    dct_problem_free(problem);
    report_unlink_synth(prefix);
    rmdir(dir);
    return check_report("test_diagnose_report");
}
