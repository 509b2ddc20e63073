// SPDX-License-Identifier: MIT
/// The evaluation store and the search commands' set-up under hostile use (issue 9, items
/// 2-5 and 14): point keys that could collide, resume after a partial run, more than 96
/// points, store write failures, usage errors next to a store, concurrent and killed runs.
/// Every run goes through the dctcal binary, as a user runs it.
#define _DEFAULT_SOURCE // flock
#include <dirent.h>
#include <fcntl.h>
#include <signal.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/time.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <sqlite3.h>

#include "check.h"
#include "cli_run.h"
#include "dctcal/evalstore.h"

static char tmp[256];

/* ---- fixtures ---- */

typedef struct problem_spec {
    const char *life_points;  ///< the calibration.life_points_km list, without brackets
    const char *middle_stage; ///< name of the second stage (default metaphase)
    unsigned stages;          ///< 0: the three stages of sedan_dct6; else that many identical stages
    const char *name;         ///< problem name (default sedan_dct6)
} problem_spec;

/// problems/sedan_dct6.yaml with a 4x3 grid at fast fidelity (seconds per run) and spec's
/// life points and stages.
static void write_problem(const char *path, const problem_spec *spec)
{
    FILE *in = fopen("problems/sedan_dct6.yaml", "r");
    FILE *out = fopen(path, "w");
    char line[1024];
    unsigned stage_line = 0;
    while (in && out && fgets(line, sizeof line, in)) {
        if (strncmp(line, "      - {name: ", 15) == 0 && strstr(line, "life_start_km")) {
            ++stage_line;
            if (spec->stages && stage_line == 1) {
                // Identical friction in every stage (the early stage's; alpha_s_per_m is derived
                // from k by the loader, an explicit old one is refused): every point shares one search, so a
                // hundred points cost one search.
                for (unsigned i = 0; i < spec->stages; ++i) {
                    fprintf(out,
                            "      - {name: s%02u, life_start_km: %u, life_end_km: %u, mu_s: 0.14, "
                            "k_per_mps: -0.001384, mu_k: 0.125}\n",
                            i, i * (300000u / spec->stages), (i + 1) * (300000u / spec->stages));
                }
            } else if (!spec->stages && stage_line == 2 && spec->middle_stage) {
                char *name = strstr(line, "metaphase,");
                fprintf(out, "%.*s%s%s", (int)(name - line), line, spec->middle_stage, name + strlen("metaphase"));
            } else if (!spec->stages) {
                fputs(line, out);
            }
        } else if (strncmp(line, "name: ", 6) == 0 && spec->name) {
            fprintf(out, "name: \"%s\"\n", spec->name);
        } else if (strncmp(line, "  life_points_km:", 17) == 0) {
            fprintf(out, "  life_points_km: [%s]\n", spec->life_points);
        } else if (strncmp(line, "  label_map:", 12) == 0 || strncmp(line, "  torque_levels:", 16) == 0 ||
                   strncmp(line, "    - {input_torque_Nm:", 23) == 0) {
            // the store's keys, not the torque axis, are under test: one level, default names
        } else if (strncmp(line, "  dense_grid:", 13) == 0) {
            fputs("  dense_grid: [4, 3]\n", out);
        } else if (strncmp(line, "  method:", 9) == 0) {
            fputs("  method: grid\n", out);
        } else if (strncmp(line, "  fidelity:", 11) == 0) {
            fputs("  fidelity: fast\n", out);
        } else if (strncmp(line, "  max_evaluations:", 18) == 0) {
            fputs("  max_evaluations: 12\n", out);
        } else {
            fputs(line, out);
        }
    }
    if (in) fclose(in);
    if (out) fclose(out);
}

/* ---- running dctcal ---- */

typedef struct run_result {
    int code;        ///< exit code, 128 + signal if killed
    double cpu_s;    ///< user + system CPU of the child
    char out[16384]; ///< stdout and stderr
} run_result;

/// CPU time of every child reaped so far.
static double children_cpu_s(void)
{
    struct rusage ru;
    memset(&ru, 0, sizeof ru);
    getrusage(RUSAGE_CHILDREN, &ru);
    return (double)ru.ru_utime.tv_sec + 1e-6 * (double)ru.ru_utime.tv_usec + (double)ru.ru_stime.tv_sec +
           1e-6 * (double)ru.ru_stime.tv_usec;
}

static void finish(pid_t pid, const char *log, run_result *r)
{
    double cpu_before = children_cpu_s();
    r->code = cli_wait(pid);
    r->cpu_s = children_cpu_s() - cpu_before; // only this child is reaped in between
    r->out[0] = '\0';
    FILE *f = fopen(log, "r");
    if (f) {
        size_t n = fread(r->out, 1, sizeof r->out - 1, f);
        r->out[n] = '\0';
        fclose(f);
    }
}

static run_result *run_limited(const char *const *args, size_t fsize_limit)
{
    static run_result r;
    char log[300];
    snprintf(log, sizeof log, "%s/log.txt", tmp);
    finish(cli_spawn(args, NULL, log, fsize_limit), log, &r);
    return &r;
}

static run_result *run(const char *const *args)
{
    return run_limited(args, 0);
}

/* ---- files ---- */

static bool same_file(const char *a, const char *b)
{
    size_t na = 0, nb = 0;
    char *fa = cli_read_text(a, &na), *fb = cli_read_text(b, &nb);
    bool same = fa && fb && na == nb && memcmp(fa, fb, na) == 0;
    if (!same) fprintf(stderr, "%s and %s differ\n", a, b);
    free(fa);
    free(fb);
    return same;
}

static bool same_tables(const char *d1, const char *d2)
{
    static const char *files[] = {"calibration.csv", "calibration.json", "calibration.dcm", "calibration.cdfx"};
    bool all = true;
    for (int i = 0; i < 4; ++i) {
        char a[600], b[600];
        snprintf(a, sizeof a, "%s/%s", d1, files[i]);
        snprintf(b, sizeof b, "%s/%s", d2, files[i]);
        all = same_file(a, b) && all;
    }
    return all;
}

/// Lines of path starting with prefix.
static int count_lines(const char *path, const char *prefix)
{
    FILE *f = fopen(path, "r");
    char line[4096];
    int n = 0;
    while (f && fgets(line, sizeof line, f)) n += strncmp(line, prefix, strlen(prefix)) == 0;
    if (f) fclose(f);
    return n;
}

static size_t store_records(const char *path)
{
    dct_evalstore_def def = dct_evalstore_def_default();
    def.read_only = true;
    dct_evalstore *s = NULL;
    char msg[256];
    size_t n = 0;
    if (dct_evalstore_open(path, &def, &s, msg, sizeof msg) == DCT_OK) dct_evalstore_count(s, NULL, NULL, &n);
    dct_evalstore_close(s);
    return n;
}

/// Waits (at most 20 s) until the store at path holds at least n records.
static bool wait_for_records(const char *path, size_t n)
{
    for (int i = 0; i < 2000; ++i) {
        if (cli_exists(path) && store_records(path) >= n) return true;
        struct timespec d = {0, 10000000L};
        nanosleep(&d, NULL);
    }
    return false;
}

/// One value of a JSON file, as the text after `"key": ` up to the end of its line.
static bool json_value(const char *path, const char *key, char *out, size_t size)
{
    size_t n = 0;
    char *text = cli_read_text(path, &n);
    char needle[128];
    snprintf(needle, sizeof needle, "\"%s\": ", key);
    const char *at = text ? strstr(text, needle) : NULL;
    if (at) {
        at += strlen(needle);
        snprintf(out, size, "%.*s", (int)strcspn(at, "\n"), at);
    }
    free(text);
    return at != NULL;
}

/// The names in dir, sorted, joined by '/', in out.
static void list_dir(const char *dir, char *out, size_t size)
{
    struct dirent **names = NULL;
    int n = scandir(dir, &names, NULL, alphasort);
    out[0] = '\0';
    for (int i = 0; i < n; ++i) {
        size_t used = strlen(out);
        snprintf(out + used, size - used, "%s/", names[i]->d_name);
        free(names[i]);
    }
    free(names);
}

/* ---- shared fixtures ---- */

static char colliding[512]; // life points 75000, 75000.2, 75000.4: one label each before the fix
static char ref_dir[300];   // its uninterrupted calibration
static double ref_cpu_s;

static void make_reference(void)
{
    problem_spec spec = {.life_points = "0, 75000, 75000.2, 75000.4, 150000, 225000, 300000"};
    snprintf(colliding, sizeof colliding, "%s/colliding.yaml", tmp);
    write_problem(colliding, &spec);
    snprintf(ref_dir, sizeof ref_dir, "%s/ref", tmp);
    const char *args[] = {"calibrate", colliding, "--out", ref_dir, "--threads", "2", "--no-verify", "--quiet", NULL};
    run_result *r = run(args);
    CHECK(r->code == 0);
    ref_cpu_s = r->cpu_s;
    char csv[400];
    snprintf(csv, sizeof csv, "%s/calibration.csv", ref_dir);
    CHECK(count_lines(csv, "life,") == 7);
}

/* ---- 2. colliding keys ---- */

/// Life points 75000, 75000.2 and 75000.4 once shared the store key "life_75000km": a
/// --resume read one point's evaluations as another's.
static void close_life_points_should_keep_their_own_results_on_resume(void)
{
    // Resume over the complete store: every evaluation comes from the store.
    char dir[300];
    snprintf(dir, sizeof dir, "%s/resumed", tmp);
    const char *fresh[] = {"calibrate", colliding, "--out", dir, "--threads", "2", "--no-verify", "--quiet", NULL};
    CHECK(run(fresh)->code == 0);
    const char *resume[] = {"calibrate", colliding,     "--out",   dir,        "--threads",
                            "2",         "--no-verify", "--quiet", "--resume", NULL};
    CHECK(run(resume)->code == 0);
    CHECK(same_tables(ref_dir, dir));

    // Resume after a partial run killed with SIGKILL: the same tables, and the kill left
    // no lock that blocks the resume.
    char killed[300], store[400], log[400];
    snprintf(killed, sizeof killed, "%s/killed", tmp);
    snprintf(store, sizeof store, "%s/evaluations.sqlite", killed);
    snprintf(log, sizeof log, "%s/killed.log", tmp);
    const char *partial[] = {"calibrate", colliding, "--out", killed, "--threads", "2", "--no-verify", "--quiet", NULL};
    pid_t pid = cli_spawn(partial, NULL, log, 0);
    CHECK(wait_for_records(store, 20));
    kill(pid, SIGKILL);
    run_result r;
    finish(pid, log, &r);
    CHECK(r.code == 128 + SIGKILL);
    const char *again[] = {"calibrate", colliding,     "--out",   killed,     "--threads",
                           "2",         "--no-verify", "--quiet", "--resume", NULL};
    run_result *res = run(again);
    CHECK(res->code == 0);
    CHECK(same_tables(ref_dir, killed));
}

/// A stage named like a life point ("life_75000km") and --life-km 75000 once shared a key.
static void stage_named_like_a_life_point_should_have_its_own_key(void)
{
    char problem[400], shared[300], alone[300], json[400];
    problem_spec spec = {.life_points = "0, 50000, 100000, 150000, 200000, 250000, 300000",
                         .middle_stage = "life_75000km"};
    snprintf(problem, sizeof problem, "%s/stage_like_life.yaml", tmp);
    write_problem(problem, &spec);
    snprintf(shared, sizeof shared, "%s/opt_shared", tmp);
    snprintf(alone, sizeof alone, "%s/opt_alone", tmp);
    const char *life[] = {"optimize", problem, "--life-km", "75000", "--out", shared, "--no-verify", "--quiet", NULL};
    CHECK(run(life)->code == 0);
    const char *stage_resumed[] = {"optimize", problem,       "--stage", "life_75000km", "--out",
                                   shared,     "--no-verify", "--quiet", "--resume",     NULL};
    CHECK(run(stage_resumed)->code == 0);
    const char *stage_fresh[] = {"optimize",    problem,   "--stage", "life_75000km", "--out", alone,
                                 "--no-verify", "--quiet", NULL};
    CHECK(run(stage_fresh)->code == 0);
    const char *keys[] = {"rise_rate_bar_per_s", "max_pressure_bar", "cost", "hub_speed_std_rpm", "friction_loss_J"};
    for (int i = 0; i < 5; ++i) {
        char a[128] = "", b[128] = "?";
        snprintf(json, sizeof json, "%s/result.json", shared);
        CHECK(json_value(json, keys[i], a, sizeof a));
        snprintf(json, sizeof json, "%s/result.json", alone);
        CHECK(json_value(json, keys[i], b, sizeof b));
        if (strcmp(a, b) != 0) fprintf(stderr, "%s: resumed %s, fresh %s\n", keys[i], a, b);
        CHECK(strcmp(a, b) == 0);
    }
}

/// Names that would be ambiguous in the tables or the store are refused at load (exit 3)
/// before any file is made: a stage named like a life point's label, the name of the life
/// curves, life points the tables print alike, a stage name that cannot be part of a table
/// name, a problem name with the store key's separator.
static void ambiguous_names_should_be_refused_at_load(void)
{
    struct {
        problem_spec spec;
        const char *key, *value;
    } cases[] = {
        {{.life_points = "0, 75000, 150000, 200000, 250000, 275000, 300000", .middle_stage = "life_75000km"},
         "frictions[0].stages[1].name",
         "life_75000km"},
        {{.life_points = "0, 75000, 150000, 200000, 250000, 275000, 300000", .middle_stage = "Life"},
         "frictions[0].stages[1].name",
         "Life"},
        {{.life_points = "0, 75000.00000001, 75000.00000002, 150000, 200000, 250000, 300000"},
         "calibration.life_points_km[2]",
         "75000.00000002"},
        {{.life_points = "0, 75000, 150000, 200000, 250000, 275000, 300000", .middle_stage = "mid-life"},
         "frictions[0].stages[1].name",
         "mid-life"},
        {{.life_points = "0, 75000, 150000, 200000, 250000, 275000, 300000", .name = "sedan|dct6"},
         "key 'name'",
         "sedan|dct6"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
        char problem[400], out[300];
        snprintf(problem, sizeof problem, "%s/ambiguous%zu.yaml", tmp, i);
        snprintf(out, sizeof out, "%s/ambiguous%zu", tmp, i);
        write_problem(problem, &cases[i].spec);
        const char *commands[] = {"calibrate", "optimize"};
        for (int c = 0; c < 2; ++c) {
            const char *args[] = {commands[c], problem, "--out", out, "--quiet", NULL};
            run_result *r = run(args);
            CHECK(r->code == 3);
            CHECK_STR_CONTAINS(r->out, problem);
            CHECK_STR_CONTAINS(r->out, cases[i].key);
            CHECK_STR_CONTAINS(r->out, cases[i].value);
            CHECK(!cli_exists(out));
        }
    }
}

/* ---- 3. more than 96 points ---- */

static void every_declared_point_should_be_calibrated(void)
{
    // 40 stages + 64 life points = 104 points (the loader allows 64 of each).
    char problem[400], out[300], csv[400], life[1024] = "";
    for (int k = 0; k < 63; ++k) {
        size_t used = strlen(life);
        snprintf(life + used, sizeof life - used, "%d, ", k * 4800);
    }
    strcat(life, "300000");
    problem_spec spec = {.life_points = life, .stages = 40};
    snprintf(problem, sizeof problem, "%s/many_points.yaml", tmp);
    write_problem(problem, &spec);
    snprintf(out, sizeof out, "%s/many", tmp);
    const char *args[] = {"calibrate", problem, "--out", out, "--no-verify", "--quiet", NULL};
    CHECK(run(args)->code == 0);
    snprintf(csv, sizeof csv, "%s/calibration.csv", out);
    CHECK(count_lines(csv, "stage,") == 40);
    CHECK(count_lines(csv, "life,") == 64);

    // compare once kept the first 32 stages of a --stages list without a word.
    char stages[512] = "";
    for (int i = 0; i < 33; ++i) {
        size_t used = strlen(stages);
        snprintf(stages + used, sizeof stages - used, "%ss%02d", i ? "," : "", i);
    }
    snprintf(out, sizeof out, "%s/many_compare", tmp);
    const char *cmp[] = {"compare", problem, "--out", out, "--stages", stages, "--set", "max_evals=4", "--quiet", NULL};
    CHECK(run(cmp)->code == 0);
    snprintf(csv, sizeof csv, "%s/compare.csv", out);
    CHECK(count_lines(csv, "s32,grid,") == 1);
    CHECK(count_lines(csv, "s") == 1 + 33 * 6); // the header and 6 methods per stage
}

/* ---- 4. store write failures ---- */

static void store_write_failure_should_stop_the_run(void)
{
    // 64 KiB per file: the store opens, then fails after a few records.
    char out[300], csv[400];
    snprintf(out, sizeof out, "%s/full_disk", tmp);
    const char *args[] = {"calibrate", colliding, "--out", out, "--threads", "2", "--no-verify", NULL};
    run_result *r = run_limited(args, 64 * 1024);
    CHECK(r->code == 1);
    CHECK_STR_CONTAINS(r->out, "cannot write the evaluation store");
    CHECK_STR_CONTAINS(r->out, out);
    snprintf(csv, sizeof csv, "%s/calibration.csv", out);
    CHECK(!cli_exists(csv));
    // Stopped at the first failure, not after the whole search (CPU, not wall time: the
    // ratio holds on a loaded machine).
    printf("full run %.2f s CPU, run on a full store %.2f s CPU\n", ref_cpu_s, r->cpu_s);
    CHECK(r->cpu_s < 0.5 * ref_cpu_s);

    // An output folder that takes no file stops the run before the search (even root
    // cannot create a file in /proc).
    struct stat st;
    if (stat("/proc/self", &st) == 0) {
        char store[400];
        snprintf(store, sizeof store, "%s/elsewhere.sqlite", tmp);
        const char *ro[] = {"calibrate", colliding,     "--out",   "/proc/self", "--store",
                            store,       "--no-verify", "--quiet", NULL};
        r = run(ro);
        CHECK(r->code == 1);
        CHECK_STR_CONTAINS(r->out, "/proc/self");
        CHECK(!cli_exists(store));
    }
}

/* ---- 5. usage errors touch nothing ---- */

static void usage_errors_should_touch_no_file(void)
{
    char store[400], before_names[2048], after_names[2048];
    // An existing output folder with a store of an earlier run.
    char dir[300], none[300];
    snprintf(dir, sizeof dir, "%s/usage", tmp);
    snprintf(none, sizeof none, "%s/usage_none", tmp);
    snprintf(store, sizeof store, "%s/evaluations.sqlite", dir);
    const char *good[] = {"optimize", colliding, "--stage", "early", "--out", dir, "--no-verify", "--quiet", NULL};
    CHECK(run(good)->code == 0);
    size_t n_before = 0;
    char *before = cli_read_text(store, &n_before);
    CHECK(before != NULL && n_before > 0);
    list_dir(dir, before_names, sizeof before_names);
    const char *cases[][8] = {
        {"optimize", "--stage", "erly"},
        {"optimize", "--life-km", "-5"},
        {"optimize", "--life-km", "1000", "--stage", "early"},
        {"optimize", "--stage", "erly", "--resume"},
        {"sweep", "--stage", "erly"},
        {"sweep", "--grid", "1x1"},
        {"sweep", "--grid", "4"},
        {"compare", "--stages", "erly"},
        {"compare", "--stages", "early,erly"},
        {"calibrate", "--fidelity", "medium"},
        {"calibrate", "--threads", "0"},
        {"calibrate", "--method", "nope"},
        {"calibrate", "--set", "nope=1"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
        for (int existing = 0; existing < 2; ++existing) {
            const char *args[16] = {cases[i][0], colliding, "--out", existing ? dir : none, "--quiet"};
            int n = 5;
            for (int k = 1; k < 8 && cases[i][k]; ++k) args[n++] = cases[i][k];
            args[n] = NULL;
            run_result *r = run(args);
            if (r->code != 2)
                fprintf(stderr, "case %zu (%s %s): exit %d: %s\n", i, cases[i][0], cases[i][1], r->code, r->out);
            CHECK(r->code == 2);
            CHECK(!cli_exists(none));
            size_t n_after = 0;
            char *after = cli_read_text(store, &n_after);
            CHECK(after && n_after == n_before && memcmp(after, before, n_before) == 0);
            free(after);
            list_dir(dir, after_names, sizeof after_names);
            CHECK(strcmp(before_names, after_names) == 0);
        }
    }
    free(before);
}

/* ---- 14. concurrent runs ---- */

static void concurrent_run_should_be_refused(void)
{
    char dir[300], other[300], store[400], log[400];
    snprintf(dir, sizeof dir, "%s/first", tmp);
    snprintf(other, sizeof other, "%s/second", tmp);
    snprintf(store, sizeof store, "%s/evaluations.sqlite", dir);
    snprintf(log, sizeof log, "%s/first.log", tmp);
    const char *first[] = {"calibrate", colliding, "--out", dir, "--threads", "1", "--no-verify", "--quiet", NULL};
    pid_t pid = cli_spawn(first, NULL, log, 0);
    CHECK(wait_for_records(store, 1));
    struct stat st_before, st_after;
    CHECK(stat(store, &st_before) == 0);
    size_t records_before = store_records(store);
    // The same output folder; another folder with the first run's store.
    const char *same_out[] = {"calibrate", colliding, "--out", dir, "--threads", "1", "--no-verify", "--quiet", NULL};
    const char *same_store[] = {"calibrate", colliding, "--out",       other,     "--store", store,
                                "--threads", "1",       "--no-verify", "--quiet", NULL};
    const char *resumed[] = {"calibrate", colliding, "--out", dir, "--resume", "--no-verify", "--quiet", NULL};
    const char *const *seconds[] = {same_out, same_store, resumed};
    for (int i = 0; i < 3; ++i) {
        run_result *r = run(seconds[i]);
        CHECK(r->code == 1);
        CHECK_STR_CONTAINS(r->out, "in use by another dctcal run");
    }
    CHECK(kill(pid, 0) == 0); // the first run goes on
    CHECK(stat(store, &st_after) == 0 && st_after.st_ino == st_before.st_ino);
    CHECK(store_records(store) >= records_before);
    run_result r;
    finish(pid, log, &r);
    CHECK(r.code == 0);
    CHECK(same_tables(ref_dir, dir));
    // Once it is finished the folder is free again.
    const char *later[] = {"calibrate", colliding, "--out", dir, "--resume", "--no-verify", "--quiet", NULL};
    CHECK(run(later)->code == 0);
}

/// A fresh run empties DIR/evaluations.sqlite: not while another program has it open in SQLite
/// (it was emptied, then the open failed on that program's lock, and every evaluation was lost).
static void a_store_open_elsewhere_should_not_be_emptied(void)
{
    char dir[300], store[400];
    snprintf(dir, sizeof dir, "%s/held", tmp);
    snprintf(store, sizeof store, "%s/evaluations.sqlite", dir);
    const char *fresh[] = {"optimize", colliding,     "--out",       dir,       "--fidelity", "fast",
                           "--set",    "max_evals=3", "--no-verify", "--quiet", NULL};
    CHECK(run(fresh)->code == 0);
    size_t before = store_records(store);
    CHECK(before >= 3);
    sqlite3 *other = NULL; // this test process is the other program
    CHECK(sqlite3_open(store, &other) == SQLITE_OK);
    CHECK(sqlite3_exec(other, "BEGIN; SELECT count(*) FROM evals;", NULL, NULL, NULL) == SQLITE_OK);
    run_result *r = run(fresh);
    CHECK(r->code == 1);
    CHECK_STR_CONTAINS(r->out, "is open in another program");
    sqlite3_exec(other, "COMMIT", NULL, NULL, NULL);
    sqlite3_close(other);
    CHECK(store_records(store) == before);
    CHECK(run(fresh)->code == 0); // closed: the fresh run empties and refills it
}

/* ---- review of issue 9: links in the folder, nothing left by a failed set-up ---- */

static void write_text_file(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    if (f) {
        fputs(text, f);
        fclose(f);
    }
}

static bool text_is(const char *path, const char *text)
{
    size_t n = 0;
    char *s = cli_read_text(path, &n);
    bool same = s && n == strlen(text) && memcmp(s, text, n) == 0;
    free(s);
    return same;
}

/// A symbolic link planted in the output folder under the store's, its -wal's or the write
/// check's name never makes dctcal write through it: refused (exit 1, the path named) or
/// replaced, and the link's target stays as it was.
static void links_in_the_out_folder_should_never_be_written_through(void)
{
    char dir[300], precious[300], link[400];
    snprintf(dir, sizeof dir, "%s/symo", tmp);
    snprintf(precious, sizeof precious, "%s/precious.txt", tmp);
    mkdir(dir, 0755);
    write_text_file(precious, "precious\n");
    const char *names[] = {"evaluations.sqlite", "evaluations.sqlite-wal", "evaluations.sqlite-shm",
                           ".dctcal-write-check"};
    for (int i = 0; i < 4; ++i) {
        for (int resume = 0; resume < 2; ++resume) {
            snprintf(link, sizeof link, "%s/%s", dir, names[i]);
            unlink(link);
            CHECK(symlink("../precious.txt", link) == 0);
            const char *args[] = {
                "sweep", "problems/sedan_dct6.yaml", "--grid", "2x2", "--fidelity", "fast", "--quiet", "--out",
                dir,     resume ? "--resume" : NULL, NULL};
            run_result *r = run(args);
            CHECK(text_is(precious, "precious\n"));
            if (i == 0 || (i < 3 && resume)) {
                CHECK(r->code == 1);
                CHECK_STR_CONTAINS(r->out, names[i]);
                CHECK_STR_CONTAINS(r->out, "symbolic link");
            } else {
                CHECK(r->code == 0); // a fresh run removes the stale -wal / -shm (the link, not its target)
            }
            char cmd[700];
            snprintf(cmd, sizeof cmd, "rm -rf '%s' && mkdir '%s'", dir, dir);
            CHECK(system(cmd) == 0);
        }
    }
    // --store naming a link is refused too.
    snprintf(link, sizeof link, "%s/store-link.sqlite", tmp);
    CHECK(symlink("precious.txt", link) == 0);
    const char *named[] = {"sweep",      "problems/sedan_dct6.yaml",
                           "--grid",     "2x2",
                           "--fidelity", "fast",
                           "--quiet",    "--out",
                           dir,          "--store",
                           link,         NULL};
    run_result *r = run(named);
    CHECK(r->code == 1);
    CHECK_STR_CONTAINS(r->out, "symbolic link");
    CHECK(text_is(precious, "precious\n"));
    unlink(link);
}

/// A search command refused or failing before its batch leaves no new folder and no new
/// store; a folder or store that existed before stays.
static void failed_set_up_should_leave_nothing_new(void)
{
    char nd[300], out[400], busy[300];
    snprintf(nd, sizeof nd, "%s/nd", tmp);
    snprintf(out, sizeof out, "%s/a/b", nd);
    const char *full[] = {"sweep",      "problems/sedan_dct6.yaml",
                          "--grid",     "3x3",
                          "--fidelity", "fast",
                          "--quiet",    "--out",
                          out,          "--store",
                          "/dev/full",  NULL};
    CHECK(run(full)->code == 1);
    CHECK(!cli_exists(nd));
    // A store in use by another run (this test holds its lock).
    snprintf(busy, sizeof busy, "%s/busy.sqlite", tmp);
    int fd = open(busy, O_RDWR | O_CREAT, 0644);
    CHECK(fd >= 0 && flock(fd, LOCK_EX) == 0);
    const char *locked[] = {"sweep",      "problems/sedan_dct6.yaml",
                            "--grid",     "3x3",
                            "--fidelity", "fast",
                            "--quiet",    "--out",
                            out,          "--store",
                            busy,         NULL};
    run_result *r = run(locked);
    CHECK(r->code == 1);
    CHECK_STR_CONTAINS(r->out, "in use");
    CHECK(!cli_exists(nd));
    // The same into an existing folder whose default store is busy: both stay.
    char existing[300], store[400];
    snprintf(existing, sizeof existing, "%s/existing", tmp);
    mkdir(existing, 0755);
    snprintf(store, sizeof store, "%s/evaluations.sqlite", existing);
    int fd2 = open(store, O_RDWR | O_CREAT, 0644);
    CHECK(fd2 >= 0 && flock(fd2, LOCK_EX) == 0);
    const char *locked2[] = {
        "sweep", "problems/sedan_dct6.yaml", "--grid", "3x3", "--fidelity", "fast", "--quiet", "--out", existing, NULL};
    CHECK(run(locked2)->code == 1);
    CHECK(cli_exists(existing) && cli_exists(store));
    close(fd);
    close(fd2);
    unlink(busy);
    // A store this run creates and then refuses (a planted -wal link): the new store goes,
    // the folder and the link stay.
    unlink(store);
    char wal[500];
    snprintf(wal, sizeof wal, "%s-wal", store);
    CHECK(symlink("nowhere", wal) == 0);
    const char *resumed[] = {"sweep",      "problems/sedan_dct6.yaml",
                             "--grid",     "3x3",
                             "--fidelity", "fast",
                             "--quiet",    "--out",
                             existing,     "--resume",
                             NULL};
    CHECK(run(resumed)->code == 1);
    struct stat st;
    CHECK(!cli_exists(store) && lstat(wal, &st) == 0 && cli_exists(existing));
    // A store path SQLite cannot take (over 512 characters): exit 2 before any folder is made.
    char deep[700];
    snprintf(deep, sizeof deep, "%s/", nd);
    for (size_t n = strlen(deep); n < 600; ++n) deep[n] = (n % 100 == 99) ? '/' : 'x';
    deep[600] = '\0';
    const char *too_long[] = {
        "sweep", "problems/sedan_dct6.yaml", "--grid", "3x3", "--fidelity", "fast", "--quiet", "--out", deep, NULL};
    r = run(too_long);
    CHECK(r->code == 2);
    CHECK_STR_CONTAINS(r->out, "512");
    CHECK(!cli_exists(nd));
}

int main(void)
{
    if (!cli_temp_dir(tmp, sizeof tmp, "hostile_store")) return 2;
    // The tables carry their creation time: fixed, so that two runs write identical files.
    setenv("SOURCE_DATE_EPOCH", "1797500000", 1);
    make_reference();
    close_life_points_should_keep_their_own_results_on_resume();
    stage_named_like_a_life_point_should_have_its_own_key();
    ambiguous_names_should_be_refused_at_load();
    every_declared_point_should_be_calibrated();
    store_write_failure_should_stop_the_run();
    usage_errors_should_touch_no_file();
    concurrent_run_should_be_refused();
    a_store_open_elsewhere_should_not_be_emptied();
    links_in_the_out_folder_should_never_be_written_through();
    failed_set_up_should_leave_nothing_new();
    if (check_failures == 0) cli_remove_tree(tmp); // kept for a look when a check failed
    return check_report("test_hostile_store");
}
