// SPDX-License-Identifier: MIT
/// The search commands' shared set-up, batch runner and progress output (search_cli.h).
#include "search_cli.h"

#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <errno.h>
#include <fcntl.h>
#include <sys/file.h>

#include "dctcal/fsutil.h"
#include "dctcal/interrupt.h"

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
            fprintf(stderr, "\r\033[K");
        }
        if (finished->status == DCT_OK && r->found) {
            if (finished->same_as >= 0) {
                fprintf(stderr, "%s %-16s rise %6.2f bar/s  max %5.2f bar  cost %.4f%s  (same friction as an earlier "
                                "point: its search, not re-run)\n",
                        ps->what, finished->point.label, r->best.x[0], r->best.x[1], r->best.cost,
                        r->feasible ? "" : " INFEASIBLE");
            } else {
                fprintf(stderr, "%s %-16s rise %6.2f bar/s  max %5.2f bar  cost %.4f%s  %zu evals (%zu cached)\n",
                        ps->what, finished->point.label, r->best.x[0], r->best.x[1], r->best.cost,
                        r->feasible ? "" : " INFEASIBLE", r->n_evals, r->n_cache_hits);
            }
        } else {
            fprintf(stderr, "%s %-16s failed: %s\n", ps->what, finished->point.label, finished->message);
        }
        return;
    }
    if (ps->tty) {
        int width = 30, filled = (int)(frac * width + 0.5);
        char bar[64];
        for (int i = 0; i < width; ++i) bar[i] = i < filled ? '#' : '-';
        bar[width] = '\0';
        fprintf(stderr, "\r\033[K[%s] %zu/%zu points  %zu evaluations  %s elapsed  ETA %s", bar, p->tasks_done,
                p->task_count, p->evaluations, el, eta);
        if (p->tasks_done == p->task_count) {
            fprintf(stderr, "\n");
        }
        fflush(stderr);
    }
}

/* ---- shared set-up ---- */

void search_setup_free(search_setup *s)
{
    // The store closes before its lock descriptor: closing any descriptor of the database
    // file would drop SQLite's own POSIX locks while it is open.
    dct_evalstore_close(s->store);
    if (s->store_lock_fd >= 0) close(s->store_lock_fd);
    if (s->out_lock_fd >= 0) close(s->out_lock_fd);
    free(s->points);
    dct_model_destroy(s->model);
    dct_problem_free(s->problem);
    free(s->settings);
}

/// --fidelity, --threads, --method, --set: the search set-up every command shares.
static int read_search_options(const cli_args *a, search_setup *s)
{
    s->fidelity = s->problem->calibration.fidelity == DCT_CALIB_FIDELITY_FULL ? DCT_FIDELITY_FULL : DCT_FIDELITY_FAST;
    const char *fid = cli_get(a, "fidelity");
    if (fid) {
        if (strcmp(fid, "full") == 0) s->fidelity = DCT_FIDELITY_FULL;
        else if (strcmp(fid, "fast") == 0) s->fidelity = DCT_FIDELITY_FAST;
        else {
            fprintf(stderr, "dctcal %s: --fidelity '%s': expected full or fast\n", a->command, cli_shown(fid));
            return DCT_EXIT_USAGE;
        }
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
    sp.lower[0] = s->problem->shift->rise_rate_bar_per_s.min;
    sp.upper[0] = s->problem->shift->rise_rate_bar_per_s.max;
    sp.lower[1] = s->problem->shift->max_pressure_bar.min;
    sp.upper[1] = s->problem->shift->max_pressure_bar.max;
    sp.objective = dct_calib_evaluate;
    if (dct_calib_search_def(s->problem, s->method, &def, msg, sizeof msg) != DCT_OK ||
        dct_calib_apply_settings(&def, s->settings, s->setting_count, msg, sizeof msg) != DCT_OK ||
        dct_search_def_validate(&def, &sp, msg, sizeof msg) != DCT_OK) {
        fprintf(stderr, "dctcal %s: %s%s: %s\n", a->command, s->method ? "--method " : "search set-up",
                s->method ? s->method : "", msg);
        return DCT_EXIT_USAGE;
    }
    return DCT_EXIT_OK;
}

int search_setup_load(const cli_args *a, const char *out_dir, search_setup *s)
{
    memset(s, 0, sizeof *s);
    s->out_lock_fd = s->store_lock_fd = -1;
    const char *store = cli_get(a, "store");
    if (!out_dir[0] || (store && !store[0])) {
        fprintf(stderr, "dctcal %s: %s '': expected a path\n", a->command, out_dir[0] ? "--store" : "--out");
        return DCT_EXIT_USAGE;
    }
    int rc = cli_load_problem(a->positional[0], &s->problem, &s->model);
    if (rc != DCT_EXIT_OK) {
        return rc;
    }
    if (!s->problem->shift) {
        fprintf(stderr, "dctcal %s: %s has no shift section: nothing to calibrate\n", a->command, a->positional[0]);
        return DCT_EXIT_INPUT;
    }
    char hash[17];
    if (dct_calib_file_hash(a->positional[0], hash) != DCT_OK) {
        fprintf(stderr, "dctcal %s: cannot read %s\n", a->command, a->positional[0]);
        return DCT_EXIT_INPUT;
    }
    if (strchr(s->problem->name, '|')) {
        fprintf(stderr, "dctcal %s: %s: key 'name': value '%s': expected a name without '|' (it separates the "
                        "fields of the evaluation store's keys)\n", a->command, a->positional[0], s->problem->name);
        return DCT_EXIT_INPUT;
    }
    snprintf(s->key, sizeof s->key, "%s-%s", s->problem->name, hash);
    char msg[512];
    if (dct_calib_points(s->problem, &s->points, &s->point_count) != DCT_OK) {
        fprintf(stderr, "dctcal %s: out of memory\n", a->command);
        return DCT_EXIT_FAILURE;
    }
    if (dct_calib_points_check(s->problem, a->positional[0], s->points, s->point_count, msg, sizeof msg) != DCT_OK) {
        fprintf(stderr, "dctcal %s: %s\n", a->command, msg);
        return DCT_EXIT_INPUT;
    }
    return read_search_options(a, s);
}

/// An exclusive lock that the kernel drops when the process ends, SIGKILL included, so a
/// killed run never blocks --resume. Returns the descriptor, or -1 with a message printed.
static int take_lock(const char *command, const char *path, bool directory, const char *what)
{
    int fd = directory ? open(path, O_RDONLY | O_DIRECTORY | O_CLOEXEC)
                       : open(path, O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) {
        fprintf(stderr, "dctcal %s: %s '%s': cannot open: %s\n", command, what, path, strerror(errno));
        return -1;
    }
    if (flock(fd, LOCK_EX | LOCK_NB) != 0) {
        if (errno == EWOULDBLOCK) {
            fprintf(stderr, "dctcal %s: %s '%s' is in use by another dctcal run; wait for it to finish or choose "
                            "another --out / --store\n", command, what, path);
        } else {
            fprintf(stderr, "dctcal %s: %s '%s': cannot lock: %s\n", command, what, path, strerror(errno));
        }
        close(fd);
        return -1;
    }
    return fd;
}

/// Writes and removes a 4 KiB file in dir, so that a full or read-only disk stops the run
/// before the search, not after it.
static bool folder_writable(const char *dir, char *why, size_t why_size)
{
    char path[4200];
    // The folder is locked: no other run uses this name; a killed run's leftover is reused.
    dct_path_join(path, sizeof path, dir, ".dctcal-write-check");
    int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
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

/// A fresh run starts from an empty default store (a stale one would feed --resume later):
/// emptied in place, under the lock, so the locked file stays the store.
static bool reset_store(int fd, const char *path)
{
    char aux[4200];
    snprintf(aux, sizeof aux, "%s-wal", path);
    unlink(aux);
    snprintf(aux, sizeof aux, "%s-shm", path);
    unlink(aux);
    return ftruncate(fd, 0) == 0;
}

int search_setup_open_store(const cli_args *a, const char *out_dir, search_setup *s)
{
    char why[256];
    if (dct_mkdirs(out_dir) != DCT_OK) {
        fprintf(stderr, "dctcal %s: cannot create output folder '%s'\n", a->command, out_dir);
        return DCT_EXIT_FAILURE;
    }
    s->out_lock_fd = take_lock(a->command, out_dir, true, "output folder");
    if (s->out_lock_fd < 0) return DCT_EXIT_FAILURE;
    if (!folder_writable(out_dir, why, sizeof why)) {
        fprintf(stderr, "dctcal %s: output folder '%s' is not writable: %s\n", a->command, out_dir, why);
        return DCT_EXIT_FAILURE;
    }
    char store_path[4096];
    const char *sp = cli_get(a, "store");
    if (!sp) {
        sp = dct_path_join(store_path, sizeof store_path, out_dir, "evaluations.sqlite");
    }
    // Taken before the store is emptied or opened: a second run never touches a live store.
    s->store_lock_fd = take_lock(a->command, sp, false, "evaluation store");
    if (s->store_lock_fd < 0) return DCT_EXIT_FAILURE;
    // A store the user names is never emptied.
    if (!s->resume && !cli_get(a, "store") && !reset_store(s->store_lock_fd, sp)) {
        fprintf(stderr, "dctcal %s: evaluation store '%s': cannot empty it: %s\n", a->command, sp, strerror(errno));
        return DCT_EXIT_FAILURE;
    }
    dct_evalstore_def sd = dct_evalstore_def_default();
    char msg[512];
    if (dct_evalstore_open(sp, &sd, &s->store, msg, sizeof msg) != DCT_OK) {
        fprintf(stderr, "dctcal %s: evaluation store '%s': %s\n", a->command, sp, msg);
        return DCT_EXIT_FAILURE;
    }
    return DCT_EXIT_OK;
}

/// Runs the batch with progress; returns an exit code.
int search_run_batch(const char *command, search_setup *s, dct_calib_task *tasks, size_t n, bool verify)
{
    progress_state ps = {s->quiet, isatty(STDERR_FILENO) != 0, command};
    dct_calib_batch b = {s->model, s->key, s->method, s->fidelity, s->threads, s->store, s->resume, verify,
                         on_progress, &ps, dct_interrupt_flag(), s->settings, s->setting_count};
    char msg[512];
    // SIGINT/SIGTERM stop the batch before the next evaluation; what is done stays stored
    // (dctcal/interrupt.h).
    dct_interrupt_defer(true);
    dct_status st = dct_calib_run_batch(&b, tasks, n, msg, sizeof msg);
    dct_interrupt_defer(false);
    if (st == DCT_ERR_TIMEOUT) {
        fprintf(stderr, "dctcal %s: %s\n", command, msg);
        return DCT_EXIT_FAILURE;
    }
    if (st != DCT_OK) {
        fprintf(stderr, "dctcal %s: %s\n", command, msg);
        return DCT_EXIT_FAILURE;
    }
    return DCT_EXIT_OK;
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
            fprintf(stderr, "dctcal %s: give --stage or --life-km, not both\n", a->command);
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
    fprintf(stderr, "dctcal %s: --stage '%s': no such life stage in %s\n", a->command, cli_shown(stage),
            a->positional[0]);
    return DCT_EXIT_USAGE;
}

dct_status write_trials_csv(const char *path, const dct_search_result *r)
{
    dct_atomic_file f;
    if (dct_atomic_open(&f, path) != DCT_OK) return DCT_ERR_IO;
    fprintf(f.fp, "index,phase,cache_hit,rise_rate_bar_per_s,max_pressure_bar,cost,smooth_cost,g_friction_loss_J,"
                  "g_shift_time_s,feasible,hub_speed_std_rpm,stick_slip_count,friction_loss_J,shift_time_s,status,reason\n");
    for (size_t i = 0; i < r->n_trials; ++i) {
        const dct_search_trial *t = &r->trials[i];
        const dct_eval *e = &t->eval;
        char reason[DCT_EVAL_REASON_MAX];
        snprintf(reason, sizeof reason, "%s", e->reason);
        for (char *c = reason; *c; ++c) if (*c == ',' || *c == '"' || *c == '\n') *c = ' ';
        fprintf(f.fp, "%zu,%s,%d,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%d,%.10g,%u,%.10g,%.10g,%s,%s\n", i,
                dct_search_phase_name(t->phase), t->cache_hit ? 1 : 0, e->x[0], e->x[1], e->cost, e->smooth_cost,
                e->g[0], e->g[1], e->feasible ? 1 : 0, e->hub_speed_std_rpm, e->stick_slip_count, e->friction_loss_j,
                e->shift_time_s, dct_status_name(e->status), reason);
    }
    return dct_atomic_commit(&f);
}
