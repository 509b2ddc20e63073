// SPDX-License-Identifier: MIT
/// `mpirun -np 2 --oversubscribe dctcal calibrate` against the one-process run on a small
/// calibration (fast fidelity, one torque level, 12 evaluations a point): the tables are
/// byte-identical (SOURCE_DATE_EPOCH fixes the one provenance line that would differ), both
/// ranks search (two ranks split the work, not two copies), and a job killed with SIGKILL,
/// run again with --resume and stopped with Ctrl-C (SIGINT to mpirun), then resumed again,
/// writes the same tables without computing any stored evaluation again. Registered only
/// when CMake finds MPI (tests/CMakeLists.txt).
#include <dirent.h>
#include <fcntl.h>
#include <signal.h>
#include <sqlite3.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "check.h"

static char dir[256], problem[300];

/// The default problem made small: fast fidelity, 12 evaluations, warm starts, one torque
/// level, the loader's minimum of 7 life points, the default label names.
static void write_small_problem(void)
{
    snprintf(problem, sizeof problem, "%s/small.yaml", dir);
    FILE *in = fopen(DCTCAL_SOURCE_DIR "/problems/sedan_dct6.yaml", "r");
    FILE *out = fopen(problem, "w");
    char line[1024];
    while (in && out && fgets(line, sizeof line, in)) {
        if (strstr(line, "max_evaluations:")) {
            // The warm starts on: the ranks must honour the dependency graph and ship the
            // seeding tasks' results (docs/mpi.md, Scheduling).
            fputs("  max_evaluations: 12\n  warm_start: true\n  noise_stop: true\n", out);
        } else if (strncmp(line, "  fidelity:", 11) == 0) {
            fputs("  fidelity: fast\n", out);
        } else if (strncmp(line, "  life_points_km:", 17) == 0) {
            fputs("  life_points_km: [0, 50000, 100000, 150000, 200000, 250000, 300000]\n", out);
        } else if (strstr(line, "input_torque_Nm: 230") || strstr(line, "input_torque_Nm: 60,") ||
                   strncmp(line, "  label_map:", 12) == 0) {
            continue;
        } else {
            fputs(line, out);
        }
    }
    if (in) fclose(in);
    if (out) fclose(out);
}

/// Starts a command in a session of its own (Open MPI puts each rank in a process group of its
/// own, so the whole job is the session),
/// its stderr into log (NULL = /dev/null).
static pid_t spawn(const char *const argv[], const char *log)
{
    fflush(stdout);
    fflush(stderr);
    pid_t pid = fork();
    if (pid == 0) {
        setsid();
        int null_fd = open("/dev/null", O_WRONLY);
        int err_fd = log ? open(log, O_WRONLY | O_CREAT | O_TRUNC, 0644) : null_fd;
        dup2(null_fd, STDOUT_FILENO);
        dup2(err_fd, STDERR_FILENO);
        execvp(argv[0], (char *const *)argv);
        _exit(127);
    }
    return pid;
}

/// SIGKILL to every process of session sid (mpirun and its ranks: the whole job, at once);
/// returns how many are still there.
static int kill_session(pid_t sid)
{
    int left = 0;
    DIR *proc = opendir("/proc");
    struct dirent *d;
    while (proc && (d = readdir(proc))) {
        char path[300], stat[512];
        if (d->d_name[0] < '0' || d->d_name[0] > '9') continue;
        snprintf(path, sizeof path, "/proc/%s/stat", d->d_name);
        FILE *f = fopen(path, "r");
        if (!f) continue;
        size_t n = fread(stat, 1, sizeof stat - 1, f);
        fclose(f);
        stat[n] = '\0';
        const char *close_paren = strrchr(stat, ')'); // the command name may hold spaces
        int pid_of = atoi(d->d_name), ppid = 0, pgrp = 0, session = 0;
        char state = 0;
        if (close_paren && sscanf(close_paren + 1, " %c %d %d %d", &state, &ppid, &pgrp, &session) == 4 &&
            session == (int)sid && state != 'Z') {
            kill(pid_of, SIGKILL);
            ++left;
        }
    }
    if (proc) closedir(proc);
    return left;
}

/// SIGKILL to what is left of a job whose mpirun was signalled, and its reaping.
static void end_session(pid_t pid)
{
    for (int i = 0; i < 100 && kill_session(pid) > 0; ++i) {
        struct timespec ts = {0, 20000000L};
        nanosleep(&ts, NULL);
        waitpid(pid, NULL, WNOHANG);
    }
}

static int wait_exit(pid_t pid)
{
    int status = 0;
    waitpid(pid, &status, 0);
    if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

static int calibrate(int ranks, const char *out, bool resume, const char *log)
{
    const char *one[] = {DCTCAL_BINARY, "calibrate", problem, "--out", out, "--threads", "2", NULL};
    const char *mpi[] = {DCTCAL_MPIEXEC, "-np",   "2", "--oversubscribe",          DCTCAL_BINARY, "calibrate",
                         problem,        "--out", out, resume ? "--resume" : NULL, NULL};
    return wait_exit(spawn(ranks == 1 ? one : mpi, log));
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
    static const char *files[] = {"calibration.csv", "calibration.json", "calibration.dcm", "calibration.cdfx",
                                  "full_fidelity_check.csv"};
    bool all = true;
    for (int i = 0; i < 5; ++i) {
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

/// Records in a store and its largest rowid: INSERT OR REPLACE gives a recomputed record a
/// new rowid, so rowid max = count says no stored evaluation was written twice.
static bool store_counts(const char *store, long *count, long *max_rowid)
{
    sqlite3 *db = NULL;
    sqlite3_stmt *st = NULL;
    bool ok =
        sqlite3_open_v2(store, &db, SQLITE_OPEN_READONLY, NULL) == SQLITE_OK &&
        sqlite3_prepare_v2(db, "SELECT count(*), coalesce(max(rowid), 0) FROM evals", -1, &st, NULL) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_ROW;
    if (ok) {
        *count = (long)sqlite3_column_int64(st, 0);
        *max_rowid = (long)sqlite3_column_int64(st, 1);
    }
    sqlite3_finalize(st);
    sqlite3_close(db);
    return ok;
}

/// Polls a store being written until it holds at least want records (60 s at most).
static long wait_for_records(const char *store, long want)
{
    long count = 0, max_rowid = 0;
    for (int i = 0; i < 1200 && count < want; ++i) {
        struct timespec ts = {0, 50000000L};
        nanosleep(&ts, NULL);
        if (!store_counts(store, &count, &max_rowid)) count = 0;
    }
    return count;
}

/// True if a log holds an AddressSanitizer, LeakSanitizer or UBSan report (sanitizer builds).
static bool sanitizer_report(const char *log)
{
    FILE *f = fopen(log, "r");
    char line[1024];
    bool found = false;
    while (f && fgets(line, sizeof line, f)) {
        if (strstr(line, "ERROR: AddressSanitizer") || strstr(line, "ERROR: LeakSanitizer") ||
            strstr(line, "runtime error:")) {
            found = true;
        }
    }
    if (f) fclose(f);
    return found;
}

/// Searches each rank ran, from rank 0's "mpi: rank R: N searches" lines.
static void rank_searches(const char *log, long searches[2], long *progress_searches)
{
    FILE *f = fopen(log, "r");
    char line[1024];
    searches[0] = searches[1] = -1;
    *progress_searches = 0;
    while (f && fgets(line, sizeof line, f)) {
        int r;
        long n;
        if (sscanf(line, "mpi: rank %d: %ld searches", &r, &n) == 2 && r >= 0 && r < 2) searches[r] = n;
        if (strstr(line, " evals (")) ++*progress_searches; // a search that ran (not a shared one)
    }
    if (f) fclose(f);
}

int main(void)
{
    setenv("OMPI_ALLOW_RUN_AS_ROOT", "1", 1);
    setenv("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1", 1);
    setenv("SOURCE_DATE_EPOCH", "1700000000", 1); // the tables' creation time: equal in every run
    snprintf(dir, sizeof dir, "/tmp/dctcal-test-mpi-XXXXXX");
    CHECK(mkdtemp(dir) != NULL);
    write_small_problem();
    char one[400], two[400], killed[400], log[400], store[500];
    snprintf(one, sizeof one, "%s/one", dir);
    snprintf(two, sizeof two, "%s/two", dir);
    snprintf(killed, sizeof killed, "%s/killed", dir);
    snprintf(log, sizeof log, "%s/two.log", dir);

    CHECK(calibrate(1, one, false, NULL) == 0);
    CHECK(calibrate(2, two, false, log) == 0);
    CHECK(tables_identical(one, two));
    long searches[2], ran = 0;
    rank_searches(log, searches, &ran);
    CHECK(searches[0] >= 1 && searches[1] >= 1); // both ranks searched
    CHECK(searches[0] + searches[1] == ran);     // and each search ran once, on one rank
    long full_count = 0, full_max = 0;
    snprintf(store, sizeof store, "%s/evaluations.sqlite", two);
    CHECK(store_counts(store, &full_count, &full_max));

    // Killed with SIGKILL (the whole job) once a third of the evaluations are stored.
    const char *argv[] = {DCTCAL_MPIEXEC, "-np",   "2",    "--oversubscribe", DCTCAL_BINARY, "calibrate",
                          problem,        "--out", killed, "--quiet",         NULL};
    pid_t pid = spawn(argv, NULL);
    snprintf(store, sizeof store, "%s/evaluations.sqlite", killed);
    long count = 0, max_rowid = 0;
    wait_for_records(store, full_count / 3);
    end_session(pid);
    wait_exit(pid);
    CHECK(store_counts(store, &count, &max_rowid));
    printf("killed after %ld of %ld records\n", count, full_count);
    CHECK(count > 0 && count < full_count);

    // Resumed, then Ctrl-C once half are stored: SIGINT to mpirun alone, as a terminal
    // sends it (each rank is in a process group of its own). mpirun passes SIGTERM to the
    // ranks and SIGKILLs them a second later; the job must not report success.
    const char *resume[] = {DCTCAL_MPIEXEC, "-np",   "2",    "--oversubscribe", DCTCAL_BINARY, "calibrate",
                            problem,        "--out", killed, "--resume",        "--quiet",     NULL};
    pid = spawn(resume, log);
    wait_for_records(store, full_count / 2);
    kill(pid, SIGINT);
    int interrupted_rc = wait_exit(pid);
    end_session(pid);
    CHECK(interrupted_rc != 0);
    CHECK(!sanitizer_report(log));
    CHECK(store_counts(store, &count, &max_rowid));
    printf("interrupted after %ld of %ld records\n", count, full_count);
    CHECK(count < full_count);
    CHECK(calibrate(2, killed, true, NULL) == 0);
    CHECK(tables_identical(one, killed));
    CHECK(store_counts(store, &count, &max_rowid));
    CHECK(count == full_count);     // every evaluation once
    CHECK(max_rowid == full_count); // and none of the killed run's written again
    // A usage error under mpirun is said once (rank 0), not once per rank.
    char bad_log[600];
    snprintf(bad_log, sizeof bad_log, "%s/bad.log", dir);
    const char *bad[] = {DCTCAL_MPIEXEC, "-np",   "2",    "--oversubscribe", DCTCAL_BINARY, "calibrate",
                         problem,        "--out", killed, "--stage",         "x",           NULL};
    CHECK(wait_exit(spawn(bad, bad_log)) != 0);
    FILE *f = fopen(bad_log, "r");
    int said = 0;
    for (char line[1024]; f && fgets(line, sizeof line, f);) said += strstr(line, "unknown option --stage") != NULL;
    if (f) fclose(f);
    CHECK(said == 1);
    // Any other command would run once per rank into one --out: refused, said once.
    const char *other[] = {DCTCAL_MPIEXEC, "-np",  "2", "--oversubscribe", DCTCAL_BINARY, "optimize", problem,
                           "--out",        killed, NULL};
    CHECK(wait_exit(spawn(other, bad_log)) != 0);
    f = fopen(bad_log, "r");
    said = 0;
    for (char line[1024]; f && fgets(line, sizeof line, f);) said += strstr(line, "only 'calibrate' runs") != NULL;
    if (f) fclose(f);
    CHECK(said == 1);
    char cmd[600];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd) != 0) fprintf(stderr, "could not remove %s\n", dir);
    return check_report("test_mpi_calibrate");
}
