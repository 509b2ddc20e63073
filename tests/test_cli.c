// SPDX-License-Identifier: MIT
/// End-to-end checks of `dctcal simulate` as a user runs it: outputs, exit codes,
/// error messages, and that nothing is written when a run fails.
#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "check.h"
#include "cli_run.h"
#include "dctcal/diagnose.h"

static char tmpdir[256];

static bool exists(const char *dir, const char *name)
{
    char path[512];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    struct stat st;
    return stat(path, &st) == 0 && st.st_size > 0;
}

static bool read_file(const char *dir, const char *name, char *buf, size_t size)
{
    char path[512];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "r");
    if (!f) return false;
    size_t n = fread(buf, 1, size - 1, f);
    buf[n] = '\0';
    fclose(f);
    return true;
}

static void simulate_should_write_every_output(void)
{
    char out[8192], dir[300];
    snprintf(dir, sizeof dir, "%s/ok", tmpdir);
    CHECK(cli_runf(out, sizeof out,
                   "%s simulate problems/sedan_dct6.yaml --stage final --fidelity fast --sensor --out %s",
                   DCTCAL_BINARY, dir) == 0);
    CHECK_STR_CONTAINS(out, "shift time");
    const char *files[] = {"trace.csv", "events.csv", "metrics.json", "shift.png", "sensor.csv"};
    for (int i = 0; i < 5; ++i) {
        CHECK(exists(dir, files[i]));
    }
    char path[1024];
    snprintf(path, sizeof path, "%s/metrics.json", dir);
    json_t *metrics = cli_read_json(path);
    const char *keys[] = {"shift_time_s", "hub_speed_std_rpm", "stick_slip_count", "friction_loss_J",
                          "micro_slip_threshold_Nm"};
    for (int i = 0; i < 5; ++i) {
        CHECK(isfinite(cli_json_number(metrics, keys[i])));
    }
    CHECK(strcmp(cli_json_string(metrics, "fidelity"), "fast") == 0);
    CHECK(strcmp(cli_json_string(metrics, "stage"), "final") == 0);
    json_decref(metrics);
    static char csv[4096];
    CHECK(read_file(dir, "trace.csv", csv, sizeof csv));
    CHECK_STR_CONTAINS(csv, "time_s,");
    CHECK_STR_CONTAINS(csv, "even_torque_nm");
    CHECK_STR_CONTAINS(csv, "odd_pressure_bar");
    CHECK_STR_CONTAINS(csv, "even_state");
    // A PNG starts with its signature.
    char png[16];
    CHECK(read_file(dir, "shift.png", png, sizeof png));
    CHECK(png[1] == 'P' && png[2] == 'N' && png[3] == 'G');
}

static void bad_input_should_fail_cleanly(void)
{
    char out[8192], dir[300];
    struct stat st;
    // A malformed problem file: exit 3, message names file and key, nothing written.
    snprintf(dir, sizeof dir, "%s/bad1", tmpdir);
    CHECK(cli_runf(out, sizeof out, "%s simulate tests/bad_problems/negative_inertia.yaml --out %s", DCTCAL_BINARY,
                   dir) == 3);
    CHECK_STR_CONTAINS(out, "negative_inertia.yaml");
    CHECK_STR_CONTAINS(out, "inertia_kgm2");
    CHECK(stat(dir, &st) != 0);
    // Out-of-range controllable: exit 2, nothing written.
    snprintf(dir, sizeof dir, "%s/bad2", tmpdir);
    CHECK(cli_runf(out, sizeof out, "%s simulate problems/sedan_dct6.yaml --rise-rate 400 --out %s", DCTCAL_BINARY,
                   dir) == 2);
    CHECK_STR_CONTAINS(out, "rise rate 400");
    CHECK(stat(dir, &st) != 0);
    // NaN on the command line.
    CHECK(cli_runf(out, sizeof out, "%s simulate problems/sedan_dct6.yaml --max-pressure nan --out %s", DCTCAL_BINARY,
                   dir) == 2);
    CHECK_STR_CONTAINS(out, "--max-pressure");
    // Unknown stage and unknown option.
    CHECK(cli_runf(out, sizeof out, "%s simulate problems/sedan_dct6.yaml --stage late --out %s", DCTCAL_BINARY, dir) ==
          2);
    CHECK_STR_CONTAINS(out, "late");
    CHECK(cli_runf(out, sizeof out, "%s simulate problems/sedan_dct6.yaml --rise 20", DCTCAL_BINARY) == 2);
    CHECK_STR_CONTAINS(out, "unknown option --rise");
    CHECK(stat(dir, &st) != 0);
    // Missing file.
    CHECK(cli_runf(out, sizeof out, "%s simulate no/such/file.yaml", DCTCAL_BINARY) == 3);
    CHECK_STR_CONTAINS(out, "no/such/file.yaml");
}

static void help_should_answer_everywhere(void)
{
    char out[8192];
    CHECK(cli_runf(out, sizeof out, "%s --help", DCTCAL_BINARY) == 0);
    CHECK_STR_CONTAINS(out, "simulate");
    CHECK(cli_runf(out, sizeof out, "%s simulate --help", DCTCAL_BINARY) == 0);
    CHECK_STR_CONTAINS(out, "--rise-rate");
    CHECK(cli_runf(out, sizeof out, "%s frobnicate", DCTCAL_BINARY) == 2);
}

/// Every option a command accepts (its cli_<command>_options table in src/cli) is named in its
/// --help: the tables and the texts are kept by hand, and had drifted (--threads, --store).
static void help_should_list_every_option(void)
{
    static const char *const commands[][2] = {{"simulate", "cmd_simulate.c"},       {"sweep", "cmd_sweep.c"},
                                              {"optimize", "cmd_optimize.c"},       {"calibrate", "cmd_calibrate.c"},
                                              {"compare", "cmd_compare.c"},         {"synth", "cmd_synth.c"},
                                              {"diagnose", "cmd_diagnose.c"},       {"identify", "cmd_identify.c"},
                                              {"recalibrate", "cmd_recalibrate.c"}, {"blindtest", "cmd_diagnose.c"}};
    static char help[65536];
    for (size_t c = 0; c < sizeof commands / sizeof commands[0]; ++c) {
        char path[600], table[64];
        snprintf(path, sizeof path, "%s/src/cli/%s", DCTCAL_SOURCE_DIR, commands[c][1]);
        snprintf(table, sizeof table, "cli_%s_options[] = {", commands[c][0]);
        char *src = cli_read_text(path, NULL);
        const char *at = src ? strstr(src, table) : NULL;
        const char *end = at ? strstr(at, "{NULL") : NULL;
        CHECK(at && end);
        CHECK(cli_runf(help, sizeof help, "%s %s --help", DCTCAL_BINARY, commands[c][0]) == 0);
        size_t options = 0;
        for (const char *q = at ? strstr(at, "{\"") : NULL; q && q < end; q = strstr(q + 2, "{\"")) {
            char name[64], flag[70];
            size_t len = strcspn(q + 2, "\"");
            snprintf(name, sizeof name, "%.*s", (int)(len < 60 ? len : 60), q + 2);
            snprintf(flag, sizeof flag, "--%s", name);
            ++options;
            if (strcmp(name, "help") == 0) continue;
            if (!strstr(help, flag)) fprintf(stderr, "dctcal %s --help does not name %s\n", commands[c][0], flag);
            CHECK(strstr(help, flag) != NULL);
        }
        CHECK(options >= 3);
        free(src);
    }
}

static void life_position_should_interpolate(void)
{
    char out[8192], dir[300];
    snprintf(dir, sizeof dir, "%s/life", tmpdir);
    // 150 000 km is the metaphase midpoint: the friction parameters must equal metaphase's.
    CHECK(cli_runf(out, sizeof out,
                   "%s simulate problems/sedan_dct6.yaml --life-km 150000 --fidelity fast --no-plot --out %s",
                   DCTCAL_BINARY, dir) == 0);
    char path[1024];
    snprintf(path, sizeof path, "%s/metrics.json", dir);
    json_t *metrics = cli_read_json(path);
    CHECK(json_number_value(cli_json_find(metrics, "mu_s")) == 0.125);
    json_decref(metrics);
    // 120 000 km lies 70 % of the way from the early (50k) to the metaphase (150k) midpoint:
    // mu_s = 0.14 - 0.7 * (0.14 - 0.125) = 0.1295.
    CHECK(cli_runf(out, sizeof out,
                   "%s simulate problems/sedan_dct6.yaml --life-km 120000 --fidelity fast --no-plot --out %s",
                   DCTCAL_BINARY, dir) == 0);
    metrics = cli_read_json(path);
    CHECK(fabs(json_number_value(cli_json_find(metrics, "mu_s")) - 0.1295) < 1e-12);
    json_decref(metrics);
    CHECK(cli_runf(out, sizeof out, "%s simulate problems/sedan_dct6.yaml --life-km -5 --out %s", DCTCAL_BINARY, dir) ==
          2);
}

static void diagnose_inputs_should_be_checked(void)
{
    char out[8192], dir[300];
    snprintf(dir, sizeof dir, "%s/diag", tmpdir);
    // A measured CSV without its sidecar: exit 3, the missing file named, nothing written.
    char csv[400];
    snprintf(csv, sizeof csv, "%s/shift.csv", tmpdir);
    FILE *f = fopen(csv, "w");
    fprintf(f, "time_s,engine_speed_rpm\n0,1\n");
    fclose(f);
    CHECK(cli_runf(out, sizeof out, "%s diagnose problems/sedan_dct6.yaml %s --out %s", DCTCAL_BINARY, csv, dir) == 3);
    CHECK_STR_CONTAINS(out, "shift.json");
    struct stat st;
    CHECK(stat(dir, &st) != 0);
    // synth: an unknown effect and an out-of-range parameter are usage errors.
    CHECK(cli_runf(out, sizeof out, "%s synth problems/sedan_dct6.yaml --effect warp_drive --out %s/x", DCTCAL_BINARY,
                   tmpdir) == 2);
    CHECK_STR_CONTAINS(out, "unknown effect 'warp_drive'");
    CHECK(cli_runf(out, sizeof out, "%s synth problems/sedan_dct6.yaml --effect hydraulic_lag:tau_s=9 --out %s/x",
                   DCTCAL_BINARY, tmpdir) == 2);
    CHECK_STR_CONTAINS(out, "tau_s=9");
    // A synthesised shift reads back and diagnoses; the truth file is not among the inputs.
    CHECK(cli_runf(out, sizeof out,
                   "%s synth problems/sedan_dct6.yaml --fidelity fast --out %s/s1 --quiet && %s diagnose "
                   "problems/sedan_dct6.yaml %s/s1.csv --out %s --fit-evaluations 6 --quiet",
                   DCTCAL_BINARY, tmpdir, DCTCAL_BINARY, tmpdir, dir) == 0);
    static char json[65536];
    CHECK(read_file(dir, "diagnosis.json", json, sizeof json));
    const char *keys[] = {"\"where\"",           "\"effect\"",     "\"confidence\"",
                          "\"parameters\"",      "\"gap_before\"", "\"gap_after\"",
                          "\"shrink_fraction\"", "\"ranking\"",    "\"holdout\": false"};
    for (int i = 0; i < 9; ++i) CHECK_STR_CONTAINS(json, keys[i]);
    CHECK(exists(dir, "report.md"));
}

/// diagnose --life-km: a shift made at 175 000 km (its sidecar names the stage whose range holds
/// it, metaphase, midpoint 150 000) replays through the same model with the friction law of
/// 175 000 km, so its nominal gap is smaller than at the stage's own law; the report records the
/// life, not the stage. A life outside 0..1e7 km is a usage error.
static void diagnose_should_replay_at_a_life(void)
{
    char out[8192], dir[600], path[700];
    CHECK(cli_runf(out, sizeof out,
                   "%s synth problems/sedan_dct6.yaml --life-km 175000 --fidelity fast --quiet --out %s/l1",
                   DCTCAL_BINARY, tmpdir) == 0);
    double gap[2] = {NAN, NAN};
    for (int k = 0; k < 2; ++k) {
        snprintf(dir, sizeof dir, "%s/dlife%d", tmpdir, k);
        CHECK(cli_runf(out, sizeof out,
                       "%s diagnose problems/sedan_dct6.yaml %s/l1.csv --fit-evaluations 6 --quiet %s --out %s",
                       DCTCAL_BINARY, tmpdir, k == 0 ? "--life-km 175000 --refit 0" : "", dir) == 0);
        snprintf(path, sizeof path, "%s/diagnosis.json", dir);
        json_t *d = cli_read_json(path);
        gap[k] = cli_json_number(d, "gap_before");
        // The settings the verdict depends on are recorded; the re-fit is on unless --refit 0.
        const json_t *settings = cli_json_find(d, "settings");
        CHECK(json_integer_value(json_object_get(settings, "refit_effects")) == (k == 0 ? 0 : DCT_DIAG_CLI_REFIT));
        CHECK(json_integer_value(json_object_get(settings, "fit_evaluations")) == 6);
        const char *fidelity = json_string_value(json_object_get(settings, "fidelity"));
        CHECK(fidelity && strcmp(fidelity, "fast") == 0);
        const json_t *life = cli_json_find(d, "life_km"), *stage = cli_json_find(d, "stage");
        CHECK(k == 0 ? json_number_value(life) == 175000.0 && json_is_null(stage)
                     : json_is_null(life) &&
                           strcmp(json_string_value(stage) ? json_string_value(stage) : "", "metaphase") == 0);
        json_decref(d);
    }
    CHECK(gap[0] < gap[1]);
    printf("diagnose of a 175 000 km shift: nominal gap %.3f at that life, %.3f at its stage\n", gap[0], gap[1]);
    CHECK(cli_runf(out, sizeof out, "%s diagnose problems/sedan_dct6.yaml %s/l1.csv --life-km -1 --out %s/dbad",
                   DCTCAL_BINARY, tmpdir, tmpdir) == 2);
    CHECK_STR_CONTAINS(out, "--life-km");
}

/// A fit takes seconds to minutes: identify reports each step of it on stderr (the stage looks,
/// the fits from the best two, the intervals), counted to the last, and nothing with --quiet.
static void identify_should_report_progress(void)
{
    char out[8192], dir[600];
    snprintf(dir, sizeof dir, "%s/progress", tmpdir);
    CHECK(cli_runf(out, sizeof out,
                   "%s synth problems/sedan_dct6.yaml --fidelity fast --out %s/p1 --quiet && %s identify "
                   "problems/sedan_dct6.yaml %s/p1.csv --out %s --fit-evaluations 6",
                   DCTCAL_BINARY, tmpdir, DCTCAL_BINARY, tmpdir, dir) == 0);
    // three stages in the default problem: 3 looks + 2 fits + the intervals
    CHECK_STR_CONTAINS(out, "identify: [1/6] stage look at early");
    CHECK_STR_CONTAINS(out, "identify: [4/6] fit from");
    CHECK_STR_CONTAINS(out, "identify: [6/6] intervals");
    CHECK(cli_runf(out, sizeof out,
                   "%s identify problems/sedan_dct6.yaml %s/p1.csv --out %s --fit-evaluations 6 --quiet", DCTCAL_BINARY,
                   tmpdir, dir) == 0);
    CHECK(strstr(out, "identify: [") == NULL);
    // diagnose of a shift whose sidecar gives no stage identifies it first: its steps, said as such
    CHECK(cli_runf(out, sizeof out,
                   "cp %s/p1.csv %s/nostage.csv && grep -v '\"stage\"' %s/p1.json > %s/nostage.json && %s diagnose "
                   "problems/sedan_dct6.yaml %s/nostage.csv --out %s/dg --fit-evaluations 5",
                   tmpdir, tmpdir, tmpdir, tmpdir, DCTCAL_BINARY, tmpdir, tmpdir) == 0);
    const char *said = strstr(out, "no stage: identifying the life stage"),
               *look = strstr(out, "diagnose: [1/6] stage look");
    CHECK(said != NULL && look != NULL && said < look);
    CHECK_STR_CONTAINS(out, "diagnose: [6/6] intervals");
}

/// The value of column `col` in the last row of DIR/NAME (a CSV with a header row); NAN when
/// the file or the column is missing.
static double last_row_value(const char *dir, const char *name, const char *col)
{
    static char csv[1 << 20];
    if (!read_file(dir, name, csv, sizeof csv)) return NAN;
    size_t len = strlen(csv);
    while (len > 0 && csv[len - 1] == '\n') csv[--len] = '\0';
    const char *last = strrchr(csv, '\n');
    if (!last) return NAN;
    int index = 0;
    const char *h = csv, *found = NULL;
    for (; h < last; ++index) {
        size_t n = strcspn(h, ",\n");
        if (n == strlen(col) && strncmp(h, col, n) == 0) {
            found = h;
            break;
        }
        if (h[n] != ',') break;
        h += n + 1;
    }
    if (!found) return NAN;
    const char *v = last + 1;
    for (int i = 0; i < index && v; ++i) {
        v = strchr(v, ',');
        if (v) ++v;
    }
    return v ? strtod(v, NULL) : NAN;
}

/// synth --shift-control: the mode reaches the TCU of the synthetic car. sedan_dct6's 1->2
/// upshift has the even clutch on-coming: in paper mode it is held at the maximum pressure to
/// the end (docs/model.md, shift control: the paper's open loop), while the coordinated end state
/// regulates a micro-slip, so its command ends below that saturation (the commands carry no
/// noise: 1e-3 bar is above the file's 6-decimal resolution). The problem's own mode
/// (coordinated) is the default; a bad value is exit 2 naming it, and writes nothing.
static void synth_shift_control_should_reach_the_recording(void)
{
    char out[4096], dir[300];
    snprintf(dir, sizeof dir, "%s/mode", tmpdir);
    CHECK(mkdir(dir, 0755) == 0);
    const char *modes[] = {"paper", "coordinated", NULL};
    for (int i = 0; i < 3; ++i) {
        char opt[64] = "";
        if (modes[i]) snprintf(opt, sizeof opt, "--shift-control %s", modes[i]);
        CHECK(cli_runf(out, sizeof out, "%s synth problems/sedan_dct6.yaml --fidelity fast %s --quiet --out %s/m%d",
                       DCTCAL_BINARY, opt, dir, i) == 0);
        char truth[400];
        snprintf(truth, sizeof truth, "%s/m%d.truth.json", dir, i);
        json_t *t = cli_read_json(truth);
        CHECK(strcmp(cli_json_string(t, "shift_control"), modes[i] ? modes[i] : "coordinated") == 0);
        json_decref(t);
    }
    char path[400];
    snprintf(path, sizeof path, "%s/m0.json", dir);
    json_t *sidecar = cli_read_json(path);
    const double p_max_bar = cli_json_number(sidecar, "max_pressure_bar");
    json_decref(sidecar);
    const double paper_end = last_row_value(dir, "m0.csv", "even_pressure_cmd_bar");
    const double coordinated_end = last_row_value(dir, "m1.csv", "even_pressure_cmd_bar");
    printf("on-coming command at the end: paper %.6f bar, coordinated %.6f bar (p_max %.6f bar)\n", paper_end,
           coordinated_end, p_max_bar);
    CHECK(fabs(paper_end - p_max_bar) < 1e-6);
    CHECK(coordinated_end < p_max_bar - 1e-3);
    // The default is the problem's mode: the same recording as --shift-control coordinated.
    CHECK(cli_runf(out, sizeof out, "cmp -s %s/m1.csv %s/m2.csv", dir, dir) == 0);
    CHECK(cli_runf(out, sizeof out, "%s synth problems/sedan_dct6.yaml --shift-control Paper --out %s/bad",
                   DCTCAL_BINARY, dir) == 2);
    CHECK_STR_CONTAINS(out, "--shift-control 'Paper': expected paper or coordinated");
    CHECK(!exists(dir, "bad.csv") && !exists(dir, "bad.json") && !exists(dir, "bad.truth.json"));
    CHECK(cli_runf(out, sizeof out, "%s blindtest problems/sedan_dct6.yaml --shift-control open --out %s/bt",
                   DCTCAL_BINARY, dir) == 2);
    CHECK_STR_CONTAINS(out, "dctcal blindtest: --shift-control 'open': expected paper or coordinated");
    CHECK(!exists(dir, "bt"));
    CHECK(cli_runf(out, sizeof out, "%s synth --help", DCTCAL_BINARY) == 0);
    CHECK_STR_CONTAINS(out, "--shift-control paper|coordinated");
    CHECK(cli_runf(out, sizeof out, "%s blindtest --help", DCTCAL_BINARY) == 0);
    CHECK_STR_CONTAINS(out, "--shift-control paper|coordinated");
}

/// --set NAME=VALUE reaches the search (a smaller budget is obeyed and recorded) and a bad
/// setting is a usage error that names it, before anything runs.
static void search_settings_should_apply_or_fail_by_name(void)
{
    char out[4096], dir[300];
    snprintf(dir, sizeof dir, "%s/opt", tmpdir);
    CHECK(cli_runf(out, sizeof out,
                   "%s optimize problems/sedan_dct6.yaml --stage early --method ipopt --fidelity fast "
                   "--no-verify --quiet --set max_evals=11 --set fd_step=0.01 --out %s",
                   DCTCAL_BINARY, dir) == 0);
    char result_path[1024];
    snprintf(result_path, sizeof result_path, "%s/result.json", dir);
    json_t *result = cli_read_json(result_path);
    CHECK(cli_json_number(result, "evaluations") == 11.0);
    const json_t *settings = json_object_get(result, "settings");
    CHECK(json_array_size(settings) == 2);
    CHECK(strcmp(json_string_value(json_array_get(settings, 0)) ? json_string_value(json_array_get(settings, 0)) : "",
                 "max_evals=11") == 0);
    CHECK(strcmp(json_string_value(json_array_get(settings, 1)) ? json_string_value(json_array_get(settings, 1)) : "",
                 "fd_step=0.01") == 0);
    json_decref(result);
    const char *bad[][2] = {{"fd_step=2", "\"fd_step\" = \"2\": expected a number in"},
                            {"no_such_knob=1", "\"no_such_knob\": unknown name"},
                            {"fd_step", "'fd_step': expected NAME=VALUE"}};
    for (int i = 0; i < 3; ++i) {
        CHECK(cli_runf(out, sizeof out, "%s optimize problems/sedan_dct6.yaml --set %s --out %s/bad%d", DCTCAL_BINARY,
                       bad[i][0], tmpdir, i) == 2);
        CHECK_STR_CONTAINS(out, bad[i][1]);
        char name[16];
        snprintf(name, sizeof name, "bad%d", i);
        CHECK(!exists(tmpdir, name)); // refused before the output folder is made
    }
}

int main(void)
{
    if (!cli_temp_dir(tmpdir, sizeof tmpdir, "cli")) return 2;
    simulate_should_write_every_output();
    bad_input_should_fail_cleanly();
    help_should_answer_everywhere();
    help_should_list_every_option();
    life_position_should_interpolate();
    diagnose_inputs_should_be_checked();
    synth_shift_control_should_reach_the_recording();
    search_settings_should_apply_or_fail_by_name();
    identify_should_report_progress();
    diagnose_should_replay_at_a_life();
    cli_remove_tree(tmpdir);
    return check_report("test_cli");
}
