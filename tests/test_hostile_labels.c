// SPDX-License-Identifier: MIT
/// Inputs calibrate must refuse before it searches (found by a hostile review): a
/// maximum-pressure resolution that the whole search range admits but an entry's range does
/// not (the torque-capacity reserve raises its lower bound) is refused with exit 3, instead of
/// storing a value below the reserve; a SOURCE_DATE_EPOCH the tables cannot state is refused
/// before anything runs. Every refused command stops before its search; the one accepted step
/// runs a 6-evaluation fast calibration (seconds). Every run is under `timeout`.
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "cli_run.h"

#define PROBLEM "problems/sedan_dct6.yaml"
#define LABELS  "problems/sedan_dct6.labels.yaml"

static char tmpdir[256];

/// Writes `from` with the first `old` replaced by `new` (every occurrence when `all`) to `to`.
static bool copy_replacing(const char *from, const char *to, const char *old, const char *new, bool all)
{
    char *text = cli_read_text(from, NULL);
    if (!text || !strstr(text, old)) {
        free(text);
        return false;
    }
    FILE *f = fopen(to, "wb");
    bool ok = f != NULL;
    const char *at = text;
    for (const char *hit; f && (hit = strstr(at, old)) != NULL;) {
        fwrite(at, 1, (size_t)(hit - at), f);
        fputs(new, f);
        at = hit + strlen(old);
        if (!all) break;
    }
    if (f) {
        fputs(at, f);
        ok = fclose(f) == 0;
    }
    free(text);
    return ok;
}

/// The default problem with a budget of `evals` simulations per search, as tmpdir/p.yaml
/// (its path in problem): every calibration here runs in seconds.
static bool small_problem(const char *evals, char *problem, size_t size)
{
    char line[64];
    snprintf(problem, size, "%s/p.yaml", tmpdir);
    snprintf(line, sizeof line, "max_evaluations: %s", evals);
    return copy_replacing(PROBLEM, problem, "max_evaluations: 60", line, false);
}

/// The default problem in tmpdir with a label map whose maximum-pressure resolution is
/// `step`; runs calibrate into tmpdir/NAME and returns its exit code (out: what it printed).
static int calibrate_with_step(const char *name, const char *step, char *out, size_t size)
{
    char labels[512], problem[512], cmd[2048], res[64];
    snprintf(labels, sizeof labels, "%s/sedan_dct6.labels.yaml", tmpdir);
    snprintf(res, sizeof res, "resolution: %s\n", step);
    CHECK(copy_replacing(LABELS, labels, "resolution: 0.01\n", res, true));
    CHECK(small_problem("6", problem, sizeof problem));
    snprintf(cmd, sizeof cmd, "%s calibrate %s --fidelity fast --no-verify --quiet --out %s/%s", DCTCAL_BINARY, problem,
             tmpdir, name);
    return cli_run_timed(cmd, out, size);
}

/// At 230 N m the reserve raises the lowest maximum pressure to 4.1 .. 5.0 bar: [4.5, 8] bar
/// holds no multiple of 4.5 bar although the search range [3, 8] bar does (4.5). The old code
/// searched, then wrote 4.5 bar where the reserve needs 4.99 bar (6.78 rounds to 9, one step
/// inward is 4.5), exit 0.
static void a_step_no_entry_range_holds_should_be_refused(void)
{
    char out[8192], path[512];
    CHECK(calibrate_with_step("coarse", "4.5", out, sizeof out) == 3);
    CHECK_STR_CONTAINS(out, ".resolution = 4.5 bar: expected a step with a multiple inside every entry's range of "
                            "the maximum pressure; at ");
    CHECK_STR_CONTAINS(out, "(its lower bound is the torque-capacity reserve) and holds none");
    snprintf(path, sizeof path, "%s/coarse", tmpdir);
    CHECK(!cli_exists(path)); // refused before the search: no output folder
    // A step every entry's range holds (5 bar: 5 is in [4.99, 8]) still runs.
    CHECK(calibrate_with_step("five", "5", out, sizeof out) == 0);
    snprintf(path, sizeof path, "%s/five/calibration.dcm", tmpdir);
    CHECK(cli_exists(path));
}

/// SOURCE_DATE_EPOCH sets the tables' creation time. One gmtime cannot state (the old code
/// wrote "created -1126091476-01-00T09:46:39Z" after the whole search) or that is not decimal
/// digits (" 5", "0x10" were read) is refused before anything runs: exit 2, no folder.
static void a_bad_source_date_epoch_should_be_refused_first(void)
{
    static const char *const bad[] = {"99999999999999999", "253402300800", "' 5'", "0x10", "-1", "1e9"};
    char cmd[2048], out[8192], path[512];
    snprintf(path, sizeof path, "%s/epoch", tmpdir);
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        snprintf(cmd, sizeof cmd, "env SOURCE_DATE_EPOCH=%s %s calibrate %s --fidelity fast --quiet --out %s", bad[i],
                 DCTCAL_BINARY, PROBLEM, path);
        CHECK(cli_run_timed(cmd, out, sizeof out) == 2);
        CHECK_STR_CONTAINS(out, "dctcal calibrate: SOURCE_DATE_EPOCH '");
        CHECK_STR_CONTAINS(out, "': expected whole seconds since 1970, decimal digits from 0 to 253402300799");
        CHECK(!cli_exists(path));
    }
}

/// Two outputs named alike, or a stage curve whose name grows past 127 bytes once {stage} is
/// replaced: the tables could never be written, so the run is refused before any search (it
/// searched the whole batch, then failed with exit 1 naming a removed staging folder).
static void label_names_should_be_checked_before_the_search(void)
{
    char labels[512], problem[512], cmd[2048], out[8192], path[512];
    snprintf(labels, sizeof labels, "%s/sedan_dct6.labels.yaml", tmpdir);
    snprintf(path, sizeof path, "%s/names", tmpdir);
    CHECK(small_problem("6", problem, sizeof problem));
    snprintf(cmd, sizeof cmd, "%s calibrate %s --fidelity fast --no-verify --quiet --out %s", DCTCAL_BINARY, problem,
             path);
    CHECK(copy_replacing(LABELS, labels, "name: DCT_K2_MaxPressure_Map", "name: DCT_K2_RiseRate_early", false));
    CHECK(cli_run_timed(cmd, out, sizeof out) == 3);
    CHECK_STR_CONTAINS(out, "the name DCT_K2_RiseRate_early is given to two outputs");
    CHECK(!cli_exists(path));
    char long_name[200];
    snprintf(long_name, sizeof long_name, "name: %0120d{stage}", 0);
    long_name[6] = 'A'; // a label starts with a letter
    CHECK(copy_replacing(LABELS, labels, "name: DCT_K2_RiseRate_{stage}", long_name, false));
    CHECK(cli_run_timed(cmd, out, sizeof out) == 3);
    CHECK_STR_CONTAINS(out, "is longer than 127 bytes");
    CHECK(!cli_exists(path));
    // A stage named "1st" in a template that starts with {stage}: "1st_RR" is no label.
    char first[512];
    snprintf(first, sizeof first, "%s/first.yaml", tmpdir);
    CHECK(copy_replacing(problem, first, "name: early, ", "name: 1st,   ", false));
    CHECK(copy_replacing(LABELS, labels, "name: DCT_K2_RiseRate_{stage}", "name: \"{stage}_RR\"", false));
    snprintf(cmd, sizeof cmd, "%s calibrate %s --fidelity fast --no-verify --quiet --out %s", DCTCAL_BINARY, first,
             path);
    CHECK(cli_run_timed(cmd, out, sizeof out) == 3);
    CHECK_STR_CONTAINS(out, "for stage '1st' is 1st_RR: expected a label of the form [A-Za-z_][A-Za-z0-9_.]*");
    CHECK(!cli_exists(path));
}

/// A simulated shift of 0.62 s (shift.max_shift_time_s) that some entries cannot end within:
/// every evaluation of those entries fails. The tables are still written, with those rows
/// marked infeasible at the failure penalty and finite stand-ins (the old code made no table
/// at all: "the map smoothing failed", exit 1).
static void entries_without_a_success_should_be_infeasible_rows(void)
{
    char problem[512], tight[512], cmd[2048], out[16384], path[512];
    snprintf(tight, sizeof tight, "%s/tight.yaml", tmpdir);
    CHECK(small_problem("6", problem, sizeof problem));
    CHECK(copy_replacing(problem, tight, "max_shift_time_s: 2.0", "max_shift_time_s: 0.62", false));
    CHECK(copy_replacing(tight, problem, "max_shift_time_s: 0.8 ", "max_shift_time_s: 0.62 ", false));
    snprintf(path, sizeof path, "%s/tight", tmpdir);
    snprintf(cmd, sizeof cmd, "cp %s %s/ && %s calibrate %s --fidelity fast --no-verify --out %s", LABELS, tmpdir,
             DCTCAL_BINARY, problem, path);
    CHECK(cli_run_timed(cmd, out, sizeof out) == 0);
    CHECK_STR_CONTAINS(out, "the calibration is marked infeasible (feasible = 0)");
    snprintf(path, sizeof path, "%s/tight/calibration.csv", tmpdir);
    char *csv = cli_read_text(path, NULL);
    CHECK(csv != NULL);
    size_t infeasible = 0, rows = 0;
    for (char *line = csv ? strtok(csv, "\n") : NULL; line; line = strtok(NULL, "\n")) {
        if (line[0] == '#' || strncmp(line, "kind,", 5) == 0) continue;
        ++rows;
        CHECK(strstr(line, "nan") == NULL && strstr(line, "inf") == NULL);
        char *f = line;
        for (int c = 0; c < 8 && f; ++c) f = strchr(f + 1, ','); // the 9th column: cost
        if (f && strncmp(f, ",100.0,", 7) == 0) ++infeasible;
    }
    printf("tight shift time: %zu of %zu rows at the failure penalty\n", infeasible, rows);
    CHECK(rows == 3 * (3 + 13) && infeasible > 0 && infeasible < rows);
    free(csv);
    // Their searches have no optimum to re-simulate: empty fields, never "nan" or x = (0, 0).
    snprintf(path, sizeof path, "%s/tight/full_fidelity_check.csv", tmpdir);
    char *check = cli_read_text(path, NULL);
    CHECK(check && strstr(check, "nan") == NULL && strstr(check, ",,,,\n") != NULL);
    free(check);
}

/// The tables' note records every --set as given, however long (it was cut at 1023 bytes,
/// dropping the last ones, here the seed the searches ran with).
static void the_note_should_hold_every_set(void)
{
    char problem[512], cmd[8192], out[16384], path[512];
    CHECK(small_problem("4", problem, sizeof problem));
    int n = snprintf(cmd, sizeof cmd, "cp %s %s/ && %s calibrate %s --fidelity fast --no-verify --quiet --out %s/note",
                     LABELS, tmpdir, DCTCAL_BINARY, problem, tmpdir);
    char zeros[151];
    memset(zeros, '0', 150);
    zeros[150] = '\0';
    for (int i = 0; i < 7; ++i) n += snprintf(cmd + n, sizeof cmd - (size_t)n, " --set cost_noise_rel=2.3%se-5", zeros);
    snprintf(cmd + n, sizeof cmd - (size_t)n, " --set seed=777");
    CHECK(cli_run_timed(cmd, out, sizeof out) == 0);
    snprintf(path, sizeof path, "%s/note/calibration.csv", tmpdir);
    char *csv = cli_read_text(path, NULL);
    CHECK(csv && strstr(csv, "--set seed=777; the search fidelity made these tables"));
    CHECK(csv && strstr(csv, "# seed: 777"));
    free(csv);
}

int main(void)
{
    if (!cli_temp_dir(tmpdir, sizeof tmpdir, "hostile_labels")) return 1;
    a_step_no_entry_range_holds_should_be_refused();
    a_bad_source_date_epoch_should_be_refused_first();
    label_names_should_be_checked_before_the_search();
    entries_without_a_success_should_be_infeasible_rows();
    the_note_should_hold_every_set();
    cli_remove_tree(tmpdir);
    return check_report("test_hostile_labels");
}
