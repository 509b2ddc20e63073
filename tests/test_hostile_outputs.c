// SPDX-License-Identifier: MIT
/// Hostile names and interrupted runs, end to end through the dctcal binary:
/// - text from the problem file or the command line never runs as gnuplot code (problem,
///   body, clutch and stage names, the --out path), for every command that plots;
/// - a run's outputs appear together or not at all: SIGINT/SIGTERM at several moments leave
///   no result files (or the complete previous set), no temporaries, no gnuplot process;
///   a SIGKILL (also during the commit) is repaired by the next run into the same folder;
/// - every output file is an ordinary 0644 file (under umask 022).
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdbool.h>
#include <stdlib.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <jansson.h>

#include "check.h"
#include "cli_run.h"
#include "dctcal/fsutil.h"
#include "dctcal/outputs.h"
#include "dctcal/plot.h"

static char root[256];    ///< every run works in here (its current folder)
static char logpath[300]; ///< stdout + stderr of the last run, outside root

/* ---- helpers ---- */

static void path_in(char *out, size_t size, const char *name)
{
    snprintf(out, size, "%s/%s", root, name);
}

static void write_text(const char *path, const char *text)
{
    FILE *f = fopen(path, "wb");
    if (f) {
        fputs(text, f);
        fclose(f);
    }
}

/// Copies problems/sedan_dct6.yaml to root/name with every pairs[2i] replaced by pairs[2i+1].
static void write_variant(const char *name, const char *const *pairs, size_t n_pairs)
{
    char *s = cli_read_text("problems/sedan_dct6.yaml", NULL);
    if (!s) {
        CHECK(!"problems/sedan_dct6.yaml readable");
        return;
    }
    for (size_t i = 0; i < n_pairs; ++i) {
        const char *from = pairs[2 * i], *to = pairs[2 * i + 1];
        size_t lf = strlen(from), lt = strlen(to), count = 0;
        for (const char *p = strstr(s, from); p; p = strstr(p + lf, from)) ++count;
        char *r = malloc(strlen(s) + count * lt + 1), *w = r;
        for (const char *p = s;;) {
            const char *hit = strstr(p, from);
            if (!hit) {
                strcpy(w, p);
                break;
            }
            memcpy(w, p, (size_t)(hit - p));
            w += hit - p;
            memcpy(w, to, lt);
            w += lt;
            p = hit + lf;
        }
        free(s);
        s = r;
    }
    char path[512];
    path_in(path, sizeof path, name);
    write_text(path, s);
    free(s);
}

/// Starts dctcal with argv (no shell) in root, its output into logpath.
static pid_t start(const char *const *args)
{
    return cli_spawn(args, root, logpath, 0);
}

static int run(const char *const *args)
{
    int rc = cli_wait(start(args));
    if (rc != 0) {
        char *log = cli_read_text(logpath, NULL);
        fprintf(stderr, "(dctcal exit %d: %s)\n", rc, log ? log : "");
        free(log);
    }
    return rc;
}

static void sleep_ms(long ms)
{
    struct timespec ts = {ms / 1000, (ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

/// Counts entries under dir (recursively) whose name contains `part` (starts with it if
/// `prefix`).
static int count_matching(const char *dir, const char *part, bool prefix)
{
    DIR *d = opendir(dir);
    if (!d) return 0;
    int n = 0;
    for (struct dirent *e = readdir(d); e; e = readdir(d)) {
        if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0) continue;
        if (prefix ? strncmp(e->d_name, part, strlen(part)) == 0 : strstr(e->d_name, part) != NULL) ++n;
        char sub[4096];
        snprintf(sub, sizeof sub, "%s/%s", dir, e->d_name);
        struct stat st;
        if (lstat(sub, &st) == 0 && S_ISDIR(st.st_mode)) n += count_matching(sub, part, prefix);
    }
    closedir(d);
    return n;
}

/// Entries under dir whose name contains `part`, not counting inside staging folders.
static int count_outside_staging(const char *dir, const char *part)
{
    DIR *d = opendir(dir);
    if (!d) return 0;
    int n = 0;
    for (struct dirent *e = readdir(d); e; e = readdir(d)) {
        if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0 || strstr(e->d_name, "dctcal-staging"))
            continue;
        if (strstr(e->d_name, part)) ++n;
        char sub[4096];
        snprintf(sub, sizeof sub, "%s/%s", dir, e->d_name);
        struct stat st;
        if (lstat(sub, &st) == 0 && S_ISDIR(st.st_mode)) n += count_outside_staging(sub, part);
    }
    closedir(d);
    return n;
}

static int count_named(const char *dir, const char *part)
{
    return count_matching(dir, part, false);
}

/// Nothing that looks like a temporary or a staging folder anywhere under root.
static bool no_leftovers(void)
{
    return count_named(root, ".tmp") == 0 && count_named(root, "dctcal-staging") == 0 &&
           count_named(root, "dctcal-plot") == 0;
}

/// No PWN* file: the payloads' commands never ran (folder names hold "touch PWN..." only
/// inside longer names).
static bool injected_nothing(void)
{
    return count_matching(root, "PWN", true) == 0;
}

static bool is_png_0644(const char *dir, const char *name)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    struct stat st;
    if (stat(path, &st) != 0 || (st.st_mode & 0777) != 0644) return false;
    FILE *f = fopen(path, "rb");
    unsigned char sig[4] = {0};
    if (!f) return false;
    size_t got = fread(sig, 1, 4, f);
    fclose(f);
    return got == 4 && sig[1] == 'P' && sig[2] == 'N' && sig[3] == 'G';
}

static bool present(const char *dir, const char *name)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    struct stat st;
    return stat(path, &st) == 0;
}

/// Every regular file directly in dir has mode 0644.
static bool all_0644(const char *dir)
{
    DIR *d = opendir(dir);
    if (!d) return false;
    bool ok = true;
    for (struct dirent *e = readdir(d); e; e = readdir(d)) {
        char path[4096];
        snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
        struct stat st;
        if (lstat(path, &st) == 0 && S_ISREG(st.st_mode) && (st.st_mode & 0777) != 0644) {
            fprintf(stderr, "mode %o: %s\n", (unsigned)(st.st_mode & 0777), path);
            ok = false;
        }
    }
    closedir(d);
    return ok;
}

/// The pid of a process named `comm` whose parent is `parent`, 0 if none.
static pid_t child_named(pid_t parent, const char *comm)
{
    DIR *d = opendir("/proc");
    pid_t found = 0;
    for (struct dirent *e = d ? readdir(d) : NULL; e && !found; e = readdir(d)) {
        char path[300], buf[512];
        snprintf(path, sizeof path, "/proc/%s/stat", e->d_name);
        FILE *f = fopen(path, "r");
        if (!f) continue;
        size_t n = fread(buf, 1, sizeof buf - 1, f);
        fclose(f);
        buf[n] = '\0';
        char *open_paren = strchr(buf, '('), *close_paren = strrchr(buf, ')');
        if (!open_paren || !close_paren) continue;
        int ppid = 0;
        char state;
        if (sscanf(close_paren + 1, " %c %d", &state, &ppid) == 2 && ppid == parent &&
            (size_t)(close_paren - open_paren - 1) == strlen(comm) &&
            strncmp(open_paren + 1, comm, strlen(comm)) == 0) {
            found = (pid_t)atoi(e->d_name);
        }
    }
    if (d) closedir(d);
    return found;
}

/// Processes (other than this test) whose current folder is under root: a gnuplot left
/// behind runs in a staging folder there.
static int processes_under_root(void)
{
    DIR *d = opendir("/proc");
    int n = 0;
    for (struct dirent *e = d ? readdir(d) : NULL; e; e = readdir(d)) {
        if (e->d_name[0] < '0' || e->d_name[0] > '9' || atoi(e->d_name) == getpid()) continue;
        char path[300], target[4096];
        snprintf(path, sizeof path, "/proc/%s/cwd", e->d_name);
        ssize_t len = readlink(path, target, sizeof target - 1);
        if (len <= 0) continue;
        target[len] = '\0';
        if (strncmp(target, root, strlen(root)) == 0) ++n;
    }
    if (d) closedir(d);
    return n;
}

/// Waits (up to limit_s) until `ready` holds for the running pid; false if it exited first
/// (then it is a zombie: kill() cannot reach another process).
static bool wait_until_for(pid_t pid, bool (*ready)(pid_t pid, const void *arg), const void *arg, int limit_s)
{
    for (int i = 0; i < 500 * limit_s; ++i) {
        if (ready(pid, arg)) return true;
        // Exited before the moment? Not reaped here, so that kill() and cli_wait() stay safe.
        siginfo_t info;
        memset(&info, 0, sizeof info);
        if (waitid(P_PID, (id_t)pid, &info, WEXITED | WNOHANG | WNOWAIT) == 0 && info.si_pid == pid) {
            return false;
        }
        sleep_ms(2);
    }
    return false;
}

static bool wait_until(pid_t pid, bool (*ready)(pid_t pid, const void *arg), const void *arg)
{
    return wait_until_for(pid, ready, arg, 20);
}

static bool has_gnuplot(pid_t pid, const void *arg)
{
    (void)arg;
    return child_named(pid, "gnuplot") != 0;
}

static bool has_staging(pid_t pid, const void *arg)
{
    (void)pid;
    (void)arg;
    return count_named(root, "dctcal-staging") > 0;
}

static bool after_ms(pid_t pid, const void *arg)
{
    static struct timespec t0;
    static pid_t started = 0;
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    if (started != pid) {
        started = pid;
        t0 = now;
    }
    double ms = (double)(now.tv_sec - t0.tv_sec) * 1e3 + (double)(now.tv_nsec - t0.tv_nsec) / 1e6;
    return ms >= (double)*(const long *)arg;
}

static bool has_store(pid_t pid, const void *arg)
{
    (void)pid;
    return present((const char *)arg, "evaluations.sqlite") && count_named(root, "dctcal-staging") > 0;
}

/* ---- hostile names ---- */

// Quote, double quote, backslash, semicolon, dollar, pipe, backquote and @: gnuplot's quoting,
// command separator, backquote substitution and macro expansion, each with a command that
// would leave a PWN* file behind.
// (YAML double-quoted: \" is a quote, \\ a backslash.)
#define NAME_PAYLOAD         "x'; system('touch PWN1'); print '\\\" \\\\ ;$|`touch PWN2`@x"
#define NAME_PAYLOAD_NO_PIPE "x'; system('touch PWN3'); print '\\\" \\\\ ;$`touch PWN4`@x"
#define OUT_PAYLOAD          "o'; system('touch PWN5'); print '\" \\ ;$|`touch PWN6`@x\nz"

/// A problem name that holds gnuplot's special characters is refused at load (exit 3, key
/// 'name' named) by every command that plots, before any folder is made; nothing runs.
static void hostile_problem_names_should_be_refused_by_every_plotting_command(void)
{
    const char *pairs[] = {"name: sedan_dct6", "name: \"" NAME_PAYLOAD "\""};
    write_variant("name.yaml", pairs, 1);
    const char *commands[][12] = {
        {"simulate", "name.yaml", "--fidelity", "fast", "--quiet", "--out", "ref_sim", NULL},
        {"sweep", "name.yaml", "--fidelity", "fast", "--grid", "3x3", "--quiet", "--out", "ref_sweep", NULL},
        {"compare", "name.yaml", "--fidelity", "fast", "--stages", "final", "--quiet", "--out", "ref_cmp", NULL},
        {"synth", "name.yaml", "--fidelity", "fast", "--quiet", "--out", "ref_meas/m", NULL},
    };
    const char *dirs[] = {"ref_sim", "ref_sweep", "ref_cmp", "ref_meas"};
    for (int i = 0; i < 4; ++i) {
        CHECK(run(commands[i]) == 3);
        char *log = cli_read_text(logpath, NULL);
        CHECK_STR_CONTAINS(log ? log : "", "key 'name'");
        free(log);
        char dir[512];
        path_in(dir, sizeof dir, dirs[i]);
        CHECK(!present(dir, "."));
    }
    CHECK(injected_nothing());
    CHECK(no_leftovers());
}

static void body_clutch_and_stage_names_should_never_run_as_gnuplot_code(void)
{
    // Every use of the names: the bodies, the shafts and clutch ends that name them, the
    // on-coming clutch and the first stage. The loader refuses them (exit 3, names are
    // [A-Za-z0-9_]) before any folder is made.
    const char *pairs[] = {"even_hub",
                           "e'v\"h\\;$|`touch PWN7`@x",
                           "{name: early,",
                           "{name: \"ea'r\\\"l\\\\;$|`touch PWN8`@x\",",
                           "  - name: even ",
                           "  - name: \"k'2\\\"\\\\;$|`touch PWN9`@x\" ",
                           "on_coming_clutch: even",
                           "on_coming_clutch: \"k'2\\\"\\\\;$|`touch PWN9`@x\""};
    write_variant("names.yaml", pairs, 4);
    const char *args[] = {"simulate", "names.yaml", "--fidelity", "fast", "--quiet", "--out", "names", NULL};
    CHECK(run(args) == 3);
    CHECK(injected_nothing());
    char dir[512];
    path_in(dir, sizeof dir, "names");
    CHECK(!present(dir, "."));
    CHECK(no_leftovers());
}

/// The labels of a picture reach gnuplot as text whatever they hold: the one label
/// function (dct_plot_label) is driven directly with every payload, as a title, an axis
/// label and a key entry, so a later writer that passes free text is covered too.
static void plot_labels_should_reach_gnuplot_as_text(void)
{
    char dir[512];
    path_in(dir, sizeof dir, "labels");
    CHECK(mkdir(dir, 0755) == 0);
    char data[600];
    snprintf(data, sizeof data, "%s/xy.dat", dir);
    write_text(data, "0 0\n1 1\n2 4\n");
    const char *payloads[] = {"x'; system('touch PWN11'); print '",
                              "x\"; system(\"touch PWN12\"); print \"",
                              "`touch PWN13`",
                              "@PWN14 \\ ; $ | ",
                              "a\nsystem('touch PWN15')\n",
                              "''; system('touch PWN16') #",
                              "\\\"; system('touch PWN17') #"};
    for (size_t i = 0; i < sizeof payloads / sizeof payloads[0]; ++i) {
        char png[600];
        snprintf(png, sizeof png, "%s/labels.png", dir);
        unlink(png); // each payload draws its own picture
        dct_plot *p = dct_plot_create(400, 300);
        CHECK(p != NULL);
        if (!p) continue;
        dct_plot_cmd(p, "set title %s\n", dct_plot_label(p, payloads[i]));
        dct_plot_cmd(p, "set xlabel %s\n", dct_plot_label(p, payloads[i]));
        dct_plot_cmd(p, "plot 'xy.dat' using 1:2 with lines title %s\n", dct_plot_label(p, payloads[i]));
        char err[512];
        CHECK(dct_plot_run(p, dir, "labels.png", err, sizeof err) == DCT_OK);
        dct_plot_destroy(p);
        CHECK(is_png_0644(dir, "labels.png"));
        CHECK(injected_nothing());
    }
    CHECK(count_matching(".", "PWN", true) == 0);
}

/// The --out path is never script text: any character in it is fine, for every command that
/// plots (simulate, sweep, compare; diagnose below).
static void hostile_out_paths_should_never_run_as_gnuplot_code(void)
{
    char dir[4096];
    path_in(dir, sizeof dir, "sim/" OUT_PAYLOAD);
    const char *sim[] = {"simulate",         DCTCAL_SOURCE_DIR "/problems/sedan_dct6.yaml",
                         "--fidelity",       "fast",
                         "--quiet",          "--out",
                         "sim/" OUT_PAYLOAD, NULL};
    CHECK(run(sim) == 0);
    CHECK(is_png_0644(dir, "shift.png"));
    CHECK(all_0644(dir));
    const char *sweep[] = {"sweep",
                           DCTCAL_SOURCE_DIR "/problems/sedan_dct6.yaml",
                           "--fidelity",
                           "fast",
                           "--grid",
                           "3x3",
                           "--quiet",
                           "--out",
                           "sweep/" OUT_PAYLOAD,
                           NULL};
    CHECK(run(sweep) == 0);
    path_in(dir, sizeof dir, "sweep/" OUT_PAYLOAD);
    CHECK(is_png_0644(dir, "sweep_metrics.png"));
    CHECK(is_png_0644(dir, "sweep_cost.png"));
    CHECK(present(dir, "sweep.csv"));
    CHECK(all_0644(dir));
    // A 3x3 dense grid and 12 evaluations per search keep compare quick.
    const char *pairs[] = {"dense_grid: [25, 25]", "dense_grid: [3, 3]", "max_evaluations: 60 ",
                           "max_evaluations: 12 "};
    write_variant("compare.yaml", pairs, 2);
    const char *cmp[] = {"compare", "compare.yaml", "--fidelity",       "fast", "--stages", "final",
                         "--quiet", "--out",        "cmp/" OUT_PAYLOAD, NULL};
    CHECK(run(cmp) == 0);
    path_in(dir, sizeof dir, "cmp/" OUT_PAYLOAD);
    CHECK(is_png_0644(dir, "surface_final.png"));
    CHECK(present(dir, "compare.md"));
    CHECK(all_0644(dir));
    CHECK(injected_nothing());
    CHECK(no_leftovers());
}

static void diagnose_should_plot_into_a_hostile_out_path(void)
{
    char problem[512];
    snprintf(problem, sizeof problem, "%s/problems/sedan_dct6.yaml", DCTCAL_SOURCE_DIR);
    const char *s_args[] = {"synth", problem, "--fidelity", "fast", "--quiet", "--out", "meas/" OUT_PAYLOAD, NULL};
    CHECK(run(s_args) == 0);
    char dir[4096];
    path_in(dir, sizeof dir, "meas");
    CHECK(all_0644(dir));
    const char *d_args[] = {
        "diagnose",          problem, "meas/" OUT_PAYLOAD ".csv", "--fit-evaluations", "5", "--quiet", "--out",
        "diag/" OUT_PAYLOAD, NULL};
    CHECK(run(d_args) == 0);
    CHECK(injected_nothing());
    path_in(dir, sizeof dir, "diag/" OUT_PAYLOAD);
    CHECK(is_png_0644(dir, "overlay.png"));
    CHECK(present(dir, "report.md") && present(dir, "diagnosis.json"));
    CHECK(all_0644(dir));
    CHECK(no_leftovers());
}

/* ---- interrupted runs ---- */

static const char *const simulate_files[] = {"trace.csv", "events.csv", "metrics.json", "shift.png"};

/// Interrupts a full-fidelity simulate into a new folder at the moment `ready` says.
static void interrupt_simulate_into_new_folder(int sig, bool (*ready)(pid_t, const void *), const void *arg,
                                               const char *what)
{
    fprintf(stderr, "interrupt simulate (%s) with signal %d\n", what, sig);
    const char *args[] = {"simulate", DCTCAL_SOURCE_DIR "/problems/sedan_dct6.yaml", "--quiet", "--out", "int/new/run",
                          NULL};
    pid_t pid = start(args);
    CHECK(wait_until(pid, ready, arg));
    pid_t gnuplot = child_named(pid, "gnuplot");
    kill(pid, sig);
    int rc = cli_wait(pid);
    // A signal that lands before dctcal has installed its handler (a slow start under the
    // sanitizers) ends it by the default action, before it has touched any file: also a clean
    // end. Any later signal is handled: exit 1.
    CHECK(rc == 1 || (ready == after_ms && rc == 128 + sig));
    char dir[512];
    path_in(dir, sizeof dir, "int/new");
    CHECK(!present(dir, ".")); // the folders the run created are gone
    CHECK(no_leftovers());
    if (gnuplot) {
        sleep_ms(50);
        CHECK(kill(gnuplot, 0) != 0 || child_named(1, "gnuplot") != gnuplot);
    }
    CHECK(processes_under_root() == 0);
}

static void interrupted_simulate_should_leave_nothing(void)
{
    char dir[512];
    path_in(dir, sizeof dir, "int");
    mkdir(dir, 0755);
    long early = 30;
    interrupt_simulate_into_new_folder(SIGINT, after_ms, &early, "at start-up");
    interrupt_simulate_into_new_folder(SIGTERM, has_staging, NULL, "while simulating");
    interrupt_simulate_into_new_folder(SIGINT, has_gnuplot, NULL, "while gnuplot draws");
    interrupt_simulate_into_new_folder(SIGTERM, has_gnuplot, NULL, "while gnuplot draws");
}

static void interrupted_simulate_should_keep_the_previous_set(void)
{
    const char *first[] = {"simulate",   DCTCAL_SOURCE_DIR "/problems/sedan_dct6.yaml",
                           "--stage",    "final",
                           "--fidelity", "fast",
                           "--quiet",    "--out",
                           "prev",       NULL};
    CHECK(run(first) == 0);
    const char *second[] = {
        "simulate", DCTCAL_SOURCE_DIR "/problems/sedan_dct6.yaml", "--stage", "early", "--quiet", "--out", "prev",
        NULL};
    bool (*moments[2])(pid_t, const void *) = {has_staging, has_gnuplot};
    for (int m = 0; m < 2; ++m) {
        pid_t pid = start(second);
        CHECK(wait_until(pid, moments[m], NULL));
        kill(pid, SIGINT);
        CHECK(cli_wait(pid) == 1);
        char dir[512], path[600];
        path_in(dir, sizeof dir, "prev");
        for (int i = 0; i < 4; ++i) CHECK(present(dir, simulate_files[i]));
        snprintf(path, sizeof path, "%s/metrics.json", dir);
        char *json = cli_read_text(path, NULL);
        CHECK(json && strstr(json, "\"stage\": \"final\"")); // the previous run's set, untouched
        free(json);
        CHECK(no_leftovers());
        CHECK(processes_under_root() == 0);
    }
}

/// A search command stopped by one SIGINT/SIGTERM while its batch runs: exit 1, the store
/// kept, no result file; --resume then writes the complete set.
static void interrupted_search(const char *command, int sig, const char *const *files, size_t n_files)
{
    fprintf(stderr, "interrupt %s with signal %d\n", command, sig);
    const char *pairs[] = {"dense_grid: [25, 25]", "dense_grid: [3, 3]",
                           "life_points_km: [0, 25000, 50000, 75000, 100000, 125000, 150000, 175000, 200000, 225000, "
                           "250000, 275000, 300000]",
                           "life_points_km: [0, 50000, 100000, 150000, 200000, 250000, 300000]",
                           // 7 life points: the default label map's 13-point axis would refuse them
                           "label_map: sedan_dct6.labels.yaml", "# label_map: default names"};
    write_variant("small.yaml", pairs, 3);
    char out[64], dir[512];
    snprintf(out, sizeof out, "search_%s", command);
    path_in(dir, sizeof dir, out);
    const char *args[] = {command,     "small.yaml", "--fidelity", "fast",  "--method", "grid",
                          "--threads", "1",          "--quiet",    "--out", out,        NULL};
    const char *sweep_args[] = {command,     "small.yaml", "--fidelity", "fast",  "--grid", "6x6",
                                "--threads", "1",          "--quiet",    "--out", out,      NULL};
    const char *const *use = strcmp(command, "sweep") == 0 ? sweep_args : args;
    pid_t pid = start(use);
    CHECK(wait_until(pid, has_store, dir));
    sleep_ms(150); // inside the batch
    kill(pid, sig);
    CHECK(cli_wait(pid) == 1);
    CHECK(present(dir, "evaluations.sqlite"));
    for (size_t i = 0; i < n_files; ++i) CHECK(!present(dir, files[i]));
    CHECK(no_leftovers());
    const char *resume[16];
    size_t n = 0;
    for (; use[n]; ++n) resume[n] = use[n];
    resume[n++] = "--resume";
    resume[n] = NULL;
    CHECK(run(resume) == 0);
    for (size_t i = 0; i < n_files; ++i) CHECK(present(dir, files[i]));
    CHECK(all_0644(dir));
    CHECK(no_leftovers());
}

/// calibrate --resume on a complete store is mostly the table write: SIGKILL at moments
/// spread over it. Right after, no temporary is in the folder (a killed run's files are in
/// its staging folder); the next run leaves the complete set and nothing else.
static void killed_table_writes_should_leave_no_temporaries(const char *const *files, size_t n_files)
{
    const char *args[] = {"calibrate", "small.yaml", "--fidelity", "fast",  "--method",         "grid",
                          "--threads", "1",          "--quiet",    "--out", "search_calibrate", "--resume",
                          NULL};
    char dir[512];
    path_in(dir, sizeof dir, "search_calibrate");
    for (long delay = 2; delay <= 90; delay += 8) {
        pid_t pid = start(args);
        wait_until(pid, after_ms, &delay);
        kill(pid, SIGKILL);
        cli_wait(pid);
        CHECK(count_outside_staging(dir, ".tmp") == 0);
        CHECK(run(args) == 0);
        for (size_t i = 0; i < n_files; ++i) CHECK(present(dir, files[i]));
        CHECK(no_leftovers());
    }
}

static void interrupted_searches_should_leave_no_result_files(void)
{
    static const char *const calibration[] = {"calibration.csv", "calibration.json", "calibration.dcm",
                                              "calibration.cdfx", "full_fidelity_check.csv"};
    static const char *const sweep[] = {"sweep.csv", "sweep_grid.dat", "sweep_metrics.png", "sweep_cost.png"};
    interrupted_search("calibrate", SIGINT, calibration, 5);
    killed_table_writes_should_leave_no_temporaries(calibration, 5);
    interrupted_search("sweep", SIGTERM, sweep, 4);
}

/// recalibrate stopped by SIGINT while it calibrates: exit 1, the vehicle's fit kept (its problem
/// files, identify/, diagnosis/), no table and no recalibration.md, and a message naming the
/// commands that finish the tables; those commands, run as printed, then write both tables.
static void interrupted_recalibrate_should_keep_the_fit(void)
{
    fprintf(stderr, "interrupt recalibrate while it calibrates\n");
    const char *pairs[] = {"dense_grid: [25, 25]", "dense_grid: [3, 3]",
                           "life_points_km: [0, 25000, 50000, 75000, 100000, 125000, 150000, 175000, 200000, 225000, "
                           "250000, 275000, 300000]",
                           "life_points_km: [0, 50000, 100000, 150000, 200000, 250000, 300000]",
                           "label_map: sedan_dct6.labels.yaml", "# label_map: default names",
                           "fidelity: full                # full:", "fidelity: fast                # full:",
                           // one torque level (130 N m): a third of the calibrations' simulations
                           "    - {input_torque_Nm: 60,  reference: {friction_loss_J: 1000}, limits: "
                           "{max_friction_loss_J: 2000}}\n",
                           "",
                           "    - {input_torque_Nm: 230, reference: {friction_loss_J: 8500}, limits: "
                           "{max_friction_loss_J: 17000}}\n",
                           ""};
    write_variant("recal.yaml", pairs, 6);
    const char *syn[] = {"synth", "recal.yaml", "--fidelity", "fast", "--quiet", "--out", "recal_meas", NULL};
    CHECK(run(syn) == 0);
    // a space and a quote in --out: the printed commands must still paste into a shell
    const char *out = "recal out's";
    char dir[512];
    path_in(dir, sizeof dir, out);
    const char *args[] = {
        "recalibrate", "recal.yaml", "recal_meas.csv", "--fit-evaluations", "5",     "--method", "grid",
        "--threads",   "1",          "--no-verify",    "--quiet",           "--out", out,        NULL};
    pid_t pid = start(args);
    // the vehicle's calibration has begun, after a fit of a minute (several under the sanitizers)
    CHECK(wait_until_for(pid, has_store, dir, 900));
    sleep_ms(150);
    kill(pid, SIGINT);
    CHECK(cli_wait(pid) == 1);
    static const char *const kept[] = {"problem.yaml", "nominal/problem.yaml", "identify/identify.json",
                                       "diagnosis/diagnosis.json"};
    for (int i = 0; i < 4; ++i) CHECK(present(dir, kept[i]));
    CHECK(!present(dir, "recalibration.md") && !present(dir, "calibration.csv"));
    char *log = cli_read_text(logpath, NULL);
    const char *hint = log ? strstr(log, "the tables alone, without the fit again:\n") : NULL;
    CHECK(hint != NULL);
    // run exactly the lines the message prints, through /bin/sh, in the run's folder: both
    // calibrations (the vehicle's did not finish), with the run's search options
    int commands = 0;
    for (const char *line = hint ? strchr(hint, '\n') + 1 : NULL; line && strncmp(line, "  dctcal ", 9) == 0;) {
        const char *end = strchr(line, '\n');
        char one[2048], cmd[4096], script[512], output[2048];
        snprintf(one, sizeof one, "%.*s", (int)(end ? (size_t)(end - line) : strlen(line)), line);
        snprintf(cmd, sizeof cmd, "cd %s && %s%s\n", root, DCTCAL_BINARY, one + strlen("  dctcal"));
        snprintf(script, sizeof script, "%s.resume.sh", logpath); // outside root: no leftover there
        write_text(script, cmd);
        snprintf(cmd, sizeof cmd, "sh %s", script);
        int rc = cli_run_timed(cmd, output, sizeof output);
        unlink(script);
        if (rc != 0) fprintf(stderr, "(%s: exit %d: %s)\n", cmd, rc, output);
        CHECK(rc == 0 && strstr(one, " --resume ") && strstr(one, " --method grid"));
        ++commands;
        line = end ? end + 1 : NULL;
    }
    CHECK(commands == 2);
    free(log);
    CHECK(present(dir, "calibration.csv") && present(dir, "nominal/calibration.csv"));
    CHECK(no_leftovers());
}

/// SIGKILL at moments spread over a run, the commit included: right after, the folder holds
/// nothing or a complete set, or a journalled commit the next run finishes; the next run
/// always leaves the complete set and no leftovers.
static void killed_runs_should_be_repaired_by_the_next_run(void)
{
    const char *args[] = {
        "simulate", DCTCAL_SOURCE_DIR "/problems/sedan_dct6.yaml", "--fidelity", "fast", "--quiet", "--out", "killed",
        NULL};
    char dir[512];
    path_in(dir, sizeof dir, "killed");
    for (long delay = 100; delay <= 500; delay += 50) {
        pid_t pid = start(args);
        wait_until(pid, after_ms, &delay);
        kill(pid, SIGKILL);
        cli_wait(pid);
        int have = 0;
        for (int i = 0; i < 4; ++i) have += present(dir, simulate_files[i]);
        CHECK(have == 0 || have == 4 || count_named(root, ".committing") == 1);
        CHECK(run(args) == 0);
        for (int i = 0; i < 4; ++i) CHECK(present(dir, simulate_files[i]));
        CHECK(no_leftovers());
        CHECK(processes_under_root() == 0);
    }
}

/// What a SIGKILL can leave, made by hand: a journalled commit (marker written, one file
/// moved, one not) is rolled forward; a staging folder without the marker is deleted.
static void next_run_should_roll_forward_or_delete_staging_folders(void)
{
    char dir[512], stage[600], path[700];
    path_in(dir, sizeof dir, "repair");
    mkdir(dir, 0755);
    snprintf(stage, sizeof stage, "%s/.dctcal-staging.AAAAAA", dir);
    mkdir(stage, 0700);
    snprintf(path, sizeof path, "%s/.committing", stage);
    write_text(path, "");
    snprintf(path, sizeof path, "%s/rolled_forward.txt", stage);
    write_text(path, "complete\n");
    snprintf(stage, sizeof stage, "%s/.dctcal-staging.BBBBBB", dir);
    mkdir(stage, 0700);
    snprintf(path, sizeof path, "%s/stale.txt", stage);
    write_text(path, "half\n");
    char parent_stage[600];
    path_in(parent_stage, sizeof parent_stage, ".repair.dctcal-staging.CCCCCC");
    mkdir(parent_stage, 0700);
    const char *args[] = {"simulate",   DCTCAL_SOURCE_DIR "/problems/sedan_dct6.yaml",
                          "--fidelity", "fast",
                          "--no-plot",  "--quiet",
                          "--out",      "repair",
                          NULL};
    CHECK(run(args) == 0);
    snprintf(path, sizeof path, "%s/rolled_forward.txt", dir);
    char *text = cli_read_text(path, NULL);
    CHECK(text && strcmp(text, "complete\n") == 0);
    free(text);
    CHECK(!present(dir, "stale.txt"));
    CHECK(!present(parent_stage, "."));
    CHECK(no_leftovers());
}

static bool has_cases(pid_t pid, const void *arg)
{
    (void)pid;
    (void)arg;
    return count_named(root, "case00") > 0;
}

/// blindtest reads its problem after its output folder is set up: a bad problem (exit 3)
/// and an interrupt while it diagnoses its synthetic cases must leave no folder, no cases/.
static void failed_or_interrupted_blindtest_should_leave_no_folder(void)
{
    const char *bad[] = {"blindtest", DCTCAL_SOURCE_DIR "/tests/bad_problems/negative_inertia.yaml",
                         "--cases",   "1",
                         "--quiet",   "--out",
                         "blind/a/b", NULL};
    CHECK(run(bad) == 3);
    char dir[512];
    path_in(dir, sizeof dir, "blind");
    CHECK(!present(dir, "."));
    const char *args[] = {"blindtest",         DCTCAL_SOURCE_DIR "/problems/sedan_dct6.yaml",
                          "--cases",           "2",
                          "--shifts",          "2",
                          "--fit-evaluations", "5",
                          "--quiet",           "--out",
                          "blind/a/b",         NULL};
    pid_t pid = start(args);
    CHECK(wait_until(pid, has_cases, NULL));
    kill(pid, SIGINT);
    CHECK(cli_wait(pid) == 1);
    CHECK(!present(dir, "."));
    CHECK(count_named(root, "case00") == 0);
    CHECK(no_leftovers());
}

/* ---- review of issue 9: symlinks, concurrency, long paths, SIGXFSZ, bad --out ---- */

#define SEDAN DCTCAL_SOURCE_DIR "/problems/sedan_dct6.yaml"

/// A symbolic link planted in the output folder is replaced or ignored, never followed:
/// under a result file's name (the commit's rename replaces the link) and under a staging
/// folder's name (recovery never enters it, so nothing of its target moves into DIR).
static void links_in_the_out_folder_should_never_be_followed(void)
{
    char dir[512], precious[512], victim[512], path[600];
    path_in(dir, sizeof dir, "symsim");
    path_in(precious, sizeof precious, "precious.txt");
    path_in(victim, sizeof victim, "victim");
    mkdir(dir, 0755);
    mkdir(victim, 0755);
    write_text(precious, "precious\n");
    snprintf(path, sizeof path, "%s/.committing", victim);
    write_text(path, "");
    snprintf(path, sizeof path, "%s/stolen.txt", victim);
    write_text(path, "not yours\n");
    snprintf(path, sizeof path, "%s/trace.csv", dir);
    CHECK(symlink("../precious.txt", path) == 0);
    snprintf(path, sizeof path, "%s/.dctcal-staging.planted", dir);
    CHECK(symlink("../victim", path) == 0);
    const char *sim[] = {"simulate", SEDAN, "--fidelity", "fast", "--no-plot", "--quiet", "--out", "symsim", NULL};
    CHECK(run(sim) == 0);
    char *text = cli_read_text(precious, NULL);
    CHECK(text && strcmp(text, "precious\n") == 0);
    free(text);
    struct stat st;
    snprintf(path, sizeof path, "%s/trace.csv", dir);
    CHECK(lstat(path, &st) == 0 && S_ISREG(st.st_mode));
    CHECK(present(victim, "stolen.txt") && present(victim, ".committing"));
    CHECK(!present(dir, "stolen.txt"));
    cli_remove_tree(dir);
    cli_remove_tree(victim);
    unlink(precious);
}

/// Four runs at once into one folder, many rounds: every run succeeds and the folder always
/// holds one run's complete set (trace, events and metrics of the same rise rate).
static void concurrent_runs_should_never_mix_their_sets(void)
{
    const char *rates[4] = {"11", "12", "13", "14"};
    char *ref_trace[4], *ref_events[4];
    for (int k = 0; k < 4; ++k) {
        char out[64], path[600];
        snprintf(out, sizeof out, "ref%d", k);
        const char *sim[] = {"simulate",    SEDAN,    "--fidelity", "fast", "--no-plot", "--quiet",
                             "--rise-rate", rates[k], "--out",      out,    NULL};
        CHECK(run(sim) == 0);
        snprintf(path, sizeof path, "%s/%s/trace.csv", root, out);
        ref_trace[k] = cli_read_text(path, NULL);
        snprintf(path, sizeof path, "%s/%s/events.csv", root, out);
        ref_events[k] = cli_read_text(path, NULL);
    }
    int mixed = 0, failed = 0;
    for (int round = 0; round < 25; ++round) {
        pid_t pids[4];
        for (int k = 0; k < 4; ++k) {
            const char *sim[] = {"simulate",    SEDAN,    "--fidelity", "fast", "--no-plot", "--quiet",
                                 "--rise-rate", rates[k], "--out",      "cc",   NULL};
            pids[k] = start(sim);
        }
        for (int k = 0; k < 4; ++k) failed += cli_wait(pids[k]) != 0;
        char path[600];
        snprintf(path, sizeof path, "%s/cc/trace.csv", root);
        char *trace = cli_read_text(path, NULL);
        snprintf(path, sizeof path, "%s/cc/events.csv", root);
        char *events = cli_read_text(path, NULL);
        snprintf(path, sizeof path, "%s/cc/metrics.json", root);
        char *metrics = cli_read_text(path, NULL);
        int which = -1;
        for (int k = 0; k < 4 && trace; ++k) {
            if (ref_trace[k] && strcmp(trace, ref_trace[k]) == 0) which = k;
        }
        json_t *doc = metrics ? json_loads(metrics, 0, NULL) : NULL;
        json_t *rate = json_object_get(doc, "rise_rate_bar_per_s");
        bool same = which >= 0 && events && ref_events[which] && strcmp(events, ref_events[which]) == 0 &&
                    json_is_number(rate) && json_number_value(rate) == strtod(rates[which], NULL);
        json_decref(doc);
        mixed += !same;
        free(trace);
        free(events);
        free(metrics);
    }
    printf("concurrent simulate: %d mixed sets, %d failed runs in 25 rounds of 4\n", mixed, failed);
    CHECK(mixed == 0);
    CHECK(failed == 0);
    CHECK(no_leftovers());
    for (int k = 0; k < 4; ++k) {
        free(ref_trace[k]);
        free(ref_events[k]);
    }
}

/// A relative path of `len` characters below root: folders of 200-character names.
static void long_path(char *out, size_t size, size_t len)
{
    size_t n = 0;
    while (n < len && n + 1 < size) {
        out[n] = (n % 201 == 200) ? '/' : 'd';
        ++n;
    }
    if (n > 0 && out[n - 1] == '/') out[n - 1] = 'd';
    out[n] = '\0';
}

/// A path too long for the fixed names a command writes is refused (exit 2, nothing
/// created), never cut; up to the documented limit every file arrives under its own name.
static void long_out_paths_should_be_refused_never_cut(void)
{
    char buf[16];
    CHECK(!dct_path_fits(dct_path_join(buf, sizeof buf, "/tmp/long", "name.csv")));
    CHECK(strcmp(buf, "") == 0);
    CHECK(dct_path_fits(dct_path_join(buf, sizeof buf, "/tmp", "a.csv")));

    static char too_long[4200], at_limit[4200];
    long_path(too_long, sizeof too_long, 4000);
    const char *pairs[] = {
        "dense_grid: [25, 25]", "dense_grid: [3, 3]",
        "max_evaluations: 60 ", "max_evaluations: 12 ",
        "{name: final,",        "{name: final_stage_with_a_name_of_sixty_three_characters_xxxxxxxxx,"};
    write_variant("longstage.yaml", pairs, 3);
    const char *cmp[] = {"compare", "longstage.yaml", "--fidelity", "fast", "--quiet", "--out", too_long, NULL};
    const char *sim[] = {"simulate", SEDAN, "--fidelity", "fast", "--quiet", "--out", too_long, NULL};
    char prefix[4300];
    snprintf(prefix, sizeof prefix, "%s/shift", too_long);
    const char *syn[] = {"synth", SEDAN, "--fidelity", "fast", "--out", prefix, NULL};
    const char *const *cases[] = {cmp, sim, syn};
    for (int i = 0; i < 3; ++i) {
        CHECK(run(cases[i]) == 2);
        char *log = cli_read_text(logpath, NULL);
        CHECK_STR_CONTAINS(log ? log : "", "characters");
        free(log);
        CHECK(!present(root, "dddd"));
        CHECK(count_matching(root, "dddd", true) == 0);
    }
    // At the limit, with the longest stage name: three surface files, each under its name.
    long_path(at_limit, sizeof at_limit, DCT_OUTPUTS_DIR_MAX);
    const char *cmp_ok[] = {"compare",
                            "longstage.yaml",
                            "--fidelity",
                            "fast",
                            "--quiet",
                            "--stages",
                            "final_stage_with_a_name_of_sixty_three_characters_xxxxxxxxx",
                            "--store",
                            "long.sqlite",
                            "--out",
                            at_limit,
                            NULL};
    CHECK(run(cmp_ok) == 0);
    CHECK(chdir(root) == 0);
    const char *names[] = {"surface_final_stage_with_a_name_of_sixty_three_characters_xxxxxxxxx.dat",
                           "surface_final_stage_with_a_name_of_sixty_three_characters_xxxxxxxxx_points.dat",
                           "surface_final_stage_with_a_name_of_sixty_three_characters_xxxxxxxxx.png", "compare.md",
                           "compare.csv"};
    for (int i = 0; i < 5; ++i) {
        char rel[4400];
        snprintf(rel, sizeof rel, "%s/%s", at_limit, names[i]);
        struct stat st;
        CHECK(stat(rel, &st) == 0 && S_ISREG(st.st_mode) && st.st_size > 0);
    }
    CHECK(chdir(DCTCAL_SOURCE_DIR) == 0);
    char first[600];
    snprintf(first, sizeof first, "%s/%.200s", root, at_limit);
    cli_remove_tree(first);
    CHECK(no_leftovers());
}

/// A file over RLIMIT_FSIZE: exit 1 with a message, no staging folder, no new folder (the
/// default SIGXFSZ would kill dctcal silently and leave its staging folder).
static void file_size_limit_should_be_an_ordinary_write_error(void)
{
    const char *sim[] = {"simulate", SEDAN, "--fidelity", "fast", "--quiet", "--out", "fsize", NULL};
    fflush(stdout);
    pid_t pid = fork();
    if (pid == 0) {
        struct rlimit rl = {500000, 500000};
        setrlimit(RLIMIT_FSIZE, &rl);
        signal(SIGXFSZ, SIG_DFL);
        int fd = open(logpath, O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (fd < 0 || chdir(root) != 0) _exit(99);
        dup2(fd, STDOUT_FILENO);
        dup2(fd, STDERR_FILENO);
        const char *argv[] = {DCTCAL_BINARY, sim[0], sim[1], sim[2], sim[3], sim[4], sim[5], sim[6], NULL};
        execv(DCTCAL_BINARY, (char *const *)argv);
        _exit(98);
    }
    int rc = cli_wait(pid);
    CHECK(rc == 1);
    char *log = cli_read_text(logpath, NULL);
    CHECK_STR_CONTAINS(log ? log : "", "fsize");
    free(log);
    CHECK(!present(root, "fsize"));
    CHECK(no_leftovers());
}

/// --out that can never work is a command-line fault (exit 2) in every command; a folder
/// that cannot be created is a run failure (exit 1).
static void bad_out_should_be_a_usage_error_everywhere(void)
{
    char file[512];
    path_in(file, sizeof file, "plainfile");
    write_text(file, "x\n");
    static char too_long[4200];
    long_path(too_long, sizeof too_long, 4000);
    const char *outs[] = {"", too_long, "plainfile", "plainfile/sub"};
    const char *synth_outs[] = {"", too_long, "plainfile/name", "plainfile/sub/name"};
    const char *commands[] = {"simulate", "synth",    "diagnose",  "blindtest",
                              "sweep",    "optimize", "calibrate", "compare"};
    for (int c = 0; c < 8; ++c) {
        for (int o = 0; o < 4; ++o) {
            char prefix[4300];
            snprintf(prefix, sizeof prefix, "%s", strcmp(commands[c], "synth") == 0 ? synth_outs[o] : outs[o]);
            if (strcmp(commands[c], "synth") == 0 && o == 1) snprintf(prefix, sizeof prefix, "%s/name", too_long);
            const char *args[] = {commands[c], SEDAN, "--fidelity", "fast", "--quiet", "--out", prefix, NULL, NULL};
            if (strcmp(commands[c], "diagnose") == 0) args[7] = "no_such.csv";
            int rc = run(args);
            if (rc != 2) fprintf(stderr, "%s --out '%.40s': exit %d\n", commands[c], prefix, rc);
            CHECK(rc == 2);
            CHECK(count_matching(root, "dddd", true) == 0);
        }
    }
    struct stat st;
    if (stat("/proc/self", &st) == 0) {
        const char *sim[] = {"simulate", SEDAN, "--fidelity", "fast", "--quiet", "--out", "/proc/self/dctcal-out",
                             NULL};
        CHECK(run(sim) == 1);
    }
    unlink(file);
    CHECK(no_leftovers());
}

int main(void)
{
    umask(022);
    if (!cli_temp_dir(root, sizeof root, "hostile")) return 1;
    snprintf(logpath, sizeof logpath, "%s.log", root);
    hostile_problem_names_should_be_refused_by_every_plotting_command();
    body_clutch_and_stage_names_should_never_run_as_gnuplot_code();
    plot_labels_should_reach_gnuplot_as_text();
    hostile_out_paths_should_never_run_as_gnuplot_code();
    diagnose_should_plot_into_a_hostile_out_path();
    failed_or_interrupted_blindtest_should_leave_no_folder();
    interrupted_simulate_should_leave_nothing();
    interrupted_simulate_should_keep_the_previous_set();
    interrupted_searches_should_leave_no_result_files();
    interrupted_recalibrate_should_keep_the_fit();
    next_run_should_roll_forward_or_delete_staging_folders();
    killed_runs_should_be_repaired_by_the_next_run();
    links_in_the_out_folder_should_never_be_followed();
    concurrent_runs_should_never_mix_their_sets();
    long_out_paths_should_be_refused_never_cut();
    file_size_limit_should_be_an_ordinary_write_error();
    bad_out_should_be_a_usage_error_everywhere();
    cli_remove_tree(root);
    unlink(logpath);
    return check_report("test_hostile_outputs");
}
