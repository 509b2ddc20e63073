// SPDX-License-Identifier: MIT
/// The calibration batch as a user runs it: the same seed gives byte-identical tables
/// with 1 or 2 threads; a batch killed with SIGKILL at random moments (5 times) and
/// resumed gives tables byte-identical to an uninterrupted run and recomputes nothing
/// that finished; SIGINT stops it with a non-zero exit and no tables; and the objective
/// turns a solver failure into a recorded failed evaluation.
#include <fcntl.h>
#include <math.h>
#include <signal.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "check.h"
#include "dctcal/calibrate.h"
#include "dctcal/evalstore.h"
#include "sim_fixture.h"

static char dir[256];
static char problem_path[512];

/// A copy of the default problem with a small search budget, so the batch takes seconds.
static void write_small_problem(void)
{
    FILE *in = fopen("problems/sedan_dct6.yaml", "r");
    snprintf(problem_path, sizeof problem_path, "%s/small.yaml", dir);
    FILE *out = fopen(problem_path, "w");
    char line[1024];
    while (in && out && fgets(line, sizeof line, in)) {
        if (strstr(line, "max_evaluations:")) {
            fputs("  max_evaluations: 12\n", out);
        } else if (strstr(line, "input_torque_Nm: 230") || strncmp(line, "  label_map:", 12) == 0) {
            continue; // two torque levels (default label names) test the batch in two thirds of the time
        } else if (strncmp(line, "  fidelity:", 11) == 0) {
            fputs("  fidelity: fast\n", out);
        } else {
            fputs(line, out);
        }
    }
    if (in) fclose(in);
    if (out) fclose(out);
}

static pid_t spawn_calibrate(const char *out, const char *threads, bool resume)
{
    fflush(stdout); // or the child would print our buffered lines again
    fflush(stderr);
    pid_t pid = fork();
    if (pid == 0) {
        int null = open("/dev/null", O_WRONLY);
        dup2(null, STDOUT_FILENO);
        dup2(null, STDERR_FILENO);
        const char *argv[12] = {DCTCAL_BINARY, "calibrate", problem_path, "--out",       out,
                                "--threads",   threads,     "--quiet",    "--no-verify", resume ? "--resume" : NULL,
                                NULL};
        execv(DCTCAL_BINARY, (char *const *)argv);
        _exit(127);
    }
    return pid;
}

static int wait_exit(pid_t pid)
{
    int status = 0;
    waitpid(pid, &status, 0);
    if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

static bool same_file(const char *a, const char *b)
{
    FILE *fa = fopen(a, "rb"), *fb = fopen(b, "rb");
    bool same = fa && fb;
    while (same) {
        int ca = fgetc(fa), cb = fgetc(fb);
        if (ca != cb) same = false;
        if (ca == EOF || cb == EOF) break;
    }
    if (fa) fclose(fa);
    if (fb) fclose(fb);
    return same;
}

static bool tables_identical(const char *d1, const char *d2)
{
    static const char *files[] = {"calibration.csv", "calibration.json", "calibration.dcm", "calibration.cdfx"};
    bool all = true;
    for (int i = 0; i < 4; ++i) {
        char a[600], b[600];
        snprintf(a, sizeof a, "%s/%s", d1, files[i]);
        snprintf(b, sizeof b, "%s/%s", d2, files[i]);
        if (!same_file(a, b)) {
            fprintf(stderr, "%s and %s differ\n", a, b);
            all = false;
        }
    }
    return all;
}

/// Splits a CSV line without quotes into at most 64 fields (in place).
static int split_csv(char *line, char *fields[64])
{
    int n = 0;
    for (char *c = line; n < 64;) {
        fields[n++] = c;
        char *comma = strchr(c, ',');
        if (!comma) break;
        *comma = '\0';
        c = comma + 1;
    }
    return n;
}

/// True when two calibration.csv rows of torque level 0 hold the same search outcome (the best
/// cost any search found and where): `a` and `b` are "stage:NAME" or "life:KM" as printed.
static bool same_values(const char *out, const char *a, const char *b)
{
    char path[600], line[2048], header[2048] = "", found[2][512] = {"", ""};
    snprintf(path, sizeof path, "%s/calibration.csv", out);
    FILE *f = fopen(path, "r");
    char *names[64];
    int n_names = 0;
    while (f && fgets(line, sizeof line, f)) {
        line[strcspn(line, "\n")] = '\0';
        if (line[0] == '#') continue;
        char *fields[64];
        if (!header[0]) {
            snprintf(header, sizeof header, "%s", line);
            n_names = split_csv(header, names);
            continue;
        }
        int n = split_csv(line, fields);
        const char *kind = "", *level = "", *stage = "", *life = "", *best[3] = {"", "", ""};
        for (int i = 0; i < n && i < n_names; ++i) {
            if (!strcmp(names[i], "kind")) kind = fields[i];
            if (!strcmp(names[i], "level")) level = fields[i];
            if (!strcmp(names[i], "stage")) stage = fields[i];
            if (!strcmp(names[i], "life_km")) life = fields[i];
            if (!strcmp(names[i], "best_cost")) best[0] = fields[i];
            if (!strcmp(names[i], "best_rise_rate_bar_per_s")) best[1] = fields[i];
            if (!strcmp(names[i], "best_max_pressure_bar")) best[2] = fields[i];
        }
        if (strcmp(level, "0") != 0) continue;
        char id[128];
        snprintf(id, sizeof id, "%s:%s", kind, !strcmp(kind, "stage") ? stage : life);
        for (int k = 0; k < 2; ++k) {
            if (!strcmp(id, k == 0 ? a : b)) snprintf(found[k], sizeof found[k], "%s,%s,%s", best[0], best[1], best[2]);
        }
    }
    if (f) fclose(f);
    return found[0][0] && strcmp(found[0], found[1]) == 0;
}

static size_t store_records(const char *out)
{
    char path[600];
    snprintf(path, sizeof path, "%s/evaluations.sqlite", out);
    dct_evalstore_def def = dct_evalstore_def_default();
    def.read_only = true;
    dct_evalstore *s = NULL;
    char msg[256];
    size_t n = 0;
    if (dct_evalstore_open(path, &def, &s, msg, sizeof msg) == DCT_OK) {
        dct_evalstore_count(s, NULL, NULL, &n);
    }
    dct_evalstore_close(s);
    return n;
}

static bool exists(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0;
}

int main(void)
{
    snprintf(dir, sizeof dir, "/tmp/dctcal_calib_XXXXXX");
    if (!mkdtemp(dir)) return 2;
    // The tables carry their creation time: fixed, so that two runs write identical files.
    setenv("SOURCE_DATE_EPOCH", "1797500000", 1);
    char cp[600];
    snprintf(cp, sizeof cp, "cp problems/sedan_dct6.labels.yaml '%s/'", dir);
    if (system(cp) != 0) return 2;
    write_small_problem();
    char ref[300], two[300], killed[300], stopped[300];
    snprintf(ref, sizeof ref, "%s/ref", dir);
    snprintf(two, sizeof two, "%s/two", dir);
    snprintf(killed, sizeof killed, "%s/killed", dir);
    snprintf(stopped, sizeof stopped, "%s/stopped", dir);

    // 0. A label map whose rise-rate step is wider than the search range (5-40 bar/s) would
    //    store every calibration as the same value: refused before any search (exit 3), no
    //    output folder.
    char sh[2048], coarse_out[300], log[300];
    snprintf(coarse_out, sizeof coarse_out, "%s/coarse_out", dir);
    snprintf(log, sizeof log, "%s/coarse.log", dir);
    snprintf(sh, sizeof sh,
             "sed 's/^    resolution: 0.1$/    resolution: 50/' problems/sedan_dct6.labels.yaml > "
             "'%s/coarse.labels.yaml' && "
             "sed 's#^  label_map: .*#  label_map: coarse.labels.yaml#' problems/sedan_dct6.yaml > '%s/coarse.yaml' && "
             "grep -q 'resolution: 50' '%s/coarse.labels.yaml'",
             dir, dir, dir);
    CHECK(system(sh) == 0);
    snprintf(sh, sizeof sh, "'%s' calibrate '%s/coarse.yaml' --fidelity fast --out '%s' > '%s' 2>&1", DCTCAL_BINARY,
             dir, coarse_out, log);
    int coarse_rc = system(sh);
    CHECK(WIFEXITED(coarse_rc) && WEXITSTATUS(coarse_rc) == 3);
    snprintf(sh, sizeof sh,
             "grep -qF 'outputs.rise_rate_map.resolution = 50 bar/s: expected a step no wider than the search range "
             "shift.rise_rate_bar_per_s [5, 40]' '%s'",
             log);
    CHECK(system(sh) == 0);
    CHECK(!exists(coarse_out));

    // 1. Same seed, 1 and 2 threads: identical tables.
    CHECK(wait_exit(spawn_calibrate(ref, "1", false)) == 0);
    CHECK(wait_exit(spawn_calibrate(two, "2", false)) == 0);
    CHECK(tables_identical(ref, two));
    size_t ref_records = store_records(ref);
    printf("uninterrupted batch: %zu evaluations stored\n", ref_records);
    // Per torque level 16 points, 9 distinct frictions (0, 25 000 and 50 000 km are the early
    // stage's plateau, 150 000 km is the metaphase midpoint, 250 000 to 300 000 km the final
    // plateau): 9 searches of at most 12 evaluations, the other 7 points share them. Two levels
    // (the copy keeps 60 and 130 N m): 18 searches. The smoothing re-simulates, per level, both
    // neighbours' optima at each of the 8 neighbour pairs that ran different searches (2 x 16),
    // and each search's optimum at its lowest maximum pressure unless it is there (<= 18).
    // With warm starts (docs/calibration.md) a search may stop before its budget, and a
    // neighbour optimum its search already simulated is not re-checked: at least one
    // evaluation per search, at most the budget plus every re-check.
    CHECK(ref_records >= 18 && ref_records <= 18 * 12 + 32 + 18);
    CHECK(same_values(ref, "stage:early", "life:0.0"));
    CHECK(same_values(ref, "stage:final", "life:300000.0"));
    CHECK(!same_values(ref, "stage:early", "life:100000.0"));

    // 2. Killed with SIGKILL at random moments (at least 5 kills that landed mid-run),
    //    resumed each time, then finished.
    srand(20201);
    int kills = 0;
    bool fresh = true;
    // The kill window starts at 80 ms and moves later while nothing has been stored yet, so
    // that a slow build (sanitizers, a loaded machine) still gets kills that land mid-run.
    long window_start_ms = 80;
    for (int attempt = 0; attempt < 20 && kills < 5; ++attempt) {
        pid_t pid = spawn_calibrate(killed, "2", !fresh);
        fresh = false;
        long delay_ms = window_start_ms + rand() % 270;
        struct timespec d = {delay_ms / 1000, (delay_ms % 1000) * 1000000L};
        nanosleep(&d, NULL);
        kill(pid, SIGKILL);
        int rc = wait_exit(pid);
        if (rc == 128 + SIGKILL) ++kills;
        size_t stored = store_records(killed);
        printf("attempt %d, SIGKILL after %.3f s: exit %d, %zu evaluations stored\n", attempt + 1,
               (double)delay_ms * 1e-3, rc, stored);
        if (stored == 0) window_start_ms += 250;
    }
    CHECK(kills >= 5);
    size_t before_final = store_records(killed);
    CHECK(wait_exit(spawn_calibrate(killed, "2", true)) == 0);
    CHECK(tables_identical(ref, killed));
    // Nothing was evaluated twice: the store holds exactly the uninterrupted run's points.
    CHECK(store_records(killed) == ref_records);
    CHECK(before_final > 0);

    // 3. SIGINT: non-zero exit, a message, no tables, the finished evaluations kept.
    pid_t pid = spawn_calibrate(stopped, "2", false);
    struct timespec d = {0, 600000000L};
    nanosleep(&d, NULL);
    kill(pid, SIGINT);
    int rc = wait_exit(pid);
    printf("SIGINT: exit %d, %zu evaluations stored\n", rc, store_records(stopped));
    CHECK(rc == 1);
    char path[600];
    snprintf(path, sizeof path, "%s/calibration.csv", stopped);
    CHECK(!exists(path));
    CHECK(store_records(stopped) > 0);

    // 4. A solver failure inside a search is a recorded failed evaluation, never a crash.
    fixture f = {0};
    dct_problem_error err;
    CHECK(dct_problem_load("problems/sedan_dct6.yaml", &f.problem, &err) == DCT_OK);
    f.problem->solver.max_steps = 5; // CVODE gives up: "too much work"
    f.problem->solver.rtol = 1e-12;
    f.model = dct_model_create(f.problem, NULL, 0);
    dct_calib_objective obj = {
        f.problem, f.model, {.label = "early", .stage = "early", .life_km = NAN}, DCT_FIDELITY_FAST, 0.0};
    dct_search_problem sp;
    dct_calib_search_problem(&obj, "test", "early@fast", &sp);
    dct_search_def def;
    char msg[256];
    CHECK(dct_calib_search_def(f.problem, "grid:levels", DCT_FIDELITY_FAST, &def, msg, sizeof msg) == DCT_OK);
    dct_search_result res;
    CHECK(dct_search_run(&sp, &def, NULL, NULL, &res) == DCT_OK);
    CHECK(res.n_evals == 9);
    CHECK(res.n_failed == 9);
    CHECK(!res.feasible);
    CHECK(res.n_trials == 9 && res.trials[0].eval.status == DCT_ERR_SOLVER);
    CHECK(res.n_trials == 9 && res.trials[0].eval.cost == f.problem->calibration.failure_penalty);
    if (res.n_trials) CHECK_STR_CONTAINS(res.trials[0].eval.reason, "CVODE");
    dct_search_result_clear(&res);
    dct_model_destroy(f.model);
    dct_problem_free(f.problem);

    // 4b. A non-finite right-hand side (NaN/Inf in the state derivative) is a failed evaluation too.
    CHECK(dct_problem_load("problems/sedan_dct6.yaml", &f.problem, &err) == DCT_OK);
    f.problem->engine->torque_time_constant_s = 1e-320; // the torque lag's derivative overflows
    f.model = dct_model_create(f.problem, NULL, 0);
    dct_calib_objective nan_obj = {
        f.problem, f.model, {.label = "early", .stage = "early", .life_km = NAN}, DCT_FIDELITY_FAST, 0.0};
    dct_calib_search_problem(&nan_obj, "test", "early@fast", &sp);
    CHECK(dct_search_run(&sp, &def, NULL, NULL, &res) == DCT_OK);
    CHECK(res.n_evals == 9 && res.n_failed == 9 && !res.feasible);
    if (res.n_trials) CHECK(res.trials[0].eval.status == DCT_ERR_SOLVER);
    dct_search_result_clear(&res);
    dct_model_destroy(f.model);
    dct_problem_free(f.problem);

    // 4c. The cost's noise the noise-tied stop uses: the search fidelity's own (full fidelity's
    //     ERK run is noisier than fast's BDF, results/bench_calibrate.md "Cost noise"), unless
    //     the problem gives calibration.cost_noise_rel.
    CHECK(dct_problem_load("problems/sedan_dct6.yaml", &f.problem, &err) == DCT_OK);
    dct_search_def noise_def;
    CHECK(dct_calib_search_def(f.problem, NULL, DCT_FIDELITY_FAST, &noise_def, msg, sizeof msg) == DCT_OK);
    CHECK_NEAR(noise_def.cost_noise_rel, 2.3e-5, 0.0);
    CHECK(dct_calib_search_def(f.problem, NULL, DCT_FIDELITY_FULL, &noise_def, msg, sizeof msg) == DCT_OK);
    CHECK_NEAR(noise_def.cost_noise_rel, 1.6e-4, 0.0);
    f.problem->calibration.cost_noise_rel = 1e-3;
    CHECK(dct_calib_search_def(f.problem, NULL, DCT_FIDELITY_FULL, &noise_def, msg, sizeof msg) == DCT_OK);
    CHECK_NEAR(noise_def.cost_noise_rel, 1e-3, 0.0);
    dct_problem_free(f.problem);

    // 5. Where the shift dynamics are smooth, the surrogate's central-difference gradient at a
    //    fine step (1e-3 = 0.035 bar/s; Ipopt's default step is 0.03, chosen to see across the
    //    ripple) agrees with a Richardson estimate: this checks the evaluator (solver tolerances,
    //    event location, the stencil), not the plant. results/gradient_check.md has the rough
    //    final stage and the full plant.
    //    The full plant is not smooth at this scale, for two physical reasons (issue 11):
    //    - gear lash: vibro-impacts. After the off-going clutch opens, the odd path carries only
    //      its drag and rattles through its dead zone (gear1/fd1 flank forces of -3..+2 kN and
    //      -7..+5 kN at (8.37, 4.61)); at (21.9, 5.73) the lock-up jolt's shuffle reverses the
    //      loaded even path's flanks inside the dwell (fd2 down to -9.5 kN against +33 kN).
    //      Each impact's time and strength move with the rise rate, so the cost has curvature on
    //      the scale of a few hundredths of a bar/s: with lash the check gives 0.112 and 0.134
    //      at these points, 8e-5 and 5e-4 with every backlash_um set to 0.
    //    - coordinated mode: the micro-slip end state sticks and breaks away inside the 0.2 s
    //      dwell (docs/model.md §5.2; e.g. locked 0.918 s, slipping again 0.973 s at
    //      (8.37, 4.61)), and with lash the off-going clutch chatters while its load nears zero
    //      at the handover. Each stick or break-away is a hybrid event that appears or moves with
    //      x: 0.05-0.17 at these points even without lash, so the check stays in paper mode now
    //      that the band-and-dwell sync has landed (it was not the sync rule).
    //    So the check runs on the lash-free plant in the paper's mode, where no contact or
    //    clutch event sits inside the cost's windows after the release.
    CHECK(dct_problem_load("problems/sedan_dct6.yaml", &f.problem, &err) == DCT_OK);
    f.problem->shift->control = DCT_SHIFT_CONTROL_PAPER;
    for (unsigned i = 0; i < f.problem->mesh_count; ++i) f.problem->meshes[i].backlash_um = 0.0;
    f.model = dct_model_create(f.problem, NULL, 0);
    dct_calib_objective smooth = {
        f.problem, f.model, {.label = "early", .stage = "early", .life_km = NAN}, DCT_FIDELITY_FAST, 0.0};
    dct_calib_search_problem(&smooth, "test", "early@fast", &sp);
    // 12.37 bar/s (the earlier first point) is now a stationary point of the cost in the rise
    // rate: the shift time ends at the band entry (docs/metrics.md), whose slope in the rate
    // balances the std's there, so a relative gradient error means nothing; 8.37 has a slope.
    const double at[2][2] = {{8.37, 4.61}, {21.9, 5.73}};
    for (int k = 0; k < 2; ++k) {
        dct_gradient_check gc;
        CHECK(dct_search_gradient_check(&sp, NULL, at[k], 1e-3, &gc) == DCT_OK);
        printf("gradient check at (%.2f, %.2f): max relative error %.3g\n", at[k][0], at[k][1], gc.max_rel_error);
        CHECK(gc.max_rel_error < 0.05);
        CHECK(fabs(gc.central[0]) > 1e-3); // a real slope, not a flat region
    }
    dct_model_destroy(f.model);
    dct_problem_free(f.problem);

    char cmd[400];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    if (system(cmd) != 0) fprintf(stderr, "could not remove %s\n", dir);
    return check_report("test_calibrate");
}
