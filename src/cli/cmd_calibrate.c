// SPDX-License-Identifier: MIT
/// dctcal calibrate / optimize / sweep: the search commands.
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli.h"
#include "dctcal/calibrate.h"
#include "dctcal/evalstore.h"
#include "dctcal/fsutil.h"
#include "dctcal/plot.h"
#include "dctcal/tables.h"

#ifndef DCTCAL_GIT_REVISION
#define DCTCAL_GIT_REVISION "unknown"
#endif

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

typedef struct search_setup {
    dct_problem *problem;
    dct_model *model;
    char key[160];              ///< problem name + content hash: the store key
    dct_fidelity fidelity;
    unsigned threads;
    const char *method;
    bool resume, quiet;
    dct_evalstore *store;
} search_setup;

static void setup_free(search_setup *s)
{
    dct_evalstore_close(s->store);
    dct_model_destroy(s->model);
    dct_problem_free(s->problem);
}

/// Loads the problem, reads the common options, opens the store. Returns an exit code.
static int setup_open(const cli_args *a, const char *out_dir, search_setup *s)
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
    const char *th = cli_get(a, "threads");
    if (th) {
        char *end;
        long v = strtol(th, &end, 10);
        if (*end || v < 1 || v > 64) {
            fprintf(stderr, "dctcal %s: --threads '%s': expected 1..64\n", a->command, th);
            return DCT_EXIT_USAGE;
        }
        s->threads = (unsigned)v;
    }
    s->method = cli_get(a, "method");
    s->resume = cli_flag(a, "resume");
    s->quiet = cli_flag(a, "quiet");
    if (s->method) {
        dct_search_def def;
        char msg[256];
        dct_search_problem sp = dct_search_problem_default();
        sp.lower[0] = s->problem->shift->rise_rate_bar_per_s.min;
        sp.upper[0] = s->problem->shift->rise_rate_bar_per_s.max;
        sp.lower[1] = s->problem->shift->max_pressure_bar.min;
        sp.upper[1] = s->problem->shift->max_pressure_bar.max;
        sp.objective = dct_calib_evaluate;
        if (dct_calib_search_def(s->problem, s->method, &def, msg, sizeof msg) != DCT_OK ||
            dct_search_def_validate(&def, &sp, msg, sizeof msg) != DCT_OK) {
            fprintf(stderr, "dctcal %s: --method %s: %s\n", a->command, s->method, msg);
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
static int run_batch(const char *command, search_setup *s, dct_calib_task *tasks, size_t n, bool verify)
{
    progress_state ps = {s->quiet, isatty(STDERR_FILENO) != 0, command};
    dct_calib_batch b = {s->model, s->key, s->method, s->fidelity, s->threads, s->store, s->resume, verify,
                         on_progress, &ps, &interrupted};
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

static const char *fid_name(dct_fidelity f)
{
    return f == DCT_FIDELITY_FULL ? "full" : "fast";
}

/* ---- calibrate ---- */

static void fill_row(const dct_problem *p, const dct_calib_task *t, dct_tables_row *row)
{
    const dct_eval *e = &t->search.best;
    memset(row, 0, sizeof *row);
    row->stage = t->point.stage[0] ? t->point.stage : NULL;
    row->life_km = t->point.life_km;
    row->rise_rate_bar_per_s = e->x[0];
    row->max_pressure_bar = e->x[1];
    row->cost = e->cost;
    row->feasible = t->search.feasible;
    row->hub_speed_std_rpm = e->hub_speed_std_rpm;
    row->stick_slip_count = e->stick_slip_count;
    row->friction_loss_j = e->friction_loss_j;
    row->shift_time_s = e->shift_time_s;
    double terms[4];
    dct_calib_cost_terms(p, e, terms);
    row->terms.hub_speed_std = terms[0];
    row->terms.stick_slip = terms[1];
    row->terms.friction_loss = terms[2];
    row->terms.shift_time = terms[3];
    row->bounds.rise_rate_min_bar_per_s = p->shift->rise_rate_bar_per_s.min;
    row->bounds.rise_rate_max_bar_per_s = p->shift->rise_rate_bar_per_s.max;
    row->bounds.max_pressure_min_bar = p->shift->max_pressure_bar.min;
    row->bounds.max_pressure_max_bar = p->shift->max_pressure_bar.max;
}

/// The search-fidelity optimum next to its full-fidelity re-simulation.
static dct_status write_verification(const char *path, const dct_calib_task *tasks, size_t n, dct_fidelity fid)
{
    dct_atomic_file f;
    if (dct_atomic_open(&f, path) != DCT_OK) {
        return DCT_ERR_IO;
    }
    fprintf(f.fp, "label,stage,life_km,rise_rate_bar_per_s,max_pressure_bar,fidelity,cost,feasible,hub_speed_std_rpm,"
                  "stick_slip_count,friction_loss_J,shift_time_s\n");
    for (size_t k = 0; k < n; ++k) {
        const dct_calib_task *t = &tasks[k];
        const dct_eval *rows[2] = {&t->search.best, t->have_full ? &t->full : NULL};
        const char *fids[2] = {fid_name(fid), "full"};
        for (int i = 0; i < 2; ++i) {
            if (!rows[i]) continue;
            const dct_eval *e = rows[i];
            fprintf(f.fp, "%s,%s,%.10g,%.10g,%.10g,%s,%.10g,%d,%.10g,%u,%.10g,%.10g\n", t->point.label, t->point.stage,
                    isnan(t->point.life_km) ? -1.0 : t->point.life_km, e->x[0], e->x[1], fids[i], e->cost,
                    e->feasible ? 1 : 0, e->hub_speed_std_rpm, e->stick_slip_count, e->friction_loss_j, e->shift_time_s);
        }
    }
    return dct_atomic_commit(&f);
}

static const char *const calibrate_known[] = {"out", "method", "fidelity", "threads", "resume", "quiet", "store",
                                              "no-verify", "help", NULL};
static const char *const calibrate_flags[] = {"resume", "quiet", "no-verify", "help", NULL};

static void calibrate_usage(FILE *out)
{
    fprintf(out,
            "usage: dctcal calibrate PROBLEM.yaml [options]\n"
            "\n"
            "Searches the optimal on-coming rise rate and maximum pressure for every life stage\n"
            "and every life point of the problem's calibration section, in parallel, and writes\n"
            "the calibration tables (docs/tables.md) to DIR:\n"
            "  calibration.csv, calibration.json, calibration.dcm, calibration.cdfx\n"
            "  full_fidelity_check.csv  each optimum re-simulated at full fidelity\n"
            "  evaluations.sqlite       every evaluation, written as it completes (for --resume)\n"
            "\n"
            "options:\n"
            "  --out DIR          output folder (default calibration)\n"
            "  --method M         grid | grid:levels | nlopt | nlopt:<ALGORITHM> | ipopt (default: problem)\n"
            "  --fidelity F       search fidelity, fast|full (default: problem, fast)\n"
            "  --threads N        parallel points (default: all cores)\n"
            "  --resume           continue a batch that was stopped: nothing finished is recomputed\n"
            "  --store PATH       evaluation store (default DIR/evaluations.sqlite)\n"
            "  --no-verify        skip the full-fidelity re-simulation of each optimum\n"
            "  --quiet            no progress output\n"
            "Ctrl-C (SIGINT) or SIGTERM stops after the evaluations in flight; run again with --resume.\n");
}

int cmd_calibrate(int argc, char **argv)
{
    cli_args a;
    if (!cli_parse(argc, argv, calibrate_flags, &a)) return DCT_EXIT_USAGE;
    if (cli_flag(&a, "help")) {
        calibrate_usage(stdout);
        return DCT_EXIT_OK;
    }
    if (!cli_check_known(&a, calibrate_known)) return DCT_EXIT_USAGE;
    if (a.positional_count != 1) {
        calibrate_usage(stderr);
        return DCT_EXIT_USAGE;
    }
    const char *out = cli_get(&a, "out") ? cli_get(&a, "out") : "calibration";
    search_setup s;
    int rc = setup_open(&a, out, &s);
    if (rc != DCT_EXIT_OK) {
        setup_free(&s);
        return rc;
    }
    dct_calib_task tasks[96];
    dct_calib_point points[96];
    size_t n = dct_calib_points(s.problem, points, 96);
    memset(tasks, 0, sizeof tasks);
    for (size_t k = 0; k < n; ++k) tasks[k].point = points[k];
    rc = run_batch("calibrate", &s, tasks, n, !cli_flag(&a, "no-verify"));
    if (rc == DCT_EXIT_OK) {
        dct_tables_row stage_rows[96], life_rows[96];
        size_t ns = 0, nl = 0;
        for (size_t k = 0; k < n; ++k) {
            if (tasks[k].point.stage[0]) fill_row(s.problem, &tasks[k], &stage_rows[ns++]);
            else fill_row(s.problem, &tasks[k], &life_rows[nl++]);
        }
        dct_tables t = dct_tables_default();
        t.problem = s.problem->name;
        t.method = s.method ? s.method : s.problem->calibration.method;
        t.fidelity = fid_name(s.fidelity);
        t.seed = s.problem->calibration.seed;
        t.git_revision = DCTCAL_GIT_REVISION;
        t.note = "dctcal calibrate; the search fidelity made these tables, full_fidelity_check.csv re-simulates each optimum at full fidelity";
        t.label_prefix = s.problem->calibration.table_prefix;
        t.stage_rows = stage_rows;
        t.stage_count = ns;
        t.life_rows = life_rows;
        t.life_count = nl;
        char report[8192];
        dct_status st = dct_tables_write_all(&t, out, report, sizeof report);
        if (st != DCT_OK) {
            fprintf(stderr, "dctcal calibrate: the tables were not written:\n%s\n", report);
            rc = st == DCT_ERR_VALUE ? DCT_EXIT_FAILURE : DCT_EXIT_FAILURE;
        } else {
            if (strstr(report, "warning:") && !s.quiet) fprintf(stderr, "%s\n", report);
            char path[4096];
            if (write_verification(dct_path_join(path, sizeof path, out, "full_fidelity_check.csv"), tasks, n, s.fidelity) != DCT_OK) {
                fprintf(stderr, "dctcal calibrate: cannot write %s\n", path);
                rc = DCT_EXIT_FAILURE;
            } else if (!s.quiet) {
                printf("wrote the calibration tables of %s (%zu stages, %zu life points) to %s/\n", s.problem->name, ns, nl, out);
            }
        }
    }
    dct_calib_tasks_clear(tasks, n);
    setup_free(&s);
    return rc;
}

/* ---- optimize ---- */

static int single_point(const cli_args *a, search_setup *s, dct_calib_point *pt)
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
    dct_calib_point pts[96];
    size_t n = dct_calib_points(s->problem, pts, 96);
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

/// Writes the fields of an evaluation as JSON members; `more` adds a comma after the last.
static void json_eval(FILE *f, const char *indent, const dct_eval *e, bool more)
{
    fprintf(f, "%s\"rise_rate_bar_per_s\": %.10g,\n", indent, e->x[0]);
    fprintf(f, "%s\"max_pressure_bar\": %.10g,\n", indent, e->x[1]);
    if (isfinite(e->cost)) fprintf(f, "%s\"cost\": %.10g,\n", indent, e->cost);
    else fprintf(f, "%s\"cost\": null,\n", indent);
    fprintf(f, "%s\"feasible\": %s,\n", indent, e->feasible ? "true" : "false");
    double v[3] = {e->hub_speed_std_rpm, e->friction_loss_j, e->shift_time_s};
    const char *k[3] = {"hub_speed_std_rpm", "friction_loss_J", "shift_time_s"};
    for (int i = 0; i < 3; ++i) {
        if (isfinite(v[i])) fprintf(f, "%s\"%s\": %.10g,\n", indent, k[i], v[i]);
        else fprintf(f, "%s\"%s\": null,\n", indent, k[i]);
    }
    fprintf(f, "%s\"stick_slip_count\": %u,\n", indent, e->stick_slip_count);
    fprintf(f, "%s\"status\": \"%s\"%s\n", indent, dct_status_name(e->status), more ? "," : "");
}

static const char *const optimize_known[] = {"stage", "life-km", "method", "fidelity", "out", "quiet", "store",
                                             "resume", "threads", "no-verify", "help", NULL};
static const char *const optimize_flags[] = {"quiet", "resume", "no-verify", "help", NULL};

static void optimize_usage(FILE *out)
{
    fprintf(out,
            "usage: dctcal optimize PROBLEM.yaml [--stage S | --life-km KM] [--method M] [--out DIR]\n"
            "\n"
            "Searches one life point and writes DIR/result.json (optimum, cost, feasibility,\n"
            "evaluations, wall time, the four metrics, the method's status, the full-fidelity\n"
            "re-simulation) and DIR/evaluations.csv (every point requested, in order).\n"
            "\n"
            "options:\n"
            "  --stage S          life stage (default: the first)\n"
            "  --life-km KM       a life position instead\n"
            "  --method M         grid | grid:levels | nlopt | nlopt:<ALGORITHM> | ipopt (default: problem)\n"
            "  --fidelity F       fast|full (default: problem)\n"
            "  --out DIR          output folder (default out/optimize)\n"
            "  --resume           reuse the evaluations in the store\n"
            "  --store PATH       evaluation store (default DIR/evaluations.sqlite)\n"
            "  --no-verify        skip the full-fidelity re-simulation\n"
            "  --quiet            print nothing on success\n");
}

static dct_status write_trials(const char *path, const dct_search_result *r)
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

int cmd_optimize(int argc, char **argv)
{
    cli_args a;
    if (!cli_parse(argc, argv, optimize_flags, &a)) return DCT_EXIT_USAGE;
    if (cli_flag(&a, "help")) {
        optimize_usage(stdout);
        return DCT_EXIT_OK;
    }
    if (!cli_check_known(&a, optimize_known)) return DCT_EXIT_USAGE;
    if (a.positional_count != 1) {
        optimize_usage(stderr);
        return DCT_EXIT_USAGE;
    }
    const char *out = cli_get(&a, "out") ? cli_get(&a, "out") : "out/optimize";
    search_setup s;
    int rc = setup_open(&a, out, &s);
    dct_calib_task task;
    memset(&task, 0, sizeof task);
    if (rc == DCT_EXIT_OK) rc = single_point(&a, &s, &task.point);
    if (rc == DCT_EXIT_OK) rc = run_batch("optimize", &s, &task, 1, !cli_flag(&a, "no-verify"));
    if (rc == DCT_EXIT_OK) {
        const dct_search_result *r = &task.search;
        char path[4096];
        dct_atomic_file f;
        if (dct_atomic_open(&f, dct_path_join(path, sizeof path, out, "result.json")) != DCT_OK) {
            rc = DCT_EXIT_FAILURE;
        } else {
            fprintf(f.fp, "{\n  \"problem\": \"%s\",\n  \"point\": \"%s\",\n  \"method\": \"%s\",\n  \"fidelity\": \"%s\",\n",
                    s.problem->name, task.point.label, r->method, fid_name(s.fidelity));
            json_eval(f.fp, "  ", &r->best, true);
            fprintf(f.fp, "  \"found\": %s,\n  \"evaluations\": %zu,\n  \"cache_hits\": %zu,\n  \"failed_evaluations\": %zu,\n"
                          "  \"wall_time_s\": %.6g,\n  \"stop_reason\": \"%s\",\n  \"method_status\": \"%s\",\n  \"seed\": %lu",
                    r->found ? "true" : "false", r->n_evals, r->n_cache_hits, r->n_failed, r->wall_s,
                    dct_search_stop_reason_name(r->stop_reason), r->method_status, r->seed);
            if (task.have_full) {
                fprintf(f.fp, ",\n  \"full_fidelity\": {\n");
                json_eval(f.fp, "    ", &task.full, false);
                fprintf(f.fp, "  }");
            }
            fprintf(f.fp, "\n}\n");
            if (dct_atomic_commit(&f) != DCT_OK ||
                write_trials(dct_path_join(path, sizeof path, out, "evaluations.csv"), r) != DCT_OK) {
                fprintf(stderr, "dctcal optimize: cannot write the results in %s\n", out);
                rc = DCT_EXIT_FAILURE;
            } else if (!s.quiet) {
                printf("%s %s: rise rate %.3f bar/s, max pressure %.3f bar, cost %.4f (%s), %zu evaluations, %.2f s\n",
                       r->method, task.point.label, r->best.x[0], r->best.x[1], r->best.cost,
                       r->feasible ? "feasible" : "INFEASIBLE", r->n_evals, r->wall_s);
            }
        }
    }
    dct_calib_tasks_clear(&task, 1);
    setup_free(&s);
    return rc;
}

/* ---- sweep ---- */

static const char *const sweep_known[] = {"stage", "life-km", "grid", "fidelity", "out", "quiet", "store", "resume",
                                          "threads", "help", NULL};
static const char *const sweep_flags[] = {"quiet", "resume", "help", NULL};

static void sweep_usage(FILE *out)
{
    fprintf(out,
            "usage: dctcal sweep PROBLEM.yaml [--stage S | --life-km KM] [--grid NxM|levels] [--out DIR]\n"
            "\n"
            "Simulates every point of a grid over rise rate x max pressure and writes\n"
            "DIR/sweep.csv (x, the four metrics, cost, feasibility per point) and heat maps of\n"
            "each metric and the cost (DIR/sweep_metrics.png, DIR/sweep_cost.png), like the\n"
            "paper's Fig. 20-22. --grid levels runs the paper's 3x3 levels.\n"
            "\n"
            "options: --grid NxM (default: problem dense_grid), --fidelity fast|full, --resume,\n"
            "         --store PATH, --quiet\n");
}

static dct_status write_sweep_plots(const char *out, const dct_search_result *r, unsigned n, unsigned m,
                                    const char *title, char *err, size_t err_size)
{
    // gnuplot needs the grid as blocks of equal rise rate separated by blank lines.
    char dat[4096], png[4096], script[20000];
    dct_path_join(dat, sizeof dat, out, "sweep_grid.dat");
    dct_atomic_file f;
    if (dct_atomic_open(&f, dat) != DCT_OK) return DCT_ERR_IO;
    fprintf(f.fp, "# rise_rate max_pressure shift_time_s hub_std_rpm friction_loss_J stick_slip cost\n");
    for (unsigned i = 0; i < n; ++i) {
        for (unsigned j = 0; j < m; ++j) {
            size_t k = (size_t)i * m + j;
            if (k >= r->n_trials) break;
            const dct_eval *e = &r->trials[k].eval;
            fprintf(f.fp, "%.6g %.6g %.6g %.6g %.6g %u %.6g\n", e->x[0], e->x[1], e->shift_time_s, e->hub_speed_std_rpm,
                    e->friction_loss_j, e->stick_slip_count, e->cost);
        }
        fprintf(f.fp, "\n");
    }
    if (dct_atomic_commit(&f) != DCT_OK) return DCT_ERR_IO;
    snprintf(script, sizeof script,
             "set terminal pngcairo noenhanced size 1200,900 font 'sans,10'\nset output '@OUT@'\n"
             "set multiplot layout 2,2 title '%s'\nset view map\nset xlabel 'rise rate (bar/s)'\n"
             "set ylabel 'max pressure (bar)'\nset pm3d map interpolate 0,0\nunset key\n"
             "set title '(a) shift time (s)'\nsplot '%s' using 1:2:3 with pm3d\n"
             "set title '(b) hub speed std (rpm)'\nsplot '%s' using 1:2:4 with pm3d\n"
             "set title '(c) friction loss (J)'\nsplot '%s' using 1:2:5 with pm3d\n"
             "set title '(d) stick-slip count'\nsplot '%s' using 1:2:6 with pm3d\nunset multiplot\n",
             title, dat, dat, dat, dat);
    dct_status st = dct_plot_run_script(script, dct_path_join(png, sizeof png, out, "sweep_metrics.png"), err, err_size);
    if (st != DCT_OK) return st;
    snprintf(script, sizeof script,
             "set terminal pngcairo noenhanced size 800,650 font 'sans,10'\nset output '@OUT@'\n"
             "set title 'cost, %s'\nset view map\nset xlabel 'rise rate (bar/s)'\nset ylabel 'max pressure (bar)'\n"
             "set pm3d map interpolate 0,0\nunset key\nsplot '%s' using 1:2:7 with pm3d\n",
             title, dat);
    return dct_plot_run_script(script, dct_path_join(png, sizeof png, out, "sweep_cost.png"), err, err_size);
}

int cmd_sweep(int argc, char **argv)
{
    cli_args a;
    if (!cli_parse(argc, argv, sweep_flags, &a)) return DCT_EXIT_USAGE;
    if (cli_flag(&a, "help")) {
        sweep_usage(stdout);
        return DCT_EXIT_OK;
    }
    if (!cli_check_known(&a, sweep_known)) return DCT_EXIT_USAGE;
    if (a.positional_count != 1) {
        sweep_usage(stderr);
        return DCT_EXIT_USAGE;
    }
    const char *out = cli_get(&a, "out") ? cli_get(&a, "out") : "out/sweep";
    search_setup s;
    int rc = setup_open(&a, out, &s);
    dct_calib_task task;
    memset(&task, 0, sizeof task);
    unsigned n = 0, m = 0;
    const char *grid = cli_get(&a, "grid");
    if (rc == DCT_EXIT_OK) {
        n = s.problem->calibration.dense_grid[0];
        m = s.problem->calibration.dense_grid[1];
        s.method = "grid";
        if (grid && strcmp(grid, "levels") == 0) {
            s.method = "grid:levels";
            n = s.problem->shift->rise_rate_bar_per_s.level_count;
            m = s.problem->shift->max_pressure_bar.level_count;
        } else if (grid) {
            char x;
            if (sscanf(grid, "%u%c%u", &n, &x, &m) != 3 || (x != 'x' && x != 'X') || n < 2 || m < 2 || n > 201 || m > 201) {
                fprintf(stderr, "dctcal sweep: --grid '%s': expected NxM with 2 <= N, M <= 201, or 'levels'\n", grid);
                rc = DCT_EXIT_USAGE;
            } else {
                s.problem->calibration.dense_grid[0] = n;
                s.problem->calibration.dense_grid[1] = m;
            }
        }
    }
    if (rc == DCT_EXIT_OK) rc = single_point(&a, &s, &task.point);
    if (rc == DCT_EXIT_OK) rc = run_batch("sweep", &s, &task, 1, false);
    if (rc == DCT_EXIT_OK) {
        char path[4096], err[512], title[256];
        if (write_trials(dct_path_join(path, sizeof path, out, "sweep.csv"), &task.search) != DCT_OK) {
            fprintf(stderr, "dctcal sweep: cannot write %s\n", path);
            rc = DCT_EXIT_FAILURE;
        } else {
            snprintf(title, sizeof title, "%s, %s, %ux%u grid, %s fidelity", s.problem->name, task.point.label, n, m,
                     fid_name(s.fidelity));
            if (write_sweep_plots(out, &task.search, n, m, title, err, sizeof err) != DCT_OK) {
                fprintf(stderr, "dctcal sweep: %s\n", err);
                rc = DCT_EXIT_FAILURE;
            } else if (!s.quiet) {
                const dct_search_result *r = &task.search;
                printf("%ux%u sweep of %s: best rise rate %.3f bar/s, max pressure %.3f bar, cost %.4f (%s), %zu evaluations\n",
                       n, m, task.point.label, r->best.x[0], r->best.x[1], r->best.cost,
                       r->feasible ? "feasible" : "INFEASIBLE", r->n_evals);
            }
        }
    }
    dct_calib_tasks_clear(&task, 1);
    setup_free(&s);
    return rc;
}

/* ---- compare ---- */

static const char *const compare_methods[] = {"grid", "grid:levels", "nlopt", "nlopt:GN_CRS2_LM", "nlopt:LN_BOBYQA",
                                              "ipopt"};
enum { COMPARE_METHODS = sizeof compare_methods / sizeof compare_methods[0] };

static const char *const compare_known[] = {"out", "fidelity", "threads", "quiet", "store", "resume", "stages", "help", NULL};
static const char *const compare_flags[] = {"quiet", "resume", "help", NULL};

static void compare_usage(FILE *out)
{
    fprintf(out,
            "usage: dctcal compare PROBLEM.yaml [--out DIR] [--stages early,final] [--fidelity F]\n"
            "\n"
            "Runs every method on every life stage: the dense grid (problem dense_grid, the\n"
            "reference optimum), the paper's 3x3 levels, nlopt (DIRECT-L + COBYLA), nlopt:GN_CRS2_LM,\n"
            "nlopt:LN_BOBYQA and ipopt. Writes DIR/compare.md and DIR/compare.csv (per stage and\n"
            "method: best x, cost, evaluations, wall time, gap to the dense-grid optimum, evaluations\n"
            "until within 1 %% of it) and DIR/surface_<stage>.png (the cost surface with every\n"
            "method's evaluated points).\n"
            "\n"
            "options: --stages LIST (default all), --fidelity fast|full, --threads N, --quiet\n");
}

/// Real evaluations until the best feasible cost so far is within 1 % of `target`; 0 if never.
static size_t evals_to_target(const dct_search_result *r, double target)
{
    size_t evals = 0;
    double best = INFINITY;
    for (size_t i = 0; i < r->n_trials; ++i) {
        const dct_search_trial *t = &r->trials[i];
        if (!t->cache_hit) ++evals;
        if (t->eval.feasible && t->eval.cost < best) best = t->eval.cost;
        if (best <= target + 0.01 * fabs(target)) return evals;
    }
    return 0;
}

static dct_status write_surface(const char *out, const char *stage, const dct_calib_task *tasks, unsigned n, unsigned m,
                                const char *title, char *err, size_t err_size)
{
    char dat[4096], pts[4096], png[4096], name[128];
    snprintf(name, sizeof name, "surface_%s.dat", stage);
    dct_path_join(dat, sizeof dat, out, name);
    dct_atomic_file f;
    if (dct_atomic_open(&f, dat) != DCT_OK) return DCT_ERR_IO;
    const dct_search_result *g = &tasks[0].search; // the dense grid, in grid order
    for (unsigned i = 0; i < n; ++i) {
        for (unsigned j = 0; j < m; ++j) {
            size_t k = (size_t)i * m + j;
            if (k < g->n_trials) fprintf(f.fp, "%.6g %.6g %.6g\n", g->trials[k].eval.x[0], g->trials[k].eval.x[1], g->trials[k].eval.cost);
        }
        fprintf(f.fp, "\n");
    }
    if (dct_atomic_commit(&f) != DCT_OK) return DCT_ERR_IO;
    snprintf(name, sizeof name, "surface_%s_points.dat", stage);
    dct_path_join(pts, sizeof pts, out, name);
    if (dct_atomic_open(&f, pts) != DCT_OK) return DCT_ERR_IO;
    for (int k = 1; k < (int)COMPARE_METHODS; ++k) {
        fprintf(f.fp, "# %s\n", compare_methods[k]);
        for (size_t i = 0; i < tasks[k].search.n_trials; ++i) {
            const dct_eval *e = &tasks[k].search.trials[i].eval;
            fprintf(f.fp, "%.6g %.6g 0\n", e->x[0], e->x[1]);
        }
        fprintf(f.fp, "\n\n");
    }
    if (dct_atomic_commit(&f) != DCT_OK) return DCT_ERR_IO;
    char script[20000];
    snprintf(script, sizeof script,
             "set terminal pngcairo noenhanced size 1000,750 font 'sans,10'\nset output '@OUT@'\n"
             "set title '%s'\nset xlabel 'rise rate (bar/s)'\nset ylabel 'max pressure (bar)'\n"
             "set view map\nset key below horizontal\nset logscale cb\nset cblabel 'cost (log scale)'\nset pm3d map interpolate 0,0\n"
             "splot '%s' using 1:2:3 with pm3d notitle, "
             "'%s' index 0 using 1:2:3 with points pt 5 ps 1.6 lc rgb 'white' title 'paper 3x3', "
             "'' index 1 using 1:2:3 with points pt 7 ps 0.8 lc rgb 'black' title 'nlopt', "
             "'' index 2 using 1:2:3 with points pt 1 ps 1.0 lc rgb '#00aa00' title 'nlopt:GN_CRS2_LM', "
             "'' index 3 using 1:2:3 with points pt 2 ps 1.0 lc rgb 'red' title 'nlopt:LN_BOBYQA', "
             "'' index 4 using 1:2:3 with points pt 6 ps 1.0 lc rgb 'cyan' title 'ipopt'\n",
             title, dat, pts);
    snprintf(name, sizeof name, "surface_%s.png", stage);
    return dct_plot_run_script(script, dct_path_join(png, sizeof png, out, name), err, err_size);
}

int cmd_compare(int argc, char **argv)
{
    cli_args a;
    if (!cli_parse(argc, argv, compare_flags, &a)) return DCT_EXIT_USAGE;
    if (cli_flag(&a, "help")) {
        compare_usage(stdout);
        return DCT_EXIT_OK;
    }
    if (!cli_check_known(&a, compare_known)) return DCT_EXIT_USAGE;
    if (a.positional_count != 1) {
        compare_usage(stderr);
        return DCT_EXIT_USAGE;
    }
    const char *out = cli_get(&a, "out") ? cli_get(&a, "out") : "results/compare";
    search_setup s;
    int rc = setup_open(&a, out, &s);
    if (rc != DCT_EXIT_OK) {
        setup_free(&s);
        return rc;
    }
    dct_calib_point pts[96];
    size_t np = dct_calib_points(s.problem, pts, 96);
    const char *only = cli_get(&a, "stages");
    dct_calib_point stages[32];
    size_t ns = 0;
    for (size_t k = 0; k < np && ns < 32; ++k) {
        if (!pts[k].stage[0]) continue;
        if (only) {
            const char *hit = strstr(only, pts[k].stage);
            size_t len = strlen(pts[k].stage);
            if (!hit || (hit != only && hit[-1] != ',') || (hit[len] != '\0' && hit[len] != ',')) continue;
        }
        stages[ns++] = pts[k];
    }
    if (ns == 0) {
        fprintf(stderr, "dctcal compare: --stages '%s': no such life stage\n", only ? only : "");
        setup_free(&s);
        return DCT_EXIT_USAGE;
    }
    size_t nt = ns * COMPARE_METHODS;
    dct_calib_task *tasks = calloc(nt, sizeof *tasks);
    if (!tasks) {
        setup_free(&s);
        return DCT_EXIT_FAILURE;
    }
    for (size_t i = 0; i < ns; ++i) {
        for (size_t k = 0; k < COMPARE_METHODS; ++k) {
            tasks[i * COMPARE_METHODS + k].point = stages[i];
            tasks[i * COMPARE_METHODS + k].method = compare_methods[k];
        }
    }
    rc = run_batch("compare", &s, tasks, nt, false);
    if (rc == DCT_EXIT_OK) {
        char md_path[4096], csv_path[4096], err[512], title[256];
        dct_atomic_file md, csv;
        bool ok = dct_atomic_open(&md, dct_path_join(md_path, sizeof md_path, out, "compare.md")) == DCT_OK;
        ok = ok && dct_atomic_open(&csv, dct_path_join(csv_path, sizeof csv_path, out, "compare.csv")) == DCT_OK;
        if (ok) {
            fprintf(md.fp, "# Method comparison: %s\n\nMade by `dctcal compare %s --out %s` (%s fidelity, budget %u evaluations "
                           "per search, seed %lu). Gap = (best cost - dense-grid best) / dense-grid best. "
                           "\"To 1 %%\" = real evaluations until the best feasible cost was within 1 %% of the dense-grid "
                           "optimum (- = never).\n",
                    s.problem->name, a.positional[0], out, fid_name(s.fidelity), s.problem->calibration.max_evaluations,
                    s.problem->calibration.seed);
            fprintf(csv.fp, "stage,method,rise_rate_bar_per_s,max_pressure_bar,cost,feasible,evaluations,cache_hits,"
                            "failed,wall_time_s,gap_to_dense_grid,evaluations_to_1pct,method_status\n");
            for (size_t i = 0; i < ns; ++i) {
                const dct_calib_task *ts = &tasks[i * COMPARE_METHODS];
                double ref = ts[0].search.best.cost;
                fprintf(md.fp, "\n## Stage %s\n\n| method | rise rate (bar/s) | max pressure (bar) | best cost | feasible | "
                               "evaluations | wall time (s) | gap to dense grid | to 1 %% |\n|---|---|---|---|---|---|---|---|---|\n",
                        stages[i].stage);
                for (size_t k = 0; k < COMPARE_METHODS; ++k) {
                    const dct_search_result *r = &ts[k].search;
                    double gap = (r->best.cost - ref) / fabs(ref);
                    size_t to1 = evals_to_target(r, ref);
                    char to1s[32];
                    if (to1) snprintf(to1s, sizeof to1s, "%zu", to1);
                    else snprintf(to1s, sizeof to1s, "-");
                    fprintf(md.fp, "| %s | %.3f | %.3f | %.5f | %s | %zu | %.2f | %+.2f %% | %s |\n", compare_methods[k],
                            r->best.x[0], r->best.x[1], r->best.cost, r->feasible ? "yes" : "no", r->n_evals, r->wall_s,
                            100.0 * gap, to1s);
                    char status[DCT_SEARCH_TEXT_MAX];
                    snprintf(status, sizeof status, "%s", r->method_status);
                    for (char *c = status; *c; ++c) if (*c == ',' || *c == '"') *c = ';';
                    fprintf(csv.fp, "%s,%s,%.10g,%.10g,%.10g,%d,%zu,%zu,%zu,%.6g,%.6g,%zu,%s\n", stages[i].stage,
                            compare_methods[k], r->best.x[0], r->best.x[1], r->best.cost, r->feasible ? 1 : 0, r->n_evals,
                            r->n_cache_hits, r->n_failed, r->wall_s, gap, to1, status);
                }
                snprintf(title, sizeof title, "%s, stage %s: cost surface (%ux%u grid) and evaluated points", s.problem->name,
                         stages[i].stage, s.problem->calibration.dense_grid[0], s.problem->calibration.dense_grid[1]);
                if (write_surface(out, stages[i].stage, ts, s.problem->calibration.dense_grid[0],
                                  s.problem->calibration.dense_grid[1], title, err, sizeof err) != DCT_OK) {
                    fprintf(stderr, "dctcal compare: %s\n", err);
                    rc = DCT_EXIT_FAILURE;
                }
            }
            if (dct_atomic_commit(&md) != DCT_OK || dct_atomic_commit(&csv) != DCT_OK) ok = false;
        }
        if (!ok) {
            fprintf(stderr, "dctcal compare: cannot write the comparison in %s\n", out);
            rc = DCT_EXIT_FAILURE;
        } else if (!s.quiet) {
            printf("wrote %s and %s\n", md_path, csv_path);
        }
    }
    dct_calib_tasks_clear(tasks, nt);
    free(tasks);
    setup_free(&s);
    return rc;
}
