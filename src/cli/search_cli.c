// SPDX-License-Identifier: MIT
/// The search commands' shared set-up, batch runner and progress output (search_cli.h).
#include "cli/search_cli.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include "dctcal/fsutil.h"
#include "dctcal/interrupt.h"
#include "dctcal/outputs.h"

/* ---- progress ---- */

typedef struct progress_state {
    bool quiet;
    bool tty;
    const char *what;
} progress_state;

static void fmt_time(char *buf, size_t size, double s)
{
    if (!isfinite(s) || s < 0) {
        snprintf(buf, size, "--:--");
        return;
    }
    int t = s > 359999.0 ? 359999 : (int)(s + 0.5);
    snprintf(buf, size, "%02d:%02d", (t / 60) % 6000, t % 60);
}

static void on_progress(void *user, const dct_calib_progress *p, const dct_calib_task *finished)
{
    progress_state *ps = user;
    if (ps->quiet) {
        return;
    }
    char el[16], eta[16];
    double frac = p->expected_evaluations ? (double)p->evaluations / (double)p->expected_evaluations : 0.0;
    if (p->task_count) {
        frac = fmax(frac, (double)p->tasks_done / (double)p->task_count);
    }
    fmt_time(el, sizeof el, p->elapsed_s);
    fmt_time(eta, sizeof eta, frac > 0.02 ? p->elapsed_s * (1.0 - frac) / frac : NAN);
    if (finished) {
        const dct_search_result *r = &finished->search;
        if (ps->tty) {
            fputs("\r\033[K", stderr); // our own: clear the progress line
        }
        if (finished->status == DCT_OK && r->found) {
            if (finished->same_as >= 0) {
                cli_error("%s %-16s rise %6.2f bar/s  max %5.2f bar  cost %.4f%s  (same friction as an earlier "
                          "point: its search, not re-run)\n",
                          ps->what, finished->point.label, r->best.x[0], r->best.x[1], r->best.cost,
                          r->feasible ? "" : " INFEASIBLE");
            } else {
                cli_error("%s %-16s rise %6.2f bar/s  max %5.2f bar  cost %.4f%s  %zu evals (%zu cached)\n", ps->what,
                          finished->point.label, r->best.x[0], r->best.x[1], r->best.cost,
                          r->feasible ? "" : " INFEASIBLE", r->n_evals, r->n_cache_hits);
            }
        } else {
            // a search whose every simulation failed has no message of its own
            const char *why = finished->message[0]         ? finished->message
                              : finished->status != DCT_OK ? dct_status_name(finished->status)
                                                           : "no simulation of its search succeeded (status of each: "
                                                             "dctcal simulate at that point)";
            cli_error("%s %-16s failed: %s\n", ps->what, finished->point.label, why);
        }
        return;
    }
    if (ps->tty) {
        int width = 30, filled = (int)(frac * width + 0.5);
        char bar[64];
        for (int i = 0; i < width; ++i) bar[i] = i < filled ? '#' : '-';
        bar[width] = '\0';
        fputs("\r\033[K", stderr); // our own: redraw the progress line in place
        cli_error("[%s] %zu/%zu points  %zu evaluations  %s elapsed  ETA %s", bar, p->tasks_done, p->task_count,
                  p->evaluations, el, eta);
        if (p->tasks_done == p->task_count) {
            cli_error("\n");
        }
        fflush(stderr);
    }
}

/* ---- shared set-up ---- */

/// A run that stopped before its batch: the store file it created and the folders it made
/// go (under the parent lock, see dctcal/outputs.h); nothing that existed before is touched.
static void remove_unused(search_setup *s)
{
    if (s->keep || (!s->store_created && !s->created[0])) return;
    char err[256], aux[DCT_PATH_MAX + 8];
    int parent_fd = dct_outputs_lock_parent(s->out_dir, NULL, 0, err, sizeof err);
    if (s->store_created) unlink(s->store_path);
    if (s->store_created && s->store_opened) {
        const char *suffix[2] = {"-wal", "-shm"};
        for (int i = 0; i < 2; ++i) {
            snprintf(aux, sizeof aux, "%s%s", s->store_path, suffix[i]);
            unlink(aux);
        }
    }
    dct_outputs_remove_created(s->out_dir, s->created);
    if (parent_fd >= 0) close(parent_fd);
}

void search_setup_free(search_setup *s)
{
    // The store closes before its lock descriptor: closing any descriptor of the database
    // file would drop SQLite's own POSIX locks while it is open.
    dct_evalstore_close(s->store);
    s->store = NULL;
    remove_unused(s); // while the store lock is held: no other run has it open
    if (s->store_lock_fd >= 0) close(s->store_lock_fd);
    free(s->points);
    dct_model_destroy(s->model);
    dct_problem_free(s->problem);
    free(s->settings);
}

/// --fidelity, --threads, --method, --set: the search set-up every command shares.
static int read_search_options(const cli_args *a, search_setup *s)
{
    s->fidelity = s->problem->calibration.fidelity == DCT_CALIB_FIDELITY_FULL ? DCT_FIDELITY_FULL : DCT_FIDELITY_FAST;
    if (!cli_fidelity(a, &s->fidelity)) {
        return DCT_EXIT_USAGE;
    }
    long n_cpu = sysconf(_SC_NPROCESSORS_ONLN);
    s->threads = n_cpu > 0 ? (unsigned)n_cpu : 1;
    if (!cli_unsigned(a, "threads", 1, 64, &s->threads)) {
        return DCT_EXIT_USAGE;
    }
    s->method = cli_get(a, "method");
    s->resume = cli_flag(a, "resume");
    s->quiet = cli_flag(a, "quiet");
    if (!cli_get_all(a, "set", &s->settings, &s->setting_count)) {
        return DCT_EXIT_FAILURE;
    }
    dct_search_def def;
    char msg[256];
    dct_search_problem sp = dct_search_problem_default();
    dct_calib_search_bounds(s->problem, sp.lower, sp.upper);
    sp.objective = dct_calib_evaluate;
    if (dct_calib_search_def(s->problem, s->method, s->fidelity, &def, msg, sizeof msg) != DCT_OK ||
        dct_calib_apply_settings(&def, s->settings, s->setting_count, msg, sizeof msg) != DCT_OK ||
        dct_search_def_validate(&def, &sp, msg, sizeof msg) != DCT_OK) {
        cli_error("dctcal %s: %s%s: %s\n", a->command, s->method ? "--method " : "search set-up",
                  s->method ? s->method : "", cli_path_shown(msg)); // a --set value may hold a newline
        return DCT_EXIT_USAGE;
    }
    return DCT_EXIT_OK;
}

/// SQLite's unix VFS takes a store path of at most STORE_PATH_MAX characters once made
/// absolute (it refuses a longer one only when the store is opened, after the folder is made).
#define STORE_PATH_MAX 512

static bool store_path_fits(const cli_args *a, const char *out_dir, const char *store)
{
    char cwd[DCT_PATH_MAX] = "";
    size_t len = store ? strlen(store) : strlen(out_dir) + strlen("/evaluations.sqlite");
    if ((store ? store[0] : out_dir[0]) != '/') {
        len += (getcwd(cwd, sizeof cwd) ? strlen(cwd) : sizeof cwd) + 1;
    }
    if (len <= STORE_PATH_MAX) return true;
    cli_error("dctcal %s: %s '%.200s%s': the evaluation store path would be %zu characters (absolute); SQLite "
              "takes at most %d: choose a shorter %s\n",
              a->command, store ? "--store" : "--out", store ? store : out_dir,
              strlen(store ? store : out_dir) > 200 ? "..." : "", len, STORE_PATH_MAX,
              store ? "--store" : "--out or give --store");
    return false;
}

int search_setup_load(const cli_args *a, const char *out_dir, search_setup *s)
{
    memset(s, 0, sizeof *s);
    s->store_lock_fd = -1;
    const char *store = cli_get(a, "store");
    char why[512];
    if (!dct_outputs_check_dir(out_dir, why, sizeof why)) {
        cli_error("dctcal %s: %s\n", a->command, why);
        return DCT_EXIT_USAGE;
    }
    snprintf(s->out_dir, sizeof s->out_dir, "%s", out_dir); // fits: checked above
    if (store && (!store[0] || strlen(store) >= sizeof s->store_path)) {
        cli_error("dctcal %s: --store '%.200s': expected a path of 1 to %zu characters\n", a->command, store,
                  sizeof s->store_path - 1);
        return DCT_EXIT_USAGE;
    }
    if (!store_path_fits(a, out_dir, store)) {
        return DCT_EXIT_USAGE;
    }
    int rc = cli_load_problem_control(a, a->positional[0], &s->problem, &s->model);
    if (rc != DCT_EXIT_OK) {
        return rc;
    }
    if (!s->problem->shift) {
        cli_error("dctcal %s: %s has no shift section: nothing to calibrate\n", a->command, a->positional[0]);
        return DCT_EXIT_INPUT;
    }
    char hash[17]; // of the bytes the problem was loaded from, not a second read
    dct_calib_bytes_hash(s->problem->source_bytes, s->problem->source_length, hash);
    if (strchr(s->problem->name, '|')) {
        cli_error("dctcal %s: %s: key 'name': value '%s': expected a name without '|' (it separates the "
                  "fields of the evaluation store's keys)\n",
                  a->command, a->positional[0], s->problem->name);
        return DCT_EXIT_INPUT;
    }
    // A mode given on the command line is not in the file's hash: it goes into the store key.
    const char *mode = cli_get(a, "shift-control");
    snprintf(s->key, sizeof s->key, "%s-%s%s%s", s->problem->name, hash, mode ? "-" : "", mode ? mode : "");
    char msg[512];
    if (dct_calib_points(s->problem, &s->points, &s->point_count) != DCT_OK) {
        cli_error("dctcal %s: out of memory\n", a->command);
        return DCT_EXIT_FAILURE;
    }
    if (dct_calib_points_check(s->problem, a->positional[0], s->points, s->point_count, msg, sizeof msg) != DCT_OK) {
        cli_error("dctcal %s: %s\n", a->command, msg);
        return DCT_EXIT_INPUT;
    }
    return read_search_options(a, s);
}

/// The store file, opened without following a symbolic link (created when missing: *created
/// says so), and locked exclusively; the kernel drops the lock when the process ends,
/// SIGKILL included, so a killed run never blocks --resume. Returns the descriptor, or -1
/// with a message printed.
static int take_store_lock(const char *command, const char *path, bool *created)
{
    *created = false;
    int fd = open(path, O_RDWR | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
    if (fd >= 0) {
        *created = true;
    } else if (errno == EEXIST) {
        fd = open(path, O_RDWR | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC);
    }
    struct stat st;
    if (fd < 0 || fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        bool link = fd < 0 && errno == ELOOP;
        cli_error("dctcal %s: evaluation store '%s': %s\n", command, cli_path_shown(path),
                  link     ? "is a symbolic link: refused (a store is never written through a link)"
                  : fd < 0 ? strerror(errno)
                           : "is not a regular file: refused");
        if (fd >= 0) close(fd);
        return -1;
    }
    if (flock(fd, LOCK_EX | LOCK_NB) != 0) {
        if (errno == EWOULDBLOCK) {
            cli_error("dctcal %s: evaluation store '%s' is in use by another dctcal run; wait for it to finish "
                      "or choose another --out / --store\n",
                      command, cli_path_shown(path));
        } else {
            cli_error("dctcal %s: evaluation store '%s': cannot lock: %s\n", command, cli_path_shown(path),
                      strerror(errno));
        }
        close(fd);
        return -1;
    }
    return fd;
}

/// SQLite opens PATH-wal and PATH-shm itself: each must be a plain file or absent, never a
/// symbolic link that would make SQLite write elsewhere.
static bool store_companions_safe(const char *command, const char *path)
{
    const char *suffix[2] = {"-wal", "-shm"};
    for (int i = 0; i < 2; ++i) {
        char aux[DCT_PATH_MAX + 8];
        snprintf(aux, sizeof aux, "%s%s", path, suffix[i]);
        struct stat st;
        if (lstat(aux, &st) == 0 && !S_ISREG(st.st_mode)) {
            cli_error("dctcal %s: evaluation store file '%s' is %s: refused\n", command, aux,
                      S_ISLNK(st.st_mode) ? "a symbolic link" : "not a regular file");
            return false;
        }
    }
    return true;
}

/// Writes and removes a 4 KiB file of a fresh name in dir (O_EXCL: never through a link), so
/// that a full or read-only disk stops the run before the search, not after it.
static bool folder_writable(const char *dir, char *why, size_t why_size)
{
    char path[DCT_PATH_MAX];
    if (!dct_path_fits(dct_path_join(path, sizeof path, dir, ".dctcal-write-check.XXXXXX"))) {
        snprintf(why, why_size, "%s", strerror(ENAMETOOLONG));
        return false;
    }
    int fd = mkstemp(path);
    if (fd < 0) {
        snprintf(why, why_size, "%s", strerror(errno));
        return false;
    }
    static const char block[4096];
    ssize_t w = write(fd, block, sizeof block);
    int err = w == (ssize_t)sizeof block ? 0 : w < 0 ? errno : ENOSPC;
    if (close(fd) != 0 && err == 0) err = errno;
    unlink(path);
    if (err) snprintf(why, why_size, "%s", strerror(err));
    return err == 0;
}

/// Whether another process has the store open in SQLite: SQLite's unix VFS holds POSIX locks on
/// the bytes from 0x40000000 (PENDING, RESERVED, then 510 SHARED bytes), and a WAL connection
/// keeps a SHARED one while it is open. F_GETLK reports another process's lock only.
static bool store_open_elsewhere(int fd)
{
    struct flock probe = {.l_type = F_WRLCK, .l_whence = SEEK_SET, .l_start = 0x40000000, .l_len = 512};
    return fcntl(fd, F_GETLK, &probe) == 0 && probe.l_type != F_UNLCK;
}

/// A fresh run starts from an empty default store (a stale one would feed --resume later):
/// emptied in place, under the lock, so the locked file stays the store. unlink removes a
/// -wal or -shm link itself, never its target.
static bool reset_store(int fd, const char *path)
{
    char aux[DCT_PATH_MAX + 8];
    snprintf(aux, sizeof aux, "%s-wal", path);
    unlink(aux);
    snprintf(aux, sizeof aux, "%s-shm", path);
    unlink(aux);
    return ftruncate(fd, 0) == 0;
}

/// out_dir is created under the parent lock (dctcal/outputs.h), so that no other run's
/// clean-up removes it between its creation and the store's.
static int create_out_dir(const cli_args *a, search_setup *s)
{
    char err[512], made[DCT_PATH_MAX];
    int parent_fd = dct_outputs_lock_parent(s->out_dir, s->created, sizeof s->created, err, sizeof err);
    if (parent_fd < 0) {
        cli_error("dctcal %s: %s\n", a->command, err);
        return DCT_EXIT_FAILURE;
    }
    int rc = DCT_EXIT_OK;
    if (dct_mkdirs_noting(s->out_dir, made, sizeof made) != DCT_OK) {
        cli_error("dctcal %s: cannot create output folder '%s' (%s)\n", a->command, cli_path_shown(s->out_dir),
                  strerror(errno));
        rc = DCT_EXIT_FAILURE;
    }
    if (!s->created[0]) snprintf(s->created, sizeof s->created, "%s", made);
    const char *sp = cli_get(a, "store");
    bool own_store = !sp;
    if (rc == DCT_EXIT_OK && own_store &&
        !dct_path_fits(dct_path_join(s->store_path, sizeof s->store_path, s->out_dir, "evaluations.sqlite"))) {
        cli_error("dctcal %s: --out '%s': too long for the store path\n", a->command, cli_path_shown(s->out_dir));
        rc = DCT_EXIT_FAILURE;
    }
    if (!own_store) snprintf(s->store_path, sizeof s->store_path, "%s", sp); // fits: checked at load
    // A fresh run empties DIR/evaluations.sqlite in place: never an input of the run.
    static const char *const store_files[] = {"evaluations.sqlite", "evaluations.sqlite-wal", "evaluations.sqlite-shm",
                                              NULL};
    if (rc == DCT_EXIT_OK && own_store) rc = cli_results_clear_of_inputs(a->command, s->out_dir, NULL, store_files);
    // Taken before the store is emptied or opened: a second run never touches a live store.
    if (rc == DCT_EXIT_OK) {
        s->store_lock_fd = take_store_lock(a->command, s->store_path, &s->store_created);
        if (s->store_lock_fd < 0) rc = DCT_EXIT_FAILURE;
    }
    close(parent_fd);
    return rc;
}

int search_setup_open_store(const cli_args *a, const char *out_dir, search_setup *s)
{
    (void)out_dir; // kept by search_setup_load
    char why[256];
    int rc = create_out_dir(a, s);
    if (rc != DCT_EXIT_OK) return rc;
    if (!folder_writable(s->out_dir, why, sizeof why)) {
        cli_error("dctcal %s: output folder '%s' is not writable: %s\n", a->command, cli_path_shown(s->out_dir), why);
        return DCT_EXIT_FAILURE;
    }
    const char *sp = s->store_path;
    // A store the user names is never emptied.
    if (!s->resume && !cli_get(a, "store") && store_open_elsewhere(s->store_lock_fd)) {
        // Emptied now, its evaluations would be lost and the open below fail on the lock anyway.
        cli_error("dctcal %s: evaluation store '%s' is open in another program (an SQLite lock is held on it): "
                  "nothing emptied; close it, or give another --out or --store\n",
                  a->command, cli_path_shown(sp));
        return DCT_EXIT_FAILURE;
    }
    if (!s->resume && !cli_get(a, "store") && !reset_store(s->store_lock_fd, sp)) {
        cli_error("dctcal %s: evaluation store '%s': cannot empty it: %s\n", a->command, sp, strerror(errno));
        return DCT_EXIT_FAILURE;
    }
    if (!store_companions_safe(a->command, sp)) return DCT_EXIT_FAILURE;
    dct_evalstore_def sd = dct_evalstore_def_default();
    char msg[512];
    s->store_opened = true;
    if (dct_evalstore_open(sp, &sd, &s->store, msg, sizeof msg) != DCT_OK) {
        cli_error("dctcal %s: %s\n", a->command, msg); // the message names the store
        return DCT_EXIT_FAILURE;
    }
    // The store and its journal are what --resume reads: no result may replace them (a --store
    // named like a result file, e.g. DIR/result.json, was renamed over while open).
    dct_outputs_protect_store(sp);
    return DCT_EXIT_OK;
}

dct_calib_batch search_batch(const search_setup *s)
{
    return (dct_calib_batch){.problem = s->problem,
                             .model = s->model,
                             .problem_key = s->key,
                             .method = s->method,
                             .fidelity = s->fidelity,
                             .threads = s->threads,
                             .store = s->store,
                             .resume = s->resume,
                             .interrupt = dct_interrupt_flag(),
                             .settings = s->settings,
                             .setting_count = s->setting_count,
                             .stored_step = {s->stored_step[0], s->stored_step[1]}};
}

/// Runs the batch with progress; returns an exit code.
int search_run_batch(const char *command, search_setup *s, dct_calib_task *tasks, size_t n, bool verify)
{
    progress_state ps = {s->quiet, isatty(STDERR_FILENO) != 0, command};
    dct_calib_batch b = search_batch(s);
    b.verify_full = verify;
    b.progress = on_progress;
    b.progress_user = &ps;
    char msg[512];
    s->keep = true; // from now on the store holds evaluations worth a --resume
    // SIGINT/SIGTERM stop the batch before the next evaluation; what is done stays stored
    // (dctcal/interrupt.h).
    dct_interrupt_defer(true);
    dct_status st = (s->run_batch ? s->run_batch : dct_calib_run_batch)(&b, tasks, n, msg, sizeof msg);
    dct_interrupt_defer(false);
    if (st == DCT_ERR_TIMEOUT) {
        cli_error("dctcal %s: %s\n", command, msg);
        return DCT_EXIT_FAILURE;
    }
    if (st != DCT_OK) {
        cli_error("dctcal %s: %s\n", command, msg);
        return DCT_EXIT_FAILURE;
    }
    return DCT_EXIT_OK;
}

int search_smooth_maps(const char *command, search_setup *s, const dct_calib_task *tasks, const size_t *life,
                       size_t levels, size_t n_life, const size_t *stages, size_t n_stage, dct_calib_map_entry *out,
                       dct_calib_map_entry *stage_out, size_t *rechecks)
{
    dct_calib_batch b = search_batch(s);
    char msg[512];
    if (!s->quiet) {
        cli_error("dctcal %s: smoothing the maps: re-simulating the neighbours' optima at each life entry\n", command);
    }
    dct_interrupt_defer(true);
    dct_status st = dct_calib_smooth_maps(&b, tasks, life, levels, n_life, stages, n_stage, out, stage_out, rechecks,
                                          msg, sizeof msg);
    dct_interrupt_defer(false);
    if (st != DCT_OK) {
        cli_error("dctcal %s: %s\n", command, msg);
        return DCT_EXIT_FAILURE;
    }
    return DCT_EXIT_OK;
}

int search_stage_and_run(const char *command, const char *out, search_setup *s, dct_outputs *outs,
                         dct_calib_task *tasks, size_t n, bool verify)
{
    char err[512];
    memset(outs, 0, sizeof *outs);
    if (dct_outputs_begin(outs, out, err, sizeof err) != DCT_OK) {
        cli_error("dctcal %s: %s\n", command, err);
        return DCT_EXIT_FAILURE;
    }
    return search_run_batch(command, s, tasks, n, verify);
}

const char *fidelity_label(dct_fidelity f)
{
    return f == DCT_FIDELITY_FULL ? "full" : "fast";
}

int search_single_point(const cli_args *a, search_setup *s, dct_calib_point *pt)
{
    const char *stage = cli_get(a, "stage");
    double life = NAN;
    if (!cli_double_in(a, "life-km", 0.0, CLI_MAX_LIFE_KM, "km", &life)) return DCT_EXIT_USAGE;
    if (cli_get(a, "life-km")) {
        if (stage) {
            cli_error("dctcal %s: give --stage or --life-km, not both\n", a->command);
            return DCT_EXIT_USAGE;
        }
        dct_calib_life_point(life, pt);
        return DCT_EXIT_OK;
    }
    for (size_t k = 0; k < s->point_count; ++k) {
        const dct_calib_point *p = &s->points[k];
        if (p->stage[0] && (!stage || strcmp(p->stage, stage) == 0)) {
            *pt = *p;
            return DCT_EXIT_OK;
        }
    }
    char names[512];
    cli_stage_names(s->problem, names, sizeof names);
    cli_error("dctcal %s: --stage '%s': no such life stage in %s: expected one of %s\n", a->command, cli_shown(stage),
              cli_shown(a->positional[0]), names);
    return DCT_EXIT_USAGE;
}

dct_status write_trials_csv(const char *path, const dct_search_result *r)
{
    dct_atomic_file f;
    if (dct_atomic_open(&f, path) != DCT_OK) return DCT_ERR_IO;
    fprintf(f.fp,
            "index,phase,cache_hit,rise_rate_bar_per_s,max_pressure_bar,cost,smooth_cost,g_friction_loss_J,"
            "g_shift_time_s,feasible,hub_speed_std_rpm,stick_slip_count,friction_loss_J,shift_time_s,status,reason\n");
    for (size_t i = 0; i < r->n_trials; ++i) {
        const dct_search_trial *t = &r->trials[i];
        const dct_eval *e = &t->eval;
        char reason[DCT_EVAL_REASON_MAX];
        snprintf(reason, sizeof reason, "%s", e->reason);
        for (char *c = reason; *c; ++c)
            if (*c == ',' || *c == '"' || *c == '\n') *c = ' ';
        fprintf(f.fp, "%zu,%s,%d,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%d,%.10g,%u,%.10g,%.10g,%s,%s\n", i,
                dct_search_phase_name(t->phase), t->cache_hit ? 1 : 0, e->x[0], e->x[1], e->cost, e->smooth_cost,
                e->g[0], e->g[1], e->feasible ? 1 : 0, e->hub_speed_std_rpm, e->stick_slip_count, e->friction_loss_j,
                e->shift_time_s, dct_status_name(e->status), reason);
    }
    return dct_atomic_commit(&f);
}

bool search_setup_def(const search_setup *s, const char *method, dct_search_def *def)
{
    char msg[256];
    return dct_calib_search_def(s->problem, method, s->fidelity, def, msg, sizeof msg) == DCT_OK &&
           dct_calib_apply_settings(def, s->settings, s->setting_count, msg, sizeof msg) == DCT_OK;
}
