// SPDX-License-Identifier: MIT
/// The calibration maps made smooth (docs/calibration.md, "Smoothing"): each life entry's
/// neighbours' optima are re-simulated at the entry, then one calibration per entry is
/// chosen along each torque level's life curve by dct_smooth_path.
#include "dctcal/calibrate.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dctcal/interrupt.h"
#include "dctcal/smooth.h"
#include "dctcal/tables.h"

/// One re-simulation at the entry of task `target`: a neighbour's optimum, or the entry's own
/// optimum at the lowest maximum pressure its bounds allow (the reserve).
typedef struct recheck_job {
    size_t target;
    double x[2];
    dct_eval result;
    dct_status status;
} recheck_job;

typedef struct recheck_pool {
    const dct_calib_batch *b;
    const dct_calib_task *tasks;
    recheck_job *jobs;
    size_t job_count, next;
    bool store_failed;
    pthread_mutex_t lock;
} recheck_pool;

static const char *fid_name(dct_fidelity f)
{
    return f == DCT_FIDELITY_FULL ? "full" : "fast";
}

/// Simulates one job through the store under its own label (the search's label stays the
/// search's, so --resume replays the same search).
static void run_job(recheck_pool *pool, recheck_job *j)
{
    const dct_calib_batch *b = pool->b;
    const dct_calib_task *t = &pool->tasks[j->target];
    char label[DCT_CALIB_KEY_MAX + 24];
    snprintf(label, sizeof label, "%s@%s#recheck", t->point.key, fid_name(b->fidelity));
    const double *x = j->x;
    bool found = false;
    if (b->store && b->resume) {
        pthread_mutex_lock(&pool->lock);
        dct_evalstore_get(b->store, b->problem_key, label, x, &j->result, &found);
        pthread_mutex_unlock(&pool->lock);
    }
    if (found) {
        j->status = DCT_OK;
        return;
    }
    dct_calib_objective obj = {b->problem, t->model ? t->model : b->model, t->point, b->fidelity, 120.0};
    dct_eval *e = &j->result;
    memset(e, 0, sizeof *e);
    e->x[0] = x[0];
    e->x[1] = x[1];
    e->hub_speed_std_rpm = e->friction_loss_j = e->shift_time_s = e->cost = e->smooth_cost = NAN;
    e->status = dct_calib_evaluate(&obj, e->x, e);
    e->feasible = e->status == DCT_OK && e->g[0] <= 0.0 && e->g[1] <= 0.0;
    if (e->status != DCT_OK) {
        e->cost = e->smooth_cost = b->problem->calibration.failure_penalty;
    }
    j->status = DCT_OK;
    if (b->store) {
        pthread_mutex_lock(&pool->lock);
        if (dct_evalstore_put(b->store, b->problem_key, label, e) != DCT_OK) {
            pool->store_failed = true;
            j->status = DCT_ERR_IO;
        }
        pthread_mutex_unlock(&pool->lock);
    }
}

static void *recheck_worker(void *arg)
{
    recheck_pool *pool = arg;
    for (;;) {
        pthread_mutex_lock(&pool->lock);
        bool stop = pool->next >= pool->job_count || pool->store_failed || dct_interrupt_is_set(pool->b->interrupt);
        size_t k = pool->next++;
        pthread_mutex_unlock(&pool->lock);
        if (stop) {
            return NULL;
        }
        run_job(pool, &pool->jobs[k]);
    }
}

/// The task whose search a task uses (itself, or the one it shares).
static size_t search_root(const dct_calib_task *tasks, size_t k)
{
    return tasks[k].same_as >= 0 ? (size_t)tasks[k].same_as : k;
}

/// The lowest maximum pressure of a task's search: the problem's bound or the reserve.
static double pressure_floor(const dct_calib_batch *b, const dct_calib_task *t)
{
    double lower[DCT_SEARCH_DIM], upper[DCT_SEARCH_DIM];
    dct_calib_search_bounds(b->problem, lower, upper);
    double reserve = t->point.reserve_pressure_bar;
    return isfinite(reserve) && reserve > lower[1] ? reserve : lower[1];
}

/// True when the entry's own search already simulated x (a warm start simulates its seeds,
/// the neighbours' optima): the simulation is deterministic, so a re-check would add nothing.
static bool searched_at(const dct_calib_task *t, double x0, double x1)
{
    for (size_t i = 0; i < t->search.n_trials; ++i) {
        const double *x = t->search.trials[i].eval.x;
        if (x[0] == x0 && x[1] == x1) return true;
    }
    return false;
}

static void add_job(recheck_job *jobs, size_t *count, size_t target, double x0, double x1)
{
    if (jobs) {
        jobs[*count].target = target;
        jobs[*count].x[0] = x0;
        jobs[*count].x[1] = x1;
    }
    ++*count;
}

/// Jobs: for every life entry, each neighbour's optimum when that neighbour ran another
/// search (entries that share a search share their optimum already); and once per search, its
/// optimum's rise rate at the lowest maximum pressure, so that where the maximum pressure does
/// not change the shift the tie rule has the lowest one to choose (stage rows included).
static size_t plan_jobs(const dct_calib_batch *b, const dct_calib_task *tasks, size_t task_count, const size_t *life,
                        size_t levels, size_t n_life, recheck_job *jobs)
{
    size_t count = 0;
    for (size_t l = 0; l < levels; ++l) {
        for (size_t i = 0; i < n_life; ++i) {
            size_t k = life[l * n_life + i];
            for (int side = -1; side <= 1; side += 2) {
                if ((side < 0 && i == 0) || (side > 0 && i + 1 == n_life)) continue;
                size_t j = life[l * n_life + (size_t)((long)i + side)];
                if (search_root(tasks, j) == search_root(tasks, k) || !tasks[j].search.found) continue;
                if (searched_at(&tasks[k], tasks[j].search.best.x[0], tasks[j].search.best.x[1])) continue;
                add_job(jobs, &count, k, tasks[j].search.best.x[0], tasks[j].search.best.x[1]);
            }
        }
    }
    for (size_t k = 0; k < task_count; ++k) {
        const dct_search_result *r = &tasks[k].search;
        double floor_bar = pressure_floor(b, &tasks[k]);
        if (tasks[k].same_as < 0 && r->found && r->best.x[1] > floor_bar &&
            !searched_at(&tasks[k], r->best.x[0], floor_bar)) {
            add_job(jobs, &count, k, r->best.x[0], floor_bar);
        }
    }
    return count;
}

static bool seen_x(const dct_eval *evals, size_t n, const double *x)
{
    for (size_t m = 0; m < n; ++m) {
        if (evals[m].x[0] == x[0] && evals[m].x[1] == x[1]) return true;
    }
    return false;
}

/// Candidates of entry k: its search's successful trials and the jobs at any entry that shares
/// its search (the same friction at the same level: the same simulation), distinct x each.
static size_t gather(const dct_calib_task *tasks, size_t k, const recheck_job *jobs, size_t job_count, dct_eval *evals,
                     size_t cap)
{
    size_t n = 0;
    const dct_search_result *r = &tasks[k].search;
    for (size_t i = 0; i < r->n_trials && n < cap; ++i) {
        const dct_eval *e = &r->trials[i].eval;
        if (e->status == DCT_OK && !seen_x(evals, n, e->x)) evals[n++] = *e;
    }
    for (size_t i = 0; i < job_count && n < cap; ++i) {
        const recheck_job *j = &jobs[i];
        bool here = search_root(tasks, j->target) == search_root(tasks, k);
        if (here && j->status == DCT_OK && j->result.status == DCT_OK && !seen_x(evals, n, j->result.x)) {
            evals[n++] = j->result;
        }
    }
    // Nothing succeeded because no shift synchronised (physics, not the solver): those trials,
    // at the documented failure penalty, are the candidates, so the entry gets a row marked
    // infeasible instead of the smoothing finding no finite path for the whole table. Solver
    // failures stay failures: the batch reports them and makes no table.
    bool succeeded = n > 0;
    for (size_t i = 0; !succeeded && i < r->n_trials && n < cap; ++i) {
        const dct_eval *e = &r->trials[i].eval;
        if (e->status == DCT_ERR_NOT_SYNCED && isfinite(e->cost) && !seen_x(evals, n, e->x)) evals[n++] = *e;
    }
    if (n == 0 && cap > 0) {
        evals[n++] = r->best; // no trial at all: the search's record of the failure
    }
    return n;
}

/// The entry's best evaluation: feasible first, least cost; its x by the smoothing's tie rule
/// (within DCT_CALIB_TIE_WEIGHT the lower maximum pressure), its cost the least one found, so
/// best.cost <= every candidate's cost.
static void pick_best(const dct_eval *evals, size_t n, double range_p, dct_eval *best)
{
    size_t b = 0, at = 0;
    double lowest = INFINITY;
    for (size_t i = 0; i < n; ++i) lowest = fmin(lowest, evals[i].x[1]);
    for (size_t i = 1; i < n; ++i) {
        bool fi = evals[i].feasible, fb = evals[b].feasible;
        if ((fi && !fb) || (fi == fb && evals[i].cost < evals[b].cost)) b = i;
    }
    double score_at = INFINITY;
    for (size_t i = 0; i < n; ++i) {
        double score = evals[i].cost + DCT_CALIB_TIE_WEIGHT * (evals[i].x[1] - lowest) / range_p;
        if (evals[i].feasible == evals[b].feasible && score < score_at) {
            score_at = score;
            at = i;
        }
    }
    *best = evals[at];
    best->cost = evals[b].cost;
}

/// Runs the jobs on the batch's threads.
static dct_status run_jobs(const dct_calib_batch *b, const dct_calib_task *tasks, recheck_job *jobs, size_t n,
                           char *msg, size_t msg_size)
{
    recheck_pool pool = {b, tasks, jobs, n, 0, false, PTHREAD_MUTEX_INITIALIZER};
    unsigned threads = b->threads >= 1 ? b->threads : 1;
    if (threads > 64) {
        threads = 64;
    }
    pthread_t th[64];
    unsigned started = 0;
    for (unsigned i = 0; i < threads && i < n; ++i) {
        if (pthread_create(&th[i], NULL, recheck_worker, &pool) == 0) {
            ++started;
        }
    }
    if (started == 0) {
        recheck_worker(&pool);
    }
    for (unsigned i = 0; i < started; ++i) {
        pthread_join(th[i], NULL);
    }
    pthread_mutex_destroy(&pool.lock);
    if (pool.store_failed) {
        char why[200];
        dct_evalstore_last_error(b->store, why, sizeof why);
        snprintf(msg, msg_size, "cannot write the evaluation store, the run stops: %s", why);
        return DCT_ERR_IO;
    }
    if (dct_interrupt_is_set(b->interrupt)) {
        snprintf(msg, msg_size,
                 "interrupted while re-simulating neighbours' optima; every finished evaluation is "
                 "stored, run again with --resume");
        return DCT_ERR_TIMEOUT;
    }
    return DCT_OK;
}

/// The tables' rules, the problem's smoothing weight and the batch's stored steps.
static dct_smooth_rules smooth_rules(const dct_calib_batch *b)
{
    return (dct_smooth_rules){DCT_TABLES_JUMP_FRACTION,
                              DCT_TABLES_MAX_REVERSALS,
                              DCT_TABLES_ENTRY_COST_RATIO,
                              b->problem->calibration.smoothing_weight,
                              1e3,
                              DCT_CALIB_TIE_WEIGHT,
                              {b->stored_step[0], b->stored_step[1]},
                              DCT_TABLES_DIRECTION_TIE};
}

/// A stage row: the entry's own choice (a one-entry curve), so that ties break as on the maps.
static dct_status choose_stage(const dct_calib_batch *b, const dct_calib_task *tasks, size_t k, const recheck_job *jobs,
                               size_t job_count, dct_eval *ev, dct_smooth_candidate *cd, size_t cap,
                               dct_calib_map_entry *out)
{
    dct_smooth_rules rules = smooth_rules(b);
    size_t n = gather(tasks, k, jobs, job_count, ev, cap);
    for (size_t c = 0; c < n; ++c) {
        cd[c] = (dct_smooth_candidate){{ev[c].x[0], ev[c].x[1]}, ev[c].cost, ev[c].feasible};
    }
    double lower[DCT_SEARCH_DIM], upper[DCT_SEARCH_DIM];
    dct_calib_search_bounds(b->problem, lower, upper);
    double reserve = tasks[k].point.reserve_pressure_bar;
    double floor_p = isfinite(reserve) && reserve > lower[1] ? reserve : lower[1];
    dct_smooth_entry entry = {cd, n, {upper[0] - lower[0], upper[1] - floor_p}, {lower[0], floor_p}};
    size_t choice = 0;
    dct_status st = dct_smooth_path(&entry, 1, &rules, &choice, &out->breaches);
    out->candidates = n;
    pick_best(ev, n, entry.range[1], &out->best);
    out->chosen = ev[choice];
    out->evals = malloc((n ? n : 1) * sizeof *out->evals);
    if (!out->evals) return DCT_ERR_NOMEM;
    memcpy(out->evals, ev, n * sizeof *ev);
    out->eval_count = n;
    return st;
}

void dct_calib_map_entries_clear(dct_calib_map_entry *entries, size_t count)
{
    for (size_t i = 0; entries && i < count; ++i) {
        free(entries[i].evals);
        entries[i].evals = NULL;
        entries[i].eval_count = 0;
    }
}

dct_status dct_calib_smooth_maps(const dct_calib_batch *b, const dct_calib_task *tasks, const size_t *life,
                                 size_t levels, size_t n_life, const size_t *stages, size_t n_stage,
                                 dct_calib_map_entry *out, dct_calib_map_entry *stage_out, size_t *rechecks, char *msg,
                                 size_t msg_size)
{
    size_t task_count = levels * (n_life + n_stage);
    size_t job_count = plan_jobs(b, tasks, task_count, life, levels, n_life, NULL);
    recheck_job *jobs = calloc(job_count ? job_count : 1, sizeof *jobs);
    // Room for every candidate an entry can have (no cap): its search's trials and every job.
    size_t cap = job_count + 1;
    for (size_t k = 0; k < task_count; ++k) {
        cap = tasks[k].search.n_trials + job_count + 1 > cap ? tasks[k].search.n_trials + job_count + 1 : cap;
    }
    dct_eval *evals = malloc(n_life * cap * sizeof *evals);
    dct_smooth_candidate *cands = malloc(n_life * cap * sizeof *cands);
    dct_smooth_entry *entries = calloc(n_life ? n_life : 1, sizeof *entries);
    size_t *choice = calloc(n_life ? n_life : 1, sizeof *choice);
    dct_status st = DCT_OK;
    if (!jobs || !evals || !cands || !entries || !choice) {
        snprintf(msg, msg_size, "out of memory for the map smoothing");
        st = DCT_ERR_NOMEM;
    }
    if (st == DCT_OK) {
        plan_jobs(b, tasks, task_count, life, levels, n_life, jobs);
        *rechecks = job_count;
        st = run_jobs(b, tasks, jobs, job_count, msg, msg_size);
    }
    dct_smooth_rules rules = smooth_rules(b);
    for (size_t l = 0; st == DCT_OK && l < levels; ++l) {
        for (size_t i = 0; i < n_life; ++i) {
            size_t k = life[l * n_life + i];
            dct_eval *ev = evals + i * cap;
            size_t n = gather(tasks, k, jobs, job_count, ev, cap);
            dct_smooth_candidate *cd = cands + i * cap;
            for (size_t c = 0; c < n; ++c) {
                cd[c].x[0] = ev[c].x[0];
                cd[c].x[1] = ev[c].x[1];
                cd[c].cost = ev[c].cost;
                cd[c].feasible = ev[c].feasible;
            }
            double lower[DCT_SEARCH_DIM], upper[DCT_SEARCH_DIM];
            dct_calib_search_bounds(b->problem, lower, upper);
            entries[i].candidates = cd;
            entries[i].count = n;
            entries[i].range[0] = upper[0] - lower[0];
            // The tables' jump rule measures against the row's bounds, the reserve included.
            double reserve = tasks[k].point.reserve_pressure_bar;
            double floor_p = isfinite(reserve) && reserve > lower[1] ? reserve : lower[1];
            entries[i].range[1] = upper[1] - floor_p;
            entries[i].lower[0] = lower[0];
            entries[i].lower[1] = floor_p;
            out[l * n_life + i].candidates = n;
            pick_best(ev, n, entries[i].range[1], &out[l * n_life + i].best);
        }
        unsigned breaches = 0;
        st = dct_smooth_path(entries, n_life, &rules, choice, &breaches);
        if (st != DCT_OK) {
            size_t failed = 0, first = 0; // an entry with no finite candidate: every simulation failed
            for (size_t i = 0; i < n_life; ++i) {
                bool finite = false;
                for (size_t c = 0; c < entries[i].count; ++c)
                    finite = finite || isfinite(entries[i].candidates[c].cost);
                if (!finite && failed++ == 0) first = life[l * n_life + i];
            }
            if (failed)
                snprintf(msg, msg_size,
                         "no tables: %zu life entr%s of level %zu have no successful simulation (the first: %s; "
                         "its search's failures are in the store)",
                         failed, failed == 1 ? "y" : "ies", l, tasks[first].point.label);
            else
                snprintf(msg, msg_size, "the map smoothing failed (%s)", dct_status_name(st));
            break;
        }
        for (size_t i = 0; i < n_life; ++i) {
            out[l * n_life + i].chosen = evals[i * cap + choice[i]];
            out[l * n_life + i].breaches = breaches;
        }
    }
    for (size_t k = 0; st == DCT_OK && k < levels * n_stage; ++k) {
        st = choose_stage(b, tasks, stages[k], jobs, job_count, evals, cands, cap, &stage_out[k]);
        if (st != DCT_OK) {
            snprintf(msg, msg_size, "the stage choice failed (%s)", dct_status_name(st));
        }
    }
    free(jobs);
    free(evals);
    free(cands);
    free(entries);
    free(choice);
    return st;
}
