// SPDX-License-Identifier: MIT
// What a run refuses to read or to overwrite (docs/diagnose.md "A record of the whole shift",
// docs/outputs.md "No result replaces an input"), driven as a user drives the binary:
//  - a record cut before its handover or before its sync, one with too few samples before the
//    command, and one that starts reversing are refused with exit 3 naming the file, before any fit;
//  - a result that would replace an input (the sidecar of a shift named diagnosis.csv, the
//    problem file under recalibrate's problem.yaml, a problem named metrics.json under
//    simulate) is refused with exit 2 and the input keeps its bytes;
//  - a problem read through a pipe is hashed from the bytes the loader read (the store key and
//    problem_sha256 were the empty input's);
//  - recalibrate --problem-only checks --set like the full run.
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "cli_run.h"
#include "dctcal/calibrate.h"
#include "dctcal/fsutil.h"
#include "dctcal/outputs.h"
#include "dctcal/problem.h"

#define PROBLEM "problems/sedan_dct6.yaml"

static char tmp[256];
static char out[65536];

static bool same_bytes(const char *a, const char *b)
{
    size_t na = 0, nb = 0;
    char *x = cli_read_text(a, &na), *y = cli_read_text(b, &nb);
    bool same = x && y && na == nb && memcmp(x, y, na) == 0;
    free(x);
    free(y);
    return same;
}

/// One synthetic shift (fast plant, 500 Hz, the command at 0.3006 s) as tmp/s.csv.
static bool make_shift(void)
{
    return cli_runf(out, sizeof out, "%s synth %s --stage early --fidelity fast --quiet --out %s/s", DCTCAL_BINARY,
                    PROBLEM, tmp) == 0;
}

/// A copy of tmp/s.csv as tmp/NAME.csv, rows filtered by the awk program (rows after the
/// header and comments), with the sidecar copied.
static void variant(const char *name, const char *awk_program)
{
    CHECK(cli_runf(out, sizeof out,
                   "awk -F, 'BEGIN{OFS=\",\"} /^#/ || NR==1 {print; next} {%s}' %s/s.csv > %s/%s.csv && cp %s/s.json "
                   "%s/%s.json",
                   awk_program, tmp, tmp, name, tmp, tmp, name) == 0);
}

static int diagnose(const char *name)
{
    return cli_runf(out, sizeof out, "%s diagnose %s %s/%s.csv --fit-evaluations 12 --quiet --out %s/out_%s",
                    DCTCAL_BINARY, PROBLEM, tmp, name, tmp, name);
}

static void records_should_cover_the_shift(void)
{
    // Ends 60 ms after the command, before the off-going clutch slips: no handover.
    variant("early_cut", "if ($1 <= 0.36) print");
    CHECK(diagnose("early_cut") == 3);
    CHECK(strstr(out, "early_cut.csv: no handover between the shift command") != NULL);
    // Ends 0.35 s after it, in the inertia phase: no sync in the record or in its replay.
    variant("cut", "if ($1 <= 0.65) print");
    CHECK(diagnose("cut") == 3);
    CHECK(strstr(out, "cut.csv: the record ends") && strstr(out, "before the shift synchronises"));
    char cut_out[320];
    snprintf(cut_out, sizeof cut_out, "%s/out_cut", tmp);
    CHECK(!cli_exists(cut_out));
    // Starts 2.6 ms before the command (at 0.3006 s): 2 samples to estimate the noise from.
    variant("late", "if ($1 >= 0.2975) print");
    CHECK(diagnose("late") == 3);
    CHECK(strstr(out, "late.csv: 2 samples before the shift command") != NULL);
    // Every speed negated: the replay would start from the problem's speed instead.
    variant("reverse", "$2 = -$2; $3 = -$3; $4 = -$4; $5 = -$5; $8 = -$8; $9 = -$9; print");
    CHECK(diagnose("reverse") == 3);
    CHECK(strstr(out, "reverse.csv: vehicle_speed_kmh at the first sample is -") != NULL);
    // The slowest record synth makes (50 Hz: 15 samples before its command) passes every check.
    CHECK(cli_runf(out, sizeof out, "%s synth %s --stage early --fidelity fast --sample-hz 50 --quiet --out %s/hz50",
                   DCTCAL_BINARY, PROBLEM, tmp) == 0);
    CHECK(cli_runf(out, sizeof out,
                   "%s diagnose %s %s/hz50.csv --fit-evaluations 12 --refit 0 --threads 2 --quiet --out %s/out_hz50",
                   DCTCAL_BINARY, PROBLEM, tmp, tmp) == 0);
}

static void results_should_never_replace_inputs(void)
{
    // A shift named diagnosis.csv: its sidecar is diagnosis.json, a result of diagnose.
    char d[300], sidecar[320], keep[320];
    snprintf(d, sizeof d, "%s/car", tmp);
    CHECK(cli_runf(out, sizeof out, "mkdir -p %s && cp %s/s.csv %s/diagnosis.csv && cp %s/s.json %s/diagnosis.json", d,
                   tmp, d, tmp, d) == 0);
    snprintf(sidecar, sizeof sidecar, "%s/diagnosis.json", d);
    snprintf(keep, sizeof keep, "%s/s.json", tmp);
    CHECK(cli_runf(out, sizeof out, "%s diagnose %s %s/diagnosis.csv --quiet --out %s", DCTCAL_BINARY, PROBLEM, d, d) ==
          2);
    CHECK(strstr(out, "would replace this run's input") != NULL);
    CHECK(same_bytes(sidecar, keep));
    // The same input reached through another spelling of the folder.
    CHECK(cli_runf(out, sizeof out, "%s diagnose %s %s/diagnosis.csv --quiet --out %s/../car/", DCTCAL_BINARY, PROBLEM,
                   d, d) == 2);
    CHECK(same_bytes(sidecar, keep));
    // recalibrate writes DIR/problem.yaml: the problem file given there is refused, unchanged.
    CHECK(cli_runf(out, sizeof out, "cp %s %s/problem.yaml && cp problems/sedan_dct6.labels.yaml %s/", PROBLEM, d, d) ==
          0);
    char problem[320];
    snprintf(problem, sizeof problem, "%s/problem.yaml", d);
    CHECK(cli_runf(out, sizeof out, "cd %s && %s recalibrate problem.yaml diagnosis.csv --problem-only --quiet --out .",
                   d, DCTCAL_BINARY) == 2);
    CHECK(strstr(out, "'./problem.yaml' would replace this run's input") != NULL);
    CHECK(same_bytes(problem, PROBLEM));
    // The check at the commit, for every command: a problem file named like a result.
    CHECK(cli_runf(out, sizeof out, "cp %s %s/metrics.json", PROBLEM, d) == 0);
    char named[320];
    snprintf(named, sizeof named, "%s/metrics.json", d);
    CHECK(cli_runf(out, sizeof out, "cd %s && %s simulate metrics.json --fidelity fast --no-plot --quiet --out .", d,
                   DCTCAL_BINARY) == 2);
    CHECK(strstr(out, "would replace this run's input") != NULL);
    CHECK(same_bytes(named, PROBLEM));
    // A fresh search empties DIR/evaluations.sqlite: a problem of that name is refused, unchanged.
    CHECK(cli_runf(out, sizeof out, "cp %s %s/evaluations.sqlite && cp problems/sedan_dct6.labels.yaml %s/", PROBLEM, d,
                   d) == 0);
    char store[320];
    snprintf(store, sizeof store, "%s/evaluations.sqlite", d);
    CHECK(cli_runf(out, sizeof out, "%s optimize %s --fidelity fast --set max_evals=4 --no-verify --quiet --out %s",
                   DCTCAL_BINARY, store, d) == 2);
    CHECK(same_bytes(store, PROBLEM));
    // A --store named like a result (result.json) was renamed over while open: refused at the
    // commit, and the store keeps every evaluation for --resume.
    char named_store[320];
    snprintf(named_store, sizeof named_store, "%s/result.json", d);
    CHECK(cli_runf(out, sizeof out,
                   "%s optimize %s --fidelity fast --set max_evals=4 --no-verify --quiet --out %s --store %s",
                   DCTCAL_BINARY, PROBLEM, d, named_store) == 2);
    CHECK(strstr(out, "would replace this run's evaluation store") != NULL);
    CHECK(cli_runf(out, sizeof out,
                   "%s optimize %s --fidelity fast --set max_evals=4 --no-verify --out %s/resumed --store %s --resume",
                   DCTCAL_BINARY, PROBLEM, d, named_store) == 0);
    CHECK(strstr(out, " 0 evaluations") != NULL); // every request answered by the kept store
    // recalibrate's own report: a shift named recalibration.csv has the sidecar recalibration.json.
    CHECK(cli_runf(out, sizeof out, "cp %s/s.csv %s/recalibration.csv && cp %s/s.json %s/recalibration.json", tmp, d,
                   tmp, d) == 0);
    char rsidecar[320];
    snprintf(rsidecar, sizeof rsidecar, "%s/recalibration.json", d);
    CHECK(cli_runf(out, sizeof out, "%s recalibrate %s %s/recalibration.csv --problem-only --quiet --out %s",
                   DCTCAL_BINARY, PROBLEM, d, d) == 2);
    CHECK(same_bytes(rsidecar, keep));
    // recalibrate's nominal calibration writes DIR/nominal/calibration.csv: a shift of that name
    // is refused before the fit (it was refused only at that calibration's commit, minutes later).
    CHECK(cli_runf(out, sizeof out,
                   "mkdir -p %s/nominal && cp %s/s.csv %s/nominal/calibration.csv && cp %s/s.json "
                   "%s/nominal/calibration.json",
                   d, tmp, d, tmp, d) == 0);
    char ncsv[340], kept_csv[320];
    snprintf(ncsv, sizeof ncsv, "%s/nominal/calibration.csv", d);
    snprintf(kept_csv, sizeof kept_csv, "%s/s.csv", tmp);
    CHECK(cli_runf(out, sizeof out, "%s recalibrate %s %s --quiet --out %s", DCTCAL_BINARY, PROBLEM, ncsv, d) == 2);
    CHECK(strstr(out, "nominal/calibration.csv' would replace this run's input") != NULL);
    CHECK(strstr(out, "identifying") == NULL && same_bytes(ncsv, kept_csv));
    // recalibrate reads its problem more than once: a pipe is refused, not read empty.
    CHECK(cli_runf(out, sizeof out, "cat %s | %s recalibrate /dev/stdin %s/s.csv --problem-only --quiet --out %s/rp",
                   PROBLEM, DCTCAL_BINARY, tmp, tmp) == 2);
    CHECK(strstr(out, "not a regular file") != NULL);
    // recalibrate --problem-only still checks its search options.
    CHECK(cli_runf(out, sizeof out, "%s recalibrate %s %s/s.csv --problem-only --set bogus=1 --quiet --out %s/rc",
                   DCTCAL_BINARY, PROBLEM, tmp, tmp) == 2);
    CHECK(strstr(out, "bogus") != NULL);
}

/// A result folder is replaced whole (blindtest's cases/): an input anywhere below it, not only
/// directly in it, stops the commit, and nothing is moved.
static void a_result_folder_should_not_replace_a_nested_input(void)
{
    char dir[300], input[360], staged[DCT_PATH_MAX], err[1024];
    snprintf(dir, sizeof dir, "%s/nested", tmp);
    snprintf(input, sizeof input, "%s/cases/sub/problem.yaml", dir);
    CHECK(cli_runf(out, sizeof out, "mkdir -p %s/cases/sub && cp %s %s", dir, PROBLEM, input) == 0);
    dct_outputs_protect_input(input);
    dct_outputs o;
    CHECK(dct_outputs_begin(&o, dir, err, sizeof err) == DCT_OK);
    CHECK(cli_runf(out, sizeof out, "mkdir -p %s/cases && echo x > %s/cases/case00.csv",
                   dct_outputs_path(&o, ".", staged, sizeof staged), staged) == 0);
    CHECK(dct_outputs_commit(&o, err, sizeof err) == DCT_ERR_USAGE);
    CHECK(strstr(err, "would replace the folder of this run's input") != NULL);
    dct_outputs_abort(&o);
    CHECK(same_bytes(input, PROBLEM));
}

static void a_piped_problem_should_be_hashed_from_what_was_read(void)
{
    char fifo[300];
    snprintf(fifo, sizeof fifo, "%s/problem.fifo", tmp);
    // The writer lets go of the captured output before it blocks opening the FIFO.
    CHECK(cli_runf(out, sizeof out, "mkfifo %s && (exec >/dev/null 2>&1 </dev/null; cat %s > %s &)", fifo, PROBLEM,
                   fifo) == 0);
    dct_problem *p = NULL;
    dct_problem_error err;
    CHECK(dct_problem_load(fifo, &p, &err) == DCT_OK);
    char from_bytes[17], from_file[17], sha_bytes[65], sha_file[65];
    if (p) {
        dct_calib_bytes_hash(p->source_bytes, p->source_length, from_bytes);
        dct_bytes_sha256(p->source_bytes, p->source_length, sha_bytes);
        CHECK(dct_calib_file_hash(PROBLEM, from_file) == DCT_OK);
        CHECK(dct_file_sha256(PROBLEM, sha_file) == DCT_OK);
        CHECK(strcmp(from_bytes, from_file) == 0);
        CHECK(strcmp(sha_bytes, sha_file) == 0);
        dct_problem_free(p);
    }
}

/// A problem whose first friction no clutch uses: simulate labels its run with the stage it ran
/// (the on-coming clutch's friction's first), not the unused friction's.
static void simulate_should_label_the_stage_it_ran(void)
{
    CHECK(cli_runf(out, sizeof out,
                   "awk '{print} /^frictions:/{print \"  - name: unused\\n    law: linear\\n    stages:\\n"
                   "      - {name: brandnew, life_start_km: 0, life_end_km: 50, mu_s: 0.5}\"}' %s > %s/two.yaml && "
                   "%s simulate %s/two.yaml --fidelity fast --no-plot --quiet --out %s/two",
                   PROBLEM, tmp, DCTCAL_BINARY, tmp, tmp) == 0);
    char path[320];
    snprintf(path, sizeof path, "%s/two/metrics.json", tmp);
    char *json = cli_read_text(path, NULL);
    CHECK(json && strstr(json, "\"stage\": \"early\"") && !strstr(json, "brandnew"));
    free(json);
    // An --out with a newline is echoed escaped (docs/cli.md "Echoed values"), on one line.
    CHECK(cli_runf(out, sizeof out, "%s simulate %s --fidelity fast --no-plot --out '%s/a\nb'", DCTCAL_BINARY, PROBLEM,
                   tmp) == 0);
    CHECK(strstr(out, "/a\\nb/\n") != NULL);
    // ... and in the library's messages: the store protection's refusal names both paths escaped.
    CHECK(cli_runf(out, sizeof out,
                   "%s optimize %s --fidelity fast --set max_evals=2 --no-verify --quiet --out '%s/a\nb/o' --store "
                   "'%s/a\nb/o/result.json'",
                   DCTCAL_BINARY, PROBLEM, tmp, tmp) == 2);
    CHECK(strstr(out, "/a\\nb/o/result.json' would replace this run's evaluation store '") != NULL);
}

int main(void)
{
    if (!cli_temp_dir(tmp, sizeof tmp, "input_guards") || !make_shift()) {
        fprintf(stderr, "cannot make the synthetic shift: %s\n", out);
        return 1;
    }
    records_should_cover_the_shift();
    results_should_never_replace_inputs();
    a_result_folder_should_not_replace_a_nested_input();
    a_piped_problem_should_be_hashed_from_what_was_read();
    simulate_should_label_the_stage_it_ran();
    cli_remove_tree(tmp);
    return check_report("test_input_guards");
}
