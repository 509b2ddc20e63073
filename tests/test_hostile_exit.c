// SPDX-License-Identifier: MIT
/// Issue 9 (items 6, 10, 11, 12): one exit-code rule for every command, checked as a table;
/// hostile review (items 5, 6, 12, 13, 14): calibration values bounded at load with
/// FILE:LINE: key, full key paths, the post-shift window simulated whole.
///   0 success (also a shift that started but did not synchronise: a result)
///   1 the run failed (also a shift whose command never came), with a message under --quiet
///   2 bad command line, including a name the problem does not have (--stage nosuch)
///   3 bad problem-file content, at load or at model compile, with its FILE:LINE: key
/// Each command runs once per row: good, bad command line, bad file content, a name that
/// does not exist. Every run is fast fidelity with tiny budgets; run from the repo root.
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include "check.h"
#include "cli_run.h"

static char tmpdir[256];

/// Writes tmpdir/name: the reference problem with each `edits` pair (old, new) applied once.
static void write_variant(const char *name, const char *const edits[][2], size_t n_edits)
{
    static char text[1 << 16], next[1 << 16];
    FILE *f = fopen("problems/sedan_dct6.yaml", "rb");
    CHECK(f != NULL);
    if (!f) return;
    size_t len = fread(text, 1, sizeof text - 1, f);
    fclose(f);
    text[len] = '\0';
    for (size_t k = 0; k < n_edits; ++k) {
        char *at = strstr(text, edits[k][0]);
        CHECK(at != NULL);
        if (!at) continue;
        snprintf(next, sizeof next, "%.*s%s%s", (int)(at - text), text, edits[k][1], at + strlen(edits[k][0]));
        memcpy(text, next, sizeof text);
    }
    char path[512];
    snprintf(path, sizeof path, "%s/%s", tmpdir, name);
    f = fopen(path, "wb");
    CHECK(f != NULL);
    if (!f) return;
    fputs(text, f);
    fclose(f);
}

#define VARIANT(name, ...)                                                                                             \
    do {                                                                                                               \
        static const char *const edits_[][2] = {__VA_ARGS__};                                                          \
        write_variant(name, edits_, sizeof edits_ / sizeof edits_[0]);                                                 \
    } while (0)

static void write_problems(void)
{
    // Small budgets so every search command finishes in about a second.
    VARIANT("ok.yaml", {"dense_grid: [25, 25]", "dense_grid: [2, 2]"}, {"max_evaluations: 60 ", "max_evaluations: 4 "});
    // Content faults found at load, and two found only when the model is compiled.
    VARIANT("heavy.yaml", {"mass_kg: 1500", "mass_kg: 1e6"});
    // An effect of the problem file out of its documented range (docs/effects.md).
    VARIANT("drag.yaml", {"description: C-segment", "effects: {clutch_drag: {torque_nm: 99}}\ndescription: C-segment"});
    VARIANT("steep.yaml", {"road_grade_rad: 0.0", "road_grade_rad: 0.4999999"});
    VARIANT("idle.yaml", {"  throttle: 0.4", "  throttle: 0.0"});
    VARIANT("standstill.yaml",
            {"schedule_speed_kmh: [10,  15,  20,  26,  32,  38]", "schedule_speed_kmh: [0, 0, 0, 0, 0, 0]"});
    VARIANT("tiny_interval.yaml", {"output_interval_s: 2.0e-4", "output_interval_s: 1e-300"});
    // Starts at 1 km/h and gives up after 0.3 s: the upshift speed is never reached.
    VARIANT("never.yaml", {"  mode: from_schedule", "  mode: from_schedule\n  vehicle_speed_kmh: 1"},
            {"  max_shift_time_s: 2.0", "  max_shift_time_s: 0.3"},
            {"max_shift_time_s: 0.8 ", "max_shift_time_s: 0.3 "});
    // Starts, but 0.1 s is too short to synchronise: a result, not a failure.
    VARIANT("nosync.yaml", {"  max_shift_time_s: 2.0", "  max_shift_time_s: 0.1"},
            {"max_shift_time_s: 0.8 ", "max_shift_time_s: 0.1 "});
}

typedef struct exit_case {
    const char *what;    ///< row of the table
    const char *args;    ///< after the binary; {T} = the temporary folder
    int rc;              ///< expected exit code
    const char *message; ///< expected in the output (NULL: not checked)
    const char *absent;  ///< {T}/... that must not exist afterwards (NULL: not checked)
    const char *present; ///< {T}/... that must exist afterwards (NULL: not checked)
} exit_case;

static const exit_case cases[] = {
    /* simulate */
    {"simulate good", "simulate {T}/ok.yaml --fidelity fast --no-plot --quiet --out {T}/sim", 0, NULL, NULL,
     "{T}/sim/metrics.json"},
    {"simulate bad command line", "simulate {T}/ok.yaml --no-such-option 1 --out {T}/sim_cl", 2, "--no-such-option",
     "{T}/sim_cl", NULL},
    {"simulate bad file (load)", "simulate {T}/heavy.yaml --out {T}/sim_f1", 3,
     "heavy.yaml:{L:mass_kg: 1500}: key 'vehicle.mass_kg'", "{T}/sim_f1", NULL},
    {"simulate effect out of range (load)", "simulate {T}/drag.yaml --out {T}/sim_fx", 3,
     "drag.yaml:{L:description: C-segment}: key 'effects.clutch_drag.torque_nm': value '99': expected a value in [0.5, "
     "25] N m",
     "{T}/sim_fx", NULL},
    {"simulate tiny output interval", "simulate {T}/tiny_interval.yaml --out {T}/sim_f2", 3,
     "key 'solver.output_interval_s'", "{T}/sim_f2", NULL},
    {"simulate upshift at standstill", "simulate {T}/standstill.yaml --out {T}/sim_f3", 3,
     "key 'shift.schedule_speed_kmh[0]'", "{T}/sim_f3", NULL},
    {"simulate grade too steep (model)", "simulate {T}/steep.yaml --out {T}/sim_f4", 3,
     "steep.yaml:{L:road_grade_rad: 0.0}: key 'vehicle.road_grade_rad'", "{T}/sim_f4", NULL},
    {"simulate throttle 0 (model)", "simulate {T}/idle.yaml --quiet --out {T}/sim_f5", 3,
     "idle.yaml:{L:  throttle: 0.4}: key 'shift.throttle'", "{T}/sim_f5", NULL},
    {"simulate no such stage", "simulate {T}/ok.yaml --stage nosuch --out {T}/sim_n", 2, "--stage 'nosuch'",
     "{T}/sim_n", NULL},
    {"simulate rise rate outside the range", "simulate {T}/ok.yaml --rise-rate 400 --out {T}/sim_n2", 2,
     "rise rate 400", "{T}/sim_n2", NULL},
    {"simulate shift never starts, --quiet", "simulate {T}/never.yaml --fidelity fast --quiet --out {T}/sim_never", 1,
     "the shift command never came", "{T}/sim_never", NULL},
    {"simulate shift does not synchronise",
     "simulate {T}/nosync.yaml --fidelity fast --no-plot --quiet --out {T}/sim_ns", 0, NULL, NULL,
     "{T}/sim_ns/metrics.json"},
    /* synth */
    {"synth good", "synth {T}/ok.yaml --fidelity fast --quiet --out {T}/syn", 0, NULL, NULL, "{T}/syn.csv"},
    {"synth bad command line", "synth {T}/ok.yaml --no-such-option 1 --out {T}/syn_cl", 2, "--no-such-option",
     "{T}/syn_cl.csv", NULL},
    {"synth bad file", "synth {T}/heavy.yaml --fidelity fast --out {T}/syn_f", 3, "key 'vehicle.mass_kg'",
     "{T}/syn_f.csv", NULL},
    {"synth bad file (model)", "synth {T}/steep.yaml --fidelity fast --out {T}/syn_f2", 3,
     "key 'vehicle.road_grade_rad'", "{T}/syn_f2.csv", NULL},
    {"synth no such stage", "synth {T}/ok.yaml --stage nosuch --fidelity fast --out {T}/syn_n", 2, "--stage 'nosuch'",
     "{T}/syn_n.csv", NULL},
    {"synth shift never starts", "synth {T}/never.yaml --fidelity fast --quiet --out {T}/syn_never", 1, "never came",
     "{T}/syn_never.csv", NULL},
    /* sweep */
    {"sweep good", "sweep {T}/ok.yaml --stage early --grid 2x2 --fidelity fast --quiet --out {T}/sw", 0, NULL, NULL,
     "{T}/sw"},
    {"sweep bad command line", "sweep {T}/ok.yaml --no-such-option 1 --out {T}/sw_cl", 2, "--no-such-option",
     "{T}/sw_cl", NULL},
    {"sweep bad file", "sweep {T}/heavy.yaml --out {T}/sw_f", 3, "key 'vehicle.mass_kg'", "{T}/sw_f", NULL},
    {"sweep bad file (model)", "sweep {T}/steep.yaml --out {T}/sw_f2", 3, "key 'vehicle.road_grade_rad'", "{T}/sw_f2",
     NULL},
    {"sweep no such stage", "sweep {T}/ok.yaml --stage nosuch --out {T}/sw_n", 2, "'nosuch'", NULL, NULL},
    /* optimize */
    {"optimize good",
     "optimize {T}/ok.yaml --stage early --fidelity fast --no-verify --quiet --set max_evals=4 --out {T}/op", 0, NULL,
     NULL, "{T}/op"},
    {"optimize bad command line", "optimize {T}/ok.yaml --no-such-option 1 --out {T}/op_cl", 2, "--no-such-option",
     "{T}/op_cl", NULL},
    {"optimize bad file", "optimize {T}/heavy.yaml --out {T}/op_f", 3, "key 'vehicle.mass_kg'", "{T}/op_f", NULL},
    {"optimize bad file (model)", "optimize {T}/idle.yaml --out {T}/op_f2", 3, "key 'shift.throttle'", "{T}/op_f2",
     NULL},
    {"optimize no such stage", "optimize {T}/ok.yaml --stage nosuch --out {T}/op_n", 2, "'nosuch'", NULL, NULL},
    /* calibrate (no --stage: the named thing is the method) */
    {"calibrate good", "calibrate {T}/ok.yaml --fidelity fast --no-verify --quiet --threads 2 --out {T}/ca", 0, NULL,
     NULL, "{T}/ca"},
    {"calibrate bad command line", "calibrate {T}/ok.yaml --no-such-option 1 --out {T}/ca_cl", 2, "--no-such-option",
     "{T}/ca_cl", NULL},
    {"calibrate bad file", "calibrate {T}/heavy.yaml --out {T}/ca_f", 3, "key 'vehicle.mass_kg'", "{T}/ca_f", NULL},
    {"calibrate effect out of range", "calibrate {T}/drag.yaml --out {T}/ca_fx", 3,
     "key 'effects.clutch_drag.torque_nm'", "{T}/ca_fx", NULL},
    {"calibrate bad file (model)", "calibrate {T}/steep.yaml --out {T}/ca_f2", 3, "key 'vehicle.road_grade_rad'",
     "{T}/ca_f2", NULL},
    {"calibrate no such method", "calibrate {T}/ok.yaml --method nosuch --out {T}/ca_n", 2, "nosuch", NULL, NULL},
    /* compare */
    {"compare good",
     "compare {T}/ok.yaml --stages early --fidelity fast --quiet --threads 2 --set max_evals=4 --out {T}/co", 0, NULL,
     NULL, "{T}/co"},
    {"compare bad command line", "compare {T}/ok.yaml --no-such-option 1 --out {T}/co_cl", 2, "--no-such-option",
     "{T}/co_cl", NULL},
    {"compare bad file", "compare {T}/heavy.yaml --out {T}/co_f", 3, "key 'vehicle.mass_kg'", "{T}/co_f", NULL},
    {"compare bad file (model)", "compare {T}/steep.yaml --out {T}/co_f2", 3, "key 'vehicle.road_grade_rad'",
     "{T}/co_f2", NULL},
    {"compare no such stage in the list", "compare {T}/ok.yaml --stages early,nosuch --out {T}/co_n", 2, "'nosuch'",
     "{T}/co_n", NULL},
    /* diagnose (needs the synth row's shift) */
    {"diagnose good", "diagnose {T}/ok.yaml {T}/syn.csv --fit-evaluations 5 --quiet --out {T}/dg", 0, NULL, NULL,
     "{T}/dg/diagnosis.json"},
    {"diagnose bad command line", "diagnose {T}/ok.yaml {T}/syn.csv --no-such-option 1 --out {T}/dg_cl", 2,
     "--no-such-option", "{T}/dg_cl", NULL},
    {"diagnose bad file", "diagnose {T}/heavy.yaml {T}/syn.csv --out {T}/dg_f", 3, "key 'vehicle.mass_kg'", "{T}/dg_f",
     NULL},
    {"diagnose bad file (model)", "diagnose {T}/steep.yaml {T}/syn.csv --out {T}/dg_f2", 3,
     "key 'vehicle.road_grade_rad'", "{T}/dg_f2", NULL},
    {"diagnose no such measured file", "diagnose {T}/ok.yaml {T}/nosuch.csv --out {T}/dg_n", 3, "nosuch.csv",
     "{T}/dg_n", NULL},
    /* recalibrate (needs the synth row's shift; --problem-only: no calibration) */
    {"recalibrate good", "recalibrate {T}/ok.yaml {T}/syn.csv --fit-evaluations 5 --problem-only --quiet --out {T}/rc",
     0, NULL, NULL, "{T}/rc/problem.yaml"},
    {"recalibrate bad command line", "recalibrate {T}/ok.yaml {T}/syn.csv --no-such-option 1 --out {T}/rc_cl", 2,
     "--no-such-option", "{T}/rc_cl", NULL},
    {"recalibrate bad search setting", "recalibrate {T}/ok.yaml {T}/syn.csv --set max_evals=0 --out {T}/rc_s", 2,
     "max_evals", "{T}/rc_s", NULL},
    {"recalibrate bad file", "recalibrate {T}/heavy.yaml {T}/syn.csv --out {T}/rc_f", 3, "key 'vehicle.mass_kg'",
     "{T}/rc_f", NULL},
    {"recalibrate no such measured file", "recalibrate {T}/ok.yaml {T}/nosuch.csv --out {T}/rc_n", 3, "nosuch.csv",
     "{T}/rc_n", NULL},
    /* blindtest */
    {"blindtest good", "blindtest {T}/ok.yaml --cases 1 --shifts 1 --fit-evaluations 5 --quiet --out {T}/bt", 0, NULL,
     NULL, "{T}/bt/blindtest.csv"},
    {"blindtest bad command line", "blindtest {T}/ok.yaml --no-such-option 1 --out {T}/bt_cl", 2, "--no-such-option",
     "{T}/bt_cl", NULL},
    {"blindtest bad file", "blindtest {T}/heavy.yaml --cases 1 --shifts 1 --out {T}/bt_f", 3, "key 'vehicle.mass_kg'",
     NULL, NULL},
    {"blindtest bad file (model)", "blindtest {T}/idle.yaml --cases 1 --shifts 1 --out {T}/bt_f2", 3,
     "key 'shift.throttle'", NULL, NULL},
    {"blindtest no such problem file", "blindtest {T}/nosuch.yaml --out {T}/bt_n", 3, "nosuch.yaml", "{T}/bt_n", NULL},
};

/// The 1-based line of the reference problem on which `needle` (of `len` bytes) first
/// occurs, 0 if absent. The variants edit values in place, so their lines are the same.
static int reference_line_of(const char *needle, size_t len)
{
    static char text[1 << 16];
    FILE *f = fopen("problems/sedan_dct6.yaml", "rb");
    if (!f) return 0;
    size_t n = fread(text, 1, sizeof text - 1, f);
    fclose(f);
    text[n] = '\0';
    int line = 1;
    for (const char *c = text; *c; ++c) {
        if (strncmp(c, needle, len) == 0) return line;
        if (*c == '\n') ++line;
    }
    return 0;
}

/// Copies `text` with every {T} replaced by the temporary folder and every {L:text} by the
/// reference problem's line holding that text (the expected FILE:LINE follows the file).
static void expand(const char *text, char *out, size_t size)
{
    size_t o = 0;
    for (const char *c = text; *c && o + 1 < size; ++c) {
        const char *end = strncmp(c, "{L:", 3) == 0 ? strchr(c, '}') : NULL;
        if (strncmp(c, "{T}", 3) == 0) {
            o += (size_t)snprintf(out + o, size - o, "%s", tmpdir);
            c += 2;
        } else if (end) {
            int line = reference_line_of(c + 3, (size_t)(end - c - 3));
            CHECK(line > 0);
            o += (size_t)snprintf(out + o, size - o, "%d", line);
            c = end;
        } else {
            out[o++] = *c;
        }
    }
    out[o < size ? o : size - 1] = '\0';
}

static void exit_codes_should_follow_one_rule(void)
{
    static char out[1 << 16];
    char args[1024], cmd[2048], path[512];
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
        const exit_case *c = &cases[i];
        expand(c->args, args, sizeof args);
        // A hang (the old output-interval fault) becomes exit 124 instead of a stuck test.
        snprintf(cmd, sizeof cmd, "timeout 120 %s %s", DCTCAL_BINARY, args);
        int rc = cli_run(cmd, out, sizeof out);
        if (rc != c->rc) {
            fprintf(stderr, "%s: exit %d, expected %d: %s\n  output: %.600s\n", c->what, rc, c->rc, args, out);
        }
        CHECK(rc == c->rc);
        if (c->message) {
            char message[512];
            expand(c->message, message, sizeof message);
            CHECK_STR_CONTAINS(out, message);
        }
        if (c->rc == 3 && c->message && strstr(c->message, "key '")) {
            CHECK_STR_CONTAINS(out, "expected"); // the FILE:LINE: key 'x': value 'v': expected ... form
        }
        if (c->absent) {
            expand(c->absent, path, sizeof path);
            if (cli_exists(path)) fprintf(stderr, "%s: %s exists\n", c->what, path);
            CHECK(!cli_exists(path));
        }
        if (c->present) {
            expand(c->present, path, sizeof path);
            if (!cli_exists(path)) fprintf(stderr, "%s: %s is missing\n", c->what, path);
            CHECK(cli_exists(path));
        }
    }
}

/// A shift that starts but does not synchronise is a result: its metrics say so and why.
static void unsynchronised_shift_should_be_a_result(void)
{
    static char json[1 << 16];
    char path[512];
    snprintf(path, sizeof path, "%s/sim_ns/metrics.json", tmpdir);
    FILE *f = fopen(path, "rb");
    CHECK(f != NULL);
    if (!f) return;
    size_t n = fread(json, 1, sizeof json - 1, f);
    fclose(f);
    json[n] = '\0';
    CHECK_STR_CONTAINS(json, "\"synchronised\": false");
    CHECK_STR_CONTAINS(json, "did not synchronise within 0.1 s");
}

/* ---- hostile review, items 5, 6, 12, 13, 14: values bounded at load, full key paths ---- */

/// Line (1-based) of the n-th (1-based) occurrence of needle in tmpdir/name; 0 when absent.
static unsigned line_of(const char *name, const char *needle, int n)
{
    static char text[1 << 16];
    char path[512];
    snprintf(path, sizeof path, "%s/%s", tmpdir, name);
    FILE *f = fopen(path, "rb");
    if (!f) return 0;
    size_t len = fread(text, 1, sizeof text - 1, f);
    fclose(f);
    text[len] = '\0';
    const char *at = text;
    for (int k = 0; k < n && at; ++k) at = strstr(k ? at + 1 : at, needle);
    if (!at) return 0;
    unsigned line = 1;
    for (const char *c = text; c < at; ++c) line += *c == '\n';
    return line;
}

/// The calibration maps' settings a search cannot honour are refused by calibrate before any
/// search: exit 3 naming FILE:LINE: key, no output folder. Found at load (an order, a factor
/// below 1) or when the levels are resolved (a torque the engine cannot give at the upshift, a
/// reserve above the pressure range, a torque axis the label map's ECU axis does not have). So
/// does recalibrate, before it fits anything.
static void map_settings_should_be_refused_before_the_search(void)
{
    static const struct {
        const char *name, *from, *to, *key;
    } bad[] = {
        {"m_order.yaml", "input_torque_Nm: 130,", "input_torque_Nm: 50, ",
         "calibration.torque_levels[1].input_torque_Nm"},
        {"m_high.yaml", "input_torque_Nm: 230,", "input_torque_Nm: 300,",
         "calibration.torque_levels[2].input_torque_Nm"},
        {"m_low.yaml", "torque_reserve_factor: 1.2 ", "torque_reserve_factor: 0.9 ",
         "calibration.torque_reserve_factor"},
        {"m_reserve.yaml", "torque_reserve_factor: 1.2 ", "torque_reserve_factor: 5.0 ",
         "calibration.torque_reserve_factor"},
        {"m_axis.yaml", "    - {input_torque_Nm: 230,", "#   - {input_torque_Nm: 230,", "calibration.torque_levels"},
        {"m_smooth.yaml", "smoothing_weight: 0.02 ", "smoothing_weight: -1   ", "calibration.smoothing_weight"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        const char *const edit[][2] = {{bad[i].from, bad[i].to}};
        write_variant(bad[i].name, edit, 1);
        char needle[256], cmd[2048], out[8192], dir[512];
        snprintf(needle, sizeof needle, "%s:", bad[i].name);
        snprintf(dir, sizeof dir, "%s/map_%zu", tmpdir, i);
        snprintf(cmd, sizeof cmd, "%s calibrate %s/%s --method grid --fidelity fast --quiet --no-verify --out %s",
                 DCTCAL_BINARY, tmpdir, bad[i].name, dir);
        int rc = cli_run(cmd, out, sizeof out);
        if (rc != 3) fprintf(stderr, "%s: exit %d\n%s\n", cmd, rc, out);
        CHECK(rc == 3);
        CHECK_STR_CONTAINS(out, needle);
        char key[160];
        snprintf(key, sizeof key, "key '%s'", bad[i].key);
        CHECK_STR_CONTAINS(out, key);
        CHECK(!cli_exists(dir));
        // recalibrate refuses them too, before its minutes of fitting
        snprintf(cmd, sizeof cmd, "%s recalibrate %s/%s %s/syn.csv --fit-evaluations 5 --out %s", DCTCAL_BINARY, tmpdir,
                 bad[i].name, tmpdir, dir);
        rc = cli_run(cmd, out, sizeof out);
        if (rc != 3) fprintf(stderr, "%s: exit %d\n%s\n", cmd, rc, out);
        CHECK(rc == 3);
        CHECK_STR_CONTAINS(out, key);
        CHECK(strstr(out, "identifying the friction state") == NULL);
        CHECK(!cli_exists(dir));
    }
}

/// A problem value that would make every cost, a constraint scale or the time limit
/// non-finite or absurd is refused at load by every search command: exit 3 naming
/// FILE:LINE: key, and no output folder.
static void calibration_values_should_be_bounded_at_load(void)
{
    static const struct {
        const char *name, *from, *to, *key;
    } bad[] = {
        {"k_ref.yaml", "    shift_time_s: 0.4\n", "    shift_time_s: 1e-320\n", "calibration.reference.shift_time_s"},
        {"k_hub.yaml", "hub_speed_std_rpm: 150", "hub_speed_std_rpm: 1e-300",
         "calibration.reference.hub_speed_std_rpm"},
        {"k_weight.yaml", "shift_time: 0.2", "shift_time: 1e12", "calibration.weights.shift_time"},
        {"k_limit.yaml", "max_friction_loss_J: 6000", "max_friction_loss_J: 1e-300",
         "calibration.limits.max_friction_loss_J"},
        {"k_time.yaml", "time_limit_s: 900", "time_limit_s: 1e-300", "calibration.time_limit_s"},
        {"k_soft.yaml", "stick_slip_soft_scale_radps: 1.0", "stick_slip_soft_scale_radps: 1e-200",
         "calibration.stick_slip_soft_scale_radps"},
        {"k_plus.yaml", "max_evaluations: 60", "max_evaluations: +60", "calibration.max_evaluations"},
        {"k_under.yaml", "stick_slip: 0.2", "stick_slip: 1e-400", "calibration.weights.stick_slip"},
        {"k_zero.yaml", "life_points_km: [0,", "life_points_km: [-0.0,", "calibration.life_points_km[0]"},
    };
    static const char *const commands[] = {"calibrate", "sweep", "optimize"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        const char *const edit[][2] = {{bad[i].from, bad[i].to}};
        write_variant(bad[i].name, edit, 1);
        char needle[256];
        snprintf(needle, sizeof needle, "%s:%u: key '%s': value '", bad[i].name, line_of(bad[i].name, bad[i].to, 1),
                 bad[i].key);
        for (size_t c = 0; c < sizeof commands / sizeof commands[0]; ++c) {
            char cmd[1024], out[8192], dir[512];
            snprintf(dir, sizeof dir, "%s/out_%zu_%zu", tmpdir, i, c);
            snprintf(cmd, sizeof cmd, "%s %s %s/%s --method grid --fidelity fast --quiet%s --out %s", DCTCAL_BINARY,
                     commands[c], tmpdir, bad[i].name, c == 1 ? "" : " --no-verify", dir);
            if (c == 1) { // sweep has no --method
                snprintf(cmd, sizeof cmd, "%s sweep %s/%s --grid 2x2 --fidelity fast --quiet --out %s", DCTCAL_BINARY,
                         tmpdir, bad[i].name, dir);
            }
            int rc = cli_run(cmd, out, sizeof out);
            if (rc != 3) fprintf(stderr, "%s: exit %d\n%s\n", cmd, rc, out);
            CHECK(rc == 3);
            CHECK_STR_CONTAINS(out, needle);
            CHECK(!cli_exists(dir));
        }
    }
}

/// Duplicate stage names: the message has FILE:LINE: and the key from the top.
static void duplicate_stage_should_name_its_full_key(void)
{
    const char *const edit[][2] = {{"{name: metaphase,", "{name: early,"}};
    write_variant("dup_stage.yaml", edit, 1);
    char cmd[1024], out[8192], needle[256];
    snprintf(cmd, sizeof cmd, "%s simulate %s/dup_stage.yaml --fidelity fast --no-plot --quiet --out %s/dup_out",
             DCTCAL_BINARY, tmpdir, tmpdir);
    CHECK(cli_run(cmd, out, sizeof out) == 3);
    snprintf(needle, sizeof needle,
             "dup_stage.yaml:%u: key 'frictions[0].stages[1].name': value 'early': expected a unique name",
             line_of("dup_stage.yaml", "{name: early,", 2));
    CHECK_STR_CONTAINS(out, needle);
}

/// The post-shift window is simulated whole: the trace reaches sync + post_shift_time_s
/// even when that is past the command's give-up time (no silent cap); a window whose
/// trace would be too long is refused at load naming the post-shift time.
static void post_shift_window_should_be_simulated_whole(void)
{
    const char *const edit[][2] = {{"post_shift_time_s: 0.30", "post_shift_time_s: 3.0"}};
    write_variant("post3.yaml", edit, 1);
    char cmd[1024], out[8192], path[512];
    snprintf(cmd, sizeof cmd, "%s simulate %s/post3.yaml --fidelity fast --no-plot --quiet --out %s/post3",
             DCTCAL_BINARY, tmpdir, tmpdir);
    CHECK(cli_run(cmd, out, sizeof out) == 0);
    snprintf(path, sizeof path, "%s/post3/metrics.json", tmpdir);
    json_t *metrics = cli_read_json(path);
    double t_sync = cli_json_number(metrics, "t_sync_s"), t_end = -1.0;
    json_decref(metrics);
    snprintf(cmd, sizeof cmd, "tail -n 1 %s/post3/trace.csv", tmpdir);
    if (cli_run(cmd, out, sizeof out) == 0) t_end = strtod(out, NULL);
    CHECK(t_sync > 0.0);
    CHECK(t_end >= t_sync + 3.0 - 1e-3); // 2.3 s (command + max_shift_time_s) before the fix
    const char *const edit2[][2] = {{"post_shift_time_s: 0.30", "post_shift_time_s: 10"},
                                    {"output_interval_s: 2.0e-4", "output_interval_s: 3.3e-6"}};
    write_variant("post10.yaml", edit2, 2);
    snprintf(cmd, sizeof cmd, "%s simulate %s/post10.yaml --fidelity fast --no-plot --quiet --out %s/post10",
             DCTCAL_BINARY, tmpdir, tmpdir);
    CHECK(cli_run(cmd, out, sizeof out) == 3);
    CHECK_STR_CONTAINS(out, "key 'solver.output_interval_s'");
    CHECK_STR_CONTAINS(out, "shift.post_shift_time_s");
    snprintf(path, sizeof path, "%s/post10", tmpdir);
    CHECK(!cli_exists(path));
}

/// recalibrate fits for minutes before it writes: an --out it cannot create must fail (exit 1,
/// naming the folder) before the fit starts, not after it.
static void recalibrate_should_refuse_an_uncreatable_out_at_once(void)
{
    char cmd[1024], out[8192];
    snprintf(cmd, sizeof cmd,
             "%s recalibrate %s/ok.yaml %s/syn.csv --problem-only --fit-evaluations 5 --out /proc/dctcal_no/rc",
             DCTCAL_BINARY, tmpdir, tmpdir);
    int rc = cli_run(cmd, out, sizeof out);
    CHECK(rc == 1);
    CHECK_STR_CONTAINS(out, "/proc/dctcal_no/rc");
    CHECK(strstr(out, "identifying the friction state") == NULL);
}

/// A search whose every simulation fails (an integrator allowed 3 steps) says so on its progress
/// line, instead of "failed: " and nothing; the run fails (exit 1).
static void failed_search_should_say_why(void)
{
    VARIANT("nosteps.yaml", {"dense_grid: [25, 25]", "dense_grid: [2, 2]"},
            {"max_evaluations: 60 ", "max_evaluations: 4 "}, {"max_steps: 500000", "max_steps: 3"});
    char cmd[1024], out[1 << 15], dir[512];
    snprintf(dir, sizeof dir, "%s/nosteps_out", tmpdir);
    snprintf(cmd, sizeof cmd, "%s calibrate %s/nosteps.yaml --method grid --fidelity fast --no-verify --out %s",
             DCTCAL_BINARY, tmpdir, dir);
    int rc = cli_run(cmd, out, sizeof out);
    CHECK(rc == 1);
    CHECK_STR_CONTAINS(out, "failed: no simulation of its search succeeded");
    CHECK(strstr(out, "failed: \n") == NULL);
}

int main(void)
{
    if (!cli_temp_dir(tmpdir, sizeof tmpdir, "hostile_exit")) return 2;
    write_problems();
    exit_codes_should_follow_one_rule();
    unsynchronised_shift_should_be_a_result();
    calibration_values_should_be_bounded_at_load();
    map_settings_should_be_refused_before_the_search();
    duplicate_stage_should_name_its_full_key();
    post_shift_window_should_be_simulated_whole();
    recalibrate_should_refuse_an_uncreatable_out_at_once();
    failed_search_should_say_why();
    cli_remove_tree(tmpdir);
    return check_report("test_hostile_exit");
}
