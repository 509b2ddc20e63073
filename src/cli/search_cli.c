// SPDX-License-Identifier: MIT
/// The search commands' shared set-up, batch runner and progress output (search_cli.h).
#include "search_cli.h"

#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "dctcal/fsutil.h"

static volatile sig_atomic_t interrupted = 0;

static void on_signal(int sig)
{
    (void)sig;
    interrupted = 1;
}

/// SIGINT/SIGTERM stop the batch before the next evaluation; what is done stays stored.
static void install_signal_handlers(void)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
}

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
    dct_evalstore_close(s->store);
    dct_model_destroy(s->model);
    dct_problem_free(s->problem);
    free(s->settings);
}

/// Loads the problem, reads the common options, opens the store. Returns an exit code.
int search_setup_open(const cli_args *a, const char *out_dir, search_setup *s)
{
    memset(s, 0, sizeof *s);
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
    snprintf(s->key, sizeof s->key, "%s-%s", s->problem->name, hash);
    s->fidelity = s->problem->calibration.fidelity == DCT_CALIB_FIDELITY_FULL ? DCT_FIDELITY_FULL : DCT_FIDELITY_FAST;
    const char *fid = cli_get(a, "fidelity");
    if (fid) {
        if (strcmp(fid, "full") == 0) s->fidelity = DCT_FIDELITY_FULL;
        else if (strcmp(fid, "fast") == 0) s->fidelity = DCT_FIDELITY_FAST;
        else {
            fprintf(stderr, "dctcal %s: --fidelity '%s': expected full or fast\n", a->command, fid);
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
    {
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
    }
    if (dct_mkdirs(out_dir) != DCT_OK) {
        fprintf(stderr, "dctcal %s: cannot create output folder '%s'\n", a->command, out_dir);
        return DCT_EXIT_FAILURE;
    }
    char store_path[4096];
    const char *sp = cli_get(a, "store");
    if (!sp) {
        sp = dct_path_join(store_path, sizeof store_path, out_dir, "evaluations.sqlite");
    }
    if (!s->resume && !cli_get(a, "store")) {
        // A fresh run starts from an empty default store (a stale one would feed --resume
        // later); a store the user names is never deleted.
        char aux[4200];
        unlink(sp);
        snprintf(aux, sizeof aux, "%s-wal", sp);
        unlink(aux);
        snprintf(aux, sizeof aux, "%s-shm", sp);
        unlink(aux);
    }
    dct_evalstore_def sd = dct_evalstore_def_default();
    char msg[512];
    if (dct_evalstore_open(sp, &sd, &s->store, msg, sizeof msg) != DCT_OK) {
        fprintf(stderr, "dctcal %s: evaluation store '%s': %s\n", a->command, sp, msg);
        return DCT_EXIT_FAILURE;
    }
    install_signal_handlers();
    return DCT_EXIT_OK;
}

/// Runs the batch with progress; returns an exit code.
int search_run_batch(const char *command, search_setup *s, dct_calib_task *tasks, size_t n, bool verify)
{
    progress_state ps = {s->quiet, isatty(STDERR_FILENO) != 0, command};
    dct_calib_batch b = {s->model, s->key, s->method, s->fidelity, s->threads, s->store, s->resume, verify,
                         on_progress, &ps, &interrupted, s->settings, s->setting_count};
    char msg[512];
    dct_status st = dct_calib_run_batch(&b, tasks, n, msg, sizeof msg);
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
    if (!cli_double(a, "life-km", &life)) return DCT_EXIT_USAGE;
    memset(pt, 0, sizeof *pt);
    pt->life_km = NAN;
    if (!isnan(life)) {
        if (stage || life < 0.0) {
            fprintf(stderr, "dctcal %s: give --stage or a --life-km >= 0, not both\n", a->command);
            return DCT_EXIT_USAGE;
        }
        pt->life_km = life;
        snprintf(pt->label, sizeof pt->label, "life_%.0fkm", life);
        return DCT_EXIT_OK;
    }
    dct_calib_point pts[CLI_MAX_POINTS];
    size_t n = dct_calib_points(s->problem, pts, CLI_MAX_POINTS);
    if (!stage) stage = pts[0].stage;
    for (size_t k = 0; k < n; ++k) {
        if (pts[k].stage[0] && strcmp(pts[k].stage, stage) == 0) {
            *pt = pts[k];
            return DCT_EXIT_OK;
        }
    }
    fprintf(stderr, "dctcal %s: --stage '%s': no such life stage in %s\n", a->command, stage, a->positional[0]);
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
