// SPDX-License-Identifier: MIT
/// Issue 9 (items 6, 10, 11, 12): one exit-code rule for every command, checked as a table.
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

static char tmpdir[256];

/// Runs a shell command, captures stderr+stdout into `out`, returns the exit code.
static int run(const char *cmd, char *out, size_t out_size)
{
    char full[4096];
    snprintf(full, sizeof full, "%s 2>&1", cmd);
    FILE *p = popen(full, "r");
    size_t n = p ? fread(out, 1, out_size - 1, p) : 0;
    out[n] = '\0';
    int rc = p ? pclose(p) : -1;
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

static bool exists(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0;
}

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

#define VARIANT(name, ...)                                                   \
    do {                                                                     \
        static const char *const edits_[][2] = {__VA_ARGS__};                \
        write_variant(name, edits_, sizeof edits_ / sizeof edits_[0]);       \
    } while (0)

static void write_problems(void)
{
    // Small budgets so every search command finishes in about a second.
    VARIANT("ok.yaml", {"dense_grid: [25, 25]", "dense_grid: [2, 2]"}, {"max_evaluations: 60 ", "max_evaluations: 4 "});
    // Content faults found at load, and two found only when the model is compiled.
    VARIANT("heavy.yaml", {"mass_kg: 1500", "mass_kg: 1e6"});
    VARIANT("steep.yaml", {"road_grade_rad: 0.0", "road_grade_rad: 0.4999999"});
    VARIANT("idle.yaml", {"  throttle: 0.4", "  throttle: 0.0"});
    VARIANT("standstill.yaml", {"schedule_speed_kmh: [10,  15,  20,  26,  32,  38]", "schedule_speed_kmh: [0, 0, 0, 0, 0, 0]"});
    VARIANT("tiny_interval.yaml", {"output_interval_s: 2.0e-4", "output_interval_s: 1e-300"});
    // Starts at 1 km/h and gives up after 0.3 s: the upshift speed is never reached.
    VARIANT("never.yaml", {"  mode: from_schedule", "  mode: from_schedule\n  vehicle_speed_kmh: 1"},
            {"  max_shift_time_s: 2.0", "  max_shift_time_s: 0.3"}, {"max_shift_time_s: 0.8 ", "max_shift_time_s: 0.3 "});
    // Starts, but 0.1 s is too short to synchronise: a result, not a failure.
    VARIANT("nosync.yaml", {"  max_shift_time_s: 2.0", "  max_shift_time_s: 0.1"},
            {"max_shift_time_s: 0.8 ", "max_shift_time_s: 0.1 "});
}

typedef struct exit_case {
    const char *what;     ///< row of the table
    const char *args;     ///< after the binary; {T} = the temporary folder
    int rc;               ///< expected exit code
    const char *message;  ///< expected in the output (NULL: not checked)
    const char *absent;   ///< {T}/... that must not exist afterwards (NULL: not checked)
    const char *present;  ///< {T}/... that must exist afterwards (NULL: not checked)
} exit_case;

static const exit_case cases[] = {
    /* simulate */
    {"simulate good", "simulate {T}/ok.yaml --fidelity fast --no-plot --quiet --out {T}/sim", 0, NULL, NULL,
     "{T}/sim/metrics.json"},
    {"simulate bad command line", "simulate {T}/ok.yaml --no-such-option 1 --out {T}/sim_cl", 2, "--no-such-option",
     "{T}/sim_cl", NULL},
    {"simulate bad file (load)", "simulate {T}/heavy.yaml --out {T}/sim_f1", 3, "heavy.yaml:125: key 'vehicle.mass_kg'",
     "{T}/sim_f1", NULL},
    {"simulate tiny output interval", "simulate {T}/tiny_interval.yaml --out {T}/sim_f2", 3,
     "key 'solver.output_interval_s'", "{T}/sim_f2", NULL},
    {"simulate upshift at standstill", "simulate {T}/standstill.yaml --out {T}/sim_f3", 3,
     "key 'shift.schedule_speed_kmh[0]'", "{T}/sim_f3", NULL},
    {"simulate grade too steep (model)", "simulate {T}/steep.yaml --out {T}/sim_f4", 3,
     "steep.yaml:131: key 'vehicle.road_grade_rad'", "{T}/sim_f4", NULL},
    {"simulate throttle 0 (model)", "simulate {T}/idle.yaml --quiet --out {T}/sim_f5", 3, "idle.yaml:141: key 'shift.throttle'",
     "{T}/sim_f5", NULL},
    {"simulate no such stage", "simulate {T}/ok.yaml --stage nosuch --out {T}/sim_n", 2, "--stage 'nosuch'", "{T}/sim_n",
     NULL},
    {"simulate rise rate outside the range", "simulate {T}/ok.yaml --rise-rate 400 --out {T}/sim_n2", 2,
     "rise rate 400", "{T}/sim_n2", NULL},
    {"simulate shift never starts, --quiet", "simulate {T}/never.yaml --fidelity fast --quiet --out {T}/sim_never", 1,
     "the shift command never came", "{T}/sim_never", NULL},
    {"simulate shift does not synchronise", "simulate {T}/nosync.yaml --fidelity fast --no-plot --quiet --out {T}/sim_ns",
     0, NULL, NULL, "{T}/sim_ns/metrics.json"},
    /* synth */
    {"synth good", "synth {T}/ok.yaml --fidelity fast --quiet --out {T}/syn", 0, NULL, NULL, "{T}/syn.csv"},
    {"synth bad command line", "synth {T}/ok.yaml --no-such-option 1 --out {T}/syn_cl", 2, "--no-such-option",
     "{T}/syn_cl.csv", NULL},
    {"synth bad file", "synth {T}/heavy.yaml --fidelity fast --out {T}/syn_f", 3, "key 'vehicle.mass_kg'",
     "{T}/syn_f.csv", NULL},
    {"synth bad file (model)", "synth {T}/steep.yaml --fidelity fast --out {T}/syn_f2", 3, "key 'vehicle.road_grade_rad'",
     "{T}/syn_f2.csv", NULL},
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
    {"optimize good", "optimize {T}/ok.yaml --stage early --fidelity fast --no-verify --quiet --set max_evals=4 --out {T}/op",
     0, NULL, NULL, "{T}/op"},
    {"optimize bad command line", "optimize {T}/ok.yaml --no-such-option 1 --out {T}/op_cl", 2, "--no-such-option",
     "{T}/op_cl", NULL},
    {"optimize bad file", "optimize {T}/heavy.yaml --out {T}/op_f", 3, "key 'vehicle.mass_kg'", "{T}/op_f", NULL},
    {"optimize bad file (model)", "optimize {T}/idle.yaml --out {T}/op_f2", 3, "key 'shift.throttle'", "{T}/op_f2", NULL},
    {"optimize no such stage", "optimize {T}/ok.yaml --stage nosuch --out {T}/op_n", 2, "'nosuch'", NULL, NULL},
    /* calibrate (no --stage: the named thing is the method) */
    {"calibrate good", "calibrate {T}/ok.yaml --fidelity fast --no-verify --quiet --threads 2 --out {T}/ca", 0, NULL, NULL,
     "{T}/ca"},
    {"calibrate bad command line", "calibrate {T}/ok.yaml --no-such-option 1 --out {T}/ca_cl", 2, "--no-such-option",
     "{T}/ca_cl", NULL},
    {"calibrate bad file", "calibrate {T}/heavy.yaml --out {T}/ca_f", 3, "key 'vehicle.mass_kg'", "{T}/ca_f", NULL},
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
    {"compare bad file (model)", "compare {T}/steep.yaml --out {T}/co_f2", 3, "key 'vehicle.road_grade_rad'", "{T}/co_f2",
     NULL},
    {"compare no such stage in the list", "compare {T}/ok.yaml --stages early,nosuch --out {T}/co_n", 2, "'nosuch'",
     "{T}/co_n", NULL},
    /* diagnose (needs the synth row's shift) */
    {"diagnose good", "diagnose {T}/ok.yaml {T}/syn.csv --fit-evaluations 5 --quiet --out {T}/dg", 0, NULL, NULL,
     "{T}/dg/diagnosis.json"},
    {"diagnose bad command line", "diagnose {T}/ok.yaml {T}/syn.csv --no-such-option 1 --out {T}/dg_cl", 2,
     "--no-such-option", "{T}/dg_cl", NULL},
    {"diagnose bad file", "diagnose {T}/heavy.yaml {T}/syn.csv --out {T}/dg_f", 3, "key 'vehicle.mass_kg'", "{T}/dg_f",
     NULL},
    {"diagnose bad file (model)", "diagnose {T}/steep.yaml {T}/syn.csv --out {T}/dg_f2", 3, "key 'vehicle.road_grade_rad'",
     "{T}/dg_f2", NULL},
    {"diagnose no such measured file", "diagnose {T}/ok.yaml {T}/nosuch.csv --out {T}/dg_n", 3, "nosuch.csv", "{T}/dg_n",
     NULL},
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

/// Copies `text` with every {T} replaced by the temporary folder.
static void expand(const char *text, char *out, size_t size)
{
    size_t o = 0;
    for (const char *c = text; *c && o + 1 < size; ++c) {
        if (strncmp(c, "{T}", 3) == 0) {
            o += (size_t)snprintf(out + o, size - o, "%s", tmpdir);
            c += 2;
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
        int rc = run(cmd, out, sizeof out);
        if (rc != c->rc) {
            fprintf(stderr, "%s: exit %d, expected %d: %s\n  output: %.600s\n", c->what, rc, c->rc, args, out);
        }
        CHECK(rc == c->rc);
        if (c->message) {
            CHECK_STR_CONTAINS(out, c->message);
        }
        if (c->rc == 3 && c->message && strstr(c->message, "key '")) {
            CHECK_STR_CONTAINS(out, "expected"); // the FILE:LINE: key 'x': value 'v': expected ... form
        }
        if (c->absent) {
            expand(c->absent, path, sizeof path);
            if (exists(path)) fprintf(stderr, "%s: %s exists\n", c->what, path);
            CHECK(!exists(path));
        }
        if (c->present) {
            expand(c->present, path, sizeof path);
            if (!exists(path)) fprintf(stderr, "%s: %s is missing\n", c->what, path);
            CHECK(exists(path));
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

int main(void)
{
    snprintf(tmpdir, sizeof tmpdir, "/tmp/dctcal_hostile_exit_XXXXXX");
    if (!mkdtemp(tmpdir)) {
        perror("mkdtemp");
        return 2;
    }
    write_problems();
    exit_codes_should_follow_one_rule();
    unsynchronised_shift_should_be_a_result();
    char cmd[300];
    snprintf(cmd, sizeof cmd, "rm -rf %s", tmpdir);
    if (system(cmd) != 0) {
        fprintf(stderr, "could not remove %s\n", tmpdir);
    }
    return check_report("test_hostile_exit");
}
