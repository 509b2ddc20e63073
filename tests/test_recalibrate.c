// SPDX-License-Identifier: MIT
/// dctcal recalibrate end to end on a synthetic vehicle whose truth the command is not told: the
/// default car with a small search budget, driven by an open-loop TCU of its own (no off-going
/// step, an early release, a 25 % torque cut), worn to 175 000 km and with a hydraulic lag.
/// The identified life's interval holds the truth; the vehicle's problem file loads, carries the
/// logged controller and, at the identified life, the fitted friction; and the recalibrated
/// entry, simulated on the plant that made the data (not on the corrected model, where it wins by
/// construction), costs no more than the nominal entry. A bad search option is refused before any
/// work, leaving no output folder.
///
/// Also a tool: `test_recalibrate --gap PROBLEM STAGE|LIFE_KM CSV...` prints, per shift, the
/// normalised gap (docs/diagnose.md) of PROBLEM's model replaying the shift at STAGE (or at the
/// friction law of LIFE_KM), before any fit
/// (tools/dev1_recalibrate.py measures the prediction of a held-out shift with it).
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <jansson.h>

#include "check.h"
#include "cli_run.h"
#include "dctcal/calibrate.h"
#include "dctcal/diagnose.h"
#include "dctcal/friction.h"
#include "dctcal/problem_edit.h"
#include "dctcal/synth.h"
#include "sim_fixture.h"

static char dir[256], small_path[512], truth_path[512];
static const double truth_life_km = 175000.0, truth_lag_s = 0.04;

static void edit_or_die(dct_status st, const char *err)
{
    if (st != DCT_OK) {
        fprintf(stderr, "editing the test problem: %s\n", err);
        exit(2);
    }
}

/// The default car at fast fidelity, one torque level, no label map, 12 simulations a search, with
/// its own open-loop TCU; and the plant that makes the data: the same with the lag.
static void write_problems(void)
{
    char err[512];
    dct_problem_doc *d = NULL;
    edit_or_die(dct_problem_doc_read("problems/sedan_dct6.yaml", &d, err, sizeof err), err);
    edit_or_die(dct_problem_doc_set_word(d, "calibration.fidelity", "fast", err, sizeof err), err);
    edit_or_die(dct_problem_doc_set_number(d, "calibration.max_evaluations", 12, err, sizeof err), err);
    edit_or_die(dct_problem_doc_remove(d, "calibration.label_map", err, sizeof err), err);
    edit_or_die(dct_problem_doc_remove(d, "calibration.torque_levels", err, sizeof err), err);
    edit_or_die(dct_problem_doc_set_number(d, "calibration.torque_levels[0].input_torque_Nm", 130, err, sizeof err),
                err);
    edit_or_die(dct_problem_doc_set_word(d, "shift.control", "paper", err, sizeof err), err);
    edit_or_die(dct_problem_doc_set_word(d, "shift.off_going_step", "false", err, sizeof err), err);
    edit_or_die(dct_problem_doc_set_number(d, "shift.holding_pressure_bar", 3.0, err, sizeof err), err);
    edit_or_die(dct_problem_doc_set_number(d, "shift.off_going_release_delay_s", 0.01, err, sizeof err), err);
    edit_or_die(dct_problem_doc_set_word(d, "engine.intervention.enabled", "false", err, sizeof err), err);
    edit_or_die(dct_problem_doc_set_number(d, "engine.torque_reduction.fraction", 0.25, err, sizeof err), err);
    edit_or_die(dct_problem_doc_set_number(d, "engine.torque_reduction.delay_s", 0.02, err, sizeof err), err);
    edit_or_die(dct_problem_doc_set_number(d, "engine.torque_reduction.restore_time_s", 0.05, err, sizeof err), err);
    snprintf(small_path, sizeof small_path, "%s/small.yaml", dir);
    edit_or_die(dct_problem_doc_write(d, small_path, "test_recalibrate: the nominal car", err, sizeof err), err);
    edit_or_die(dct_problem_doc_set_number(d, "effects.hydraulic_lag.tau_s", truth_lag_s, err, sizeof err), err);
    edit_or_die(dct_problem_doc_set_number(d, "effects.hydraulic_lag.dead_time_s", 0.0, err, sizeof err), err);
    snprintf(truth_path, sizeof truth_path, "%s/truth.yaml", dir);
    edit_or_die(
        dct_problem_doc_write(d, truth_path, "test_recalibrate: the plant that makes the data", err, sizeof err), err);
    dct_problem_doc_free(d);
}

/// Three shifts of the truth plant at three calibrations, their sidecars without a stage.
static void write_shifts(char csv[3][600])
{
    for (unsigned j = 0; j < 3; ++j) {
        dct_synth_def sd = dct_synth_def_default();
        sd.life_km = truth_life_km;
        sd.rise_rate_bar_per_s = 12.0 + 10.0 * j;
        sd.max_pressure_bar = 5.0 + 0.5 * j;
        sd.seed = 400 + j;
        sd.fidelity = DCT_FIDELITY_FAST;
        char prefix[512], err[512], sidecar[560];
        snprintf(prefix, sizeof prefix, "%s/shift%u", dir, j);
        dct_status st = dct_synth_write(truth_path, &sd, prefix, err, sizeof err);
        if (st != DCT_OK) fprintf(stderr, "synth: %s\n", err);
        CHECK(st == DCT_OK);
        snprintf(csv[j], 600, "%s.csv", prefix);
        snprintf(sidecar, sizeof sidecar, "%s.json", prefix);
        json_error_t je;
        json_t *s = json_load_file(sidecar, 0, &je);
        CHECK(s != NULL);
        if (!s) continue;
        json_object_del(s, "stage");
        CHECK(json_dump_file(s, sidecar, JSON_INDENT(1)) == 0);
        json_decref(s);
    }
}

/// The cost of (rise, max) on the problem at path, at life_km and input torque_nm.
static double cost_on(const char *path, double torque_nm, double life_km, const double x[2])
{
    dct_problem *p = NULL;
    dct_problem_error pe;
    if (dct_problem_load(path, &p, &pe) != DCT_OK) return NAN;
    char msg[512];
    dct_model *m = dct_model_create(p, msg, sizeof msg);
    p->calibration.torque_levels[0].input_torque_Nm = torque_nm;
    p->calibration.torque_level_count = 1;
    dct_calib_level *levels = NULL;
    size_t n = 0;
    double cost = NAN;
    if (m && dct_calib_levels_make(p, m, &levels, &n, msg, sizeof msg) == DCT_OK) {
        dct_calib_point base, pt;
        dct_calib_life_point(life_km, &base);
        dct_calib_point_at_level(p, &base, 0, &levels[0], &pt);
        dct_calib_objective obj = {p, levels[0].model, pt, DCT_FIDELITY_FAST, 0.0};
        dct_eval e;
        memset(&e, 0, sizeof e);
        if (dct_calib_evaluate(&obj, x, &e) == DCT_OK) cost = e.cost;
        dct_calib_levels_free(levels, n);
    }
    dct_model_destroy(m);
    dct_problem_free(p);
    return cost;
}

static double num(json_t *o, const char *key)
{
    return json_number_value(json_object_get(o, key));
}

static void check_outputs(const char *out)
{
    const char *files[] = {
        "problem.yaml",       "nominal/problem.yaml",   "calibration.csv",          "calibration.json",
        "calibration.dcm",    "calibration.cdfx",       "nominal/calibration.json", "recalibration.md",
        "recalibration.json", "identify/identify.json", "diagnosis/diagnosis.json"};
    for (size_t i = 0; i < sizeof files / sizeof files[0]; ++i) {
        char path[800];
        struct stat st;
        snprintf(path, sizeof path, "%s/%s", out, files[i]);
        if (stat(path, &st) != 0) fprintf(stderr, "missing %s\n", path);
        CHECK(stat(path, &st) == 0 && st.st_size > 0);
    }
}

static void check_vehicle_problem(const char *out, json_t *rep)
{
    char path[700];
    snprintf(path, sizeof path, "%s/problem.yaml", out);
    dct_problem *p = NULL;
    dct_problem_error pe;
    CHECK(dct_problem_load(path, &p, &pe) == DCT_OK);
    if (!p) return;
    // The logged controller (the TCU of write_problems) is the vehicle's problem's controller.
    CHECK(p->shift->control == DCT_SHIFT_CONTROL_PAPER);
    CHECK(!p->shift->off_going_step);
    CHECK(p->engine->torque_reduction.enabled && !p->engine->intervention.enabled);
    CHECK_NEAR(p->engine->torque_reduction.fraction, 0.25, 0.01); // the identification's bound (test_controller_id)
    CHECK_NEAR(p->shift->holding_pressure_bar, 3.0, 1e-3);
    // Every plant factor is in the file, the recording gains too (6 significant digits written).
    json_t *factors = json_object_get(rep, "plant_factors");
    CHECK_NEAR(p->engine->reported_torque_factor, num(factors, "engine_torque"), 1e-5);
    CHECK_NEAR(p->vehicle->speed_reading_gain, num(factors, "vehicle_speed_gain"), 1e-5);
    // At the identified life the written law is the fitted one: mu_s = the ratio x the nominal law there.
    double life = num(rep, "life_km"), ratio = num(rep, "friction_level");
    dct_problem *nominal = NULL;
    CHECK(dct_problem_load(small_path, &nominal, &pe) == DCT_OK);
    dct_friction_params fitted, law;
    CHECK(dct_friction_for_life(&p->frictions[0], life, &fitted) == DCT_OK);
    CHECK(dct_friction_for_life(&nominal->frictions[0], life, &law) == DCT_OK);
    CHECK_NEAR(fitted.mu_s / law.mu_s, ratio, 1e-5); // 6 significant digits written
    // The effect the diagnosis named is the plant's (a sensor delay would not be written).
    const char *effect = json_string_value(json_object_get(rep, "effect"));
    const dct_effect_info *e = effect ? dct_effect_find(effect) : NULL;
    if (e) CHECK(dct_effect_active(e, &p->effects));
    dct_problem_free(nominal);
    dct_problem_free(p);
}

static void test_synthetic_vehicle(void)
{
    char csv[3][600], out[600];
    write_shifts(csv);
    snprintf(out, sizeof out, "%s/vehicle", dir);
    static char log[65536];
    int code = cli_runf(log, sizeof log, "'%s' recalibrate '%s' '%s' '%s' '%s' --out '%s' --no-verify --quiet",
                        DCTCAL_BINARY, small_path, csv[0], csv[1], csv[2], out);
    if (code != 0) fprintf(stderr, "recalibrate: %s\n", log);
    CHECK(code == 0);
    check_outputs(out);
    char path[700];
    snprintf(path, sizeof path, "%s/recalibration.json", out);
    json_error_t je;
    json_t *rep = json_load_file(path, 0, &je);
    CHECK(rep != NULL);
    if (!rep) return;
    fprintf(stderr, "identified life %.0f km (%.0f .. %.0f), effect %s\n", num(rep, "life_km"), num(rep, "life_low_km"),
            num(rep, "life_high_km"), json_string_value(json_object_get(rep, "effect")));
    CHECK(num(rep, "life_low_km") <= truth_life_km && truth_life_km <= num(rep, "life_high_km"));
    check_vehicle_problem(out, rep);
    // Both entries on the plant that made the data, at its true life and the vehicle's torque.
    double torque = num(rep, "input_torque_nm"), xn[2], xr[2];
    json_t *ne = json_object_get(rep, "nominal_entry"), *re = json_object_get(rep, "recalibrated_entry");
    xn[0] = num(ne, "rise_rate_bar_per_s");
    xn[1] = num(ne, "max_pressure_bar");
    xr[0] = num(re, "rise_rate_bar_per_s");
    xr[1] = num(re, "max_pressure_bar");
    double cn = cost_on(truth_path, torque, truth_life_km, xn), cr = cost_on(truth_path, torque, truth_life_km, xr);
    fprintf(stderr, "on the truth plant: nominal entry (%.2f, %.3f) cost %.5f, recalibrated (%.2f, %.3f) cost %.5f\n",
            xn[0], xn[1], cn, xr[0], xr[1], cr);
    // No more than the nominal entry, up to the cost's noise between repeated fast simulations
    // (dct_calib_cost_noise_rel: results/bench_calibrate.md, "Cost noise").
    CHECK(isfinite(cn) && isfinite(cr) && cr <= cn * (1.0 + dct_calib_cost_noise_rel(DCT_FIDELITY_FAST)));
    json_decref(rep);
}

/// The normalised gap of the shift at csv replayed through the problem at path, at `stage`, before
/// any fit (the --gap tool's measure).
static double gap_of(const char *path, const char *csv, const char *stage)
{
    fixture f = {0};
    dct_problem_error pe;
    char err[1024];
    if (dct_problem_load(path, &f.problem, &pe) != DCT_OK) return NAN;
    f.model = dct_model_create(f.problem, err, sizeof err);
    dct_diag_def def = dct_diag_def_default();
    def.problem = f.problem;
    dct_measured *m = NULL, *w = NULL;
    double t0, t1, gap = NAN;
    dct_diag_stats st;
    if (f.model && dct_measured_load(csv, &m, err, sizeof err) == DCT_OK) {
        free(m->stage);
        m->stage = strdup(stage);
        dct_diag_window(f.model, m, &t0, &t1);
        if (dct_measured_window(m, t0, t1, &w) == DCT_OK &&
            dct_diag_shift_stats(f.model, w, NULL, &def, &st, err, sizeof err) == DCT_OK)
            gap = st.normalised_gap;
    }
    dct_measured_free(w);
    dct_measured_free(m);
    dct_model_destroy(f.model);
    dct_problem_free(f.problem);
    return gap;
}

/// The recording properties a vehicle's problem carries (engine.reported_torque_factor,
/// vehicle.speed_reading_gain, a lagging channel under `recording`): synth records through them
/// and a replay undoes them, so a
/// recording made with them replays through its own problem as well as a plain recording through
/// the plain problem (the same noise seed: the same gap up to the replay's sampling), while the
/// plain problem misses a 6 % torque report, a 2 % speed reading and a 12 ms lag: its gap is larger by more
/// than that sampling tolerance (10 %).
static void test_recording_gains(void)
{
    char err[512], gains[600], plain_csv[600], gains_csv[600];
    dct_problem_doc *d = NULL;
    edit_or_die(dct_problem_doc_read(small_path, &d, err, sizeof err), err);
    edit_or_die(dct_problem_doc_set_number(d, "engine.reported_torque_factor", 1.06, err, sizeof err), err);
    edit_or_die(dct_problem_doc_set_number(d, "vehicle.speed_reading_gain", 1.02, err, sizeof err), err);
    edit_or_die(dct_problem_doc_set_word(d, "recording.delay_channel", "odd_hub_speed_rpm", err, sizeof err), err);
    edit_or_die(dct_problem_doc_set_number(d, "recording.delay_s", 0.012, err, sizeof err), err);
    snprintf(gains, sizeof gains, "%s/gains.yaml", dir);
    edit_or_die(dct_problem_doc_write(d, gains, NULL, err, sizeof err), err);
    dct_problem_doc_free(d);
    const char *paths[2] = {small_path, gains};
    char *csv[2] = {plain_csv, gains_csv};
    for (int k = 0; k < 2; ++k) {
        dct_synth_def sd = dct_synth_def_default();
        sd.stage = "metaphase";
        sd.seed = 77;
        sd.fidelity = DCT_FIDELITY_FAST;
        char prefix[560];
        snprintf(prefix, sizeof prefix, "%s/gains%d", dir, k);
        CHECK(dct_synth_write(paths[k], &sd, prefix, err, sizeof err) == DCT_OK);
        snprintf(csv[k], 600, "%s.csv", prefix);
    }
    double g_plain = gap_of(small_path, plain_csv, "metaphase"), g_own = gap_of(gains, gains_csv, "metaphase"),
           g_missed = gap_of(small_path, gains_csv, "metaphase");
    fprintf(stderr, "recording gains: plain %.3f, own problem %.3f, missed %.3f\n", g_plain, g_own, g_missed);
    CHECK(isfinite(g_plain) && isfinite(g_own) && isfinite(g_missed));
    CHECK(fabs(g_own - g_plain) <= 0.1 * g_plain);
    CHECK(g_missed > 1.1 * g_plain);
}

static void test_bad_option(void)
{
    char csv[600], out[600];
    snprintf(csv, sizeof csv, "%s/shift0.csv", dir);
    snprintf(out, sizeof out, "%s/refused", dir);
    char log[4096];
    int code = cli_runf(log, sizeof log, "'%s' recalibrate '%s' '%s' --out '%s' --set no_such_setting=1", DCTCAL_BINARY,
                        small_path, csv, out);
    CHECK(code == 2);
    CHECK_STR_CONTAINS(log, "no_such_setting");
    struct stat st;
    CHECK(stat(out, &st) != 0); // nothing made
}

/// A life in km as the tool's STAGE argument: the whole text a number, else NAN (a stage name).
static double life_argument(const char *text)
{
    char *end = NULL;
    double v = strtod(text, &end);
    return end != text && *end == '\0' && isfinite(v) && v >= 0.0 ? v : NAN;
}

/// Every stage of every friction holds the law at life_km (dct_friction_for_life), so a replay
/// at any stage runs the problem at that life: a vehicle's problem describes its friction there.
static bool hold_law_at_life(dct_problem *p, double life_km)
{
    for (unsigned i = 0; i < p->friction_count; ++i) {
        dct_friction_def *fd = &p->frictions[i];
        dct_friction_params law;
        if (dct_friction_for_life(fd, life_km, &law) != DCT_OK) return false;
        for (unsigned s = 0; s < fd->stage_count; ++s) {
            fd->stages[s].mu_s = law.mu_s;
            fd->stages[s].mu_k = law.mu_k;
            fd->stages[s].k_per_mps = law.k_per_mps;
            fd->stages[s].alpha_s_per_m = law.alpha_s_per_m;
        }
    }
    return true;
}

/// The tool mode: each shift's gap before any fit, replayed at STAGE, or at the life LIFE_KM
/// when the argument is a number.
static int gap_tool(int argc, char **argv)
{
    fixture f = {0};
    dct_problem_error pe;
    if (dct_problem_load(argv[2], &f.problem, &pe) != DCT_OK) {
        fprintf(stderr, "%s\n", pe.message);
        return 3;
    }
    char err[1024];
    double life_km = life_argument(argv[3]);
    const char *stage = argv[3];
    if (isfinite(life_km)) {
        if (f.problem->friction_count == 0 || f.problem->frictions[0].stage_count == 0 ||
            !hold_law_at_life(f.problem, life_km)) {
            fprintf(stderr, "%s: no friction law at %g km\n", argv[2], life_km);
            dct_problem_free(f.problem);
            return 3;
        }
        stage = f.problem->frictions[0].stages[0].name; // every stage holds that life's law
    }
    f.model = dct_model_create(f.problem, err, sizeof err);
    if (!f.model) {
        fprintf(stderr, "%s\n", err);
        return 3;
    }
    dct_diag_def def = dct_diag_def_default();
    def.problem = f.problem;
    int rc = 0;
    for (int i = 4; i < argc; ++i) {
        dct_measured *m = NULL, *w = NULL;
        double t0, t1;
        dct_diag_stats st;
        if (dct_measured_load(argv[i], &m, err, sizeof err) != DCT_OK) {
            fprintf(stderr, "%s\n", err);
            return 3;
        }
        free(m->stage);
        m->stage = strdup(stage);
        dct_diag_window(f.model, m, &t0, &t1);
        if (dct_measured_window(m, t0, t1, &w) == DCT_OK &&
            dct_diag_shift_stats(f.model, w, NULL, &def, &st, err, sizeof err) == DCT_OK) {
            printf("%s %.6g\n", argv[i], st.normalised_gap);
        } else {
            fprintf(stderr, "%s: %s\n", argv[i], err);
            rc = 1;
        }
        dct_measured_free(w);
        dct_measured_free(m);
    }
    dct_model_destroy(f.model);
    dct_problem_free(f.problem);
    return rc;
}

int main(int argc, char **argv)
{
    if (argc >= 5 && strcmp(argv[1], "--gap") == 0) return gap_tool(argc, argv);
    snprintf(dir, sizeof dir, "/tmp/dctcal_recal_XXXXXX");
    if (!mkdtemp(dir)) return 2;
    write_problems();
    test_recording_gains();
    test_synthetic_vehicle();
    test_bad_option();
    if (check_failures == 0 && !getenv("DCTCAL_TEST_KEEP")) { // DCTCAL_TEST_KEEP=1: look at what it made
        char cmd[400];
        snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
        if (system(cmd) != 0) fprintf(stderr, "cannot remove %s\n", dir);
    } else {
        fprintf(stderr, "kept %s\n", dir);
    }
    return check_report("test_recalibrate");
}
