// SPDX-License-Identifier: MIT
#define _XOPEN_SOURCE 700 // realpath
/// The vehicle's problem file that recalibrate writes (dct_recal_vehicle_make,
/// dct_recal_write_problem), from a made-up identification and diagnosis, on problem layouts the
/// default car does not have: a linear friction law without mu_k, a problem that already carries
/// an effect the diagnosed one shares a field with, a label map in a folder with a space. No
/// simulation runs: seconds, where tests/test_recalibrate.c runs the whole command.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "dctcal/calibrate.h"
#include "dctcal/effects.h"
#include "dctcal/friction.h"
#include "dctcal/problem_edit.h"
#include "dctcal/recalibrate.h"
#include "diagnose/nuisance.h"

static void edit_or_die(dct_status st, const char *err)
{
    if (st != DCT_OK) {
        fprintf(stderr, "editing the test problem: %s\n", err);
        exit(2);
    }
}

/// An identification at stage `ref` and life_km with every plant factor 1 but the friction's.
static void fake_identify(dct_identify_report *id, const char *ref, double life_km, double level, double drop)
{
    memset(id, 0, sizeof *id);
    for (int i = 0; i < DCT_DIAG_NUISANCE; ++i) id->nuisance[i] = 1.0;
    id->nuisance[DIAG_NU_FRICTION_LEVEL] = level;
    id->nuisance[DIAG_NU_FRICTION_DROP] = drop;
    id->life_km = life_km;
    snprintf(id->reference_stage, sizeof id->reference_stage, "%s", ref);
    snprintf(id->stage, sizeof id->stage, "%s", ref);
}

static void fake_diagnosis(dct_diag_report *d, const char *effect, const double *params, unsigned n)
{
    memset(d, 0, sizeof *d);
    snprintf(d->effect, sizeof d->effect, "%s", effect);
    for (unsigned k = 0; k < n; ++k) d->params[k] = params[k];
    d->param_count = n;
}

/// make + write the vehicle's file from nominal_path; the written file loaded into *out.
static dct_status recalibrate_file(const char *nominal_path, const dct_identify_report *id, const dct_diag_report *d,
                                   const char *out_path, dct_problem **out, char *err, size_t err_size)
{
    *out = NULL;
    dct_problem *p = NULL;
    dct_problem_error pe;
    if (dct_problem_load(nominal_path, &p, &pe) != DCT_OK) {
        snprintf(err, err_size, "nominal: %.400s", pe.message);
        return DCT_ERR_VALUE;
    }
    dct_model *m = dct_model_create(p, err, err_size);
    dct_recal_vehicle v;
    // The plant and friction factors come from the diagnosis's fit at its stage (docs/recalibrate.md):
    // the fakes give them once, in the identification.
    dct_diag_report joint = *d;
    memcpy(joint.nuisance, id->nuisance, sizeof joint.nuisance);
    snprintf(joint.stage, sizeof joint.stage, "%s", id->reference_stage);
    dct_status st = m ? dct_recal_vehicle_make(m, NULL, 0, id, &joint, &v, err, err_size) : DCT_ERR_VALUE;
    if (st == DCT_OK) st = dct_recal_write_problem(p, nominal_path, &v, true, out_path, err, err_size);
    if (st == DCT_OK && dct_problem_load(out_path, out, &pe) != DCT_OK) {
        snprintf(err, err_size, "written: %.400s", pe.message);
        st = DCT_ERR_VALUE;
    }
    dct_model_destroy(m);
    dct_problem_free(p);
    return st;
}

/// The default car without its label map (it names a file beside problems/).
static dct_problem_doc *default_car(void)
{
    char err[512];
    dct_problem_doc *d = NULL;
    edit_or_die(dct_problem_doc_read("problems/sedan_dct6.yaml", &d, err, sizeof err), err);
    edit_or_die(dct_problem_doc_remove(d, "calibration.label_map", err, sizeof err), err);
    return d;
}

/// A linear law (eq. 11) needs no mu_k: the loader takes mu_k = mu_s with a negative k there
/// (only the exponential law cannot carry k without a fall), so recalibrate must too. The fitted
/// law at the reference stage's midpoint then has mu_s x level and k x level x drop.
static void linear_law_without_mu_k_should_recalibrate(const char *dir)
{
    char err[512], nominal[600], written[600];
    dct_problem_doc *d = default_car();
    edit_or_die(dct_problem_doc_set_word(d, "frictions[0].law", "linear", err, sizeof err), err);
    edit_or_die(dct_problem_doc_set_number(d, "vehicle.mass_kg", 1500.1234567, err, sizeof err), err);
    for (int s = 0; s < 3; ++s) {
        char key[64];
        snprintf(key, sizeof key, "frictions[0].stages[%d].mu_k", s);
        edit_or_die(dct_problem_doc_remove(d, key, err, sizeof err), err);
    }
    snprintf(nominal, sizeof nominal, "%s/linear.yaml", dir);
    edit_or_die(dct_problem_doc_write(d, nominal, NULL, err, sizeof err), err);
    dct_problem_doc_free(d);
    dct_identify_report id;
    dct_diag_report dg;
    const double level = 1.05, drop = 1.25;
    fake_identify(&id, "metaphase", 150000.0, level, drop); // metaphase: 100 000 .. 200 000 km
    fake_diagnosis(&dg, "none", NULL, 0);
    snprintf(written, sizeof written, "%s/linear_vehicle.yaml", dir);
    dct_problem *out = NULL;
    dct_status st = recalibrate_file(nominal, &id, &dg, written, &out, err, sizeof err);
    if (st != DCT_OK) fprintf(stderr, "linear law: %s\n", err);
    CHECK(st == DCT_OK);
    if (out) {
        // a plant factor of 1 keeps the user's value as written, more digits than 6 included
        CHECK(out->vehicle->mass_kg == 1500.1234567);
        CHECK(out->frictions[0].law == DCT_FRICTION_LINEAR);
        const dct_friction_stage_def *meta = &out->frictions[0].stages[1];
        // the nominal metaphase: mu_s 0.125, k -0.001731 (problems/sedan_dct6.yaml); 6 digits written
        CHECK_NEAR(meta->mu_s, 0.125 * level, 1e-6);
        CHECK_NEAR(meta->k_per_mps, -0.001731 * level * drop, 1e-8);
        CHECK(meta->mu_k == meta->mu_s);
    }
    dct_problem_free(out);
}

/// A problem that already has pressure_overshoot (lag 30 ms) and a diagnosis of hydraulic_lag
/// (lag 20 ms): every run simulates the problem's effects with the diagnosed one on top
/// (docs/effects.md, the override rule), which replaces the shared lag and keeps the overshoot
/// fraction. The written file must be that plant (the loader refuses two different lags).
static void diagnosed_effect_should_overlay_the_problems(const char *dir)
{
    char err[512], nominal[600], written[600];
    dct_problem_doc *d = default_car();
    edit_or_die(dct_problem_doc_set_number(d, "effects.pressure_overshoot.fraction", 0.1, err, sizeof err), err);
    edit_or_die(dct_problem_doc_set_number(d, "effects.pressure_overshoot.tau_s", 0.03, err, sizeof err), err);
    snprintf(nominal, sizeof nominal, "%s/overshoot.yaml", dir);
    edit_or_die(dct_problem_doc_write(d, nominal, NULL, err, sizeof err), err);
    dct_problem_doc_free(d);
    dct_identify_report id;
    dct_diag_report dg;
    fake_identify(&id, "metaphase", 150000.0, 1.0, 1.0);
    const double lag[2] = {0.02, 0.005};
    fake_diagnosis(&dg, "hydraulic_lag", lag, 2);
    snprintf(written, sizeof written, "%s/overshoot_vehicle.yaml", dir);
    dct_problem *out = NULL;
    dct_status st = recalibrate_file(nominal, &id, &dg, written, &out, err, sizeof err);
    if (st != DCT_OK) fprintf(stderr, "effects: %s\n", err);
    CHECK(st == DCT_OK);
    dct_problem *p = NULL;
    dct_problem_error pe;
    CHECK(dct_problem_load(nominal, &p, &pe) == DCT_OK);
    if (out && p) {
        dct_effects diagnosed, expected;
        memset(&diagnosed, 0, sizeof diagnosed);
        dct_effect_switch_on(dct_effect_find("hydraulic_lag"), lag, &diagnosed);
        expected = dct_effects_overlay(&p->effects, &diagnosed);
        const dct_effect_info *h = dct_effect_find("hydraulic_lag"), *o = dct_effect_find("pressure_overshoot");
        CHECK(dct_effect_get(h, 0, &expected) == 0.02 && dct_effect_get(h, 1, &expected) == 0.005);
        CHECK(dct_effect_get(o, 0, &expected) == 0.1);
        CHECK(memcmp(&out->effects, &expected, sizeof expected) == 0);
    }
    dct_problem_free(p);
    dct_problem_free(out);
    // The file names the effects the reader expects: pressure_overshoot diagnosed on a problem
    // without effects is written as itself, not also as the hydraulic_lag its lag would allow.
    const double overshoot[2] = {0.1, 0.02};
    fake_diagnosis(&dg, "pressure_overshoot", overshoot, 2);
    char plain[600];
    snprintf(plain, sizeof plain, "%s/plain.yaml", dir);
    d = default_car();
    edit_or_die(dct_problem_doc_write(d, plain, NULL, err, sizeof err), err);
    dct_problem_doc_free(d);
    CHECK(recalibrate_file(plain, &id, &dg, written, &out, err, sizeof err) == DCT_OK);
    dct_problem_free(out);
    CHECK(dct_problem_doc_read(written, &d, err, sizeof err) == DCT_OK);
    if (d) {
        CHECK(dct_problem_doc_has(d, "effects.pressure_overshoot.tau_s"));
        CHECK(!dct_problem_doc_has(d, "effects.hydraulic_lag"));
    }
    dct_problem_doc_free(d);
}

/// Each clutch with a friction of its own, both the default car's lining: the fitted friction
/// factors scale both clutches' friction (the nuisance models, docs/diagnose.md), so the off-going
/// clutch's friction must come out as the on-coming one's, as it does when they share one friction.
static void own_frictions_should_scale_like_a_shared_one(const char *dir)
{
    char err[512], nominal[600], written[600];
    dct_problem_doc *d = default_car();
    static const char *names[3] = {"early", "metaphase", "final"};
    static const double life[4] = {0, 100000, 200000, 300000}, mu_s[3] = {0.14, 0.125, 0.11},
                        mu_k[3] = {0.125, 0.100, 0.075}, k[3] = {-0.001384, -0.001731, -0.002077};
    edit_or_die(dct_problem_doc_set_word(d, "frictions[1].name", "k1_lining", err, sizeof err), err);
    edit_or_die(dct_problem_doc_set_word(d, "frictions[1].law", "exponential", err, sizeof err), err);
    for (unsigned s = 0; s < 3; ++s) {
        char key[80];
        snprintf(key, sizeof key, "frictions[1].stages[%u].name", s);
        edit_or_die(dct_problem_doc_set_word(d, key, names[s], err, sizeof err), err);
        const char *keys[5] = {"life_start_km", "life_end_km", "mu_s", "mu_k", "k_per_mps"};
        const double values[5] = {life[s], life[s + 1], mu_s[s], mu_k[s], k[s]};
        for (unsigned j = 0; j < 5; ++j) {
            snprintf(key, sizeof key, "frictions[1].stages[%u].%s", s, keys[j]);
            edit_or_die(dct_problem_doc_set_number(d, key, values[j], err, sizeof err), err);
        }
    }
    edit_or_die(dct_problem_doc_set_word(d, "clutches[0].friction", "k1_lining", err, sizeof err), err);
    snprintf(nominal, sizeof nominal, "%s/own.yaml", dir);
    edit_or_die(dct_problem_doc_write(d, nominal, NULL, err, sizeof err), err);
    dct_problem_doc_free(d);
    dct_identify_report id;
    dct_diag_report dg;
    fake_identify(&id, "metaphase", 120000.0, 1.05, 1.25);
    fake_diagnosis(&dg, "none", NULL, 0);
    snprintf(written, sizeof written, "%s/own_vehicle.yaml", dir);
    dct_problem *out = NULL;
    dct_status st = recalibrate_file(nominal, &id, &dg, written, &out, err, sizeof err);
    if (st != DCT_OK) fprintf(stderr, "own frictions: %s\n", err);
    CHECK(st == DCT_OK);
    if (out) {
        CHECK(strcmp(out->clutches[0].friction, "k1_lining") == 0 &&
              strcmp(out->clutches[1].friction, "wet_lining") == 0);
        for (unsigned s = 0; s < 3; ++s) {
            const dct_friction_stage_def *off = &out->frictions[1].stages[s], *on = &out->frictions[0].stages[s];
            CHECK(off->mu_s == on->mu_s && off->mu_k == on->mu_k && off->k_per_mps == on->k_per_mps);
            CHECK(on->mu_s != mu_s[s]); // the factors were applied
        }
    }
    dct_problem_free(out);
}

/// A worn lining whose fitted fall takes the exponential law's asymptote below the floor mu_min
/// (an independent plant's final stage fits drop x 4 with a slow decay): the file must hold the
/// law the fit's replays ran, max(mu_min, eq. 10 with the scaled values), at every slip. A fall
/// past the lowest asymptote a problem may give is reduced, keeping mu_s and k at lock-up.
static void steep_fall_should_be_written_as_fitted(const char *dir)
{
    char err[512], written[600];
    const double level = 1.05, drops[2] = {4.0, 6.0}, decays[2] = {3.0, 10.0};
    // asymptotes -0.33 (kept) and -2.09 (past the lowest, -2: reduced; beyond the diagnosis's bounds)
    for (int c = 0; c < 2; ++c) {
        dct_identify_report id;
        dct_diag_report dg;
        fake_identify(&id, "final", 250000.0, level, drops[c]); // the final stage's midpoint
        id.nuisance[DIAG_NU_FRICTION_DECAY] = decays[c];
        fake_diagnosis(&dg, "none", NULL, 0);
        snprintf(written, sizeof written, "%s/steep_%d.yaml", dir, c);
        dct_problem *nominal = NULL, *out = NULL;
        dct_problem_error pe;
        CHECK(dct_problem_load("problems/sedan_dct6.yaml", &nominal, &pe) == DCT_OK);
        dct_status st = recalibrate_file("problems/sedan_dct6.yaml", &id, &dg, written, &out, err, sizeof err);
        if (st != DCT_OK) fprintf(stderr, "steep fall %d: %s\n", c, err);
        CHECK(st == DCT_OK);
        if (out && nominal) {
            const dct_friction_def *fd = &nominal->frictions[0];
            dct_friction_stage_def fit;
            diag_nuisance_stage(&fd->stages[2], level, drops[c], decays[c], &fit);
            CHECK(fit.mu_k < fd->mu_min); // the case this test is about
            dct_friction_params file_law, fit_law;
            CHECK(dct_friction_for_life(&out->frictions[0], 250000.0, &file_law) == DCT_OK);
            fit_law = file_law;
            fit_law.mu_s = fit.mu_s;
            fit_law.mu_k = fit.mu_k;
            fit_law.k_per_mps = fit.k_per_mps;
            fit_law.alpha_s_per_m = fit.alpha_s_per_m;
            CHECK_NEAR(file_law.mu_s, fit.mu_s, 1e-6);
            CHECK_NEAR(file_law.k_per_mps, fit.k_per_mps, 1e-8);
            if (c == 0) { // every slip, through the floor crossing (about 3 m/s here)
                for (double vs = 0.0; vs <= 20.0; vs += 0.25) {
                    CHECK_NEAR(dct_friction_mu(&file_law, vs, NULL), dct_friction_mu(&fit_law, vs, NULL), 2e-6);
                }
            } else {
                CHECK(file_law.mu_k >= DCT_FRICTION_MU_K_LOWEST && file_law.mu_k > fit.mu_k);
            }
        }
        dct_problem_free(out);
        dct_problem_free(nominal);
    }
}

/// Layouts the loader takes that a YAML writer can trip on: a BOM and CRLF line ends, a literal
/// block description with unicode and an indented line, quoted numbers, an empty flow `effects`
/// section the diagnosed effect goes into. The written file loads, with the description as it was.
static void unusual_yaml_should_round_trip(const char *dir)
{
    char err[512], nominal[600], written[600];
    snprintf(nominal, sizeof nominal, "%s/unusual.yaml", dir);
    FILE *in = fopen("problems/sedan_dct6.yaml", "rb"), *out = fopen(nominal, "wb");
    CHECK(in && out);
    if (!in || !out) return;
    fputs("\xef\xbb\xbf", out);
    char line[4096];
    while (fgets(line, sizeof line, in)) {
        if (strncmp(line, "description:", 12) == 0) {
            fputs("description: |\r\n  Zürich \xe2\x86\x92 Graz: a \"vehicle\" # not a comment\r\n    indented: "
                  "{not, a, map}\r\n\r\n  last line\r\n",
                  out);
            continue;
        }
        if (strstr(line, "label_map:")) continue;
        line[strcspn(line, "\n")] = '\0';
        char *mu = strstr(line, "mu_s: 0.125,");
        if (mu) *mu = '\0';
        fprintf(out, "%s%s%s\r\n", line, mu ? "mu_s: \"0.125\"," : "", mu ? mu + 12 : "");
    }
    fputs("effects: {}\r\n", out);
    fclose(in);
    fclose(out);
    dct_identify_report id;
    dct_diag_report dg;
    fake_identify(&id, "metaphase", 150000.0, 1.02, 1.1);
    const double drag[1] = {2.5};
    fake_diagnosis(&dg, "clutch_drag", drag, 1);
    snprintf(written, sizeof written, "%s/unusual_vehicle.yaml", dir);
    dct_problem *p = NULL, *w = NULL;
    dct_problem_error pe;
    CHECK(dct_problem_load(nominal, &p, &pe) == DCT_OK);
    if (!p) fprintf(stderr, "unusual: %s\n", pe.message);
    dct_status st = recalibrate_file(nominal, &id, &dg, written, &w, err, sizeof err);
    if (st != DCT_OK) fprintf(stderr, "unusual: %s\n", err);
    CHECK(st == DCT_OK);
    if (p && w) {
        CHECK(p->description && w->description && strcmp(p->description, w->description) == 0);
        CHECK_NEAR(w->frictions[0].stages[1].mu_s, 0.125 * 1.02, 1e-6);
        CHECK(dct_effect_get(dct_effect_find("clutch_drag"), 0, &w->effects) == 2.5);
    }
    dct_problem_free(p);
    dct_problem_free(w);
}

/// A relative label map beside a nominal file in a folder whose name has a space: written
/// absolute, and the file loads from another folder.
static void label_map_in_a_spaced_folder_should_resolve(const char *dir)
{
    char err[512], sub[600], nominal[700], labels[700], written[600], cmd[1600];
    snprintf(sub, sizeof sub, "%s/a folder", dir);
    snprintf(labels, sizeof labels, "%s/car labels.yaml", sub);
    snprintf(cmd, sizeof cmd, "mkdir -p '%s' && cp problems/sedan_dct6.labels.yaml '%s'", sub, labels);
    CHECK(system(cmd) == 0);
    dct_problem_doc *d = default_car();
    edit_or_die(dct_problem_doc_set_string(d, "calibration.label_map", "car labels.yaml", err, sizeof err), err);
    snprintf(nominal, sizeof nominal, "%s/car.yaml", sub);
    edit_or_die(dct_problem_doc_write(d, nominal, NULL, err, sizeof err), err);
    dct_problem_doc_free(d);
    dct_identify_report id;
    dct_diag_report dg;
    fake_identify(&id, "early", 50000.0, 1.0, 1.0);
    fake_diagnosis(&dg, "unknown", NULL, 0);
    snprintf(written, sizeof written, "%s/spaced_vehicle.yaml", dir);
    dct_problem *out = NULL;
    dct_status st = recalibrate_file(nominal, &id, &dg, written, &out, err, sizeof err);
    if (st != DCT_OK) fprintf(stderr, "label map: %s\n", err);
    CHECK(st == DCT_OK);
    if (out) {
        char real[4096];
        CHECK(realpath(labels, real) != NULL);
        CHECK(strcmp(out->calibration.label_map, real) == 0);
    }
    dct_problem_free(out);
}

/// A recording without an engine-torque column: the report names no torque it does not have (no
/// "nan N m" in recalibration.md; recalibration.json's input_torque_nm is null).
static void report_without_torque_should_say_so(const char *dir)
{
    char err[512];
    dct_identify_report id;
    dct_diag_report dg;
    fake_identify(&id, "metaphase", 150000.0, 1.0, 1.0);
    fake_diagnosis(&dg, "none", NULL, 0);
    dct_recal_vehicle v;
    memset(&v, 0, sizeof v);
    v.identify = &id;
    v.diagnosis = &dg;
    v.life_km = 150000.0;
    v.input_torque_nm = NAN;
    v.entry_torque_nm = 130.5;
    v.throttle = 0.4;
    v.level = v.fall = v.gradient = 1.0;
    v.fall_reduced_from = NAN;
    dct_recal_entry nominal, recal;
    memset(&nominal, 0, sizeof nominal);
    memset(&recal, 0, sizeof recal);
    nominal.x[0] = recal.x[0] = 20.0;
    nominal.x[1] = recal.x[1] = 5.5;
    CHECK(dct_recal_write_report(&v, &nominal, &recal, NULL, "car.yaml", dir, err, sizeof err) == DCT_OK);
    char path[600], text[16384];
    snprintf(path, sizeof path, "%s/recalibration.md", dir);
    FILE *fp = fopen(path, "rb");
    size_t n = fp ? fread(text, 1, sizeof text - 1, fp) : 0;
    if (fp) fclose(fp);
    text[n] = '\0';
    CHECK(n > 0);
    CHECK(strstr(text, "nan N m") == NULL && strstr(text, "nan\n") == NULL);
    CHECK_STR_CONTAINS(text, "## The entry at 150000 km and 130.5 N m");
    // The fake diagnosis held no shift out (one shift): the report says so, and only then.
    CHECK_STR_CONTAINS(text, "Warning: one shift only");
    dct_diag_report held = *v.diagnosis;
    held.holdout = true;
    v.diagnosis = &held;
    CHECK(dct_recal_write_report(&v, &nominal, &recal, NULL, "car.yaml", dir, err, sizeof err) == DCT_OK);
    fp = fopen(path, "rb");
    n = fp ? fread(text, 1, sizeof text - 1, fp) : 0;
    if (fp) fclose(fp);
    text[n] = '\0';
    CHECK(n > 0 && strstr(text, "one shift only") == NULL);
}

/// Without a torque column the entry is read at the torque it is simulated at: the vehicle's
/// engine at the shift's throttle, the one level calibrate makes for a problem without torque
/// levels, not the tables' first breakpoint (60 N m in the default car, a part load at throttle
/// 0.2 against the shift's 0.4).
static void entry_without_torque_should_be_the_shifts_own(const char *dir)
{
    char err[512], path[600];
    dct_problem_doc *d = default_car();
    edit_or_die(dct_problem_doc_remove(d, "calibration.torque_levels", err, sizeof err), err);
    snprintf(path, sizeof path, "%s/no_levels.yaml", dir);
    edit_or_die(dct_problem_doc_write(d, path, NULL, err, sizeof err), err);
    dct_problem_doc_free(d);
    dct_problem *with = NULL, *without = NULL;
    dct_problem_error pe;
    CHECK(dct_problem_load("problems/sedan_dct6.yaml", &with, &pe) == DCT_OK);
    CHECK(dct_problem_load(path, &without, &pe) == DCT_OK);
    dct_model *mw = with ? dct_model_create(with, err, sizeof err) : NULL;
    dct_model *mo = without ? dct_model_create(without, err, sizeof err) : NULL;
    CHECK(mw && mo);
    if (mw && mo) {
        dct_calib_level *levels = NULL;
        size_t n = 0;
        CHECK(dct_calib_levels_make(without, mo, &levels, &n, err, sizeof err) == DCT_OK && n == 1);
        dct_recal_vehicle v;
        memset(&v, 0, sizeof v);
        v.input_torque_nm = NAN;
        double torque = NAN;
        CHECK(dct_recal_entry_torque(with, mw, &v, &torque, err, sizeof err) == DCT_OK);
        if (levels) CHECK(torque == levels[0].input_torque_nm);
        CHECK(torque != with->calibration.torque_levels[0].input_torque_Nm);
        v.input_torque_nm = 97.25; // a logged torque is taken as it is
        CHECK(dct_recal_entry_torque(with, mw, &v, &torque, err, sizeof err) == DCT_OK && torque == 97.25);
        dct_calib_levels_free(levels, n);
    }
    dct_model_destroy(mw);
    dct_model_destroy(mo);
    dct_problem_free(with);
    dct_problem_free(without);
}

int main(void)
{
    char dir[] = "/tmp/dctcal_recal_write_XXXXXX";
    if (!mkdtemp(dir)) return 2;
    linear_law_without_mu_k_should_recalibrate(dir);
    diagnosed_effect_should_overlay_the_problems(dir);
    own_frictions_should_scale_like_a_shared_one(dir);
    label_map_in_a_spaced_folder_should_resolve(dir);
    unusual_yaml_should_round_trip(dir);
    report_without_torque_should_say_so(dir);
    entry_without_torque_should_be_the_shifts_own(dir);
    steep_fall_should_be_written_as_fitted(dir);
    char cmd[600];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd) != 0) fprintf(stderr, "cannot remove %s\n", dir);
    return check_report("test_recalibrate_write");
}
