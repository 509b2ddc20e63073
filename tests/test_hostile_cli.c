// SPDX-License-Identifier: MIT
/// Hostile command lines and inputs (issue 9, items 7, 8, 10, 13, 15): every numeric option
/// of every command takes the problem file's strict number grammar (exit 2 with the option,
/// the value and what was expected); no argument, option, --effect or --set is dropped
/// silently; absurd measured values are refused at load (exit 3); no JSON file holds inf
/// or nan; a measured shift given twice is refused (exit 2); a long recording is cut to its
/// shift window. Hostile review (items 10, 11, 12, 14): numeric options within physical
/// ranges, no repeated options or effect parameters, control characters escaped in every
/// echo, -0 read as 0, '+' refused in whole numbers, compare.md's command as run.
/// Every command runs under `timeout`, so a run the old code would start
/// (and never finish) fails the check instead of hanging the suite.
#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <jansson.h>

#include "base/json.h"
#include "check.h"
#include "cli_run.h"
#include "dctcal/diagnose.h"
#include "dctcal/measured.h"

#define PROBLEM "problems/sedan_dct6.yaml"

static char tmpdir[256];

/// True when the file at path is one valid JSON document (jansson is strict RFC 8259: inf,
/// nan, NaN and Infinity are not JSON; a key given twice is refused too).
static bool json_file_valid(const char *path)
{
    json_error_t e;
    json_t *doc = json_load_file(path, JSON_REJECT_DUPLICATES, &e);
    if (!doc) fprintf(stderr, "%s:%d: not valid JSON: %s\n", path, e.line, e.text);
    json_decref(doc);
    return doc != NULL;
}

/* ---- fixtures ---- */

/// PREFIX.csv/.json from synth at fast fidelity; false if it failed.
static bool synth(const char *prefix, int seed)
{
    char cmd[1024], out[4096];
    snprintf(cmd, sizeof cmd, "%s synth %s --fidelity fast --seed %d --quiet --out %s", DCTCAL_BINARY, PROBLEM, seed,
             prefix);
    return cli_run_timed(cmd, out, sizeof out) == 0;
}

static bool copy_file(const char *from, const char *to)
{
    char *s = cli_read_text(from, NULL);
    FILE *f = s ? fopen(to, "wb") : NULL;
    bool ok = f && fputs(s, f) >= 0;
    if (f) ok = fclose(f) == 0 && ok;
    free(s);
    return ok;
}

/* ---- item 13: strict numbers on every command ---- */

typedef struct bad_number_case {
    const char *command; ///< everything before the option, %s = the binary, the problem
    const char *option;
    bool integer;
} bad_number_case;

static void numbers_should_follow_the_file_grammar_on_every_command(void)
{
    // A malformed value must stop the command before it runs anything (exit 2); the outputs
    // go to tmpdir/n; the measured files need not exist (options are checked first).
    static const bad_number_case cases[] = {
        {"simulate %s --fidelity fast --no-plot", "rise-rate", false},
        {"simulate %s --fidelity fast --no-plot", "max-pressure", false},
        {"simulate %s --fidelity fast --no-plot", "life-km", false},
        {"simulate %s --fidelity fast --no-plot", "life-engagements", false},
        {"sweep %s --fidelity fast --grid 2x2", "threads", true},
        {"sweep %s --fidelity fast --grid 2x2", "life-km", false},
        {"optimize %s --fidelity fast --no-verify --set max_evals=2", "threads", true},
        {"optimize %s --fidelity fast --no-verify --set max_evals=2", "life-km", false},
        {"calibrate %s --fidelity fast", "threads", true},
        {"compare %s --fidelity fast", "threads", true},
        {"synth %s --fidelity fast", "seed", true},
        {"synth %s --fidelity fast", "noise-rpm", false},
        {"synth %s --fidelity fast", "sample-hz", false},
        {"synth %s --fidelity fast", "rise-rate", false},
        {"diagnose %s nowhere.csv", "threads", true},
        {"diagnose %s nowhere.csv", "fit-evaluations", true},
        {"diagnose %s nowhere.csv", "refit", true},
        {"blindtest %s --cases 1 --shifts 1 --fit-evaluations 5", "seed", true},
        {"blindtest %s --shifts 1 --fit-evaluations 5", "cases", true},
        {"blindtest %s --cases 1 --fit-evaluations 5", "shifts", true},
        {"blindtest %s --cases 1 --shifts 1", "fit-evaluations", true},
        {"blindtest %s --cases 1 --shifts 1 --fit-evaluations 5", "perturb", false},
        {"blindtest %s --cases 1 --shifts 1 --fit-evaluations 5", "refit", true},
    };
    // Trailing junk, hex, inf/nan, overflow, spaces, an empty value, a lone exponent.
    static const char *const bad_any[] = {"3junk", "0x10", "inf", "-inf", "nan", "1e999", " 5", "5 ", "", "1e", "1,5"};
    // What an integer option also refuses: a fraction, an exponent, a leading zero, a huge value.
    static const char *const bad_integer[] = {"1.9", "1e300", "1e1", "02", "99999999999999999999", "-1"};
    char fmt[512], cmd[1024], out[8192], needle[128];
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; ++c) {
        size_t nb =
            sizeof bad_any / sizeof bad_any[0] + (cases[c].integer ? sizeof bad_integer / sizeof bad_integer[0] : 0);
        for (size_t b = 0; b < nb; ++b) {
            const char *v = b < sizeof bad_any / sizeof bad_any[0]
                                ? bad_any[b]
                                : bad_integer[b - sizeof bad_any / sizeof bad_any[0]];
            snprintf(fmt, sizeof fmt, "%%s %s --%s '%%s' --out %s/n", cases[c].command, cases[c].option, tmpdir);
            snprintf(cmd, sizeof cmd, fmt, DCTCAL_BINARY, PROBLEM, v);
            int rc = cli_run_timed(cmd, out, sizeof out);
            snprintf(needle, sizeof needle, "--%s '%s': expected a ", cases[c].option, v);
            if (rc != 2 || !strstr(out, needle)) {
                fprintf(stderr, "  %s -> exit %d: %s\n", cmd, rc, out);
            }
            CHECK(rc == 2);
            CHECK_STR_CONTAINS(out, needle);
        }
    }
    // A leading '+' is no whole number (decimal digits with an optional minus only, as in
    // the problem file): refused before anything runs, with the message's own wording.
    snprintf(cmd, sizeof cmd, "%s diagnose %s %s/a.csv %s/a.csv --threads +2 --out %s/n", DCTCAL_BINARY, PROBLEM,
             tmpdir, tmpdir, tmpdir);
    CHECK(cli_run_timed(cmd, out, sizeof out) == 2);
    CHECK_STR_CONTAINS(out, "--threads '+2': expected a whole number in 1..8 (decimal digits only)");
    // A well-formed number outside the documented range is refused the same way.
    snprintf(cmd, sizeof cmd, "%s diagnose %s %s/a.csv --refit 13 --out %s/n", DCTCAL_BINARY, PROBLEM, tmpdir, tmpdir);
    CHECK(cli_run_timed(cmd, out, sizeof out) == 2);
    CHECK_STR_CONTAINS(out, "--refit '13': expected a whole number in 0..12");
}

static void grid_should_be_two_strict_integers(void)
{
    static const char *const bad[] = {"3x3junk", "4294967298x3", "3x4294967298", "3.5x3", "3x",
                                      "x3",      "3x 3",         " 3x3",         "1x3",   "3x202",
                                      "0x3x3",   "3x3x3",        "1e1x3",        "03x3",  "-3x3"};
    char cmd[1024], out[8192], needle[128];
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        snprintf(cmd, sizeof cmd, "%s sweep %s --fidelity fast --grid '%s' --out %s/g", DCTCAL_BINARY, PROBLEM, bad[i],
                 tmpdir);
        snprintf(needle, sizeof needle, "--grid '%s': expected NxM", bad[i]);
        int rc = cli_run_timed(cmd, out, sizeof out);
        if (rc != 2) fprintf(stderr, "  --grid '%s' -> exit %d\n", bad[i], rc);
        CHECK(rc == 2);
        CHECK_STR_CONTAINS(out, needle);
    }
}

static void effect_and_setting_numbers_should_be_strict(void)
{
    static const char *const bad[] = {"0x1p-5", "0.01junk", "inf", "nan", " 0.01", "0.01 ", "", "1e"};
    char cmd[1024], out[8192], needle[160];
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        snprintf(cmd, sizeof cmd,
                 "%s simulate %s --fidelity fast --no-plot --effect 'hydraulic_lag:tau_s=%s' --out %s/e", DCTCAL_BINARY,
                 PROBLEM, bad[i], tmpdir);
        snprintf(needle, sizeof needle, "tau_s=%s: expected a decimal number in", bad[i]);
        CHECK(cli_run_timed(cmd, out, sizeof out) == 2);
        CHECK_STR_CONTAINS(out, needle);
        snprintf(cmd, sizeof cmd, "%s synth %s --fidelity fast --effect 'sensor_offset:s=%s' --out %s/e", DCTCAL_BINARY,
                 PROBLEM, bad[i], tmpdir);
        snprintf(needle, sizeof needle, "s=%s: expected a number in", bad[i]);
        CHECK(cli_run_timed(cmd, out, sizeof out) == 2);
        CHECK_STR_CONTAINS(out, needle);
        // --set values (numbers of the search definition) take the same grammar.
        snprintf(cmd, sizeof cmd, "%s optimize %s --fidelity fast --no-verify --set 'fd_step=%s' --out %s/e",
                 DCTCAL_BINARY, PROBLEM, bad[i], tmpdir);
        snprintf(needle, sizeof needle, "\"fd_step\" = \"%s\": expected a number", bad[i]);
        CHECK(cli_run_timed(cmd, out, sizeof out) == 2);
        CHECK_STR_CONTAINS(out, needle);
    }
    snprintf(cmd, sizeof cmd, "%s optimize %s --fidelity fast --no-verify --set max_evals=0x10 --out %s/e",
             DCTCAL_BINARY, PROBLEM, tmpdir);
    CHECK(cli_run_timed(cmd, out, sizeof out) == 2);
    CHECK_STR_CONTAINS(out, "\"max_evals\" = \"0x10\": expected an integer");
    // A sensor offset on a channel the recording does not have is an error, not a no-op.
    snprintf(cmd, sizeof cmd, "%s synth %s --fidelity fast --effect 'sensor_offset:channel=no_such_rpm' --out %s/e",
             DCTCAL_BINARY, PROBLEM, tmpdir);
    CHECK(cli_run_timed(cmd, out, sizeof out) == 2);
    CHECK_STR_CONTAINS(out, "channel=no_such_rpm: expected a recorded column");
}

/* ---- item 8: no silent caps ---- */

static void no_argument_should_be_dropped(void)
{
    char *cmd = malloc(65536), out[8192], path[512];
    if (!cmd) return;
    // 16 valid effects and a bad 17th: the 17th is read (an error), not dropped.
    int n = snprintf(cmd, 65536, "%s simulate %s --fidelity fast --no-plot --out %s/c", DCTCAL_BINARY, PROBLEM, tmpdir);
    for (int i = 0; i < 16; ++i) n += snprintf(cmd + n, 65536 - (size_t)n, " --effect clutch_drag");
    snprintf(cmd + n, 65536 - (size_t)n, " --effect no_such_effect");
    CHECK(cli_run_timed(cmd, out, sizeof out) == 2);
    CHECK_STR_CONTAINS(out, "unknown effect 'no_such_effect'");
    // The same for synth; and 40 valid effects whose names pass 1 KiB all reach the truth file.
    n = snprintf(cmd, 65536, "%s synth %s --fidelity fast --quiet --out %s/c", DCTCAL_BINARY, PROBLEM, tmpdir);
    for (int i = 0; i < 16; ++i) n += snprintf(cmd + n, 65536 - (size_t)n, " --effect clutch_drag");
    snprintf(cmd + n, 65536 - (size_t)n, " --effect no_such_effect");
    CHECK(cli_run_timed(cmd, out, sizeof out) == 2);
    CHECK_STR_CONTAINS(out, "unknown effect 'no_such_effect'");
    n = snprintf(cmd, 65536, "%s synth %s --fidelity fast --quiet --out %s/c", DCTCAL_BINARY, PROBLEM, tmpdir);
    for (int i = 0; i < 39; ++i)
        n += snprintf(cmd + n, 65536 - (size_t)n, " --effect clutch_drag:torque_nm=5.000000000000000");
    snprintf(cmd + n, 65536 - (size_t)n, " --effect gear_backlash:factor=0.25");
    CHECK(cli_run_timed(cmd, out, sizeof out) == 0);
    snprintf(path, sizeof path, "%s/c.truth.json", tmpdir);
    char *truth = cli_read_text(path, NULL);
    CHECK(truth && strstr(truth, "gear_backlash:factor=0.25\""));
    CHECK(truth && strstr(truth, "\"gear_backlash.factor\": 0.25"));
    CHECK(json_file_valid(path));
    free(truth);
    // 40 options run (a repeatable one: any other option given twice is refused).
    n = snprintf(cmd, 65536, "%s simulate %s --fidelity fast --no-plot --quiet --out %s/c", DCTCAL_BINARY, PROBLEM,
                 tmpdir);
    for (int i = 0; i < 40; ++i) n += snprintf(cmd + n, 65536 - (size_t)n, " --effect clutch_drag:torque_nm=5");
    CHECK(cli_run_timed(cmd, out, sizeof out) == 0);
    // 20 --set options: every one applies and is recorded.
    n = snprintf(cmd, 65536, "%s optimize %s --fidelity fast --no-verify --method grid --quiet --out %s/o",
                 DCTCAL_BINARY, PROBLEM, tmpdir);
    for (int i = 0; i < 19; ++i) n += snprintf(cmd + n, 65536 - (size_t)n, " --set max_evals=9");
    snprintf(cmd + n, 65536 - (size_t)n, " --set max_evals=3");
    CHECK(cli_run_timed(cmd, out, sizeof out) == 0);
    snprintf(path, sizeof path, "%s/o/result.json", tmpdir);
    json_t *result = cli_read_json(path);
    CHECK(cli_json_number(result, "evaluations") == 3.0);
    const json_t *settings = json_object_get(result, "settings");
    size_t sets = 0;
    for (size_t i = 0; i < json_array_size(settings); ++i) {
        const char *set = json_string_value(json_array_get(settings, i));
        sets += set && strncmp(set, "max_evals=", strlen("max_evals=")) == 0;
    }
    CHECK(sets == 20);
    json_decref(result);
    // 17 measured shifts: the 17th is read (here it is missing: exit 3 naming it).
    n = snprintf(cmd, 65536, "%s diagnose %s --quiet --out %s/d", DCTCAL_BINARY, PROBLEM, tmpdir);
    bool made = true;
    for (int i = 0; i < 16; ++i) {
        char prefix[400];
        snprintf(prefix, sizeof prefix, "%s/many%d", tmpdir, i);
        made = made && synth(prefix, 100 + i);
        n += snprintf(cmd + n, 65536 - (size_t)n, " %s.csv", prefix);
    }
    CHECK(made);
    snprintf(cmd + n, 65536 - (size_t)n, " %s/the_seventeenth.csv", tmpdir);
    CHECK(cli_run_timed(cmd, out, sizeof out) == 3);
    CHECK_STR_CONTAINS(out, "the_seventeenth.csv: cannot open");
    free(cmd);
}

/* ---- items 7 and 10: absurd measured values, JSON numbers ---- */

static void absurd_measured_values_should_be_refused_at_load(void)
{
    char cmd[2048], out[8192], csv[400], json[400];
    snprintf(csv, sizeof csv, "%s/huge.csv", tmpdir);
    snprintf(json, sizeof json, "%s/huge.json", tmpdir);
    char src[400];
    snprintf(src, sizeof src, "%s/a.csv", tmpdir);
    // Every hub speed 1e300 rpm (the case).
    char *text = cli_read_text(src, NULL);
    FILE *f = fopen(csv, "w");
    CHECK(text && f);
    if (text && f) {
        int line = 0;
        for (char *row = strtok(text, "\n"); row; row = strtok(NULL, "\n"), ++line) {
            if (line == 0) {
                fprintf(f, "%s\n", row);
                continue;
            }
            int cell = 0;
            for (char *c = row; c; ++cell) {
                char *comma = strchr(c, ',');
                if (comma) *comma = '\0';
                fprintf(f, "%s%s", cell ? "," : "", cell == 3 || cell == 4 ? "1e300" : c);
                c = comma ? comma + 1 : NULL;
            }
            fprintf(f, "\n");
        }
    }
    if (f) fclose(f);
    free(text);
    snprintf(src, sizeof src, "%s/a.json", tmpdir);
    CHECK(copy_file(src, json));
    snprintf(cmd, sizeof cmd, "%s diagnose %s %s --fit-evaluations 5 --out %s/huge_out", DCTCAL_BINARY, PROBLEM, csv,
             tmpdir);
    CHECK(cli_run_timed(cmd, out, sizeof out) == 3);
    CHECK_STR_CONTAINS(out, "huge.csv:2: column 'odd_hub_speed_rpm' (cell 4): value '1e300': expected a value in");
    snprintf(src, sizeof src, "%s/huge_out/diagnosis.json", tmpdir);
    CHECK(!cli_exists(src));
    // An unknown sidecar stage and an out-of-range sidecar value: both input-file content (exit 3).
    char *side = cli_read_text(json, NULL);
    CHECK(side != NULL);
    if (side) {
        snprintf(src, sizeof src, "%s/a.csv", tmpdir);
        CHECK(copy_file(src, csv));
        char *stage = strstr(side, "\"early\"");
        f = fopen(json, "w");
        if (stage && f) {
            fprintf(f, "%.*s\"no_such_stage\"%s", (int)(stage - side), side, stage + strlen("\"early\""));
        }
        if (f) fclose(f);
        CHECK(cli_run_timed(cmd, out, sizeof out) == 3);
        CHECK_STR_CONTAINS(out, "huge.json: key 'stage': value \"no_such_stage\": expected a life stage");
        free(side);
    }
}

static void json_numbers_should_never_be_inf_or_nan(void)
{
    static const double not_finite[] = {NAN, -NAN, INFINITY, -INFINITY};
    for (int i = 0; i < 4; ++i) {
        json_t *v = dct_json_real(not_finite[i], i % 2 ? 6 : 0);
        CHECK(json_is_null(v));
        json_decref(v);
    }
    // Every bit kept with 0 digits; rounded to the digits asked for otherwise.
    static const double exact[] = {0.1, -1e300, 5e-324};
    for (int i = 0; i < 3; ++i) {
        json_t *v = dct_json_real(exact[i], 0);
        CHECK(json_is_real(v) && json_real_value(v) == exact[i]);
        json_decref(v);
    }
    json_t *rounded = dct_json_real(2.0 / 3.0, 3);
    CHECK(json_is_real(rounded) && json_real_value(rounded) == 0.667);
    json_decref(rounded);
    // The diagnosis writer with a report full of non-finite numbers: valid JSON, nulls.
    dct_problem *problem = NULL;
    dct_problem_error perr;
    CHECK(dct_problem_load(PROBLEM, &problem, &perr) == DCT_OK);
    char msg[256], err[512], path[600];
    dct_model *model = problem ? dct_model_create(problem, msg, sizeof msg) : NULL;
    dct_measured *m = NULL;
    snprintf(path, sizeof path, "%s/a.csv", tmpdir);
    CHECK(dct_measured_load(path, &m, err, sizeof err) == DCT_OK);
    dct_diag_report *rep = calloc(1, sizeof *rep);
    if (model && m && rep) {
        snprintf(rep->effect, sizeof rep->effect, "hydraulic_lag");
        rep->param_count = 2;
        rep->params[0] = NAN;
        rep->params[1] = INFINITY;
        rep->confidence = NAN;
        rep->gap_before = rep->gap_after = INFINITY;
        rep->shrink_fraction = -NAN;
        rep->twist_gap_before = -INFINITY;
        rep->shift_count = rep->train_count = rep->heldout_count = 1;
        rep->candidate_count = 2;
        snprintf(rep->candidates[0].name, sizeof rep->candidates[0].name, "none");
        rep->candidates[0].score = NAN;
        rep->candidates[0].train_gap = INFINITY;
        snprintf(rep->candidates[1].name, sizeof rep->candidates[1].name, "clutch_drag");
        rep->candidates[1].param_count = 1;
        rep->candidates[1].params[0] = NAN;
        rep->candidates[1].signature_cosine = NAN;
        dct_diag_def def = dct_diag_def_default();
        char dir[400];
        snprintf(dir, sizeof dir, "%s/nan_report", tmpdir);
        CHECK(dct_diag_write(model, &m, 1, &def, rep, dir, err, sizeof err) == DCT_OK);
        snprintf(path, sizeof path, "%s/diagnosis.json", dir);
        CHECK(json_file_valid(path));
        char *text = cli_read_text(path, NULL);
        CHECK(text && strstr(text, "\"gap_before\": null") && strstr(text, "\"shrink_fraction\": null"));
        free(text);
    }
    free(rep);
    dct_measured_free(m);
    dct_model_destroy(model);
    dct_problem_free(problem);
    // Every JSON file the commands write parses.
    char cmd[1024], out[8192];
    snprintf(cmd, sizeof cmd, "%s simulate %s --fidelity fast --no-plot --quiet --out %s/sim", DCTCAL_BINARY, PROBLEM,
             tmpdir);
    CHECK(cli_run_timed(cmd, out, sizeof out) == 0);
    snprintf(path, sizeof path, "%s/sim/metrics.json", tmpdir);
    CHECK(json_file_valid(path));
    snprintf(path, sizeof path, "%s/a.json", tmpdir);
    CHECK(json_file_valid(path));
    snprintf(path, sizeof path, "%s/a.truth.json", tmpdir);
    CHECK(json_file_valid(path));
}

/* ---- item 15: duplicates, long recordings, progress ---- */

static void the_same_shift_twice_should_be_refused(void)
{
    char cmd[2048], out[8192], a[400], b[400], j[400];
    snprintf(a, sizeof a, "%s/a.csv", tmpdir);
    // By another spelling of the path, a symlink, a hard link and a byte-identical copy.
    const char *kinds[] = {"dot", "symlink", "hardlink", "copy"};
    for (int k = 0; k < 4; ++k) {
        snprintf(b, sizeof b, "%s/dup_%s.csv", tmpdir, kinds[k]);
        snprintf(j, sizeof j, "%s/dup_%s.json", tmpdir, kinds[k]);
        snprintf(cmd, sizeof cmd, "%s/a.json", tmpdir);
        CHECK(copy_file(cmd, j));
        if (k == 0) snprintf(b, sizeof b, "%s/./a.csv", tmpdir);
        if (k == 1) CHECK(symlink(a, b) == 0);
        if (k == 2) CHECK(link(a, b) == 0);
        if (k == 3) CHECK(copy_file(a, b));
        snprintf(cmd, sizeof cmd, "%s diagnose %s %s %s --fit-evaluations 5 --out %s/dup_out", DCTCAL_BINARY, PROBLEM,
                 a, b, tmpdir);
        CHECK(cli_run_timed(cmd, out, sizeof out) == 2);
        CHECK_STR_CONTAINS(out, a);
        CHECK_STR_CONTAINS(out, b);
        CHECK_STR_CONTAINS(out, k == 3 ? "are byte-identical copies" : "are the same file");
    }
    snprintf(cmd, sizeof cmd, "%s/dup_out/diagnosis.json", tmpdir);
    CHECK(!cli_exists(cmd));
}

/// PREFIX.csv: the synthetic shift a.csv with `before_s` of steady pre-roll and `after_s` of
/// steady tail at its sample rate (the shift command moves by before_s).
static bool make_long_recording(const char *prefix, double before_s, double after_s)
{
    char path[600];
    snprintf(path, sizeof path, "%s/a.csv", tmpdir);
    dct_measured *m = NULL;
    char err[512];
    if (dct_measured_load(path, &m, err, sizeof err) != DCT_OK) return false;
    snprintf(path, sizeof path, "%s.csv", prefix);
    FILE *f = fopen(path, "w");
    if (!f) {
        dct_measured_free(m);
        return false;
    }
    const char *cols[] = {"time_s",
                          "engine_speed_rpm",
                          "drum_speed_rpm",
                          "odd_hub_speed_rpm",
                          "even_hub_speed_rpm",
                          "odd_pressure_cmd_bar",
                          "even_pressure_cmd_bar",
                          "output_shaft_speed_rpm",
                          "vehicle_speed_kmh",
                          "engine_torque_Nm"};
    const size_t nc = sizeof cols / sizeof cols[0];
    for (size_t c = 0; c < nc; ++c) fprintf(f, "%s%s", c ? "," : "", cols[c]);
    fprintf(f, "\n");
    const double dt = 1.0 / m->sample_rate_hz;
    const size_t pre = (size_t)(before_s / dt), post = (size_t)(after_s / dt), n = m->sample_count;
    for (size_t i = 0; i < pre + n + post; ++i) {
        size_t k = i < pre ? 0 : i - pre < n ? i - pre : n - 1;
        fprintf(f, "%.9f", (double)i * dt);
        for (size_t c = 1; c < nc; ++c) fprintf(f, ",%.6f", dct_measured_column(m, cols[c])[k]);
        fprintf(f, "\n");
    }
    fclose(f);
    snprintf(path, sizeof path, "%s.json", prefix);
    f = fopen(path, "w");
    if (f) {
        fprintf(f,
                "{\"stage\": \"%s\", \"rise_rate_bar_per_s\": %.17g, \"max_pressure_bar\": %.17g, \"throttle\": %.17g, "
                "\"shift_command_s\": %.17g}\n",
                m->stage, m->rise_rate_bar_per_s, m->max_pressure_bar, m->throttle,
                m->shift_command_s - m->time_s[0] + (double)pre * dt);
        fclose(f);
    }
    dct_measured_free(m);
    return f != NULL;
}

static void a_long_recording_should_be_cut_to_its_shift_window(void)
{
    char prefix[400], cmd[2048], path[600];
    static char out[65536];
    // 61 s of which 60 s before the shift: replayed whole, it takes minutes; its window
    // costs what the short shift costs.
    snprintf(prefix, sizeof prefix, "%s/long", tmpdir);
    CHECK(make_long_recording(prefix, 60.0, 0.0));
    snprintf(cmd, sizeof cmd, "%s diagnose %s %s.csv --fit-evaluations 5 --out %s/long_out", DCTCAL_BINARY, PROBLEM,
             prefix, tmpdir);
    int rc = cli_run_timed(cmd, out, sizeof out);
    CHECK(rc == 0);
    CHECK_STR_CONTAINS(out, "long.csv: replaying its shift window [");
    // 60 s + the simulated shift (0.3 s settle, ~0.29 s shift, then the 0.5 s shuffle window
    // after t_sync, which the run simulates since issue 11): ends past 61 s.
    CHECK_STR_CONTAINS(out, "of the recorded [0, 61.");
    // Progress on stderr, one line per step.
    CHECK_STR_CONTAINS(out, "diagnose: [1/");
    CHECK_STR_CONTAINS(out, "candidate hydraulic_lag fitted");
    CHECK_STR_CONTAINS(out, "held-out shifts scored");
    snprintf(path, sizeof path, "%s/long_out/diagnosis.json", tmpdir);
    CHECK(json_file_valid(path));
    // The window itself, on a recording cut at both ends (60 s before, 30 s after the shift):
    // command - 0.5 s to command + max_shift_time_s + 0.5 s.
    CHECK(make_long_recording(prefix, 60.0, 30.0));
    dct_problem *problem = NULL;
    dct_problem_error perr;
    char msg[256], err[512];
    CHECK(dct_problem_load(PROBLEM, &problem, &perr) == DCT_OK);
    dct_model *model = problem ? dct_model_create(problem, msg, sizeof msg) : NULL;
    dct_measured *m = NULL, *w = NULL;
    snprintf(path, sizeof path, "%s.csv", prefix);
    CHECK(dct_measured_load(path, &m, err, sizeof err) == DCT_OK);
    if (model && m) {
        double from = 0, to = 0;
        dct_diag_window(model, m, &from, &to);
        CHECK_NEAR(from, m->shift_command_s - DCT_DIAG_WINDOW_BEFORE_S, 1e-12);
        CHECK_NEAR(to, m->shift_command_s + problem->shift->max_shift_time_s + DCT_DIAG_WINDOW_AFTER_S, 1e-12);
        CHECK(dct_measured_window(m, from, to, &w) == DCT_OK);
        CHECK(w && w->time_s[0] >= from && w->time_s[w->sample_count - 1] <= to);
        CHECK(w && w->time_s[0] - from < 2.0 / m->sample_rate_hz);
        CHECK(w && to - w->time_s[w->sample_count - 1] < 2.0 / m->sample_rate_hz);
        CHECK(w && w->sample_count < m->sample_count / 10);
        CHECK(w && w->shift_command_s == m->shift_command_s && w->engine_torque_nm != NULL);
        CHECK(w && w->odd_pressure_bar == NULL);
    }
    dct_measured_free(w);
    dct_measured_free(m);
    dct_model_destroy(model);
    dct_problem_free(problem);
}

/* ---- hostile review, items 10, 11, 12, 14: ranges, repeats, escaped echoes ---- */

typedef struct refused_case {
    const char *args;   ///< after "dctcal ", with %s for the problem / tmpdir where noted
    const char *needle; ///< part of the message
} refused_case;

/// Each command line exits 2 with the needle in its message and writes nothing.
static void expect_refused(const refused_case *cases, size_t n)
{
    for (size_t i = 0; i < n; ++i) {
        char cmd[2048], out[8192], dir[512];
        snprintf(dir, sizeof dir, "%s/refused_%zu", tmpdir, i);
        snprintf(cmd, sizeof cmd, "%s %s --out %s", DCTCAL_BINARY, cases[i].args, dir);
        int rc = cli_run_timed(cmd, out, sizeof out);
        if (rc != 2 || !strstr(out, cases[i].needle)) fprintf(stderr, "%s: exit %d\n%s\n", cmd, rc, out);
        CHECK(rc == 2);
        CHECK_STR_CONTAINS(out, cases[i].needle);
        CHECK(!cli_exists(dir));
        char prefix_csv[600];
        snprintf(prefix_csv, sizeof prefix_csv, "%s.csv", dir); // synth's --out is a prefix
        CHECK(!cli_exists(prefix_csv));
    }
}

/// Every numeric option has a physical range (docs/cli.md), enforced with exit 2 naming
/// the option and echoing the value; a nonzero literal that underflows to 0 is refused.
static void numeric_options_should_have_physical_ranges(void)
{
    static const refused_case cases[] = {
        {"synth " PROBLEM " --noise-rpm 1e300", "--noise-rpm '1e300': expected a number in [0, 200] rpm"},
        {"synth " PROBLEM " --noise-rpm -1", "--noise-rpm '-1': expected a number in [0, 200] rpm"},
        {"synth " PROBLEM " --perturb 0.5", "--perturb '0.5': expected a number in [0, 0.3]"},
        {"synth " PROBLEM " --sample-hz 1e9", "--sample-hz '1e9': expected a number in [50, 20000] Hz"},
        {"synth " PROBLEM " --rise-rate 1e300", "--rise-rate '1e300': expected a number in [0.001, 100000] bar/s"},
        {"synth " PROBLEM " --max-pressure -3", "--max-pressure '-3': expected a number in [0.001, 1000] bar"},
        {"blindtest " PROBLEM " --noise-rpm 1e300", "--noise-rpm '1e300': expected a number in [0, 200] rpm"},
        {"simulate " PROBLEM " --regularisation 0", "--regularisation '0': expected a number in [0.0001, 100] rad/s"},
        {"simulate " PROBLEM " --regularisation 1e300", "--regularisation '1e300': expected a number in"},
        {"simulate " PROBLEM " --regularisation 1", "--regularisation: only with --friction regularised"},
        {"simulate " PROBLEM " --life-km 1e300", "--life-km '1e300': expected a number in [0, 1e+07] km"},
        {"simulate " PROBLEM " --life-engagements 1e300", "--life-engagements '1e300': expected a number in [0, "},
        {"simulate " PROBLEM " --life-km 5e-400", "--life-km '5e-400': expected a finite decimal number"},
        {"simulate " PROBLEM " --rise-rate 1e-400", "--rise-rate '1e-400': expected a finite decimal number"},
        {"sweep " PROBLEM " --life-km 5e-400", "--life-km '5e-400': expected a finite decimal number"},
        {"sweep " PROBLEM " --life-km 1e300", "--life-km '1e300': expected a number in [0, 1e+07] km"},
        {"optimize " PROBLEM " --life-km 1e300", "--life-km '1e300': expected a number in [0, 1e+07] km"},
        {"sweep " PROBLEM " --threads +2", "--threads '+2': expected a whole number in 1..64 (decimal digits only)"},
        {"sweep " PROBLEM " --grid +3x3", "--grid '+3x3': expected NxM"},
        {"sweep " PROBLEM " --grid 3x+3", "--grid '3x+3': expected NxM"},
        {"blindtest " PROBLEM " --seed +1", "--seed '+1': expected a whole number"},
    };
    expect_refused(cases, sizeof cases / sizeof cases[0]);
}

/// Only --effect and --set repeat: any other option given twice is exit 2 naming it; one
/// --effect spec may give each parameter once, and "NAME:" needs a parameter after ':'.
static void repeated_options_should_be_refused(void)
{
    static const refused_case cases[] = {
        {"simulate " PROBLEM " --rise-rate 20 --rise-rate 30", "option --rise-rate given twice"},
        {"simulate " PROBLEM " --no-plot --no-plot", "option --no-plot given twice"},
        {"simulate " PROBLEM " --fidelity fast --fidelity full", "option --fidelity given twice"},
        {"sweep " PROBLEM " --grid 2x2 --grid 3x3", "option --grid given twice"},
        {"synth " PROBLEM " --seed 1 --seed 2", "option --seed given twice"},
        {"synth " PROBLEM " --shift-control paper --shift-control paper", "option --shift-control given twice"},
        {"blindtest " PROBLEM " --shift-control paper --shift-control coordinated",
         "option --shift-control given twice"},
        {"compare " PROBLEM " --stages early --stages final", "option --stages given twice"},
        {"diagnose " PROBLEM " a.csv b.csv --threads 1 --threads 2", "option --threads given twice"},
        {"simulate " PROBLEM " --effect hydraulic_lag:tau_s=0.01,tau_s=0.05", "key 'tau_s' given twice"},
        {"synth " PROBLEM " --effect sensor_offset:s=0.01,s=0.02", "key 's' given twice"},
        {"simulate " PROBLEM " --effect hydraulic_lag:", "empty parameter list after ':'"},
        {"simulate " PROBLEM " --effect hydraulic_lag:tau_s=0.01,", "empty item in the parameter list"},
        {"simulate " PROBLEM " --effect hydraulic_lag:,tau_s=0.01", "empty item in the parameter list"},
    };
    expect_refused(cases, sizeof cases / sizeof cases[0]);
    // --out given twice is refused like any other option (before any folder is made).
    char cmd[2048], out[8192], a[512], b[512];
    snprintf(a, sizeof a, "%s/twice_a", tmpdir);
    snprintf(b, sizeof b, "%s/twice_b", tmpdir);
    snprintf(cmd, sizeof cmd, "%s simulate %s --fidelity fast --no-plot --out %s --out %s", DCTCAL_BINARY, PROBLEM, a,
             b);
    CHECK(cli_run_timed(cmd, out, sizeof out) == 2);
    CHECK_STR_CONTAINS(out, "option --out given twice");
    CHECK(!cli_exists(a) && !cli_exists(b));
}

/// An echoed input value never carries a raw control byte to the terminal: command-line
/// values and measured-file values alike are shown with \xHH escapes.
static void echoed_values_should_escape_control_characters(void)
{
    char cmd[2048], out[8192];
    snprintf(cmd, sizeof cmd, "%s simulate %s --stage \"$(printf 'ea\\033[31mrly')\" --out %s/esc", DCTCAL_BINARY,
             PROBLEM, tmpdir);
    CHECK(cli_run_timed(cmd, out, sizeof out) == 2);
    CHECK(strchr(out, '\033') == NULL);
    CHECK_STR_CONTAINS(out, "--stage 'ea\\x1b[31mrly'");
    snprintf(cmd, sizeof cmd, "%s simulate %s --fidelity \"$(printf 'fa\\033st')\" --out %s/esc", DCTCAL_BINARY,
             PROBLEM, tmpdir);
    CHECK(cli_run_timed(cmd, out, sizeof out) == 2);
    CHECK(strchr(out, '\033') == NULL);
    CHECK_STR_CONTAINS(out, "--fidelity 'fa\\x1bst'");
    snprintf(cmd, sizeof cmd, "%s simulate %s \"--$(printf 'x\\033y')\" 1 --out %s/esc", DCTCAL_BINARY, PROBLEM,
             tmpdir);
    CHECK(cli_run_timed(cmd, out, sizeof out) == 2);
    CHECK(strchr(out, '\033') == NULL);
    CHECK_STR_CONTAINS(out, "unknown option --x\\x1by");
    // A sidecar stage with an ESC (a valid JSON \u001b escape): diagnose refuses it (exit 3)
    // and shows it escaped.
    char csv[512], json[512];
    snprintf(csv, sizeof csv, "%s/esc.csv", tmpdir);
    snprintf(json, sizeof json, "%s/esc.json", tmpdir);
    char prefix[512];
    snprintf(prefix, sizeof prefix, "%s/esc", tmpdir);
    CHECK(synth(prefix, 2)); // another shift than a.csv, then its sidecar replaced
    FILE *f = fopen(json, "wb");
    CHECK(f != NULL);
    if (f) {
        fputs("{\"stage\": \"ea\\u001b[31mrly\", \"rise_rate_bar_per_s\": 20, \"max_pressure_bar\": 5.5, "
              "\"throttle\": 0.4, \"shift_command_s\": 0.3}\n",
              f);
        fclose(f);
    }
    snprintf(cmd, sizeof cmd, "%s diagnose %s %s/a.csv %s --fidelity fast --quiet --out %s/esc_d", DCTCAL_BINARY,
             PROBLEM, tmpdir, csv, tmpdir);
    CHECK(cli_run_timed(cmd, out, sizeof out) == 3);
    CHECK(strchr(out, '\033') == NULL);
    CHECK_STR_CONTAINS(out, "ea\\x1b[31mrly");
}

/// The class: an ESC in any argument of any command (the command name, a positional path,
/// an option value, an unknown option, --version's extra word) never reaches the output raw.
static void no_argument_should_reach_the_terminal_raw(void)
{
    static const char *const commands[] = {"simulate", "sweep",    "optimize",    "calibrate", "compare", "synth",
                                           "diagnose", "identify", "recalibrate", "blindtest", "version"};
    const char *esc = "e\033[31mx";
    char log[600];
    snprintf(log, sizeof log, "%s/esc_all.log", tmpdir);
    for (size_t c = 0; c < sizeof commands / sizeof commands[0]; ++c) {
        const char *const cases[][6] = {
            {commands[c], esc, NULL},                        // a positional path
            {commands[c], PROBLEM, "--fidelity", esc, NULL}, // a bad option value
            {commands[c], PROBLEM, esc, "1", NULL},          // an unknown option or extra word
            {commands[c], PROBLEM, "--stage", esc, NULL},    // a name the problem lacks
        };
        for (size_t k = 0; k < sizeof cases / sizeof cases[0]; ++k) {
            pid_t pid = cli_spawn(cases[k], NULL, log, 0);
            int rc = cli_wait(pid);
            size_t n = 0;
            char *text = cli_read_text(log, &n);
            CHECK(text != NULL && rc != 0);
            if (text && memchr(text, '\033', n)) {
                fprintf(stderr, "raw ESC from: dctcal %s ... (case %zu):\n%s\n", commands[c], k, text);
                CHECK(false);
            }
            free(text);
        }
    }
    const char *const unknown[] = {esc, NULL};
    pid_t pid = cli_spawn(unknown, NULL, log, 0);
    CHECK(cli_wait(pid) == 2);
    char *text = cli_read_text(log, NULL);
    CHECK(text && strchr(text, '\033') == NULL);
    CHECK_STR_CONTAINS(text ? text : "", "unknown command 'e\\x1b[31mx'");
    free(text);
}

/// The class beside the control bytes: a byte of no valid UTF-8 sequence in any argument of
/// any command is shown as \xHH (never raw), while a valid character is shown as itself.
static void no_argument_should_reach_the_terminal_as_invalid_utf8(void)
{
    static const char *const commands[] = {"simulate", "sweep",    "optimize",    "calibrate", "compare", "synth",
                                           "diagnose", "identify", "recalibrate", "blindtest", "version"};
    const char *bad = "e\xff\xfe\xc3x"; // two bytes no UTF-8 starts with, then a cut 2-byte lead
    char log[600];
    snprintf(log, sizeof log, "%s/utf8_all.log", tmpdir);
    for (size_t c = 0; c < sizeof commands / sizeof commands[0]; ++c) {
        const char *const cases[][6] = {
            {commands[c], bad, NULL},
            {commands[c], PROBLEM, "--fidelity", bad, NULL},
            {commands[c], PROBLEM, bad, "1", NULL},
            {commands[c], PROBLEM, "--stage", bad, NULL},
        };
        for (size_t k = 0; k < sizeof cases / sizeof cases[0]; ++k) {
            pid_t pid = cli_spawn(cases[k], NULL, log, 0);
            int rc = cli_wait(pid);
            size_t n = 0;
            char *text = cli_read_text(log, &n);
            CHECK(text != NULL && rc != 0);
            if (text && (memchr(text, 0xff, n) || memchr(text, 0xfe, n) || memchr(text, 0xc3, n))) {
                fprintf(stderr, "raw invalid UTF-8 from: dctcal %s ... (case %zu):\n%s\n", commands[c], k, text);
                CHECK(false);
            }
            free(text);
        }
    }
    char cmd[2048], out[8192];
    snprintf(cmd, sizeof cmd, "%s simulate %s --shift-control \"$(printf '\\377\\376')\" --out %s/u8", DCTCAL_BINARY,
             PROBLEM, tmpdir);
    CHECK(cli_run_timed(cmd, out, sizeof out) == 2);
    CHECK_STR_CONTAINS(out, "--shift-control '\\xff\\xfe': expected paper or coordinated");
    snprintf(cmd, sizeof cmd, "%s simulate %s --stage \"$(printf 'fr\\303\\251h')\" --out %s/u8", DCTCAL_BINARY,
             PROBLEM, tmpdir);
    CHECK(cli_run_timed(cmd, out, sizeof out) != 0);
    CHECK_STR_CONTAINS(out, "fr\xc3\xa9h"); // "fréh": a valid character is not escaped
}

/// --shift-control on a problem without a shift is refused (exit 2), not ignored in silence,
/// by every command that loads the problem and takes the option.
static void shift_control_without_a_shift_should_be_refused(void)
{
    static const char *const commands[] = {"simulate", "sweep", "optimize", "calibrate", "compare"};
    char cmd[2048], out[8192];
    for (size_t c = 0; c < sizeof commands / sizeof commands[0]; ++c) {
        snprintf(cmd, sizeof cmd, "%s %s problems/coupled_clutches.yaml --shift-control paper --out %s/nosh",
                 DCTCAL_BINARY, commands[c], tmpdir);
        CHECK(cli_run_timed(cmd, out, sizeof out) == 2);
        CHECK_STR_CONTAINS(out, "--shift-control: the problem has no shift");
    }
}

/// A signed zero on the command line is read as 0 (never printed as -0).
static void a_signed_zero_should_be_zero(void)
{
    char cmd[2048], out[8192], path[512];
    snprintf(cmd, sizeof cmd, "%s synth %s --fidelity fast --noise-rpm -0 --seed 3 --quiet --out %s/z", DCTCAL_BINARY,
             PROBLEM, tmpdir);
    CHECK(cli_run_timed(cmd, out, sizeof out) == 0);
    snprintf(path, sizeof path, "%s/z.truth.json", tmpdir);
    char *truth = cli_read_text(path, NULL);
    CHECK(truth != NULL);
    CHECK(truth && strstr(truth, "\"noise_rpm\": -0") == NULL);
    CHECK_STR_CONTAINS(truth ? truth : "", "\"noise_rpm\": 0.0,"); // jansson writes a whole real as 0.0
    free(truth);
}

/// compare.md's "Made by" line gives the command as run, --stages included.
static void compare_should_record_its_command(void)
{
    static const char *const edit_from[] = {"  dense_grid: [25, 25]", "  max_evaluations: 60"};
    static const char *const edit_to[] = {"  dense_grid: [3, 3]", "  max_evaluations: 6"};
    char *text = cli_read_text(PROBLEM, NULL);
    CHECK(text != NULL);
    if (!text) return;
    char path[512];
    snprintf(path, sizeof path, "%s/small.yaml", tmpdir);
    FILE *f = fopen(path, "wb");
    CHECK(f != NULL);
    if (!f) {
        free(text);
        return;
    }
    const char *at = text;
    for (int k = 0; k < 2; ++k) {
        const char *hit = strstr(at, edit_from[k]);
        CHECK(hit != NULL);
        if (!hit) break;
        fwrite(at, 1, (size_t)(hit - at), f);
        fputs(edit_to[k], f);
        at = hit + strlen(edit_from[k]);
    }
    fputs(at, f);
    fclose(f);
    free(text);
    char cmd[2048], out[8192];
    snprintf(cmd, sizeof cmd, "%s compare %s --stages early --fidelity fast --threads 1 --quiet --out %s/cmp",
             DCTCAL_BINARY, path, tmpdir);
    CHECK(cli_run_timed(cmd, out, sizeof out) == 0);
    snprintf(path, sizeof path, "%s/cmp/compare.md", tmpdir);
    char *md = cli_read_text(path, NULL);
    CHECK(md != NULL);
    CHECK_STR_CONTAINS(md ? md : "", "--fidelity fast --stages early --out ");
    free(md);
}

int main(void)
{
    if (!cli_temp_dir(tmpdir, sizeof tmpdir, "hostile")) return 1;
    char prefix[300];
    snprintf(prefix, sizeof prefix, "%s/a", tmpdir);
    CHECK(synth(prefix, 1));
    numbers_should_follow_the_file_grammar_on_every_command();
    grid_should_be_two_strict_integers();
    effect_and_setting_numbers_should_be_strict();
    no_argument_should_be_dropped();
    absurd_measured_values_should_be_refused_at_load();
    json_numbers_should_never_be_inf_or_nan();
    the_same_shift_twice_should_be_refused();
    a_long_recording_should_be_cut_to_its_shift_window();
    numeric_options_should_have_physical_ranges();
    repeated_options_should_be_refused();
    echoed_values_should_escape_control_characters();
    no_argument_should_reach_the_terminal_as_invalid_utf8();
    shift_control_without_a_shift_should_be_refused();
    no_argument_should_reach_the_terminal_raw();
    a_signed_zero_should_be_zero();
    compare_should_record_its_command();
    cli_remove_tree(tmpdir);
    return check_report("test_hostile_cli");
}
